"""Plants as stateless compiled functions of (t, x, u, params), batched, and RK4.

State x = [w, q, theta, z, x_n] (5,). Two plants:

* ``PLANT_LINEAR``: eq. (5) of Chen et al. on [w, q, theta, z] (x_n' = U), plus external loads
  through R^-1 (eq. (3)) and the vertical current in z';
* ``PLANT_NONLINEAR``: :mod:`afsmc.models.nonlinear`.

A batch holds, per scenario, one row of floats (the layout ``R_*`` below: A + dA_const,
dA_sin, B + dB, N, the n(t) and dA(t) parameters, the loads, the coefficient vector) and the
wave components. One packed row per scenario, rather than a tuple of many arrays, keeps the
compiled calls cheap: every array passed costs a reference-count update.
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple, Sequence

import numpy as np
from ..jit import njit

from ..models import LinearModel, Uncertainty, linear_model
from ..models.environment import (WAVE_CACHE_ROWS, WC_POINT, WP_COUNT, Disturbance, wave_cache,
                                  wave_loads, wave_loads_cached)
from ..models.series import RESYNC
from ..models.nonlinear import (C_IYY, C_M, C_MQD, C_MWD, C_U, C_ZQD, C_ZWD, N_COEF,
                                coefficient_vector, nonlinear_rhs)
from ..params import VehicleParams
from .plant_contract import PlantFunctions, register_plant
from .status import divergence

PLANT_LINEAR, PLANT_NONLINEAR = 0, 1
N_STATE = 5


class PlantKind(enum.IntEnum):
    """Which plant a batch flies (module docstring): ``LINEAR``, eq. (5) of Chen et al. with
    the external loads through R^-1 (eq. (3)), or ``NONLINEAR``, the model of
    :mod:`afsmc.models.nonlinear`."""

    LINEAR = PLANT_LINEAR
    NONLINEAR = PLANT_NONLINEAR


# layout of a scenario row
R_A, R_DA_SIN, R_B, R_N = 0, 16, 32, 36
R_OMEGA_A, R_N_CONST, R_N_AMP, R_OMEGA_N, R_DA_SIN_ON = 40, 41, 42, 43, 44
R_LOADS = 45          # Z0, Z_amp, Z_omega, M0, M_amp, M_omega, v_current
R_HALF_MASS, R_HULL = 52, 53
R_LOADS_ON = 54       # 1.0 when the scenario has any external load (force, moment, current, waves)
R_COEF = 55
ROW_SIZE = R_COEF + N_COEF


class PlantBatch(NamedTuple):
    """n scenarios: ``rows`` (n, ROW_SIZE), and ``waves`` (4, n, K: amplitude, omega, k,
    phase) or None when no scenario of the batch has wave components. Whether there are waves
    is part of the batch's *type*, so that the kernel numba compiles for a batch without them
    holds no wave sum (a first compile of the paper's kernels is that much shorter); the plant
    kind is a value, so one kernel flies both plants (the paper's figures need both).

    Built by :func:`plant_batch` (or :func:`linear_batch`).

    Parameters
    ----------
    kind : int
        The plant, a :class:`PlantKind` value (PLANT_LINEAR 0, PLANT_NONLINEAR 1).
    rows : ndarray (n, ROW_SIZE)
        One packed row of floats per scenario (the layout ``R_*``: A + dA_const, dA_sin,
        B + dB, N, the n(t) and dA(t) parameters, the loads, the coefficient vector).
    waves : ndarray (4, n, K) or None
        Per scenario, its wave components' amplitude (m), omega (rad/s), wave number k
        (rad/m) and phase (rad), zero-padded to the batch's most components K; None when no
        scenario has waves.
    """

    kind: int
    rows: np.ndarray
    waves: np.ndarray | None


def _row(model: LinearModel, params: VehicleParams, u: Uncertainty, d: Disturbance) -> np.ndarray:
    row = np.zeros(ROW_SIZE)
    row[R_A:R_A + 16] = (model.A + u.dA_const).ravel()
    row[R_DA_SIN:R_DA_SIN + 16] = u.dA_sin.ravel()
    row[R_B:R_B + 4] = model.B + u.dB
    row[R_N:R_N + 4] = u.N
    row[R_OMEGA_A:R_DA_SIN_ON + 1] = [u.omega_a, u.n_const, u.n_amp, u.omega_n,
                                      float(np.any(u.dA_sin))]
    row[R_LOADS:R_LOADS + 7] = [d.heave_force, d.heave_force_amp, d.heave_force_omega,
                                d.pitch_moment, d.pitch_moment_amp, d.pitch_moment_omega,
                                d.vertical_current]
    row[R_HALF_MASS] = 0.5 * (params.buoyancy / 9.81 - params.Z_wdot)
    row[R_HULL] = d.hull_length
    row[R_LOADS_ON] = float(has_loads(d))
    row[R_COEF:] = coefficient_vector(params, model.U)
    return row


def has_loads(d: Disturbance) -> bool:
    """Whether the disturbance ``d`` puts any load on the plant: a heave force or pitch
    moment (constant or sinusoidal), a vertical current, or waves. A scenario without loads
    skips :func:`external_loads` (its zeros) in every right-hand side evaluation."""
    return bool(d.heave_force != 0.0 or d.heave_force_amp != 0.0 or d.pitch_moment != 0.0
                or d.pitch_moment_amp != 0.0 or d.vertical_current != 0.0 or d.waves.Hs > 0)


#: Stream number of the wave phases in a scenario's seed sequence (sensor noise uses the
#: counter-based generator of :mod:`afsmc.sim.sensors`, keyed by the same seed).
WAVE_STREAM = 1


def wave_generator(seed: int) -> np.random.Generator:
    """The generator of a scenario's wave phases: a function of its seed alone."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(WAVE_STREAM,)))


def plant_batch(kind: PlantKind, params: Sequence[VehicleParams], U: float,
                uncertainties: Sequence[Uncertainty], disturbances: Sequence[Disturbance],
                seeds: Sequence[int] | None = None) -> PlantBatch:
    """Stack n scenarios. ``params[i]`` may differ per scenario (parametric uncertainty);
    scenario i's wave phases are drawn from :func:`wave_generator` of ``seeds[i]`` (required
    when a scenario has waves), so they do not depend on the rest of the batch.

    Parameters
    ----------
    kind : PlantKind
        The plant the batch flies, linear (eq. (5)) or nonlinear.
    params : sequence of VehicleParams
        One per scenario (n = ``len(params)``): the linear plant's A, B are those of
        :func:`afsmc.models.linear_model` (eq. (4)) of each distinct set at speed ``U``; the
        nonlinear plant reads the set's coefficients.
    U : float
        Surge speed through the water (m/s), the same for every scenario.
    uncertainties : sequence of Uncertainty
        One per scenario: Delta A(t), Delta B and the disturbance N n(t) of eq. (5) (read by
        the linear plant; the nonlinear plant does not use them).
    disturbances : sequence of Disturbance
        One per scenario: external heave force and pitch moment (N, N m), vertical current
        (m/s) and waves, on either plant.
    seeds : sequence of int or None
        One per scenario, the seed of its wave phases; None when no scenario has waves.

    Returns
    -------
    PlantBatch
        The n scenarios' rows, and their wave components (None when none has waves).

    Raises
    ------
    ValueError
        If a scenario has waves and ``seeds`` is None.
    """
    n = len(params)
    models: dict[int, LinearModel] = {}          # one linear model per distinct parameter set
    for p in params:
        if id(p) not in models:
            models[id(p)] = linear_model(p, U)
    rows = np.array([_row(models[id(p)], p, u, d)
                     for p, u, d in zip(params, uncertainties, disturbances)]).reshape(n, ROW_SIZE)
    waves = []
    for i, d in enumerate(disturbances):
        if d.waves.Hs > 0 and seeds is None:
            raise ValueError("waves need per-scenario seeds")
        waves.append(d.waves.sample(wave_generator(seeds[i])) if d.waves.Hs > 0
                     else (np.zeros(0),) * 4)
    K = max((len(w[0]) for w in waves), default=0)
    if K == 0:
        return PlantBatch(int(kind), rows, None)
    wave = np.zeros((4, n, K))
    for i, w in enumerate(waves):
        for j in range(4):
            wave[j, i, : len(w[j])] = w[j]
    return PlantBatch(int(kind), rows, wave)


def linear_batch(model: LinearModel, uncertainties: Sequence[Uncertainty]) -> PlantBatch:
    """Eq. (5) for n scenarios sharing one nominal model, no external loads.

    Parameters
    ----------
    model : LinearModel
        The nominal model (its ``params`` and speed ``U``), eq. (4).
    uncertainties : sequence of Uncertainty
        One per scenario (n = ``len(uncertainties)``): Delta A(t), Delta B and N n(t) of
        eq. (5).

    Returns
    -------
    PlantBatch
        A linear-plant batch (:func:`plant_batch`) without loads or waves.
    """
    n = len(uncertainties)
    return plant_batch(PlantKind.LINEAR, [model.params] * n, model.U, uncertainties,
                       [Disturbance()] * n)


#: "No plant cache": the waves are summed directly (numba compiles the functions given it
#: without the cached path).
NO_PLANT_CACHE = None


#: The classical RK4 tableau (Butcher), the one place it is written: stage times t + c dt,
#: the weights a that form the next stage's state x + a dt k, and the final weights as
#: integers b over their sum, x + dt / sum(b) (k1 + 2 k2 + 2 k3 + k4), summed as written.
RK4_C = (0.0, 0.5, 0.5, 1.0)
RK4_A = (0.5, 0.5, 1.0)
RK4_B = (1.0, 2.0, 2.0, 1.0)
RK4_B_SUM = sum(RK4_B)
#: Derived from RK4_C: the distinct stage times (t, t + dt/2, t + dt; the sinusoids of time
#: are evaluated once at each).
RK4_TIMES = tuple(sorted(set(RK4_C)))
# The carried sinusoids (carried_sines, the lanes) reach t + dt by equal turns of RK4_TIMES[1]
# dt: they hold only for stage times spaced evenly, as the classical tableau's are.
assert RK4_TIMES == (0.0, RK4_TIMES[1], 2 * RK4_TIMES[1]) and RK4_TIMES[2] == 1.0


# The stage loop's three questions, as branch-free expressions of the stage number: an index
# into the tableau's tuples by the run-time stage costs a switch per stage (54 instructions a
# lockstep scenario-step; BENCHMARKS.md, "Tenth pass"). _check_rk4_stages() holds each to the
# tableau at import, so the tableau stays the one place the method is written.
@njit(forceinline=True)
def rk4_weight(stage):
    """RK4_B[stage] of a stage after the first (1, 2 or 3)."""
    return 1.0 if stage == 3 else 2.0


@njit(forceinline=True)
def rk4_new_time(stage):
    """Whether stage's time RK4_C[stage] differs from the stage before's."""
    return stage == 1 or stage == 3


@njit(forceinline=True)
def rk4_time_index(stage):
    """Which of RK4_TIMES stage reads."""
    return 0 if stage == 0 else (2 if stage == 3 else 1)


def _check_rk4_stages() -> None:
    """The three stage functions agree with the tableau (RK4_B, RK4_C, RK4_TIMES)."""
    py = [getattr(f, "py_func", f) for f in (rk4_weight, rk4_new_time, rk4_time_index)]
    weight, new_time, time_index = py
    assert all(weight(j) == RK4_B[j] for j in range(1, len(RK4_B)))
    assert all(new_time(j) == (RK4_C[j] != RK4_C[j - 1]) for j in range(1, len(RK4_C)))
    assert not new_time(0)
    assert all(RK4_TIMES[time_index(j)] == RK4_C[j] for j in range(len(RK4_C)))


_check_rk4_stages()


# The sinusoids of time of a scenario row, in the order of time_sines: Delta A(t), n(t), the
# heave force and the pitch moment.
(SINE_DA, SINE_N, SINE_Z, SINE_M) = range(4)
N_SINES = 4
# The plant cache's last row (after the wave cache's): per sinusoid, cos and sin of its phase
# at the next step's time and cos, sin of the phase it turns through in half a step; then that
# time, the step and the steps since the last direct evaluation.
PC_SINES = WAVE_CACHE_ROWS
(PS_COS, PS_SIN, PS_ROT_COS, PS_ROT_SIN) = range(4)
PS_SIZE = 4
PS_T, PS_DT, PS_COUNT = PS_SIZE * N_SINES, PS_SIZE * N_SINES + 1, PS_SIZE * N_SINES + 2


def plant_cache(batch: PlantBatch) -> np.ndarray:
    """An empty plant cache for one thread running scenarios of ``batch`` (one run after
    another, each starting with :func:`reset_plant_cache`): the wave components' phases and
    decays, carried from one evaluation to the next
    (:func:`afsmc.models.environment.wave_loads_cached`), and the phases of the sinusoids of
    time, carried from one step to the next (:func:`carried_sines`). It changes how they are
    computed (a fraction of the calls to the math library), not what they are: to about 1e-13
    (tested)."""
    waves = wave_cache(0 if batch.waves is None else batch.waves.shape[2])
    out = np.zeros((PC_SINES + 1, max(waves.shape[1], PS_COUNT + 1)))
    out[:PC_SINES, :waves.shape[1]] = waves
    return out


@njit(forceinline=True)
def reset_plant_cache(cache):
    """Empty ``cache`` (its next evaluations are direct), at the start of a run."""
    cache[WC_POINT, WP_COUNT] = 0.0
    cache[PC_SINES, PS_COUNT] = 0.0


@njit(forceinline=True)
def sine_omegas(row):
    """(omega, on) of each sinusoid of time of the row, in the order of :func:`time_sines`."""
    L = R_LOADS
    return ((row[R_OMEGA_A], row[R_DA_SIN_ON] != 0.0), (row[R_OMEGA_N], row[R_N_AMP] != 0.0),
            (row[L + 2], row[L + 1] != 0.0), (row[L + 5], row[L + 4] != 0.0))


@njit(forceinline=True)
def time_sines(t, row):
    """sin(omega t) of each sinusoid of time of the scenario row, 0 where it is off:
    Delta A(t) = dA_const + dA_sin sin(omega_a t) and n(t) = n_const + n_amp sin(omega_n t)
    (eq. (5)), the heave force and pitch moment Z_amp sin(omega_Z t), M_amp sin(omega_M t)."""
    (wa, a_on), (wn, n_on), (wz, z_on), (wm, m_on) = sine_omegas(row)
    return (math.sin(wa * t) if a_on else 0.0, math.sin(wn * t) if n_on else 0.0,
            math.sin(wz * t) if z_on else 0.0, math.sin(wm * t) if m_on else 0.0)


@njit(forceinline=True)
def sine_start(omega, on, t, dt):
    """(cos, sin) of a sinusoid's phase omega t, evaluated directly, and of the turn
    omega dt / 2 it makes in half a step (RK4_TIMES[1]); a sinusoid that is off: (1, 0, 1, 0),
    no turn."""
    if on:
        return (math.cos(omega * t), math.sin(omega * t), math.cos(RK4_TIMES[1] * omega * dt),
                math.sin(RK4_TIMES[1] * omega * dt))
    return 1.0, 0.0, 1.0, 0.0


@njit(forceinline=True)
def sines_carry_on(count, cached_dt, cached_t, t, dt):
    """Whether carried sinusoids may be turned on from the last step to the step at t of
    length dt: ``count`` steps since they were last evaluated directly (0: never), fewer than
    RESYNC (so that the rounding of the turns cannot accumulate), and the step the last one
    said comes next (``cached_t``, ``cached_dt``). One branch, not four."""
    return ((count > 0.0) & (count < RESYNC) & (cached_dt == dt)
            & (abs(t - cached_t) <= 1e-9 * dt))


@njit(forceinline=True)
def _start_sine(sr, j, omega, on, t, dt):
    """Sinusoid j of the cache row ``sr`` evaluated directly at t (:func:`sine_start`)."""
    o = PS_SIZE * j
    sr[o + PS_COS], sr[o + PS_SIN], sr[o + PS_ROT_COS], sr[o + PS_ROT_SIN] = \
        sine_start(omega, on, t, dt)


@njit(forceinline=True)
def _turn_half_step(sr):
    """Turn every carried phase of the cache row ``sr`` through half a step
    (cos(a + b) = cos a cos b - sin a sin b, sin(a + b) = sin a cos b + cos a sin b);
    returns the new sines. A sinusoid whose half-step turn has sine 0 (one that is off, or
    of omega 0) is left as it is, at cos 1 and sin 0: turning it would change no bit (for
    t >= 0), and skipping the turns of the sinusoids a scenario does not have is about 5 %
    of the paper's SMC step."""
    for j in range(N_SINES):
        o = PS_SIZE * j
        rs = sr[o + PS_ROT_SIN]
        if rs != 0.0:
            c, s = sr[o + PS_COS], sr[o + PS_SIN]
            rc = sr[o + PS_ROT_COS]
            sr[o + PS_COS], sr[o + PS_SIN] = c * rc - s * rs, s * rc + c * rs
    return _carried(sr)


@njit(forceinline=True)
def _carried(sr):
    """The carried sines of the cache row ``sr``, in the order of :func:`time_sines`."""
    return (sr[PS_SIZE * SINE_DA + PS_SIN], sr[PS_SIZE * SINE_N + PS_SIN],
            sr[PS_SIZE * SINE_Z + PS_SIN], sr[PS_SIZE * SINE_M + PS_SIN])


@njit(forceinline=True)
def carried_sines(t, dt, row, cache):
    """:func:`time_sines` at t, t + dt/2 and t + dt (the RK4 stage times), by way of
    ``cache``: each sinusoid's cos and sin at t are carried from the last step and turned
    through omega dt/2 twice (cos and sin of omega dt/2 computed once), so that a step costs
    no call to the math library. Evaluated directly at the first step of a run, every
    RESYNC-th step (so that the rounding of the turns cannot accumulate), and whenever t or
    dt is not the one the cache expects. Agrees with :func:`time_sines` to better than 1e-13
    (tested)."""
    sr = cache[PC_SINES]
    count = sr[PS_COUNT]
    if not sines_carry_on(count, sr[PS_DT], sr[PS_T], t, dt):
        omegas = sine_omegas(row)
        for j in range(N_SINES):     # a loop: four calls with constants compile four times
            _start_sine(sr, j, omegas[j][0], omegas[j][1], t, dt)
        count = 0.0
    s0 = _carried(sr)
    s_half = _turn_half_step(sr)
    s_end = _turn_half_step(sr)
    sr[PS_T], sr[PS_DT], sr[PS_COUNT] = t + dt, dt, count + 1.0
    return s0, s_half, s_end


@njit(forceinline=True)
def external_loads(t, x_n, z, row, waves, i, cache, sines):
    """Heave force and pitch moment from the loads and the waves (at the vehicle's position
    x_n and depth z), and the vertical current. ``sines``: :func:`time_sines` at t; the waves
    by way of ``cache`` (:func:`plant_cache`), or directly (:data:`NO_PLANT_CACHE`)."""
    L = R_LOADS
    z_ext = row[L]
    if row[L + 1] != 0.0:
        z_ext += row[L + 1] * sines[SINE_Z]
    m_ext = row[L + 3]
    if row[L + 4] != 0.0:
        m_ext += row[L + 4] * sines[SINE_M]
    if waves is not None:
        if cache is None:
            zw, mw = wave_loads(t, x_n, z, waves, i, row[R_HALF_MASS], row[R_HULL])
        else:
            zw, mw = wave_loads_cached(t, x_n, z, waves, i, row[R_HALF_MASS], row[R_HULL], cache)
        z_ext += zw
        m_ext += mw
    return z_ext, m_ext, row[L + 6]


@njit(forceinline=True)
def linear_plant_rhs(t, x, u, row, waves, i, dx):
    """Eq. (5) for one scenario, its waves summed directly: :func:`linear_rhs`.

    Compiled (numba); writes dx and returns nothing.

    Parameters
    ----------
    t : float
        Time (s): the sinusoids of Delta A(t), n(t) and the loads are evaluated at it.
    x : ndarray (5,)
        The state [w, q, theta, z, x_n] (m/s, rad/s, rad, m, m).
    u : float
        The stern-plane angle (rad).
    row : ndarray (ROW_SIZE,)
        The scenario's row of a :class:`PlantBatch` (``rows[i]``).
    waves : ndarray (4, n, K) or None
        The batch's wave components (``PlantBatch.waves``).
    i : int
        The scenario's index in ``waves``.
    dx : ndarray (5,)
        Written with x'.
    """
    linear_rhs(t, x, u, row, waves, i, dx, NO_PLANT_CACHE, time_sines(t, row))


@njit(forceinline=True)
def linear_rhs(t, x, u, row, waves, i, dx, cache, sines):
    """Eq. (5) for one scenario, written into dx (5,): :func:`linear_derivative` of the state
    vector x."""
    dx[0], dx[1], dx[2], dx[3], dx[4] = linear_derivative(
        t, (x[0], x[1], x[2], x[3], x[4]), u, row, waves, i, cache, sines)


@njit(forceinline=True)
def _eq5_row(row, r, sa, d, u, x):
    """Row r of eq. (5): (B + dB)_r u + N_r n(t) + sum_c (A + dA_const + dA_sin sa)_rc x_c,
    summed in that order (sa = sin(omega_a t), d = n(t))."""
    a, da = R_A + 4 * r, R_DA_SIN + 4 * r
    return (row[R_B + r] * u + row[R_N + r] * d + (row[a] + row[da] * sa) * x[0]
            + (row[a + 1] + row[da + 1] * sa) * x[1] + (row[a + 2] + row[da + 2] * sa) * x[2]
            + (row[a + 3] + row[da + 3] * sa) * x[3])


@njit(forceinline=True)
def linear_derivative(t, x, u, row, waves, i, cache, sines):
    """Eq. (5) for one scenario (its parameter row; wave components waves[:, i], or None):
    x' = (A + dA(t)) x + (B + dB) u + N n(t), plus R^-1 [Z, M] of the external loads
    (eq. (3)) and the current in z' (only when the scenario has loads, ``row[R_LOADS_ON]``:
    without, they would add zeros; the one bit that can change is the sign of a z' of
    exactly -0, which adding the zero current made +0), and x_n' = U; x and the result are
    5-tuples [w, q, theta, z, x_n] (values, not arrays: the RK4 step keeps them in
    registers).
    ``cache``, ``sines``: see :func:`external_loads`."""
    d = row[R_N_CONST]
    if row[R_N_AMP] != 0.0:
        d += row[R_N_AMP] * sines[SINE_N]
    sa = sines[SINE_DA]
    r0 = np.int64(0)      # not literal row numbers: each literal would compile _eq5_row again
    f0, f1 = _eq5_row(row, r0, sa, d, u, x), _eq5_row(row, r0 + 1, sa, d, u, x)
    f2, f3 = _eq5_row(row, r0 + 2, sa, d, u, x), _eq5_row(row, r0 + 3, sa, d, u, x)
    if row[R_LOADS_ON] != 0.0:        # skipping zeros: about 20 % of the linear step
        z_ext, m_ext, v_c = external_loads(t, x[4], x[3], row, waves, i, cache, sines)
        if z_ext != 0.0 or m_ext != 0.0:
            o = R_COEF
            r11, r12 = row[o + C_M] - row[o + C_ZWD], -row[o + C_ZQD]
            r21, r22 = -row[o + C_MWD], row[o + C_IYY] - row[o + C_MQD]
            det = r11 * r22 - r12 * r21
            f0 += (r22 * z_ext - r12 * m_ext) / det
            f1 += (-r21 * z_ext + r11 * m_ext) / det
        f3 += v_c
    return f0, f1, f2, f3, row[R_COEF + C_U]


@njit(forceinline=True)
def plant_derivative(t, x, u, kind, row, waves, i, cache, sines, xs, dx):
    """x' of one scenario (linear or nonlinear plant) at the state x (a 5-tuple), as a
    5-tuple: a function of (t, x, u) and the scenario's parameters (row = rows[i],
    waves[:, i], or None); ``sines``: its sinusoids of time at t (:func:`time_sines`);
    ``cache`` (:func:`plant_cache`, or :data:`NO_PLANT_CACHE`) changes how its wave sum is
    computed, not what it is. ``xs``, ``dx``: scratch vectors (5,) for the nonlinear plant,
    whose right-hand side works on arrays."""
    if kind == PLANT_LINEAR:
        return linear_derivative(t, x, u, row, waves, i, cache, sines)
    for r in range(N_STATE):
        xs[r] = x[r]
    L = R_LOADS          # without loads: what external_loads returns then, signed zeros too
    z_ext, m_ext, v_c = row[L], row[L + 3], row[L + 6]
    if row[R_LOADS_ON] != 0.0:
        z_ext, m_ext, v_c = external_loads(t, x[4], x[3], row, waves, i, cache, sines)
    nonlinear_rhs(xs, u, row, R_COEF, z_ext, m_ext, v_c, dx)
    return dx[0], dx[1], dx[2], dx[3], dx[4]


@njit(forceinline=True)
def _add_scaled(x, a, k):
    """x + a k of two 5-tuples, component by component."""
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4])




@njit(forceinline=True)
def rk4_array_stage(stage, n, x, xs, k, total, dt):
    """The classical tableau (RK4_A, RK4_B) on state vectors in arrays, for a plant whose
    right-hand side works on arrays (the 6-DOF and the surge plants): after stage ``stage``'s
    slope ``k`` (evaluated at ``xs``; stage 0 at x itself), add it into ``total`` with its
    weight (k1 + 2 k2 + 2 k3 + k4, summed as written) and set ``xs`` to the next stage's state,
    for the first ``n`` entries. :func:`rk4_array_finish` then takes the step."""
    w = RK4_B[0] if stage == 0 else rk4_weight(stage)
    for r in range(n):
        total[r] = k[r] if stage == 0 else total[r] + w * k[r]
    if stage < 3:
        a = RK4_A[0] if stage == 0 else (RK4_A[1] if stage == 1 else RK4_A[2])
        for r in range(n):
            xs[r] = x[r] + a * dt * k[r]


@njit(forceinline=True)
def rk4_array_finish(n, x, total, dt):
    """x <- x + dt / sum(RK4_B) total, for the first ``n`` entries (:func:`rk4_array_stage`)."""
    for r in range(n):
        x[r] += dt / RK4_B_SUM * total[r]


@njit(forceinline=True)
def rk4_step(t, x, u, dt, p, i, k1, k2, k3, k4, xs):
    """:func:`rk4_advance` with the waves summed directly (no cache).

    One classical RK4 step of the plant with u held (zero-order hold), x <- x(t + dt) in
    place; compiled (numba), returns nothing.

    Parameters
    ----------
    t : float
        Time at the start of the step (s).
    x : ndarray (5,)
        The state [w, q, theta, z, x_n] (m/s, rad/s, rad, m, m), advanced in place.
    u : float
        The stern-plane angle (rad), held over the step.
    dt : float
        The step (s).
    p : PlantBatch
        The batch whose scenario ``i`` is stepped (its kind, rows and waves).
    i : int
        The scenario's index in ``p``.
    k1 : ndarray (N_STATE,)
        A scratch vector (the nonlinear plant's right-hand side works on arrays).
    k2, k3, k4 : ndarray (N_STATE,)
        Not used (kept for the callers' shape).
    xs : ndarray (N_STATE,)
        A scratch vector, like ``k1``.
    """
    rk4_advance(t, x, u, dt, p, i, k1, k2, k3, k4, xs, NO_PLANT_CACHE)


@njit(forceinline=True)
def rk4_advance(t, x, u, dt, p, i, k1, k2, k3, k4, xs, cache):
    """Classical fourth-order Runge-Kutta step with u held (zero-order hold): x <- x(t+dt),
    in place (returns nothing: see :func:`afsmc.models.nonlinear.nonlinear_rhs`).

    The stages' states and slopes are tuples, so that they stay in registers: the linear
    plant's step is about 1.6 times cheaper than with them in arrays, and gives the same
    numbers bit for bit (the same operations in the same order: k1 + 2 k2 + 2 k3 + k4 is
    summed as it is written). The four stages are one loop, so that the right-hand side is
    compiled once into the kernel, not four times. The sinusoids of time are evaluated once
    per distinct stage time (t, t + dt/2, t + dt): directly (:func:`time_sines`) without a
    cache, else rotated on from the last step (:func:`carried_sines`). ``cache``: a plant
    cache (:func:`plant_cache`; the kernel's, one per thread, emptied at the start of each
    run), or :data:`NO_PLANT_CACHE`. k1 and xs (length N_STATE) are the nonlinear plant's
    scratch vectors; k2..k4 are not used (kept for the callers' shape)."""
    row, waves, kind = p.rows[i], p.waves, p.kind
    if cache is None:
        s0, s_half, s_end = (time_sines(t, row), time_sines(t + RK4_TIMES[1] * dt, row),
                             time_sines(t + RK4_TIMES[2] * dt, row))
    else:
        s0, s_half, s_end = carried_sines(t, dt, row, cache)
    x0 = (x[0], x[1], x[2], x[3], x[4])
    stage_x = x0
    total = x0                                 # k1 + 2 k2 + 2 k3 + k4, summed stage by stage
    for stage in range(4):
        at = rk4_time_index(stage)
        sines = s0 if at == 0 else s_half if at == 1 else s_end
        k = plant_derivative(t + RK4_C[stage] * dt, stage_x, u, kind, row, waves, i, cache,
                             sines, xs, k1)
        if stage == 0:
            total = k
        else:
            total = _add_scaled(total, rk4_weight(stage), k)
        if stage < 3:
            stage_x = _add_scaled(x0, RK4_A[stage] * dt, k)
    for r in range(N_STATE):
        x[r] += dt / RK4_B_SUM * total[r]


# -- the vertical-plane plants under the plant contract (afsmc.sim.plant_contract) -----------
@njit(forceinline=True)
def _start(p, i, x0, px, x):
    """The state is the depth-plane view: x0 [w, q, theta, z, x_n] into x (px is x)."""
    for r in range(N_STATE):
        x[r] = x0[r]


@njit(forceinline=True)
def _project(px, x):
    """Nothing to do: px is x."""
    return None


@njit(forceinline=True)
def _diverged(px, x, limits):
    """:func:`afsmc.sim.status.divergence` of the state."""
    return divergence(x, limits)


@njit(forceinline=True)
def _speed(p, i):
    """The scenario's U, from its coefficient vector."""
    return p.rows[i, R_COEF + C_U]


register_plant(PlantBatch, PlantFunctions(n_state=0, start=_start, advance=rk4_advance,
                                          project=_project, diverged=_diverged, speed=_speed))
