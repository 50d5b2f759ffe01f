"""The nonlinear REMUS plant, fins, sensors, disturbances (Prestero 2001, Fossen 2011)."""
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from afsmc.control import SMC
from afsmc.models import Disturbance, NonlinearModel, WaveField, linear_model
from afsmc.models.environment import pierson_moskowitz_components, wave_loads
from afsmc.models.nonlinear import coefficient_vector, nonlinear_rhs
from afsmc.params import load_vehicle_params
from afsmc.sim import Fins, Sensor, Sensors, simulate
from afsmc.sim.actuator import fin_update
from afsmc.sim.sensors import standard_normal

X0 = np.array([0.02, 0.04, 0.1, 2.0])


def test_small_perturbations_match_the_linear_model(design):
    """W = B, z_G = 0: the nonlinear plant linearises to eq. (3); closed loop, 20 s, 1 %."""
    p = load_vehicle_params("chen2019")
    p = p.replace(buoyancy=p.weight)
    lin = simulate(linear_model(p), SMC(design), X0 * 1e-3, t_end=20.0)
    nl = simulate(NonlinearModel(p), SMC(design), X0 * 1e-3, t_end=20.0,
                  surface=False)                           # perturbations about z = 0
    for key in ("z", "theta", "w", "q"):
        a, b = lin.series(0)[key], nl.series(0)[key]
        assert np.abs(a - b).max() <= 0.01 * np.abs(a).max(), key


def rhs(x, ds, c, z_ext=0.0, m_ext=0.0, v_c=0.0):
    """The compiled right-hand side (it writes into dx and returns nothing)."""
    dx = np.empty(5)
    nonlinear_rhs(np.asarray(x, dtype=float), float(ds), c, 0, float(z_ext), float(m_ext),
                  float(v_c), dx)
    return dx


def test_jacobian_equals_A(model):
    p = load_vehicle_params("chen2019").replace(buoyancy=299.0)
    c = coefficient_vector(p, model.U)
    J = np.empty((4, 4))
    h = 1e-7
    for j in range(4):
        xp, xm = np.zeros(5), np.zeros(5)
        xp[j], xm[j] = h, -h
        J[:, j] = (rhs(xp, 0.0, c) - rhs(xm, 0.0, c))[:4] / (2 * h)
    assert np.allclose(J, model.A, atol=1e-6)
    dB = rhs(np.zeros(5), h, c)[:4] / h
    assert np.allclose(dB, model.B, atol=1e-6)


def test_hydrostatics_and_kinematics():
    p = load_vehicle_params("prestero2001")
    c = coefficient_vector(p, 1.5)
    dx = rhs([0.0, 0.0, 0.3, 5.0, 0.0], 0.0, c)
    assert dx[3] == pytest.approx(-1.5 * math.sin(0.3))        # z' = -U sin(theta)
    assert dx[4] == pytest.approx(1.5 * math.cos(0.3))
    # 7 N positive buoyancy accelerates upward (w' < 0); z_G > 0 gives a nose-down restoring
    # moment for theta > 0 (q' < 0)
    assert dx[0] < 0 and dx[1] < 0
    # trim at 1.5 m/s exists inside +-15 deg of fin (a fact the real-fins scenarios rely on)
    def level(v):
        w, th, ds = v
        d = rhs([w, 0, th, 0, 0], ds, c)
        return [d[0], d[1], d[3]]
    w, th, ds = fsolve(level, [0, 0, 0])
    assert abs(math.degrees(ds)) < 15


def test_fins_saturation_rate_and_lag():
    fin = Fins(max_deg=15, rate_deg_s=30, tau=0.0).arrays
    d, dt = 0.0, 0.001
    for _ in range(100):                                    # 0.1 s at 30 deg/s: 3 deg
        d = fin_update(d, 1.0, dt, fin)
    assert math.degrees(d) == pytest.approx(3.0, rel=1e-9)
    for _ in range(1000):
        d = fin_update(d, 1.0, dt, fin)
    assert math.degrees(d) == pytest.approx(15.0)           # saturates
    lag = Fins(tau=0.1).arrays
    d = 0.0
    for _ in range(100):                                    # one time constant
        d = fin_update(d, 0.2, dt, lag)
    assert d == pytest.approx(0.2 * (1 - math.exp(-1)), rel=1e-9)
    assert fin_update(0.05, 0.05, dt, Fins().arrays) == 0.05   # ideal fin follows
    with pytest.raises(ValueError):
        Fins(max_deg=-1)


def test_sensor_noise_is_seeded_and_sampled(design):
    sens = Sensors(z=Sensor(noise_std=0.05, bias=0.1, rate_hz=10.0))
    run = lambda seed: simulate(linear_model(load_vehicle_params("chen2019")), SMC(design), X0,
                                sensors=sens, rng=np.random.default_rng(seed), t_end=2.0)
    a, b, c = run(1), run(1), run(2)
    za, zb, zc = (r.series(0)["z_meas"] for r in (a, b, c))
    assert np.array_equal(za, zb) and not np.array_equal(za, zc)
    blocks = za[:2000].reshape(20, 100)                    # 10 Hz at 1 kHz: held 100 steps
    assert np.all(blocks == blocks[:, :1])
    err = za - a.series(0)["z"]
    samples = err[::100][:20] - 0.1
    assert abs(samples.mean()) < 0.05 and 0.02 < samples.std() < 0.09
    with pytest.raises(ValueError, match="rng"):
        simulate(linear_model(load_vehicle_params("chen2019")), SMC(design), X0, sensors=sens)


def test_counter_based_normals_have_unit_moments():
    x = np.array([standard_normal(np.uint64(42), 3, k) for k in range(40000)])
    assert abs(x.mean()) < 0.02 and abs(x.std() - 1) < 0.02
    assert abs(np.mean(x**4) - 3) < 0.15                     # Gaussian kurtosis


def test_wave_spectrum_and_depth_decay(rng):
    amp, omega, k, phase = pierson_moskowitz_components(2.0, 8.0, 400, rng)
    # zeroth moment of the PM spectrum: Hs^2 / 16 (the tails beyond 0.5..3 wp hold ~1 %)
    assert np.sum(amp**2 / 2) == pytest.approx(2.0**2 / 16, rel=0.03)
    assert np.allclose(k, omega**2 / 9.81)
    amp, omega, k, phase = pierson_moskowitz_components(1.0, 7.0, 30, rng)
    t = np.linspace(0, 200, 2001)
    waves = np.array([amp, omega, k, phase])[:, None, :]
    shallow = [wave_loads(tt, 0.0, 2.0, waves, 0, 20.0, 1.6)[0] for tt in t]
    deep = [wave_loads(tt, 0.0, 20.0, waves, 0, 20.0, 1.6)[0] for tt in t]
    assert np.std(deep) < 0.3 * np.std(shallow)             # exp(-k z) decay


def test_constant_heave_force_and_current_move_the_vehicle(design):
    model = NonlinearModel(load_vehicle_params("prestero2001").replace(buoyancy=299.0))
    free = simulate(model, SMC(design), np.zeros(4), t_end=5.0, surface=False)
    pushed = simulate(model, SMC(design), np.zeros(4), t_end=5.0, surface=False,
                      disturbance=Disturbance(heave_force=20.0))
    drift = simulate(model, SMC(design), np.zeros(4), t_end=5.0, surface=False,
                     disturbance=Disturbance(vertical_current=0.2))
    z_free = free.series(0)["z"][-1]
    assert pushed.series(0)["z"][1000] > z_free + 1e-3      # pushed down at first
    assert drift.series(0)["z"][500] > z_free + 0.05        # carried down by the current
    with pytest.raises(ValueError, match="rng"):
        simulate(model, SMC(design), np.zeros(4), t_end=1.0,
                 disturbance=Disturbance(waves=WaveField(Hs=1.0)))
