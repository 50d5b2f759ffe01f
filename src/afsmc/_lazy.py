"""What the package's import runs first: lazy package exports, and the program's Ctrl-C.

* Lazy package exports (PEP 562): a package's names are imported from their submodules on
  first use, so that ``import afsmc.campaign.commands`` (what ``afsmc --help`` needs) does not
  import SciPy, numba and pandas through the package's ``__init__``.
* The ``afsmc`` program's Ctrl-C before and after its command (hardening issue 41, item 2).
  The first statement of ``afsmc/__init__.py`` takes Ctrl-C on a first guess from
  ``sys.argv``, then calls :func:`program_start`, which decides: when this process is the
  ``afsmc`` program (the console script, ``python -m afsmc``, ``python -m afsmc.cli``), a
  SIGINT from then on ends it at once with status 130 and one line on stderr, never a
  traceback from inside an import; in any other process (a library user, a test) Ctrl-C is
  Python's again. :func:`afsmc.cli.main` turns Ctrl-C into ``KeyboardInterrupt`` while its
  command runs (so that output folders are cleaned up) and back when it returns. Before the
  interpreter runs that first statement (its start-up, ``site``, the console script's
  ``import re``: 10-70 ms on a loaded machine) a SIGINT is the interpreter's own, which no
  package code can reach.
"""
from __future__ import annotations

# Only modules the interpreter has loaded before ``site`` ends, and the built-in ``_signal``
# (``signal`` imports ``enum``: milliseconds in which a Ctrl-C would be a traceback).
import _signal
import os
import sys

#: The exit status of an interrupted program (128 + SIGINT, what a shell reports).
INTERRUPTED_STATUS = 130
#: ``python -m`` targets that are the ``afsmc`` program.
PROGRAM_MODULES = ("afsmc", "afsmc.__main__", "afsmc.cli")
#: Names of the console script (``pip``'s launchers on POSIX and Windows).
PROGRAM_SCRIPTS = ("afsmc", "afsmc.exe", "afsmc-script.py", "afsmc-script.pyw")


def lazy_exports(package: str, exports: dict[str, str]) -> tuple:
    """``(__getattr__, __dir__)`` for ``package`` whose public names live in submodules:
    ``exports`` maps each name to its submodule (relative, e.g. ``"plan"``)."""

    import importlib

    def __getattr__(name: str):
        try:
            module = exports[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f".{module}", package), name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(importlib.import_module(package))) | set(exports))

    return __getattr__, __dir__


def _dash_m_target(orig_argv: list[str]) -> str | None:
    """The module of ``python [options] -m MODULE``, from the interpreter's own command line
    (None: not a ``-m`` run, or options this reader does not know)."""
    args = iter(orig_argv[1:])
    for arg in args:
        if arg in ("-W", "-X"):                      # an option with a separate value
            next(args, None)
            continue
        if not arg.startswith("-") or arg.startswith("--") or arg == "-":
            return None                              # a script, a long option, stdin
        flags = arg[1:]
        for i, flag in enumerate(flags):
            if flag == "m":
                return flags[i + 1:] or next(args, None)
            if flag in "cWX":                        # the rest of the word is their value
                return None
    return None


def is_program() -> bool:
    """Whether this process is the ``afsmc`` program (not a library user's process).

    Returns
    -------
    bool
        True for the console script and for ``python -m afsmc`` / ``python -m afsmc.cli``
        (while ``-m`` imports the package, ``sys.argv[0]`` is ``"-m"``; the interpreter's
        ``sys.orig_argv`` names the module).
    """
    argv0 = sys.argv[0] if sys.argv else ""
    if argv0 == "-m":
        return _dash_m_target(list(getattr(sys, "orig_argv", []))) in PROGRAM_MODULES
    return os.path.basename(argv0) in PROGRAM_SCRIPTS


def _exit_interrupted(signum, frame) -> None:
    """SIGINT outside a command: end the program now, status 130, one line, no traceback."""
    try:
        os.write(2, b"afsmc: interrupted\n")
    except OSError:
        pass
    os._exit(INTERRUPTED_STATUS)


#: The mark of the handlers that end the program on SIGINT (this module's, and the first
#: guess ``afsmc/__init__.py`` installs before this module is loaded).
_exit_interrupted.afsmc_exits = True


def exit_on_interrupt() -> None:
    """From now on a SIGINT ends the process with status 130 (:data:`INTERRUPTED_STATUS`),
    without unwinding: for the program's phases that have nothing to clean up (its imports,
    its exit). Only in the main thread (elsewhere ``signal`` cannot be set: nothing done)."""
    try:
        _signal.signal(_signal.SIGINT, _exit_interrupted)
    except ValueError:                               # not the main thread
        pass


def exits_on_interrupt() -> bool:
    """Whether :func:`exit_on_interrupt` is in force (the program's phases outside a command).

    Returns
    -------
    bool
        True when SIGINT's handler is the one :func:`exit_on_interrupt` installs.
    """
    return getattr(_signal.getsignal(_signal.SIGINT), "afsmc_exits", False) is True


def program_start() -> None:
    """What ``import afsmc`` runs first: :func:`exit_on_interrupt` when this process is the
    ``afsmc`` program (:func:`is_program`); otherwise Python's own Ctrl-C again, if
    ``afsmc/__init__.py``'s first guess had taken it."""
    if is_program():
        exit_on_interrupt()
    elif exits_on_interrupt():
        _signal.signal(_signal.SIGINT, _signal.default_int_handler)
