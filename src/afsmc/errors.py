"""Errors raised for user mistakes: each names the file, the key, what was expected and found.

The CLI turns an :class:`InputError` into a one-paragraph message and exit status 2, never a
traceback. Design functions raise :class:`DesignError` when a requested design is impossible
(for example a sliding surface whose poles are not in the open left half-plane).
"""
from __future__ import annotations


class InputError(ValueError):
    """A user-supplied file or value was refused.

    Parameters
    ----------
    source : str
        The file (or ``"<argument>"`` for a value passed in code).
    key : str
        The dotted key inside the file, e.g. ``"rigid_body.mass"`` ("" when the source is a
        command-line option such as ``--out DIR``).
    expected : str
        What was allowed.
    found : str
        What was there.
    """

    def __init__(self, source: str, key: str, expected: str, found: str):
        self.source, self.key, self.expected, self.found = source, key, expected, found
        where = f"{source}: key '{key}'" if key else source
        super().__init__(f"{where}: expected {expected}, found {found}")


class DesignError(ValueError):
    """A design request cannot be met (message says which quantity and why)."""


#: Largest input text file read (scenario, parameter set, profile CSV): 16 MiB.
MAX_INPUT_BYTES = 16 * 1024 * 1024


def short_repr(value, limit: int = 120) -> str:
    """``repr(value)``, shortened to ``limit`` characters for an error message."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 20]}... ({len(text)} characters)"


def is_finite_number(value) -> bool:
    """Whether ``value`` is a real number (not a bool) that is finite as a float: an integer
    beyond the float range (a TOML ``10**400``) is not.

    Parameters
    ----------
    value : object

    Returns
    -------
    bool
    """
    import math
    import numbers
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _kind_of(mode: int) -> str:
    import stat
    kinds = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
             (stat.S_ISDIR, "a folder"))
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def read_input_bytes(path) -> bytes:
    """The bytes of a user's input file, or an :class:`InputError` that says why it cannot be
    read: missing, not a regular file (a folder, a named pipe, a device such as
    ``/dev/zero``, a socket: refused before anything is read, so nothing hangs or fills
    memory), unreadable, or larger than ``MAX_INPUT_BYTES``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    bytes
    """
    import os
    import stat
    from pathlib import Path
    path = Path(path)
    try:
        st = os.stat(path)                           # through links, as open() would go
        if not stat.S_ISREG(st.st_mode):
            raise InputError(str(path), "<file>", "a regular file", _kind_of(st.st_mode))
        if st.st_size > MAX_INPUT_BYTES:
            raise InputError(str(path), "<file>", f"a text file of at most {MAX_INPUT_BYTES} "
                             "bytes", f"{st.st_size} bytes")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):     # swapped after the stat
                raise InputError(str(path), "<file>", "a regular file", "not a regular file")
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        raise InputError(str(path), "<file>", "a readable file",
                         exc.strerror or type(exc).__name__) from None
    if len(data) > MAX_INPUT_BYTES:                  # grew after the stat
        raise InputError(str(path), "<file>", f"a text file of at most {MAX_INPUT_BYTES} "
                         "bytes", f"more than {MAX_INPUT_BYTES} bytes")
    return data


def read_text_file(path) -> str:
    """The text of a user's input file, or an :class:`InputError` that says why it cannot be
    read: missing, not a regular file, unreadable, larger than 16 MiB
    (:func:`read_input_bytes`), or not UTF-8 text.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    str
    """
    data = read_input_bytes(path)
    try:
        return data.decode("utf-8-sig")             # a byte-order mark, as spreadsheets write
    except UnicodeDecodeError as exc:
        raise InputError(str(path), "<file>", "UTF-8 text",
                         f"a byte that is not UTF-8 at offset {exc.start}") from None


def parse_toml(text: str, source: str) -> dict:
    """The TOML document in ``text``, or an InputError naming ``source``: a syntax error, or
    nesting deeper than the parser's recursion allows."""
    import tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, "<file>", "valid TOML", f"a syntax error ({exc})") from None
    except RecursionError:
        raise InputError(source, "<file>", "TOML nested at most a few hundred levels deep",
                         "deeper nesting") from None
