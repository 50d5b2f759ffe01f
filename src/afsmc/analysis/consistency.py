"""The navigation metrics of a run (:data:`afsmc.sim.navigation.NAV_METRIC_NAMES`) as a report
shows them, and the consistency of an estimator: its mean NEES and NIS against their
chi-square bands.

For a consistent filter the NIS of a step with d samples is chi-square with d degrees of
freedom, and the steps' NIS are independent (Bar-Shalom, Li & Kirubarajan, "Estimation with
Applications to Tracking and Navigation", 2001, sec. 5.4): N times the mean over N steps is
chi-square with N d degrees of freedom (d the mean degrees of freedom ``nis_dof_mean``), so

    95 % band of the mean NIS = chi2.ppf([0.025, 0.975], N d) / N,

N is the number of steps with a NIS (``nis_steps``; ``est_steps`` for metrics written before
it existed). The NEES of one run has no such band: successive estimation errors are strongly
correlated in time, so the mean over one run's steps is not chi2(4 N) / N. Its test is across
Monte Carlo runs at each time (sec. 5.4; ``tests/test_navigation.py``), so a run's mean NEES
is shown with its 4 degrees of freedom for reference, without a verdict.
"""
from __future__ import annotations

import math

from ..campaign.columns import NAV_METRIC_NAMES, NAV_METRICS  # noqa: F401 (re-exported)
from ..sim import SimResult

#: The navigation metrics a comparison's table shows.
NAV_SHOWN = ("est_rms_w", "est_rms_z", "nees_mean", "nis_mean", "nis_dof_mean",
             "trim_settle_time", "rejected_samples")
#: The degrees of freedom of the NEES: the estimate of [w, q, theta, z].
NEES_DOF = 4
#: The confidence of the bands.
CONFIDENCE = 0.95


def navigation_metrics(result: SimResult, i: int = 0) -> tuple[dict, dict]:
    """(metrics, notes) of the navigation layer for scenario ``i`` of ``result``.

    Parameters
    ----------
    result : SimResult
        A run; one without navigation has no navigation metrics.
    i : int
        The scenario of the batch.

    Returns
    -------
    metrics : dict
        :data:`NAV_METRIC_NAMES` -> a number or None (not defined for the run: no estimator,
        no covariance, not settled by the end; every one for a run cut short); empty for a
        run without navigation.
    notes : dict of str
        Why a value is None, by metric name.
    """
    if "est_steps" not in result.metrics:
        return {}, {}
    if not result.flew_to_end[i]:
        return {k: None for k in NAV_METRIC_NAMES}, {"navigation": "not compared: "
                                                     f"{result.message(i)}"}
    m = result.scenario_metrics(i)
    out, notes = {}, {}
    for k in NAV_METRIC_NAMES:
        v = m[k]
        out[k] = v if math.isfinite(v) else None
    if m["est_steps"] == 0:
        notes["estimation"] = "no estimator: the law read the held samples"
    elif out["nees_mean"] is None:
        notes["nees_mean"] = "the estimator has no covariance"
    if m["trim_settle_time"] == math.inf:
        notes["trim_settle_time"] = "not settled by the end (the heave-offset estimate is " \
            "still outside its band)"
    return out, notes


def chi2_band(n: float, dof: float, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The two-sided band of the mean of n independent chi-square(dof) variables:
    chi2.ppf([a/2, 1 - a/2], n dof) / n, a = 1 - confidence.

    Parameters
    ----------
    n : float
        The number of variables averaged (>= 1).
    dof : float
        Their (mean) degrees of freedom (> 0).
    confidence : float
        The band's probability.

    Returns
    -------
    (float, float)
        The band; (nan, nan) when n < 1 or dof is not > 0.
    """
    if not (n >= 1 and dof > 0 and math.isfinite(n) and math.isfinite(dof)):
        return math.nan, math.nan
    from scipy.stats import chi2
    tail = (1.0 - confidence) / 2.0
    lo, hi = chi2.ppf([tail, 1.0 - tail], n * dof)
    return float(lo / n), float(hi / n)


def consistency(metrics: dict) -> list[dict]:
    """The mean NIS of a run's metrics against its 95 % chi-square band (module docstring:
    a run's mean NEES has no valid band, and gets no verdict).

    Parameters
    ----------
    metrics : dict
        The run's metrics (:meth:`afsmc.sim.SimResult.scenario_metrics`, or the navigation
        metrics of a comparison, None for a value not defined).

    Returns
    -------
    list of dict
        One per statistic the run has (``"NIS"``): ``statistic``, ``value``
        (the mean), ``dof``, ``n`` (the steps), ``n_from`` (the metric N is read from),
        ``low``, ``high`` and ``inside`` (bool). Empty for a run without them.
    """
    def number(key):
        v = metrics.get(key)
        return float(v) if v is not None and math.isfinite(float(v)) else None

    out = []
    steps = number("est_steps")
    for name, key, dof, count in (("NIS", "nis_mean", number("nis_dof_mean"), "nis_steps"),):
        value = number(key)
        n, n_from = (number(count), count) if number(count) is not None else (steps,
                                                                              "est_steps")
        if value is None or dof is None or n is None or not n >= 1:
            continue
        lo, hi = chi2_band(n, dof)
        out.append(dict(statistic=name, value=value, dof=float(dof), n=int(n), n_from=n_from,
                        low=lo, high=hi, inside=bool(lo <= value <= hi)))
    return out
