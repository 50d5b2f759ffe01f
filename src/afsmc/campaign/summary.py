"""``afsmc campaign summary``: failure rates and metric distributions per controller.

* Failure rate: runs whose status is not ``ok`` (diverged, tracking lost, broke the surface,
  struck the seabed) over all runs of the controller, with the 95 % Wilson score interval
  (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = Phi^-1(0.975).
* Each metric over the runs that flew to the end (status ok, tracking lost, or a contact
  flown on; a run cut short has no metrics): median and 95th percentile with 95 % bootstrap
  intervals (``scipy.stats.bootstrap``, BCa up to 5,000 runs and percentile beyond, 2000
  resamples, seeded from the campaign's seed), and the worst value, which gets no
  interval: the bootstrap is not consistent for a sample maximum. The worst is the largest,
  but for ``min_depth``, ``min_clearance`` and ``surface_clearance``, where more is better:
  there the worst is the least and "p95" is the 5th percentile (the level 95 % of runs stay
  above).
  ``steady_state_error`` is summarised by its magnitude.

Files: ``summary.csv`` (one row per controller, statistic and metric: value, ci_low,
ci_high, n), ``summary.md`` (the same as tables), ``ecdf.png`` (empirical distribution of
IAE and RMS depth error per controller) and ``failure_map.png`` (the cases over the two
factors most associated with failure, coloured by status).
"""
from __future__ import annotations

import csv
import io
import math
import warnings
from pathlib import Path

import numpy as np
from scipy import stats

from ..outputs import format_number, short_number
from ..sim.online_metrics import HIGHER_IS_BETTER
from .columns import METRIC_NAMES, METRICS, factor_numbers
from .store import CampaignStore, load

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
#: Entropy added to the campaign seed for the bootstrap's generator (not a case's stream).
BOOTSTRAP_ENTROPY = 0xB0075
QUANTILES = (("median", 0.5), ("p95", 0.95))
#: Largest sample bootstrapped with BCa; its jackknife is O(n^2) in time and memory, so larger
#: samples get the percentile method.
BCA_MAX = 5000
#: Values one vectorised bootstrap call may hold (resamples x n): bounds its memory (~40 MB a copy).
BOOTSTRAP_BATCH_VALUES = 5_000_000


def wilson_interval(failures: int, n: int, confidence: float = CONFIDENCE) -> tuple[float,
                                                                                     float]:
    """The Wilson score interval of a binomial proportion ``failures / n``.

    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = failures / n, z the
    standard normal quantile Phi^-1(1/2 + confidence/2) (module docstring).

    Parameters
    ----------
    failures : int
        Runs that failed (0 <= failures <= n).
    n : int
        Runs in all.
    confidence : float
        Two-sided confidence level, in (0, 1) (default CONFIDENCE, 0.95).

    Returns
    -------
    (low, high) : tuple of float
        The interval, within [0, 1]: exactly 0 (1) at its lower (upper) end when no (every)
        run failed; (nan, nan) when n <= 0.
    """
    if n <= 0:
        return math.nan, math.nan
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = failures / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if failures == 0 else max(0.0, centre - half)    # exact at the ends, not 1e-16
    hi = 1.0 if failures == n else min(1.0, centre + half)
    return lo, hi


def quantile_interval(x: np.ndarray, q: float, rng: np.random.Generator,
                      confidence: float = CONFIDENCE) -> tuple[float, float]:
    """A bootstrap interval of the q-quantile of x: BCa up to BCA_MAX values, percentile
    beyond; (v, v) for constant data, NaN for fewer than 3 values."""
    x = np.asarray(x, dtype=float)
    if len(x) < 3:
        return math.nan, math.nan
    if np.ptp(x) == 0.0:
        return float(x[0]), float(x[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.bootstrap((x,), lambda s, axis: np.quantile(s, q, axis=axis),
                              n_resamples=BOOTSTRAP_RESAMPLES, confidence_level=confidence,
                              method="BCa" if len(x) <= BCA_MAX else "percentile",
                              batch=max(1, BOOTSTRAP_BATCH_VALUES // len(x)), rng=rng)
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):      # BCa undefined: percentile
        res = stats.bootstrap((x,), lambda s, axis: np.quantile(s, q, axis=axis),
                              n_resamples=BOOTSTRAP_RESAMPLES, confidence_level=confidence,
                              method="percentile",
                              batch=max(1, BOOTSTRAP_BATCH_VALUES // len(x)), rng=rng)
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return lo, hi


#: Statistics the paired bootstrap evaluates a block of resamples at a time (by ``axis``).
_AXIS_STATISTICS = {np.median: np.median, np.mean: np.mean}


def paired_interval(a: np.ndarray, b: np.ndarray, statistic, rng: np.random.Generator,
                    confidence: float = CONFIDENCE,
                    resamples: int = BOOTSTRAP_RESAMPLES) -> tuple[float, float, float]:
    """The paired difference ``statistic(a) - statistic(b)`` and its percentile-bootstrap
    interval at ``confidence``.

    Parameters
    ----------
    a, b : (n,) arrays
        One value per case under two controllers on the same cases and seeds (paired).
    statistic : callable
        Maps an (n,) array to a number (a mean, a quantile, a CVaR, ...).
    rng : numpy.random.Generator
        Draws the resampled cases: ``resamples`` times n case indices with replacement, the
        same indices for ``a`` and ``b`` (the pairing is kept).
    confidence : float
        Two-sided level: the interval is the (1 - confidence) / 2 and (1 + confidence) / 2
        quantiles of the resampled differences.
    resamples : int
        Bootstrap resamples.

    Returns
    -------
    (difference, low, high) : tuple of float
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or a.shape != b.shape or len(a) == 0:
        raise ValueError(f"paired_interval: two (n,) arrays of one length, found shapes "
                         f"{a.shape} and {b.shape}")
    n = len(a)
    diffs = np.empty(resamples)
    by_axis = _AXIS_STATISTICS.get(statistic)
    if by_axis is not None and n > 0:
        # the same draws as one call per resample (rows of one draw, in order), a block of
        # resamples at a time: the same numbers, without a Python loop per resample
        block = max(1, BOOTSTRAP_BATCH_VALUES // n)
        for r0 in range(0, resamples, block):
            r1 = min(resamples, r0 + block)
            idx = rng.integers(0, n, (r1 - r0, n))
            diffs[r0:r1] = by_axis(a[idx], axis=1) - by_axis(b[idx], axis=1)
    else:
        for r in range(resamples):
            idx = rng.integers(0, n, n)
            diffs[r] = statistic(a[idx]) - statistic(b[idx])
    tail = round((1.0 - confidence) / 2.0, 12)        # 0.025 exactly, not 0.025000000000000022
    lo, hi = np.quantile(diffs, [tail, 1.0 - tail])
    return float(statistic(a) - statistic(b)), float(lo), float(hi)


def summarize(df, controllers, seed: int) -> list[dict]:
    """Rows of summary.csv (module docstring) from the campaign table ``df``."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), BOOTSTRAP_ENTROPY]))
    rows = []
    for name in controllers:
        sub = df[df["controller"] == name]
        n = len(sub)
        k = int(sub["failed"].sum())
        lo, hi = wilson_interval(k, n)
        rows.append(dict(controller=name, statistic="failure_rate", metric="",
                         value=k / n if n else math.nan, ci_low=lo, ci_high=hi, n=n))
        for metric in METRIC_NAMES:
            x = sub[metric].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            if metric == "steady_state_error":
                x = np.abs(x)
            label = "|steady_state_error|" if metric == "steady_state_error" else metric
            more = metric in HIGHER_IS_BETTER     # its bad tail is the low one
            for stat, q in QUANTILES:
                q = 1.0 - q if more else q
                v = float(np.quantile(x, q)) if len(x) else math.nan
                lo, hi = quantile_interval(x, q, rng) if len(x) else (math.nan, math.nan)
                rows.append(dict(controller=name, statistic=stat, metric=label, value=v,
                                 ci_low=lo, ci_high=hi, n=len(x)))
            worst = (x.min() if more else x.max()) if len(x) else math.nan
            rows.append(dict(controller=name, statistic="worst", metric=label,
                             value=float(worst), ci_low=math.nan, ci_high=math.nan, n=len(x)))
            if metric == "settling_time":          # the quantiles cover settled runs only
                stepped = sub["overshoot_pct"].notna() & sub["settling_time"].isna()
                rows.append(dict(controller=name, statistic="not_settled", metric=label,
                                 value=float(stepped.sum()), ci_low=math.nan,
                                 ci_high=math.nan, n=int(sub["overshoot_pct"].notna().sum())))
    return rows


def ranked_factors(df, factors) -> list[tuple[str, float, str]]:
    """Factors by |Spearman rank correlation| with failure (pooled over controllers), or
    with IAE when no run failed (or every run did): (name, rho, against). Factors of
    strings (parameter sets) are left out: their values have no order."""
    failed = df["failed"].to_numpy(dtype=float)
    against = "failure" if 0 < failed.sum() < len(failed) else "IAE"
    y = failed if against == "failure" else df["IAE"].to_numpy(dtype=float)
    out = []
    for f in factors:
        x, labels = factor_numbers(df[f])
        if labels is not None:        # strings (parameter sets) have no order: no rank
            continue                  # correlation; "Where each controller wins" has them
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
            rho = 0.0
        else:
            rho = float(stats.spearmanr(x[ok], y[ok]).statistic)
        out.append((f, rho if math.isfinite(rho) else 0.0, against))
    return sorted(out, key=lambda r: -abs(r[1]))


def _csv(rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["controller", "statistic", "metric", "value", "ci_low", "ci_high", "n"])
    for r in rows:
        w.writerow([r["controller"], r["statistic"], r["metric"], format_number(r["value"]),
                    format_number(r["ci_low"]), format_number(r["ci_high"]), r["n"]])
    return buf.getvalue()


def _window_text(m: dict) -> str:
    """The base scenario's window of the windowed metrics, from the manifest."""
    doc = m.get("scenario") or {}
    w = doc.get("window")
    if isinstance(w, list) and len(w) == 2:
        return f"[{w[0]:g}, {w[1]:g}] s"
    return f"the whole run (0 to {doc.get('duration', '?')} s)"


def _markdown(manifest: dict, rows, ranking, status_counts) -> str:
    m = manifest
    units = dict(METRICS)
    lines = [f"# Campaign {m['campaign']}", "",
             f"{m['n_cases']:,} cases x {len(m['controllers'])} controllers; design "
             f"{m['design']}; seed {m['seed']}; base scenario `{m['spec']['scenario']}`; afsmc "
             f"{m['afsmc']}.", "", "## Factors", ""]
    if m["spec"]["factors"]:
        lines += ["| factor | distribution |", "|---|---|"]
        for name, f in m["spec"]["factors"].items():
            params = ", ".join(f"{k} = {v}" for k, v in f.items() if k != "distribution")
            lines.append(f"| `{name}` | {f['distribution']} ({params}) |")
    else:
        lines.append("None: the cases differ by their seed only (noise, waves).")
    independent = m["design"] == "monte_carlo"
    lines += ["", "## Failures", "",
              "A failure is any status but `ok` (diverged, tracking lost, broke the surface, "
              "struck the seabed). Interval: 95 % "
              "Wilson score" + ("." if independent else
                                f", which assumes independent random cases: under design "
                                f"`{m['design']}` read it as an approximation" +
                                (" (a grid is not a sample)." if m["design"] == "grid"
                                 else ".")) + " Every controller flies the same cases: "
              "overlapping intervals do not show that two controllers fail equally often "
              "(that needs a paired comparison on the cases where they differ).", "",
              "| controller | runs | failed | rate | 95 % interval | statuses |",
              "|---|---:|---:|---:|---|---|"]
    for r in rows:
        if r["statistic"] == "failure_rate":
            counts = ", ".join(f"{k} {v}" for k, v in status_counts[r["controller"]].items())
            failed = round(r["value"] * r["n"])
            lines.append(f"| {r['controller']} | {r['n']} | {failed} | {r['value']:.2%} | "
                         f"[{r['ci_low']:.2%}, {r['ci_high']:.2%}] | {counts} |")
    lines += ["", "## Metrics", "",
              "Over the runs that flew to the end (ok, tracking lost, or a contact flown on). "
              "Median and 95th "
              f"percentile with 95 % bootstrap intervals ({BOOTSTRAP_RESAMPLES} resamples; BCa "
              f"up to {BCA_MAX:,} runs, percentile beyond); the worst value has no interval "
              "(the bootstrap is not consistent for a sample maximum). For min_depth, "
              "min_clearance and surface_clearance, where more is better, the worst is the "
              "least value and p95 the 5th percentile. The window of rms_depth_error, "
              f"steady_state_error and E_*: {_window_text(m)}. Definitions: "
              "docs/campaigns.md.", ""]
    metrics = [r["metric"] for r in rows if r["statistic"] == "median"]
    for metric in dict.fromkeys(metrics):
        unit = units.get(metric.strip("|"), "")
        lines += [f"### {metric} ({unit})", "",
                  "| controller | n | median [95 %] | p95 [95 %] | worst |",
                  "|---|---:|---|---|---:|"]
        by = {}
        for r in rows:
            if r["metric"] == metric:
                by.setdefault(r["controller"], {})[r["statistic"]] = r
        for c, s in by.items():
            md, p95, w = s["median"], s["p95"], s["worst"]
            g = short_number
            lines.append(f"| {c} | {md['n']} | {g(md['value'])} [{g(md['ci_low'])}, "
                         f"{g(md['ci_high'])}] | {g(p95['value'])} [{g(p95['ci_low'])}, "
                         f"{g(p95['ci_high'])}] | {g(w['value'])} |")
        unsettled = {c: s["not_settled"] for c, s in by.items() if "not_settled" in s}
        if unsettled:
            lines += ["", "Over the runs that settled; did not settle by the end: " + ", ".join(
                f"{c} {int(r['value'])} of {r['n']}" for c, r in unsettled.items()) + "."]
        lines.append("")
    if ranking:
        lines += ["## Factors that matter", "",
                  f"|Spearman rank correlation| of each factor with {ranking[0][2]}, pooled "
                  "over controllers (the failure map plots the first two).", "",
                  "| factor | rho |", "|---|---:|"]
        lines += [f"| `{f}` | {rho:+.3f} |" for f, rho, _ in ranking]
        lines.append("")
    return "\n".join(lines)


#: The metrics the summary compares pairwise (every controller against every other).
PAIRED_METRICS = ("IAE", "rms_depth_error", "peak_depth_error", "rms_fin_rate",
                  "fin_reversal_rate", "min_depth")


def answer_sections(df, m: dict, store) -> tuple[list[str], list[Path]]:
    """The sections of summary.md that give the answer, and their data files: the paired
    comparisons (:mod:`.paired`; ``paired.csv``), where each controller wins
    (:mod:`.conditional`; ``conditional.parquet`` and its figures) and what matters
    (:mod:`.sensitivity`; ``sensitivity.csv``), each seeded from the campaign's seed.

    Parameters
    ----------
    df : pandas.DataFrame
        The campaign table (:func:`afsmc.campaign.load`).
    m : dict
        The campaign's manifest.
    store : CampaignStore
        The folder the files go to (atomically).

    Returns
    -------
    (list of str, list of Path)
        The Markdown sections and the files written.
    """
    from .conditional import write_conditional
    from .paired import best_by_metric, paired_csv, paired_markdown, paired_rows
    from .sensitivity import (failure_ranking_note, sensitivity_markdown, sensitivity_rows,
                              write_sensitivity_csv)
    controllers, factors = list(m["controllers"]), list(m["factors"])
    sections, paths = [], []
    if len(controllers) > 1:
        rows = paired_rows(df, controllers, metrics=list(PAIRED_METRICS), seed=m["seed"])
        sections.append(paired_markdown(rows, best_by_metric(rows, controllers),
                                        scope=f"the campaign's {df['case'].nunique()} cases"))
        paths.append(store.write_text("paired.csv", paired_csv(rows)))
        if factors:
            text, files = write_conditional(df, controllers, factors, store, m["seed"],
                                            title=m["campaign"])
            sections.append(text)
            paths += files
    if factors:
        rows = sensitivity_rows(df, m, controllers, seed=m["seed"])
        sections.append(sensitivity_markdown(rows, failure_ranking_note(df)))
        paths.append(write_sensitivity_csv(rows, store.folder / "sensitivity.csv"))
    return sections, paths


def write_summary(store: CampaignStore, progress: bool = False) -> list[Path]:
    """Write summary.csv, summary.md (with the answer's sections, :func:`answer_sections`),
    ecdf.png and failure_map.png into the (finished) campaign folder; returns their paths.
    Each file is written atomically. With ``progress``, a line on stderr first (the
    bootstraps of a large campaign take tens of seconds)."""
    from ..jit import write_line
    from .figures import plot_ecdf, plot_failure_map
    from .sensitivity import failure_ranking_note
    m = store.manifest
    if progress:
        write_line(f"afsmc: summarising {m['campaign']}: failure rates, paired comparisons, "
                   "where each controller wins, what matters (bootstrap intervals)...")
    df = load(store.folder)
    rows = summarize(df, m["controllers"], m["seed"])
    ranking = ranked_factors(df, m["factors"])
    counts = {c: df[df["controller"] == c]["status"].value_counts().sort_index().to_dict()
              for c in m["controllers"]}
    sections, extra = answer_sections(df, m, store)
    note = failure_ranking_note(df)
    shown = [] if note and ranking and ranking[0][2] == "failure" else ranking
    text = _markdown(m, rows, shown, counts) + "\n" + "\n\n".join(sections)
    paths = [store.write_text("summary.csv", _csv(rows)),
             store.write_text("summary.md", text.rstrip("\n") + "\n"), *extra]
    paths.append(plot_ecdf(df, m["controllers"], store, m["campaign"]))
    paths.append(plot_failure_map(df, m["controllers"], [f for f, _, _ in ranking[:2]],
                                  store, m["campaign"]))
    return paths
