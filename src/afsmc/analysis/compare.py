"""``afsmc compare``: every controller on one scenario and one noise and wave realisation.

The scenario's seed feeds every run (common random numbers: the sensor noise of step k and the
wave phases are functions of the seed alone), so the rows differ by the controller only.
Files: comparison.csv, comparison.json, comparison.md (one row per controller), overlay.png
(depth, pitch and fin angle of every controller) and metrics.png (each metric divided by
the largest value among the controllers).

A scenario with an estimator (``[estimator]``), or a comparison given estimators
(``--estimator kalman,none``: every controller on each, side by side, e.g. on the full state
and on estimates), has one row per controller and estimator, labelled "NAME (ESTIMATOR)", an
``estimator`` column and the navigation metrics (:mod:`afsmc.analysis.consistency`); without
an estimator the files are as they were.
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
from ..campaign.columns import NAV_METRICS
from .consistency import NAV_METRIC_NAMES, NAV_SHOWN, navigation_metrics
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
    estimator : str
        The estimator the law flew on (``estimator.type``; ``"none"``: the held samples).
    navigation : dict
        The navigation metrics (:func:`afsmc.analysis.consistency.navigation_metrics`;
        empty for a run without navigation).
    shown : bool
        Whether the comparison involves an estimator: the row is labelled with its
        estimator and the tables show the navigation metrics.
    """

    name: str
    controller: Controller
    gains_from: str
    result: SimResult
    metrics: dict
    notes: dict
    estimator: str = "none"
    navigation: dict = dataclasses.field(default_factory=dict)
    shown: bool = False

    @property
    def label(self) -> str:
        """The row's name in tables and figures: the controller's, with its estimator in
        parentheses when the comparison involves an estimator."""
        return f"{self.name} ({self.estimator})" if self.shown else self.name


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


def parse_estimators(text: str | None) -> list[str] | None:
    """``"kalman,none"`` -> ["kalman", "none"] (the ``--estimator`` option); None -> None.

    Parameters
    ----------
    text : str or None
        Comma-separated estimator types
        (:data:`afsmc.scenario.estimator_specs.ESTIMATOR_TYPES`).

    Returns
    -------
    list of str or None
        The types, in order; None when the option is not given (the scenario's own).

    Raises
    ------
    InputError
        For an empty list, an unknown type or one given twice (naming ``--estimator``).
    """
    if text is None:
        return None
    from ..scenario.estimator_specs import ESTIMATOR_TYPES
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in ESTIMATOR_TYPES]
    if not names or unknown:
        raise InputError("--estimator", "", "a comma-separated list of estimator types from "
                         + ", ".join(ESTIMATOR_TYPES), repr(text))
    if len(set(names)) != len(names):
        raise InputError("--estimator", "", "each estimator once", repr(text))
    return names


def estimator_scenarios(scenario: Scenario, estimators: Sequence[str] | None
                        ) -> list[Scenario]:
    """The scenario flown on each estimator type (:meth:`afsmc.scenario.Scenario.
    with_estimator`); None: the scenario itself, on its own estimator.

    Parameters
    ----------
    scenario : Scenario
    estimators : sequence of str or None
        :func:`parse_estimators`.

    Returns
    -------
    list of Scenario
        One per estimator, in order.

    Raises
    ------
    InputError
        Naming ``--estimator``, for a type the scenario cannot fly.
    """
    if estimators is None:
        return [scenario]
    return [scenario.with_estimator(e) for e in estimators]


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


def run_comparison(scenario: Scenario, built,
                   estimators: Sequence[str] | None = None) -> list[ComparisonRow]:
    """Run every controller of ``built`` on ``scenario`` (same seed for all), on each of
    ``estimators`` (default: the scenario's own estimator).

    Parameters
    ----------
    scenario : Scenario
        The scenario to fly.
    built : sequence of tuple
        ``(name, controller, gains_from)``, as :func:`build_controllers` gives them.
    estimators : sequence of str, optional
        Estimator types (:func:`parse_estimators`): every controller flies on each, its
        rows side by side.

    Returns
    -------
    list of ComparisonRow
        One row per controller (and estimator, the estimators inner), in order: its run,
        metrics and notes.

    Raises
    ------
    InputError
        Naming ``--estimator``, for an estimator the scenario cannot fly.
    """
    spec = scenario.spec
    fin_max = math.radians(spec.fins.max_deg)
    steps = mission_steps(spec.mission, spec.plant.initial.z, spec.duration)
    feasibility = scenario.feasibility_warnings()
    flown = estimator_scenarios(scenario, estimators)
    shown = estimators is not None and estimators != ["none"] or \
        spec.estimator.type != "none"
    rows = []
    for name, ctrl, where in built:
        for sc in flown:
            res = sc.run(controller=ctrl, warn=False)
            metrics, notes = run_metrics(res, 0, fin_max=fin_max, steps=steps)
            for k, warning in enumerate(ctrl.design_warnings()):
                notes[f"design{'' if k == 0 else k}"] = warning
            for k, warning in enumerate(feasibility):
                notes[f"feasibility{'' if k == 0 else k}"] = warning
            nav, nav_notes = navigation_metrics(res, 0)
            notes.update(nav_notes)
            rows.append(ComparisonRow(name, ctrl, where, res, metrics, notes,
                                      sc.spec.estimator.type, nav, shown))
    return rows


def involves_estimator(rows: Sequence[ComparisonRow]) -> bool:
    """Whether a comparison's rows involve an estimator (their tables then show it).

    Parameters
    ----------
    rows : sequence of ComparisonRow

    Returns
    -------
    bool
    """
    return any(r.shown for r in rows)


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
            by_text.setdefault((key, text), []).append(r.label)
    if not by_text:
        return []
    items = sorted(by_text.items(), key=lambda kv: not kv[0][0].startswith("design"))
    everyone = [r.label for r in rows]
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
    nav = involves_estimator(rows)
    header = ["controller", *(["estimator"] if nav else []), "gains_from", "status",
              "t_diverged", *METRIC_NAMES, *(NAV_METRIC_NAMES if nav else ())]
    csv_path = out / "comparison.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            t_div = r.result.t_diverged[0]
            w.writerow([r.name, *([r.estimator] if nav else []), r.gains_from,
                        r.result.status[0].name.lower(),
                        "" if math.isinf(t_div) else format_number(float(t_div)),
                        *(_cell(r.metrics[k]) for k in METRIC_NAMES),
                        *(_cell(r.navigation.get(k)) for k in (NAV_METRIC_NAMES if nav
                                                               else ()))])
    spec = scenario.spec
    flown = _flown_scenarios(scenario, rows) if nav else {}
    record = {
        "scenario": spec.name, "source": scenario.source, "seed": spec.seed,
        "common_random_numbers": "every controller ran with the scenario's seed: the same "
                                 "sensor noise and wave realisation",
        "window": list(rows[0].result.window) if rows else None,
        "units": {**dict(METRICS), **(dict(NAV_METRICS) if nav else {})},
        "controllers": [{
            "name": r.name, "gains_from": r.gains_from, "gains": r.controller.describe(),
            "status": r.result.status[0].name.lower(), "message": r.result.message(0),
            "t_diverged": None if math.isinf(r.result.t_diverged[0])
            else float(r.result.t_diverged[0]),
            "metrics": r.metrics, "notes": r.notes,
            **({"label": r.label, "estimator": r.estimator,
                "estimator_settings": flown[r.estimator].estimator_settings(),
                "navigation": r.navigation} if nav else {})} for r in rows],
        "definitions": "docs/metrics.md",
    }
    json_path = write_json(out / "comparison.json", record)
    checks = write_json(out / "checks.json", checks_document([scenario_checks(
        scenario, [(r.label, r.controller, r.result) for r in rows])]))
    labelled = [(spec.name, scenario)] + [(f"{spec.name} ({e})", sc) for e, sc in flown.items()
                                          if sc is not scenario]
    manifest = write_json(out / "manifest.json", run_manifest("compare", labelled))
    md_path = out / "comparison.md"
    cols = ["controller", *(["estimator"] if nav else []), "gains from", "status",
            *METRIC_NAMES]
    lines = [f"# {spec.name}: controller comparison", "",
             f"Scenario `{scenario.source}`, seed {spec.seed} for every controller (same noise "
             f"and waves). Metrics: docs/metrics.md; units: " +
             ", ".join(f"{k} {u}" for k, u in METRICS) + ". " + _window_note(rows), "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    steps = mission_steps(spec.mission, spec.plant.initial.z, spec.duration) or []
    flat = [s.z_to == s.z_from for s in steps]
    for r in rows:
        lines.append("| " + " | ".join([r.name, *([r.estimator] if nav else []), r.gains_from,
                                        r.result.message(0),
                                        *(_short(r.metrics[k], flat) for k in METRIC_NAMES)])
                     + " |")
    if nav:
        lines += navigation_markdown(rows)
    lines += _notes_lines(rows)
    md_path.write_text("\n".join(lines) + "\n")
    figs = [plot_overlay([(r.label, r.result) for r in rows], out / "overlay.png",
                         f"{spec.name}: depth, pitch and fin angle"),
            plot_metric_bars([(r.label, {k: v for k, v in r.metrics.items()
                                         if k not in HIGHER_IS_BETTER}) for r in rows],
                             out / "metrics.png",
                             f"{spec.name}: each metric / the largest value (lower is better)")]
    return [csv_path, json_path, checks, manifest, md_path, *figs]


def _flown_scenarios(scenario: Scenario, rows) -> dict[str, Scenario]:
    """The scenario each estimator of ``rows`` flew, by estimator type, in row order."""
    return {e: scenario.with_estimator(e) for e in dict.fromkeys(r.estimator for r in rows)}


def navigation_markdown(rows: Sequence[ComparisonRow]) -> list[str]:
    """The lines of a comparison's navigation table (comparison.md): per controller and
    estimator, :data:`afsmc.analysis.consistency.NAV_SHOWN`, NEES and NIS with their 95 %
    chi-square bands (:func:`afsmc.analysis.consistency.consistency`).

    Parameters
    ----------
    rows : sequence of ComparisonRow

    Returns
    -------
    list of str
        Markdown lines (a blank line first).
    """
    from .consistency import consistency
    units = dict(NAV_METRICS)
    cols = ["controller", "estimator", *(f"{k} ({units[k]})" if units[k] != "1" else k
                                         for k in NAV_SHOWN), "NEES in 95 % band",
            "NIS in 95 % band"]
    out = ["", "Navigation (the estimate against the truth; NEES of [w, q, theta, z], 4 "
           "degrees of freedom, no per-run band; NIS against its 95 % chi-square band: "
           "docs/metrics.md):", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        bands = {c["statistic"]: c for c in consistency(r.navigation)}
        cells = [_short(r.navigation.get(k)) for k in NAV_SHOWN]
        for name in ("NEES", "NIS"):
            c = bands.get(name)
            cells.append("n/a" if c is None else
                         f"{'yes' if c['inside'] else 'NO'} [{c['low']:.3g}, {c['high']:.3g}]")
        out.append("| " + " | ".join([r.name, r.estimator, *cells]) + " |")
    return out


# -- many seeds -----------------------------------------------------------------------------
#: Most seeds ``compare --seeds`` flies.
MAX_SEEDS = 1000
#: The metrics pooled over the seeds (and compared pairwise across them).
POOLED = ("IAE", "rms_depth_error", "peak_depth_error", "rms_fin", "rms_fin_rate",
          "pitch_rms", "min_depth")
#: The navigation metrics pooled too (pooled.csv) when the comparison involves an estimator.
NAV_POOLED = ("est_rms_w", "est_rms_z", "nees_mean", "nis_mean")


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
    noisy = any(getattr(sens, ch).noise_std > 0 or getattr(sens, ch).bias_walk > 0
                or getattr(sens, ch).spike_prob > 0 for ch in ("w", "q", "theta", "z")) \
        or sens.dvl_dropout > 0
    if n > 1 and not (noisy or scenario.disturbance().waves.Hs > 0):
        raise InputError("--seeds", "", "a scenario with sensor noise or waves (the seed "
                         "draws only those, and the sensors' bias walks, spikes and DVL "
                         "dropouts)", f"{scenario.spec.name}: neither, so every seed "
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


def run_seeds(scenario: Scenario, built, seeds: Sequence[int],
              estimators: Sequence[str] | None = None) -> list[list[ComparisonRow]]:
    """Every controller of ``built`` on ``scenario`` under each seed: common random numbers,
    each seed's noise and waves the same for every controller.

    Parameters
    ----------
    scenario : Scenario
    built : sequence of tuple
        :func:`build_controllers`.
    seeds : sequence of int
        :func:`comparison_seeds`.
    estimators : sequence of str, optional
        :func:`parse_estimators`: every controller on each.

    Returns
    -------
    list of list of ComparisonRow
        Per seed, the rows of :func:`run_comparison`.
    """
    return [run_comparison(with_seed(scenario, s), built, estimators) for s in seeds]


def seeds_table(per_seed: list[list[ComparisonRow]], seeds: Sequence[int]):
    """The runs of a many-seed comparison as a campaign-like table: one row per (seed,
    controller) with ``case`` (the seed's index), ``seed``, ``controller``, ``failed`` (not
    ok), ``status`` and each metric (a per-step metric by its worst step; null when not
    applicable or cut short), for :func:`afsmc.campaign.paired_rows`. A comparison that
    involves an estimator names each row by its label ("pid (kalman)") and adds the
    navigation metrics.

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
            rec = {"case": k, "seed": seed, "controller": r.label,
                   "status": r.result.status[0].name.lower(),
                   "failed": r.result.status[0] is not RunStatus.OK}
            for m in METRIC_NAMES:
                v = worst_step(r.metrics[m])
                rec[m] = math.nan if v is None else float(v)
            if r.shown:
                for m in NAV_METRIC_NAMES:
                    v = r.navigation.get(m)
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
    names = [r.label for r in per_seed[0]]
    table = seeds_table(per_seed, seeds)
    csv_path = out / "comparison.csv"
    nav = NAV_METRIC_NAMES if involves_estimator(per_seed[0]) else ()
    cols = ["seed", "controller", "status", *METRIC_NAMES, *nav]
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for rec in table.to_dict("records"):
            w.writerow([rec["seed"], rec["controller"], rec["status"],
                        *(format_number(rec[m]) for m in METRIC_NAMES + nav)])
    pooled = pooled_rows(table, names, seeds[0],
                         POOLED + (NAV_POOLED if nav else ()))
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
