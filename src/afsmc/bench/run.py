"""The measurements of ``afsmc bench`` (see BENCHMARKS.md)."""
from __future__ import annotations

import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..analysis.paper_setup import paper_scenario
from ..models import Uncertainty, paper_uncertainty
from ..sim import simulate
from ..sim.simulate import MIN_LOCKSTEP
from .reference_loop import run_reference

T_END, DT = 50.0, 1e-3
STEPS = int(round(T_END / DT))


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def single(repeats: int = 5) -> tuple[float, np.ndarray]:
    """(a) AFSMC Case 2, one scenario, after warm-up: steps/s, and its z."""
    sc = paper_scenario()
    model, ctrl, x0 = sc.design_model(), sc.controller(), np.array(sc.spec.plant.initial.vector())
    unc = paper_uncertainty()
    run = lambda log: simulate(model, ctrl, x0, 0.0, unc, t_end=T_END, dt=DT, log=log)  # noqa: E731
    run(False)
    seconds = _best(lambda: run(False), repeats)
    return STEPS / seconds, run(True).series(0)["z"]


def reference() -> tuple[float, np.ndarray]:
    """(b) the same loop by hand in NumPy/Python: steps/s and its z."""
    sc = paper_scenario()
    t0 = time.perf_counter()
    _, z = run_reference(sc.design_model(), sc.controller(), paper_uncertainty(),
                         sc.spec.plant.initial.vector(), T_END, DT)
    return STEPS / (time.perf_counter() - t0), z


def skfuzzy(inferences: int = 200) -> float | None:
    """(c) the main unit through scikit-fuzzy, one inference per closed-loop step."""
    try:
        from .skfuzzy_unit import build_simulation
    except ImportError:
        return None
    try:
        sim = build_simulation(paper_scenario().controller().main)
    except ImportError:
        return None
    rng = np.random.default_rng(0)
    xs = rng.uniform(-2, 2, (inferences, 2))
    t0 = time.perf_counter()
    for a, b in xs:
        sim.input["x1"], sim.input["x2"] = a, b
        sim.compute()
    return inferences / (time.perf_counter() - t0)


def batch_inputs(n: int, seed: int = 0):
    """n scenarios: the paper's Delta A and N n(t) each scaled by U(0.5, 1.5), initial state
    perturbed by N(0, [0.02, 0.02, 0.05, 0.5])."""
    rng = np.random.default_rng(seed)
    p = paper_uncertainty()
    uncs = [Uncertainty(dA_const=p.dA_const * f, dA_sin=p.dA_sin, omega_a=p.omega_a, N=p.N,
                        n_const=p.n_const * g) for f, g in rng.uniform(0.5, 1.5, (n, 2))]
    x0 = np.array(paper_scenario().spec.plant.initial.vector()) + rng.normal(
        0, [0.02, 0.02, 0.05, 0.5], (n, 4))
    return x0, uncs


def batch(n: int, workers: int) -> tuple[float, int]:
    """(d) n scenarios, metrics only: scenario-steps/s and how many ended OK."""
    sc = paper_scenario()
    model, ctrl = sc.design_model(), sc.controller()
    x0, uncs = batch_inputs(n)
    warm = min(n, MIN_LOCKSTEP)            # compiles (or loads) the kernel the batch will use
    simulate(model, ctrl, x0[:warm], 0.0, uncs[:warm], t_end=0.01, dt=DT, log=False,
             workers=workers)
    t0 = time.perf_counter()
    res = simulate(model, ctrl, x0, 0.0, uncs, t_end=T_END, dt=DT, log=False, workers=workers,
                   window=(15.0, None))
    seconds = time.perf_counter() - t0
    return n * STEPS / seconds, int(res.ok.sum())


def per_controller(rounds: int = 3) -> dict[str, dict[str, float]]:
    """(e) Every controller type on nonlinear_step_remedies (nonlinear plant, real fins, 60 s,
    metrics only), measured side by side: ``rounds`` round-robin passes over all controllers,
    the best of each. Steps/s of wall time and of process CPU time, and the CPU time per step
    relative to the AFSMC's (< 1: cheaper)."""
    from ..scenario import Scenario
    from ..scenario.controller_specs import CONTROLLER_TYPES
    sc = Scenario.load("nonlinear_step_remedies")
    short = Scenario(sc.spec.model_copy(update={"duration": 0.01, "window": None}), sc.folder,
                     sc.source)
    steps = int(round(sc.spec.duration / sc.spec.dt))
    ctrls = {name: sc.controller_named(name)[0] for name in CONTROLLER_TYPES}
    for c in ctrls.values():
        short.run(log=False, controller=c)                  # compile outside the timing
    best = {name: (math.inf, math.inf) for name in ctrls}
    for _ in range(rounds):
        for name, c in ctrls.items():
            w0, c0 = time.perf_counter(), time.process_time()
            sc.run(log=False, controller=c)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    ref_cpu = best["afsmc"][1]
    return {name: {"steps_per_s": steps / wall, "cpu_steps_per_s": steps / cpu,
                   "cpu_per_step_vs_afsmc": cpu / ref_cpu}
            for name, (wall, cpu) in best.items()}


#: (g) the tuning trial of the speed target: 256 cases of nonlinear_step_remedies (nonlinear
#: REMUS, real fins, 60 s at dt = 1 ms) with +-20 % on M_uw and an unknown net buoyancy.
TUNE_BENCH = {"schema_version": 1, "name": "bench_tune", "scenario": "nonlinear_step_remedies",
              "controllers": ["afsmc"], "seed": 5, "design": "sobol",
              "factors": {"uncertainty.coefficient_pct.M_uw":
                          {"distribution": "uniform", "low": -20.0, "high": 20.0},
                          "disturbance.heave_force":
                          {"distribution": "normal", "mean": 0.0, "std": 2.0}}}


def tune_trial(cases: int = 256, repeats: int = 3) -> dict:
    """(g) One tuning trial (design, kernel calls on every core, table, score) of the AFSMC's
    given gains on ``cases`` cases, after a warm-up trial: best wall and CPU seconds."""
    from pathlib import Path

    from ..campaign.plan import make_plan
    from ..campaign.spec import parse_campaign
    from ..tune.ensemble import evaluate, prepare_ensemble
    from ..tune.objective import score
    from ..tune.spec import parse_tuning
    from ..scenario import Scenario
    spec = parse_campaign({**TUNE_BENCH, "cases": cases}, "<bench>")
    plan = make_plan(spec, Path("."), "<bench>")
    tuning = parse_tuning(spec, "<bench>")
    ens = prepare_ensemble(plan, range(cases), "bench")
    base = Scenario.from_dict(plan.base_raw, Path(plan.base_source).parent, plan.base_source)
    table, _ = base.controller_table("afsmc")
    workers = os.cpu_count() or 1
    walls, cpus = [], []
    for _ in range(repeats + 1):
        t0, c0 = time.perf_counter(), time.process_time()
        result = evaluate(ens, "afsmc", table, workers)
        score(result, tuning, ens.durations)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    steps = int(round(base.spec.duration / base.spec.dt))
    return {"cases": cases, "steps_per_case": steps, "trial_wall_s": min(walls[1:]),
            "trial_cpu_s": min(cpus[1:]), "workers": workers}


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _paper_process(cache: Path, out: Path) -> tuple[float, float]:
    """``afsmc paper --no-report`` in a fresh Python process on the cache folder ``cache``:
    (wall seconds, CPU seconds of the process)."""
    env = {**os.environ, "AFSMC_CACHE_DIR": str(cache)}
    w0, c0 = time.perf_counter(), _child_cpu()
    done = subprocess.run([sys.executable, "-m", "afsmc", "paper", "--no-report", "--out",
                           str(out)], env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - w0, _child_cpu() - c0
    if done.returncode != 0:
        raise RuntimeError(f"afsmc paper failed in the benchmark: {done.stderr[-500:]}")
    return wall, cpu


def first_run(warm_repeats: int = 3) -> dict:
    """(h) What a user waits for: ``afsmc paper`` (no report) in a fresh process on an empty
    cache folder (every kernel compiled), then again on the cache it left (best of
    ``warm_repeats``): wall and CPU seconds of each."""
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        first_wall, first_cpu = _paper_process(cache, Path(tmp) / "first")
        warm = [_paper_process(cache, Path(tmp) / f"warm{k}") for k in range(warm_repeats)]
    return {"first_run_cpu_s": first_cpu, "first_run_wall_s": first_wall,
            "warm_paper_s": min(w for w, _ in warm), "warm_paper_cpu_s": min(c for _, c in warm)}


def batch_cpu(cases: int = 200, rounds: int = 3) -> dict:
    """(i) The batch kernel's cost per scenario-step in thread CPU time (a machine busy with
    other work does not read as a slow kernel), on one core, best of ``rounds``: the paper's
    uncertain model (50 s at 1 ms) under the AFSMC (Case 2) and the SMC, and every controller
    of the shipped sea_state campaign on its base scenario (nonlinear REMUS in waves, noisy
    sampled sensors, +-15 deg fins; 60 s at 10 ms), ``cases`` cases each."""
    from ..campaign.chunk import case_inputs, design_for, simulate_group
    out: dict = {"cases": cases, "case2": {}, "sea_state": {}}
    x0, uncs = batch_inputs(cases)
    for name in ("afsmc", "smc"):                       # Case 2, and Case 1's uncertain SMC
        sc = paper_scenario(name, "uncertain")
        model, ctrl = sc.design_model(), sc.controller()
        warm = min(cases, MIN_LOCKSTEP)
        simulate(model, ctrl, x0[:warm], 0.0, uncs[:warm], t_end=0.01, dt=DT, log=False,
                 workers=1)
        cpu = min(simulate(model, ctrl, x0, 0.0, uncs, t_end=T_END, dt=DT, log=False,
                           workers=1).kernel_cpu_s for _ in range(rounds))
        out["case2"][name] = cases * STEPS / cpu
    plan = _campaign_plan(cases, sensor_factor=False)
    scenarios = [plan.case_scenario(i) for i in range(cases)]
    inputs = [case_inputs(s) for s in scenarios]
    steps = scenarios[0].n_steps
    for name in plan.spec.controllers:
        ctrl = design_for(scenarios[0], name, plan.fingerprint())
        simulate_group(scenarios[0], inputs[:1], ctrl, workers=1)
        cpu = min(simulate_group(scenarios[0], inputs, ctrl, workers=1).kernel_cpu_s
                  for _ in range(rounds))
        out["sea_state"][name] = cases * steps / cpu
    return out


def gym_env(steps: int = 200_000) -> dict | None:
    """Steps per CPU-second of the Gymnasium environment, each action mode
    (:func:`afsmc.gym.speed.measure_env_speed`); None when gymnasium is not installed."""
    try:
        from ..gym.speed import measure_env_speed
    except ImportError:
        return None
    return measure_env_speed(steps=steps)


#: (k) the 6-DOF batch: sixdof_lawnmower's first SIXDOF_T_END s (three-leg survey at 5 m, RK4
#: at 5 ms, laws at 0.02 s), its initial depth spread by N(0, 0.2 m).
SIXDOF_T_END = 30.0


def pvs_steps_per_cpu_s(path: str | Path, steps: int = 3000) -> dict:
    """PythonVehicleSimulator's own main loop (``lib.simulate``: its REMUS 100 with its depth
    and heading autopilot, forward Euler at its 0.02 s) from a checkout at ``path`` (its
    ``src`` folder, or the checkout holding it): steps per second of process CPU time. The
    package is not a dependency; nothing is downloaded.

    Parameters
    ----------
    path : str or Path
        A PythonVehicleSimulator checkout (or its ``src`` folder).
    steps : int
        Steps of the timed run.

    Returns
    -------
    dict
        ``steps_per_cpu_s``, ``steps``, ``sample_time_s``, ``path``; or ``error`` (str) when
        the package cannot be imported from ``path``.
    """
    import contextlib
    import importlib
    import io
    root = Path(path)
    src = root / "src" if (root / "src" / "python_vehicle_simulator").is_dir() else root
    if not (src / "python_vehicle_simulator").is_dir():
        return {"error": f"no python_vehicle_simulator package under {root}", "path": str(root)}
    sys.path.insert(0, str(src))
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            vehicles = importlib.import_module("python_vehicle_simulator.vehicles")
            lib = importlib.import_module("python_vehicle_simulator.lib")
            vehicle = vehicles.remus100("depthHeadingAutopilot", 30, 50, 1525, 0.5, 170)
            lib.simulate(10, 0.02, vehicle)                         # warm
            c0 = time.process_time()
            lib.simulate(steps, 0.02, vehicle)
            cpu = time.process_time() - c0
    except Exception as exc:                                        # noqa: BLE001
        return {"error": f"{type(exc).__name__}: {exc}", "path": str(root)}
    finally:
        sys.path.remove(str(src))
    return {"steps_per_cpu_s": steps / cpu, "steps": steps, "sample_time_s": 0.02,
            "path": str(root)}


def sixdof(cases: int = 256, rounds: int = 2, pvs: str | Path | None = None) -> dict:
    """(k) The 6-DOF plant through the batch kernel, waves off: ``cases`` scenarios of
    sixdof_lawnmower (SIXDOF_T_END s) under the AFSMC and under the PID (Fossen's autopilot),
    scenario-steps per second of thread CPU on one core and of wall time on all cores, best
    of ``rounds``; side by side with PythonVehicleSimulator's loop when ``pvs`` names a
    checkout of it (:func:`pvs_steps_per_cpu_s`), and the ratio per CPU second.

    Parameters
    ----------
    cases : int
        Scenarios per batch.
    rounds : int
        Repeats (the best is kept).
    pvs : str or Path, optional
        A PythonVehicleSimulator checkout; None: not measured.

    Returns
    -------
    dict
        Per controller ``cpu_scenario_steps_per_s`` (1 core), ``scenario_steps_per_s`` (all
        cores, wall); ``pvs`` (:func:`pvs_steps_per_cpu_s`, or None) and, when measured,
        ``vs_pvs_per_cpu`` per controller.
    """
    from ..scenario import Scenario
    sc = Scenario.load("sixdof_lawnmower")
    opts = sc.run_options()
    short = {**opts, "options": opts["options"].replace(t_end=SIXDOF_T_END, log=False)}
    steps = int(round(SIXDOF_T_END / sc.spec.dt))
    rng = np.random.default_rng(0)
    x0 = np.tile(np.r_[sc.initial_state(), 0.0], (cases, 1))
    x0[:, 3] += rng.normal(0.0, 0.2, cases)
    cores = os.cpu_count() or 1
    out: dict = {"cases": cases, "steps_per_case": steps, "cores": cores, "controllers": {}}
    pvs_result = pvs_steps_per_cpu_s(pvs) if pvs is not None else None
    for name in ("afsmc", "pid"):
        ctrl = sc.controller_named(name)[0]
        simulate(sc.plant(), ctrl, x0[:2], 0.0, **{**short, "options":
                                                    short["options"].replace(t_end=0.1)})
        cpu, wall = math.inf, math.inf
        for _ in range(rounds):
            cpu = min(cpu, simulate(sc.plant(), ctrl, x0, 0.0, workers=1,
                                    **short).kernel_cpu_s)
            w0 = time.perf_counter()
            simulate(sc.plant(), ctrl, x0, 0.0, workers=cores, **short)
            wall = min(wall, time.perf_counter() - w0)
        got = {"cpu_scenario_steps_per_s": cases * steps / cpu,
               "scenario_steps_per_s": cases * steps / wall}
        if pvs_result and "steps_per_cpu_s" in pvs_result:
            got["vs_pvs_per_cpu"] = got["cpu_scenario_steps_per_s"] / \
                pvs_result["steps_per_cpu_s"]
        out["controllers"][name] = got
    out["pvs"] = pvs_result
    return out


def run_all(scenarios: int = 10_000, progress: bool = True,
            pvs: str | Path | None = None) -> dict:
    """Every measurement of ``afsmc bench``, one stage after the other (minutes in all),
    with a progress bar on stderr naming the stage that runs (``progress``); ``pvs``: a
    PythonVehicleSimulator checkout to measure side by side with the 6-DOF batch."""
    from tqdm import tqdm
    cores = os.cpu_count() or 1
    stages = (("single", "(a) one compiled run", single),
              ("reference", "(b) the NumPy reference loop", reference),
              ("skfuzzy", "(c) scikit-fuzzy", skfuzzy),
              ("batch_1", f"(d) a batch of {scenarios:,} on 1 core", lambda: batch(scenarios, 1)),
              ("batch_n", f"(d) a batch of {scenarios:,} on {cores} cores",
               lambda: batch(scenarios, cores)),
              ("controllers", "(e) every controller", per_controller),
              ("campaign", "(f) the campaign path", campaign),
              ("tune_trial", "(g) one tuning trial", tune_trial),
              ("batch_cpu", "(i) batch CPU per step", batch_cpu),
              ("gym_env", "(j) the gym environment", gym_env),
              ("sixdof", "(k) the 6-DOF batch", lambda: sixdof(pvs=pvs)),
              ("first_run", "(h) afsmc paper on an empty cache, then warm", first_run))
    got = {}
    with tqdm(total=len(stages), unit="stage", file=sys.stderr, disable=not progress,
              dynamic_ncols=True, bar_format="{desc} [{n_fmt}/{total_fmt} stages, "
              "{elapsed}]") as bar:
        for key, what, measure in stages:
            bar.set_description_str(f"afsmc bench: {what}")
            got[key] = measure()
            bar.update()
    (a, z_a), (b, z_b), c = got["single"], got["reference"], got["skfuzzy"]
    (d1, _), (dn, okn) = got["batch_1"], got["batch_n"]
    return {
        "single_steps_per_s": a,
        "reference_steps_per_s": b,
        "max_abs_diff": float(np.abs(z_a - z_b).max()),
        "skfuzzy_steps_per_s": c,
        "batch_scenario_steps_per_s": dn,
        "batch_scenario_steps_per_s_1_core": d1,
        "batch_scenarios": scenarios,
        "batch_scenarios_ok": okn,
        "speedup_vs_reference": a / b,
        "speedup_vs_skfuzzy": (a / c) if c else None,
        "cores": cores,
        "controllers": got["controllers"],
        "campaign": got["campaign"],
        "tune_trial": got["tune_trial"],
        "batch_steps_per_cpu_s": got["batch_cpu"],
        "gym_env": got["gym_env"],
        "sixdof": got["sixdof"],
        **got["first_run"],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}",
    }


def _campaign_plan(cases: int, controllers=None, sensor_factor: bool = True,
                   feasibility: bool = True):
    """The shipped sea_state campaign with ``cases`` cases in chunks of 50 (its controllers
    unless given), without its sensor-noise factor unless ``sensor_factor`` (with it, every
    case is a kernel call of its own: its sensors differ)."""
    from ..campaign import make_plan
    from ..campaign.spec import load_campaign
    spec, folder = load_campaign("sea_state")
    factors = {k: f for k, f in spec.factors.items() if sensor_factor or
               not k.startswith("sensors.")}
    spec = spec.model_copy(update={"controllers": list(controllers or spec.controllers),
                                   "cases": cases, "chunk_size": 50, "factors": factors,
                                   "feasibility": feasibility})
    return make_plan(spec, folder, "sea_state (bench)")


#: The campaign variants of (f): (controllers or None for all of sea_state's, sensor factor,
#: feasibility trims).
CAMPAIGN_VARIANTS = {
    "sea_state": (None, True, True),
    "sea_state_no_sensor_factor": (None, False, True),
    "afsmc_alone": (["afsmc"], False, True),
    "afsmc_alone_no_feasibility": (["afsmc"], False, False),
}


def campaign(cases: int = 100, rounds: int = 2) -> dict:
    """(f) The campaign's local path against the raw batch kernel on the same cases, side by
    side (``rounds`` alternating passes, best of each), in scenario-steps/s of wall and CPU
    time. The kernel: one ``simulate`` of all cases per controller on all cores, inputs built
    beforehand. A campaign: every chunk (case scenarios, feasibility trims, designs, kernel
    calls, Parquet files) into a temporary folder, no summary; variants CAMPAIGN_VARIANTS,
    each against the kernel time of its own controllers."""
    import tempfile

    from ..campaign import run_campaign
    from ..campaign.chunk import case_inputs, design_for, simulate_group
    base = _campaign_plan(cases, sensor_factor=False)
    scenarios = [base.case_scenario(i) for i in range(cases)]
    inputs = [case_inputs(s) for s in scenarios]
    names = list(base.spec.controllers)
    ctrls = {n: design_for(scenarios[0], n, base.fingerprint()) for n in names}
    steps_per_case = scenarios[0].n_steps
    plans = {k: _campaign_plan(cases, c, s, f) for k, (c, s, f) in CAMPAIGN_VARIANTS.items()}
    kernel = {n: (math.inf, math.inf) for n in names}
    best = {k: (math.inf, math.inf) for k in plans}
    with tempfile.TemporaryDirectory() as tmp:
        run_campaign(_campaign_plan(2), f"{tmp}/warm", progress=False, summary=False)
        for r in range(rounds):
            for n, c in ctrls.items():
                w0, c0 = time.perf_counter(), time.process_time()
                simulate_group(scenarios[0], inputs, c)
                kernel[n] = (min(kernel[n][0], time.perf_counter() - w0),
                             min(kernel[n][1], time.process_time() - c0))
            for k, plan in plans.items():
                w0, c0 = time.perf_counter(), time.process_time()
                run_campaign(plan, f"{tmp}/{k}-{r}", progress=False, summary=False)
                best[k] = (min(best[k][0], time.perf_counter() - w0),
                           min(best[k][1], time.process_time() - c0))
    out: dict = {"cases": cases, "steps_per_case": steps_per_case, "controllers": names}
    for k, (wall, cpu) in best.items():
        used = CAMPAIGN_VARIANTS[k][0] or names
        k_wall = sum(kernel[n][0] for n in used)
        k_cpu = sum(kernel[n][1] for n in used)
        steps = cases * steps_per_case * len(used)
        out[k] = {"controllers": len(used), "kernel_scenario_steps_per_s": steps / k_wall,
                  "scenario_steps_per_s": steps / wall, "vs_kernel": k_wall / wall,
                  "cpu_vs_kernel": k_cpu / cpu}
    return out
