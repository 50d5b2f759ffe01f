"""The ``[tuning]`` table of a campaign file: objective, risk measure, constraints, search
space overrides, sampler and the ensembles (docs/tuning.md).

Validated at the edge into frozen objects: unknown keys are refused and every mistake is an
:class:`afsmc.errors.InputError` naming the campaign file, the key (``tuning....``), what was
expected and what was found. The defaults are declared here and only here.
"""
from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import (Field, StrictBool, ValidationError,
                      field_validator, model_validator)

from ..campaign.columns import METRIC_NAMES
from ..sim.online_metrics import HIGHER_IS_BETTER
from ..campaign.spec import CampaignSpec, MAX_CASES
from ..errors import InputError
from ..scenario.controller_specs import CONTROLLER_TYPES
from ..scenario.load import error_at
from ..scenario.ranges import MAX_SEED
from ..scenario.ranges import Strict
from .names import SAMPLERS

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
#: Metrics an objective or a constraint may use: every campaign metric but E_s, which only
#: sliding-mode laws have (a comparison across laws could not use it), min_depth and
#: min_clearance, where more is better (an objective minimises, a constraint bounds from
#: above), and surface_time, 0 in every case that did not fail (a hull out of the water
#: fails the case: bound max_failure_pct).
OBJECTIVE_METRICS = tuple(m for m in METRIC_NAMES
                          if m not in ("E_s", "surface_time", *sorted(HIGHER_IS_BETTER)))
RISKS = ("mean", "quantile", "cvar")
#: A tuning without an objective table minimises the mean IAE.
DEFAULT_WEIGHTS = {"IAE": 1.0}
#: Tag mixed into the campaign seed for the held-out ensemble's default seed.
HOLDOUT_TAG = 0x484F4C44                                    # "HOLD"


class ObjectiveSpec(Strict):
    """J_i = sum_m weights[m] * metric_m(case i) per case; the trial's objective is the
    ``risk`` of J over the ensemble (mean; the ``level`` quantile; or CVaR: the mean of the
    worst (1 - level) share of cases)."""

    weights: dict[Literal[OBJECTIVE_METRICS], NonNeg] = DEFAULT_WEIGHTS  # type: ignore
    risk: Literal[RISKS] = "mean"  # type: ignore[valid-type]
    level: Annotated[float, Field(strict=True, gt=0.0, lt=1.0)] = 0.9

    @model_validator(mode="after")
    def _some_weight(self):
        if not any(v > 0 for v in self.weights.values()):
            raise ValueError("at least one metric with a weight > 0")
        return self


class ParamSpec(Strict):
    """A search-space entry: bounds (a list key such as ``poles`` or ``Q`` takes them for
    each of its values), log scale (bounds of one sign; a negative range is searched on the
    log of its magnitude), or ``search = false`` to leave a shipped entry out."""

    low: Number | None = None
    high: Number | None = None
    log: StrictBool | None = None
    search: StrictBool = True

    @model_validator(mode="after")
    def _bounds(self):
        if not self.search:
            if self.low is not None or self.high is not None or self.log is not None:
                raise ValueError("no bounds with search = false")
            return self
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"low < high (found low = {self.low}, high = {self.high})")
        return self


class ConstraintSpec(Strict):
    """A bound on a metric's risk measure over the cases that did not fail: ``max``, with
    its own ``risk`` and ``level`` (default: the objective's)."""

    max: NonNeg
    risk: Literal[RISKS] | None = None  # type: ignore[valid-type]
    level: Annotated[float, Field(strict=True, gt=0.0, lt=1.0)] | None = None


class TuningSpec(Strict):
    """A validated ``[tuning]`` table (docs/tuning.md).

    Attributes
    ----------
    cases : int or None
        The tuning ensemble: the campaign's first ``cases`` cases (None: all).
    holdout_cases : int or None
        The held-out ensemble's size (None: as many as the tuning ensemble).
    holdout_seed : int or None
        The held-out ensemble's campaign seed (None: derived from the campaign's,
        :meth:`holdout_seed_for`).
    sampler : str
        ``"tpe"`` or ``"cmaes"``.
    sampler_seed : int
        The sampler's seed.
    startup_trials : int
        TPE: random trials before the model is used.
    failure_cost : float
        The cost J of a failed case (diverged, tracking lost, broke the surface, struck
        the seabed).
    skip_infeasible : bool
        Score only the cases whose trim is feasible (the campaign's ``feasible`` column).
    penalty : float
        Per unit of constraint violation (T-3).
    objective : ObjectiveSpec
        The metrics' weights of (T-1) and the risk measure of (T-2).
    constraints : dict
        Metric (or ``max_failure_pct``) -> its bound, or a table of bound, risk and level.
    space : dict
        Controller type -> key -> a search-space entry overriding the shipped space.
    """

    cases: Annotated[int, Field(strict=True, ge=1, le=MAX_CASES)] | None = None
    holdout_cases: Annotated[int, Field(strict=True, ge=1, le=MAX_CASES)] | None = None
    holdout_seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] | None = None
    sampler: Literal[SAMPLERS] = "tpe"  # type: ignore[valid-type]
    sampler_seed: Annotated[int, Field(strict=True, ge=0, le=2**32 - 1)] = 0
    startup_trials: Annotated[int, Field(strict=True, ge=1, le=10_000)] = 10
    failure_cost: Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)] = 1000.0
    #: Score only the cases whose trim is feasible (the campaign's ``feasible`` column): a
    #: case the vehicle cannot fly (no trim within the fin and pitch limits) fails under any
    #: gains and would only add the same failure cost to every trial.
    skip_infeasible: StrictBool = True
    penalty: Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)] = 1000.0
    objective: ObjectiveSpec = ObjectiveSpec()
    constraints: dict[Literal[("max_failure_pct", *OBJECTIVE_METRICS)],  # type: ignore
                      NonNeg | ConstraintSpec] = {"max_failure_pct": 0.0}
    space: dict[Literal[CONTROLLER_TYPES], dict[str, ParamSpec]] = {}  # type: ignore

    @field_validator("constraints")
    @classmethod
    def _pct(cls, v):
        pct = v.get("max_failure_pct", 0.0)
        if not isinstance(pct, float):
            raise ValueError("max_failure_pct a number in [0, 100] (a share of the cases, "
                             "not a risk measure)")
        if pct > 100.0:
            raise ValueError(f"max_failure_pct in [0, 100], not {pct}")
        return v

    def constraint(self, name: str) -> tuple[float, str, float]:
        """(bound, risk, level) of the constraint ``name`` (defaults: the objective's).

        Parameters
        ----------
        name : str
            A key of :attr:`constraints`.

        Returns
        -------
        bound : float
            The constraint's bound.
        risk : str
            Its risk measure (``"mean"``, ``"quantile"``, ``"cvar"``).
        level : float
            Its level.
        """
        c = self.constraints[name]
        if isinstance(c, float):
            return c, self.objective.risk, self.objective.level
        return (c.max, c.risk or self.objective.risk,
                c.level if c.level is not None else self.objective.level)

    def holdout_seed_for(self, campaign_seed: int) -> int:
        """The held-out ensemble's seed: ``holdout_seed``, else one derived from the
        campaign's seed (never the campaign's seed itself).

        Parameters
        ----------
        campaign_seed : int
            The campaign's seed.

        Returns
        -------
        int
            ``holdout_seed``, or the top 63 bits of the state of
            ``SeedSequence([campaign_seed, HOLDOUT_TAG])`` modulo ``MAX_SEED + 1``.
        """
        if self.holdout_seed is not None:
            return self.holdout_seed
        state = np.random.SeedSequence([int(campaign_seed), HOLDOUT_TAG]).generate_state(
            1, np.uint64)[0]
        return int(state >> np.uint64(1)) % (MAX_SEED + 1)


def parse_tuning(campaign: CampaignSpec, source: str) -> TuningSpec:
    """The campaign's ``[tuning]`` table (defaults when the file has none), checked against
    the campaign: ``cases`` at most the campaign's.

    Parameters
    ----------
    campaign : CampaignSpec
        The validated campaign (its ``tuning`` table, cases, seed and design).
    source : str
        The campaign file, named in errors.

    Returns
    -------
    TuningSpec
        The validated table.

    Raises
    ------
    InputError
        For an invalid table, more cases than the campaign's, a held-out seed equal to the
        campaign's, or ``holdout_cases`` with a grid design.
    """
    raw = campaign.tuning or {}
    try:
        spec = TuningSpec.model_validate(raw)
    except ValidationError as exc:
        errs = exc.errors()
        # a constraint is a number or a table: report the member the value was meant for
        err = next((e for e in errs if not ("constrained-float" in map(str, e["loc"])
                                            and isinstance(e.get("input"), dict))), errs[0])
        loc = [p for p in map(str, err["loc"])
               if p not in ("[key]", "constrained-float", "ConstraintSpec")]
        raise error_at(source, ".".join(["tuning", *loc]), err, "docs/tuning.md") from None
    if spec.cases is not None and spec.cases > campaign.n_cases:
        raise InputError(source, "tuning.cases", f"at most the campaign's {campaign.n_cases} "
                         "cases (the tuning ensemble is its first cases)", str(spec.cases))
    if spec.holdout_seed is not None and spec.holdout_seed == campaign.seed:
        raise InputError(source, "tuning.holdout_seed", "a seed other than the campaign's "
                         "(the held-out cases must not be the tuning cases)",
                         str(spec.holdout_seed))
    if campaign.design == "grid" and spec.holdout_cases is not None:
        raise InputError(source, "tuning.holdout_cases", "no holdout_cases with design = "
                         "\"grid\" (the held-out ensemble is the same grid with fresh case "
                         "seeds)", str(spec.holdout_cases))
    return spec


def describe_objective(spec: TuningSpec) -> str:
    """One line: "mean of IAE + 2 rms_fin_rate"."""
    terms = " + ".join((f"{w:g} " if w != 1 else "") + m
                       for m, w in spec.objective.weights.items() if w > 0)
    risk = spec.objective.risk
    if risk == "mean":
        head = "mean"
    elif risk == "quantile":
        head = f"{spec.objective.level:g} quantile"
    else:
        head = f"CVaR at {spec.objective.level:g} (mean of the worst " \
               f"{100 * (1 - spec.objective.level):.3g} %)"
    return f"{head} over the cases of J = {terms}"

