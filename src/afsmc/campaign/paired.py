"""Paired comparisons of controllers on the same cases (common random numbers).

Every controller of a campaign flies the same cases with the same seeds, so two controllers
are compared case by case: the difference of a metric on one case removes what the case
itself contributes (its factor values, its noise, its waves), and what is left is the
controllers' difference. For each metric and each pair of controllers (a, b), over the cases
where both flew to the end (both values finite):

* d_i = x_a,i - x_b,i, i = 1 .. n (``steady_state_error`` by its magnitude, |x|);
* the **median** of the d_i with its 95 % percentile-bootstrap interval, resampling the cases
  (:func:`afsmc.campaign.summary.paired_interval`, 2000 resamples, seeded from the campaign's
  seed, the metric and the pair: the same numbers whatever the order of the controllers), and
  the **mean** of the d_i (no interval; the median is the estimate that is judged);
* **wins / ties / losses**: cases where a is better than b / equal / worse; better is lower,
  but for ``min_depth`` and ``min_clearance`` (:data:`afsmc.sim.online_metrics.
  HIGHER_IS_BETTER`), where it is higher. A tie is |d_i| <= TIE_RTOL max(|x_a,i|, |x_b,i|)
  (TIE_RTOL = 1e-9: equal up to rounding, two exact zeros included);
* the **Wilcoxon signed-rank** test of "d is symmetric about 0" (``scipy.stats.wilcoxon``,
  two-sided) on the untied cases: W+ = sum of the ranks of |d_i| over d_i > 0 (ties dropped
  first, Wilcoxon's own treatment of zeros, ``zero_method="wilcox"``); exact null
  distribution up to 50 untied cases without tied ranks, the normal approximation beyond.
  With fewer than MIN_PAIRS (10) untied cases there is no test (p = nan);
* **Holm's** step-down correction over the tested pairs of that metric (the family: one
  metric, all pairs of controllers, or each controller against the reference): with the m
  p-values sorted, p_(1) <= ... <= p_(m), the adjusted p~_(i) = min(1, max_{j <= i}
  (m - j + 1) p_(j)). It keeps the probability of any false "different" within the metric
  at alpha; metrics are separate families (no correction across them).

Failures (status not ``ok``) per pair, over the cases both flew (a row each): the
discordant cases, a failed and b did not (n_ab) and b failed and a did not (n_ba), and
**McNemar's exact test**: under "equally likely to fail", n_ab ~ Binomial(n_ab + n_ba, 1/2),
p = min(1, 2 P(X <= min(n_ab, n_ba))) (no test without a discordant case); the difference of
the failure rates, (n_ab - n_ba) / n, with its paired bootstrap interval; Holm over the
pairs, failures their own family.

A controller is **best** on a metric when it is *separated* from every other controller: in
each of its pairs, Holm-adjusted p < alpha and the median difference's interval excludes 0
on its side. Otherwise no controller is marked (``best_by_metric``): a ranking by point
estimates alone would be a ranking of noise.

The tests and intervals treat the cases as independent draws (``monte_carlo``); for Latin
hypercube and Sobol designs they are approximations, for a grid descriptive only.
"""
from __future__ import annotations

import csv
import io
import math
import zlib
from pathlib import Path

import numpy as np
from scipy import stats

from ..errors import InputError
from ..outputs import format_number, short_number
from ..sim.online_metrics import HIGHER_IS_BETTER
from .columns import METRIC_NAMES, METRICS
from .summary import BOOTSTRAP_RESAMPLES, CONFIDENCE, paired_interval

#: Relative tolerance of a tie: |a - b| <= TIE_RTOL max(|a|, |b|).
TIE_RTOL = 1e-9
#: Fewest untied cases for the Wilcoxon test, and fewest cases for a bootstrap interval.
MIN_PAIRS = 10
#: The metrics compared by default: every metric column of the campaign table.
DEFAULT_METRICS = METRIC_NAMES
#: The name of the failure comparison in the rows.
FAILURE = "failed"
#: Entropy mixed into the seed of the paired bootstrap (not a case's stream).
PAIRED_ENTROPY = 0x9A1ED
#: Columns of paired.csv, in order.
COLUMNS = ("metric", "a", "b", "reference", "better", "n", "difference", "ci_low", "ci_high",
           "mean_difference", "wins", "ties", "losses", "both_failed", "test", "p", "p_holm")


def holm(p) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values.

    With the m finite p-values sorted, p_(1) <= ... <= p_(m):
    p~_(i) = min(1, max_{j <= i} (m - j + 1) p_(j)). Rejecting where p~ < alpha keeps the
    family-wise error rate at alpha, for any dependence between the tests.

    Parameters
    ----------
    p : sequence of float
        The family's p-values; NaN marks a comparison that was not tested (not in the
        family, m counts the finite ones).

    Returns
    -------
    numpy.ndarray
        The adjusted p-values, in the order given; NaN where ``p`` was NaN.
    """
    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = len(idx)
    if m == 0:
        return out
    order = idx[np.argsort(p[idx], kind="stable")]
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out[order] = adjusted
    return out


def mcnemar_exact(n_ab: int, n_ba: int) -> float:
    """McNemar's exact two-sided p-value from the discordant counts.

    p = min(1, 2 P(X <= min(n_ab, n_ba))), X ~ Binomial(n_ab + n_ba, 1/2).

    Parameters
    ----------
    n_ab : int
        Cases where a failed and b did not.
    n_ba : int
        Cases where b failed and a did not.

    Returns
    -------
    float
        The p-value; NaN without a discordant case (no test).
    """
    n = int(n_ab) + int(n_ba)
    if n == 0:
        return math.nan
    return float(stats.binomtest(int(n_ab), n, 0.5).pvalue)


def _rng(seed: int, metric: str, x: str, y: str) -> np.random.Generator:
    tag = zlib.crc32(f"{metric}\0{x}\0{y}".encode())
    return np.random.default_rng(np.random.SeedSequence([int(seed), PAIRED_ENTROPY, tag]))


def _flip(row: dict) -> dict:
    """The row of (b, a) from that of (a, b): differences negated, wins and losses swapped."""
    r = dict(row, a=row["b"], b=row["a"], wins=row["losses"], losses=row["wins"])
    r["difference"] = -row["difference"]
    r["mean_difference"] = -row["mean_difference"]
    r["ci_low"], r["ci_high"] = -row["ci_high"], -row["ci_low"]
    return r


def _metric_row(metric, x, y, va, vb, seed, confidence, resamples) -> dict:
    ok = np.isfinite(va) & np.isfinite(vb)
    va, vb = va[ok], vb[ok]
    if metric == "steady_state_error":
        va, vb = np.abs(va), np.abs(vb)
    d = va - vb
    n = len(d)
    tie = np.abs(d) <= TIE_RTOL * np.maximum(np.abs(va), np.abs(vb))
    higher = metric in HIGHER_IS_BETTER
    better = (d > 0) if higher else (d < 0)               # x better than y
    wins, ties = int((better & ~tie).sum()), int(tie.sum())
    losses = n - wins - ties
    if n >= MIN_PAIRS:
        diff, lo, hi = paired_interval(d, np.zeros(n), np.median, _rng(seed, metric, x, y),
                                       confidence, resamples)
    else:
        diff = float(np.median(d)) if n else math.nan
        lo = hi = math.nan
    p, test = math.nan, ""
    if n - ties >= MIN_PAIRS:
        p = float(stats.wilcoxon(d[~tie], zero_method="wilcox").pvalue)
        test = "wilcoxon"
    return dict(metric=metric, a=x, b=y, better="higher" if higher else "lower", n=n,
                difference=diff, ci_low=lo, ci_high=hi,
                mean_difference=float(d.mean()) if n else math.nan,
                wins=wins, ties=ties, losses=losses, both_failed=None, test=test, p=p)


def _failure_row(x, y, fa, fb, seed, confidence, resamples) -> dict:
    n = len(fa)
    n_ab, n_ba = int((fa & ~fb).sum()), int((fb & ~fa).sum())
    both = int((fa & fb).sum())
    d = fa.astype(float) - fb.astype(float)
    if n >= MIN_PAIRS:
        diff, lo, hi = paired_interval(d, np.zeros(n), np.mean, _rng(seed, FAILURE, x, y),
                                       confidence, resamples)
    else:
        diff, lo, hi = (float(d.mean()) if n else math.nan), math.nan, math.nan
    p = mcnemar_exact(n_ab, n_ba)
    return dict(metric=FAILURE, a=x, b=y, better="lower", n=n, difference=diff, ci_low=lo,
                ci_high=hi, mean_difference=diff, wins=n_ba, ties=n - n_ab - n_ba,
                losses=n_ab, both_failed=both, test="" if math.isnan(p) else "mcnemar_exact",
                p=p)


def paired_rows(df, controllers, metrics=None, seed: int = 0, reference: str | None = None,
                confidence: float = CONFIDENCE,
                resamples: int = BOOTSTRAP_RESAMPLES) -> list[dict]:
    """The paired comparisons of a campaign table (module docstring): one row per metric
    (and the failures) and pair of controllers.

    For the pair (a, b) and a metric: d_i = x_a,i - x_b,i over the n cases both flew, the
    median of d with its percentile-bootstrap interval, the mean of d, wins / ties / losses
    of a (tie: |d_i| <= TIE_RTOL max(|x_a,i|, |x_b,i|)), the Wilcoxon signed-rank p-value on
    the untied cases (none below MIN_PAIRS of them) and its Holm adjustment over the pairs
    of that metric. For the failures (metric ``"failed"``): the difference of the failure
    rates with its interval, wins = cases only b failed, losses = cases only a failed, ties
    = the concordant cases (``both_failed`` of them failed under both), McNemar's exact
    p-value and its Holm adjustment over the pairs.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign table (docs/campaigns.md): columns ``case``, ``controller``, ``failed``
        and the metric columns (null or NaN where a run has none); one row per case and
        controller.
    controllers : sequence of str
        The controllers compared, at least two, each in ``df``; the pairs (a, b) follow this
        order (a before b).
    metrics : sequence of str, optional
        Metric columns to compare (default DEFAULT_METRICS, every metric column the table
        has).
    seed : int
        Seeds the bootstrap; each (metric, pair) draws from its own stream, derived from
        ``seed``, the metric and the two names, so a row does not depend on which other
        rows are computed, nor on the order of ``controllers``.
    reference : str, optional
        Compare each other controller against this one (pairs (c, reference)) instead of
        every pair.
    confidence : float
        Two-sided level of the intervals (default 0.95).
    resamples : int
        Bootstrap resamples (default 2000).

    Returns
    -------
    list of dict
        Keys COLUMNS: ``metric``, ``a``, ``b``, ``reference`` ("" for all pairs),
        ``better`` ("lower" or "higher"), ``n``, ``difference`` (median of a - b; failures:
        failure rate of a minus that of b), ``ci_low``, ``ci_high``, ``mean_difference``,
        ``wins``, ``ties``, ``losses`` (of a), ``both_failed`` (failures only, else None),
        ``test`` ("wilcoxon", "mcnemar_exact" or "" when not tested), ``p``, ``p_holm``
        (NaN when not tested). Metrics in the order given, failures last; within a metric,
        the pairs in the order of ``controllers``.

    Raises
    ------
    InputError
        Fewer than two controllers, a controller not in the table, an unknown metric or one
        the table lacks, a reference that is not one of ``controllers``, a missing column,
        or a case flown twice by one controller.
    """
    controllers = list(controllers)
    if len(controllers) < 2 or len(set(controllers)) != len(controllers):
        raise InputError("<argument>", "controllers", "at least two distinct controllers",
                         repr(controllers))
    for col in ("case", "controller", "failed"):
        if col not in df.columns:
            raise InputError("<argument>", "df", f"a campaign table with a column '{col}'",
                             f"columns {list(df.columns)}")
    present = set(df["controller"].unique())
    for c in controllers:
        if c not in present:
            raise InputError("<argument>", "controllers",
                             f"controllers of the table ({', '.join(sorted(map(str, present)))})",
                             f"'{c}'")
    if metrics is None:
        metrics = [m for m in DEFAULT_METRICS if m in df.columns]
    metrics = list(metrics)
    for m in metrics:
        if m not in METRIC_NAMES:
            raise InputError("<argument>", "metrics", "metric columns of the campaign table "
                             f"({', '.join(METRIC_NAMES)})", f"'{m}'")
        if m not in df.columns:
            raise InputError("<argument>", "metrics", f"a table with the column '{m}'",
                             "no such column")
    if reference is not None and reference not in controllers:
        raise InputError("<argument>", "reference", f"one of {controllers}", f"'{reference}'")
    sub = df[df["controller"].isin(controllers)]
    dup = sub.duplicated(["case", "controller"])
    if dup.any():
        r = sub[dup].iloc[0]
        raise InputError("<argument>", "df", "one row per case and controller",
                         f"case {r['case']} twice under {r['controller']}")
    by = {c: sub[sub["controller"] == c].set_index("case") for c in controllers}
    if reference is None:
        pairs = [(a, b) for i, a in enumerate(controllers) for b in controllers[i + 1:]]
    else:
        pairs = [(c, reference) for c in controllers if c != reference]

    def aligned(x, y):
        cases = by[x].index.intersection(by[y].index).sort_values()
        return by[x].loc[cases], by[y].loc[cases]

    rows = []
    for metric in [*metrics, FAILURE]:
        block = []
        for a, b in pairs:
            x, y = sorted((a, b))                  # computed in one orientation: order-free
            tx, ty = aligned(x, y)
            if metric == FAILURE:
                row = _failure_row(x, y, tx["failed"].to_numpy(dtype=bool),
                                   ty["failed"].to_numpy(dtype=bool), seed, confidence,
                                   resamples)
            else:
                row = _metric_row(metric, x, y, tx[metric].to_numpy(dtype=float,
                                                                    na_value=np.nan),
                                  ty[metric].to_numpy(dtype=float, na_value=np.nan), seed,
                                  confidence, resamples)
            row = row if (x, y) == (a, b) else _flip(row)
            row["reference"] = reference or ""
            block.append(row)
        for row, q in zip(block, holm([r["p"] for r in block])):
            row["p_holm"] = float(q)
        rows += [{k: r[k] for k in COLUMNS} for r in block]
    return rows


def _favours(row: dict, name: str, alpha: float) -> bool:
    """Whether the row separates ``name`` from the other controller, in ``name``'s favour."""
    if not (math.isfinite(row["p_holm"]) and row["p_holm"] < alpha):
        return False
    lo, hi = row["ci_low"], row["ci_high"]
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return False
    a_better = (lo > 0) if row["better"] == "higher" else (hi < 0)
    b_better = (hi < 0) if row["better"] == "higher" else (lo > 0)
    return a_better if row["a"] == name else (b_better if row["b"] == name else False)


def verdict(row: dict, alpha: float = 0.05) -> str:
    """The pair's verdict: the name of the better controller where the two are separated
    (Holm-adjusted p < alpha and the interval excluding 0 on its side), else "".

    Parameters
    ----------
    row : dict
        A row of :func:`paired_rows`.
    alpha : float
        Family-wise level.

    Returns
    -------
    str
        ``row["a"]``, ``row["b"]`` or "".
    """
    for name in (row["a"], row["b"]):
        if _favours(row, name, alpha):
            return name
    return ""


def best_by_metric(rows, controllers, alpha: float = 0.05) -> dict:
    """The controller separated from every other one, per metric, where there is one.

    c is best on a metric when, for every other controller o, the row of the pair (c, o)
    (either orientation) has Holm-adjusted p < alpha and a median-difference interval that
    excludes 0 on c's side (lower, or higher for HIGHER_IS_BETTER; failures: a lower
    failure rate). Rows of a comparison against a reference hold only the reference's pairs:
    there only a two-controller comparison can mark a best.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`paired_rows`.
    controllers : sequence of str
        The controllers that compete (each must appear in ``rows``).
    alpha : float
        Family-wise level of each metric, in (0, 1).

    Returns
    -------
    dict
        Metric (and ``"failed"``) -> the best controller's name, or None where no
        controller is separated; metrics in the order of ``rows``.

    Raises
    ------
    InputError
        ``alpha`` outside (0, 1), or a controller absent from ``rows``.
    """
    if not (isinstance(alpha, (int, float)) and 0.0 < alpha < 1.0):
        raise InputError("<argument>", "alpha", "a level in (0, 1)", repr(alpha))
    controllers = list(controllers)
    named = {r["a"] for r in rows} | {r["b"] for r in rows}
    for c in controllers:
        if c not in named:
            raise InputError("<argument>", "controllers", "controllers of the rows "
                             f"({', '.join(sorted(named))})", f"'{c}'")
    by_metric: dict[str, dict] = {}
    for r in rows:
        by_metric.setdefault(r["metric"], {})[frozenset((r["a"], r["b"]))] = r
    best = {}
    for metric, pairs in by_metric.items():
        best[metric] = None
        for c in controllers:
            others = [o for o in controllers if o != c]
            if others and all(frozenset((c, o)) in pairs
                              and _favours(pairs[frozenset((c, o))], c, alpha)
                              for o in others):
                best[metric] = c
                break
    return best


def _p(p: float, alpha: float) -> str:
    if not math.isfinite(p):
        return "not tested"
    text = f"{p:.2g}" if p >= 1e-4 else "< 1e-4"
    return f"**{text}**" if p < alpha else text


def paired_markdown(rows, best, alpha: float = 0.05, scope: str = "") -> str:
    """The "## Paired comparisons" section of a summary: how the comparisons are made, the
    best controller of each metric where one is separated, and one table per metric.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`paired_rows`.
    best : dict
        :func:`best_by_metric` of those rows (at the same ``alpha``).
    alpha : float
        Family-wise level used for ``best``, printed on the page.
    scope : str
        Which cases and controllers, e.g. "the held-out cases, tuned gains": stated first.

    Returns
    -------
    str
        Markdown, from its "## Paired comparisons" heading, ending with a newline.
    """
    units = dict(METRICS)
    lines = ["## Paired comparisons", ""]
    if not rows:
        return "\n".join(lines + ["Fewer than two controllers: nothing to compare.", ""])
    ref = rows[0]["reference"]
    level = f"{100 * CONFIDENCE:g} %"
    family = (f"each controller against {ref}" if ref else "every pair of controllers")
    lines += [("On " + scope + ": e" if scope else "E") + "very controller flies the same "
              "cases with the same seeds, so controllers are compared case by case: for a "
              "pair (a, b), d = a - b on each case both flew to the end "
              "(`steady_state_error` by magnitude). Shown: the median of d with a "
              f"{level} percentile-bootstrap interval over the cases, the mean of d, the "
              "cases where a is better / tied / worse (better: lower, but higher for "
              "min_depth, min_clearance and surface_clearance; tied: |d| <= "
              f"{TIE_RTOL:g} x the larger magnitude), and the two-sided Wilcoxon signed-rank p-value on the untied "
              f"cases (not tested below {MIN_PAIRS} of them). Failures: the cases where only "
              "one of the two failed, McNemar's exact test on them, and the difference of "
              "the failure rates with its bootstrap interval.", "",
              f"Multiple comparisons: p-values are Holm-adjusted; the family is one metric "
              f"over {family} (failures are their own family), so the chance of any false "
              f"\"different\" within a metric is at most alpha = {alpha:g}; there is no "
              "correction across metrics. A pair is *separated* when its Holm-adjusted "
              "p < alpha and the interval of the median difference excludes 0; a controller "
              "is marked best on a metric only when it is separated, in its favour, from "
              "every other one. The tests assume independent cases (design monte_carlo); "
              "for other designs read them as approximations.", "",
              "| metric | best (separated from every other controller) |", "|---|---|"]
    for metric, b in best.items():
        label = "|steady_state_error|" if metric == "steady_state_error" else metric
        lines.append(f"| {label} | {b if b else 'none: no controller is separated'} |")
    lines.append("")
    g = short_number
    for metric in dict.fromkeys(r["metric"] for r in rows):
        block = [r for r in rows if r["metric"] == metric]
        m = sum(math.isfinite(r["p"]) for r in block)
        if metric == FAILURE:
            lines += [f"### Failures (Holm over {m} tested pairs)", "",
                      "| pair (a - b) | n | only a failed | only b failed | both failed | "
                      f"failure rate a - b [{level}] | p McNemar exact (Holm) | separated |",
                      "|---|---:|---:|---:|---:|---|---|---|"]
            for r in block:
                lines.append(f"| {r['a']} - {r['b']} | {r['n']} | {r['losses']} | "
                             f"{r['wins']} | {r['both_failed']} | {g(r['difference'])} "
                             f"[{g(r['ci_low'])}, {g(r['ci_high'])}] | "
                             f"{_p(r['p_holm'], alpha)} | "
                             f"{verdict(r, alpha) or 'no'} |")
        else:
            label = "|steady_state_error|" if metric == "steady_state_error" else metric
            direction = "higher" if block[0]["better"] == "higher" else "lower"
            lines += [f"### {label} ({units.get(metric, '')}; {direction} is better; best: "
                      f"{best.get(metric) or 'none separated'}; Holm over {m} tested pairs)",
                      "", f"| pair (a - b) | n | median a - b [{level}] | mean a - b | "
                      "a better / tied / worse | p Wilcoxon (Holm) | separated |",
                      "|---|---:|---|---:|---|---|---|"]
            for r in block:
                lines.append(f"| {r['a']} - {r['b']} | {r['n']} | {g(r['difference'])} "
                             f"[{g(r['ci_low'])}, {g(r['ci_high'])}] | "
                             f"{g(r['mean_difference'])} | {r['wins']} / {r['ties']} / "
                             f"{r['losses']} | {_p(r['p_holm'], alpha)} | "
                             f"{verdict(r, alpha) or 'no'} |")
        lines.append("")
    return "\n".join(lines)


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format_number(float(v))
    return str(v)


def paired_csv(rows) -> str:
    """paired.csv's text: a header (COLUMNS) and one line per row.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`paired_rows`.

    Returns
    -------
    str
        Strict CSV: numbers to 12 significant digits, an empty cell for NaN or None (never
        ``nan`` or ``inf``).
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in COLUMNS])
    return buf.getvalue()


def write_paired_csv(rows, path) -> Path:
    """Write :func:`paired_csv` of ``rows`` to ``path``.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`paired_rows`.
    path : str or pathlib.Path
        The file written (replaced if it exists).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.write_text(paired_csv(rows))
    return path
