"""How afsmc's numba functions are compiled and where their machine code is kept.

Every compiled function of the package is declared with :func:`njit` from this module (never
``numba.njit(cache=True)`` directly), so that one place decides three things numba's own
on-disk cache gets wrong for a package like this one:

* **Staleness.** numba re-validates a cached function against its *own* source file only; a
  kernel that inlines a function from another file keeps running the old code after that file
  changes. Here the cache folder is keyed on a hash of *every* source file of the package (and
  on the numba and Python versions and ``NUMBA_BOUNDSCHECK``): any edit, upgrade or
  bounds-checked run gets a fresh folder and a full recompile, never stale machine code.
* **Corruption.** A cache entry that cannot be read (truncated, garbage, from an incompatible
  build) is discarded and the function recompiled, with a one-line notice, instead of failing
  every command until someone deletes the file by hand. So is one that reads but is not the
  entry its index names (swapped with another function's or signature's, copied from
  another build, altered): each data file records its owner, its key and a digest of its
  compiled code (:class:`_CheckedCacheFile`); numba alone would run it, and crash.
* **Read-only installs.** The cache lives under ``AFSMC_CACHE_DIR`` if set, else
  ``$NUMBA_CACHE_DIR/afsmc``, else ``$XDG_CACHE_HOME/afsmc`` (``~/.cache/afsmc``), else a
  per-user folder in the system's temporary directory; the first of these that can be written
  is used. When none can, functions are compiled in memory for each process, with a notice.

Inside the cache root, folders named like a source key (20 hex digits) that hold numba cache
files and have not been used for 30 days are removed; nothing else in the root is touched.
The temporary-folder fallback is created private (mode 0700) and refused if it is a symlink,
belongs to another user or is writable by others. numba's ``NUMBA_CACHE_LOCATOR_CLASSES``, if
set, is ignored here (with a notice): the package's locator must decide.

**numba's internals, in one place.** Besides its public API the package relies on a few of
numba's internals (:data:`INTERNALS`: the caching classes, the ``_nrt`` option, the per-library
``SLP_VECTORIZE`` switch, the array-building helpers of :mod:`afsmc.sim.views`). Each is probed
here at import; a numba release that moves one leaves the package running in a *degraded mode*
(no disk cache, reference counting in the kernel, no vectorised lanes), which is said once on
stderr and recorded in :func:`degraded`. The test suite fails in a degraded mode
(``tests/test_numba_surface.py``), and CI runs the numba-sensitive tests once more on the newest
numba release (``.ci/run``), so that a release that moves them is seen before users pin to it.
"""
from __future__ import annotations

import functools
import hashlib
import os
import re
import shutil
import stat
import sys
import tempfile
import threading
import time
from pathlib import Path

import numba
from numba.core import caching, event
from numba.core.dispatcher import Dispatcher

PACKAGE_DIR = Path(__file__).resolve().parent
_STALE_AFTER_S = 30 * 24 * 3600
_KEY_NAME = re.compile(r"[0-9a-f]{20}")
_noticed: set[str] = set()


def _progress_bars() -> bool:
    """Whether a tqdm progress bar is open in this process (tqdm not imported: none)."""
    std = sys.modules.get("tqdm.std")
    try:
        return std is not None and any(not getattr(bar, "disable", False)
                                       for bar in list(std.tqdm._instances))
    except (AttributeError, TypeError):
        return False


def write_line(text: str, stream=None) -> None:
    """Write ``text`` as a line of its own on ``stream`` (default stderr), also while a
    tqdm progress bar is open, whose line does not end until the bar closes: on a terminal
    through ``tqdm.write`` (the bar is cleared and drawn again below the line), elsewhere (a
    log file, a pipe) after ending the bar's line. Before, a notice was glued to the end of
    the bar (hardening issue 41, item 4).

    Parameters
    ----------
    text : str
        The line, without its newline.
    stream : file, optional
        Where to write it; default ``sys.stderr`` (looked up at the call).
    """
    out = sys.stderr if stream is None else stream
    if not _progress_bars():
        print(text, file=out, flush=True)
        return
    tqdm = sys.modules["tqdm.std"].tqdm
    if getattr(out, "isatty", lambda: False)():
        tqdm.write(text, file=out)
        out.flush()
        return
    with tqdm.get_lock():
        print(f"\n{text}", file=out, flush=True)


def notice(message: str) -> None:
    """Print a one-line notice on stderr, once per process and message.

    Parameters
    ----------
    message : str
        The notice, without the "afsmc: " prefix.
    """
    if message not in _noticed:
        _noticed.add(message)
        write_line(f"afsmc: {message}")


#: What this process runs without: the feature (a key of :data:`DEGRADED_FEATURES`) -> why.
_degraded: dict[str, str] = {}
#: The features a degraded mode loses, and what that costs.
DEGRADED_FEATURES = {
    "disk cache": "every process compiles the kernels again (10-30 s per controller type)",
    "kernel without reference counting": "the batch kernel is about 4x slower per step",
    "vectorised lanes": "the lockstep kernel's blocks of four scenarios are not vectorised",
    "fixed-offset views": "sim.views cannot build its views",
}


def degrade(feature: str, why: str) -> None:
    """Record that this process runs without ``feature`` and say so once on stderr.

    Parameters
    ----------
    feature : str
        A key of :data:`DEGRADED_FEATURES`.
    why : str
        The notice: what happened and what to do.
    """
    if feature not in DEGRADED_FEATURES:
        raise ValueError(f"unknown feature {feature!r}")
    _degraded.setdefault(feature, why)
    notice(why)


def degraded() -> dict[str, str]:
    """The features this process runs without, and why (empty: none).

    Returns
    -------
    dict
        feature (:data:`DEGRADED_FEATURES`) -> the reason given when it was lost; the numba
        internals that are missing (:func:`missing_internals`) included.
    """
    out = {DEGRADED_FEATURE_OF[name]: f"numba {numba.__version__} lacks {what}"
           for name, what in missing_internals().items()}
    out.update(_degraded)
    return out


def source_key() -> str:
    """Hash of every ``.py`` file of the package, the numba and Python versions and the
    bounds-check setting: the name of this build's cache folder."""
    h = hashlib.blake2b(digest_size=10)
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    h.update(f"{numba.__version__}|{sys.version}|{numba.config.BOUNDSCHECK}".encode())
    return h.hexdigest()


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _private(root: Path) -> bool:
    """A shared-temp-folder root must be ours alone: a real folder, owned by this user, not
    writable by group or others (cache files are unpickled: a planted one would run code)."""
    try:
        root.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(root)
    except OSError:
        return False
    return (stat.S_ISDIR(st.st_mode) and not stat.S_ISLNK(st.st_mode)
            and (not hasattr(os, "getuid") or st.st_uid == os.getuid())
            and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH))


def _candidate_roots() -> list[tuple[Path, bool]]:
    """(root, shared) in order of preference; ``shared``: in the system's temporary folder."""
    roots = []
    if os.environ.get("AFSMC_CACHE_DIR"):
        roots.append((Path(os.environ["AFSMC_CACHE_DIR"]), False))
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append((Path(os.environ["NUMBA_CACHE_DIR"]) / "afsmc", False))
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        roots.append((Path(xdg) / "afsmc" if xdg else Path.home() / ".cache" / "afsmc", False))
    except (RuntimeError, KeyError):                 # no home folder known
        pass
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    roots.append((Path(tempfile.gettempdir()) / f"afsmc-cache-{uid}", True))
    return roots


def _prune(root: Path, keep: Path) -> None:
    """Remove this package's cache folders of other builds unused for 30 days (best effort):
    only folders named like a source key that hold numba cache files."""
    now = time.time()
    try:
        for child in root.iterdir():
            if (child != keep and _KEY_NAME.fullmatch(child.name) and child.is_dir()
                    and not child.is_symlink()
                    and now - child.stat().st_mtime > _STALE_AFTER_S
                    and next(child.rglob("*.nbi"), None) is not None):
                shutil.rmtree(child, ignore_errors=True)
    except OSError:
        pass


def _resolve_cache_dir() -> Path | None:
    key = source_key()
    tried = []
    for root, shared in _candidate_roots():
        folder = root / key
        tried.append(str(root))
        if shared and not _private(root):
            continue
        if _writable(folder):
            try:
                os.utime(folder)
            except OSError:
                pass
            _prune(root, folder)
            return folder
    degrade("disk cache", f"no writable cache folder (tried {', '.join(tried)}); compiled "
            "kernels are not kept between runs (set AFSMC_CACHE_DIR to a writable folder)")
    return None


CACHE_DIR: Path | None = _resolve_cache_dir()
if CACHE_DIR is not None and numba.config.CACHE_LOCATOR_CLASSES:
    degrade("disk cache", "NUMBA_CACHE_LOCATOR_CLASSES is set; afsmc compiles without its "
            "disk cache (its cache must be keyed on the package's sources)")
    CACHE_DIR = None


try:
    _LocatorBase, _ImplBase, _CacheBase, _FileBase = (
        caching._CacheLocator, caching.CompileResultCacheImpl, caching.FunctionCache,
        caching.IndexDataCacheFile)
except AttributeError:                  # a numba whose caching internals moved
    degrade("disk cache", f"numba {numba.__version__}'s cache internals are not the ones "
            "afsmc knows; compiling without the disk cache")
    CACHE_DIR = None
    _LocatorBase = _ImplBase = _CacheBase = _FileBase = object


class _SourceHashLocator(_LocatorBase):
    """Cache files of ``afsmc/<sub>/<file>.py`` go to ``CACHE_DIR/<sub>``; their freshness
    stamp is the folder's source hash itself (the folder changes when any source changes)."""

    def __init__(self, py_func, py_file):
        self._lineno = py_func.__code__.co_firstlineno
        try:
            sub = Path(py_file).resolve().parent.relative_to(PACKAGE_DIR)
        except ValueError:                                  # a function outside the package
            sub = Path("_other") / self.get_suitable_cache_subpath(py_file)
        self._path = CACHE_DIR / sub                       # type: ignore[operator]

    def get_cache_path(self):
        return str(self._path)

    def get_source_stamp(self):
        return CACHE_DIR.name                              # type: ignore[union-attr]

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if CACHE_DIR is None:
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


class _Impl(_ImplBase):
    _locator_classes = [_SourceHashLocator]


#: The first field of every data file (``.nbc``) this module writes.
_ENTRY_MAGIC = "afsmc-cache-entry-1"


class _ForeignEntry(Exception):
    """A cache data file that is readable but not the entry its index promised: another
    function's, another signature's, another build's, or altered after it was written."""


class _CheckedCacheFile(_FileBase):
    """numba's index and data files, with every data file made to say what it is.

    numba's index (``.nbi``) maps a key (signature, target, bytecode hash) to a data file
    name, and loads that file's compiled code as is: a data file swapped with another
    function's or signature's, an index entry pointing at the wrong file, or a part build's
    file under its Python entry's name (:class:`KernelPart`), is run as the function asked
    for, and crashed the interpreter (hardening issue 41, item 1). Here a data file holds
    ``(magic, owner, key, digest, payload)``: ``owner`` is the folder below the cache folder,
    the file-name base (module, function, line, build) and the source stamp; ``key`` is the
    index key it was saved under; ``digest`` a BLAKE2b of ``payload``, the pickled compile
    result. :meth:`load` unpickles the payload only when all of them match what was asked
    for (else it raises :class:`_ForeignEntry`, which :class:`RecoveringCache` turns into a
    miss). Cost: one hash of the file's bytes per load (about 1 ms per megabyte)."""

    def __init__(self, cache_path, filename_base, source_stamp, where: str):
        super().__init__(cache_path=cache_path, filename_base=filename_base,
                         source_stamp=source_stamp)
        self._owner = (where, filename_base, source_stamp)

    def save(self, key, data):
        payload = self._dump(data)
        super().save(key, (_ENTRY_MAGIC, self._owner, key,
                           hashlib.blake2b(payload).hexdigest(), payload))

    def load(self, key):
        entry = super().load(key)
        if entry is None:
            return None
        if not (isinstance(entry, tuple) and len(entry) == 5 and entry[0] == _ENTRY_MAGIC):
            raise _ForeignEntry("a data file afsmc did not write")
        _, owner, saved_key, digest, payload = entry
        if owner != self._owner:
            raise _ForeignEntry(f"the entry of {owner[1]}" if isinstance(owner, tuple)
                                and len(owner) == 3 else "an entry of unknown origin")
        if saved_key != key:
            raise _ForeignEntry("the entry of another signature")
        if not isinstance(payload, bytes) or hashlib.blake2b(payload).hexdigest() != digest:
            raise _ForeignEntry("its contents do not match their digest")
        import pickle
        return pickle.loads(payload)


class RecoveringCache(_CacheBase):
    """numba's function cache, located by :class:`_SourceHashLocator`, that treats an
    unreadable entry, or one that is not the function's (:class:`_CheckedCacheFile`), as a
    miss (and removes its index) and a failed write as "not cached"."""

    _impl_class = _Impl

    def __init__(self, py_func):
        super().__init__(py_func)
        where = Path(self._cache_path).relative_to(CACHE_DIR).as_posix()  # type: ignore[arg-type]
        self._cache_file = _CheckedCacheFile(self._cache_path, self._impl.filename_base,
                                             self._impl.locator.get_source_stamp(), where)

    def load_overload(self, sig, target_context):
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:        # noqa: BLE001 - any unreadable entry is a cache miss
            if isinstance(exc, _ForeignEntry):
                notice(f"discarded a compiled-kernel cache entry that is not the one its "
                       f"index names ({exc}; {self._impl.filename_base}.nbi in "
                       f"{self.cache_path}); recompiling")
            else:
                notice(f"discarded an unreadable compiled-kernel cache entry "
                       f"({type(exc).__name__} in {self.cache_path}); recompiling")
            try:
                os.unlink(self._cache_file._index_path)
            except OSError:
                pass
            return None

    def save_overload(self, sig, data):
        try:
            super().save_overload(sig, data)
        except Exception as exc:        # noqa: BLE001 - caching is an optimisation only
            notice(f"could not write the compiled-kernel cache ({type(exc).__name__}: {exc}); "
                   "continuing without it")


class _PythonEntryLocator(_SourceHashLocator):
    """The cache files of a kernel part's Python entry (:class:`KernelPart`): beside the
    part's own, under another name (numba's index does not tell a build with a Python wrapper
    from one without, so the two must not share a file)."""

    def get_disambiguator(self):
        return f"{self._lineno}-py"


class _PythonEntryImpl(_ImplBase):
    _locator_classes = [_PythonEntryLocator]


class PythonEntryCache(RecoveringCache):
    """:class:`RecoveringCache` for the Python entry of a kernel part."""

    _impl_class = _PythonEntryImpl


def _attach_cache(dispatcher: Dispatcher, cache_class: type = RecoveringCache) -> None:
    if CACHE_DIR is None:
        return
    try:
        dispatcher._cache = cache_class(dispatcher.py_func)
    except RuntimeError:                # no locator: no writable folder; compile in memory
        pass
    except (AttributeError, TypeError) as exc:         # numba's internals changed
        degrade("disk cache", f"cannot attach the disk cache ({type(exc).__name__}: {exc}); "
                "compiling without it")


#: The options that leave numba's Python (and C-callable) wrappers out of a compiled function.
NO_WRAPPERS = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}


class KernelPart:
    """A function of the simulation kernel (``njit(forceinline=True)``), in two builds of the
    same code.

    * Called from compiled code, it is its *part* build: compiled without numba's Python and
      C wrappers (:data:`NO_WRAPPERS`), which the kernel, where LLVM inlines it, never uses.
      Numba types the object as that build's dispatcher (``_numba_type_``). Building the
      wrappers of every part cost a first ``afsmc paper`` about 3.5 of its 20 CPU-seconds
      of compilation (BENCHMARKS.md, "Speed 2").
    * Called from Python (a user's ``Controller.step``, a test, the trim's Newton steps), it
      runs its *Python entry*: the same function compiled with the wrappers, built on the
      first such call and disk-cached apart from the part build.

    The methods that give Python a callable or compile one for it (``compile``,
    ``get_overload``, ``overloads``, ``typeof_pyval``) are the Python entry's, so that no
    wrapper-less build reaches Python (calling one would crash the interpreter). Other
    attributes (``py_func``, ``signatures``, ``targetoptions``, ``inspect_asm``...) are the
    part build's: what the kernel was built from."""

    #: Attributes taken from the Python entry (see above).
    PYTHON_SIDE = frozenset({"compile", "get_overload", "overloads", "typeof_pyval"})

    def __init__(self, fn, options: dict) -> None:
        self.part = numba.njit(**options, **NO_WRAPPERS)(fn)
        _attach_cache(self.part)
        self._options = options
        self._entry = None
        functools.update_wrapper(self, fn)

    @property
    def _numba_type_(self):
        return self.part._numba_type_

    @property
    def python_entry(self) -> Dispatcher:
        """The build with the Python wrapper (compiled on its first call)."""
        if self._entry is None:
            self._entry = numba.njit(**self._options)(self.part.py_func)
            _attach_cache(self._entry, PythonEntryCache)
        return self._entry

    def __call__(self, *args, **kwargs):
        return self.python_entry(*args, **kwargs)

    def __getattr__(self, name):
        if name in ("part", "_options", "_entry"):     # not set yet (during unpickling)
            raise AttributeError(name)
        if name in self.PYTHON_SIDE:
            return getattr(self.python_entry, name)
        return getattr(self.part, name)

    def __reduce__(self):
        """By name when the module holds this very object (a package part: unpickled, it is
        that object again); else by value, as numba pickles a dispatcher (a part defined in
        a function, a notebook or ``python -c``)."""
        fn = self.part.py_func
        try:
            if _kernel_part(fn.__module__, fn.__qualname__) is self:
                return _kernel_part, (fn.__module__, fn.__qualname__)
        except (ImportError, AttributeError):
            pass
        return _rebuilt_part, (self.part, self._options)

    def __repr__(self) -> str:
        return f"<afsmc kernel part {self.py_func.__module__}.{self.py_func.__qualname__}>"


def _rebuilt_part(part: Dispatcher, options: dict) -> KernelPart:
    return KernelPart(part.py_func, options)


def _kernel_part(module: str, qualname: str) -> KernelPart:
    import importlib
    found = importlib.import_module(module)
    for name in qualname.split("."):
        found = getattr(found, name)
    return found


#: numba options this module passes on only when numba knows them: ``_nrt`` is undocumented
#: (it turns numba's reference counting off; see afsmc.sim.closed_loop).
_NRT_OPTION = "_nrt"


def nrt_option_supported() -> bool:
    """Whether this numba accepts ``_nrt=False`` (0.68, the version the suite runs on, does)."""
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:
        return False
    return hasattr(CPUTargetOptions, _NRT_OPTION)


#: Measured on the development machine (BENCHMARKS.md, "Speed 2"): the batch kernel with
#: reference counting, relative to without (paper Case 2, CPU time).
NRT_SLOWDOWN = "about 4x slower per step: 0.87 against 3.8 million steps per CPU-second"


def checked_options(options: dict) -> dict:
    """``options`` without the ones this numba does not know (with a notice)."""
    if _NRT_OPTION in options and not nrt_option_supported():
        options = {k: v for k, v in options.items() if k != _NRT_OPTION}
        degrade("kernel without reference counting",
                f"numba {numba.__version__} does not accept the option {_NRT_OPTION}=False; "
                f"the simulation kernel is compiled with reference counting ({NRT_SLOWDOWN})")
    return options


#: The attribute that marks a dispatcher for LLVM's straight-line (SLP) vectoriser
#: (``njit(vectorise=True)``, :func:`mark_vectorised`).
_VECTORISE_MARK = "_afsmc_vectorise"


def is_vectorised(dispatcher) -> bool:
    """Whether ``dispatcher`` is compiled with the SLP vectoriser (:func:`njit`)."""
    return bool(getattr(dispatcher, _VECTORISE_MARK, False))


def mark_vectorised(dispatcher) -> None:
    """Compile ``dispatcher`` (a numba dispatcher) with the SLP vectoriser, where this numba
    lets the setting be changed per compilation (:func:`slp_option_supported`)."""
    if slp_option_supported():
        setattr(dispatcher, _VECTORISE_MARK, True)
    else:
        degrade("vectorised lanes", f"numba {numba.__version__} does not read SLP_VECTORIZE "
                "per compilation; the lockstep kernel is compiled without LLVM's vectoriser")


def slp_option_supported() -> bool:
    """Whether this numba reads its ``SLP_VECTORIZE`` setting each time it optimises a
    library (numba 0.68 builds a pass builder per library, ``CPUCodegen._pass_builder``);
    a numba that builds its pass managers once per process would not see the switch."""
    from numba.core import codegen
    return (hasattr(numba.core.config, "SLP_VECTORIZE")
            and hasattr(codegen.CPUCodegen, "_pass_builder"))


class VectoriseDuringCompile(event.Listener):
    """Switches numba's ``SLP_VECTORIZE`` on while a marked dispatcher (:func:`is_vectorised`)
    is being compiled, and off again for any dispatcher compiled within it (the parts it
    calls, typed on the way): so the kernel's own module, into which LLVM inlines its parts,
    is optimised with the vectoriser, and the parts' separately compiled libraries are not,
    which would carry it into every other kernel that inlines them (helpers numba compiles
    without a dispatcher, within the marked compilation, do get it). numba turns the SLP
    vectoriser off by default for the whole process (LLVM miscompiled some code with it);
    here it is on only for the kernels written for it (lanes of 4-tuples,
    :mod:`afsmc.sim.lanes`), whose results the test suite compares bit for bit with the
    scalar kernel's. Compilation holds numba's compiler lock, so no other compilation sees
    the switch. Each compilation's entry is its event's own, so an end without a start (a
    listener before this one failed) changes nothing."""

    def __init__(self):
        self._stack: list[tuple[int, bool | None]] = []
        self._saved = None

    def _apply(self) -> None:
        on = self._stack[-1][1] if self._stack else None
        numba.core.config.SLP_VECTORIZE = self._saved if on is None else on

    def on_start(self, ev):
        if not self._stack:
            self._saved = numba.core.config.SLP_VECTORIZE
        nested_in_marked = any(on for _, on in self._stack)
        # marked: on; within a marked one: off; else as the process has it (None)
        on = True if is_vectorised(ev.data.get("dispatcher")) else (
            False if nested_in_marked else None)
        self._stack.append((id(ev.data), on))
        self._apply()

    def on_end(self, ev):
        if self._stack and self._stack[-1][0] == id(ev.data):
            self._stack.pop()
            self._apply()


def njit(*args, **options):
    """``numba.njit`` with the package's cache (see the module docstring). Same options as
    numba's, except ``cache``, which this module decides, and three conventions:

    * ``forceinline=True`` marks a part of the simulation kernel: LLVM inlines it into its
      caller (the function is typed once per signature; numba's own IR inlining,
      ``inline="always"``, re-types a copy at every call site and made the kernel's first
      compile take minutes). Such a part is compiled without reference counting
      (``_nrt=False``) whoever calls it first, so the kernel never links a reference-counting
      build of it; it must not allocate. It is a :class:`KernelPart`: compiled code calls a
      build without numba's Python wrapper, Python calls one with it.
    * ``_nrt`` is dropped, with a notice, on a numba that does not know it.
    * ``vectorise=True`` (a kernel, not a part) compiles it with LLVM's SLP vectoriser
      (:class:`VectoriseDuringCompile`; without it where numba lacks the setting)."""
    options.pop("cache", None)
    vectorise = bool(options.pop("vectorise", False))
    part = bool(options.get("forceinline"))
    if part:
        options.setdefault(_NRT_OPTION, False)
    options = checked_options(options)

    def decorate(fn):
        if numba.config.DISABLE_JIT:
            return numba.njit(**options)(fn)            # the function itself
        if part:
            return KernelPart(fn, options)
        compiled = numba.njit(**options)(fn)
        _attach_cache(compiled)
        if vectorise:
            mark_vectorised(compiled)
        return compiled

    if args and callable(args[0]):
        return decorate(args[0])
    return decorate


def _has(path: str) -> bool:
    """Whether the dotted ``path`` (a module, then attributes) exists in this numba."""
    import importlib
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


#: The numba internals (not its public API) the package relies on, each by the names it
#: reads: a missing one is a degraded mode (module docstring).
INTERNALS = {
    "caching": ("numba.core.caching._CacheLocator.ensure_cache_path",
                "numba.core.caching.CompileResultCacheImpl._locator_classes",
                "numba.core.caching.FunctionCache._impl_class",
                "numba.core.caching.IndexDataCacheFile.load",
                "numba.core.caching.IndexDataCacheFile.save",
                "numba.core.caching.IndexDataCacheFile._dump"),
    "nrt option": ("numba.core.cpu.CPUTargetOptions._nrt",),
    "SLP switch": ("numba.core.config.SLP_VECTORIZE",
                   "numba.core.codegen.CPUCodegen._pass_builder"),
    "compile events": ("numba.core.event.Listener", "numba.core.event.register"),
    "array building": ("numba.np.arrayobj.make_array", "numba.np.arrayobj.populate_array",
                       "numba.core.imputils.impl_ret_borrowed", "numba.extending.intrinsic"),
}
#: The feature each internal's absence costs.
DEGRADED_FEATURE_OF = {"caching": "disk cache", "nrt option": "kernel without reference counting",
                       "SLP switch": "vectorised lanes", "compile events": "vectorised lanes",
                       "array building": "fixed-offset views"}


def missing_internals() -> dict[str, str]:
    """The internals of :data:`INTERNALS` this numba lacks.

    Returns
    -------
    dict
        internal -> the names not found (comma-separated); empty on a numba the package knows.
    """
    out = {}
    for name, paths in INTERNALS.items():
        lost = [p for p in paths if not _has(p)]
        if lost:
            out[name] = ", ".join(lost)
    return out


class CompileNotice(event.Listener):
    """Says on stderr that afsmc's compiled code is being compiled (a cache miss: once after
    install, upgrade or edit), so that nobody thinks a first run hung. Not on a terminal: one
    line, once per process, when the first compilation of an afsmc function starts. On a
    terminal: for each outermost compilation that takes longer than ``tick_s``, a line with
    the elapsed seconds, rewritten until it ends, then the time it took. Callees compiled
    inside another compilation add nothing. Listens to numba's ``numba:compile`` events, which
    a cache hit does not send."""

    LINE = ("afsmc: compiling the simulation code (once after install or upgrade; 10-30 s per "
            "controller type)...")

    def __init__(self, stream=None, tick_s: float = 1.0):
        self.stream = stream
        self.tick_s = tick_s
        self._depth = 0
        self._said = False
        self._done: threading.Event | None = None

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    @staticmethod
    def _describe(dispatcher) -> str | None:
        fn = getattr(dispatcher, "py_func", None)
        module = getattr(fn, "__module__", "") or ""
        if not (module == "afsmc" or module.startswith("afsmc.")):
            return None
        name = fn.__qualname__
        return ("the simulation kernel" if name in ("run_batch", "run_lanes")
                else f"{module}.{name}")

    def on_start(self, ev):
        self._depth += 1
        if self._depth != 1:
            return
        what = self._describe(ev.data.get("dispatcher"))
        if what is None:
            return
        out = self._out()
        if _progress_bars():            # a bar owns the terminal's last line: one line, once
            if not self._said:
                self._said = True
                write_line(self.LINE, out)
        elif getattr(out, "isatty", lambda: False)():
            self._done = threading.Event()
            threading.Thread(target=self._tick, args=(out, what, time.perf_counter(),
                                                      self._done), daemon=True).start()
        elif not self._said:
            self._said = True
            write_line(self.LINE, out)

    def _tick(self, out, what, t0, done) -> None:
        shown = False
        while not done.wait(self.tick_s):
            shown = True
            print(f"\rafsmc: compiling {what} (once after install or upgrade)... "
                  f"{time.perf_counter() - t0:.0f} s", end="", file=out, flush=True)
        if shown:
            print(f"\rafsmc: compiled {what} in {time.perf_counter() - t0:.0f} s" + " " * 40,
                  file=out, flush=True)

    def on_end(self, ev):
        self._depth -= 1
        if self._depth == 0 and self._done is not None:
            self._done.set()
            self._done = None


COMPILE_NOTICE = CompileNotice()
event.register("numba:compile", COMPILE_NOTICE)
event.register("numba:compile", VectoriseDuringCompile())
