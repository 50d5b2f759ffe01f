"""Figures: time responses (Figures 5, 6), membership functions (3, 4), control surface."""
from __future__ import annotations

import gc
import multiprocessing
import os
import sys
from pathlib import Path
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..design.trim import MAX_TRIM_ANGLE  # noqa: E402
from ..fuzzy import FuzzySystem, TermSet  # noqa: E402
from ..sim import SimResult  # noqa: E402
from .metrics import worst_step  # noqa: E402


#: Fixed margins of the stacked time-series and membership figures (fractions of the figure):
#: matplotlib's tight_layout measures every label by drawing the figure once more, which was
#: half of a figure's cost (BENCHMARKS.md).
STACKED_MARGINS = {"left": 0.1, "right": 0.97, "bottom": 0.06, "top": 0.93, "hspace": 0.25}


def _save(fig, path: Path, margins: dict | None = None) -> Path:
    """Lay out (fixed ``margins``, else tight_layout), write the PNG and close the figure."""
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(**margins)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _legend(ax, entries: Sequence[tuple], **kwargs) -> None:
    """A legend of exactly ``entries`` ((artist, label) pairs), or none when there are none.

    Given explicitly, because ``ax.legend()`` leaves out every artist whose label starts
    with an underscore (matplotlib's mark of an unlabelled artist): a scenario named
    ``_probe`` lost its curve from the legend and matplotlib warned "No artists with labels
    found to put in legend" on stderr (hardening issue 41, item 4)."""
    if entries:
        ax.legend([a for a, _ in entries], [str(label) for _, label in entries], **kwargs)


class FigurePool:
    """Figures drawn in worker processes while the caller goes on: ``draw(plot_x, *args)``
    queues one (a module-level plotting function of this module and picklable arguments),
    :meth:`paths` waits for all and returns their paths in the order queued (an error in
    one is raised there). A context manager: leaving it stops the workers.

    On Linux the workers are forked when the pool is entered, before the caller starts any
    thread, and inherit the imported matplotlib; elsewhere, or with ``processes`` 0, each
    figure is drawn in this process when :meth:`paths` is called.

    Parameters
    ----------
    processes : int, optional
        Worker processes; default one per core up to 4, none on a single core (0: draw in
        this process).
    """

    def __init__(self, processes: int | None = None):
        if processes is None:                   # one per core, up to 4; none on one core
            cores = os.cpu_count() or 1
            processes = min(cores, 4) if cores > 1 else 0
        self._processes = processes if sys.platform.startswith("linux") else 0
        self._pool = None
        self._queued: list = []

    def __enter__(self) -> "FigurePool":
        if self._processes > 0:
            gc.freeze()         # the workers' collector leaves the inherited objects alone
            self._pool = multiprocessing.get_context("fork").Pool(self._processes)
            gc.unfreeze()
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def draw(self, plot: Callable[..., Path], *args) -> None:
        """Queue ``plot(*args)``, which writes one figure and returns its path.

        Parameters
        ----------
        plot : callable
            A module-level plotting function of this module (picklable).
        *args
            Its arguments (picklable).
        """
        if self._pool is None:
            self._queued.append((plot, args))
        else:
            self._queued.append(self._pool.apply_async(plot, args))

    def paths(self) -> list[Path]:
        """The paths of every figure queued, once all are written.

        Returns
        -------
        list of Path
            The figures' paths, in the order queued (the queue is emptied; an error of a
            figure is raised here).
        """
        out = [job[0](*job[1]) if isinstance(job, tuple) else job.get()
               for job in self._queued]
        self._queued = []
        return out


def prepare_fuzzy_figures(*units: FuzzySystem) -> None:
    """Compile (or load from the disk cache) the fuzzy code that :func:`plot_membership` and
    :func:`plot_control_surface` call, in this process: workers of a :class:`FigurePool`
    entered afterwards inherit it, instead of each compiling it again (and each saying so).

    Parameters
    ----------
    *units : FuzzySystem
        The fuzzy units whose figures are to be drawn.
    """
    for fis in units:
        fis(np.zeros((1, 1)), np.zeros((1, 1)))
        for terms in (fis.input1, fis.input2, fis.output):
            terms.degrees(terms.universe[0])


def plot_responses(runs: Sequence[tuple[str, SimResult]], path: Path, title: str) -> Path:
    """Depth, sliding variable and control action against time (the layout of Figures 5, 6).
    A run that diverged is drawn up to its divergence and marked. When a controller has no
    sliding variable, the middle panel shows the pitch angle instead.

    Parameters
    ----------
    runs : sequence of (str, SimResult)
        Label and run (its scenario 0) of each curve; the first run's reference is drawn.
    path : Path
        The PNG to write.
    title : str
        The figure's title (cut at 100 characters).

    Returns
    -------
    Path
        ``path``.
    """
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    fin_peak = 0.0
    sliding = all(res.sliding_variable and res.info_names[:1] == ("s",) for _, res in runs)
    depth_entries, fin_entries = [], []
    for label, res in runs:
        ser = res.series(0)
        if res.status[0].value != "ok":
            label = f"{label} ({res.message(0)})"
        depth_entries.append((axes[0].plot(ser["t"], ser["z"])[0], label))
        axes[1].plot(ser["t"], ser["s"] if sliding else np.degrees(ser["theta"]))
        line, = axes[2].plot(ser["t"], ser["u_fin"])
        fin_entries.append((line, label))
        fin_peak = max(fin_peak, float(np.abs(ser["u_fin"]).max(initial=0.0)))
        if np.any(ser["u_cmd"] != ser["u_fin"]):
            peak = float(np.abs(ser["u_cmd"]).max())
            fin_entries.append((axes[2].plot(ser["t"], ser["u_cmd"], ":", color=line.get_color(),
                                             lw=0.8)[0],
                                f"commanded (max |u_cmd| = {peak:.3g} rad)"))
    ser = runs[0][1].series(0)
    depth_entries.append((axes[0].plot(ser["t"], ser["z_ref"], "k--", lw=0.8)[0], "reference"))
    axes[0].set_ylabel("depth z (m)")
    axes[1].set_ylabel("sliding surface s" if sliding else "pitch theta (deg)")
    axes[2].set_ylabel("fin angle delta_s (rad)")
    axes[2].set_xlabel("time (s)")
    for ax, tag in zip(axes, "abc"):
        ax.grid(True, alpha=0.3)
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    if fin_peak > 0:
        axes[2].set_ylim(-2.0 * fin_peak, 2.0 * fin_peak)   # commanded may be off scale
    _legend(axes[0], depth_entries, fontsize=8)
    _legend(axes[2], fin_entries, fontsize=7)
    fig.suptitle(title if len(title) <= 100 else title[:97] + "...")
    return _save(fig, path, STACKED_MARGINS)


def plot_navigation(result: SimResult, path: Path, title: str,
                    true_offset: float | None = None) -> Path:
    """The estimator's internals against the truth (scenario 0 of a run with an estimator):
    (a) depth, its estimate and its samples; (b) heave velocity, its estimate and the DVL's
    samples; (c) the heave-force offset estimate dZ^ (and the true offset); (d) the NIS of
    each step and the covariance's trace.

    Parameters
    ----------
    result : SimResult
        A logged run with navigation columns (``z_hat``, ``dZ_hat``, ``nis``, ...).
    path : Path
        The PNG to write.
    title : str
        The figure's title (cut at 100 characters).
    true_offset : float, optional
        The true constant heave-force offset (N), drawn as a line.

    Returns
    -------
    Path
        ``path``.
    """
    ser = result.series(0)
    t = ser["t"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    axes[0].plot(t, ser["z_meas"], ".", ms=1.5, color="0.6", label="sample")
    axes[0].plot(t, ser["z"], label="true")
    axes[0].plot(t, ser["z_hat"], "--", label="estimate")
    axes[1].plot(t, ser["w_meas"], ".", ms=1.5, color="0.6", label="DVL sample (held)")
    axes[1].plot(t, ser["w"], label="true")
    axes[1].plot(t, ser["w_hat"], "--", label="estimate")
    axes[2].plot(t, ser["dZ_hat"], label="estimate dZ^")
    if true_offset is not None:
        axes[2].axhline(true_offset, color="k", ls=":", lw=0.8, label="true offset")
    axes[3].plot(t, ser["nis"], lw=0.6, label="NIS of the step")
    ax_tr = axes[3].twinx()
    ax_tr.plot(t, ser["trace_P"], color="C3", lw=0.8, label="trace P")
    ax_tr.set_ylabel("trace P")
    axes[0].set_ylabel("depth z (m)")
    axes[1].set_ylabel("heave w (m/s)")
    axes[2].set_ylabel("heave-force offset (N)")
    axes[3].set_ylabel("NIS")
    axes[3].set_xlabel("time (s)")
    for ax, tag in zip(axes, "abcd"):
        ax.grid(True, alpha=0.3)
        ax.set_title(f"({tag})", loc="left", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title if len(title) <= 100 else title[:97] + "...")
    return _save(fig, path, {**STACKED_MARGINS, "right": 0.88})


def _plot_terms(ax, terms: TermSet, xlabel: str) -> None:
    lo, hi = terms.universe
    x = np.linspace(lo, hi, 2001)
    mu = np.array([terms.degrees(v) for v in x])
    entries = [(ax.plot(x, mu[:, j])[0], name) for j, name in enumerate(terms.names)]
    ax.set_xlabel(xlabel)
    ax.set_ylabel("membership")
    ax.set_ylim(-0.02, 1.08)
    ax.grid(True, alpha=0.3)
    _legend(ax, entries, fontsize=7, ncol=len(terms.names))


def plot_membership(fis: FuzzySystem, path: Path, title: str, labels: Sequence[str]) -> Path:
    """Input and output membership functions of a fuzzy unit (Figures 3, 4).

    Parameters
    ----------
    fis : FuzzySystem
        The unit (one panel for both inputs when they share a term set).
    path : Path
        The PNG to write.
    title : str
        The figure's title.
    labels : sequence of str
        The x-axis label of each panel: the inputs', then the output's.

    Returns
    -------
    Path
        ``path``.
    """
    sets = [fis.input1, fis.output] if fis.input1 is fis.input2 else \
        [fis.input1, fis.input2, fis.output]
    fig, axes = plt.subplots(len(sets), 1, figsize=(8, 2.8 * len(sets)))
    for ax, terms, label, tag in zip(axes, sets, labels, "abc"):
        _plot_terms(ax, terms, label)
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    fig.suptitle(title)
    return _save(fig, path, {**STACKED_MARGINS, "bottom": 0.1, "hspace": 0.45})


def plot_control_surface(fis: FuzzySystem, path: Path, title: str, labels: Sequence[str],
                         points: int = 121) -> Path:
    """Output of a two-input unit over its input universes (as MATLAB's gensurf).

    Parameters
    ----------
    fis : FuzzySystem
        The unit.
    path : Path
        The PNG to write.
    title : str
        The figure's title.
    labels : sequence of str
        The labels of the two inputs and the output.
    points : int
        Grid points along each input.

    Returns
    -------
    Path
        ``path``.
    """
    x1 = np.linspace(*fis.input1.universe, points)
    x2 = np.linspace(*fis.input2.universe, points)
    g1, g2 = np.meshgrid(x1, x2, indexing="ij")
    y = fis(g1, g2)
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(g1, g2, y, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_zlabel(labels[2])
    ax.set_title(title)
    return _save(fig, path)


def plot_overlay(runs: Sequence[tuple[str, SimResult]], path: Path, title: str) -> Path:
    """Depth (with the reference), pitch and fin angle of several runs of one scenario; a run
    that diverged is drawn up to its divergence and marked.

    Parameters
    ----------
    runs : sequence of (str, SimResult)
        Label and run (its scenario 0) of each curve; the first run's reference is drawn.
    path : Path
        The PNG to write.
    title : str
        The figure's title (cut at 100 characters).

    Returns
    -------
    Path
        ``path``.
    """
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    entries = []
    for label, res in runs:
        ser = res.series(0)
        if res.status[0].value != "ok":
            label = f"{label} ({res.message(0)})"
        entries.append((axes[0].plot(ser["t"], ser["z"], lw=1.0)[0], label))
        axes[1].plot(ser["t"], np.degrees(ser["theta"]), lw=1.0)
        axes[2].plot(ser["t"], np.degrees(ser["u_fin"]), lw=0.8)
    if runs:
        ser = runs[0][1].series(0)
        entries.append((axes[0].plot(ser["t"], ser["z_ref"], "k--", lw=0.8)[0], "reference"))
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth z (m, down)")
    axes[1].set_ylabel("pitch theta (deg)")
    axes[2].set_ylabel("fin angle (deg)")
    axes[2].set_xlabel("time (s)")
    for ax, tag in zip(axes, "abc"):
        ax.grid(True, alpha=0.3)
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    _legend(axes[0], entries, fontsize=7, ncol=2)
    fig.suptitle(title if len(title) <= 100 else title[:97] + "...")
    return _save(fig, path, STACKED_MARGINS)


def _bar_value(value) -> float | None:
    """The number a metric contributes to the bar chart: |value|, the worst step for
    per-step metrics; None when not applicable (or a step did not settle)."""
    value = worst_step(value)
    return None if value is None or not np.isfinite(value) else abs(float(value))


def plot_metric_bars(rows: Sequence[tuple[str, dict]], path: Path, title: str) -> Path:
    """Each metric divided by the largest (worst) value among the controllers, one group of
    bars per metric (1: the worst, 0: none; lower is better); a metric not applicable to a
    controller, or a step that did not settle, is left out of its bars.

    Parameters
    ----------
    rows : sequence of (str, dict)
        Label and metrics (:func:`afsmc.analysis.metrics.run_metrics`) of each controller;
        the first row's metric names are the groups.
    path : Path
        The PNG to write.
    title : str
        The figure's title.

    Returns
    -------
    Path
        ``path``.
    """
    names = list(rows[0][1]) if rows else []
    fig, ax = plt.subplots(figsize=(12, 5.5))
    width = 0.8 / max(1, len(rows))
    entries = []
    for j, (label, metrics) in enumerate(rows):
        xs, hs = [], []
        for k, name in enumerate(names):
            vals = [_bar_value(m[name]) for _, m in rows]
            known = [v for v in vals if v is not None]
            v = _bar_value(metrics[name])
            x = k + (j - (len(rows) - 1) / 2) * width
            if v is None:                          # not applicable / not settled: say so
                ax.text(x, 0.01, "n/a", rotation=90, fontsize=5, ha="center", va="bottom",
                        color="0.4")
                continue
            if not known or max(known) == 0.0:
                continue
            xs.append(x)
            hs.append(v / max(known))
        entries.append((ax.bar(xs, hs, width=width), label))
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("value / largest value")
    ax.grid(True, axis="y", alpha=0.3)
    _legend(ax, entries, fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0))
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def _runs(xs, feasible) -> list[tuple[float, float]]:
    """The (first, last) abscissae of each run of consecutive feasible points."""
    out, k = [], 0
    while k < len(xs):
        if feasible[k]:
            j = k
            while j + 1 < len(xs) and feasible[j + 1]:
                j += 1
            out.append((float(xs[k]), float(xs[j])))
            k = j
        k += 1
    return out


def plot_envelope(env, path: Path) -> Path:
    """Trim fin angle and pitch against speed (top) and against climb rate at one speed
    (bottom); the feasible region shaded, the limits dashed, points with no trim left out.

    Parameters
    ----------
    env : Envelope
        The envelope (:func:`afsmc.analysis.envelope.flight_envelope`).
    path : Path
        The PNG to write.

    Returns
    -------
    Path
        ``path``.
    """
    fig, axes = plt.subplots(2, 1, figsize=(8, 8))
    fin_lim, pitch_lim = np.degrees(env.fin_limit), np.degrees(env.pitch_limit)
    sweeps = ((axes[0], env.speeds, env.level, "speed U (m/s)"),
              (axes[1], env.climb_rates, env.climbs, f"climb rate at {env.speed:g} m/s "
               "(m/s, up positive)"))
    for ax, xs, trims, xlabel in sweeps:
        fin = np.array([np.nan if t is None else np.degrees(t.fin) for t in trims])
        pitch = np.array([np.nan if t is None else np.degrees(t.theta) for t in trims])
        ax.plot(xs, fin, "-", color="tab:blue", label="trim fin angle (deg)")
        ax.plot(xs, pitch, "-", color="tab:orange", label="trim pitch (deg)")
        spans = env.feasible_speeds if ax is axes[0] else \
            _runs(xs, [t is not None and t.feasible for t in trims])
        for k, (a, b) in enumerate(spans):
            ax.axvspan(a, b, color="tab:green", alpha=0.12, lw=0,
                       label="feasible (inside the limits)" if k == 0 else None)
        if np.isfinite(fin_lim):
            for sign in (1, -1):
                ax.axhline(sign * fin_lim, color="tab:blue", ls="--", lw=0.8,
                           label=f"fin limit +-{fin_lim:g} deg" if sign > 0 else None)
        if np.isfinite(pitch_lim):
            for sign in (1, -1):
                ax.axhline(sign * pitch_lim, color="tab:orange", ls="--", lw=0.8,
                           label=f"pitch limit +-{pitch_lim:g} deg" if sign > 0 else None)
        if np.any(np.isnan(fin)):
            ax.plot([], [], " ", label="gaps: no trim with |fin|, |pitch| <= "
                    f"{np.degrees(MAX_TRIM_ANGLE):g} deg")
        span = np.nanmax(np.abs(np.concatenate([fin, pitch]))) if np.any(np.isfinite(fin)) \
            else fin_lim
        top = 1.3 * max(span, fin_lim if np.isfinite(fin_lim) else 0.0, 1.0)
        ax.set_ylim(-min(top, 65.0), min(top, 65.0))
        ax.set_xlabel(xlabel)
        ax.set_ylabel("angle (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    if env.min_speed is not None:
        axes[0].axvline(env.min_speed, color="k", lw=0.8)
        axes[0].annotate(f"minimum speed {env.min_speed:.2f} m/s",
                         (env.min_speed, axes[0].get_ylim()[1] * 0.85), fontsize=8,
                         xytext=(5, 0), textcoords="offset points")
    axes[0].set_title(f"{env.params.name}: trim (q = 0, w' = q' = 0)")
    return _save(fig, path)
