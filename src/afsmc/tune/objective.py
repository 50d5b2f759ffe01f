"""A trial's score: per-case cost, a risk measure over the ensemble, constraints, penalty.

Per case i (docs/tuning.md):

    J_i = sum_m w_m * c_m(i)                                                     (T-1)

where c_m(i) is the campaign metric m of case i (docs/campaigns.md), with these readings so
that every flown case has a number: a settling time not reached is the run's duration; the
settling time and overshoot of a case without a depth step and the time at the fin limit
with unlimited fins are 0; the steady-state error is taken in magnitude. A failed case
(diverged, tracking lost, hull out of the water or in the seabed), or one whose cost is not a finite number, costs
``failure_cost`` instead. Over the ensemble of n cases, with J sorted ascending:

    mean:      rho(J) = (1/n) sum_i J_i                                           (T-2)
    quantile:  rho(J) = the ``level`` quantile of J (linear interpolation)
    CVaR:      rho(J) = mean of the worst ceil((1 - level) n) values of J

Constraints: the share of failed cases <= ``max_failure_pct``; for any other metric m with a
bound b_m, rho_m(c_m) over the cases that did not fail <= b_m, where rho_m is the
objective's risk measure or the constraint's own (``{ max = b, risk = "mean" }``). A
violation v = (value - bound) / max(bound, 1) > 0 makes the trial infeasible; the sampler
is given

    value = rho(J) + penalty * sum_k max(0, v_k)                                 (T-3)

and the best trial is the feasible one with the least rho(J) (the least value (T-3) when no
trial is feasible). The numbers are finite by construction: never NaN.

With ``skip_infeasible`` (the default) the cases whose trim is infeasible (the campaign's
``feasible`` column is false: no gains can fly them) are left out of all of this; their
number is reported beside the score.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from .spec import TuningSpec

#: Metric readings for a case that flew: null -> this ("duration": the run's duration when
#: the case has a depth step, else 0).
_NULL_AS = {"settling_time": "duration", "overshoot_pct": 0.0, "fin_limit_pct": 0.0}


@dataclass(frozen=True)
class Score:
    """The score of one evaluation (one candidate on one ensemble).

    Attributes
    ----------
    objective : float           rho(J), eq. (T-2)
    value : float               objective + penalty (T-3): what the sampler minimises
    feasible : bool
    constraints : dict          constraint name -> (value, bound)
    n_cases, n_failed : int     cases scored, and of them failed
    costs : ndarray             J_i per scored case (T-1)
    n_skipped : int             cases left out as infeasible (``skip_infeasible``)
    """

    objective: float
    value: float
    feasible: bool
    constraints: dict
    n_cases: int
    n_failed: int
    costs: np.ndarray
    n_skipped: int = 0

    @property
    def violations(self) -> list[float]:
        """v_k of each constraint (> 0: violated), in the file's order."""
        return [violation(v, b) for v, b in self.constraints.values()]


def violation(value: float, bound: float) -> float:
    """v = (value - bound) / max(bound, 1) of (T-3): > 0 when the constraint is violated."""
    return (value - bound) / max(bound, 1.0)


def risk(values: np.ndarray, kind: str, level: float) -> float:
    """rho of eq. (T-2) over ``values`` (1-D, finite); nan for no values.

    Parameters
    ----------
    values : ndarray
        The values, 1-D, finite.
    kind : str
        ``"mean"``, ``"quantile"`` or ``"cvar"``.
    level : float
        The quantile's level, or the CVaR's (the mean of the worst ceil((1 - level) n)
        values); unused for the mean.

    Returns
    -------
    float
        rho(values); nan for no values.
    """
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return math.nan
    if kind == "mean":
        return float(x.mean())
    if kind == "quantile":
        return float(np.quantile(x, level))
    tail = max(1, math.ceil((1.0 - level) * x.size - 1e-9))
    return float(x[-tail:].mean())


def metric_values(table: pa.Table, metric: str, durations: np.ndarray) -> np.ndarray:
    """c_m(i) for every row (NaN for a failed row), with the readings of (T-1)."""
    col = table.column(metric).to_numpy(zero_copy_only=False).astype(float)
    failed = table.column("failed").to_numpy(zero_copy_only=False).astype(bool)
    null = np.isnan(col) & ~failed
    fill = _NULL_AS.get(metric)
    if fill == "duration":           # overshoot is null exactly when there is no depth step
        stepped = ~np.isnan(table.column("overshoot_pct").to_numpy(
            zero_copy_only=False).astype(float))
        col[null] = np.where(stepped[null], durations[null], 0.0)
    elif fill is not None:
        col[null] = fill
    if metric == "steady_state_error":
        col = np.abs(col)
    col[failed] = np.nan
    return col


def score(table: pa.Table, spec: TuningSpec, durations: np.ndarray) -> Score:
    """Eqs. (T-1)-(T-3) for the rows of ``table`` (one controller, one row per case).

    Parameters
    ----------
    table : pyarrow.Table
        Campaign rows of one controller, one per case (the metrics and ``failed``; with
        ``feasible``, the infeasible cases are left out under ``skip_infeasible``).
    spec : TuningSpec
        The objective, the constraints, the failure cost and the penalty.
    durations : ndarray
        Each row's run duration, s (the settling time of a case that never settles).

    Returns
    -------
    Score
        rho(J), the penalised value (T-3), feasibility, each constraint's value and bound,
        and the cases scored, failed and skipped.
    """
    n_all = table.num_rows
    if spec.skip_infeasible and "feasible" in table.column_names:
        keep = np.array([v is not False for v in table.column("feasible").to_pylist()])
        if keep.any():
            table = table.filter(pa.array(keep))
            durations = np.asarray(durations)[keep]
    failed = table.column("failed").to_numpy(zero_copy_only=False).astype(bool)
    n = len(failed)
    obj = spec.objective
    costs = np.zeros(n)
    for m, w in obj.weights.items():
        if w > 0:
            costs += w * metric_values(table, m, durations)
    costs[failed | ~np.isfinite(costs)] = spec.failure_cost   # never NaN, never inf
    objective = risk(costs, obj.risk, obj.level)
    constraints = {}
    for name in spec.constraints:
        bound, kind, level = spec.constraint(name)
        if name == "max_failure_pct":
            constraints[name] = (100.0 * float(failed.sum()) / max(n, 1), float(bound))
            continue
        vals = metric_values(table, name, durations)[~failed]
        value = risk(vals, kind, level) if vals.size else 0.0
        if not math.isfinite(value):              # a metric that is inf: violated, finitely
            value = 10.0 * max(bound, 1.0) + bound
        constraints[name] = (value, float(bound))
    excess = sum(max(0.0, violation(v, b)) for v, b in constraints.values())
    return Score(objective, objective + spec.penalty * excess, excess == 0.0, constraints, n,
                 int(failed.sum()), costs, n_all - n)
