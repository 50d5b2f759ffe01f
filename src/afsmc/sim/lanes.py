"""The linear plant (eq. (5)) advanced for ``LANES`` scenarios at once, in lockstep.

A block of scenarios of one batch shares the integration step and the time, so the same
operations run on every scenario of the block: written on 4-tuples (one value per scenario,
a *lane*), they become single AVX2 instructions when the kernel is compiled with LLVM's
straight-line (SLP) vectoriser (``afsmc.jit.njit(vectorise=True)``). Each lane computes what
:func:`afsmc.sim.plant.rk4_advance` computes for its scenario, the same operations in the same
order, so the two agree bit for bit (tested): the scalar step is the reference, this is its
vector form for the case it covers, the linear plant without external loads or waves
(:func:`lanes_apply`).

The block's coefficients are copied, transposed, into a *lane table* once per block
(:func:`fill_lane_table`): row ``r`` of the table holds coefficient ``r`` of the scenario row
(:mod:`afsmc.sim.plant`'s ``R_*`` layout) for each lane, so that a coefficient of four lanes is
one contiguous load. Below the coefficients, the table carries the sinusoids of time of each
lane from one step to the next, as the plant cache does for one scenario
(:func:`afsmc.sim.plant.carried_sines`): cos and sin of Delta A(t)'s and n(t)'s phases, and of
the half-step turn.
"""
from __future__ import annotations

import numpy as np

from ..jit import njit
from ..models.nonlinear import C_U
from .plant import (N_STATE, PLANT_LINEAR, R_A, R_B, R_COEF, R_DA_SIN, R_LOADS_ON, R_N,
                    R_N_AMP, R_N_CONST, RK4_A, RK4_B_SUM, ROW_SIZE, rk4_new_time, rk4_weight,
                    SINE_DA, SINE_N, sine_omegas, sine_start, sines_carry_on)

#: Scenarios advanced together: four float64 lanes fill one AVX2 register (the tuple helpers
#: below, ``_lane``, ``_add``, ``_mul``..., are written out for four).
LANES = 4
# The lane table's rows below the coefficients: cos, sin of the carried phase and of the
# half-step turn, of Delta A(t) (LT_A*) and of n(t) (LT_N*), per lane.
LT_A_COS, LT_A_SIN, LT_A_ROT_COS, LT_A_ROT_SIN = ROW_SIZE, ROW_SIZE + 1, ROW_SIZE + 2, \
    ROW_SIZE + 3
LT_N_COS, LT_N_SIN, LT_N_ROT_COS, LT_N_ROT_SIN = ROW_SIZE + 4, ROW_SIZE + 5, ROW_SIZE + 6, \
    ROW_SIZE + 7
# ... and, in lane 0, the time the next step is expected at, its step and the steps since the
# last direct evaluation (shared by the lanes: they advance together).
LT_T, LT_DT, LT_COUNT = ROW_SIZE + 8, ROW_SIZE + 9, ROW_SIZE + 10
LT_ROWS = ROW_SIZE + 11


def lane_table() -> np.ndarray:
    """An empty lane table (one per thread; filled per block by :func:`fill_lane_table`)."""
    return np.zeros((LT_ROWS, LANES))


def lanes_apply(batch) -> bool:
    """Whether a batch's scenarios can be advanced in lanes: the linear plant (eq. (5)), no
    waves, and no scenario with external loads (``R_LOADS_ON``): what :func:`rk4_lanes`
    computes."""
    return (getattr(batch, "kind", None) == PLANT_LINEAR and batch.waves is None
            and not np.any(batch.rows[:, R_LOADS_ON]))


@njit(forceinline=True)
def fill_lane_table(table, rows, first, last):
    """Copy, transposed, the rows of scenarios first, first + 1, ... into the table's lanes;
    a lane beyond ``last`` repeats scenario ``last`` (its results are not used)."""
    for lane in range(LANES):
        i = min(first + lane, last)
        for r in range(ROW_SIZE):
            table[r, lane] = rows[i, r]
    table[LT_COUNT, 0] = 0.0


@njit(forceinline=True)
def _lane(table, r):
    """Row r of the table: one value per lane."""
    return table[r, 0], table[r, 1], table[r, 2], table[r, 3]


@njit(forceinline=True)
def _start_lane_sine(table, lane, omega, on, t, dt, o):
    """The carried sinusoid at rows o.. of ``lane`` evaluated directly at t
    (:func:`afsmc.sim.plant.sine_start`, as the plant cache does)."""
    table[o, lane], table[o + 1, lane], table[o + 2, lane], table[o + 3, lane] = \
        sine_start(omega, on, t, dt)


@njit(forceinline=True)
def start_lane_sines(table, t, dt):
    """Evaluate every lane's sinusoids of time directly at t (where the plant cache would:
    the first step of a run and every RESYNC-th)."""
    for lane in range(LANES):
        omegas = sine_omegas(table[:, lane])          # the lane's column is its scenario row
        _start_lane_sine(table, lane, omegas[SINE_DA][0], omegas[SINE_DA][1], t, dt, LT_A_COS)
        _start_lane_sine(table, lane, omegas[SINE_N][0], omegas[SINE_N][1], t, dt, LT_N_COS)


@njit(forceinline=True)
def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]


@njit(forceinline=True)
def _mul(a, b):
    return a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]


@njit(forceinline=True)
def _sub(a, b):
    return a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]


@njit(forceinline=True)
def _scale(c, a):
    """c a: a scalar times every lane."""
    return c * a[0], c * a[1], c * a[2], c * a[3]


@njit(forceinline=True)
def _turn(c, s, rc, rs):
    """(cos, sin) of the phase turned through the half step, as
    :func:`afsmc.sim.plant._turn_half_step` turns it. That function skips a sinusoid whose
    turn has sine 0 (off, or omega 0); here every lane turns, which leaves such a sinusoid at
    cos 1, sin 0 to the last bit for t >= 0 (the kernels' times), so the two agree."""
    return _sub(_mul(c, rc), _mul(s, rs)), _add(_mul(s, rc), _mul(c, rs))


@njit(forceinline=True)
def _eq5_lanes_row(table, r, bu, nd, sa, x):
    """Row r of eq. (5) in every lane, summed as :func:`afsmc.sim.plant._eq5_row` sums it."""
    a, da = R_A + 4 * r, R_DA_SIN + 4 * r
    acc = _add(bu, nd)
    for c in range(4):
        acc = _add(acc, _mul(_add(_lane(table, a + c), _mul(_lane(table, da + c), sa)), x[c]))
    return acc


@njit(forceinline=True)
def _eq5_lanes(table, u, s_a, s_n, x):
    """x' of eq. (5) in every lane (no loads): x a 5-tuple of lanes, u the lanes' fin angles,
    s_a, s_n the lanes' sin(omega_a t), sin(omega_n t)."""
    n_const, n_amp = _lane(table, R_N_CONST), _lane(table, R_N_AMP)
    nd_term = _add(n_const, _mul(n_amp, s_n))
    d = (nd_term[0] if n_amp[0] != 0.0 else n_const[0],
         nd_term[1] if n_amp[1] != 0.0 else n_const[1],
         nd_term[2] if n_amp[2] != 0.0 else n_const[2],
         nd_term[3] if n_amp[3] != 0.0 else n_const[3])
    r0 = np.int64(0)      # not literal row numbers: each literal would compile the row again
    rows = (_eq5_lanes_row(table, r0, _mul(_lane(table, R_B), u), _mul(_lane(table, R_N), d),
                           s_a, x),
            _eq5_lanes_row(table, r0 + 1, _mul(_lane(table, R_B + 1), u),
                           _mul(_lane(table, R_N + 1), d), s_a, x),
            _eq5_lanes_row(table, r0 + 2, _mul(_lane(table, R_B + 2), u),
                           _mul(_lane(table, R_N + 2), d), s_a, x),
            _eq5_lanes_row(table, r0 + 3, _mul(_lane(table, R_B + 3), u),
                           _mul(_lane(table, R_N + 3), d), s_a, x))
    return rows[0], rows[1], rows[2], rows[3], _lane(table, R_COEF + C_U)


@njit(forceinline=True)
def _axpy(x, a, k):
    """x + a k of two 5-tuples of lanes (a scalar)."""
    return (_add(x[0], _scale(a, k[0])), _add(x[1], _scale(a, k[1])),
            _add(x[2], _scale(a, k[2])), _add(x[3], _scale(a, k[3])),
            _add(x[4], _scale(a, k[4])))


@njit(forceinline=True)
def rk4_lanes(t, dt, x, u, table):
    """One RK4 step of every lane with its fin angle u held: :func:`rk4_advance`'s step for
    the linear plant without loads, in lanes. x: a 5-tuple of lanes; returns the new one.
    The sinusoids of time are carried from the last step, or evaluated directly when and
    as :func:`afsmc.sim.plant.carried_sines` would (the first step after
    :func:`fill_lane_table`, every RESYNC-th, and when t or dt is not the one expected:
    :func:`afsmc.sim.plant.sines_carry_on`)."""
    count = table[LT_COUNT, 0]
    if not sines_carry_on(count, table[LT_DT, 0], table[LT_T, 0], t, dt):
        start_lane_sines(table, t, dt)
        count = 0.0
    table[LT_T, 0], table[LT_DT, 0], table[LT_COUNT, 0] = t + dt, dt, count + 1.0
    ca, sa = _lane(table, LT_A_COS), _lane(table, LT_A_SIN)
    rca, rsa = _lane(table, LT_A_ROT_COS), _lane(table, LT_A_ROT_SIN)
    cn, sn = _lane(table, LT_N_COS), _lane(table, LT_N_SIN)
    rcn, rsn = _lane(table, LT_N_ROT_COS), _lane(table, LT_N_ROT_SIN)
    x0 = x
    stage_x = x0
    total = x0
    for stage in range(4):
        if rk4_new_time(stage):                # the next distinct stage time
            ca, sa = _turn(ca, sa, rca, rsa)
            cn, sn = _turn(cn, sn, rcn, rsn)
        k = _eq5_lanes(table, u, sa, sn, stage_x)
        if stage == 0:
            total = k
        else:
            total = _axpy(total, rk4_weight(stage), k)
        if stage < 3:
            stage_x = _axpy(x0, RK4_A[stage] * dt, k)
    for lane in range(LANES):
        table[LT_A_COS, lane], table[LT_A_SIN, lane] = ca[lane], sa[lane]
        table[LT_N_COS, lane], table[LT_N_SIN, lane] = cn[lane], sn[lane]
    return _axpy(x0, dt / RK4_B_SUM, total)


@njit(forceinline=True)
def load_lanes(X):
    """The lanes' states from X (LANES, N_STATE) as a 5-tuple of lanes."""
    return (_col(X, 0), _col(X, 1), _col(X, 2), _col(X, 3), _col(X, 4))


@njit(forceinline=True)
def _col(X, r):
    return X[0, r], X[1, r], X[2, r], X[3, r]


@njit(forceinline=True)
def store_lanes(X, x):
    """Write a 5-tuple of lanes back into X (LANES, N_STATE)."""
    for r in range(N_STATE):
        for lane in range(LANES):
            X[lane, r] = x[r][lane]
