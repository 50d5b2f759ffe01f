"""``afsmc compare``: every controller on one scenario and one noise and wave realisation.

The scenario's seed feeds every run (common random numbers: the sensor noise of step k and the
wave phases are functions of the seed alone), so the rows differ by the controller only.
Files: comparison.csv, comparison.json, comparison.md (one row per controller), overlay.png
(depth, pitch and fin angle of every controller) and metrics.png (each metric divided by
the largest value among the controllers).
"""
from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..control import Controller
from ..errors import InputError
from ..outputs import format_number, short_number, write_json
from ..scenario import Scenario
from ..sim import RunStatus, SimResult
from ..sim.online_metrics import HIGHER_IS_BETTER
from .evidence import checks_document, scenario_checks
from .metrics import METRIC_NAMES, METRICS, mission_steps, run_metrics, worst_step
from .provenance import run_manifest

@dataclass(frozen=True)
class ComparisonRow:
    """One controller's row of a comparison (:func:`run_comparison`).

    Attributes
    ----------
    name : str
        The controller's type (``"afsmc"``, ``"pid"``, ...).
    controller : Controller
        The controller that flew.
    gains_from : str
        Where its gains come from (:meth:`afsmc.scenario.Scenario.controller_named`).
    result : SimResult
        Its run.
    metrics : dict
        The run's metrics (:func:`afsmc.analysis.metrics.run_metrics`).
    notes : dict
        Notes on the metrics, the design's warnings and the scenario's feasibility warnings.
    """

    name: str
    controller: Controller
    gains_from: str
    result: SimResult
    metrics: dict
    notes: dict


def parse_controllers(text: str) -> list[str]:
    """``"afsmc,smc,pid"`` -> ["afsmc", "smc", "pid"] (names checked when built).

    Parameters
    ----------
    text : str
        Comma-separated controller names (the ``--controllers`` option).

    Returns
    -------
    list of str
        The names, stripped, in order.

    Raises
    ------
    InputError
        For an empty list or a name given twice.
    """
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise InputError("--controllers", "", "a comma-separated list of controller names",
                         repr(text))
    if len(set(names)) != len(names):
        raise InputError("--controllers", "", "each controller once", repr(text))
    return names


def build_controllers(scenario: Scenario, names: Sequence[str]) -> list[tuple[str, Controller, str]]:
    """Each named controller and where its gains come from (all built before any run).

    Parameters
    ----------
    scenario : Scenario
        The scenario the controllers are built for.
    names : sequence of str
        Controller types (:func:`parse_controllers`).

    Returns
    -------
    list of tuple
        ``(name, controller, gains_from)`` for each name
        (:meth:`afsmc.scenario.Scenario.controller_named`).
    """
    return [(name, *scenario.controller_named(name)) for name in names]


def run_comparison(scenario: Scenario, built) -> list[ComparisonRow]:
    """Run every controller of ``built`` on ``scenario`` (same seed for all).

    Parameters
    ----------
    scenario : Scenario
        The scenario to fly.
    built : sequence of tuple
        ``(name, controller, gains_from)``, as :func:`build_controllers` gives them.

    Returns
    -------
    list of ComparisonRow
        One row per controller, in order: its run, metrics and notes.
    """
    spec = scenario.spec
    fin_max = math.radians(spec.fins.max_deg)
    steps = mission_steps(spec.mission, spec.plant.initial.z, spec.duration)
    feasibility = scenario.feasibility_warnings()
    rows = []
    for name, ctrl, where in built:
        res = scenario.run(controller=ctrl, warn=False)
        metrics, notes = run_metrics(res, 0, fin_max=fin_max, steps=steps)
        for k, warning in enumerate(ctrl.design_warnings()):
            notes[f"design{'' if k == 0 else k}"] = warning
        for k, warning in enumerate(feasibility):
            notes[f"feasibility{'' if k == 0 else k}"] = warning
        rows.append(ComparisonRow(name, ctrl, where, res, metrics, notes))
    return rows


def _cell(value) -> str:
    """A CSV cell: empty when not applicable (as every afsmc CSV: docs/metrics.md); per-step
    values joined by " / ", an unsettled step empty between the separators."""
    if value is None:
        return ""
    if isinstance(value, list):
        return " / ".join("" if v is None else format_number(v) for v in value)
    if isinstance(value, float):
        return format_number(value)
    return str(value)


def _short(value, flat: Sequence[bool] = ()) -> str:
    """A Markdown cell: n/a when not applicable; per-step values joined, a step of zero size
    (``flat``: per step, whether it is one) "no step", an unsettled one "not settled"."""
    if value is None:
        return "n/a"
    if isinstance(value, list):
        return ", ".join(("no step" if k < len(flat) and flat[k] else "not settled")
                         if v is None else f"{v:.3g}" for k, v in enumerate(value))
    return f"{value:.3g}" if isinstance(value, float) else str(value)


#: The comparison's metrics taken over the scenario's window, not the whole run.
WINDOWED = ("rms_depth_error", "steady_state_error", "E_z", "E_u", "E_s")


def _window_note(rows: list[ComparisonRow]) -> str:
    """Which metrics are over the window, and the window (s)."""
    if not rows:
        return ""
    t0, t1 = rows[0].result.window
    return (f"Over the window [{t0:g}, {t1:g}] s: {', '.join(WINDOWED)}; every other metric "
            "over the whole run.")


def _notes_lines(rows: list[ComparisonRow]) -> list[str]:
    """One line per distinct note, in table order, naming the controllers it applies to;
    design warnings first."""
    by_text: dict[tuple[str, str], list[str]] = {}
    for r in rows:
        for key, text in r.notes.items():
            by_text.setdefault((key, text), []).append(r.name)
    if not by_text:
        return []
    items = sorted(by_text.items(), key=lambda kv: not kv[0][0].startswith("design"))
    everyone = [r.name for r in rows]
    out = ["", "Notes:"]
    for (key, text), names in items:
        who = "all" if names == everyone and len(names) > 1 else ", ".join(names)
        out.append(f"- {who}: {key}: {text}")
    return out


def write_comparison(scenario: Scenario, rows: list[ComparisonRow], out: Path) -> list[Path]:
    """comparison.csv / .json / .md, checks.json (the designs' checks,
    :mod:`afsmc.analysis.evidence`), manifest.json (:mod:`afsmc.analysis.provenance`) and
    the two figures.

    Parameters
    ----------
    scenario : Scenario
        The scenario the rows flew.
    rows : list of ComparisonRow
        The rows of :func:`run_comparison`.
    out : Path
        The output folder (created if missing).

    Returns
    -------
    list of Path
        comparison.csv, comparison.json, checks.json, manifest.json, comparison.md,
        overlay.png and metrics.png.
    """
    from .plots import plot_metric_bars, plot_overlay
    out.mkdir(parents=True, exist_ok=True)
    header = ["controller", "gains_from", "status", "t_diverged", *METRIC_NAMES]
    csv_path = out / "comparison.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            t_div = r.result.t_diverged[0]
            w.writerow([r.name, r.gains_from, r.result.status[0].name.lower(),
                        "" if math.isinf(t_div) else format_number(float(t_div)),
                        *(_cell(r.metrics[k]) for k in METRIC_NAMES)])
    spec = scenario.spec
    record = {
        "scenario": spec.name, "source": scenario.source, "seed": spec.seed,
        "common_random_numbers": "every controller ran with the scenario's seed: the same "
                                 "sensor noise and wave realisation",
        "window": list(rows[0].result.window) if rows else None,
        "units": dict(METRICS),
        "controllers": [{
            "name": r.name, "gains_from": r.gains_from, "gains": r.controller.describe(),
            "status": r.result.status[0].name.lower(), "message": r.result.message(0),
            "t_diverged": None if math.isinf(r.result.t_diverged[0])
            else float(r.result.t_diverged[0]),
            "metrics": r.metrics, "notes": r.notes} for r in rows],
        "definitions": "docs/metrics.md",
    }
    json_path = write_json(out / "comparison.json", record)
    checks = write_json(out / "checks.json", checks_document([scenario_checks(
        scenario, [(r.name, r.controller, r.result) for r in rows])]))
    manifest = write_json(out / "manifest.json",
                          run_manifest("compare", [(spec.name, scenario)]))
    md_path = out / "comparison.md"
    cols = ["controller", "gains from", "status", *METRIC_NAMES]
    lines = [f"# {spec.name}: controller comparison", "",
             f"Scenario `{scenario.source}`, seed {spec.seed} for every controller (same noise "
             f"and waves). Metrics: docs/metrics.md; units: " +
             ", ".join(f"{k} {u}" for k, u in METRICS) + ". " + _window_note(rows), "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    steps = mission_steps(spec.mission, spec.plant.initial.z, spec.duration) or []
    flat = [s.z_to == s.z_from for s in steps]
    for r in rows:
        lines.append("| " + " | ".join([r.name, r.gains_from, r.result.message(0),
                                        *(_short(r.metrics[k], flat) for k in METRIC_NAMES)])
                     + " |")
    lines += _notes_lines(rows)
    md_path.write_text("\n".join(lines) + "\n")
    figs = [plot_overlay([(r.name, r.result) for r in rows], out / "overlay.png",
                         f"{spec.name}: depth, pitch and fin angle"),
            plot_metric_bars([(r.name, {k: v for k, v in r.metrics.items()
                                        if k not in HIGHER_IS_BETTER}) for r in rows],
                             out / "metrics.png",
                             f"{spec.name}: each metric / the largest value (lower is better)")]
    return [csv_path, json_path, checks, manifest, md_path, *figs]


# -- many seeds -----------------------------------------------------------------------------
#: Most seeds ``compare --seeds`` flies.
MAX_SEEDS = 1000
#: The metrics pooled over the seeds (and compared pairwise across them).
POOLED = ("IAE", "rms_depth_error", "peak_depth_error", "rms_fin", "rms_fin_rate",
          "pitch_rms", "min_depth")


def comparison_seeds(scenario: Scenario, n: int) -> list[int]:
    """The seeds of a comparison over ``n`` seeds: the scenario's seed and the n - 1 after it
    (seed, seed + 1, ...), so that seed k is re-run alone by setting the file's ``seed``.

    Parameters
    ----------
    scenario : Scenario
    n : int
        Seeds, 1 .. MAX_SEEDS.

    Returns
    -------
    list of int

    Raises
    ------
    InputError
        For n out of range, seeds beyond the largest seed a file may hold, or n > 1 on a
        scenario without sensor noise or waves (the seed changes nothing there: N copies of
        one run would pass for N independent replicates).
    """
    from ..scenario.ranges import MAX_SEED
    if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_SEEDS):
        raise InputError("--seeds", "", f"an integer in [1, {MAX_SEEDS}]", repr(n))
    sens = scenario.sensors()
    noisy = any(getattr(sens, ch).noise_std > 0 for ch in ("w", "q", "theta", "z"))
    if n > 1 and not (noisy or scenario.disturbance().waves.Hs > 0):
        raise InputError("--seeds", "", "a scenario with sensor noise or waves (the seed "
                         "draws only those)", f"{scenario.spec.name}: neither, so every seed "
                         "flies the same run")
    first = scenario.spec.seed
    if first + n - 1 > MAX_SEED:
        raise InputError("--seeds", "", f"seeds up to {MAX_SEED} (the scenario's seed "
                         f"{first} + {n} - 1)", str(first + n - 1))
    return [first + k for k in range(n)]


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    """The scenario with its ``seed`` replaced (every random draw comes from it).

    Parameters
    ----------
    scenario : Scenario
    seed : int

    Returns
    -------
    Scenario
    """
    return dataclasses.replace(scenario, spec=scenario.spec.model_copy(update={"seed": seed}))


def run_seeds(scenario: Scenario, built, seeds: Sequence[int]) -> list[list[ComparisonRow]]:
    """Every controller of ``built`` on ``scenario`` under each seed: common random numbers,
    each seed's noise and waves the same for every controller.

    Parameters
    ----------
    scenario : Scenario
    built : sequence of tuple
        :func:`build_controllers`.
    seeds : sequence of int
        :func:`comparison_seeds`.

    Returns
    -------
    list of list of ComparisonRow
        Per seed, the rows of :func:`run_comparison`.
    """
    return [run_comparison(with_seed(scenario, s), built) for s in seeds]


def seeds_table(per_seed: list[list[ComparisonRow]], seeds: Sequence[int]):
    """The runs of a many-seed comparison as a campaign-like table: one row per (seed,
    controller) with ``case`` (the seed's index), ``seed``, ``controller``, ``failed`` (not
    ok), ``status`` and each metric (a per-step metric by its worst step; null when not
    applicable or cut short), for :func:`afsmc.campaign.paired_rows`.

    Parameters
    ----------
    per_seed : list of list of ComparisonRow
    seeds : sequence of int

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd
    recs = []
    for k, (seed, rows) in enumerate(zip(seeds, per_seed)):
        for r in rows:
            rec = {"case": k, "seed": seed, "controller": r.name,
                   "status": r.result.status[0].name.lower(),
                   "failed": r.result.status[0] is not RunStatus.OK}
            for m in METRIC_NAMES:
                v = worst_step(r.metrics[m])
                rec[m] = math.nan if v is None else float(v)
            recs.append(rec)
    return pd.DataFrame(recs)


def pooled_rows(table, names: Sequence[str], seed: int, metrics=POOLED) -> list[dict]:
    """Per controller: runs, failures with their Wilson interval, and per metric the median
    over the seeds it flew with a bootstrap interval (:func:`afsmc.campaign.summary.
    quantile_interval`), seeded from ``seed``.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`seeds_table`.
    names : sequence of str
        The controllers, in order.
    seed : int
        Seeds the bootstrap.
    metrics : sequence of str

    Returns
    -------
    list of dict
        ``controller``, ``metric`` ("failures" or a metric), ``value``, ``ci_low``,
        ``ci_high``, ``n``.
    """
    from ..campaign.summary import quantile_interval, wilson_interval
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED5]))
    out = []
    for name in names:
        sub = table[table["controller"] == name]
        k, n = int(sub["failed"].sum()), len(sub)
        lo, hi = wilson_interval(k, n)
        out.append(dict(controller=name, metric="failures", value=k / n if n else math.nan,
                        ci_low=lo, ci_high=hi, n=n))
        for m in metrics:
            x = sub[m].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            v = float(np.median(x)) if len(x) else math.nan
            lo, hi = quantile_interval(x, 0.5, rng) if len(x) else (math.nan, math.nan)
            out.append(dict(controller=name, metric=m, value=v, ci_low=lo, ci_high=hi,
                            n=len(x)))
    return out


def write_seeds(scenario: Scenario, per_seed: list[list[ComparisonRow]], seeds: Sequence[int],
                out: Path) -> tuple[list[Path], list[dict]]:
    """The files of a comparison over several seeds: comparison.csv (one row per seed and
    controller), pooled.csv (median over the seeds with intervals, failures with Wilson
    intervals), paired.csv (each pair over the seeds, :func:`afsmc.campaign.paired_rows`),
    comparison.json, comparison.md, and the first seed's checks, manifest and figures.

    Parameters
    ----------
    scenario : Scenario
    per_seed : list of list of ComparisonRow
        :func:`run_seeds`.
    seeds : sequence of int
    out : Path

    Returns
    -------
    (list of Path, list of dict)
        The files written and the pooled rows (:func:`pooled_rows`).
    """
    from ..campaign.paired import best_by_metric, paired_markdown, paired_rows, write_paired_csv
    out.mkdir(parents=True, exist_ok=True)
    first = write_comparison(with_seed(scenario, seeds[0]), per_seed[0], out)
    names = [r.name for r in per_seed[0]]
    table = seeds_table(per_seed, seeds)
    csv_path = out / "comparison.csv"
    cols = ["seed", "controller", "status", *METRIC_NAMES]
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for rec in table.to_dict("records"):
            w.writerow([rec["seed"], rec["controller"], rec["status"],
                        *(format_number(rec[m]) for m in METRIC_NAMES)])
    pooled = pooled_rows(table, names, seeds[0])
    pooled_path = out / "pooled.csv"
    with pooled_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "metric", "value", "ci_low", "ci_high", "n"])
        for r in pooled:
            w.writerow([r["controller"], r["metric"], *(format_number(r[k]) for k in
                                                      ("value", "ci_low", "ci_high")), r["n"]])
    paired = paired_rows(table, names, metrics=list(POOLED), seed=seeds[0]) \
        if len(names) > 1 else []
    paired_path = write_paired_csv(paired, out / "paired.csv")
    best = best_by_metric(paired, names) if paired else {}
    spec = scenario.spec
    md = [f"# {spec.name}: controller comparison over {len(seeds)} seeds", "",
          f"Scenario `{scenario.source}`, seeds {seeds[0]}..{seeds[-1]}: under each seed every "
          "controller flies the same noise and waves (common random numbers). Median over "
          "the seeds with 95 % bootstrap intervals; failures with 95 % Wilson intervals. "
          + _window_note(per_seed[0]), "",
          "| controller | failures | " + " | ".join(POOLED) + " |",
          "|---|---|" + "---|" * len(POOLED)]
    by = {(r["controller"], r["metric"]): r for r in pooled}
    for name in names:
        f = by[(name, "failures")]
        cells = [f"{round(f['value'] * f['n'])}/{f['n']} [{f['ci_low']:.0%}, "
                 f"{f['ci_high']:.0%}]"]
        for m in POOLED:
            r = by[(name, m)]
            cells.append("n/a" if not r["n"] else f"{short_number(r['value'])} "
                         f"[{short_number(r['ci_low'])}, {short_number(r['ci_high'])}]")
        md.append(f"| {name} | " + " | ".join(cells) + " |")
    if paired:
        md += ["", paired_markdown(paired, best, scope=f"the {len(seeds)} seeds")]
    md += ["", "Per seed: comparison.csv. The first seed's tables and figures: as a "
           "one-seed comparison (overlay.png, metrics.png)."]
    md_path = out / "comparison.md"
    md_path.write_text("\n".join(md) + "\n")
    record = {"scenario": spec.name, "source": scenario.source, "seeds": list(seeds),
              "common_random_numbers": "under each seed every controller ran with the same "
                                       "sensor noise and wave realisation",
              "pooled": pooled, "paired": paired, "best": best, "definitions": "docs/metrics.md"}
    json_path = write_json(out / "comparison.json", record)
    figures = [p for p in first if p.suffix == ".png"]
    others = [p for p in first if p.name in ("checks.json", "manifest.json")]
    return [csv_path, pooled_path, paired_path, json_path, md_path, *others, *figures], pooled
