"""The batch kernel for the linear plant without loads: scenarios in blocks of ``LANES``, in
lockstep.

Each scenario of a block runs the same per-step code as in :func:`afsmc.sim.closed_loop.run_one`,
phase by phase across the block: the sensors, the reference and the law's command for each
scenario (:func:`afsmc.sim.closed_loop.control_inputs`,
:func:`afsmc.control.contract.law_command`); the fin of each; the plants' RK4 step, all at
once (:func:`afsmc.sim.lanes.rk4_lanes`, vectorised); the metrics, the tracking clocks and the
log of each, on the state the step started from (:func:`afsmc.sim.closed_loop.control_record`;
the new states are stored after it); then each law whose step is registered in two parts
finishes it (:func:`afsmc.control.contract.law_update`: the AFSMC's fuzzy units and u_cr;
not after a block's last step, whose updates no output reads).
One scenario's step is a chain of dependent operations longer than the processor's reorder
window; a phase of four independent pieces of work side by side, and the plants' chain beside
the records, are work it overlaps (BENCHMARKS.md, "Ninth pass"). Every scenario's numbers are
those of ``run_one``, bit for bit (tested), so a case gives the same result whichever kernel
ran it and in which block. A scenario that ends (diverges, its law returns a non-finite
command, or is stopped) leaves the block's control loop; the block goes on until all have
ended. The last block of a slice is padded with lanes that take no part (their plant is
advanced and never read).

A stop raised while a batch flies (Ctrl-C: the kernel's ``stop`` flag) ends the scenarios of
the block in flight at the same step, as interrupted; the scalar kernel would have ended one
scenario there and left the block's others either done or not begun. A stop raised before the
batch starts gives both kernels the same results.
"""
from __future__ import annotations

import math
import typing

import numpy as np

from ..jit import njit
from ..models.nonlinear import C_U
from ..control.contract import law_command, law_has_update, law_update
from .closed_loop import (KERNEL_OPTIONS, O_X, RUN_NAMES, STATUS_INTERRUPTED, STATUS_NONFINITE,
                          STATUS_OK, STOP_CHECK_EVERY, Run, control_inputs, control_record,
                          divergence, run_end, run_init, run_start, run_views,
                          within_thresholds)
from .actuator import fin_update
from .lanes import LANES, fill_lane_table, lane_table, load_lanes, rk4_lanes, store_lanes
from .plant import N_STATE, R_COEF

# run_block gathers the lanes' fin angles into a 4-tuple, as lanes' tuple helpers are written.
assert LANES == 4, "run_block's tuple of the lanes' fin angles is written out for four lanes"

_RUN_TYPES = typing.get_type_hints(Run)
#: A lane's own loop variables, beside its :class:`~afsmc.sim.closed_loop.Run`: the time and
#: the step it ended at, the step's references from the first phase to the second (``z_ref``,
#: ``th_ref``), whether the lane is flying, its status, and whether the law's update is due
#: (its command ran at this step).
LANE_EXTRA = (("t_div", float), ("z_ref", float), ("th_ref", float), ("active", int),
              ("status", int), ("k_end", int), ("due", int))
#: The lanes' loop variables as one record per lane (a structured array of LANES records):
#: Run's slots, then LANE_EXTRA, each of its type (float64, or int64 for the counters and
#: flags, so that a step converts neither to float and back). Generated from the names: a
#: slot added to Run is a field here, read and written by name. One record per lane keeps a
#: lane's variables at one base address, as one float64 row did, with 26 fewer instructions
#: per scenario-step than two typed rows (BENCHMARKS.md, "Tenth pass").
LANE_DTYPE = np.dtype([(n, np.float64 if t is float else np.int64)
                       for n, t in [*((n, _RUN_TYPES[n]) for n in RUN_NAMES), *LANE_EXTRA]])


def lanes_workspace(work: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scratch arrays of :func:`run_lanes` (one set per thread).

    Parameters
    ----------
    work : ndarray
        A run's workspace (:func:`afsmc.sim.closed_loop.workspace`), the shape of each
        lane's.

    Returns
    -------
    (works, table, lanes) : tuple of ndarray
        The lanes' workspaces (LANES, size), the lane table
        (:func:`afsmc.sim.lanes.lane_table`), and the lanes' records (LANES,) of
        :data:`LANE_DTYPE`.
    """
    return (np.zeros((LANES,) + work.shape), lane_table(), np.zeros(LANES, dtype=LANE_DTYPE))


@njit(forceinline=True)
def _save_run(ln, lane, run):
    """A lane's :class:`Run` into its record."""
    r = ln[lane]
    r["u_cmd"], r["delta"], r["n_logged"] = run.u_cmd, run.delta, run.n_logged
    r["t_out"], r["e_out"], r["t_lost"] = run.t_out, run.e_out, run.t_lost
    r["k_law"] = run.k_law


@njit(forceinline=True)
def _load_run(ln, lane):
    """A lane's :class:`Run` from its record."""
    r = ln[lane]
    return Run(u_cmd=r["u_cmd"], delta=r["delta"], n_logged=r["n_logged"], t_out=r["t_out"],
               e_out=r["e_out"], t_lost=r["t_lost"], k_law=r["k_law"])


@njit(forceinline=True)
def _end_lane(ln, lane, status, t_div, k):
    """The lane stops flying: its status, and the time and step it ended at."""
    r = ln[lane]
    r["active"] = 0
    r["status"] = status
    r["t_div"] = t_div
    r["k_end"] = k


@njit(forceinline=True)
def _lanes_within(X, thresholds):
    """Whether every lane's state (X: (LANES, N_STATE)) is within the ``thresholds`` of
    :func:`afsmc.sim.closed_loop.within_thresholds`, so that :func:`divergence` is STATUS_OK
    for each: the block tested in one pass without branches (BENCHMARKS.md, "Seventh pass").
    A block with a lane beyond them (one that diverged, or an idle one) asks
    :func:`divergence` lane by lane."""
    w_max, q_max, theta_max, z_max, x_max = thresholds
    ok = True
    for lane in range(LANES):                 # written out: a loop over r measured slower
        ok &= ((abs(X[lane, 0]) <= w_max) & (abs(X[lane, 1]) <= q_max)
               & (abs(X[lane, 2]) <= theta_max) & (abs(X[lane, 3]) <= z_max)
               & (abs(X[lane, 4]) <= x_max))
    return ok


@njit(forceinline=True)
def run_block(first, last, plant, cp, state0, fin, sensors, seeds, mission, z_offset, x0,
              n_steps, dt, ratio, period, log_every, columns, t0, t1, limits, logs, metrics,
              status, t_div, n_logged, stop, works, table, ln):
    """Scenarios first..last (at most LANES) in lockstep: what :func:`run_one` computes for
    each, written into the outputs. ``works``, ``table``, ``ln`` (the lanes' records):
    :func:`lanes_workspace`."""
    fill_lane_table(table, plant.rows, first, last)
    X = works[:, O_X:O_X + N_STATE]           # the lanes' plant states, each its run's x
    for lane in range(LANES):
        i = min(first + lane, last)
        run_init(works[lane], x0[i], state0, mission, z_offset[i], plant, i)
        _save_run(ln, lane, run_start())
        ln[lane]["active"] = 1 if first + lane <= last else 0
        ln[lane]["status"], ln[lane]["t_div"], ln[lane]["k_end"] = STATUS_OK, -1.0, 0
        ln[lane]["due"] = 0
    x = load_lanes(X)
    thresholds = within_thresholds(limits)
    n_state = state0.shape[0]
    split = law_has_update(cp)                # a constant of the compiled kernel
    k = 0
    for k in range(n_steps + 1):
        t = k * dt
        stopped = k % STOP_CHECK_EVERY == 0 and stop[0] != 0     # once per step, all lanes
        for lane in range(LANES):             # 1. sensors, reference, the law's command
            if ln[lane]["active"] == 0:
                continue
            if stopped:
                _end_lane(ln, lane, STATUS_INTERRUPTED, t, k)
                continue
            # the lane's scenario (a flying lane is first + lane <= last: the padded ones
            # never fly) and its vectors, made per step: with the vectors at fixed offsets of
            # the lane's workspace (closed_loop.run_views) this is cheaper than picking them
            # from a per-lane tuple by the run-time lane (BENCHMARKS.md, "Eighth pass")
            i = first + lane
            iu = np.uint64(i)                 # unsigned: no fix-up for a negative index
            views = run_views(works[lane], n_state)
            z_ref, th_ref = control_inputs(k, i, sensors, seeds[iu], mission, z_offset[iu],
                                           plant.rows[iu, R_COEF + C_U], dt, views, limits)
            ln[lane]["z_ref"], ln[lane]["th_ref"] = z_ref, th_ref
            if k == ln[lane]["k_law"]:       # as closed_loop.control_sample
                ln[lane]["k_law"] += ratio
                u_cmd = law_command(cp, views.meas, z_ref, th_ref, period, views.state,
                                    views.info, views.scratch)
                ln[lane]["u_cmd"] = u_cmd
                if not math.isfinite(u_cmd):
                    _end_lane(ln, lane, STATUS_NONFINITE, t, k)
                elif split:
                    ln[lane]["due"] = 1
        flying = 0
        for lane in range(LANES):             # 2. the fins
            if ln[lane]["active"] != 0:
                ln[lane]["delta"] = fin_update(ln[lane]["delta"], ln[lane]["u_cmd"], dt,
                                                fin)
                flying += 1
        if flying == 0:
            break
        u = (ln[0]["delta"], ln[1]["delta"], ln[2]["delta"], ln[3]["delta"])
        x_next = rk4_lanes(t, dt, x, u, table)   # 3. the plants (stored after 4.)
        flying = 0
        for lane in range(LANES):             # 4. metrics, tracking, log of step k's state
            if ln[lane]["active"] == 0:
                continue
            views = run_views(works[lane], n_state)
            st, run = control_record(k, fin, dt, log_every, columns, t0, t1, limits, mission,
                                     logs[np.uint64(first + lane)], views, ln[lane]["z_ref"],
                                     ln[lane]["th_ref"], _load_run(ln, lane), sensors)
            _save_run(ln, lane, run)
            if st != STATUS_OK:
                _end_lane(ln, lane, st, t, k)
            elif k == n_steps:
                _end_lane(ln, lane, STATUS_OK, -1.0, k)
            else:
                flying += 1
        if flying == 0:         # (the updates of the block's last samples: no output reads them)
            break
        x = x_next
        store_lanes(X, x)
        if split:                             # 5. the laws' updates
            for lane in range(LANES):
                if ln[lane]["due"] != 0:
                    ln[lane]["due"] = 0
                    views = run_views(works[lane], n_state)
                    law_update(cp, ln[lane]["u_cmd"], period, views.state, views.scratch)
        if not _lanes_within(X, thresholds):
            for lane in range(LANES):
                if ln[lane]["active"] != 0:
                    st = divergence(X[lane], limits)
                    if st != STATUS_OK:
                        _end_lane(ln, lane, st, t + dt, k)
    for lane in range(last - first + 1):
        i = first + lane
        views = run_views(works[lane], state0.shape[0])
        st, td = run_end(ln[lane]["status"], ln[lane]["t_div"], _load_run(ln, lane),
                         ln[lane]["k_end"], dt, views, metrics[i], sensors)
        status[i] = st
        t_div[i] = td
        n_logged[i] = ln[lane]["n_logged"]


@njit(vectorise=True, **KERNEL_OPTIONS)
def run_lanes(lo, hi, plant, cp, state0, fin, sensors, seeds, mission, z_offset, x0, n_steps,
              dt, ratio, period, log_every, columns, t0, t1, limits, logs, metrics, status,
              t_div, n_logged, stop, works, table, ln):
    """:func:`afsmc.sim.closed_loop.run_batch` for a batch whose plant the lanes cover
    (:func:`afsmc.sim.lanes.lanes_apply`): scenarios lo..hi-1 in blocks of LANES
    (:func:`run_block`). Compiled with the SLP vectoriser (:func:`afsmc.jit.njit`), once per
    (controller parameter type, log dtype)."""
    for first in range(lo, hi, LANES):
        run_block(first, min(first + LANES, hi) - 1, plant, cp, state0, fin, sensors, seeds,
                  mission, z_offset, x0, n_steps, dt, ratio, period, log_every, columns, t0,
                  t1, limits, logs, metrics, status, t_div, n_logged, stop, works, table, ln)


__all__ = ["LANES", "lanes_workspace", "run_block", "run_lanes"]
