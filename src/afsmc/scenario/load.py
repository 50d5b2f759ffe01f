"""Reading scenario files: TOML -> :class:`ScenarioSpec`, every mistake an InputError."""
from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from ..errors import InputError, parse_toml, read_text_file, short_repr
from .controller_specs import CONTROLLER_TYPES
from .schema import MISSION_TYPES, ScenarioSpec
from .shipped import scenario_path




def load_scenario(name_or_path: str | Path) -> tuple[ScenarioSpec, Path]:
    """Parse and validate; returns the spec and the folder that relative paths refer to.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        The name of a shipped scenario (:func:`afsmc.scenario.shipped_scenarios`) or the
        path of a scenario TOML file.

    Returns
    -------
    spec : ScenarioSpec
        The validated scenario.
    folder : pathlib.Path
        The folder of the file, that its relative paths (``plant.parameters``,
        ``mission.profile_csv``) refer to.

    Raises
    ------
    InputError
        If there is no such file or shipped scenario, or the file cannot be read, parsed or
        validated, naming the file and the key.
    """
    path = scenario_path(name_or_path)
    raw = parse_toml(read_text_file(path), str(path))
    return validate_scenario(raw, str(path)), path.parent


def validate_scenario(raw: dict, source: str) -> ScenarioSpec:
    """A parsed scenario document -> :class:`ScenarioSpec`, or an InputError naming
    ``source`` and the key."""
    try:
        return ScenarioSpec.model_validate(raw)
    except ValidationError as exc:
        raise _input_error(source, exc) from None
    except RecursionError:
        raise InputError(source, "<file>", "values nested at most a few hundred levels deep",
                         "deeper nesting") from None


def _input_error(source: str, exc: ValidationError) -> InputError:
    err = exc.errors()[0]
    loc = []
    tag_dropped = False
    for part in map(str, err["loc"]):
        # drop pydantic's markers: dict keys' "[key]" and the mission union's tag
        if part == "[key]" or part.endswith("Mission") or (loc == ["mission"] and
                                                           part in MISSION_TYPES):
            continue
        if part in CONTROLLER_TYPES and not tag_dropped and (loc == ["controller"] or (
                len(loc) == 2 and loc[0] == "controllers")):
            tag_dropped = True                 # the controller union's tag (once: the
            continue                           # AFSMC's [controller.afsmc] follows it)
        loc.append(part)
    return error_at(source, ".".join(loc) or "<top level>", err, "docs/scenarios.md")


def error_at(source: str, key: str, err: dict, docs: str) -> InputError:
    """The InputError of one pydantic error ``err`` located at the dotted ``key`` of the file
    ``source`` (a missing key, an unknown key (see ``docs``), or a refused value with its TOML
    type)."""
    kind = err["type"]
    if kind == "missing":
        return InputError(source, key, "a value (required key)", "nothing (missing)")
    if kind == "extra_forbidden":
        return InputError(source, key, f"one of the documented keys ({docs})",
                          "an unknown key")
    expected = err["msg"].removeprefix("Value error, ").removeprefix("Input should be ")
    value = err.get("input")
    found = (f"a table with keys {short_repr(sorted(value))}" if isinstance(value, dict)
             else "nothing (missing)" if value is None      # TOML has no null: a key left out
             else f"{short_repr(value)} ({_toml_type(value)})")
    return InputError(source, key, expected, found)


def _toml_type(value) -> str:
    """The TOML type of a parsed value, for "found ..." in messages."""
    kinds = ((bool, "a boolean"), (int, "an integer"), (float, "a float"), (str, "a string"),
             (list, "an array"), (dict, "a table"))
    return next((name for cls, name in kinds if isinstance(value, cls)), type(value).__name__)
