"""The compiled closed-loop kernel: many scenarios, fixed-step RK4, sampled controller.

Per integration step k (t = k dt): sensors sample and hold; the reference generator advances;
every ``ratio`` steps the controller computes u_cmd from the measured error; the fin follows
u_cmd (saturation, rate, lag); metrics and log take the sample; RK4 advances the plant with the
fin angle held. This is the hot loop; it calls the same compiled plant, sensor, actuator, law and
metric functions as the rest of the package; there is no second copy of any equation but the
linear plant's vector form for the lockstep kernel (:mod:`afsmc.sim.lanes`), tested bit for bit
against the scalar step.

The kernel allocates nothing: its vectors live in a workspace the caller passes
(``WORK_VECTORS``), and it is compiled without numba's reference counting (``_nrt=False``).
Reference counting of the array arguments of every inlined call cost about 80 ns per call,
more than the arithmetic (BENCHMARKS.md). The functions it calls are declared
``forceinline`` (:func:`afsmc.jit.njit`): each is typed once and LLVM inlines it, so the
kernel has no call in its hot loop (``tests/test_kernel_build.py`` checks the machine code
for calls and reference counting).
The waves' phases and decays are carried from one RK4 stage to the next, and the sinusoids
of time from one step to the next (a plant cache per thread,
:func:`afsmc.sim.plant.plant_cache`): the same right-hand side with a fraction of the calls to
the math library (BENCHMARKS.md, "Speed 2").

A step of one scenario up to its plant is :func:`control_sample` (:func:`control_inputs`,
the law, the fin, :func:`control_record`); :func:`run_one` adds the RK4 step and the
divergence test. The lockstep kernel (:mod:`afsmc.sim.lockstep`) runs the same parts for the
scenarios of a block, phase by phase, and advances the block's plants at once.
"""
from __future__ import annotations

import math
import sys
import threading
from typing import NamedTuple

import numpy as np
from ..jit import checked_options, njit, notice

from ..control.contract import INFO_SIZE, law_step, module_of
from .actuator import fin_update
from .missions import MISSION_SEABED, MISSION_TIME, profile, reference_update
from .online_metrics import (ACC_SIZE, CONTACT_SURFACE, NO_CONTACT, T_SEABED, T_SURFACE,
                             boundary_update, metrics_finalize, metrics_init, metrics_update)
from .plant import N_STATE, reset_plant_cache
from .plant_contract import (MAX_PLANT_STATE, plant_advance, plant_diverged, plant_project,
                             plant_speed, plant_start, plant_state_length)
from .navigation import (NAV_LOG_COLUMNS, NAV_SIZE, nav_command, nav_estimate, nav_fin,
                         nav_finalize, nav_law_input, nav_measure, nav_record, nav_start,
                         plant_fin)
from .online_metrics import METRIC_NAMES
from .views import view

from .status import (STATUS_BOUND, STATUS_ESTIMATOR, STATUS_INTERRUPTED,  # noqa: F401
                     STATUS_NONFINITE, STATUS_OK, STATUS_PITCH, STATUS_SEABED, STATUS_SURFACE,
                     STATUS_TRACKING_LOST, divergence)


class RunLimits(NamedTuple):
    """When a run stops being a success. Divergence ends the run at once: a state component
    (w, q, theta, z) beyond ``bound`` or |theta| beyond ``max_pitch`` (rad). Tracking loss does
    not: a run whose depth error |z_ref - z| stays beyond ``track_error`` (m) for longer than
    ``track_time`` (s) without coming ``track_error`` nearer the reference flies on to the end
    and then ends as "tracking lost" at that moment (``track_error`` inf: never). The clock
    of an excursion beyond the band restarts whenever the error has shrunk by ``track_error``
    since the clock last started, so a large step that is being closed is not a loss; it stops
    when the error is back inside the band.

    The sea surface and the seabed: the hull is out of the water when the depth z of the
    vehicle's centre is less than ``surface_z`` (its radius; -inf: no surface), in the seabed
    when z is more than ``seabed_z`` (the water's depth less the radius; inf: none) or, on a
    seabed-following mission, than the mission's seabed under the vehicle less
    ``hull_radius``. With ``contact_stop`` the run ends at the first such sample (status
    "broke the surface" or "struck the seabed"); without, it flies on to the end and then
    ends with the status of its first contact, at that moment (before "tracking lost")."""

    bound: float
    max_pitch: float
    track_error: float
    track_time: float
    surface_z: float
    seabed_z: float
    hull_radius: float
    contact_stop: bool


#: The kernel looks at the stop flag every this many steps (about 0.1-1 ms of work).
STOP_CHECK_EVERY = 1024
#: Logged columns; ``info0..3`` are the controller's internals (their names: the controller's
#: ``info_names``, applied by :meth:`afsmc.sim.SimResult.series`); then the navigation
#: layer's (``NAV_LOG_COLUMNS``, kept by a run with navigation only).
LOG_COLUMNS = ("t", "w", "q", "theta", "z", "x", "z_ref", "theta_ref", "u_cmd", "u_fin",
               "z_meas") + tuple(f"info{k}" for k in range(INFO_SIZE)) + NAV_LOG_COLUMNS
(L_T, L_W, L_Q, L_TH, L_Z, L_X, L_ZREF, L_THREF, L_UCMD, L_UFIN, L_ZMEAS,
 L_INFO) = range(len(LOG_COLUMNS) - INFO_SIZE - len(NAV_LOG_COLUMNS) + 1)
L_NAV = L_INFO + INFO_SIZE
N_LOG = len(LOG_COLUMNS)
#: Where the navigation metrics start in a run's metrics row (after METRIC_NAMES).
M_NAV = len(METRIC_NAMES)
#: A run's workspace (:func:`workspace`) is one flat vector: these vectors (name, length), in
#: this order, each at a fixed offset ``O_*``, then the controller's state (``state_size``)
#: and its scratch vector (the rest). Fixed offsets let compiled code reach every vector from
#: the workspace's start (:func:`afsmc.sim.views.view`; BENCHMARKS.md, "Eighth pass").
WORK_VECTORS = (("x", N_STATE), ("meas", 4), ("info", INFO_SIZE), ("acc", ACC_SIZE),
                ("rstate", 2), ("sample", N_LOG), ("k1", MAX_PLANT_STATE),
                ("k2", MAX_PLANT_STATE), ("k3", MAX_PLANT_STATE), ("k4", MAX_PLANT_STATE),
                ("xs", MAX_PLANT_STATE), ("px", MAX_PLANT_STATE), ("nav", NAV_SIZE))


def layout(vectors) -> dict[str, int]:
    """The offset of each vector of ``vectors`` ((name, length), in order) in a flat vector
    that holds them one after the other, by name; ``"end"``: the length of them all.

    Parameters
    ----------
    vectors : sequence of (str, int)

    Returns
    -------
    dict
        name -> offset, and "end".
    """
    out, at = {}, 0
    for name, length in vectors:
        out[name] = at
        at += int(length)
    out["end"] = at
    return out


#: Each vector's offset in a run's workspace, by name (from WORK_VECTORS alone); the
#: controller's state starts where they end.
WORK_OFFSETS = layout(WORK_VECTORS)
O_X, O_MEAS, O_INFO, O_ACC = (WORK_OFFSETS[n] for n in ("x", "meas", "info", "acc"))
O_REF, O_SAMPLE, O_XS = WORK_OFFSETS["rstate"], WORK_OFFSETS["sample"], WORK_OFFSETS["xs"]
O_K1, O_K2, O_K3, O_K4 = (WORK_OFFSETS[n] for n in ("k1", "k2", "k3", "k4"))
O_PX, O_NAV = WORK_OFFSETS["px"], WORK_OFFSETS["nav"]
O_STATE = WORK_OFFSETS["end"]


def log_map(stored: tuple[int, ...]) -> np.ndarray:
    """The kernel's column map of a log that keeps the ``LOG_COLUMNS`` indices ``stored`` (in
    that order): for each of LOG_COLUMNS, its column in the log, or -1 (not kept)."""
    out = np.full(N_LOG, -1, dtype=np.int64)
    for k, c in enumerate(stored):
        out[c] = k
    return out


@njit(forceinline=True)
def store_sample(log, j, columns, sample):
    """log[j, columns[c]] = sample[c] for each column c of LOG_COLUMNS the log keeps
    (``columns``: :func:`log_map`; a float32 log rounds)."""
    for c in range(sample.shape[0]):
        k = columns[c]
        if k >= 0:
            log[j, k] = sample[c]


def workspace(controller) -> np.ndarray:
    """A workspace for :func:`run_one` (one per thread) for ``controller``: the vectors of
    ``WORK_VECTORS``, then the controller's state and scratch vector."""
    return np.zeros(O_STATE + controller.state_size + controller.scratch_size)


#: The pitch reference flies at most this share of the speed vertically: |v_ref / U| is
#: clipped to it (0.9: a pitch of at most asin(0.9) = 64.2 deg).
MAX_CLIMB_SLOPE = 0.9


@njit(forceinline=True)
def pitch_reference(v_ref, U):
    """The pitch that flies the reference's depth rate v_ref at speed U: -asin(v_ref / U),
    |v_ref / U| clipped to MAX_CLIMB_SLOPE. A rate of +-0 (a step, a hold) gives -(v_ref U),
    the same signed zero for any finite U != 0 (models refuse others), without the division
    and the call to asin."""
    if v_ref == 0.0:
        return -(v_ref * U)
    return -math.asin(min(max(v_ref / U, -MAX_CLIMB_SLOPE), MAX_CLIMB_SLOPE))


#: The largest finite float64.
_FLOAT_MAX = sys.float_info.max


@njit(forceinline=True)
def within_thresholds(limits):
    """One threshold per component of the plant state [w, q, theta, z, x], such that
    :func:`divergence` is STATUS_OK for every state whose components are each within theirs
    in magnitude: ``bound`` for w, q, z, the smaller of ``bound`` and ``max_pitch`` for theta,
    none for x, each capped at the largest float (so that within it also says finite). A NaN
    limit never ends a run in :func:`divergence` (no comparison with it is true), so here it
    is the cap. A cheap test of many states at once; a state beyond them goes to
    :func:`divergence`."""
    a = limits.bound if limits.bound < _FLOAT_MAX else _FLOAT_MAX
    b = limits.max_pitch if limits.max_pitch < a else a
    return a, a, b, a, _FLOAT_MAX


class Run(NamedTuple):
    """A run's loop variables, carried from one step to the next (:func:`run_start`,
    :func:`control_sample`): the law's last command ``u_cmd`` and the fin angle ``delta``
    (rad), the samples logged ``n_logged``, the tracking clocks (``t_out``: since when
    |z_ref - z| has been beyond ``track_error`` without progress, or -1; ``e_out``: the error
    when that clock started; ``t_lost``: when tracking was lost, or -1), and ``k_law``, the
    step of the law's next call (a counter, not ``k % ratio``, whose integer division cost a
    step about 30 instructions). The counters are int64."""

    u_cmd: float
    delta: float
    n_logged: int
    t_out: float
    e_out: float
    t_lost: float
    k_law: int


#: The names of :class:`Run`'s slots, in order.
RUN_NAMES = Run._fields


class Views(NamedTuple):
    """The vectors of one run in its workspace (:func:`run_views`): the plant state ``x``,
    the measurements ``meas``, the law's ``scratch``, the controller ``state``, its logged
    internals ``info``, the metric accumulators ``acc``, the reference generator's state
    ``rstate``, the log's ``sample`` and the navigation layer's block ``nav``
    (:mod:`afsmc.sim.navigation`)."""

    x: np.ndarray
    meas: np.ndarray
    scratch: np.ndarray
    state: np.ndarray
    info: np.ndarray
    acc: np.ndarray
    rstate: np.ndarray
    sample: np.ndarray
    nav: np.ndarray


@njit(forceinline=True)
def run_start():
    """A run's :class:`Run` before its first step: the command and the fin at 0, nothing
    logged, the tracking clocks stopped, the law due at step 0."""
    return Run(u_cmd=0.0, delta=0.0, n_logged=np.int64(0), t_out=-1.0, e_out=0.0,
               t_lost=-1.0, k_law=np.int64(0))


@njit(forceinline=True)
def run_views(work, n_state):
    """The :class:`Views` of one run in its workspace ``work`` (:func:`workspace`; a
    controller state of ``n_state``), each at its fixed offset (``WORK_OFFSETS``)."""
    return Views(x=view(work, O_X, N_STATE), meas=view(work, O_MEAS, 4),
                 scratch=view(work, O_STATE + n_state, work.shape[0] - O_STATE - n_state),
                 state=view(work, O_STATE, n_state), info=view(work, O_INFO, INFO_SIZE),
                 acc=view(work, O_ACC, ACC_SIZE), rstate=view(work, O_REF, 2),
                 sample=view(work, O_SAMPLE, N_LOG), nav=view(work, O_NAV, NAV_SIZE))


@njit(forceinline=True)
def plant_views(work, plant):
    """(px, k1, k2, k3, k4, xs) in the workspace ``work``: the plant's own state (the
    depth-plane view x itself for a plant whose state it is,
    :func:`afsmc.sim.plant_contract.plant_state_length` 0, else the workspace's ``px``) and
    its step's scratch vectors, each of the plant state's length. (A tuple: compiled without
    reference counting, a function may not return a bare array it made.)"""
    n = plant_state_length(plant)
    if n == 0:
        return (view(work, O_X, N_STATE), view(work, O_K1, N_STATE), view(work, O_K2, N_STATE),
                view(work, O_K3, N_STATE), view(work, O_K4, N_STATE),
                view(work, O_XS, N_STATE))
    return (view(work, O_PX, n), view(work, O_K1, n), view(work, O_K2, n),
            view(work, O_K3, n), view(work, O_K4, n), view(work, O_XS, n))


@njit(forceinline=True)
def run_init(work, x0, state0, mission, z_offset, plant, i):
    """Zero a run's workspace ``work`` and set the initial state x0 of scenario i of
    ``plant`` (:func:`afsmc.sim.plant_contract.plant_start`), its controller state, its
    reference generator and its metric accumulators (the step a time mission asks for);
    returns the run's :class:`Views` of ``work`` (:func:`run_views`)."""
    work[:] = 0.0
    views = run_views(work, state0.shape[0])
    for r in range(state0.shape[0]):
        views.state[r] = state0[r]
    plant_start(plant, i, x0, plant_views(work, plant)[0], views.x)
    views.rstate[0] = views.x[3]
    step = 0.0
    if mission.kind == MISSION_TIME:
        step = mission.zs[-1] + z_offset - views.x[3]
    metrics_init(views.acc, step)
    return views


@njit(forceinline=True)
def control_inputs(k, i, sensors, seed, mission, z_offset, U, dt, views, limits):
    """What the law sees at step k of scenario i: the sensors sample (into the run's
    ``meas``; :func:`afsmc.sim.navigation.nav_measure`), the reference advances; returns
    (z_ref, theta_ref)."""
    nav_measure(views.x, k, dt, seed, sensors, i, views.meas, views.nav, limits, mission)
    z_ref, v_ref = reference_update(k * dt, views.x[4], U, mission, z_offset, dt,
                                    views.rstate)
    return z_ref, pitch_reference(v_ref, U)


@njit(forceinline=True)
def seabed_under(x_n, limits, mission):
    """The depth beyond which the hull is in the seabed at position x_n (:class:`RunLimits`):
    ``seabed_z``, or on a seabed-following mission the shallower of it and the mission's
    seabed at x_n less the hull's radius."""
    if mission.kind == MISSION_SEABED:
        bed, _ = profile(mission.xs, mission.zs, x_n)
        return min(limits.seabed_z, bed - limits.hull_radius)
    return limits.seabed_z


@njit(forceinline=True)
def contact_status(z, bed_z, limits):
    """STATUS_SURFACE (the hull is out of the water: z < ``surface_z``), STATUS_SEABED (it
    is in the seabed: z > ``bed_z``, :func:`seabed_under`) or STATUS_OK."""
    if z < limits.surface_z:
        return STATUS_SURFACE
    if z > bed_z:
        return STATUS_SEABED
    return STATUS_OK


@njit(forceinline=True)
def control_record(k, fin, dt, log_every, columns, t0, t1, limits, mission, log, views, z_ref,
                   th_ref, run, sensors):
    """The rest of step k, after the law and the fin (``run``'s ``delta``: the fin angle the
    plant flies this step): the metrics, the tracking clocks, the sea surface and seabed
    (:class:`RunLimits`) and the log take the sample (the plant state at step k, ``views``'
    x). Returns (STATUS_OK, or the contact that ends the run when ``limits.contact_stop``;
    the run's new :class:`Run`)."""
    x, info, sample = views.x, views.info, views.sample
    t_out, e_out, t_lost, n_logged = run.t_out, run.e_out, run.t_lost, run.n_logged
    t = k * dt
    metrics_update(views.acc, t, dt, z_ref - x[3], info[0], run.delta, x[0], x[1], x[2],
                   fin.max_angle, t0, t1)
    contact = boundary_update(views.acc, t, x[3], limits.surface_z,
                              seabed_under(x[4], limits, mission))
    status = STATUS_OK
    if contact != NO_CONTACT and limits.contact_stop:
        status = STATUS_SURFACE if contact == CONTACT_SURFACE else STATUS_SEABED
    e_abs = abs(z_ref - x[3])
    if e_abs > limits.track_error:
        if t_out < 0.0 or e_abs <= e_out - limits.track_error:
            t_out, e_out = t, e_abs            # out of the band, or progress: restart
        elif t_lost < 0.0 and t - t_out > limits.track_time:
            t_lost = t
    else:
        t_out = -1.0
    if log.shape[0] > 0 and k % log_every == 0 and n_logged < log.shape[0]:
        sample[L_T] = t
        for r in range(N_STATE):
            sample[L_W + r] = x[r]
        sample[L_ZREF] = z_ref
        sample[L_THREF] = th_ref
        sample[L_UCMD] = run.u_cmd
        sample[L_UFIN] = run.delta
        sample[L_ZMEAS] = views.meas[3]
        for r in range(INFO_SIZE):
            sample[L_INFO + r] = info[r]
        nav_record(sensors, views.nav, views.meas, sample, L_NAV)
        store_sample(log, n_logged, columns, sample)
        n_logged += 1
    return status, Run(u_cmd=run.u_cmd, delta=run.delta, n_logged=n_logged, t_out=t_out,
                       e_out=e_out, t_lost=t_lost, k_law=run.k_law)


@njit(forceinline=True)
def control_sample(k, i, cp, fin, sensors, seed, mission, z_offset, U, dt, ratio, period,
                   log_every, columns, t0, t1, limits, log, views, run):
    """Step k of scenario i up to the plant's: the sensors sample, the reference advances
    (:func:`control_inputs`), the law's whole step runs (every ``ratio`` steps), the fin
    follows the command (:func:`afsmc.sim.actuator.fin_update`), the metrics, the tracking
    clocks, the surface and seabed and the log take the sample (:func:`control_record`).
    ``run``: the run's loop variables (:class:`Run`, from :func:`run_start`); returns
    (STATUS_OK, STATUS_NONFINITE or a contact that ends the run, the new ones). Called for k = 0, 1, 2, ... in turn, each time with the
    Run the last call returned (the law is due when k reaches ``k_law``)."""
    z_ref, th_ref = control_inputs(k, i, sensors, seed, mission, z_offset, U, dt, views,
                                   limits)
    u_cmd, k_law = run.u_cmd, run.k_law
    if k == k_law:                             # k % ratio == 0: k counts up from 0
        k_law += ratio
        est = nav_estimate(sensors, i, k * dt, views.x, views.meas, views.nav, period)
        if est != STATUS_OK:
            return est, Run(u_cmd=u_cmd, delta=run.delta, n_logged=run.n_logged,
                            t_out=run.t_out, e_out=run.e_out, t_lost=run.t_lost, k_law=k_law)
        u_cmd = law_step(cp, nav_law_input(sensors, views.meas, views.nav)[0], z_ref, th_ref,
                         period, views.state, views.info, views.scratch)
        u_cmd = nav_command(sensors, views.nav, u_cmd, fin.max_angle)
        if not math.isfinite(u_cmd):
            return STATUS_NONFINITE, Run(u_cmd=u_cmd, delta=run.delta,
                                         n_logged=run.n_logged, t_out=run.t_out,
                                         e_out=run.e_out, t_lost=run.t_lost, k_law=k_law)
    delta = nav_fin(sensors, i, k * dt, fin_update(run.delta, u_cmd, dt, fin))
    return control_record(k, fin, dt, log_every, columns, t0, t1, limits, mission, log, views,
                          z_ref, th_ref, Run(u_cmd=u_cmd, delta=delta, n_logged=run.n_logged,
                                             t_out=run.t_out, e_out=run.e_out,
                                             t_lost=run.t_lost, k_law=k_law), sensors)


@njit(forceinline=True)
def run_end(status, t_div, run, k, dt, views, metrics, sensors):
    """(status, time) of a run that ended at step k, and its metrics written into
    ``metrics``. A run that flew to its end after touching the surface or the seabed
    (``contact_stop`` false) ends with its first contact, at that moment; else one that lost
    tracking, "tracking lost" at that moment."""
    if status == STATUS_OK:
        t_surface, t_seabed = views.acc[T_SURFACE], views.acc[T_SEABED]
        if t_surface >= 0.0 and (t_seabed < 0.0 or t_surface <= t_seabed):
            status, t_div = STATUS_SURFACE, t_surface
        elif t_seabed >= 0.0:
            status, t_div = STATUS_SEABED, t_seabed
        elif run.t_lost >= 0.0:
            status, t_div = STATUS_TRACKING_LOST, run.t_lost
    metrics_finalize(views.acc, dt, k * dt, metrics)
    nav_finalize(sensors, views.nav, metrics, M_NAV, k * dt)
    return status, t_div


@njit(forceinline=True)
def run_one(i, plant, cp, state0, fin, sensors, seed, mission, z_offset, x0, n_steps, dt,
            ratio, period, log_every, columns, t0, t1, limits, log, metrics, stop, work,
            pcache):
    """Simulate scenario i under the controller whose parameters are ``cp`` (its law is
    resolved from their type: :func:`afsmc.control.contract.law_step`) starting from its state
    ``state0``, with the :class:`RunLimits` ``limits``; returns (status, time of divergence or
    of the loss of tracking, or -1, samples logged). Every ``log_every``-th sample goes to
    ``log`` (float64 or float32), the columns that ``columns`` (:func:`log_map`) keeps.
    ``stop[0] != 0`` (set by another thread, e.g. on Ctrl-C) ends the run within
    ``STOP_CHECK_EVERY`` steps with STATUS_INTERRUPTED. ``pcache``: the thread's plant cache
    (:func:`afsmc.sim.plant.plant_cache`), emptied here. The law is called every ``ratio``
    steps with the controller's own ``period`` (not ``ratio * dt``, which may differ from it
    in the last bit), as its ``step`` and its generated C are. Each step: :func:`control_sample`,
    then the plant's step and divergence test, resolved from the type of ``plant``
    (:mod:`afsmc.sim.plant_contract`; RK4 for the vertical-plane plants,
    :func:`afsmc.sim.plant.rk4_advance`)."""
    reset_plant_cache(pcache)
    views = run_init(work, x0, state0, mission, z_offset, plant, i)
    nav_start(sensors, views.nav)
    x = views.x
    px, k1, k2, k3, k4, xs = plant_views(work, plant)
    U = plant_speed(plant, i)
    run = run_start()
    status = STATUS_OK
    t_div = -1.0
    k = 0
    for k in range(n_steps + 1):
        t = k * dt
        if k % STOP_CHECK_EVERY == 0 and stop[0] != 0:
            status, t_div = STATUS_INTERRUPTED, t
            break
        status, run = control_sample(k, i, cp, fin, sensors, seed, mission, z_offset, U, dt,
                                     ratio, period, log_every, columns, t0, t1, limits, log,
                                     views, run)
        if status != STATUS_OK:
            t_div = t
            break
        if k == n_steps:
            break
        plant_advance(t, px, plant_fin(sensors, i, t, run.delta), dt, plant, i, k1, k2, k3, k4,
                      xs, pcache)
        plant_project(plant, px, x)
        status = plant_diverged(plant, px, x, limits)
        if status != STATUS_OK:
            t_div = t + dt
            break
    status, t_div = run_end(status, t_div, run, k, dt, views, metrics, sensors)
    return status, t_div, run.n_logged


#: How the batch kernel is compiled: releasing the GIL, without reference counting.
KERNEL_OPTIONS = {"nogil": True, "_nrt": False}


@njit(**KERNEL_OPTIONS)
def run_batch(lo, hi, plant, cp, state0, fin, sensors, seeds, mission, z_offset, x0, n_steps,
              dt, ratio, period, log_every, columns, t0, t1, limits, logs, metrics, status,
              t_div, n_logged, stop, work, pcache):
    """Scenarios lo..hi-1; outputs are written into the arrays given; ``work`` is this call's
    workspace, ``pcache`` its plant cache. Releases the GIL, so that threads can run disjoint
    slices of one batch on several cores. Compiled once per (controller parameter type, log
    dtype): float64 logs, or float32 ones when asked for."""
    for i in range(lo, hi):
        st, td, nl = run_one(i, plant, cp, state0, fin, sensors, seeds[i], mission,
                             z_offset[i], x0[i], n_steps, dt, ratio, period, log_every,
                             columns, t0, t1, limits, logs[i], metrics[i], stop, work, pcache)
        status[i] = st
        t_div[i] = td
        n_logged[i] = nl


_uncached_kernels: dict = {}
_uncached_lock = threading.Lock()


def kernel_for(controller, kernel=None, estimator=None):
    """The batch kernel (:func:`run_batch`, or ``kernel``: another kernel of the same
    arguments, :func:`afsmc.sim.lockstep.run_lanes`) for ``controller`` (and ``estimator``,
    an :class:`afsmc.estimators.Estimator` or None): disk-cached with the package when the
    controller's law and the estimator's step are part of afsmc; else (one in the user's own
    module, whose edits the package's cache key cannot see) the same kernel compiled in
    memory only."""
    kernel = run_batch if kernel is None else kernel
    module = module_of(controller.law)
    if estimator is not None and _in_package(module):
        module = module_of(estimator.step_function)
    if _in_package(module):
        return kernel
    with _uncached_lock:                # two threads simulating at once compile it once
        return _uncached_kernel(kernel, module)


def _in_package(module: str) -> bool:
    return module == "afsmc" or module.startswith("afsmc.")


def _uncached_kernel(kernel, module: str):
    """The in-memory copy of ``kernel`` (made once per process; the caller holds the lock)."""
    if kernel not in _uncached_kernels:
        from numba.core.dispatcher import Dispatcher
        if isinstance(kernel, Dispatcher):
            import numba
            from ..jit import is_vectorised, mark_vectorised
            compiled = numba.njit(**checked_options(KERNEL_OPTIONS))(kernel.py_func)
            if is_vectorised(kernel):
                mark_vectorised(compiled)
            _uncached_kernels[kernel] = compiled
            notice(f"a controller law or estimator from {module or 'outside afsmc'} is "
                   "compiled in memory for each process (the disk cache covers afsmc's own)")
        else:
            _uncached_kernels[kernel] = kernel
    return _uncached_kernels[kernel]
