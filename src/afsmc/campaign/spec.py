"""The campaign file (TOML): a base scenario, controllers, cases, a master seed and factors.

Validated at the edge like scenario files: unknown keys are refused, and every mistake is an
:class:`afsmc.errors.InputError` naming the file, the key, what was expected and what was
found. A factor is a numeric key of the base scenario by its dotted path
(``disturbance.waves.Hs``, ``uncertainty.coefficient_pct.M_q``, ``sensors.z.noise_std``, ...)
with a distribution; it is written either as a quoted key, ``[factors."plant.speed"]``, or as
nested tables, ``[factors.plant.speed]`` (a table with a ``distribution`` key is a factor).
Whether the key exists and takes numbers is asked of the scenario schema itself
(:mod:`afsmc.campaign.plan`). See docs/campaigns.md.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import (Field, StrictBool, ValidationError, field_validator,
                      model_validator)

from ..errors import InputError, parse_toml, read_text_file, short_repr
from ..scenario.controller_specs import CONTROLLER_TYPES
from ..scenario.load import error_at
from ..scenario.ranges import MAX_SEED, Name, Text
from ..scenario.ranges import Strict

#: Most cases a campaign may have (the plan holds one row of factor values per case).
MAX_CASES = 10_000_000
#: Most cases in one chunk (one Parquet file; the memory of a run is bounded by it).
MAX_CHUNK = 100_000
#: Cases per chunk when the file does not say.
DEFAULT_CHUNK_SIZE = 64
DESIGNS = ("monte_carlo", "latin_hypercube", "sobol", "saltelli", "grid")
#: Scenario keys a factor may not vary: the case seed replaces ``seed``.
RESERVED_KEYS = ("seed", "schema_version", "name", "description")

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
# integers stay integers (a choice among integer values can drive an integer key); strings
# are the values of a text key (``plant.parameters``: parameter sets by name or path)
Word = Annotated[str, Field(strict=True, min_length=1, max_length=4000)]
Value = Union[Annotated[int, Field(strict=True)], Number, Word]
Values = Annotated[list[Value], Field(min_length=1, max_length=100_000)]


def _same_kind(values: list) -> list:
    """Refuse a list mixing strings and numbers (a factor's values are of one kind), and a
    string given twice (each case would then be one of them)."""
    words = [isinstance(v, str) for v in values]
    if any(words) and not all(words):
        raise ValueError("values of one kind: all numbers or all strings (parameter sets, "
                         "estimator types)")
    if all(words) and len(set(values)) != len(values):
        raise ValueError("each parameter set once (each string value once)")
    return values


class _Interval(Strict):
    low: Number
    high: Number

    @model_validator(mode="after")
    def _order(self):
        if not self.low < self.high:
            raise ValueError(f"low < high (found low = {self.low}, high = {self.high})")
        return self


class Uniform(_Interval):
    """Uniform on [low, high]."""

    distribution: Literal["uniform"]


class LogUniform(_Interval):
    """log(x) uniform on [log low, log high], 0 < low < high."""

    distribution: Literal["log_uniform"]
    low: Positive


class Normal(Strict):
    """Normal with mean ``mean`` and standard deviation ``std``."""

    distribution: Literal["normal"]
    mean: Number
    std: Positive


class TruncatedNormal(_Interval):
    """Normal(mean, std) conditioned on [low, high]."""

    distribution: Literal["truncated_normal"]
    mean: Number
    std: Positive


class Choice(Strict):
    """One of ``values``, each equally likely: numbers, or strings for a text key
    (``plant.parameters``: a parameter set by name or by path, relative to the campaign
    file; ``estimator.type``: an estimator)."""

    distribution: Literal["choice"]
    values: Values

    @field_validator("values")
    @classmethod
    def _kind(cls, values):
        return _same_kind(values)

    @property
    def text(self) -> bool:
        """Whether the values are strings (parameter sets)."""
        return isinstance(self.values[0], str)


class Grid(Strict):
    """Every one of ``values`` (design = "grid": the cases are the product of the grids)."""

    distribution: Literal["grid"]
    values: Values

    @field_validator("values")
    @classmethod
    def _kind(cls, values):
        return _same_kind(values)

    @property
    def text(self) -> bool:
        """Whether the values are strings (parameter sets)."""
        return isinstance(self.values[0], str)


Factor = Annotated[Union[Uniform, LogUniform, Normal, TruncatedNormal, Choice, Grid],
                   Field(discriminator="distribution")]
DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "truncated_normal", "choice", "grid")


class CampaignSpec(Strict):
    """A validated campaign file (docs/campaigns.md).

    Attributes
    ----------
    schema_version : int
        1.
    name : str
        The campaign's name.
    description : str
        Free text.
    scenario : str
        The base scenario: a shipped scenario's name, or a file relative to the campaign
        file.
    controllers : list of str
        The controller types every case flies, each once.
    cases : int or None
        The number of cases (required unless ``design = "grid"``, where it is not given).
    seed : int
        The master seed every case's seed and factor values come from.
    design : str
        ``"monte_carlo"``, ``"latin_hypercube"``, ``"sobol"``, ``"saltelli"`` or ``"grid"``.
        ``"saltelli"`` (SALib's Saltelli/Sobol' sampling for first-order and total Sobol'
        indices, :mod:`afsmc.campaign.sensitivity`) takes ``cases = N (d + 2)`` for d
        factors, N a power of two.
    chunk_size : int
        Cases per chunk (one Parquet file each).
    feasibility : bool
        Trim each case of a nonlinear plant against its fin and pitch limits (the results'
        ``feasible`` and ``warnings`` columns; False leaves them null).
    factors : dict
        Dotted scenario key -> its distribution (uniform, log_uniform, normal,
        truncated_normal, choice, grid).
    tuning : dict or None
        The ``[tuning]`` table, read by ``afsmc tune`` (:mod:`afsmc.tune.spec`), not by
        campaigns.
    requirements : dict or None
        The ``[requirements]`` table, read by ``afsmc report``: pass/fail bounds on the
        summary; not part of the results (nor of the fingerprint).
    """

    schema_version: Annotated[int, Field(strict=True, ge=1, le=1)]
    name: Name
    description: Text = ""
    scenario: Annotated[str, Field(strict=True, min_length=1, max_length=4000)]
    controllers: Annotated[list[Literal[CONTROLLER_TYPES]],  # type: ignore[valid-type]
                           Field(min_length=1)]
    cases: Annotated[int, Field(strict=True, ge=1, le=MAX_CASES)] | None = None
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)]
    design: Literal[DESIGNS] = "monte_carlo"  # type: ignore[valid-type]
    chunk_size: Annotated[int, Field(strict=True, ge=1, le=MAX_CHUNK)] = DEFAULT_CHUNK_SIZE
    feasibility: StrictBool = True
    factors: dict[str, Factor] = {}
    #: The ``[tuning]`` table, read by ``afsmc tune`` (afsmc.tune.spec), not by campaigns.
    tuning: dict | None = None
    #: The ``[requirements]`` table, read by ``afsmc report`` (afsmc.report.requirements):
    #: pass/fail bounds on the summary; not part of the results (nor of the fingerprint).
    requirements: dict | None = None

    @model_validator(mode="after")
    def _consistent(self):
        if len(set(self.controllers)) != len(self.controllers):
            raise _located("controllers", "each controller once", self.controllers)
        grid = [k for k, f in self.factors.items() if f.distribution == "grid"]
        if self.design == "grid":
            if self.cases is not None:
                raise _located("cases", "no 'cases' with design = \"grid\" (the cases are the "
                               "product of the factors' grids)", self.cases)
            if not self.factors:
                raise _located("factors", "at least one factor for design = \"grid\"", {})
            other = [k for k in self.factors if k not in grid]
            if other:
                raise _located(f"factors.{other[0]}.distribution", "\"grid\" (design = "
                               "\"grid\" takes grid factors only)",
                               self.factors[other[0]].distribution)
            size = math.prod(len(self.factors[k].values) for k in grid)
            if size > MAX_CASES:
                raise _located("factors", f"grids whose product is at most {MAX_CASES:,} "
                               "cases", f"{size:,} cases")
        else:
            if self.cases is None:
                raise _located("cases", "a number of cases (required unless design = "
                               "\"grid\")", None)
            if grid:
                raise _located(f"factors.{grid[0]}.distribution", "a distribution (uniform, "
                               "log_uniform, normal, truncated_normal, choice); \"grid\" "
                               "needs design = \"grid\"", "grid")
            if self.design == "saltelli":
                _check_saltelli(len(self.factors), self.cases)
        return self

    @property
    def n_cases(self) -> int:
        """The number of cases: ``cases``, or the product of the grids' sizes."""
        if self.design == "grid":
            return math.prod(len(f.values) for f in self.factors.values())
        return int(self.cases)

    @property
    def factor_names(self) -> tuple[str, ...]:
        """The factors' dotted keys, in the file's order (the plan's columns)."""
        return tuple(self.factors)

    @property
    def text_factors(self) -> tuple[str, ...]:
        """The factors whose values are strings (a choice or grid of parameter sets): their
        plan column holds the index of the value, their table column the value."""
        return tuple(k for k, f in self.factors.items() if is_text_factor(f))


def is_text_factor(factor) -> bool:
    """Whether a factor's values are strings (a choice or grid of parameter sets).

    Parameters
    ----------
    factor : Uniform, LogUniform, Normal, TruncatedNormal, Choice or Grid
        A validated factor.

    Returns
    -------
    bool
        True for a choice or grid of strings.
    """
    return getattr(factor, "text", False)


class _Located(ValueError):
    def __init__(self, key: str, expected: str, found):
        self.key, self.expected, self.found = key, expected, found
        super().__init__(expected)


def saltelli_base_size(d: int, cases: int) -> int | None:
    """N of a Saltelli design of ``cases = N (d + 2)`` cases over d factors (N a power of
    two), or None when ``cases`` is not of that form.

    Parameters
    ----------
    d : int
        The number of factors (at least 1).
    cases : int
        The number of cases.

    Returns
    -------
    int or None
        N, or None.
    """
    if d < 1 or cases % (d + 2):
        return None
    n = cases // (d + 2)
    return n if n >= 1 and n & (n - 1) == 0 else None


def _check_saltelli(d: int, cases: int) -> None:
    if d == 0:
        raise _located("factors", "at least one factor for design = \"saltelli\"", {})
    if saltelli_base_size(d, cases) is None:
        # the valid sizes about the one found: the largest below it and the next ones
        sizes = [(d + 2) * 2**k for k in range(64) if (d + 2) * 2**k <= MAX_CASES]
        above = [s for s in sizes if s > cases]
        below = [s for s in sizes if s < cases][-1:]
        shown = below + above[:3 - len(below)]
        head = "" if shown and shown[0] == sizes[0] else "..., "
        raise _located("cases", f"a multiple N (d + 2) of the {d} factor"
                       f"{'s' if d != 1 else ''} + 2 with N a power of two (design = "
                       f"\"saltelli\"): {head}" + ", ".join(f"{s:,}" for s in shown) + ", ...",
                       cases)


def _located(key: str, expected: str, found) -> _Located:
    return _Located(key, expected, found)


def _found(value) -> str:
    return "nothing (missing)" if value is None else short_repr(value)


def flatten_factors(table, source: str, prefix: str = "") -> dict:
    """``{"plant": {"speed": {...}}}`` or ``{"plant.speed": {...}}`` -> ``{"plant.speed":
    {...}}``: a table with a ``distribution`` key is a factor, any other table nests."""
    if not isinstance(table, dict):
        raise InputError(source, f"factors{'.' + prefix if prefix else ''}", "a table of "
                         "factors (docs/campaigns.md)", short_repr(table))
    out: dict = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if not isinstance(value, dict):
            raise InputError(source, f"factors.{path}", "a table with a 'distribution' key ("
                             + ", ".join(DISTRIBUTIONS) + ")", short_repr(value))
        if "distribution" in value:
            if path in out:
                raise InputError(source, f"factors.{path}", "each factor once", "twice")
            out[path] = value
        else:
            if not value:
                raise InputError(source, f"factors.{path}", "a table with a 'distribution' "
                                 "key", "an empty table")
            for sub, v in flatten_factors(value, source, path).items():
                if sub in out:
                    raise InputError(source, f"factors.{sub}", "each factor once", "twice")
                out[sub] = v
    return out


def parse_campaign(raw: dict, source: str) -> CampaignSpec:
    """A campaign TOML document (parsed) -> :class:`CampaignSpec`, or an InputError.

    Parameters
    ----------
    raw : dict
        The parsed TOML document (factors as quoted keys or nested tables).
    source : str
        The file, named in errors.

    Returns
    -------
    CampaignSpec
        The validated campaign.

    Raises
    ------
    InputError
        Naming ``source``, the key, what was expected and what was found.
    """
    if isinstance(raw, dict) and "factors" in raw:
        raw = {**raw, "factors": flatten_factors(raw["factors"], source)}
        for path in raw["factors"]:
            if path.split(".")[0] in RESERVED_KEYS:
                raise InputError(source, f"factors.{path}", "a scenario key other than "
                                 + ", ".join(RESERVED_KEYS) + " (each case's seed comes "
                                 "from the campaign's seed)", path)
    try:
        return CampaignSpec.model_validate(raw)
    except _Located as exc:
        raise InputError(source, exc.key, exc.expected, _found(exc.found)) from None
    except ValidationError as exc:
        err = exc.errors()[0]
        if isinstance(err.get("ctx", {}).get("error"), _Located):
            loc = err["ctx"]["error"]
            raise InputError(source, loc.key, loc.expected, _found(loc.found)) from None
        raise _input_error(source, err) from None


def _input_error(source: str, err: dict) -> InputError:
    loc = list(map(str, err["loc"]))
    if "values" in loc:                    # ... values.1.int: the item, not the union member
        loc = loc[:loc.index("values") + 1]
    # drop the factor union's tag ("factors", NAME, "uniform", "low") -> factors.NAME.low
    if len(loc) >= 3 and loc[0] == "factors" and loc[2] in DISTRIBUTIONS:
        del loc[2]
    key = ".".join(loc) or "<top level>"
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        value = err.get("input")
        return InputError(source, f"{key}.distribution", "one of " + ", ".join(DISTRIBUTIONS),
                          short_repr(value.get("distribution") if isinstance(value, dict)
                                     else value))
    return error_at(source, key, err, "docs/campaigns.md")


def load_campaign(path: str | Path) -> tuple[CampaignSpec, Path]:
    """Read and validate a campaign file: the spec and the folder relative paths refer to.

    Parameters
    ----------
    path : str or Path
        A campaign TOML file, or a shipped campaign's name.

    Returns
    -------
    spec : CampaignSpec
        The validated campaign.
    folder : Path
        The file's folder (its relative paths are read from it).

    Raises
    ------
    InputError
        For a file that does not exist or is not a valid campaign.
    """
    path = Path(path)
    if not path.exists():
        from .shipped import shipped_campaigns, shipped_path
        if str(path) in shipped_campaigns():
            path = shipped_path(str(path))
        else:
            raise InputError(str(path), "<file>", "an existing campaign TOML file or a shipped "
                             f"campaign ({', '.join(shipped_campaigns())})", "no such file")
    raw = parse_toml(read_text_file(path), str(path))
    return parse_campaign(raw, str(path)), path.parent
