"""Search spaces: which keys of a controller table a tuning varies, within which bounds.

A parameter is a key of the controller table by its dotted path inside it (``K_star``,
``afsmc.k3``, ``Kp_z``), or a list key (``poles``, ``Q``) whose every value is searched
within the same bounds. Gains are searched on a log scale; a negative range (sliding-mode
poles, K_star) on the log of its magnitude. The shipped spaces are below; a campaign file's
``[tuning.space.NAME]`` overrides bounds, adds keys, or leaves one out (docs/tuning.md).

A candidate is applied to the controller table the campaign would otherwise fly for that
controller (:meth:`afsmc.scenario.Scenario.controller_table`), and is built like any
scenario's table: a design the scenario refuses (a sliding pole in the right half-plane,
super-twisting gains that fail condition ST-1, weights without a stabilising Riccati
solution) is an invalid candidate, pruned with that message as its reason.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

from ..errors import InputError
from .spec import TuningSpec

_POLES = {"low": -3.0, "high": -0.1, "log": True}
_K_STAR = {"low": -5.0, "high": -0.05, "log": True}
#: The shipped search spaces, by controller type: key -> bounds and scale.
DEFAULT_SPACES: dict[str, dict[str, dict]] = {
    "afsmc": {"poles": _POLES, "K_star": _K_STAR,
              "afsmc.k3": {"low": 0.05, "high": 50.0, "log": True},
              "afsmc.tau_sdot": {"low": 0.01, "high": 1.0, "log": True}},
    "smc": {"poles": _POLES, "K_star": _K_STAR,
            "rho": {"low": 0.01, "high": 10.0, "log": True},
            "sigma": {"low": 0.01, "high": 10.0, "log": True}},
    "bl_smc": {"poles": _POLES, "K_star": _K_STAR,
               "rho": {"low": 0.01, "high": 10.0, "log": True},
               "phi": {"low": 0.01, "high": 5.0, "log": True}},
    "stsmc": {"poles": _POLES, "K_star": _K_STAR,
              "L_fin": {"low": 0.001, "high": 1.0, "log": True}},
    "pid": {"Kp_z": {"low": 0.02, "high": 2.0, "log": True},
            "T_z": {"low": 1.0, "high": 200.0, "log": True},
            "w_theta": {"low": 0.2, "high": 5.0, "log": True},
            "zeta": {"low": 0.3, "high": 1.5, "log": False},
            "theta_max_deg": {"low": 10.0, "high": 45.0, "log": False}},
    "lqr": {"Q": {"low": 1e-4, "high": 1e4, "log": True}},
    "lqi": {"Q": {"low": 1e-4, "high": 1e4, "log": True}},
    "adrc": {"w_cz": {"low": 0.05, "high": 2.0, "log": True},
             "w_oz": {"low": 0.2, "high": 10.0, "log": True},
             "w_c": {"low": 0.3, "high": 10.0, "log": True},
             "w_o": {"low": 1.0, "high": 40.0, "log": True}},
}
#: Keys that exclude each other in a sliding-mode table: searching one drops the other.
_ALTERNATIVES = {"poles": "C1", "C1": "poles"}


@dataclass(frozen=True)
class Param:
    """One searched key: ``size`` values (1 for a scalar) each in [low, high].

    Attributes
    ----------
    key : str
        The key's dotted path in the controller table (``K_star``, ``afsmc.k3``).
    low, high : float
        The bounds of each value.
    log : bool
        Searched on a log scale (of the magnitude, for a negative range).
    size : int
        The number of values (1 for a scalar).
    is_list : bool
        The key holds a list of numbers (``poles``, ``C1``, an LQR's ``Q``).
    """

    key: str
    low: float
    high: float
    log: bool
    size: int = 1
    is_list: bool = False

    def names(self) -> list[str]:
        """The parameter names: ``key``, or ``key[0]``, ``key[1]``, ... .

        Returns
        -------
        list of str
            One name per value.
        """
        if not self.is_list:
            return [self.key]
        return [f"{self.key}[{j}]" for j in range(self.size)]

    @property
    def on_magnitude(self) -> bool:
        """A negative range on a log scale: the sampler searches the log of the magnitude."""
        return self.log and self.high < 0

    def sampler_name(self, name: str) -> str:
        """The sampler's name for value ``name``: "poles[0] magnitude" when on_magnitude.

        Parameters
        ----------
        name : str
            One of :meth:`names`.

        Returns
        -------
        str
            ``name``, or ``"<name> magnitude"`` when :attr:`on_magnitude`.
        """
        return f"{name} magnitude" if self.on_magnitude else name


def _is_list(key: str, name: str) -> bool:
    """Whether ``key`` of controller type ``name`` holds a list of numbers."""
    return key in ("poles", "C1") or (key == "Q" and name in ("lqr", "lqi"))


def _list_size(key: str, name: str, table: dict) -> int:
    if key in ("poles", "C1"):
        return 4 if table.get("integral_action") else 3
    if key == "Q" and name in ("lqr", "lqi"):
        return 5 if name == "lqi" else 4
    return 1


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _get(table: dict, key: str):
    node = table
    for part in key.split("."):
        if not isinstance(node, dict):
            return None
        node = node.get(part)
    return node


def search_space(name: str, table: dict, tuning: TuningSpec, source: str) -> list[Param]:
    """The parameters tuned for controller ``name`` (its base ``table``): the shipped space
    with the file's ``[tuning.space.NAME]`` laid over it; InputError for a bad entry.

    Parameters
    ----------
    name : str
        The controller type.
    table : dict
        Its base controller table (the sizes of list keys depend on it).
    tuning : TuningSpec
        The ``[tuning]`` table (its ``space``).
    source : str
        The campaign file, named in errors.

    Returns
    -------
    list of Param
        The searched keys.

    Raises
    ------
    InputError
        For a bad entry, no key left to search, or two keys that define the same surface.
    """
    shipped = DEFAULT_SPACES.get(name, {})    # a law added without a space: the file's only
    merged = {k: dict(v) for k, v in shipped.items()}
    for key, p in tuning.space.get(name, {}).items():
        where = f"tuning.space.{name}.{key}"
        if not p.search:
            if key not in merged:
                raise InputError(source, where, "search = false only for a key of the shipped "
                                 f"space of {name} ({', '.join(shipped) or 'none'})", key)
            del merged[key]
            continue
        entry = merged.get(key, {})
        for field in ("low", "high", "log"):
            value = getattr(p, field)
            if value is not None:
                entry[field] = value
        if "low" not in entry or "high" not in entry:
            raise InputError(source, where, "low and high (a key the shipped space does not "
                             "have needs both)", "missing")
        entry.setdefault("log", False)
        merged[key] = entry
    if not merged:
        raise InputError(source, f"tuning.space.{name}", "at least one key to search (a "
                         "[tuning.space.NAME.KEY] table with low and high)",
                         "every key left out" if shipped else f"{name} ships no search space")
    for key, other in _ALTERNATIVES.items():
        if key in merged and other in merged:
            added = key if key not in shipped else other
            kept = other if added == key else key
            raise InputError(source, f"tuning.space.{name}.{added}", f"{added} or {kept}, not "
                             f"both (they define the same surface: set [tuning.space.{name}."
                             f"{kept}] search = false)", "both searched")
    params = []
    for key, e in merged.items():
        where = f"tuning.space.{name}.{key}"
        low, high, log = float(e["low"]), float(e["high"]), bool(e["log"])
        if not low < high:
            raise InputError(source, where, "low < high", f"low = {low:g}, high = {high:g}")
        if log and not (low > 0 or high < 0):
            raise InputError(source, where, "bounds of one sign, not 0, for log = true",
                             f"[{low:g}, {high:g}]")
        param = Param(key, low, high, log, _list_size(key, name, table),
                      _is_list(key, name))
        _check_key(name, param, table, source, where)
        params.append(param)
    return params


def _check_key(name: str, param: Param, table: dict, source: str, where: str) -> None:
    """The key must be a numeric key (or list of numbers) of the controller type's table:
    the table is validated with distinct values inside the bounds; an unknown key or one
    that does not take numbers is refused (a value a design refuses is left to the trials,
    which prune it with its reason)."""
    from pydantic import TypeAdapter, ValidationError
    from ..scenario.controller_specs import ControllerSpec
    current = _get(table, param.key)
    values = current if isinstance(current, list) else [current]
    if current is not None and not all(_is_number(v) for v in values):
        raise InputError(source, where, "a key of the controller table that takes numbers",
                         f"{param.key} = {current!r}")
    probe = {n: param.low + (param.high - param.low) * (j + 1) / (param.size + 1)
             for j, n in enumerate(param.names())}
    try:
        TypeAdapter(ControllerSpec).validate_python(apply_values(table, [param], probe))
    except ValidationError as exc:
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"][1:])        # drop the union's tag
            if not (loc == param.key or loc.startswith(param.key + ".")
                    or param.key.startswith(loc + ".")):
                continue
            if err["type"] == "extra_forbidden":
                raise InputError(source, where, f"a key of the {name} controller table "
                                 "(docs/scenarios.md)", "a key the table does not have"
                                 ) from None
            if err["type"].endswith("_type") or err["type"] == "literal_error":
                raise InputError(source, where, "a key of the controller table that takes "
                                 f"{'numbers' if param.size > 1 else 'a number'}",
                                 f"{err['msg']}") from None


def given_values(name: str, table: dict, params: list[Param]) -> dict[str, float] | None:
    """The values the base ``table`` gives the searched keys (a PID preset's, Bryson's
    weights where the table leaves them to the type), as sampler parameters; None when one
    of them lies outside its bounds (or is not a number)."""
    from pydantic import TypeAdapter
    from ..scenario.controller_specs import ControllerSpec
    spec = TypeAdapter(ControllerSpec).validate_python(table)
    resolved = copy.deepcopy(table)
    if name == "pid":
        resolved.update(spec.gains())
    elif name in ("lqr", "lqi"):
        resolved["Q"], resolved["R"] = spec.weights()
    out = {}
    for p in params:
        v = _get(resolved, p.key)
        vals = v if isinstance(v, list) else [v]
        if len(vals) != p.size or not all(_is_number(x) for x in vals):
            return None
        for n, x in zip(p.names(), vals):
            if not p.low <= x <= p.high:
                return None
            out[p.sampler_name(n)] = -float(x) if p.on_magnitude else float(x)
    return out


def suggest(trial, params: list[Param]) -> dict[str, float]:
    """The sampler's values for ``params`` (one float per name of each)."""
    out = {}
    for p in params:
        for n in p.names():
            if p.on_magnitude:
                out[n] = -trial.suggest_float(p.sampler_name(n), -p.high, -p.low, log=True)
            else:
                out[n] = trial.suggest_float(n, p.low, p.high, log=p.log)
    return out


def apply_values(table: dict, params: list[Param], values: dict[str, float]) -> dict:
    """A copy of ``table`` with each parameter set to its value. A searched ``poles`` drops
    ``C1`` and the other way round."""
    out = copy.deepcopy(table)
    for p in params:
        vals = [float(values[n]) for n in p.names()]
        parts = p.key.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = vals if p.is_list else vals[0]
        other = _ALTERNATIVES.get(p.key)
        if other is not None:
            out.pop(other, None)
    return out


def values_of(trial_params: dict[str, float], params: list[Param]) -> dict[str, float]:
    """The parameter values of a finished trial (magnitudes turned back into negatives)."""
    out = {}
    for p in params:
        for n in p.names():
            v = float(trial_params[p.sampler_name(n)])
            out[n] = -v if p.on_magnitude else v
    return out


def describe(params: list[Param]) -> list[str]:
    """One line per parameter: "poles (4 values) in [-3, -0.1], log scale"."""
    lines = []
    for p in params:
        size = f" ({p.size} values)" if p.size > 1 else ""
        scale = ", log scale" + (" of the magnitude" if p.on_magnitude else "") if p.log else ""
        lines.append(f"{p.key}{size} in [{p.low:g}, {p.high:g}]{scale}")
    return lines

