"""Where each controller wins: a metric conditioned on the factors, and a winner per bin.

Every controller of a campaign flies the same cases on the same seeds (common random numbers),
so two controllers are compared *paired*, case by case, never by their marginal intervals.

* **Bins.** A factor's bins are over the cases, not the runs: the cases are cut at the
  quantiles of the factor's values (``bins`` bins of about equal counts; tied quantiles merge
  bins), and every controller is read on the same bins. A factor with few distinct values (at
  most ``max(bins, DISCRETE_MAX)``, e.g. a ``choice`` or a grid) uses each value as its bin.
  A pair of factors is binned on each factor alone, and its cells are the product.
* **Per bin and controller**: the runs (``n``), the runs that flew to the end (``n_flown``:
  the metric is finite), the median of the metric over those with its 95 % bootstrap interval
  (:func:`afsmc.campaign.summary.quantile_interval`), and the failure rate over all its runs
  with its 95 % Wilson interval (:func:`afsmc.campaign.summary.wilson_interval`).
* **Winner.** A controller is *separated* in a bin when, against every other controller,
  the median of the paired differences d_i = x_c,i - x_o,i over the bin's cases where both
  flew (case by case: common random numbers) has a bootstrap interval excluding 0 in its
  favour (:func:`afsmc.campaign.summary.paired_interval` of the d_i, 2000 resamples, 95 %;
  better: less, or more for the metrics in :data:`afsmc.sim.online_metrics.HIGHER_IS_BETTER`;
  at least ``MIN_PAIRED`` paired cases). The controllers are tried in the order of their
  medians; the first separated one is the bin's *winner* (and *leader*); with none, the
  *leader* is the best median and the bin is "none separated". The *margin* is how much
  better the leader is than its closest rival (the weakest of its claims: the median paired
  difference), in the metric's unit, positive when the leader is better, with that interval.
  The median of the paired differences, not the difference of the medians: only the first
  compares the controllers on the same cases (they can differ in sign).

Requiring every pairwise interval to exclude 0 is an intersection-union test: the claim "the
leader is best" is made at 95 % in each bin without a correction for the number of rivals.
Across bins there is none: with k bins and no real difference, about 0.05 k false winners
are expected. The medians are over the runs that flew: a controller that fails often in a bin
is read on its survivors, so read the failure rates beside the winner. ``steady_state_error``
is compared by its magnitude, like in the summary.
"""
from __future__ import annotations

import io
import math
import zlib
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..outputs import atomic_write_bytes, short_number
from ..sim.online_metrics import HIGHER_IS_BETTER
from .columns import METRIC_NAMES, METRICS, factor_numbers
from .summary import CONFIDENCE, paired_interval, quantile_interval, wilson_interval

#: What a bin without a winner says.
NONE_SEPARATED = "none separated"
#: A factor with at most max(bins, DISCRETE_MAX) distinct values uses its values as bins.
DISCRETE_MAX = 8
#: Fewest paired cases (both controllers flew) for a bin's comparison to be made at all.
MIN_PAIRED = 10
#: Entropy added to the seed for the conditional bootstraps (not a case's stream).
CONDITIONAL_ENTROPY = 0xC0D17
#: The data file and the figures written by :func:`write_conditional`.
PARQUET = "conditional.parquet"
FIGURE_BINS = "conditional.png"
FIGURE_MAP = "winner_map.png"

_SOURCE = "<argument>"


# --- checks ----------------------------------------------------------------------------------

def _check(df, controllers, factors, metric):
    for col in ("case", "controller", "failed"):
        if col not in df.columns:
            raise InputError(_SOURCE, "df", "a campaign table (afsmc.campaign.load) with "
                             "columns case, controller, failed", f"no column '{col}'")
    if metric not in METRIC_NAMES or metric not in df.columns:
        raise InputError(_SOURCE, "metric", f"a metric column ({', '.join(METRIC_NAMES)})",
                         repr(metric))
    present = set(df["controller"].unique())
    controllers = list(controllers)
    if not controllers:
        raise InputError(_SOURCE, "controllers", "at least one controller", "none")
    for c in controllers:
        if c not in present:
            raise InputError(_SOURCE, "controllers",
                             f"controllers of the table ({', '.join(sorted(map(str, present)))})",
                             f"unknown controller {c!r}")
    if len(set(controllers)) != len(controllers):
        raise InputError(_SOURCE, "controllers", "each controller once", repr(controllers))
    reserved = {"case", "controller", "failed", "status", "seed", *METRIC_NAMES}
    for f in factors:
        if f not in df.columns or f in reserved:
            raise InputError(_SOURCE, "factors", "factor columns of the table",
                             f"unknown factor {f!r}")
        from pandas.api.types import is_numeric_dtype, is_string_dtype
        if not (is_numeric_dtype(df[f]) or is_string_dtype(df[f])):
            raise InputError(_SOURCE, "factors", "a numeric factor or a factor of strings",
                             f"factor {f!r} of type {df[f].dtype}")
    return controllers


def _tables(df, controllers, metric):
    """(loss, value, failed, has_row): case x controller frames, cases sorted. ``loss`` is the
    metric oriented so that less is better; ``value`` the metric as reported."""
    sub = df[df["controller"].isin(controllers)]
    if sub.duplicated(["case", "controller"]).any():
        raise InputError(_SOURCE, "df", "one row per case and controller",
                         "repeated (case, controller) rows")
    sub = sub.sort_values(["case", "controller"], kind="stable")
    value = sub.pivot(index="case", columns="controller", values=metric)
    value = value.reindex(columns=controllers).astype(float)
    if metric == "steady_state_error":
        value = value.abs()
    failed = sub.pivot(index="case", columns="controller", values="failed")
    failed = failed.reindex(columns=controllers)
    has_row = failed.notna()
    failed = failed.fillna(False).astype(bool)
    loss = -value if metric in HIGHER_IS_BETTER else value
    return loss, value, failed, has_row


def _case_values(df, factor, cases):
    """The factor's value of each case (a factor is per case; the first row's), as numbers
    (a factor of strings: the index among its sorted values; :func:`_case_labels`)."""
    return _case_labels(df, factor, cases)[0]


def _case_labels(df, factor, cases):
    """(values, labels) of each case: :func:`afsmc.campaign.columns.factor_numbers`."""
    per_case = df.sort_values(["case", "controller"], kind="stable").groupby("case")[factor]
    return factor_numbers(per_case.first().reindex(cases))


def _bins_of(df, factor, cases, bins):
    """:func:`factor_bins` of a factor over the cases, and the label of each bin (a factor
    of strings: one bin per value, labelled by it; else None per bin)."""
    values, labels = _case_labels(df, factor, cases)
    if labels is None:
        index, edges, discrete = factor_bins(values, bins)
        return index, edges, discrete, [None] * len(edges)
    ok = np.isfinite(values)
    index = np.where(ok, np.nan_to_num(values), -1).astype(np.int64)
    return index, [(float(i), float(i)) for i in range(len(labels))], True, list(labels)


# --- bins ------------------------------------------------------------------------------------

def factor_bins(values, bins: int = 5):
    """The bins of a factor over the cases: quantile bins, or its values when it has few.

    Parameters
    ----------
    values : (n,) array
        The factor's value in each case (one value per case, not per run); NaN is binned
        nowhere.
    bins : int
        Quantile bins wanted (>= 1); tied quantiles merge bins, so there may be fewer.

    Returns
    -------
    (index, edges, discrete) : tuple
        ``index``, the bin of each case (-1 for NaN); ``edges``, one (low, high) per bin (for
        a discrete factor low = high = the value; the last quantile bin is closed, the others
        [low, high)); ``discrete``, whether the factor's values are its bins.
    """
    if not isinstance(bins, (int, np.integer)) or isinstance(bins, bool) or bins < 1:
        raise InputError(_SOURCE, "bins", "an integer >= 1", repr(bins))
    x = np.asarray(values, dtype=float)
    ok = np.isfinite(x)
    index = np.full(len(x), -1, dtype=np.int64)
    distinct = np.unique(x[ok])
    if len(distinct) == 0:
        return index, [], False
    if len(distinct) <= max(int(bins), DISCRETE_MAX):
        index[ok] = np.searchsorted(distinct, x[ok])
        return index, [(float(v), float(v)) for v in distinct], True
    edges = np.unique(np.quantile(x[ok], np.linspace(0.0, 1.0, int(bins) + 1)))
    k = len(edges) - 1
    index[ok] = np.clip(np.searchsorted(edges, x[ok], side="right") - 1, 0, k - 1)
    return index, [(float(edges[i]), float(edges[i + 1])) for i in range(k)], False


def _rng(seed, *key):
    words = [zlib.crc32(str(k).encode()) for k in key]
    return np.random.default_rng(np.random.SeedSequence([int(seed), CONDITIONAL_ENTROPY,
                                                         *words]))


# --- one group of cases ----------------------------------------------------------------------

def _group(loss, value, failed, has_row, mask, controllers, rng):
    """Rows (one per controller) of the cases ``mask``: counts, medians, failures, winner."""
    L = loss.to_numpy()[mask]
    V = value.to_numpy()[mask]
    F = failed.to_numpy()[mask]
    H = has_row.to_numpy()[mask]
    n_cases = int(mask.sum())
    rows = []
    medians = []
    for j, c in enumerate(controllers):
        x = V[:, j][np.isfinite(V[:, j])]
        n = int(H[:, j].sum())
        k = int(F[:, j][H[:, j]].sum())
        med = float(np.median(x)) if len(x) else math.nan
        lo, hi = quantile_interval(x, 0.5, rng) if len(x) else (math.nan, math.nan)
        flo, fhi = wilson_interval(k, n)
        rows.append(dict(controller=c, n_cases=n_cases, n=n, n_flown=len(x), median=med,
                         median_low=lo, median_high=hi,
                         failure_rate=k / n if n else math.nan, failure_low=flo,
                         failure_high=fhi))
        lx = L[:, j][np.isfinite(L[:, j])]
        medians.append(float(np.median(lx)) if len(lx) else math.inf)
    leader = rival = None
    margin = margin_lo = margin_hi = math.nan
    n_paired = 0
    winner = NONE_SEPARATED

    def claims(b):
        """Whether controller b is separated from every other one on the bin's cases (the
        median of the paired differences d = loss_b - loss_j, case by case, with its
        bootstrap interval excluding 0 on b's side), and its weakest claim."""
        separated, weakest = len(controllers) > 1, None
        for j, c in enumerate(controllers):
            if j == b:
                continue
            both = np.isfinite(L[:, b]) & np.isfinite(L[:, j])
            m = int(both.sum())
            if m < MIN_PAIRED:              # too few to compare: the weakest claim of all
                cand = (-math.inf, c, math.nan, math.nan, math.nan, m)
            else:
                d = L[both, b] - L[both, j]
                med, lo, hi = paired_interval(d, np.zeros_like(d), np.median, rng)
                # margin: how much better b is (its loss is less): -med, [-hi, -lo]
                cand = (-hi, c, -med, -hi, -lo, m)
            if not cand[0] > 0.0:
                separated = False
            if weakest is None or cand[0] < weakest[0]:
                weakest = cand
        return separated, weakest

    if np.isfinite(medians).any():
        # candidates by median (ties: the controllers' order); the first separated from
        # every other one wins; else the best median leads, "none separated"
        order = [int(j) for j in np.argsort(medians, kind="stable")
                 if math.isfinite(medians[j])]
        leader = controllers[order[0]]
        first = None
        for b in order:
            separated, weakest = claims(b)
            if first is None:
                first = weakest
            if separated:
                leader, winner, first = controllers[b], controllers[b], weakest
                break
        if first is not None:
            _, rival, margin, margin_lo, margin_hi, n_paired = first
    for r in rows:
        r.update(leader=leader, winner=winner, rival=rival, margin=margin,
                 margin_low=margin_lo, margin_high=margin_hi, n_paired=n_paired)
    return rows


def _frame(rows):
    import pandas as pd
    return pd.DataFrame(rows)


# --- public ----------------------------------------------------------------------------------

def conditional_table(df, controllers, factors, metric: str = "IAE", bins: int = 5,
                      seed: int = 0):
    """The metric of each controller conditioned on each factor, binned, and a winner per bin.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign table (:func:`afsmc.campaign.load`): columns ``case``, ``controller``,
        ``failed``, one per factor named by its key, and the metric columns (null where a run
        was cut short).
    controllers : sequence of str
        The controllers compared, each a controller of the table.
    factors : sequence of str
        Numeric factor columns; each is binned on its own (:func:`factor_bins`).
    metric : str
        A metric column (default IAE); more is better for ``min_depth`` and
        ``min_clearance``, less for the others.
    bins : int
        Quantile bins per factor (a factor with few distinct values uses its values).
    seed : int
        Seeds the bootstraps (with the factor's name and the bin's number, so a bin's numbers
        do not depend on the other factors or bins asked for, nor on the table's row order).

    Returns
    -------
    pandas.DataFrame
        One row per factor, bin and controller: ``factor``, ``bin``, ``low``, ``high``,
        ``discrete``, ``controller``, ``n_cases`` (cases in the bin), ``n`` (its runs),
        ``n_flown``, ``median``, ``median_low``, ``median_high``, ``failure_rate``,
        ``failure_low``, ``failure_high``, and the bin's ``leader`` (best median),
        ``winner`` (the leader, or "none separated"), ``rival`` (its closest rival),
        ``margin``, ``margin_low``, ``margin_high`` (leader better by, > 0 when better) and
        ``n_paired`` (cases where both flew); plus ``metric`` and ``confidence``.
    """
    controllers = _check(df, controllers, list(factors), metric)
    loss, value, failed, has_row = _tables(df, controllers, metric)
    cases = loss.index
    rows = []
    for f in factors:
        index, edges, discrete, labels = _bins_of(df, f, cases, bins)
        for i, (lo, hi) in enumerate(edges):
            group = _group(loss, value, failed, has_row, index == i, controllers,
                           _rng(seed, f, i))
            for r in group:
                rows.append(dict(factor=f, bin=i, low=lo, high=hi, discrete=discrete,
                                 value=labels[i], **r, metric=metric, confidence=CONFIDENCE))
    return _frame(rows)


def conditional_2d(df, controllers, fx: str, fy: str, metric: str = "IAE", bins: int = 4,
                   seed: int = 0):
    """The metric of each controller over a pair of factors, and a winner per 2-D cell.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign table, as for :func:`conditional_table`.
    controllers : sequence of str
        The controllers compared.
    fx, fy : str
        The two factors (different); each is binned on its own, the cells are the product.
    metric : str
        A metric column (default IAE).
    bins : int
        Quantile bins per factor.
    seed : int
        Seeds the bootstraps (with the factors' names and the cell).

    Returns
    -------
    pandas.DataFrame
        One row per cell and controller, the columns of :func:`conditional_table` with
        ``factor``, ``bin``, ``low``, ``high``, ``discrete`` for ``fx`` and ``factor_y``,
        ``bin_y``, ``low_y``, ``high_y``, ``discrete_y`` for ``fy``. Cells without a case are
        left out.
    """
    if fx == fy:
        raise InputError(_SOURCE, "factors", "two different factors", f"{fx!r} twice")
    controllers = _check(df, controllers, [fx, fy], metric)
    loss, value, failed, has_row = _tables(df, controllers, metric)
    cases = loss.index
    ix, ex, dx, lx = _bins_of(df, fx, cases, bins)
    iy, ey, dy, ly = _bins_of(df, fy, cases, bins)
    rows = []
    for i, (xlo, xhi) in enumerate(ex):
        for k, (ylo, yhi) in enumerate(ey):
            mask = (ix == i) & (iy == k)
            if not mask.any():
                continue
            group = _group(loss, value, failed, has_row, mask, controllers,
                           _rng(seed, fx, fy, i, k))
            for r in group:
                rows.append(dict(factor=fx, bin=i, low=xlo, high=xhi, discrete=dx,
                                 value=lx[i], factor_y=fy, bin_y=k, low_y=ylo, high_y=yhi,
                                 discrete_y=dy, value_y=ly[k], **r, metric=metric,
                                 confidence=CONFIDENCE))
    return _frame(rows)


def ranked_by_difference(df, controllers, factors, metric: str = "IAE") -> list[tuple[str,
                                                                                     float]]:
    """Factors by how strongly they move the paired difference between two controllers.

    For every pair of controllers, the per-case difference of the metric (on the cases where
    both flew) is rank-correlated (Spearman) with the factor; a factor's score is the largest
    |rho| over the pairs. A factor that decides which controller is better scores high.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign table.
    controllers : sequence of str
        The controllers compared.
    factors : sequence of str
        Numeric factor columns.
    metric : str
        A metric column.

    Returns
    -------
    list of (factor, score)
        Highest score first (ties in the order given).
    """
    from scipy import stats
    controllers = _check(df, controllers, list(factors), metric)
    loss, _, _, _ = _tables(df, controllers, metric)
    L = loss.to_numpy()
    out = []
    for f in factors:
        x, labels = _case_labels(df, f, loss.index)
        best = 0.0
        if labels is not None:       # strings have no order: no rank correlation
            out.append((f, 0.0))
            continue
        for a in range(len(controllers)):
            for b in range(a + 1, len(controllers)):
                d = L[:, a] - L[:, b]
                ok = np.isfinite(d) & np.isfinite(x)
                if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(d[ok]) == 0:
                    continue
                rho = float(stats.spearmanr(x[ok], d[ok]).statistic)
                if math.isfinite(rho):
                    best = max(best, abs(rho))
        out.append((f, best))
    return sorted(out, key=lambda r: -r[1])


def _range(lo, hi, discrete, last, value=None) -> str:
    g = short_number
    if isinstance(value, str):
        return f"= {value}"
    if discrete:
        return f"= {g(lo)}"
    return f"[{g(lo)}, {g(hi)}{']' if last else ')'}"


def _verdict(r) -> tuple[str, str]:
    g = short_number
    if r["leader"] is None or (isinstance(r["leader"], float) and math.isnan(r["leader"])):
        return NONE_SEPARATED, "no run flew"
    if r["rival"] is None or (isinstance(r["rival"], float) and math.isnan(r["rival"])):
        return r["winner"], "one controller"
    if not math.isfinite(r["margin"]):
        return r["winner"], f"vs {r['rival']}: fewer than {MIN_PAIRED} paired cases"
    text = (f"{r['leader']} - {r['rival']}: {g(r['margin'])} [{g(r['margin_low'])}, "
            f"{g(r['margin_high'])}]")
    return (f"**{r['winner']}**" if r["winner"] != NONE_SEPARATED else NONE_SEPARATED), text


def conditional_markdown(table, table_2d=None, figures=()) -> str:
    """The Markdown section "## Where each controller wins" of the tables.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`conditional_table`.
    table_2d : pandas.DataFrame or None
        A :func:`conditional_2d` (or several concatenated), shown as a grid of winners.
    figures : sequence of str
        File names of figures to link (relative to the report).

    Returns
    -------
    str
        The section, without a trailing newline.
    """
    metric = str(table["metric"].iloc[0]) if len(table) else "IAE"
    unit = dict(METRICS).get(metric, "")
    label = "|steady_state_error|" if metric == "steady_state_error" else metric
    better = "more" if metric in HIGHER_IS_BETTER else "less"
    lines = ["## Where each controller wins", "",
             f"{label} ({unit}; {better} is better) conditioned on each factor: the cases are "
             "binned at the factor's quantiles (a factor with few values by its values), the "
             "same bins for every controller. The *leader* has the best median over the runs "
             "that flew. A controller is the *winner* when the median of its paired "
             "differences against every other controller, case by case on the bin's cases "
             "where both flew (common random numbers, cases resampled, 2000 resamples), has "
             "a 95 % bootstrap interval excluding 0 in its favour (tried in the order of the "
             "medians); otherwise the bin is \"none separated\". "
             "Margin: the leader's advantage over its closest rival (positive: better), with "
             "that interval. Each bin's claim is at 95 %: over k bins with no real "
             "difference about 0.05 k false winners are expected. Medians and failure rates "
             "per bin and controller: `conditional.parquet`.", ""]
    for f in dict.fromkeys(table["factor"]):
        sub = table[table["factor"] == f]
        bins = sub.drop_duplicates("bin").sort_values("bin")
        lines += [f"### `{f}`", "", "| bin | cases | winner | margin [95 %] |",
                  "|---|---:|---|---|"]
        last = int(bins["bin"].max())
        for _, r in bins.iterrows():
            winner, margin = _verdict(r)
            where = _range(r["low"], r["high"], r["discrete"], r["bin"] == last, r.get("value"))
            lines.append(f"| {where} "
                         f"| {r['n_cases']} | {winner} | {margin} |")
        lines.append("")
    if table_2d is not None and len(table_2d):
        pairs = table_2d[["factor", "factor_y"]].drop_duplicates().itertuples(index=False)
        for fx, fy in pairs:
            sub = table_2d[(table_2d["factor"] == fx) & (table_2d["factor_y"] == fy)]
            cells = sub.drop_duplicates(["bin", "bin_y"])
            xs = cells.drop_duplicates("bin").sort_values("bin")
            ys = cells.drop_duplicates("bin_y").sort_values("bin_y")
            xl, yl = int(xs["bin"].max()), int(ys["bin_y"].max())
            lines += [f"### `{fx}` x `{fy}`", "",
                      f"Winner per cell (rows `{fy}`, columns `{fx}`; cases in brackets; a "
                      f"cell with fewer than {MIN_PAIRED} cases where two controllers both "
                      "flew is not compared).", "",
                      "| `" + fy + "` \\ `" + fx + "` | " + " | ".join(
                          _range(r["low"], r["high"], r["discrete"], r["bin"] == xl,
                                 r.get("value"))
                          for _, r in xs.iterrows()) + " |",
                      "|---|" + "---|" * len(xs)]
            by = {(int(r["bin"]), int(r["bin_y"])): r for _, r in cells.iterrows()}
            for _, ry in ys.iterrows():
                k = int(ry["bin_y"])
                out = []
                for _, rx in xs.iterrows():
                    r = by.get((int(rx["bin"]), k))
                    if r is None:
                        out.append("(no case)")
                    elif r["n_paired"] < MIN_PAIRED and len(set(sub["controller"])) > 1:
                        out.append(f"too few to compare ({r['n_cases']})")
                    else:
                        out.append(f"{_verdict(r)[0]} ({r['n_cases']})")
                lines.append(f"| {_range(ry['low_y'], ry['high_y'], ry['discrete_y'], k == yl, ry.get('value_y'))}"
                             f" | " + " | ".join(out) + " |")
            lines.append("")
    for name in figures:
        lines += [f"![{name}]({name})", ""]
    return "\n".join(lines).rstrip("\n")


def write_conditional(df, controllers, factors, store_or_folder, seed: int,
                      metric: str = "IAE", bins: int = 5, bins_2d: int = 4, pairs=None,
                      title: str = "") -> tuple[str, list[Path]]:
    """Write ``conditional.parquet`` and the figures; return the report's section.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign table.
    controllers : sequence of str
        The controllers compared.
    factors : sequence of str
        The factors conditioned on, one at a time.
    store_or_folder : CampaignStore or path
        Where the files go (a campaign store's folder, or a folder).
    seed : int
        Seeds the bootstraps (the campaign's seed).
    metric : str
        A metric column (default IAE).
    bins : int
        Quantile bins per factor alone.
    bins_2d : int
        Quantile bins per factor of a pair.
    pairs : sequence of (str, str) or None
        The factor pairs of the winner map; None: the two factors that move the paired
        differences most (:func:`ranked_by_difference`), when there are two.
    title : str
        The figures' title (the campaign's name).

    Returns
    -------
    (section, files) : tuple of (str, list of pathlib.Path)
        The Markdown section "## Where each controller wins" and the files written:
        ``conditional.parquet`` (the 1-D rows, ``kind`` "1d", and the 2-D rows, ``kind``
        "2d", one per factor(s), bin and controller), ``conditional.png`` and, with a pair,
        ``winner_map.png``. Each file is written atomically.
    """
    import pandas as pd

    from .figures import plot_conditional, plot_winner_map
    folder = Path(getattr(store_or_folder, "folder", store_or_folder))
    factors = list(factors)
    table = conditional_table(df, controllers, factors, metric=metric, bins=bins, seed=seed)
    if pairs is None:
        ranked = [f for f, _ in ranked_by_difference(df, controllers, factors, metric)]
        pairs = [tuple(ranked[:2])] if len(ranked) >= 2 else []
    tables_2d = [conditional_2d(df, controllers, fx, fy, metric=metric, bins=bins_2d,
                                seed=seed) for fx, fy in pairs]
    table_2d = pd.concat(tables_2d, ignore_index=True) if tables_2d else None
    parts = [table.assign(kind="1d")]
    if table_2d is not None:
        parts.append(table_2d.assign(kind="2d"))
    data = pd.concat(parts, ignore_index=True)
    for col in ("factor_y", "bin_y", "low_y", "high_y", "discrete_y", "value", "value_y"):
        if col not in data.columns:
            data[col] = None
    data["bin_y"] = data["bin_y"].astype("Int64")
    data["discrete_y"] = data["discrete_y"].astype("boolean")
    data["low_y"] = data["low_y"].astype(float)
    data["high_y"] = data["high_y"].astype(float)
    for col in ("value", "value_y"):               # a string per bin of a factor of strings
        data[col] = data[col].astype(object).where(data[col].notna(), None)
    buf = io.BytesIO()
    data.to_parquet(buf, index=False)
    files = [folder / PARQUET]
    atomic_write_bytes(files[0], buf.getvalue())
    files.append(plot_conditional(table, controllers, folder, title))
    names = [FIGURE_BINS]
    if table_2d is not None:
        files.append(plot_winner_map(table_2d, controllers, folder, title))
        names.append(FIGURE_MAP)
    return conditional_markdown(table, table_2d, names), files
