"""Gain overlays: a TOML file of ``[controllers.NAME]`` tables laid over a scenario.

An overlay is what ``afsmc tune`` writes (``best.toml``) and what ``simulate``, ``compare``,
``design`` and ``campaign`` accept as ``--gains FILE``. It holds only ``[controllers.NAME]``
tables, each a whole controller table as a scenario's ``[controllers]`` entry would be (type,
period, anti_windup and the type's keys; docs/scenarios.md). Laid over a scenario document:

* each table becomes the scenario's ``[controllers.NAME]`` (replacing one the file had), so
  ``compare`` and campaigns fly it for NAME;
* when the scenario's own ``[controller]`` is of a type the overlay holds, that table replaces
  ``[controller]`` too, so ``simulate`` and ``design`` fly the overlay's gains.

Every table is validated when the overlay is read (file, key, expected, found), and again
with the scenario it is laid on (a period that is not a multiple of that scenario's dt is
refused there, naming both files).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from pydantic import TypeAdapter, ValidationError

from ..errors import InputError, parse_toml, read_text_file
from .controller_specs import CONTROLLER_TYPES, ControllerSpec
from .load import error_at

#: The ``--gains`` option's help, for every command that takes it.
#: Top-level keys an overlay may have besides ``[controllers]``.
_HEADER_KEYS = ("schema_version",)


@dataclass(frozen=True)
class Gains:
    """The controller tables of an overlay file, by controller type (validated).

    Read one with :func:`load_gains`; lay it over a scenario document with :func:`apply_gains`
    (or :meth:`afsmc.scenario.Scenario.load`).

    Parameters
    ----------
    source : str
        The overlay file, for messages (and the scenario's ``source``: "... with gains FILE").
    tables : dict
        Controller type -> its whole ``[controllers.NAME]`` table (a dict with ``type`` set
        to NAME), each validated as a controller table.
    """

    source: str
    tables: dict

    @property
    def names(self) -> list[str]:
        """The controller types the overlay holds, in the file's order."""
        return list(self.tables)


def parse_gains(raw: dict, source: str) -> Gains:
    """A parsed overlay document -> :class:`Gains`, or an InputError naming ``source``."""
    extra = sorted(set(raw) - {"controllers", *_HEADER_KEYS})
    if extra:
        raise InputError(source, extra[0], "only [controllers.NAME] tables (a gains overlay, "
                         "docs/scenarios.md)", "an unknown key")
    if raw.get("schema_version", 1) != 1:
        raise InputError(source, "schema_version", "1", repr(raw["schema_version"]))
    tables = raw.get("controllers")
    if not isinstance(tables, dict) or not tables:
        raise InputError(source, "controllers", "at least one [controllers.NAME] table",
                         "none" if tables is None else repr(tables)[:80])
    out = {}
    for name, table in tables.items():
        key = f"controllers.{name}"
        if name not in CONTROLLER_TYPES:
            raise InputError(source, key, "a controller type (" + ", ".join(CONTROLLER_TYPES) +
                             ")", repr(name))
        if not isinstance(table, dict):
            raise InputError(source, key, "a table", repr(table)[:80])
        if table.get("type", name) != name:
            raise InputError(source, f"{key}.type", f"'{name}' (the table's name)",
                             repr(table["type"]))
        table = {"type": name, **table}
        try:
            TypeAdapter(ControllerSpec).validate_python(table)
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = [str(p) for p in err["loc"]]
            if loc and loc[0] == name:            # the discriminated union's tag
                loc = loc[1:]
            raise error_at(source, ".".join([key, *loc]), err, "docs/scenarios.md") from None
        out[name] = table
    return Gains(source, out)


def load_gains(path: str | Path) -> Gains:
    """Read and validate an overlay file.

    Parameters
    ----------
    path : str or pathlib.Path
        The overlay TOML file (e.g. the ``best.toml`` that ``afsmc tune`` writes).

    Returns
    -------
    Gains
        Its ``[controllers.NAME]`` tables, ``source`` the path.

    Raises
    ------
    InputError
        Naming the file and the key: the file cannot be read or parsed, has a key other than
        ``schema_version`` and ``[controllers]``, no table, a NAME that is not a controller
        type, or a table that is not a valid controller table.
    """
    raw = parse_toml(read_text_file(path), str(path))
    return parse_gains(raw, str(path))


def gains_option(path: str | Path | None) -> Gains | None:
    """The overlay of a ``--gains`` option (None when not given)."""
    return load_gains(path) if path else None


def apply_gains(raw: dict, gains: Gains | None) -> dict:
    """A copy of the scenario document ``raw`` with ``gains`` laid over it (module
    docstring); ``raw`` itself is unchanged.

    Parameters
    ----------
    raw : dict
        A parsed scenario document (not yet validated).
    gains : Gains or None
        The overlay; None: nothing is laid over.

    Returns
    -------
    dict
        A deep copy of ``raw`` in which each of the overlay's tables is the
        ``[controllers.NAME]`` entry, and is ``[controller]`` too when that is of NAME's type.
    """
    out = copy.deepcopy(raw)
    if gains is None:
        return out
    tables = out.get("controllers")
    if not isinstance(tables, dict):
        tables = out["controllers"] = {}
    for name, table in gains.tables.items():
        tables[name] = copy.deepcopy(table)
    own = out.get("controller")
    if isinstance(own, dict) and own.get("type") in gains.tables:
        out["controller"] = copy.deepcopy(gains.tables[own["type"]])
    return out
