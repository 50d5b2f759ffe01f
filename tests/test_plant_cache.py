"""The kernel's carried wave phases and decays (afsmc.models.series) and sinusoids of time
(afsmc.sim.plant.carried_sines), the plant cache, against direct evaluation: the same values
to rounding, on inputs where a wrong rotation, a missing half-hull term or a stale carried
value would show."""
import dataclasses
import math

import numpy as np
import pytest

from afsmc.models.environment import (WC_POINT, WP_COUNT, pierson_moskowitz_components,
                                      wave_cache, wave_loads, wave_loads_cached)
from afsmc.models.series import MAX_INCREMENT, RESYNC, cos_sin_small, exp_small
from afsmc.params import load_vehicle_params
from afsmc.sim.plant import (NO_PLANT_CACHE, PC_SINES, PS_COUNT, R_LOADS_ON, PlantKind,
                             carried_sines, plant_batch, plant_cache, reset_plant_cache,
                             rk4_advance, rk4_step, time_sines)
from afsmc.models import Disturbance, WaveField, no_uncertainty, paper_uncertainty

DT = 0.01
STAGES = (0.0, 0.5, 0.5, 1.0)


def test_series_are_exact_to_double_precision_up_to_the_largest_increment():
    a = np.linspace(-MAX_INCREMENT, MAX_INCREMENT, 2001)
    got = np.array([cos_sin_small(x) + (exp_small(x),) for x in a])
    assert np.abs(got[:, 0] - np.cos(a)).max() <= 2.3e-16
    assert np.abs(got[:, 1] - np.sin(a)).max() <= 1e-17 + 2.3e-16 * np.abs(a).max()
    assert np.abs(got[:, 2] / np.exp(a) - 1).max() <= 3.4e-16


def _trajectory(seconds: float):
    """Stage points (t, x_n, z) of a vehicle at 1.5 m/s diving from 2 m to the surface and
    back (z through 0: the clamp) in a Tp 5 s sea (the shortest waves the campaigns fly)."""
    for k in range(int(seconds / DT)):
        for c in STAGES:
            t = (k + c) * DT
            yield t, 1.5 * t, 2.0 * math.cos(0.2 * t) + 0.3


def _sea(Hs=1.5, Tp=5.0, K=20, seed=3):
    amp, omega, k, phase = pierson_moskowitz_components(Hs, Tp, K, np.random.default_rng(seed))
    return np.array([amp, omega, k, phase])[:, None, :].copy()


def test_cached_waves_equal_the_direct_sum_and_are_nearer_extended_precision():
    waves = _sea()
    cache = wave_cache(20)
    points = list(_trajectory(60.0))
    direct = np.array([wave_loads(t, x, z, waves, 0, 20.0, 1.6) for t, x, z in points])
    cached = np.array([wave_loads_cached(t, x, z, waves, 0, 20.0, 1.6, cache)
                       for t, x, z in points])
    scale = np.abs(direct).max(axis=0)
    assert np.all(np.abs(cached - direct).max(axis=0) < 1e-12 * scale)
    # the reference: the module docstring's sum, term by term in 80-bit arithmetic
    L = np.longdouble
    a, w, k, ph = (waves[j, 0].astype(L) for j in range(4))
    pts = np.array(points, dtype=L)
    t, x, z = pts[:, 0:1], pts[:, 1:2], np.maximum(pts[:, 2:3], L(0))
    decay = a * w * w * np.exp(-k * z)
    f_bow = -(decay * np.cos(k * (x + L(0.4)) + w * t + ph)).sum(axis=1)
    f_stern = -(decay * np.cos(k * (x - L(0.4)) + w * t + ph)).sum(axis=1)
    ref = np.stack([20 * (f_bow + f_stern), -0.4 * 20 * (f_bow - f_stern)], axis=1)
    err_cached = (np.abs(cached - ref).max(axis=0) / scale).astype(float)
    err_direct = (np.abs(direct - ref).max(axis=0) / scale).astype(float)
    assert np.all(err_cached < 5e-14)
    assert np.all(err_cached < 2.0 * err_direct)


def test_wave_cache_evaluates_directly_after_a_jump_and_when_empty():
    waves = _sea()
    cache = wave_cache(20)
    for t, x, z in ((0.0, 0.0, 5.0), (0.005, 0.0075, 5.001), (50.0, 75.0, 5.0)):
        got = wave_loads_cached(t, x, z, waves, 0, 20.0, 1.6, cache)
        assert got == pytest.approx(wave_loads(t, x, z, waves, 0, 20.0, 1.6), rel=1e-13)
    assert cache[WC_POINT, WP_COUNT] == 1.0                       # the jump: direct
    cache[WC_POINT, WP_COUNT] = 0.0                               # emptied: direct again
    wave_loads_cached(50.005, 75.0075, 5.0, waves, 0, 20.0, 1.6, cache)
    assert cache[WC_POINT, WP_COUNT] == 1.0
    counts = []
    for j in range(1, 3 * RESYNC + 1):                            # small steps: rotations
        wave_loads_cached(50.005 + 0.005 * j, 75.0075 + 0.0075 * j, 5.0, waves, 0, 20.0, 1.6,
                          cache)
        counts.append(cache[WC_POINT, WP_COUNT])
    assert max(counts) == RESYNC and counts.count(1.0) == 3       # direct every RESYNC-th


@pytest.mark.parametrize("kind", [PlantKind.NONLINEAR, PlantKind.LINEAR])
def test_rk4_with_the_plant_cache_equals_rk4_without(kind):
    """60 s of the plant in waves with sinusoidal loads (and, linear, the paper's Delta A(t)
    and a sinusoidal n(t)) and a varying fin: the cached step (waves and sines carried)
    against the direct one, state by state; then a second run after reset_plant_cache gives
    the same numbers (a re-run case)."""
    p = load_vehicle_params("prestero2001")
    dist = Disturbance(heave_force=2.0, heave_force_amp=3.0, heave_force_omega=0.7,
                       pitch_moment_amp=1.5, pitch_moment_omega=1.1,
                       waves=WaveField(Hs=1.5, Tp=6.0, components=20))
    unc = dataclasses.replace(paper_uncertainty(), n_amp=0.5, omega_n=0.8) \
        if kind == PlantKind.LINEAR else no_uncertainty()
    pb = plant_batch(kind, [p], 1.5, [unc], [dist], seeds=[4])
    cache = plant_cache(pb)

    def run(cache):
        x = np.array([0.0, 0.0, 0.05, 3.0, 0.0])
        ks = np.zeros((5, 5))
        out = []
        for k in range(6000):
            fin = 0.1 * math.sin(0.5 * k * DT) - 0.02 * x[2]
            rk4_advance(k * DT, x, fin, DT, pb, 0, *ks, cache)
            out.append(x.copy())
        return np.array(out)

    direct = run(NO_PLANT_CACHE)
    x = np.array([0.0, 0.0, 0.05, 3.0, 0.0])
    rk4_step(0.0, x, -0.02 * 0.05, DT, pb, 0, *np.zeros((5, 5)))  # the public step: direct
    assert np.array_equal(x, direct[0])
    cached = run(cache)
    scale = np.abs(direct).max(axis=0)
    assert np.all(np.abs(cached - direct).max(axis=0) <= 1e-11 * scale)
    assert np.abs(cached - direct).max() > 0.0                   # the cache was used
    reset_plant_cache(cache)
    assert np.array_equal(run(cache), cached)


def test_carried_sines_follow_the_stage_times_and_restart_when_time_jumps():
    """Every sinusoid of time on (Delta A, n(t), the two loads), 100 s at dt = 1 ms: the
    carried sines at t, t + dt/2, t + dt within 1e-13 of direct evaluation; a direct
    evaluation every RESYNC-th step; a jump in t or a new dt starts over directly."""
    p = load_vehicle_params("prestero2001")
    unc = dataclasses.replace(paper_uncertainty(), omega_a=1.3, n_amp=0.5, omega_n=0.8)
    dist = Disturbance(heave_force_amp=3.0, heave_force_omega=0.7, pitch_moment_amp=1.5,
                       pitch_moment_omega=2.1)
    row = plant_batch(PlantKind.LINEAR, [p], 1.5, [unc], [dist]).rows[0]
    cache = plant_cache(plant_batch(PlantKind.LINEAR, [p], 1.5, [unc], [dist]))
    dt, worst, counts = 1e-3, 0.0, []
    for k in range(100_000):
        t = k * dt
        got = carried_sines(t, dt, row, cache)
        want = (time_sines(t, row), time_sines(t + 0.5 * dt, row), time_sines(t + dt, row))
        worst = max(worst, float(np.abs(np.array(got) - np.array(want)).max()))
        counts.append(cache[PC_SINES, PS_COUNT])
    assert 0.0 < worst < 1e-13 and all(v != 0.0 for v in want[0])
    assert max(counts) == RESYNC and counts.count(1.0) == -(-100_000 // RESYNC)
    for t, step in ((200.0, dt), (200.0 + dt, 2 * dt)):           # a jump, then a new dt
        carried_sines(t, step, row, cache)
        assert cache[PC_SINES, PS_COUNT] == 1.0
        got = carried_sines(t + step, step, row, cache)[0]            # carried on
        assert cache[PC_SINES, PS_COUNT] == 2.0
        assert np.abs(np.array(got) - np.array(time_sines(t + step, row))).max() < 1e-13


def test_sinusoids_that_are_off_or_of_omega_zero_stay_exactly_at_zero():
    """The paper's uncertainty (Delta A on; n(t) constant, no loads) and one with n_amp on at
    omega_n = 0: the sinusoids that do not turn are exactly +0 at every stage time, and the
    one that turns agrees with direct evaluation, across several resyncs."""
    p = load_vehicle_params("prestero2001")
    for unc in (paper_uncertainty(),
                dataclasses.replace(paper_uncertainty(), n_amp=0.5, omega_n=0.0)):
        batch = plant_batch(PlantKind.LINEAR, [p], 1.5, [unc], [Disturbance()])
        row, cache = batch.rows[0], plant_cache(batch)
        for k in range(3 * RESYNC + 5):
            got = np.array(carried_sines(k * 1e-3, 1e-3, row, cache))      # (3 times, 4)
            assert np.all(got[:, 1:] == 0.0) and not np.any(np.signbit(got[:, 1:]))
            assert np.abs(got[:, 0] - [time_sines((k + f) * 1e-3, row)[0]
                                       for f in (0.0, 0.5, 1.0)]).max() < 1e-13


def _eq5_as_loops(t, x, u, row, waves):
    """Eq. (5) with the loads, written as the array-form right-hand side was before the
    register step (its loops and order of additions), from the row layout: the reference."""
    from afsmc.models.nonlinear import C_IYY, C_M, C_MQD, C_MWD, C_U, C_ZQD, C_ZWD
    from afsmc.sim.plant import (R_A, R_B, R_COEF, R_DA_SIN, R_N, R_N_AMP, R_N_CONST,
                                 external_loads)
    s = time_sines(t, row)
    d = row[R_N_CONST]
    if row[R_N_AMP] != 0.0:
        d += row[R_N_AMP] * s[1]
    dx = np.zeros(5)
    for r in range(4):
        acc = row[R_B + r] * u + row[R_N + r] * d
        for c in range(4):
            acc += (row[R_A + 4 * r + c] + row[R_DA_SIN + 4 * r + c] * s[0]) * x[c]
        dx[r] = acc
    z_ext, m_ext, v_c = external_loads(t, x[4], x[3], row, waves, 0, NO_PLANT_CACHE, s)
    o = R_COEF
    r11, r12 = row[o + C_M] - row[o + C_ZWD], -row[o + C_ZQD]
    r21, r22 = -row[o + C_MWD], row[o + C_IYY] - row[o + C_MQD]
    det = r11 * r22 - r12 * r21
    dx[0] += (r22 * z_ext - r12 * m_ext) / det
    dx[1] += (-r21 * z_ext + r11 * m_ext) / det
    dx[3] += v_c
    dx[4] = row[R_COEF + C_U]
    return dx


def _nonlinear_as_arrays(t, x, u, row, waves):
    from afsmc.models.nonlinear import nonlinear_rhs
    from afsmc.sim.plant import R_COEF, external_loads
    z_ext, m_ext, v_c = external_loads(t, x[4], x[3], row, waves, 0, NO_PLANT_CACHE,
                                       time_sines(t, row))
    dx = np.zeros(5)
    nonlinear_rhs(x.copy(), u, row, R_COEF, z_ext, m_ext, v_c, dx)
    return dx


LOADS = {"all": dict(heave_force=2.0, heave_force_amp=3.0, heave_force_omega=0.7,
                    pitch_moment_amp=1.5, pitch_moment_omega=1.1, vertical_current=0.05,
                    waves=WaveField(Hs=1.5, Tp=6.0, components=20)),
         "none": {}, "current": dict(vertical_current=0.05)}


@pytest.mark.parametrize("loads", list(LOADS))
@pytest.mark.parametrize("kind", [PlantKind.LINEAR, PlantKind.NONLINEAR])
def test_the_register_rk4_step_is_the_textbook_step_bit_for_bit(kind, loads):
    """rk4_advance keeps the stages in registers (tuples); it must be the classical step with
    arrays, x + dt/6 (k1 + 2 k2 + 2 k3 + k4), with k_i from a right-hand side written
    independently of it (eq. (5) as loops in the old order; the nonlinear plant's array
    function), to the last bit, with every time-varying term on (Delta A(t), n(t),
    sinusoidal loads, waves, current) and a fin that moves: a reordered sum or a stage at
    the wrong time would show. A scenario without loads skips them (R_LOADS_ON); the
    reference adds them, zeros: the same bits; one with only a current must not skip it."""
    p = load_vehicle_params("prestero2001")
    dist = Disturbance(**LOADS[loads])
    unc = dataclasses.replace(paper_uncertainty(), n_amp=0.5, omega_n=0.8) \
        if kind == PlantKind.LINEAR else no_uncertainty()
    pb = plant_batch(kind, [p], 1.5, [unc], [dist], seeds=[4])
    rhs = _eq5_as_loops if kind == PlantKind.LINEAR else _nonlinear_as_arrays

    def f(t, x, u):
        return rhs(t, x, u, pb.rows[0], pb.waves)

    x = np.array([0.1, -0.02, 0.05, 3.0, 0.0])
    mine = x.copy()
    for k in range(300):
        t, u = k * DT, 0.1 * math.sin(0.5 * k * DT) - 0.02 * x[2]
        k1 = f(t, x, u)
        k2 = f(t + 0.5 * DT, x + 0.5 * DT * k1, u)
        k3 = f(t + 0.5 * DT, x + 0.5 * DT * k2, u)
        k4 = f(t + DT, x + 1.0 * DT * k3, u)
        x = x + DT / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        rk4_step(t, mine, u, DT, pb, 0, *np.zeros((5, 5)))
        assert np.array_equal(mine.view(np.int64), x.view(np.int64)), k   # signed zeros too
    assert pb.rows[0, R_LOADS_ON] == (loads != "none")
