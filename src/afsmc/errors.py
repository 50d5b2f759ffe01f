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
        The dotted key inside the file, e.g. ``"rigid_body.mass"``.
    expected : str
        What was allowed.
    found : str
        What was there.
    """

    def __init__(self, source: str, key: str, expected: str, found: str):
        self.source, self.key, self.expected, self.found = source, key, expected, found
        super().__init__(f"{source}: key '{key}': expected {expected}, found {found}")


class DesignError(ValueError):
    """A design request cannot be met (message says which quantity and why)."""
