"""The campaign's figures: empirical CDFs of IAE and RMS depth error, and the failure map."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .store import CampaignStore, atomic_write_bytes  # noqa: E402

#: Colour of each status on the failure map.
STATUS_COLOURS = {"ok": "tab:green", "tracking_lost": "tab:orange",
                  "diverged_bound": "tab:red", "diverged_pitch": "tab:purple",
                  "diverged_nonfinite": "black", "broke_surface": "tab:blue",
                  "struck_seabed": "tab:brown", "estimator_diverged": "tab:pink"}


def _save(fig, store: CampaignStore, name: str) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    path = store.folder / name
    atomic_write_bytes(path, buf.getvalue())
    return path


def plot_ecdf(df, controllers, store: CampaignStore, title: str) -> Path:
    """Empirical CDF of IAE and of RMS depth error, one line per controller, over the runs
    that have them (logarithmic axis when they span more than two decades)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (metric, label) in zip(axes, (("IAE", "IAE (m s)"),
                                          ("rms_depth_error", "RMS depth error (m)"))):
        lo, hi = np.inf, 0.0
        for name in controllers:
            x = df.loc[df["controller"] == name, metric].to_numpy(dtype=float)
            total = len(x)
            x = np.sort(x[np.isfinite(x)])
            if not len(x):
                continue
            # the curve reaches (runs with the metric) / (all runs): diverged runs stay off it
            ax.step(x, np.arange(1, len(x) + 1) / total, where="post",
                    label=f"{name} ({len(x)} of {total})")
            pos = x[x > 0]
            if len(pos):
                lo, hi = min(lo, pos[0]), max(hi, pos[-1])
        if np.isfinite(lo) and hi / lo > 100:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of runs <= x")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:     # no run has the metric: no curve to name
            ax.legend(fontsize=8)
    fig.suptitle(f"{title}: distribution over the cases (diverged runs never reach the curve)")
    fig.tight_layout()
    return _save(fig, store, "ecdf.png")


def plot_failure_map(df, controllers, factors, store: CampaignStore, title: str) -> Path:
    """The cases over the two factors most associated with failure (one panel per
    controller), coloured by status; with one factor, that factor against IAE; with none,
    the case number against IAE."""
    n = len(controllers)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols + 1, 3.3 * rows + 0.6),
                             squeeze=False)
    if len(factors) >= 2:
        xk, yk = factors[0], factors[1]
    elif len(factors) == 1:
        xk, yk = factors[0], "IAE"
    else:
        xk, yk = "case", "IAE"
    for ax, name in zip(axes.flat, controllers):
        sub = df[df["controller"] == name]
        for status, colour in STATUS_COLOURS.items():
            sel = sub[sub["status"] == status]
            if len(sel):
                y = sel[yk].to_numpy(dtype=float)
                if yk == "IAE":                    # diverged runs have no IAE: draw at 0
                    y = np.where(np.isfinite(y), y, 0.0)
                ax.scatter(sel[xk], y, s=8, c=colour, label=f"{status} ({len(sel)})",
                           alpha=0.8, linewidths=0)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(xk, fontsize=8)
        ax.set_ylabel(yk, fontsize=8)
        ax.tick_params(labelsize=7)
        if ax.get_legend_handles_labels()[0]:     # a controller without cases: nothing to name
            ax.legend(fontsize=6, loc="best")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: status of each case over the factors that matter most")
    fig.tight_layout()
    return _save(fig, store, "failure_map.png")


#: Face of a bin or cell where no controller is separated from the others.
NONE_FACE = "0.85"


def _save_in(fig, store_or_folder, name: str) -> Path:
    """Save ``fig`` as PNG into a campaign store's folder or a folder, atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    path = Path(getattr(store_or_folder, "folder", store_or_folder)) / name
    atomic_write_bytes(path, buf.getvalue())
    return path


def _controller_colours(controllers) -> dict:
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return {c: cycle[i % len(cycle)] for i, c in enumerate(controllers)}


def _bin_label(lo, hi, discrete, value=None) -> str:
    if isinstance(value, str):                   # a factor of strings: the value itself
        return value
    return f"{lo:.3g}" if discrete else f"{lo:.3g}-{hi:.3g}"


def plot_conditional(table, controllers, store_or_folder, title: str = "",
                     name: str = "conditional.png") -> Path:
    """The metric of each controller over the bins of each factor: the median with its 95 %
    interval as bars, one panel per factor; each bin's background is its winner's colour,
    grey and hatched where none is separated.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`afsmc.campaign.conditional.conditional_table`.
    controllers : sequence of str
        The controllers, in the order of their colours.
    store_or_folder : CampaignStore or path
        Where the figure goes.
    title : str
        The figure's title.
    name : str
        The file's name.

    Returns
    -------
    pathlib.Path
        The figure written.
    """
    factors = list(dict.fromkeys(table["factor"])) or [""]
    colours = _controller_colours(controllers)
    cols = min(len(factors), 3)
    rows = -(-len(factors) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols + 0.6, 3.6 * rows + 0.8),
                             squeeze=False)
    width = 0.8 / max(1, len(controllers))
    metric = str(table["metric"].iloc[0]) if len(table) else ""
    for ax, f in zip(axes.flat, factors):
        sub = table[table["factor"] == f]
        bins = sub.drop_duplicates("bin").sort_values("bin")
        for _, b in bins.iterrows():
            i = int(b["bin"])
            if b["winner"] == "none separated":
                ax.axvspan(i - 0.5, i + 0.5, facecolor=NONE_FACE, alpha=0.5, hatch="//",
                           edgecolor="0.6", linewidth=0)
            else:
                ax.axvspan(i - 0.5, i + 0.5, facecolor=colours.get(b["winner"], NONE_FACE),
                           alpha=0.15, linewidth=0)
        for j, c in enumerate(controllers):
            s = sub[sub["controller"] == c].sort_values("bin")
            if not len(s):
                continue
            x = s["bin"].to_numpy(dtype=float) - 0.4 + width * (j + 0.5)
            y = s["median"].to_numpy(dtype=float)
            lo = s["median_low"].to_numpy(dtype=float)
            hi = s["median_high"].to_numpy(dtype=float)
            err = np.vstack([np.where(np.isfinite(lo), y - lo, 0.0),
                             np.where(np.isfinite(hi), hi - y, 0.0)])
            if np.isfinite(y).any():
                ax.errorbar(x, y, yerr=np.clip(err, 0.0, None), fmt="o", ms=3, capsize=2,
                            color=colours[c], label=c)
        ax.set_xticks(bins["bin"].to_numpy())
        ax.set_xticklabels([_bin_label(r["low"], r["high"], r["discrete"], r.get("value"))
                            for _, r in bins.iterrows()], fontsize=7, rotation=20)
        ax.set_xlim(-0.5, max(0, len(bins) - 1) + 0.5)
        ax.set_xlabel(f, fontsize=8)
        ax.set_ylabel(f"median {metric} [95 %]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, axis="y")
        if ax.get_legend_handles_labels()[0]:     # no run flew: nothing to name
            ax.legend(fontsize=6, loc="best")
    for ax in list(axes.flat)[len(factors):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: median {metric} per bin (background: winner; grey hatched: none "
                 "separated)", fontsize=10)
    fig.tight_layout()
    return _save_in(fig, store_or_folder, name)


def plot_winner_map(table_2d, controllers, store_or_folder, title: str = "",
                    name: str = "winner_map.png") -> Path:
    """The winner over a pair of factors: one cell per pair of bins, coloured by its winner,
    grey and hatched where none is separated, with the cell's cases; one panel per pair.

    Parameters
    ----------
    table_2d : pandas.DataFrame
        A :func:`afsmc.campaign.conditional.conditional_2d` (or several concatenated).
    controllers : sequence of str
        The controllers, in the order of their colours.
    store_or_folder : CampaignStore or path
        Where the figure goes.
    title : str
        The figure's title.
    name : str
        The file's name.

    Returns
    -------
    pathlib.Path
        The figure written.
    """
    import matplotlib.patches as mpatches
    colours = _controller_colours(controllers)
    pairs = list(table_2d[["factor", "factor_y"]].drop_duplicates().itertuples(index=False))
    n = max(1, len(pairs))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n + 1.6, 4.6), squeeze=False)
    seen = {}
    metric = str(table_2d["metric"].iloc[0]) if len(table_2d) else ""
    for ax, (fx, fy) in zip(axes.flat, pairs):
        sub = table_2d[(table_2d["factor"] == fx) & (table_2d["factor_y"] == fy)]
        cells = sub.drop_duplicates(["bin", "bin_y"])
        for _, r in cells.iterrows():
            i, k = int(r["bin"]), int(r["bin_y"])
            if r["winner"] == "none separated":
                patch = mpatches.Rectangle((i, k), 1, 1, facecolor=NONE_FACE, hatch="//",
                                           edgecolor="0.55", linewidth=0.5)
                seen.setdefault("none separated", NONE_FACE)
            else:
                colour = colours.get(r["winner"], NONE_FACE)
                patch = mpatches.Rectangle((i, k), 1, 1, facecolor=colour, alpha=0.75,
                                           edgecolor="white", linewidth=0.5)
                seen.setdefault(r["winner"], colour)
            ax.add_patch(patch)
            ax.text(i + 0.5, k + 0.5, f"n={r['n_cases']}", ha="center", va="center",
                    fontsize=7)
        xs = cells.drop_duplicates("bin").sort_values("bin")
        ys = cells.drop_duplicates("bin_y").sort_values("bin_y")
        nx = int(xs["bin"].max()) + 1 if len(xs) else 1
        ny = int(ys["bin_y"].max()) + 1 if len(ys) else 1
        ax.set_xlim(0, nx)
        ax.set_ylim(0, ny)
        ax.set_xticks(xs["bin"].to_numpy() + 0.5)
        ax.set_xticklabels([_bin_label(r["low"], r["high"], r["discrete"], r.get("value"))
                            for _, r in xs.iterrows()], fontsize=7, rotation=20)
        ax.set_yticks(ys["bin_y"].to_numpy() + 0.5)
        ax.set_yticklabels([_bin_label(r["low_y"], r["high_y"], r["discrete_y"],
                                       r.get("value_y"))
                            for _, r in ys.iterrows()], fontsize=7)
        ax.set_xlabel(fx, fontsize=8)
        ax.set_ylabel(fy, fontsize=8)
    order = [c for c in controllers if c in seen] + (["none separated"]
                                                     if "none separated" in seen else [])
    handles = [mpatches.Patch(facecolor=seen[c], label=c,
                              hatch="//" if c == "none separated" else None,
                              edgecolor="0.55" if c == "none separated" else seen[c])
               for c in order]
    if handles:
        fig.legend(handles=handles, loc="center right", fontsize=8)
    fig.suptitle(f"{title}: winner of median {metric} per cell (95 %, paired)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.84 if handles else 1, 1))
    return _save_in(fig, store_or_folder, name)
