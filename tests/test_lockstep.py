"""The lockstep kernel (afsmc.sim.lockstep) against the scalar one: the linear plant advanced in
lanes (afsmc.sim.lanes) gives each scenario the numbers of its scalar RK4 step, bit for bit,
and the kernel gives every scenario of a batch what the scalar kernel gives it (statuses,
times, metrics, logs), whatever the batch's size, its padding and the controller."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import threading
import time
from typing import NamedTuple

import numba
import numpy as np
import pytest

from afsmc.control import Controller, register_law, register_split
from afsmc.jit import njit
from afsmc.models import Disturbance, no_uncertainty, paper_uncertainty
from afsmc.models.series import RESYNC
from afsmc.scenario import Scenario
from afsmc.scenario.controller_specs import CONTROLLER_TYPES
from afsmc.sim import Fins, Mission, PlantKind, plant_batch, simulate
from afsmc.sim import closed_loop as cl, lockstep
from afsmc.sim.lanes import (LANES, fill_lane_table, lane_table, lanes_apply, load_lanes,
                             rk4_lanes, store_lanes)
from afsmc.sim.plant import plant_cache, reset_plant_cache, rk4_advance
from afsmc.sim.simulate import MIN_LOCKSTEP, RunStatus, _slice_edges, batch_kernel

#: The module (afsmc.sim's ``simulate`` is the function of that name).
simulate_module = sys.modules["afsmc.sim.simulate"]

DT = 1e-3


def _uncertainties():
    """Sinusoids of time on and off in every combination the lanes must follow."""
    p = paper_uncertainty()
    return [p, dataclasses.replace(p, n_amp=0.4, omega_n=0.7),
            dataclasses.replace(p, dA_sin=0 * p.dA_sin), no_uncertainty(),
            dataclasses.replace(p, n_amp=0.3, omega_n=0.0, omega_a=2.5)]


def _scalar_steps(batch, i, x0, times, fins):
    cache = plant_cache(batch)
    reset_plant_cache(cache)
    x, ks, out = np.array(x0, dtype=float), np.zeros((5, 5)), []
    for t, u in zip(times, fins):
        rk4_advance(t, x, u, DT, batch, i, *ks, cache)
        out.append(x.copy())
    return np.array(out)


def test_the_lanes_step_is_the_scalar_step_bit_for_bit(model):
    """Five scenarios (a full block and a padded one), 3 RESYNC + 7 steps with a fin that
    varies in time and per lane, then a jump in time (both evaluate the sinusoids anew)."""
    uncs = _uncertainties()
    batch = plant_batch(PlantKind.LINEAR, [model.params] * 5, model.U, uncs,
                        [Disturbance()] * 5)
    n = 3 * RESYNC + 7
    times = [k * DT for k in range(n)] + [5.0 + k * DT for k in range(20)]
    rng = np.random.default_rng(3)
    x0 = np.c_[rng.normal(0, [0.1, 0.1, 0.1, 2.0], (5, 4)), np.zeros(5)]
    fins = 0.2 * np.sin(np.outer(np.arange(len(times)) * 0.01, np.arange(1, 6)))
    table = lane_table()
    for first in (0, 4):
        last = min(first + LANES, 5) - 1
        fill_lane_table(table, batch.rows, first, last)
        X = np.array([x0[min(first + lane, last)] for lane in range(LANES)])
        got = []
        x = load_lanes(X)
        for k, t in enumerate(times):
            u = tuple(float(fins[k, min(first + lane, last)]) for lane in range(LANES))
            x = rk4_lanes(t, DT, x, u, table)
            store_lanes(X, x)
            got.append(X.copy())
        got = np.array(got)                                   # (steps, lanes, state)
        for lane in range(last - first + 1):
            i = first + lane
            want = _scalar_steps(batch, i, x0[i], times, fins[:, i])
            assert np.array_equal(got[:, lane], want), f"scenario {i}"
            assert np.array_equal(np.signbit(got[:, lane]), np.signbit(want))


def test_the_lanes_cover_the_linear_plant_without_loads_only(model):
    uncs = _uncertainties()[:2]
    linear = plant_batch(PlantKind.LINEAR, [model.params] * 2, model.U, uncs,
                         [Disturbance()] * 2)
    loaded = plant_batch(PlantKind.LINEAR, [model.params] * 2, model.U, uncs,
                         [Disturbance(), Disturbance(vertical_current=0.1)])
    nonlinear = plant_batch(PlantKind.NONLINEAR, [model.params] * 2, model.U, uncs,
                            [Disturbance()] * 2)
    assert lanes_apply(linear) and not lanes_apply(loaded) and not lanes_apply(nonlinear)
    ctrl = Scenario.load("paper_case2_afsmc_uncertain").controller()
    assert batch_kernel(ctrl, linear, MIN_LOCKSTEP)[0] is lockstep.run_lanes
    assert batch_kernel(ctrl, linear, MIN_LOCKSTEP - 1)[0] is cl.run_batch
    assert batch_kernel(ctrl, loaded, 100)[0] is cl.run_batch
    assert batch_kernel(ctrl, nonlinear, 100)[0] is cl.run_batch


@pytest.mark.parametrize("bound, max_pitch", [(1e4, math.inf), (4.5, math.radians(40.0)),
                                              (0.3, 2.0), (math.inf, math.inf),
                                              (math.nan, math.nan), (math.inf, 0.5)])
def test_a_state_is_within_the_blocks_thresholds_exactly_when_it_has_not_diverged(
        bound, max_pitch):
    """The lockstep kernel asks divergence() lane by lane only for a block beyond
    within_thresholds: for every state, within them is divergence() == STATUS_OK (each
    component at, just inside and just beyond each limit, huge, infinite and NaN), and the
    kernel's test of a block of LANES states says so exactly when all of them are."""
    limits = cl.RunLimits(bound, max_pitch, math.inf, 30.0, -math.inf, math.inf, 0.0, False)
    thresholds = cl.within_thresholds(limits)
    assert len(thresholds) == 5 and all(math.isfinite(v) for v in thresholds)
    values = [0.0, -0.2, 0.5, math.inf, -math.inf, math.nan, 1e300, -sys.float_info.max]
    for v in (bound, max_pitch):
        if math.isfinite(v):
            values += [v, -v, np.nextafter(v, 0.0), np.nextafter(v, math.inf), -np.nextafter(
                v, math.inf)]
    rng = np.random.default_rng(3)
    states = [np.full(5, v) for v in values]
    states += [rng.choice(values, 5) for _ in range(3000)]
    for r in range(5):                     # one component off at a time, the others at 0
        for v in values:
            x = np.zeros(5)
            x[r] = v
            states.append(x)
    seen = set()
    for x in states:
        within = all(abs(x[r]) <= thresholds[r] for r in range(5))
        ok = cl.divergence(x, limits) == cl.STATUS_OK
        assert within == ok, (x, limits)
        seen.add(ok)
    assert seen == {True, False}
    for first in range(0, len(states) - LANES + 1, LANES):   # the kernel's block test itself
        X = np.array(states[first:first + LANES])
        assert lockstep._lanes_within(X, thresholds) == all(
            cl.divergence(x, limits) == cl.STATUS_OK for x in X)


@pytest.mark.parametrize("n, workers, align", [(10, 2, 4), (9, 3, 4), (5, 4, 4), (7, 3, 1),
                                               (100, 2, 4), (8, 1, 4)])
def test_slices_cover_the_batch_on_block_edges(n, workers, align):
    workers = min(workers, -(-n // align))
    edges = _slice_edges(n, workers, align)
    assert edges[0] == 0 and edges[-1] == n and len(edges) == workers + 1
    assert np.all(np.diff(edges) > 0)
    assert all(e % align == 0 for e in edges[:-1])


def _batch_inputs(n):
    """n scenarios of the paper's plant: uncertainties from _uncertainties, the paper's
    initial state with depths from 3 m above to 3 m below it (flown with a divergence bound
    of 4.5, the deepest ends at once, others later or not at all)."""
    uncs = [_uncertainties()[i % 5] for i in range(n)]
    x0 = np.tile(Scenario.load("paper_case2_afsmc_uncertain").initial_state(), (n, 1))
    x0[:, 3] += np.linspace(-3.0, 3.0, n)
    return x0, uncs


def _both_kernels(monkeypatch, model, ctrl, n, **kw):
    x0, uncs = _batch_inputs(n)
    lock = simulate(model, ctrl, x0, 0.0, uncs, **kw)
    monkeypatch.setattr(simulate_module, "MIN_LOCKSTEP", 10**9)
    scalar = simulate(model, ctrl, x0, 0.0, uncs, **kw)
    monkeypatch.setattr(simulate_module, "MIN_LOCKSTEP", MIN_LOCKSTEP)
    return lock, scalar


def _assert_same(a, b):
    assert a.status == b.status
    assert np.array_equal(a.t_diverged, b.t_diverged)
    assert np.array_equal(a.n_logged, b.n_logged)
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k
    if a.log is not None:
        assert np.array_equal(a.log, b.log, equal_nan=True)


@pytest.mark.parametrize("name", CONTROLLER_TYPES)
def test_the_lockstep_kernel_gives_every_scenario_the_scalar_kernels_numbers(
        monkeypatch, model, name):
    """Eleven scenarios (two full blocks and a padded one) on two workers, rate-limited fins
    with a lag, a depth step, a divergence bound and a tracking tolerance, so that scenarios
    end at different times and in different ways, logged every 7th step."""
    ctrl = Scenario.load("paper_case2_afsmc_uncertain").controller_named(name)[0]
    lock, scalar = _both_kernels(
        monkeypatch, model, ctrl, 11, t_end=20.0, dt=DT, log_every=7, workers=2,
        fins=Fins(rate_deg_s=200.0, tau=0.02), mission=Mission.steps([0.0, 8.0], [0.0, 1.0]),
        bound=4.5, tracking_error=1.5, tracking_time=2.0)
    _assert_same(lock, scalar)
    ends = lock.t_diverged[np.isfinite(lock.t_diverged)]
    assert len(set(ends.round(3))) >= 2 and ends.min() < 0.01   # early ends were exercised
    if name in ("stsmc", "lqi"):                 # these fly some, lose some, diverge some
        assert {RunStatus.OK, RunStatus.TRACKING_LOST, RunStatus.DIVERGED_BOUND} <= set(
            lock.status), lock.status


def test_a_split_law_sampled_every_fifth_step_gets_its_updates_where_the_scalar_kernel_does(
        monkeypatch, model):
    """The AFSMC (its step registered as a command and an update, contract.register_split)
    with a 5 ms period on the 1 ms plant: the lockstep kernel runs each lane's update only at
    the steps its command ran, so it gives every scenario the scalar kernel's numbers (eleven
    scenarios, the deepest ending at once on the divergence bound, in three blocks, the last
    one padded)."""
    from afsmc.control import AFSMC
    base = Scenario.load("paper_case2_afsmc_uncertain").controller()
    ctrl = AFSMC(base.design, dt=5e-3, gains=base.gains, operating_point=base.operating_point)
    lock, scalar = _both_kernels(monkeypatch, model, ctrl, 11, t_end=20.0, dt=DT, log_every=3,
                                 workers=1, bound=4.5, tracking_error=1.5, tracking_time=2.0)
    _assert_same(lock, scalar)
    u_cr = lock.log[0, :lock.n_logged[0], cl.L_INFO + 2]      # info2 = u_cr
    assert np.count_nonzero(np.diff(u_cr)) > 1000
    assert lock.status.count(RunStatus.OK) == 10 and lock.t_diverged[-1] == DT   # after 1 step


def test_a_stopped_lockstep_batch_ends_as_interrupted_like_the_scalar_one(monkeypatch, model):
    ctrl = Scenario.load("paper_case2_afsmc_uncertain").controller()
    stop = np.ones(1, dtype=np.int64)
    lock, scalar = _both_kernels(monkeypatch, model, ctrl, 9, t_end=1.0, dt=DT, log=False,
                                 stop=stop)
    _assert_same(lock, scalar)
    assert all(s is RunStatus.INTERRUPTED for s in lock.status)


SCRIPT = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_lockstep import _batch_inputs
from afsmc.scenario import Scenario
from afsmc.scenario.controller_specs import CONTROLLER_TYPES
from afsmc.sim import simulate
from afsmc.sim.simulate import MIN_LOCKSTEP
sc = Scenario.load("paper_case2_afsmc_uncertain")
x0, uncs = _batch_inputs(MIN_LOCKSTEP + 1)
r = simulate(sc.design_model(), sc.controller(), x0, 0.0, uncs, t_end=0.05, dt=1e-3,
             workers=1)
print(json.dumps(r.log.tolist()))
"""


@pytest.mark.skipif(numba.config.DISABLE_JIT, reason="compares with the compiled run")
def test_the_compiled_lockstep_kernel_equals_its_plain_python_run():
    """The lockstep kernel as ordinary Python (NUMBA_DISABLE_JIT=1: the code a reader reads,
    tuples and all) and compiled with the SLP vectoriser."""
    def run(jit):
        env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
        out = subprocess.run([sys.executable, "-c", SCRIPT, os.path.dirname(__file__)],
                             env=env, capture_output=True, text=True, check=True).stdout
        return np.array(json.loads(out))
    a, b = run(True), run(False)
    assert a.shape == b.shape and a.shape[:2] == (MIN_LOCKSTEP + 1, 51)
    assert np.abs(a - b).max() < 1e-12 and not math.isnan(a[-1, -1, 0])


def test_a_users_own_law_flies_in_lockstep_from_a_kernel_compiled_in_memory(monkeypatch, model):
    """A law defined outside afsmc (tests/test_contract.py's constant fin): its lockstep
    kernel is compiled in memory, vectorised like the package's, and agrees with the scalar
    kernel."""
    from afsmc import jit
    from test_contract import ConstantFin
    ctrl = ConstantFin(0.02)
    kernel = cl.kernel_for(ctrl, lockstep.run_lanes)
    assert kernel is not lockstep.run_lanes and kernel is cl.kernel_for(ctrl, lockstep.run_lanes)
    assert jit.is_vectorised(kernel) and cl.kernel_for(ctrl) is not kernel
    lock, scalar = _both_kernels(monkeypatch, model, ctrl, MIN_LOCKSTEP, t_end=2.0, dt=DT)
    _assert_same(lock, scalar)
    assert np.all(lock.log[:, :, cl.L_UFIN] == 0.02)


class LeakyParams(NamedTuple):
    gain: float
    leak: float
    z_nan: float


@njit(forceinline=True)
def leaky_command(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = -v - gain e, e = z - z_ref kept in the state for the update; a non-finite command
    once the measured depth passes z_nan."""
    state[1] = y[3] - z_ref
    info[0] = state[0]
    return math.nan if y[3] > p.z_nan else -state[0] - p.gain * state[1]


@njit(forceinline=True)
def leaky_update(p, u, dt, state, scratch):
    """v <- v + dt (leak e - u / 10): reads the command and what the command stored."""
    state[0] += dt * (p.leak * state[1] - 0.1 * u)


@register_law(LeakyParams)
@njit(forceinline=True)
def leaky_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    u = leaky_command(p, y, z_ref, theta_ref, dt, state, info, scratch)
    leaky_update(p, u, dt, state, scratch)
    return u


register_split(LeakyParams, leaky_command, leaky_update)


#: The depth beyond which LeakyIntegral's command is NaN (m).
ZNAN = 8.0


class LeakyIntegral(Controller):
    name = "leaky_integral"
    info_names = ("v",)
    dt = 2e-3
    state_size = 2

    @property
    def params(self):
        return LeakyParams(0.3, 0.05, ZNAN)


def test_a_users_own_split_law_flies_in_lockstep_as_in_the_scalar_kernel(monkeypatch, model):
    """A law of the user's module registered in two parts, its update reading the command and
    the state the command wrote, sampled every second step, its command non-finite beyond a
    depth: the lockstep kernel (compiled in memory) runs commands, fins, plants, records,
    updates, ends the scenarios whose command is non-finite alone, and agrees with the scalar
    kernel's whole step."""
    lock, scalar = _both_kernels(monkeypatch, model, LeakyIntegral(), MIN_LOCKSTEP + 1,
                                 t_end=3.0, dt=DT, log_every=5)
    _assert_same(lock, scalar)
    nan = [s is RunStatus.DIVERGED_NONFINITE for s in lock.status]
    assert 0 < sum(nan) < len(nan)
    ok = nan.index(False)
    v = lock.log[ok, :lock.n_logged[ok], cl.L_INFO]
    assert np.count_nonzero(np.diff(v)) > 200


class NanParams(NamedTuple):
    u: float
    z_nan: float


@register_law(NanParams)
@njit(forceinline=True)
def nan_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """A constant fin, and a non-finite command once the measured depth passes z_nan."""
    info[0] = y[3]
    return math.nan if y[3] > p.z_nan else p.u


class NanBeyond(Controller):
    name = "nan_beyond"
    info_names = ("z_seen",)
    dt = 1e-3
    state_size = 0

    def __init__(self, u, z_nan):
        self._params = NanParams(u, z_nan)

    @property
    def params(self):
        return self._params


def test_a_law_that_returns_nan_ends_its_scenario_alone(monkeypatch, model):
    """Nine scenarios start 0-4 m deep under a constant fin that takes them deeper; the law
    returns NaN past 3 m: two at once, five later, each at its own time, while the others
    fly on to the end, as in the scalar kernel."""
    x0 = np.tile(Scenario.load("paper_case2_afsmc_uncertain").initial_state(), (9, 1))
    x0[:, 3] = np.linspace(0.0, 4.0, 9)
    kw = dict(t_end=3.0, dt=DT, log_every=10)
    lock = simulate(model, NanBeyond(0.2, 3.0), x0, 0.0, None, **kw)
    monkeypatch.setattr(simulate_module, "MIN_LOCKSTEP", 10**9)
    scalar = simulate(model, NanBeyond(0.2, 3.0), x0, 0.0, None, **kw)
    _assert_same(lock, scalar)
    nan = [s is RunStatus.DIVERGED_NONFINITE for s in lock.status]
    assert 3 <= sum(nan) < 9 and not all(nan[:2])
    assert len(set(lock.t_diverged[nan].round(3))) >= 3


def test_a_stop_raised_in_flight_ends_the_block_in_flight_as_interrupted(model):
    """Ctrl-C's flag, raised 0.5 s into a lockstep batch of two blocks on one worker: the
    first block's four scenarios end as interrupted at the same time, well into the run,
    the second block's at its start; within a second."""
    ctrl = Scenario.load("paper_case2_afsmc_uncertain").controller()
    x0, uncs = _batch_inputs(MIN_LOCKSTEP)
    simulate(model, ctrl, x0, 0.0, uncs, t_end=0.01, log=False, workers=1)   # compiled
    stop, done = np.zeros(1, dtype=np.int64), {}

    def run():
        done["res"] = simulate(model, ctrl, x0, 0.0, uncs, t_end=1e5, log=False, workers=1,
                               stop=stop)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    time.sleep(0.5)
    assert thread.is_alive()
    t0 = time.time()
    stop[0] = 1
    thread.join(10)
    assert not thread.is_alive() and time.time() - t0 < 1.0
    res = done["res"]
    assert all(s is RunStatus.INTERRUPTED for s in res.status)
    first, second = res.t_diverged[:LANES], res.t_diverged[LANES:]
    assert np.all(first == first[0]) and 0.1 < first[0] < 1e5 and np.all(second == 0.0)
