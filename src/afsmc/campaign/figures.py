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
                  "struck_seabed": "tab:brown"}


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
