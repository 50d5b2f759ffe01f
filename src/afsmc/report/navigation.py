"""The navigation section of a report: per controller and estimator, how well the estimate
followed the truth, and whether the filter was consistent (its mean NEES and NIS against their
95 % chi-square bands, :mod:`afsmc.analysis.consistency`).

Shown when the folder's results carry the navigation metrics (a run on an estimator, faults
or sensor features): a simulate folder's metrics.json, a comparison's comparison.json, a
campaign's table. The bands are computed by the report (no file of the folder holds them).
"""
from __future__ import annotations

import math

import numpy as np

from .common import ref
from .document import Para, Section, num, table, text

#: The navigation metrics a run's table shows, with their unit ("" for a number).
SHOWN = (("est_rms_w", "m/s"), ("est_rms_z", "m"), ("trim_settle_time", "s"),
         ("rejected_samples", ""))
CAPTION = ("NEES: the estimate's error e of [w, q, theta, z] normalised by its covariance, "
           "e^T P^-1 e (4 degrees of freedom); NIS: the innovations normalised by their "
           "covariance, per step (degrees of freedom: the samples taken). For a consistent "
           "filter the mean NIS over N steps lies in its 95 % band chi2.ppf([0.025, 0.975], "
           "N dof) / N; above it the filter is overconfident, below it underconfident. A "
           "run's NEES has no band (its errors are correlated in time; the NEES test is "
           "across Monte Carlo runs): it is shown against its 4 degrees of freedom")
INTRO = ("How the estimator the law flew on followed the truth (est_rms_*: RMS of the "
         "estimate's error over the estimator's steps; trim_settle_time: when the heave-offset "
         "estimate settled within 10 % of the true offset for good; rejected_samples: samples "
         "refused, non-finite or beyond the gate), and whether it was consistent.")


def _band_cells(checks: dict, name: str):
    """The mean, band and verdict cells of statistic ``name`` (NEES or NIS)."""
    c = checks.get(name)
    if c is None:
        return [text("n/a"), text("n/a")]
    return [text(f"[{c['low']:.4g}, {c['high']:.4g}] (N = {c['n']:,}"
                 + (f", dof {c['dof']:.3g}" if name == "NIS" else "") + ")"),
            text("inside" if c["inside"] else "OUTSIDE", "pass" if c["inside"] else "fail")]


def run_rows(runs) -> list:
    """The rows of the per-run navigation table.

    Parameters
    ----------
    runs : iterable of tuple
        (controller, estimator, metrics, refs): the run's navigation metrics (None where not
        defined) and ``refs(key)`` -> the data-ref of metric ``key`` in the folder's file.

    Returns
    -------
    list of tuple of Cell
    """
    from ..analysis.consistency import consistency
    rows = []
    for controller, estimator, m, refs in runs:
        checks = {c["statistic"]: c for c in consistency(m)}
        cells = [text(controller), text(estimator)]
        cells += [num(m.get(k), refs(k)) for k, _ in SHOWN]
        cells += [num(m.get("nees_mean"), refs("nees_mean")), *_band_cells(checks, "NEES")]
        cells += [num(m.get("nis_mean"), refs("nis_mean")), *_band_cells(checks, "NIS")]
        rows.append(tuple(cells))
    return rows


def run_table(runs, source: str, first: str = "controller"):
    """The navigation table of a simulate or compare folder (one row per run).

    Parameters
    ----------
    runs : iterable of tuple
        :func:`run_rows`.
    source : str
        The file the numbers come from.
    first : str
        The first column's header (what the runs' first entries name).

    Returns
    -------
    Table
    """
    cols = (first, "estimator", *(f"{k}, {u}" if u else k for k, u in SHOWN),
            "NEES mean", "NEES 95 % band", "NEES", "NIS mean", "NIS 95 % band", "NIS")
    return table(cols, run_rows(runs), CAPTION, source)


def has_navigation(metrics: dict) -> bool:
    """Whether a run's metrics carry the navigation metrics of an estimator.

    Parameters
    ----------
    metrics : dict

    Returns
    -------
    bool
    """
    steps = metrics.get("est_steps")
    return isinstance(steps, (int, float)) and not isinstance(steps, bool) and steps > 0


def simulate_section(info: dict) -> Section | None:
    """The navigation section of a simulate folder (metrics.json), None without an
    estimator.

    Parameters
    ----------
    info : dict
        metrics.json.

    Returns
    -------
    Section or None
    """
    m = info["metrics"]
    if not has_navigation(m):
        return None
    est = info.get("estimator") or {}
    name = str(est.get("type", "?")) + (" (offset-free)" if est.get("offset_free") else "")
    return Section("Navigation", "navigation").add(Para(INTRO), run_table(
        [(info["scenario"], name, m, lambda k: ref("metrics.json", "metrics", k))],
        "metrics.json", "scenario"))


def compare_section(rec: dict) -> Section | None:
    """The navigation section of a compare folder (comparison.json), None when no row flew
    on an estimator.

    Parameters
    ----------
    rec : dict
        comparison.json.

    Returns
    -------
    Section or None
    """
    ctrls = rec["controllers"]
    runs = [(c["name"], str(c.get("estimator", "none")), c.get("navigation") or {},
             (lambda i: lambda k: ref("comparison.json", "controllers", i, "navigation", k))(i))
            for i, c in enumerate(ctrls)]
    if not any(has_navigation(m) for _, _, m, _ in runs):
        return None
    return Section("Navigation", "navigation").add(
        Para(INTRO + " Every controller flew each estimator on the same noise and waves."),
        run_table(runs, "comparison.json"))


def campaign_section(df) -> Section | None:
    """The navigation section of a campaign folder: per controller and estimator, over the
    runs that flew to the end, the median of each navigation metric and the share of runs
    whose NEES and NIS are inside their 95 % band; None when no case flew on an estimator.

    Parameters
    ----------
    df : pandas.DataFrame
        The campaign's table (:func:`afsmc.campaign.load`).

    Returns
    -------
    Section or None
    """
    if "est_steps" not in df.columns or "estimator" not in df.columns:
        return None
    flown = df[df["est_steps"].fillna(0).astype(float) > 0]
    if not len(flown):
        return None
    from ..analysis.consistency import consistency
    rows = []
    for (controller, estimator), sub in flown.groupby(["controller", "estimator"], sort=False):
        inside = {"NEES": [], "NIS": []}
        for rec in sub.to_dict("records"):
            m = {k: (None if v is None or (isinstance(v, float) and math.isnan(v)) else v)
                 for k, v in rec.items()}
            for c in consistency(m):
                inside[c["statistic"]].append(c["inside"])
        cells = [text(controller), text(estimator), num(len(sub))]
        for k, _ in SHOWN + (("nees_mean", ""), ("nis_mean", "")):
            x = sub[k].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            cells.append(num(float(np.median(x)) if len(x) else None))
        for name in ("NEES", "NIS"):
            v = inside[name]
            cells.append(text("n/a") if not v else
                         text(f"{sum(v)} / {len(v)}", "pass" if all(v) else "fail"))
        rows.append(tuple(cells))
    cols = ("controller", "estimator", "runs", *(f"{k}, {u}" if u else k for k, u in SHOWN),
            "NEES mean", "NIS mean", "NEES inside 95 % band", "NIS inside")
    return Section("Navigation", "navigation").add(
        Para(INTRO + " Medians over the runs on an estimator that flew to the end (a null "
             "trim_settle_time: not settled, left out); a run's NEES and NIS are judged "
             "against the bands of its own number of steps."),
        table(cols, rows, CAPTION, "chunks/*.parquet"))
