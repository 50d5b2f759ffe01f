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


def read_text_file(path) -> str:
    """The text of a user's input file, or an :class:`InputError` that says why it cannot be
    read: missing, a folder, unreadable, larger than 16 MiB, or not UTF-8 text."""
    from pathlib import Path
    path = Path(path)
    try:
        if path.is_dir():
            raise InputError(str(path), "<file>", "a file", "a folder")
        size = path.stat().st_size
        if size > MAX_INPUT_BYTES:
            raise InputError(str(path), "<file>", f"a text file of at most {MAX_INPUT_BYTES} "
                             "bytes", f"{size} bytes")
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(str(path), "<file>", "a readable file",
                         exc.strerror or type(exc).__name__) from None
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
