"""The ``afsmc`` command.

Exit status: 0 done; 1 ``simulate`` finished but the vehicle diverged, lost tracking, broke
the surface or struck the seabed (its files are written), or ``export c --check`` found the generated code wrong or the loop diverged
(its files are written);
2 a user mistake (bad file, key, value or --out), with a one-paragraph message naming the
file, the key, what was expected and what was found; 3 an internal error (a short message,
the traceback with AFSMC_TRACEBACK=1); 130 interrupted (Ctrl-C; nothing half-written).
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from pathlib import Path

from ._lazy import exit_on_interrupt, exits_on_interrupt
from .errors import DesignError, InputError
from .options import TIMESERIES_FORMATS, add_command, add_gains_option, add_out_options

EXIT_OK, EXIT_DIVERGED, EXIT_USER, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: What Ctrl-C during a command prints (stderr) before it exits 130.
INTERRUPTED_MESSAGE = ("afsmc: interrupted (an output folder is left as it was, or complete: "
                       "never half-written)")
#: What ``afsmc compare`` flies when --controllers is not given.
DEFAULT_COMPARED = ("afsmc", "smc", "pid", "lqi", "bl_smc", "stsmc", "adrc")
#: A run longer than this many integration steps gets a notice of its duration first.
LONG_RUN_STEPS = 500_000_000

DESCRIPTION = """\
Depth control of underactuated AUVs around the adaptive fuzzy sliding mode controller of
Chen et al. (2019): reproduce the paper, run scenario files, compare controllers, print
designs, measure speed."""

EPILOG = """\
exit status: 0 done; 1 simulate: the vehicle diverged, lost tracking or touched the surface
or seabed, export c --check: the check failed (outputs written); 2 bad input;
3 internal error (AFSMC_TRACEBACK=1 shows the traceback); 130 interrupted.
docs: README.md, docs/scenarios.md (scenario files), docs/controllers.md, docs/metrics.md,
docs/paper-reading.md."""


def _print_written(out: Path, names) -> None:
    from .outputs import print_written
    print_written(out, names)


def _warn_feasibility(scenario) -> list[str]:
    """Print (stderr) and return the scenario's feasibility warnings, one line each."""
    lines = scenario.feasibility_warnings()
    for line in lines:
        print(f"afsmc: warning: {line} (the run flies; see afsmc envelope)", file=sys.stderr)
    return lines


def _cmd_paper(args) -> int:
    from .analysis.paper_report import format_table, run_paper
    from .outputs import output_folder
    out = Path(args.out)
    with output_folder(out, "paper", args.overwrite, need_bytes=12 * 2**20) as tmp:
        rows, paths = run_paper(tmp)
        if not args.no_report:
            from .report import write_report
            paths.append(write_report(tmp, kind="paper", shown_as=out))
    print("Table 3 (E_z m^2, E_u, E_s; window t in [15, 50] s, see docs/paper-reading.md)")
    print(format_table(rows))
    print()
    _print_written(out, [p.name for p in paths])
    return EXIT_OK


def _gains(args):
    from .scenario.gains import gains_option
    return gains_option(args.gains)


def _cmd_design(args) -> int:
    from .analysis.paper_report import design_record
    from .outputs import dumps_json
    from .scenario import Scenario
    print(dumps_json(design_record(Scenario.load(args.scenario, _gains(args)))))
    return EXIT_OK


def _cmd_simulate(args) -> int:
    from .analysis.run_report import write_run
    from .outputs import output_folder
    from .scenario import Scenario
    from .sim.simulate import log_bytes
    scenario = Scenario.load(args.scenario, _gains(args))
    scenario.check()
    warnings = _warn_feasibility(scenario)
    spec = scenario.spec
    n_steps = scenario.n_steps
    ts_bytes = log_bytes(1, n_steps, spec.log_every) * 5 // 2       # CSV: <= 20 bytes a number
    if args.timeseries == "parquet":
        ts_bytes //= 2                                    # Parquet: 8 bytes a number, and spare
    if n_steps > LONG_RUN_STEPS:
        print(f"afsmc: {n_steps:,} steps: this run takes about "
              f"{n_steps / 3e6 / 60:,.0f} min or more; Ctrl-C stops it", file=sys.stderr)
    out = Path(args.out)
    with output_folder(out, "simulate", args.overwrite, need_bytes=ts_bytes + 2**20) as tmp:
        result = scenario.run(warn=False)
        paths = write_run(scenario, result, tmp, warnings, args.timeseries)
    m = result.scenario_metrics(0)
    print(f"{spec.name}: {result.message(0)}")
    mission = scenario.mission()       # the online step: the profile's end against the start
    stepped = mission.kind == 0 and mission.zs[-1] != spec.plant.initial.z

    def shown(key):                 # null as n/a: never inf, nor 0 for "no step"
        if key in ("settling_time", "overshoot_pct") and not stepped:
            return "n/a (no step)"
        if key == "settling_time" and math.isinf(m[key]):
            return "not settled"
        return f"{m[key]:.4g}" if math.isfinite(m[key]) else "n/a"

    print("  " + "  ".join(f"{k} = {shown(k)}" for k in ("E_z", "IAE", "settling_time",
                                                          "overshoot_pct", "max_abs_u")))
    if scenario.spec.estimator.type != "none":
        print("  " + _estimator_summary(scenario, m))
    _print_written(out, [p.name for p in paths])
    return EXIT_OK if result.ok[0] else EXIT_DIVERGED


def _estimator_summary(scenario, m: dict) -> str:
    """One line of ``simulate``'s summary: the estimator and its metrics (NEES and NIS with
    whether each is inside its 95 % chi-square band)."""
    from .analysis.consistency import consistency
    est = scenario.spec.estimator

    def value(key, unit=""):
        v = m.get(key, math.nan)
        return f"{v:.4g}{unit}" if math.isfinite(v) else "n/a"

    parts = [f"estimator = {est.type}" + (" (offset-free)" if est.offset_free else ""),
             f"est_rms_w = {value('est_rms_w')}", f"est_rms_z = {value('est_rms_z')}"]
    bands = {c["statistic"]: c for c in consistency(m)}
    for name, key in (("NEES", "nees_mean"), ("NIS", "nis_mean")):
        c = bands.get(name)
        parts.append(f"{key} = {value(key)}" + (
            "" if c is None else f" ({'inside' if c['inside'] else 'OUTSIDE'} "
                                 f"[{c['low']:.3g}, {c['high']:.3g}])"))
    parts.append("trim_settle_time = " + ("not settled" if m.get("trim_settle_time") ==
                                           math.inf else value("trim_settle_time")))
    parts.append(f"rejected_samples = {value('rejected_samples')}")
    return "  ".join(parts)


def _cmd_compare(args) -> int:
    from .analysis.compare import (build_controllers, comparison_seeds, estimator_scenarios,
                                   involves_estimator, parse_controllers, parse_estimators,
                                   run_comparison, write_comparison)
    from .analysis.metrics import worst_step
    from .outputs import output_folder
    from .scenario import Scenario
    from .sim.simulate import log_bytes
    names = parse_controllers(args.controllers)
    estimators = parse_estimators(args.estimator)
    plant = {k: v for k, v in (("parameters", args.parameters), ("speed", args.speed))
             if v is not None}
    scenario = Scenario.load(args.scenario, _gains(args), plant)
    scenario.check()
    for flown in estimator_scenarios(scenario, estimators):   # every estimator, built
        flown.check(log=False)
    seeds = comparison_seeds(scenario, args.seeds)
    built = build_controllers(scenario, names)          # every design before any run
    scenario.check_log(len(built) * len(estimators or [None]))
    _warn_feasibility(scenario)
    spec = scenario.spec
    need = log_bytes(1, scenario.n_steps, spec.log_every) // 4 + 4 * 2**20
    out = Path(args.out)
    if len(seeds) > 1:
        return _compare_seeds(scenario, built, seeds, out, args.overwrite, need, estimators)
    with output_folder(out, "compare", args.overwrite, need_bytes=need) as tmp:
        rows = run_comparison(scenario, built, estimators)
        paths = write_comparison(scenario, rows, tmp)
    nav = involves_estimator(rows)
    shown = ("IAE", "rms_depth_error", "settling_time", "rms_fin", "chattering_index")
    nav_shown = ("est_rms_z", "nees_mean", "nis_mean") if nav else ()
    width = 26 if nav else 11
    print(f"{spec.name}: {len(rows)} " + (f"runs ({len(built)} controllers x "
                                          f"{len(rows) // max(1, len(built))} estimators)"
                                          if nav else "controllers") +
          f", seed {spec.seed} for all (same noise and waves)")
    print(f"  {'controller':<{width}}{'gains from':<38}" + "".join(
        f"{k:>18}" for k in shown + nav_shown))
    for r in rows:
        if r.metrics["IAE"] is None:                  # cut short: no metrics to show
            print(f"  {r.label:<{width}}{r.gains_from:<38}  {r.result.message(0)}")
            continue
        values = [worst_step(r.metrics[k]) for k in shown] + [r.navigation.get(k)
                                                              for k in nav_shown]
        cells = ["n/a" if v is None else f"{v:.4g}" for v in values]
        status = "" if r.result.ok[0] else f"  ({r.result.message(0)})"
        print(f"  {r.label:<{width}}{r.gains_from:<38}" + "".join(f"{c:>18}" for c in cells)
              + status)
    _print_written(out, [p.name for p in paths])
    return EXIT_OK


def _compare_seeds(scenario, built, seeds, out: Path, overwrite: bool, need: int,
                   estimators=None) -> int:
    """``compare --seeds N``: every controller under each seed, then the pooled table."""
    from .analysis.compare import POOLED, run_seeds, write_seeds
    from .outputs import output_folder, short_number
    spec = scenario.spec
    runs = len(built) * len(estimators or [None])
    print(f"afsmc: {runs} {'runs' if estimators else 'controllers'} x {len(seeds)} seeds",
          file=sys.stderr)
    with output_folder(out, "compare", overwrite, need_bytes=need) as tmp:
        per_seed = run_seeds(scenario, built, seeds, estimators)
        paths, rows = write_seeds(scenario, per_seed, seeds, tmp)
    pooled = {(r["controller"], r["metric"]): r for r in rows}
    shown = POOLED[:4]
    labels = [r.label for r in per_seed[0]]
    width = max([11] + [len(x) + 2 for x in labels])
    print(f"{spec.name}: {len(built)} controllers, seeds {seeds[0]}..{seeds[-1]} (the same "
          "noise and waves for all under each seed); median over the seeds [95 %]")
    print(f"  {'controller':<{width}}{'failed':>8}" + "".join(f"{k:>30}" for k in shown))
    for name in labels:
        f = pooled[(name, "failures")]
        cells = []
        for k in shown:
            r = pooled[(name, k)]
            cells.append("n/a" if not r["n"] else f"{short_number(r['value'])} "
                         f"[{short_number(r['ci_low'])}, {short_number(r['ci_high'])}]")
        print(f"  {name:<{width}}{round(f['value'] * f['n']):>5}/{f['n']:<2}"
              + "".join(f"{c:>30}" for c in cells))
    print("  paired comparisons (best only where separated): comparison.md, paired.csv")
    _print_written(out, [p.name for p in paths])
    return EXIT_OK


def _cmd_envelope(args) -> int:
    import math

    from .analysis.envelope import flight_envelope, summary, surge_summary, write_envelope
    from .outputs import output_folder
    from .params import load_vehicle_params
    params = load_vehicle_params(args.parameters)
    for key, value in (("--fin-max-deg", args.fin_max_deg), ("--pitch-max-deg",
                                                              args.pitch_max_deg)):
        if not (0 < value <= 90 or (key == "--pitch-max-deg" and value == math.inf)):
            raise InputError(key, "", "an angle in (0, 90] deg" + (" or inf" if "pitch" in key
                                                                   else ""), repr(value))
    if not (0 < args.speed_range[0] < args.speed_range[1] <= 100):
        raise InputError("--speed-range", "", "LO HI with 0 < LO < HI <= 100 m/s",
                         " ".join(map(str, args.speed_range)))
    if not (0 < args.speed <= 100):
        raise InputError("--speed", "", "a speed in (0, 100] m/s", repr(args.speed))
    for key, value, unit in (("--heave-force", args.heave_force, "N"),
                             ("--pitch-moment", args.pitch_moment, "N m"),
                             ("--current", args.current, "m/s")):
        if not math.isfinite(value):
            raise InputError(key, "", f"a finite number ({unit})", repr(value))
    env = flight_envelope(params, math.radians(args.fin_max_deg),
                          math.radians(args.pitch_max_deg), tuple(args.speed_range),
                          args.speed, loads=(args.heave_force, args.pitch_moment),
                          current=args.current)
    out = Path(args.out)
    with output_folder(out, "envelope", args.overwrite, need_bytes=2**20) as tmp:
        paths = write_envelope(env, tmp)
    print("\n".join(summary(env)))
    if args.plant == "surge":
        print("\n".join(surge_summary(params, args.speed, math.radians(args.fin_max_deg),
                                      math.radians(args.pitch_max_deg),
                                      (args.heave_force, args.pitch_moment), args.current)))
    _print_written(out, [p.name for p in paths])
    return EXIT_OK


def _cmd_scenarios(args) -> int:
    from .scenario.shipped import shipped_scenarios
    print("\n".join(shipped_scenarios()))
    return EXIT_OK


def _print_sixdof(r: dict) -> None:
    """The 6-DOF measurement (k) of ``afsmc bench`` as a table."""
    print(f"6-DOF batch (sixdof_lawnmower, {r['cases']} cases of {r['steps_per_case']} steps, "
          "waves off, best of 2):")
    print(f"  {'controller':<12}{'CPU scen-steps/s (1 core)':>27}"
          f"{'scen-steps/s (' + str(r['cores']) + ' cores)':>24}{'vs PVS per CPU':>16}")
    for name, v in r["controllers"].items():
        ratio = v.get("vs_pvs_per_cpu")
        print(f"  {name:<12}{v['cpu_scenario_steps_per_s']:>27,.0f}"
              f"{v['scenario_steps_per_s']:>24,.0f}"
              f"{'n/a' if ratio is None else f'{ratio:,.0f}x':>16}")
    pvs = r.get("pvs")
    if pvs is None:
        print("  PythonVehicleSimulator: not measured (--pvs PATH to a checkout of it)")
    elif "error" in pvs:
        print(f"  PythonVehicleSimulator: not measured ({pvs['error']})")
    else:
        print(f"  PythonVehicleSimulator's loop: {pvs['steps_per_cpu_s']:,.0f} steps per CPU s "
              f"({pvs['path']})")


def _cmd_bench(args) -> int:
    import json

    from .bench.run import run_all
    from .outputs import json_safe
    if args.scenarios < 1:
        raise InputError("--scenarios", "", "an integer >= 1", str(args.scenarios))
    if args.only == "sixdof":
        from .bench.run import sixdof
        r = sixdof(pvs=args.pvs)
        if args.json:
            print(json.dumps(json_safe(r), allow_nan=False))
        else:
            _print_sixdof(r)
        return EXIT_OK
    r = run_all(args.scenarios, pvs=args.pvs)
    if args.json:
        print(json.dumps(json_safe(r), allow_nan=False))
        return EXIT_OK
    fmt = lambda v: "n/a (scikit-fuzzy not installed)" if v is None else (  # noqa: E731
        f"{v:,.4g}" if isinstance(v, float) else str(v))
    for key, value in r.items():
        if isinstance(value, dict):                 # the tables printed below
            continue
        print(f"{key:<36}{fmt(value)}")
    print("per controller (nonlinear_step_remedies, 60 s, side by side, best of 3):")
    print(f"  {'controller':<12}{'steps/s':>14}{'CPU steps/s':>14}{'CPU/step vs afsmc':>20}")
    for name, v in r["controllers"].items():
        print(f"  {name:<12}{v['steps_per_s']:>14,.0f}{v['cpu_steps_per_s']:>14,.0f}"
              f"{v['cpu_per_step_vs_afsmc']:>20.3f}")
    c = r["campaign"]
    print(f"campaign local path against the raw batch kernel (sea_state, {c['cases']} cases "
          f"of {c['steps_per_case']} steps, side by side, best of 2):")
    print(f"  {'':<30}{'ctrl':>5}{'kernel scen-steps/s':>21}{'campaign':>12}"
          f"{'vs kernel':>11}{'CPU vs kernel':>15}")
    for name, v in c.items():
        if isinstance(v, dict):
            print(f"  {name:<30}{v['controllers']:>5}{v['kernel_scenario_steps_per_s']:>21,.0f}"
                  f"{v['scenario_steps_per_s']:>12,.0f}{v['vs_kernel']:>11.3f}"
                  f"{v['cpu_vs_kernel']:>15.3f}")
    t = r["tune_trial"]
    print(f"one tuning trial (afsmc, {t['cases']} cases of {t['steps_per_case']:,} steps, "
          f"{t['workers']} threads, best of 3): {t['trial_wall_s']:.2f} s wall, "
          f"{t['trial_cpu_s']:.2f} s CPU")
    b = r["batch_steps_per_cpu_s"]
    print(f"batch kernel, scenario-steps per CPU-second of its thread ({b['cases']} cases, one "
          "core, best of 3):")
    for group, title in (("case2", "paper Case 2"), ("sea_state", "sea_state base scenario")):
        print(f"  {title}: " + ", ".join(f"{name} {v:,.0f}" for name, v in b[group].items()))
    g = r["gym_env"]
    if g is None:
        print("gym environment: n/a (gymnasium not installed: pip install '.[gym]')")
    else:
        print(f"gym environment ({g['scenario']}, {g['steps']:,} bare steps, per CPU-second): "
              + ", ".join(f"{mode} {g[mode]['steps_per_s']:,.0f}" for mode in
                          ("fin", "residual") if mode in g))
    _print_sixdof(r["sixdof"])
    return EXIT_OK


def _cmd_params(args) -> int:
    import json

    from .analysis.vehicles import coefficient_rows, library_rows
    from .outputs import json_safe
    from .params import load_vehicle_params
    if args.params_command == "list":
        rows = library_rows()
        w1 = max(len(r[0]) for r in rows)
        w2 = max(len(r[1]) for r in rows)
        for name, vehicle, source in rows:
            print(f"{name:<{w1}}  {vehicle:<{w2}}  {source}")
        return EXIT_OK
    p = load_vehicle_params(args.parameters)
    rows = coefficient_rows(p)
    if args.json:
        print(json.dumps(json_safe({"name": p.name, "source": p.source, "notes": p.notes,
                                    "coefficients": rows}), allow_nan=False))
        return EXIT_OK
    print(f"{p.name}: {p.source}")
    w = max(len(r["key"]) for r in rows)
    for r in rows:
        print(f"  {r['key']:<{w}}  {r['value']!r:>14} {r['unit']:<15} {r['source']}")
    if p.notes:
        import textwrap
        print("notes:")
        print(textwrap.fill(p.notes, 92, initial_indent="  ", subsequent_indent="  "))
    return EXIT_OK


def _add(sub, name: str, help_: str, description: str, func):
    return add_command(sub, name, help_, description, func, EPILOG)


_out_options = add_out_options


def _parameter_sets() -> str:
    """The shipped parameter sets' names, comma-separated (for help texts)."""
    from .params import available_parameter_sets      # lazy: numpy only when the parser is built
    return ", ".join(available_parameter_sets())


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    parser = argparse.ArgumentParser(prog="afsmc", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"afsmc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = _add(sub, "paper", "reproduce the paper: Figures 3-6, Table 3, design.json",
             "Reproduce Chen et al. (2019) from the shipped paper scenarios: Figures 3-6, the "
             "control surface, Table 3 beside the paper's values (table3.csv, table3.json), the "
             "full design (design.json), the design's checks (checks.json), manifest.json, "
             "real_fins.png and report.html, the evidence report of all of it.", _cmd_paper)
    _out_options(p, "results")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html (the evidence report, docs/report.md)")
    d = _add(sub, "design", "print a scenario's design as JSON (M, blocks, C1, K, L, P, poles)",
             "Print the design of a scenario (model matrices, transform M, regular-form blocks, "
             "C1, K, H, L, P, Riccati residual, sliding and open-loop poles) as JSON.",
             _cmd_design)
    d.add_argument("scenario", nargs="?", default="paper_case2_afsmc_uncertain",
                   help="scenario file or shipped scenario name "
                        "(default: paper_case2_afsmc_uncertain)")
    add_gains_option(d)
    r = _add(sub, "simulate", "run a scenario file: timeseries.csv, metrics.json, figure",
             "Run one scenario file (docs/scenarios.md) and write timeseries.csv, metrics.json, "
             "checks.json, manifest.json and response.png. Exit status 1 when the vehicle diverged, lost tracking, broke "
             "the surface or struck the seabed (files still written).",
             _cmd_simulate)
    r.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    add_gains_option(r)
    r.add_argument("--timeseries", choices=TIMESERIES_FORMATS, default=TIMESERIES_FORMATS[0],
                   help="format of the time series: timeseries.csv (default) or "
                        "timeseries.parquet (long runs: about a third of the size, exact)")
    _out_options(r, "run")
    c = _add(sub, "compare", "every controller on one scenario: comparison.csv/.json/.md, "
             "figures",
             "Fly several controllers on the same scenario file with the same noise and wave "
             "realisation (the scenario's seed) and write comparison.csv, comparison.json, "
             "comparison.md (one row per controller: status, IAE, ISE, RMS depth error, "
             "settling time and overshoot per step, fin RMS, peak, rate, total variation, "
             "time at the limit, chattering index, E_z, E_u, E_s; docs/metrics.md), "
             "overlay.png and metrics.png. Gains: the file's [controllers.NAME] table, else "
             "its [controller] if of that type, else the type's preset (docs/controllers.md). "
             "A controller that diverges is a row with its status, not an error.",
             _cmd_compare)
    c.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    c.add_argument("--controllers", default=",".join(DEFAULT_COMPARED),
                   help="comma-separated names from afsmc, smc, bl_smc, stsmc, pid, lqr, lqi, "
                        f"adrc (default: {','.join(DEFAULT_COMPARED)})")
    c.add_argument("--seeds", type=int, default=1, metavar="N",
                   help="fly every controller under N seeds (the scenario's seed and the N - 1 "
                        "after it; under each seed every controller sees the same noise and "
                        "waves): per-seed rows, medians over the seeds with intervals, paired "
                        "comparisons (default 1)")
    c.add_argument("--estimator", metavar="NAMES",
                   help="fly every controller on each of these estimators (comma-separated "
                        "from none|kalman|ekf|complementary, e.g. "
                        "kalman,none: on "
                        "estimates and on the held samples, side by side) in place of the "
                        "scenario's [estimator] type; its settings that a type does not take "
                        "are left out (docs/scenarios.md)")
    c.add_argument("--parameters", metavar="NAME_OR_PATH",
                   help=f"fly another vehicle: a shipped parameter set ({_parameter_sets()}) "
                        "or a parameter TOML file, in place of the scenario's "
                        "plant.parameters (the designs are taken on it)")
    c.add_argument("--speed", type=float, metavar="M_S",
                   help="in place of the scenario's plant.speed, m/s (a vehicle's design "
                        "speed: afsmc params show NAME, docs/vehicles.md)")
    add_gains_option(c)
    _out_options(c, "comparison")
    b = _add(sub, "bench", "measure speed (BENCHMARKS.md)",
             "Measure the compiled single run, the hand-written NumPy loop, a scikit-fuzzy unit "
             "(if installed: pip install '.[bench]') and the batch on 1 and all cores.",
             _cmd_bench)
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--scenarios", type=int, default=10_000,
                   help="batch size of measurement (d) (default 10,000)")
    b.add_argument("--only", choices=["sixdof"], default=None,
                   help="one measurement only: sixdof, the 6-DOF batch (k)")
    b.add_argument("--pvs", metavar="PATH", default=None,
                   help="a PythonVehicleSimulator checkout: measure its loop side by side with "
                        "the 6-DOF batch (it is not a dependency; nothing is downloaded)")
    e = _add(sub, "envelope", "trim fin and pitch against speed and climb rate: the envelope",
             "Trim a parameter set (afsmc.design.trim: the equilibrium of the nonlinear plant) "
             "over a speed range in level flight and over climb rates at one speed, and write "
             "envelope.csv, envelope.json and envelope.png (the feasible region shaded, the "
             "limits drawn). Prints the slowest speed at which depth can be held.",
             _cmd_envelope)
    e.add_argument("parameters", help=f"a shipped parameter set ({_parameter_sets()}) or a "
                                      "parameter TOML file")
    e.add_argument("--fin-max-deg", type=float, default=15.0,
                   help="stern-plane limit, deg (default 15)")
    e.add_argument("--pitch-max-deg", type=float, default=float("inf"),
                   help="pitch limit, deg (default: none)")
    e.add_argument("--speed-range", type=float, nargs=2, default=[0.3, 3.0],
                   metavar=("LO", "HI"), help="speeds of the level sweep, m/s (default 0.3 3)")
    e.add_argument("--speed", type=float, default=1.5,
                   help="speed of the climb-rate sweep, m/s (default 1.5)")
    e.add_argument("--heave-force", type=float, default=0.0,
                   help="constant external heave force, N (down positive; default 0)")
    e.add_argument("--pitch-moment", type=float, default=0.0,
                   help="constant external pitch moment, N m (default 0)")
    e.add_argument("--current", type=float, default=0.0,
                   help="vertical current, m/s (down positive; default 0)")
    e.add_argument("--plant", choices=("nonlinear", "surge"), default="nonlinear",
                   help="surge: also print the propeller command of level flight at --speed "
                        "and, at that fixed command, the steady speed and fin of 0.25 and "
                        "0.5 m/s dives and climbs (the surge plant; default nonlinear)")
    _out_options(e, "envelope")
    from .campaign.commands import add_parser as add_campaign_parser
    add_campaign_parser(sub, EPILOG)
    from .tune.commands import add_parser as add_tune_parser
    add_tune_parser(sub, EPILOG)
    from .report.commands import add_parser as add_report_parser
    add_report_parser(sub, EPILOG)
    from .export.commands import add_parser as add_export_parser
    add_export_parser(sub, EPILOG)
    pa = _add(sub, "params", "vehicle parameter sets: list, show (value, unit, source)",
              "The vehicle library (docs/vehicles.md): list the shipped parameter sets, or show "
              "every coefficient of one (a shipped name or a parameter TOML file) with its "
              "value, unit and source.", _cmd_params)
    ps = pa.add_subparsers(dest="params_command", required=True, metavar="SUBCOMMAND")
    add_command(ps, "list", "the shipped sets: name, vehicle, source (one line each)",
                "List the shipped parameter sets: name, vehicle and source, one line each.",
                _cmd_params, EPILOG)
    sh = add_command(ps, "show", "every coefficient of a set with its value, unit, source",
                     "Print every coefficient of a parameter set (a shipped name or a TOML "
                     "file) with its value (SI units), unit and source, then the set's notes.",
                     _cmd_params, EPILOG)
    sh.add_argument("parameters", metavar="NAME_OR_PATH",
                    help=f"a shipped parameter set ({_parameter_sets()}; afsmc params list) "
                         "or a parameter TOML file")
    sh.add_argument("--json", action="store_true", help="print one JSON object")
    _add(sub, "scenarios", "list the shipped example scenarios",
         "List the example scenarios shipped with the package (use a name wherever a "
         "scenario file is expected).", _cmd_scenarios)
    return parser


def _silence_stdout() -> None:
    """After a closed pipe (``afsmc design | head``), send what is left to /dev/null."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _check_tables(args) -> None:
    """Tables the layer that runs a file does not read are checked here, before anything
    runs: the ``[tuning]`` table of ``afsmc campaign run``'s file (afsmc tune reads it) and
    the ``[requirements]`` table of a scenario or campaign file (afsmc report reads it)."""
    command = getattr(args, "command", None)
    if command in ("simulate", "compare"):
        from .report.requirements import parse_requirements
        from .scenario.load import load_scenario
        spec, _ = load_scenario(args.scenario)
        parse_requirements(spec.requirements, str(args.scenario))
    if command == "campaign" and getattr(args, "campaign_command", None) == "run" or \
            command == "tune":
        from .campaign.spec import load_campaign
        from .report.requirements import parse_requirements
        from .tune.spec import parse_tuning
        spec, _ = load_campaign(args.campaign)
        parse_requirements(spec.requirements, str(args.campaign))
        if spec.tuning is not None and command == "campaign":
            parse_tuning(spec, str(args.campaign))


#: The program's young generation (objects allocated between collections; Python's default
#: is 700). Importing numba, SciPy and matplotlib allocates about a million objects, and with
#: the default the collector walked the whole heap three times on the way.
YOUNG_GENERATION = 20_000


def console_main() -> int:
    """The ``afsmc`` program: :func:`main` on the command line, with the garbage collector
    tuned for a program (not for a library caller's process): a young generation of
    :data:`YOUNG_GENERATION` objects, and, after the command, its objects frozen out of the
    collector (``gc.freeze``) so that the interpreter's exit frees them without collecting the
    whole heap again. Of a warm ``afsmc paper``'s 3.5 s, the collections took about 0.25 s
    and the exit 0.5 s; now 0.08 s and 0.1 s (BENCHMARKS.md, "Speed 2")."""
    import gc
    gc.set_threshold(YOUNG_GENERATION, *gc.get_threshold()[1:])
    try:
        status = main()
    except KeyboardInterrupt:           # a second Ctrl-C while main was handling an error
        print("afsmc: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    # A KeyboardInterrupt that ended a string exec() (dataclasses, namedtuple and pydantic
    # build classes that way) leaves CPython's "unhandled KeyboardInterrupt" flag set even
    # though main caught it, and under ``python -m`` the interpreter then ends with SIGINT
    # instead of this status; every string exec() clears the flag as it starts.
    exec("")  # noqa: S102 - a constant
    gc.freeze()
    return status


def main(argv: list[str] | None = None) -> int:
    """Run the ``afsmc`` command line ``argv`` (default ``sys.argv[1:]``) and return its exit
    status (module docstring). In the ``afsmc`` program, whose Ctrl-C outside a command ends
    it at once (:mod:`afsmc._lazy`), Ctrl-C raises ``KeyboardInterrupt`` while the command
    runs, so that what it started is cleaned up, and ends the program again afterwards.

    Parameters
    ----------
    argv : list of str, optional
        The arguments, without the program's name.

    Returns
    -------
    int
        The exit status: 0, 1, 2, 3 or 130.
    """
    program = exits_on_interrupt()
    interrupted = False
    unraisable_hook = sys.unraisablehook

    def interrupt(signum, frame):
        nonlocal interrupted
        interrupted = True
        raise KeyboardInterrupt

    def unraisable(info):
        # a KeyboardInterrupt raised in a weakref callback or __del__ is printed with its
        # traceback and dropped; the command then ends as interrupted (below)
        if not (interrupted and issubclass(info.exc_type, KeyboardInterrupt)):
            unraisable_hook(info)

    try:
        if program:
            signal.signal(signal.SIGINT, interrupt)
            sys.unraisablehook = unraisable
        from .outputs import set_command_line
        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser().parse_args(argv)
        set_command_line(argv)
        _check_tables(args)
        status = args.func(args)
        sys.stdout.flush()              # a closed pipe shows here, not at interpreter exit
        if interrupted:                 # Ctrl-C, dropped where it was raised (see above)
            print(INTERRUPTED_MESSAGE, file=sys.stderr)
            return EXIT_INTERRUPTED
        return status
    except (InputError, DesignError) as exc:
        print(f"afsmc: error: {exc}", file=sys.stderr)
        return EXIT_USER
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK
    except KeyboardInterrupt:
        print(INTERRUPTED_MESSAGE, file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        from .sim.simulate import memory_limit_note
        print(f"afsmc: error: out of memory{memory_limit_note()} (shorten the run, or log "
              "fewer samples with log_every in the scenario file)", file=sys.stderr)
        return EXIT_USER
    except OSError as exc:
        where = f" {exc.filename}:" if exc.filename else ""
        print(f"afsmc: error:{where} {exc.strerror or exc} (nothing was written)",
              file=sys.stderr)
        return EXIT_USER
    except Exception as exc:                       # noqa: BLE001 - the last line of defence
        if interrupted:                 # Ctrl-C, which an import turned into another error
            print(INTERRUPTED_MESSAGE, file=sys.stderr)
            return EXIT_INTERRUPTED
        if os.environ.get("AFSMC_TRACEBACK"):
            raise
        print(f"afsmc: internal error: {type(exc).__name__}: {exc}\n"
              "This is a bug in afsmc, or an input it does not check yet: please report it "
              "with the command line. AFSMC_TRACEBACK=1 shows the traceback.", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        if program:
            exit_on_interrupt()
            sys.unraisablehook = unraisable_hook


if __name__ == "__main__":
    sys.exit(console_main())
