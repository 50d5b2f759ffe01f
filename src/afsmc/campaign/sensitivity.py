"""What matters: variance-based global sensitivity of each campaign metric to the factors.

Computed per controller and metric on the continuous metrics of the runs (IAE, RMS depth
error, fin activity, ...), never on a handful of failures.

* ``design = "saltelli"`` (:mod:`afsmc.campaign.plan`: SALib's Saltelli sampling, n = N (d + 2)
  cases in blocks A, AB_1 .. AB_d, B): first-order and total Sobol' indices by
  ``SALib.analyze.sobol.analyze`` (``calc_second_order=False``): S1 by the estimator of
  Saltelli et al. (2010), mean(f(B) (f(AB_j) - f(A))) / V, ST by Jansen's (1999),
  mean((f(A) - f(AB_j))^2) / 2V, on the output standardised by SALib. Intervals: 95 %,
  S -+ z sd over bootstrap resamples of the N base rows (:data:`SOBOL_RESAMPLES`, fewer for
  very large N to bound memory: :func:`sobol_resamples`). The estimator needs the value of
  every one of the n cases in its place: when any run of a controller has no value of the
  metric (a run cut short: diverged, broke the surface, struck the seabed; or a case that
  did not run), or any run failed (a lost track flies on and has a value, but it is another
  regime: a dozen such outliers were seen to drive the indices), the indices are not
  computed for it, and the row says so, rather than computed on a mangled sample.
* Any other design (monte_carlo, latin_hypercube, sobol, grid): an arbitrary sample of the
  factors, for which the Saltelli estimators do not apply. First-order indices by RBD-FAST
  as a given-data estimator (``SALib.analyze.rbd_fast``: Tarantola et al. 2006, the EASI
  reordering of Plischke 2010, the bias correction of Tissot and Prieur 2012), with a 95 %
  bootstrap interval (S1 -+ z sd over :data:`RBD_RESAMPLES` resamples of half the runs,
  SALib's). It needs only the runs' factor values and metric, in any order, from independent
  factors: runs that failed or have no value are left out (the indices then describe the
  runs that did not fail, a sample conditioned on not failing) and ``n`` says how many were
  used. The sample is
  shuffled (seeded) first, so that runs tied on a factor's value (a choice, a grid) are in
  random order rather than in the design's, whose pattern would alias into the spectrum.
  No total indices ("total indices need design = saltelli"). Why not the moment-independent
  delta of Borgonovo (``SALib.analyze.delta``): its kernel density estimates took 70 s for
  2,400 runs of 4 factors (100 resamples) where RBD-FAST takes 0.3 s, and a summary computes
  one per controller and metric.

:func:`failure_ranking_note` warns when the failures (or the runs that did not fail) are too
few for any ranking of their causes (:data:`MIN_EVENTS`). Rows: :func:`sensitivity_rows`; the
``## What matters`` section: :func:`sensitivity_markdown`; the CSV:
:func:`write_sensitivity_csv`. docs/campaigns.md, "What matters".
"""
from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..outputs import format_number, short_number
from .columns import factor_numbers

#: Metrics analysed by default: continuous, and a value for every run that flew to the end.
DEFAULT_METRICS = ("IAE", "rms_depth_error", "rms_fin", "fin_total_variation",
                   "fin_reversal_rate")
CONFIDENCE = 0.95
#: Bootstrap resamples of the Sobol' indices (SALib resamples the N base rows).
SOBOL_RESAMPLES = 1000
#: Most (base rows x resamples) one Sobol' bootstrap may hold (SALib builds that index array
#: and a few arrays of floats of its size): beyond, fewer resamples, not fewer than 20.
SOBOL_RESAMPLE_VALUES = 5_000_000
#: Bootstrap resamples of RBD-FAST (each of half the runs, as SALib draws them).
RBD_RESAMPLES = 100
#: Harmonics summed by RBD-FAST (SALib's default M).
RBD_HARMONICS = 10
#: Fewest runs with a value for RBD-FAST: its bias correction grows as 2M/n (0.2 here).
RBD_MIN_RUNS = 10 * RBD_HARMONICS
#: Fewest failures, and fewest runs that did not fail, for a ranking of failure's causes: the
#: rule of thumb of ten events per estimated effect (Peduzzi et al. 1996), for one factor.
MIN_EVENTS = 10
#: Entropy added to the campaign seed for the estimators' bootstrap (not a case's stream).
SENSITIVITY_ENTROPY = 0x5E4517
COLUMNS = ("controller", "metric", "factor", "method", "n", "S1", "S1_ci_low", "S1_ci_high",
           "ST", "ST_ci_low", "ST_ci_high")
NO_TOTAL = "total indices need design = saltelli"


def sobol_resamples(n_base: int) -> int:
    """Bootstrap resamples of the Sobol' indices for N = ``n_base`` base rows.

    Parameters
    ----------
    n_base : int
        N, the base rows of the Saltelli design (cases / (d + 2)).

    Returns
    -------
    int
        :data:`SOBOL_RESAMPLES`, or fewer (at least 20) so that N x resamples stays within
        :data:`SOBOL_RESAMPLE_VALUES`.
    """
    return int(min(SOBOL_RESAMPLES, max(20, SOBOL_RESAMPLE_VALUES // max(1, n_base))))


def _design_of(plan_or_manifest) -> tuple[str, tuple[str, ...], int]:
    """(design, factor names, number of cases) of a CampaignPlan or a campaign manifest."""
    spec = getattr(plan_or_manifest, "spec", None)
    if spec is not None:
        return spec.design, tuple(spec.factor_names), int(spec.n_cases)
    try:
        return (str(plan_or_manifest["design"]), tuple(plan_or_manifest["factors"]),
                int(plan_or_manifest["n_cases"]))
    except (KeyError, TypeError):
        raise InputError("sensitivity_rows", "plan_or_manifest", "a CampaignPlan or a "
                         "campaign manifest (keys design, factors, n_cases)",
                         type(plan_or_manifest).__name__) from None


def _salib_seed(seed: int, *stream: int) -> int:
    """A nonzero int for SALib's ``seed`` (SALib's Sobol' analysis ignores a seed of 0)."""
    ss = np.random.SeedSequence([int(seed), SENSITIVITY_ENTROPY, *stream])
    return int(ss.generate_state(1, np.uint32)[0]) + 1


def _row(controller, metric, factor, method, n, s1=None, s1_conf=None, st=None,
         st_conf=None) -> dict:
    def interval(v, conf):
        if v is None or conf is None or not np.isfinite(v) or not np.isfinite(conf):
            return None, None
        return float(v - conf), float(v + conf)

    def num(v):
        return None if v is None or not np.isfinite(v) else float(v)
    lo1, hi1 = interval(s1, s1_conf)
    lot, hit = interval(st, st_conf)
    return {"controller": controller, "metric": metric, "factor": factor, "method": method,
            "n": int(n), "S1": num(s1), "S1_ci_low": lo1, "S1_ci_high": hi1,
            "ST": num(st), "ST_ci_low": lot, "ST_ci_high": hit}


def sensitivity_rows(df, plan_or_manifest, controllers, metrics=DEFAULT_METRICS,
                     seed: int = 0) -> list[dict]:
    """First-order (and on a Saltelli design total) Sobol' indices of each metric, per
    controller and factor, with 95 % intervals (module docstring: the estimators).

    On ``design = "saltelli"``: ``SALib.analyze.sobol.analyze`` (S1: Saltelli et al. 2010;
    ST: Jansen 1999), on the cases in their design order; a controller with any run without a
    value of the metric (or any case missing) gets rows whose method is "not computed: K runs
    have no value". On any other design: RBD-FAST (``SALib.analyze.rbd_fast``), a given-data
    estimator of S1 that suits an arbitrary sample, over the runs with a value (``n``); no ST
    (the method says "total indices need design = saltelli").

    Parameters
    ----------
    df : pandas.DataFrame
        The campaign table (:func:`afsmc.campaign.load`): columns ``case``, ``controller``,
        the factors' dotted keys and the metrics.
    plan_or_manifest : CampaignPlan or dict
        The campaign's plan, or its manifest (keys ``design``, ``factors``, ``n_cases``).
    controllers : sequence of str
        The controllers analysed, in this order.
    metrics : sequence of str
        The metric columns analysed (continuous ones: :data:`DEFAULT_METRICS`).
    seed : int
        Seeds the bootstraps (and the RBD-FAST shuffle): the same seed, the same intervals.

    Returns
    -------
    list of dict
        One row per controller, metric and factor (:data:`COLUMNS`): controller, metric,
        factor, method, n (runs used, or the runs of the controller when not computed), S1,
        S1_ci_low, S1_ci_high, ST, ST_ci_low, ST_ci_high (None where not computed or not
        defined).

    Raises
    ------
    InputError
        For a metric or factor that is not a column of ``df``.
    """
    design, factors, n_cases = _design_of(plan_or_manifest)
    for what, names in (("metrics", metrics), ("factors", factors)):
        missing = [m for m in names if m not in df.columns]
        if missing:
            raise InputError("sensitivity_rows", what, "columns of the campaign table",
                             ", ".join(map(repr, missing)) + " not among its columns")
    rows: list[dict] = []
    if not factors:
        return rows
    problem = {"num_vars": len(factors), "names": list(factors),
               "bounds": [[0.0, 1.0]] * len(factors)}
    for ci, c in enumerate(controllers):
        sub = df[df["controller"] == c].sort_values("case")
        for mi, metric in enumerate(metrics):
            y = sub[metric].to_numpy(dtype=float, na_value=np.nan)
            if "failed" in sub.columns:   # a failed run (tracking lost flies on: it has a
                # value) is another regime, whose outliers would drive the indices
                y = np.where(sub["failed"].to_numpy(dtype=bool), np.nan, y)
            s = _salib_seed(seed, ci, mi)
            if design == "saltelli":
                rows += _sobol_rows(c, metric, factors, problem, sub, y, n_cases, s)
            else:
                x = np.column_stack([factor_numbers(sub[f])[0] for f in factors])
                rows += _rbd_rows(c, metric, factors, problem, x, y, s)
    return rows


def _sobol_rows(c, metric, factors, problem, sub, y, n_cases, seed) -> list[dict]:
    from SALib.analyze import sobol as salib_sobol
    n = len(y)
    cases = sub["case"].to_numpy()
    missing = n_cases - len(np.unique(cases))
    empty = int((~np.isfinite(y)).sum())
    why = None
    if missing:
        why = f"not computed: {missing:,} of {n_cases:,} cases have no run"
    elif empty:
        why = (f"not computed: {empty:,} runs failed or have no value (the Saltelli "
               "estimator needs every case)")
    elif np.ptp(y) == 0:
        why = "not computed: the metric is the same in every run"
    if why:
        return [_row(c, metric, f, why, n) for f in factors]
    d = len(factors)
    resamples = sobol_resamples(n // (d + 2))
    si = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=resamples,
                             conf_level=CONFIDENCE, seed=seed)
    method = (f"sobol: S1 Saltelli 2010, ST Jansen 1999; {CONFIDENCE * 100:.0f} % bootstrap "
              f"({resamples} resamples)")
    return [_row(c, metric, f, method, n, si["S1"][j], si["S1_conf"][j], si["ST"][j],
                 si["ST_conf"][j]) for j, f in enumerate(factors)]


def _rbd_rows(c, metric, factors, problem, x, y, seed) -> list[dict]:
    from SALib.analyze import rbd_fast
    ok = np.isfinite(y) & np.isfinite(x).all(axis=1)
    n = int(ok.sum())
    dropped = len(y) - n
    without = (f"; {dropped:,} runs that failed or have no value left out (the indices "
               "describe the runs that did not fail)") if dropped else ""
    why = None
    if n < RBD_MIN_RUNS:
        why = (f"not computed: {n:,} runs with a value, fewer than {RBD_MIN_RUNS} "
               f"(RBD-FAST)")
    elif np.ptp(y[ok]) == 0:
        why = "not computed: the metric is the same in every run"
    if why:
        return [_row(c, metric, f, why, n) for f in factors]
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)                   # ties on a factor: random, not design order
    xs, ys = x[ok][order], y[ok][order]
    si = rbd_fast.analyze(problem, xs, ys, M=RBD_HARMONICS, num_resamples=RBD_RESAMPLES,
                          conf_level=CONFIDENCE, seed=rng)
    method = (f"rbd_fast: S1 only ({NO_TOTAL}); {CONFIDENCE * 100:.0f} % bootstrap "
              f"({RBD_RESAMPLES} resamples){without}")
    return [_row(c, metric, f, method, n, si["S1"][j], si["S1_conf"][j])
            for j, f in enumerate(factors)]


def failure_ranking_note(df) -> str | None:
    """A warning when the failures (or the runs that did not fail) are too few for any
    ranking of their causes, pooled over controllers as the summary's ranking is.

    The rule: fewer than :data:`MIN_EVENTS` (10) failures, or fewer than 10 runs that did not
    fail, of all the runs (ten events per estimated effect, Peduzzi et al. 1996). No run
    failed: None (there is nothing to rank, and the summary ranks against IAE).

    Parameters
    ----------
    df : pandas.DataFrame
        The campaign table: a ``failed`` column (bool), else ``status`` (failed: not "ok").

    Returns
    -------
    str or None
        The warning sentence, or None when the counts allow a ranking.
    """
    if "failed" in df.columns:
        failed = df["failed"].to_numpy(dtype=bool)
    else:
        failed = (df["status"] != "ok").to_numpy()
    n, k = len(failed), int(failed.sum())
    if k == 0:
        return None
    need = (f"a ranking of the causes of failure needs at least {MIN_EVENTS} runs that failed "
            f"and {MIN_EVENTS} that did not (ten events per estimated effect)")
    if k == n:
        return (f"Every one of the {n:,} runs failed: {need}, so no factor is ranked by "
                "failure; the metrics of the runs that flew to the end are the ones to read.")
    if k < MIN_EVENTS:
        return (f"Only {k:,} of {n:,} runs failed (pooled over controllers): too few for any "
                f"ranking of their causes ({need}); read the sensitivity indices of the "
                "continuous metrics instead.")
    if n - k < MIN_EVENTS:
        return (f"Only {n - k:,} of {n:,} runs did not fail (pooled over controllers): too "
                f"few for any ranking of the causes of failure ({need}).")
    return None


def _interval(r, key) -> str:
    v = r[key]
    if v is None:
        return "-"
    lo, hi = r[f"{key}_ci_low"], r[f"{key}_ci_high"]
    g = short_number
    return f"{g(v)} [{g(lo)}, {g(hi)}]" if lo is not None else g(v)


def sensitivity_markdown(rows, note: str | None = None) -> str:
    """The ``## What matters`` section: per controller and metric, the factors by their
    total (else first-order) index, with 95 % intervals and the method stated.

    Parameters
    ----------
    rows : list of dict
        :func:`sensitivity_rows`.
    note : str, optional
        :func:`failure_ranking_note`, shown as a warning first.

    Returns
    -------
    str
        Markdown, without a trailing newline.
    """
    lines = ["## What matters", ""]
    if note:
        lines += [f"**Warning.** {note}", ""]
    if not rows:
        lines.append("No factors: the cases differ by their seed only.")
        return "\n".join(lines)
    lines += ["Variance-based sensitivity of each metric to the factors: S1, the share of the "
              "metric's variance due to the factor alone; ST, with all its interactions (a "
              "factor whose ST is near 0 can be fixed anywhere in its range without changing "
              "the metric's variance). 95 % bootstrap intervals, "
              "S -+ z sd. Methods: sobol (design saltelli: S1 Saltelli 2010, ST Jansen "
              "1999) or rbd_fast (any other design: S1 only). docs/campaigns.md, "
              "\"What matters\".", ""]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["metric"]), []).append(r)
    for (c, metric), rs in groups.items():
        lines += [f"### {metric}, {c}", ""]
        methods = dict.fromkeys(r["method"] for r in rs)
        n = rs[0]["n"]
        if all(r["S1"] is None and r["ST"] is None for r in rs):
            lines += [f"{'; '.join(methods)} ({n:,} runs).", ""]
            continue
        lines += [f"Method: {'; '.join(methods)}; n = {n:,} runs.", "",
                  "| factor | S1 [95 %] | ST [95 %] |", "|---|---|---|"]

        def key(r):
            v = r["ST"] if r["ST"] is not None else r["S1"]
            return -(v if v is not None else -np.inf)
        for r in sorted(rs, key=key):
            st = _interval(r, "ST") if r["ST"] is not None else "-"
            lines.append(f"| `{r['factor']}` | {_interval(r, 'S1')} | {st} |")
        lines.append("")
    return "\n".join(lines).rstrip("\n")


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return format_number(float(v))
    return str(v)


def write_sensitivity_csv(rows, path) -> Path:
    """Write the rows as a strict CSV (:data:`COLUMNS`; numbers by
    :func:`afsmc.outputs.format_number`, never NaN or Infinity: a missing value is an empty
    cell), atomically.

    Parameters
    ----------
    rows : list of dict
        :func:`sensitivity_rows`.
    path : str or Path
        The file written.

    Returns
    -------
    Path
        ``path``.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r[k]) for k in COLUMNS])
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)
    return path
