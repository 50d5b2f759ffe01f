"""Output folders that are complete or absent, and output files that strict parsers accept.

Every command that writes a folder (``afsmc simulate``, ``afsmc paper``, and the commands built
on them) writes through :func:`output_folder`:

1. Before any work, the target is checked: ``--out`` must be a new folder, an empty one, or a
   previous output of the *same* command (recognised by its ``.afsmc-output.json`` marker);
   the output of another afsmc command is refused unless ``overwrite`` is given (it is then
   replaced, with everything in it). A non-empty folder that afsmc did not write is never
   replaced, whatever ``overwrite`` says (:func:`refuse_foreign`), nor is the home folder, a
   root, the current folder or one of their parents. A file, an unwritable location and a
   disk with less free space than the output needs are refused too.
2. The files are written into a hidden temporary folder beside ``--out``.
3. Only when everything is written is that folder renamed into place (the previous output, if
   any, is moved aside first, put back if the swap fails or is interrupted, and deleted once
   the new one is in place). An error, Ctrl-C or a full disk removes the temporary folder and
   leaves ``--out`` as it was; a SIGKILL can leave a hidden ``.NAME.partial-*`` (or, during the
   swap, ``.NAME.old-*``) folder beside ``--out``, never a mix inside it. Such leftovers older
   than a day are removed by the next run that writes beside them.

JSON is written with :func:`write_json`: non-finite numbers become ``null`` (the data say why,
e.g. a status), so the files parse with any strict JSON parser.
"""
from __future__ import annotations

import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from . import __version__
from .errors import InputError

MARKER = ".afsmc-output.json"
#: Free space asked for beyond a command's own estimate (bytes).
SPACE_MARGIN = 1 * 2**20


def json_safe(obj):
    """``obj`` with every non-finite float replaced by None (recursively through dicts,
    lists and tuples); numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and getattr(obj, "ndim", 0) > 0:           # numpy array
        return json_safe(obj.tolist())
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):   # numpy scalar
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps_json(obj) -> str:
    """Strict JSON text (no NaN / Infinity tokens) of ``obj``, see :func:`json_safe`."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def write_json(path: Path, obj) -> Path:
    path.write_text(dumps_json(obj) + "\n")
    return path


_COMMAND_LINE: list[str | None] = [None]


def set_command_line(argv: list[str]) -> None:
    """Record the command line being run (the CLI does, once), for the manifests."""
    import shlex
    _COMMAND_LINE[0] = shlex.join(["afsmc", *argv])


def command_line() -> str | None:
    """The ``afsmc ...`` command line being run, or None outside the CLI."""
    return _COMMAND_LINE[0]


#: The libraries a result depends on: (module, distribution).
LIBRARIES = (("numpy", "numpy"), ("scipy", "scipy"), ("numba", "numba"), ("pyarrow", "pyarrow"),
             ("pydantic", "pydantic"))


def library_versions() -> dict[str, str]:
    """The versions of Python and of the libraries a result depends on (for manifests): a
    library's ``__version__`` when it is imported, else its installed distribution's version
    (a manifest of the paper's runs does not import pyarrow to name it)."""
    import importlib.metadata
    out = {"python": platform.python_version()}
    for module, dist in LIBRARIES:
        loaded = sys.modules.get(module)
        if loaded is None:
            try:
                out[module] = importlib.metadata.version(dist)
                continue
            except importlib.metadata.PackageNotFoundError:   # importable, no metadata
                loaded = importlib.import_module(module)
        out[module] = loaded.__version__
    return out


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary name beside ``path``, fsync, rename: ``path`` is the old
    file or the new one, never a part of it."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def short_number(x) -> str:
    """A number in a Markdown table: 4 significant digits; "n/a" for None or non-finite."""
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.4g}"


def format_number(x: float) -> str:
    """A CSV cell: 12 significant digits, exact for what they show, never ``inf`` for a
    finite number; non-finite values are an empty cell."""
    return f"{x + 0.0:.12g}" if math.isfinite(x) else ""    # + 0.0: no "-0"


def _marker_command(folder: Path) -> str | None:
    try:
        return str(json.loads((folder / MARKER).read_text())["command"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_target(out: Path, command: str, overwrite: bool, need_bytes: int = 0) -> Path:
    """Refuse an ``--out`` that cannot receive this command's output (module docstring);
    returns the resolved target. Creates missing parent folders."""
    try:
        return _check_target(out, command, overwrite, need_bytes)
    except OSError as exc:                  # e.g. a parent folder we may not even look into
        raise InputError(f"--out {out}", "", "a location where a folder can be written",
                         f"{exc.filename or out}: {exc.strerror or type(exc).__name__}") from None


def _home() -> Path | None:
    try:
        return Path.home().resolve()
    except (RuntimeError, KeyError, OSError):        # no home folder known
        return None


def refuse_foreign(target: Path, opt: str, ours: bool) -> None:
    """Refuse, whatever ``--overwrite`` says, to replace a folder that must never be removed:
    a filesystem root, the home folder or one of its parents, or a non-empty folder that is not
    an afsmc output (``ours`` False: no marker).

    Parameters
    ----------
    target : Path
        The absolute ``--out`` folder.
    opt : str
        The option as the user gave it, for the message (``--out DIR``).
    ours : bool
        Whether the folder holds an afsmc output's marker.

    Raises
    ------
    InputError
        Naming the folder and why it is never replaced.
    """
    _refuse_root_or_home(target, opt)
    _refuse_unmarked(target, opt, ours)


def _refuse_unmarked(target: Path, opt: str, ours: bool) -> None:
    if target.is_dir() and not ours and any(target.iterdir()):
        raise InputError(opt, "", "a new or empty folder, or a previous afsmc output",
                         "a non-empty folder that afsmc did not write (never replaced, even "
                         "with --overwrite: empty it yourself or choose another --out)")


def _refuse_root_or_home(target: Path, opt: str) -> None:
    resolved = target.resolve()
    home = _home()
    if resolved == Path(resolved.anchor):
        raise InputError(opt, "", "a folder other than a filesystem root", "a root folder")
    if home is not None and (resolved == home or resolved in home.parents):
        raise InputError(opt, "", "a folder other than the home folder and its parents (write "
                         "into a new subfolder)", "the home folder" if resolved == home
                         else "a parent of the home folder")


def _check_target(out: Path, command: str, overwrite: bool, need_bytes: int) -> Path:
    key = ""
    opt = f"--out {out}"
    target = Path(os.path.abspath(out))
    resolved = target.resolve()              # through symlinks, for the checks that follow
    _refuse_root_or_home(target, opt)
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise InputError(opt, key, "a folder other than the current one or its parents",
                         "the current folder" if resolved == cwd else "a parent of it")
    if target.exists() and not target.is_dir():
        raise InputError(opt, key, f"a folder (new, or a previous output of afsmc "
                         f"{command})", "an existing file")
    if target.is_dir() and (os.path.ismount(target) or target.is_symlink()):
        raise InputError(opt, key, "a folder that can be replaced by renaming (write into a "
                         "subfolder of it)", "a mount point" if os.path.ismount(target)
                         else "a symbolic link")
    previous = _marker_command(target) if target.is_dir() else None
    _refuse_unmarked(target, opt, previous is not None)     # root and home: checked above
    if target.is_dir() and any(target.iterdir()) and previous != command and not overwrite:
        raise InputError(opt, key, f"a new or empty folder, or a previous output of "
                         f"'afsmc {command}' (or pass --overwrite to replace it and all it "
                         "holds)", f"the output of 'afsmc {previous}'")
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=parent).close()
    except OSError as exc:
        raise InputError(opt, key, "a location where a folder can be written",
                         f"{parent}: {exc.strerror or type(exc).__name__}") from None
    free = shutil.disk_usage(parent).free
    if free < need_bytes + SPACE_MARGIN:
        raise InputError(opt, key, f"at least {(need_bytes + SPACE_MARGIN) / 2**20:.1f} "
                         f"MiB free on its disk", f"{free / 2**20:.1f} MiB free")
    return target


def print_written(out: Path, names) -> None:
    """List the files ``names`` written into the folder ``out`` (the commands' last lines)."""
    print("wrote:")
    for name in names:
        print(f"  {Path(out) / name}")


@contextmanager
def output_folder(out: Path, command: str, overwrite: bool = False,
                  need_bytes: int = 0) -> Iterator[Path]:
    """Check ``out`` now, yield a temporary folder to write into, and move it into place when
    the block completes (see the module docstring). On any exception nothing is changed."""
    target = check_target(Path(out), command, overwrite, need_bytes)
    _remove_leftovers(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)                # mkdtemp makes it private (0700)
    try:
        yield tmp
        write_json(tmp / MARKER, {"command": command, "afsmc": __version__,
                                  "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        _move_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _remove_leftovers(target: Path, older_than_s: float = 86400.0) -> None:
    """Delete ``.NAME.partial-*`` / ``.NAME.old-*`` folders a killed run left beside target."""
    now = time.time()
    for pattern in (f".{target.name}.partial-*", f".{target.name}.old-*"):
        for p in target.parent.glob(pattern):
            try:
                if p.is_dir() and not p.is_symlink() and now - p.stat().st_mtime > older_than_s:
                    shutil.rmtree(p, ignore_errors=True)
            except OSError:
                pass


def _move_into_place(tmp: Path, target: Path) -> None:
    """Rename tmp to target; a previous target is moved aside, restored if the swap fails or
    is interrupted, and deleted only once the new one is in place."""
    if not target.exists():
        os.replace(tmp, target)
        return
    aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    old = aside / target.name
    os.replace(target, old)
    try:
        os.replace(tmp, target)
    except BaseException:
        try:
            os.replace(old, target)
        except OSError as exc:
            raise OSError(exc.errno, f"could not put the previous output back; it is in "
                          f"{old}") from exc
        shutil.rmtree(aside, ignore_errors=True)
        raise
    shutil.rmtree(aside, ignore_errors=True)
