"""The sampler: one chunk of cases x controllers through the compiled batch kernel -> a table.

A chunk's cases are grouped by what one kernel call must share (plant kind and speed, fins,
mission, duration, step, window, limits, the controller, the estimator with its noise model,
and whether the run flies the navigation layer at all); what differs per case inside a
group (coefficients, disturbance and waves, sensors, faults, initial state, the paper's
uncertainty, the seed) rides in the batch. Each scenario of a batch is computed on its own from its
own inputs, so a case's numbers do not depend on its group, chunk, thread or process: the
same function serves the local executor and Dask workers.

Controllers are designed once per distinct design input (the design reads the nominal
parameter set, the speed, the design point and its trim loads, the fin limit and the
controller table, never the coefficient changes, sensors, mission or initial state), and the
design is reused for every case that shares it.
"""
from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import NamedTuple, Sequence

import numpy as np
import pyarrow as pa

from ..sim import RunStatus, simulate
from ..sim.online_metrics import boundary_metrics, pitch_rms
from .columns import METRIC_NAMES, NAV_METRIC_NAMES, ONLINE_NAMES
from .plan import CampaignPlan

#: Short status codes stored in the ``status`` column.
STATUS_CODES = {RunStatus.OK: "ok", RunStatus.DIVERGED_NONFINITE: "diverged_nonfinite",
                RunStatus.DIVERGED_BOUND: "diverged_bound",
                RunStatus.DIVERGED_PITCH: "diverged_pitch",
                RunStatus.TRACKING_LOST: "tracking_lost",
                RunStatus.BROKE_SURFACE: "broke_surface", RunStatus.STRUCK_SEABED: "struck_seabed",
                RunStatus.ESTIMATOR_DIVERGED: "estimator_diverged"}
#: Scenario keys that change only the plant batch (per scenario), not the kernel call.
_PER_SCENARIO = {"uncertainty", "disturbance", "sensors", "faults", "seed", "name",
                 "description"}
#: Scenario keys the controller design never reads.
_NOT_DESIGN = _PER_SCENARIO | {"mission", "tracking", "window", "duration", "estimator",
                               "log_every", "log_dtype", "log_columns", "dt", "max_pitch_deg"}


class Interrupted(Exception):
    """The chunk was stopped before it finished (its results are discarded)."""


def _key(dump: dict, drop: set, trim: bool) -> str:
    d = {k: v for k, v in dump.items() if k not in drop or (trim and k in (
        "disturbance", "max_pitch_deg"))}
    plant = dict(d.get("plant", {}))
    plant.pop("initial", None)
    d["plant"] = plant
    return repr(d)


def group_key(scenario) -> str:
    """Cases with equal keys can share one kernel call (module docstring): the estimator's
    settings as built (its noise model follows each case's sensors) and whether the case
    flies the navigation layer are part of the key, so that a case flies the kernel it
    flies alone."""
    return _key(scenario.spec.model_dump(), _PER_SCENARIO,
                scenario.spec.plant.design_point == "trim") + repr(
        (scenario.navigation(), scenario.estimator_settings()))


def design_key(scenario, controller: str) -> str:
    """Cases with equal keys get the same ``controller`` design."""
    return controller + _key(scenario.spec.model_dump(), _NOT_DESIGN,
                             scenario.spec.plant.design_point == "trim")


_DESIGNS: dict = {}
_DESIGNS_LOCK = threading.Lock()
_DESIGNS_MAX = 256


def design_for(scenario, controller: str, fingerprint: str):
    """The controller for ``scenario``, built once per design input (in this process)."""
    key = (fingerprint, design_key(scenario, controller))
    with _DESIGNS_LOCK:
        if key in _DESIGNS:
            return _DESIGNS[key]
    built = scenario.controller_named(controller)[0]
    with _DESIGNS_LOCK:
        if len(_DESIGNS) >= _DESIGNS_MAX:
            _DESIGNS.clear()
        _DESIGNS[key] = built
    return built


def schema(plan: CampaignPlan) -> pa.Schema:
    """The columns of a chunk table: case, controller, seed, vehicle (the name of the case's
    parameter set), estimator (its ``estimator.type``), factors (a choice of strings as
    strings), status, failed, t_diverged, feasible, warnings, the metrics and the navigation
    metrics (null for a case without navigation)."""
    fields = [pa.field("case", pa.int64()), pa.field("controller", pa.string()),
              pa.field("seed", pa.int64()), pa.field("vehicle", pa.string()),
              pa.field("estimator", pa.string())]
    text = set(plan.spec.text_factors)
    fields += [pa.field(name, pa.string() if name in text else pa.float64())
               for name in plan.spec.factor_names]
    fields += [pa.field("status", pa.string()), pa.field("failed", pa.bool_()),
               pa.field("t_diverged", pa.float64()), pa.field("feasible", pa.bool_()),
               pa.field("warnings", pa.string())]
    fields += [pa.field(m, pa.float64()) for m in METRIC_NAMES + NAV_METRIC_NAMES]
    return pa.schema(fields)


def is_depth_step(scenario) -> bool:
    """A constant-depth mission away from the initial depth: one step, whose settling time and
    overshoot the kernel's online metrics give (other missions, or no step: not applicable)."""
    m = scenario.spec.mission
    return m.type == "constant" and m.depth != scenario.spec.plant.initial.z


def _metrics(res, k: int, step_mission: bool, fin_limited: bool, duration: float) -> dict:
    """The metric columns of scenario k of a batch result (None: not applicable; every
    metric is None for a run cut short by divergence)."""
    if not res.flew_to_end[k]:
        return {m: None for m in METRIC_NAMES + NAV_METRIC_NAMES}
    m = res.scenario_metrics(k)
    settled = step_mission and math.isfinite(m["settling_time"])
    out = {"IAE": m["IAE"], "ISE": m["ISE"], "rms_depth_error": math.sqrt(m["E_z"]),
           "steady_state_error": m["steady_state_error"],
           "settling_time": m["settling_time"] if settled else None,
           "overshoot_pct": m["overshoot_pct"] if step_mission else None,
           **{name: m[online] for name, online in ONLINE_NAMES.items()},
           "fin_limit_pct": m["limit_pct"] if fin_limited else None,
           "E_z": m["E_z"], "E_u": m["E_u"],
           "E_s": m["E_s"] if res.sliding_variable else None,
           "ISE_w": m["ISE_w"], "ISE_q": m["ISE_q"], "ISE_theta": m["ISE_theta"],
           "ISU": m["ISU"], **boundary_metrics(m, None, res.surface_z), "peak_depth_error": m["peak_depth_error"],
           "pitch_rms": pitch_rms(m, duration)}
    nav = {name: m[name] if math.isfinite(m.get(name, math.nan)) else None
           for name in NAV_METRIC_NAMES}                # null: no navigation, not settled
    return {**{name: out[name] for name in METRIC_NAMES}, **nav}    # the columns' order


def _slices(n: int, parts: int) -> list[tuple[int, int]]:
    edges = np.linspace(0, n, max(1, min(n, parts)) + 1).astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


class CaseInputs(NamedTuple):
    """What one case brings to a kernel call (built once, flown under every controller)."""

    x0: np.ndarray
    uncertainty: object
    disturbance: object
    sensors: object
    params: object
    seed: int
    faults: tuple = ()


def case_inputs(scenario) -> CaseInputs:
    """A case's kernel inputs (its vertical-plane parameter set only for the plants that fly
    one: the 6-DOF plant flies its own set)."""
    params = None if scenario.spec.plant.model == "6dof" else scenario.vehicle()
    return CaseInputs(scenario.initial_state(), scenario.uncertainty(), scenario.disturbance(),
                      scenario.sensors(), params, scenario.spec.seed, scenario.faults())


def simulate_group(head, inputs: Sequence[CaseInputs], controller, workers: int | None = None,
                   stop: np.ndarray | None = None):
    """One kernel call for cases that share ``head``'s :func:`group_key`: metrics only, each
    with its own parameters, disturbance, uncertainty, sensors, faults, initial state and
    seed, all on ``head``'s estimator (the group's: its key holds the estimator)."""
    nav = head.navigation_options(controller)
    faults = [c.faults for c in inputs]
    if nav or any(faults):
        nav["faults"] = faults if any(faults) else None
    return simulate(head.plant(), controller, np.array([c.x0 for c in inputs]), 0.0,
                    [c.uncertainty for c in inputs],
                    disturbance=[c.disturbance for c in inputs],
                    sensors=[c.sensors for c in inputs],
                    params=None if inputs[0].params is None else [c.params for c in inputs],
                    seeds=[c.seed for c in inputs], log=False, workers=workers, stop=stop,
                    **head.run_options(), **nav)


@dataclass(frozen=True)
class PreparedChunk:
    """Cases ready to fly (``label`` names them: "chunk 3", "the tuning ensemble"): their
    scenarios and kernel inputs, feasibility, the members of each kernel group (``groups``)
    and the kernel calls to make (``work``: (members, controller name, controller))."""

    label: str
    cases: list
    scenarios: list
    inputs: list
    feasible: list
    notes: list
    work: list
    groups: list


def prepare_cases(plan: CampaignPlan, cases: Sequence[int], label,
                  stop: np.ndarray | None = None, controllers: dict | None = None
                  ) -> PreparedChunk:
    """Everything of the cases ``cases`` before their kernel calls: the case scenarios,
    their feasibility trims (``plan.spec.feasibility``), the groups and their designs (of
    ``plan.spec.controllers``, or no designs when ``controllers`` is ``{}``: pair them
    later with :func:`with_controllers`). Raises :class:`Interrupted` soon after ``stop[0]``
    is raised; ``label`` names the cases in that message ("chunk 3")."""
    fingerprint = plan.fingerprint()
    cases = list(cases)
    scenarios = [plan.case_scenario(i) for i in cases]
    feasible, notes = [], []
    for sc in scenarios:
        if stop is not None and stop[0] != 0:
            raise Interrupted(f"{label} was stopped while being prepared")
        if plan.spec.feasibility and sc.spec.plant.model in ("nonlinear", "surge"):
            lines = sc.feasibility_warnings()
            feasible.append(not lines)
            notes.append("; ".join(lines))
        else:
            feasible.append(None)
            notes.append("")
    groups: dict[str, list[int]] = {}
    for k, sc in enumerate(scenarios):
        groups.setdefault(group_key(sc), []).append(k)
    names = plan.spec.controllers if controllers is None else list(controllers)
    work = [(members, name, design_for(scenarios[members[0]], name, fingerprint))
            for members in groups.values() for name in names]
    inputs = [case_inputs(sc) for sc in scenarios]
    return PreparedChunk(label, cases, scenarios, inputs, feasible, notes, work,
                         list(groups.values()))


def prepare_chunk(plan: CampaignPlan, chunk: int,
                  stop: np.ndarray | None = None) -> PreparedChunk:
    """:func:`prepare_cases` for the cases of chunk ``chunk``."""
    return prepare_cases(plan, plan.chunk_cases(chunk), f"chunk {chunk}", stop)


def with_controllers(prepared: PreparedChunk, build) -> PreparedChunk:
    """``prepared`` with its kernel calls re-paired: ``build(k)`` gives the {name:
    controller} to fly for the group whose first case is ``prepared.cases[k]``."""
    work = []
    for members in prepared.groups:
        for name, ctrl in build(members[0]).items():
            work.append((members, name, ctrl))
    return replace(prepared, work=work)


def fly_chunk(plan: CampaignPlan, prepared: PreparedChunk, workers: int = 1,
              stop: np.ndarray | None = None) -> pa.Table:
    """The kernel calls of a prepared chunk on ``workers`` threads (each group split into
    ``workers`` slices), then its table. Raises :class:`Interrupted` if ``stop[0]`` was
    raised meanwhile."""
    stop = np.zeros(1, dtype=np.int64) if stop is None else stop
    scenarios = prepared.scenarios
    work = [(members[lo:hi], name, ctrl) for members, name, ctrl in prepared.work
            for lo, hi in _slices(len(members), workers)]

    def fly(item):
        members, name, ctrl = item
        if stop[0] != 0:
            return item, None
        return item, simulate_group(scenarios[members[0]],
                                    [prepared.inputs[k] for k in members], ctrl, 1, stop)

    pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 and len(work) > 1 else None
    try:
        done = list(pool.map(fly, work)) if pool else [fly(item) for item in work]
    except BaseException:
        stop[0] = 1               # Ctrl-C: the other threads' runs end within milliseconds
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    results: dict[tuple[int, str], tuple] = {}
    for (members, name, _), res in done:
        if res is None or any(s is RunStatus.INTERRUPTED for s in res.status):
            raise Interrupted(f"{prepared.label} was stopped")
        for j, k in enumerate(members):
            results[(k, name)] = (res, j, is_depth_step(scenarios[k]))
    return _table(plan, prepared.cases, scenarios, prepared.feasible, prepared.notes, results)


def run_chunk(plan: CampaignPlan, chunk: int, workers: int = 1,
              stop: np.ndarray | None = None) -> pa.Table:
    """Run chunk ``chunk`` of ``plan``: every case of it under every controller, on
    ``workers`` threads; returns its table (rows by case, then controller in the file's
    order). Raises :class:`Interrupted` if ``stop[0]`` was raised meanwhile."""
    return fly_chunk(plan, prepare_chunk(plan, chunk), workers, stop)


def _table(plan, cases: Sequence[int], scenarios, feasible, notes, results) -> pa.Table:
    cols: dict[str, list] = {f.name: [] for f in schema(plan)}
    for k, case in enumerate(cases):
        over = plan.overrides(case)
        text = set(plan.spec.text_factors)
        vehicle = scenarios[k].vehicle_name()
        estimator = scenarios[k].spec.estimator.type
        for name in plan.spec.controllers:
            res, j, step_mission = results[(k, name)]
            st = res.status[j]
            cols["case"].append(case)
            cols["controller"].append(name)
            cols["seed"].append(scenarios[k].spec.seed)
            cols["vehicle"].append(vehicle)
            cols["estimator"].append(estimator)
            for f, v in over.items():
                cols[f].append(v if f in text else float(v))
            cols["status"].append(STATUS_CODES[st])
            cols["failed"].append(st is not RunStatus.OK)
            td = float(res.t_diverged[j])
            cols["t_diverged"].append(td if math.isfinite(td) else None)
            cols["feasible"].append(feasible[k])
            cols["warnings"].append(notes[k])
            limited = math.isfinite(scenarios[k].spec.fins.max_deg)
            for m, v in _metrics(res, j, step_mission, limited,
                                 scenarios[k].spec.duration).items():
                cols[m].append(v)
    return pa.table(cols, schema=schema(plan))
