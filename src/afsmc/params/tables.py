"""The part of a parameter file that every kind of set shares: the header (``schema_version``,
``name``, ``source``), the top-level keys allowed, and coefficient tables of known keys.

Used by :mod:`afsmc.params.vehicle` and :mod:`afsmc.params.sixdof`, each with its own schema
(table -> key -> constraint) and its own checks of the values after.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InputError, read_text_file, short_repr


def shipped_sets(folder: tuple[str, ...]) -> list[str]:
    """Names of the sets shipped in the package folder ``afsmc/params/<folder>``.

    Parameters
    ----------
    folder : tuple of str
        The folder's parts below ``afsmc/params`` (``("data",)``, ``("data", "sixdof")``).

    Returns
    -------
    list of str
        The names (file names without ``.toml``), sorted.
    """
    here = resources.files("afsmc.params").joinpath(*folder)
    return sorted(p.name[:-5] for p in here.iterdir() if p.name.endswith(".toml"))


def read_set(name_or_path, folder: tuple[str, ...], what: str) -> tuple[str, str]:
    """(text, source) of a shipped set by name (from ``folder``, :func:`shipped_sets`) or of
    a TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped name, or a file's path.
    folder : tuple of str
        Where the shipped sets are (:func:`shipped_sets`).
    what : str
        The kind of set, for the message ("parameter set", "6-DOF parameter set").

    Returns
    -------
    (str, str)
        The file's text and its name for messages (``"NAME.toml (shipped)"`` or the path).

    Raises
    ------
    InputError
        For a name that is no shipped set and no existing file (a folder, pipe or device:
        refused by :func:`afsmc.errors.read_text_file`).
    """
    name = str(name_or_path)
    names = shipped_sets(folder)
    if name in names:
        res = resources.files("afsmc.params").joinpath(*folder, f"{name}.toml")
        return res.read_text(encoding="utf-8"), f"{name}.toml (shipped)"
    path = Path(name)
    if not path.exists():
        raise InputError(name, "<file>", f"a shipped {what} ({', '.join(names)}) or an "
                         "existing TOML file", "no such set or file")
    return read_text_file(path), str(path)


def read_tables(raw: dict, source: str, version: int, schema: dict[str, dict[str, str]],
                expect: dict[str, str], defaults: dict[str, float] | None = None) -> dict:
    """The header and the coefficients of the parsed TOML ``raw`` of a parameter file.

    Parameters
    ----------
    raw : dict
        The parsed file.
    source : str
        The file's name, for the messages.
    version : int
        The ``schema_version`` it must state.
    schema : dict
        Table -> key -> constraint name: the coefficients, each in its table.
    expect : dict
        Constraint name -> what a value must be (the message of a missing key).
    defaults : dict, optional
        Key -> default of the optional coefficients (a table of only those may be left out).

    Returns
    -------
    dict
        ``name``, ``source`` and every coefficient by key, as the file gives it (not yet
        converted or checked).

    Raises
    ------
    InputError
        Naming the file and the key: another schema version, a missing or empty name or
        source, an unknown top-level key or coefficient, a missing coefficient, a table that
        is not a table.
    """
    defaults = defaults or {}
    found = raw.get("schema_version")
    if found != version:
        raise InputError(source, "schema_version", f"{version}", short_repr(found))
    data: dict[str, object] = {}
    for meta in ("name", "source"):
        value = raw.get(meta)
        if not isinstance(value, str) or not value:
            raise InputError(source, meta, "a non-empty string", short_repr(value))
        data[meta] = value
    allowed = set(schema) | {"schema_version", "name", "source", "sources"}
    for key in raw:
        if key not in allowed:
            raise InputError(source, key, f"one of {sorted(allowed)}", "an unknown key")
    for table, keys in schema.items():
        section = raw.get(table)
        if section is None and all(k in defaults for k in keys):
            section = {}                         # an optional table left out whole
        if not isinstance(section, dict):
            raise InputError(source, table, "a table of coefficients", short_repr(section))
        for key in section:
            if key not in keys:
                raise InputError(source, f"{table}.{key}", f"one of {sorted(keys)}",
                                 "an unknown key")
        for key in keys:
            if key in section:
                data[key] = section[key]
            elif key in defaults:
                data[key] = defaults[key]
            else:
                raise InputError(source, f"{table}.{key}", expect[keys[key]],
                                 "nothing (missing)")
    return data
