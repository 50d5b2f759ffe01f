"""The metric columns of a campaign's table: names, units, and which are the kernel's online
metrics under another name. Their own module, without pyarrow or scipy, so that a report of a
run or of the paper can name them without importing the campaign machinery."""
from __future__ import annotations

#: Metric columns, in order, with their unit (docs/campaigns.md).
METRICS = (("IAE", "m s"), ("ISE", "m^2 s"), ("rms_depth_error", "m"),
           ("steady_state_error", "m"), ("settling_time", "s"), ("overshoot_pct", "%"),
           ("peak_fin", "rad"), ("fin_total_variation", "rad"), ("rms_fin", "rad"),
           ("rms_fin_rate", "rad/s"), ("fin_limit_pct", "%"), ("fin_reversal_rate", "1/s"),
           ("E_z", "m^2"), ("E_u", "rad^2"), ("E_s", "(s)^2"), ("ISE_w", "m^2/s"),
           ("ISE_q", "rad^2/s"), ("ISE_theta", "rad^2 s"), ("ISU", "rad^2 s"),
           ("min_depth", "m"), ("max_depth", "m"), ("surface_time", "s"),
           ("surface_clearance", "m"), ("min_clearance", "m"), ("peak_depth_error", "m"), ("pitch_rms", "rad"))
METRIC_NAMES = tuple(m for m, _ in METRICS)
#: The navigation metrics (afsmc.sim.navigation.NAV_METRIC_NAMES), with their unit: columns of
#: the table after METRIC_NAMES, null for a case without navigation (or, trim_settle_time, not
#: settled by the end). "1": a number without unit (a count, a normalised squared error).
NAV_METRICS = (("est_rms_w", "m/s"), ("est_rms_q", "rad/s"), ("est_rms_theta", "rad"),
               ("est_rms_z", "m"), ("nees_mean", "1"), ("nis_mean", "1"),
               ("nis_dof_mean", "1"), ("trim_settle_time", "s"), ("rejected_samples", "1"),
               ("est_steps", "1"), ("nis_steps", "1"), ("nees_steps", "1"))
NAV_METRIC_NAMES = tuple(m for m, _ in NAV_METRICS)
#: Campaign columns that are an online metric of the kernel (afsmc.sim.online_metrics) under
#: another name (as in ``metrics.json`` of ``afsmc simulate``).
ONLINE_NAMES = {"peak_fin": "max_abs_u", "fin_total_variation": "total_variation_u",
                "rms_fin": "rms_u", "rms_fin_rate": "rms_u_rate",
                "fin_reversal_rate": "reversals_per_s"}


def factor_numbers(column):
    """A factor column as numbers: itself, or for a factor of strings (parameter sets) the
    index of each value among the sorted distinct values.

    Parameters
    ----------
    column : pandas.Series or array-like
        The factor's column of a campaign table (NaN or None where missing).

    Returns
    -------
    values : ndarray of float
        The numbers (NaN where missing).
    labels : list of str or None
        The distinct strings, the value of index i being ``labels[i]``; None for a numeric
        factor.
    """
    import numpy as np
    raw = np.asarray(column, dtype=object)
    present = [v for v in raw if v is not None and not (isinstance(v, float) and v != v)]
    if not any(isinstance(v, str) for v in present):
        return np.asarray(column, dtype=float), None
    labels = sorted({str(v) for v in present})
    where = {v: float(i) for i, v in enumerate(labels)}
    out = np.array([where.get(v, np.nan) if isinstance(v, str) else np.nan for v in raw],
                   dtype=float)
    return out, labels
