"""The extended Kalman filter (afsmc.estimators.ekf): its prediction against the plant's model
integrated independently, its Jacobian against nonlinear_jacobian, its agreement with the
linear filter where the two models agree, its consistency in closed loop on the nonlinear
plant; and the linear filter's step, whose update the two now share, unchanged bit for bit."""
import hashlib
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from afsmc.control import LQR
from afsmc.design import KalmanNoise, lqr_design
from afsmc.design.kalman import trim_target
from afsmc.errors import InputError
from afsmc.estimators import ExtendedKalmanFilter, KalmanFilter, estimator_step
from afsmc.estimators.contract import EST_INFO_SIZE, EST_OUT
from afsmc.estimators.ekf import S_X, STATE_SIZE, ekf_predict, jacobian_in
from afsmc.estimators.kalman import STATE_SIZE as KF_STATE_SIZE
from afsmc.estimators.kalman import KalmanParams
from afsmc.models import Disturbance, NonlinearModel, linear_model
from afsmc.models.nonlinear import coefficient_vector, nonlinear_jacobian, nonlinear_rhs
from afsmc.params import load_vehicle_params
from afsmc.sim import Sensor, Sensors, simulate
from afsmc.sim.navigation import MAX_EST_STATE
from afsmc.sim.simulate import load_offsets

U, DT = 1.5, 0.1
#: States [w, q, theta, z, dZ, dM] and fins of the flight envelope (|theta| <= 0.5 rad,
#: |q| <= 0.3 rad/s), both signs of w and q (the cross-flow drag's |w|, |q|), level flight.
STATES = [([0.0, 0.0, 0.0, 10.0, -7.0, 0.0], 0.0),
          ([0.1, 0.05, 0.1, 5.0, -17.0, 1.0], 0.05),
          ([-0.3, -0.2, 0.4, 30.0, 20.0, -5.0], -0.3),
          ([0.5, 0.3, -0.5, 2.0, 0.0, 0.0], 0.4)]


@pytest.fixture(scope="module")
def chen():
    return load_vehicle_params("chen2019")


@pytest.fixture(scope="module")
def tilted():
    """A set with every hydrostatic term: W != B, z_G != 0, and x_G != x_B (no shipped set
    has the last)."""
    return load_vehicle_params("prestero2001").replace(x_G=0.01)


# -- the plant's model, in Python (the reference) ---------------------------------------------

def plant_loads(p, s):
    """The plant's external loads (Z0, M0) for which s's offsets are the whole constant
    loads: dZ = Z0 + W - B, dM = M0 - (x_G W - x_B B) (the module docstring, EKF-1)."""
    return s[4] - (p.weight - p.buoyancy), s[5] + (p.x_G * p.weight - p.x_B * p.buoyancy)


def plant_rhs(p, x, u, loads):
    """The nonlinear plant's [w, q, theta, z]' (the Python function, not the compiled one)."""
    dx = np.zeros(5)
    nonlinear_rhs.py_func(np.append(x[:4], 0.0), u, coefficient_vector(p, U), 0, loads[0],
                          loads[1], 0.0, dx)
    return dx[:4]


def jacobian6(p, x):
    """The continuous Jacobian of (EKF-1) in s: nonlinear_jacobian's A, and M^-1 for the
    offsets' columns."""
    A, _ = nonlinear_jacobian(p, U, x)
    J = np.zeros((6, 6))
    J[:4, :4] = A
    J[:2, 4:] = np.linalg.inv(p.mass_matrix)
    return J


def exact_flow(p, s, u, rtol=1e-12):
    """The plant's state a period later, by scipy (DOP853, rtol 1e-12)."""
    sol = solve_ivp(lambda t, x: plant_rhs(p, x, u, plant_loads(p, s)), (0.0, DT), s[:4],
                    method="DOP853", rtol=rtol, atol=1e-13)
    return np.concatenate([sol.y[:, -1], s[4:]])


def rk4_with_variations(p, s, u, n):
    """The classical RK4 map of the plant in n substeps, and its exact Jacobian: RK4 applied to
    [x; Phi] with Phi' = J(x) Phi (differentiating RK4's stages gives RK4 on the variational
    equation), J from nonlinear_jacobian."""
    loads = plant_loads(p, s)

    def f(y):
        x, Phi = y[:4], y[4:].reshape(6, 6)
        return np.concatenate([plant_rhs(p, x, u, loads), (jacobian6(p, x) @ Phi).ravel()])

    y, h = np.concatenate([s[:4], np.eye(6).ravel()]), DT / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.concatenate([y[:4], s[4:]]), y[4:].reshape(6, 6)


def predict(ekf, s, u, substeps):
    """The compiled prediction of ``ekf`` with another number of substeps: (Phi, F)."""
    state = np.zeros(STATE_SIZE)
    state[S_X:S_X + 6] = s
    ekf_predict(ekf.params._replace(substeps=substeps), float(u), DT, state)
    return state[S_X:S_X + 6].copy(), jacobian_in(state)


# -- the prediction ---------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", ["chen", "tilted"])
def test_prediction_is_rk4_of_the_plant_and_near_the_exact_flow(vehicle, request):
    """The mean map (EKF-2) with the offsets (dZ, dM) is the plant's flow under the loads
    (Z0, M0) = (dZ - (W - B), dM + x_G W - x_B B): equal to rounding to RK4 of the Python
    plant in the same substeps, and to scipy's solution (DOP853, rtol 1e-12) to RK4's
    truncation, which is below 5 % of the process noise's standard deviation per period
    (measured at most 1.4 % on chen2019, 2.0 % on prestero2001, in q at |q| = 0.2 rad/s:
    a model error the filter's noise covers) and of fourth order."""
    p = request.getfixturevalue(vehicle)
    ekf = ExtendedKalmanFilter(p, U, DT)
    assert ekf.substeps == 2                               # h = 0.05 s at 10 Hz
    noise_std = np.sqrt(np.diag(ekf.design.Qd))[:4]         # the process noise of a period
    for s, u in STATES:
        s = np.array(s, dtype=float)
        got, _ = ekf.predict(s, u)
        rk4, _ = rk4_with_variations(p, s, u, ekf.substeps)
        exact = exact_flow(p, s, u)
        inc = np.abs(rk4 - s)[:4].max()
        # the same discretisation, written independently: to rounding
        assert np.abs((got - s) - (rk4 - s)).max() <= 1e-10 * inc + 1e-15
        assert np.array_equal(got[4:], s[4:])               # the offsets are held
        # RK4's truncation: far below the process noise the filter allows per period ...
        err = np.abs(got - exact)[:4]
        assert np.all(err < 0.05 * noise_std), (s, err / noise_std)
        # ... and of fourth order: halving the substep divides it by about 2^4, where the
        # right-hand side is smooth (w|w| and q|q| are not at w = 0, q = 0: there the order
        # drops, from level flight at the origin)
        if s[0] * exact[0] > 0 and s[1] * exact[1] > 0:
            err4 = np.abs(predict(ekf, s, u, 4)[0] - exact)[:4].max()
            err8 = np.abs(predict(ekf, s, u, 8)[0] - exact)[:4].max()
            assert 11 < err.max() / err4 < 26 and 11 < err4 / err8 < 26, (err.max(), err4,
                                                                            err8)


@pytest.mark.parametrize("vehicle", ["chen", "tilted"])
def test_F_is_the_jacobian_of_the_prediction(vehicle, request):
    """F by forward differences of the compiled map equals the Jacobian of the same map from
    nonlinear_jacobian (the variational equation under the same RK4) to 1e-6 relative
    (measured 2e-8): at the origin too, where the differences meet the kinks of w|w| and
    q|q|."""
    p = request.getfixturevalue(vehicle)
    ekf = ExtendedKalmanFilter(p, U, DT)
    for s, u in STATES:
        s = np.array(s, dtype=float)
        _, F = ekf.predict(s, u)
        _, Fv = rk4_with_variations(p, s, u, ekf.substeps)
        assert np.abs(F - Fv).max() <= 1e-6 * np.abs(Fv).max(), (s, np.abs(F - Fv).max())
        assert np.array_equal(F[:, 3], np.eye(6)[3])        # nothing depends on z
        assert np.array_equal(F[4:], np.eye(6)[4:])         # the offsets are random walks


@pytest.mark.parametrize("vehicle", ["chen", "tilted"])
def test_F_at_an_equilibrium_is_expm_of_the_jacobian(vehicle, request):
    """At an equilibrium (q = 0, w' = q' = 0: offsets that balance w, theta and the fin) the
    Jacobian is constant along the flow, so the exact F is expm(Ac dt), Ac from
    nonlinear_jacobian: F with 16 substeps equals scipy's expm to 1e-6 relative; with the
    default 2, to RK4's truncation ((h lambda)^5 / 120 per substep; 1e-5)."""
    p = request.getfixturevalue(vehicle)
    ekf = ExtendedKalmanFilter(p, U, DT)
    for w, theta, u in [(0.0, 0.0, 0.0), (0.2, 0.15, 0.1), (-0.4, -0.3, -0.2),
                        (0.05, 0.5, 0.3)]:
        rates = plant_rhs(p, np.array([w, 0.0, theta, 0.0]), u, (0.0, 0.0))
        z0, m0 = -(p.mass_matrix @ rates[:2])               # the loads that balance it
        s = np.array([w, 0.0, theta, 7.0, z0 + p.weight - p.buoyancy,
                      m0 - (p.x_G * p.weight - p.x_B * p.buoyancy)])
        s_next, F = ekf.predict(s, u)
        assert np.abs(s_next[:3] - s[:3]).max() < 1e-12    # it is one
        Fe = expm(jacobian6(p, s) * DT)
        assert np.abs(F - Fe).max() <= 1e-5 * np.abs(Fe).max()
        _, F16 = predict(ekf, s, u, 16)
        assert np.abs(F16 - Fe).max() <= 1e-6 * np.abs(Fe).max(), np.abs(F16 - Fe).max()


# -- the filter against the linear one --------------------------------------------------------

def _run(est, eps, steps=200):
    st, outs = est.init(), []
    for k in range(steps):
        t = k * DT
        y = eps * np.array([0.3 * math.sin(0.7 * t) + 0.1 * math.cos(3.1 * k),
                            0.2 * math.sin(1.3 * t + 0.4) + 0.05 * math.sin(5.3 * k),
                            0.25 * math.sin(0.5 * t + 1.0),
                            2.0 * math.sin(0.2 * t) + 0.1 * math.cos(7.7 * k)])
        fresh = [0.0 if k % 7 == 0 else 1.0, 1.0, 1.0, 1.0]     # the DVL misses some
        r = est.step(y, fresh, eps * 0.3 * math.sin(0.9 * t), st)
        st = r.state
        outs.append(r.out)
    return np.array(outs)


def test_agrees_with_the_linear_filter_on_tiny_excursions(chen):
    """On a neutrally buoyant set (W = B, x_G = z_G = 0), linearised about the origin the
    nonlinear model is eq. (4) (afsmc.models.nonlinear), so on excursions of size eps the
    two filters' models differ by (i) the neglected terms, w|w|, q|q|, sin(theta) - theta and
    the Jacobian's 2 Z_ww |w|, 2 M_qq |q|: relative size O(eps) (2 |Z_ww| |w| / |Z_uw U| is
    6 |w| per m/s on chen2019), so that the estimates differ by O(eps^2), and (ii) RK4 in 2
    substeps against the exact zero-order hold, a floor of about 5e-6 relative. Fed the same
    samples of size eps = 1e-4, the estimates agree to 1e-4 of their range (measured
    4.3e-5) and the covariances to 1e-6 (1.2e-8); and the difference is the quadratic one:
    it falls 10 times, relative to the estimates, when eps does (measured 9.9)."""
    p = chen.replace(buoyancy=chen.weight)
    ekf = ExtendedKalmanFilter(p, U, DT)
    kf = KalmanFilter(linear_model(p, U), DT)
    rel = {}
    for eps in (1e-3, 1e-4):
        a, b = _run(ekf, eps), _run(kf, eps)
        span = np.abs(b[:, :6]).max(axis=0)
        rel[eps] = (np.abs(a[:, :6] - b[:, :6]).max(axis=0) / span).max()
        dP = np.abs(a[:, 6:] - b[:, 6:]).max() / np.abs(b[:, 6:]).max()
        assert dP < 1e-6, (eps, dP)
    assert rel[1e-4] < 1e-4, rel
    assert 7 < rel[1e-3] / rel[1e-4] < 13, rel


# -- closed loop on the nonlinear plant -------------------------------------------------------

def test_closed_loop_on_the_nonlinear_plant(chen):
    """REMUS (chen2019) under LQR at 10 Hz, noisy sensors at 10 Hz (the filter's R), a -10 N
    heave force: the truth of the heave offset is -10 + W - B = -17 N. The EKF's estimate
    settles within 10 % in seconds (measured 0.3-1.5 s), its NIS per step is near its 4
    degrees of freedom (measured nis_mean 3.5-3.7, NEES 2.3-3.2: a little conservative, the
    plant has no process noise; the linear filter on the same runs: NIS 14.8, NEES 128, its
    dZ never settles); a consistent filter's mean over 1,200 steps is within about 2 % of
    the dof, and the band [0.5, 2] admits the conservatism of its tuning, not the linear
    filter's 3.7. Flown offset-free (the linear trim target), the depth offset of the
    proportional law falls from 0.26 m to 0.09 m, not to 0: the linear trim's error (the
    linear filter, whose offsets absorb its own model's errors, reaches 0.004 m offset-free,
    its NIS then 284)."""
    lin = linear_model(chen, U)
    ctrl = LQR(lqr_design(lin, [1, 1, 1, 1], 1.0), dt=DT)
    sensors = Sensors(z=Sensor(noise_std=0.02, rate_hz=10),
                      theta=Sensor(noise_std=0.003, rate_hz=10),
                      q=Sensor(noise_std=0.005, rate_hz=10),
                      w=Sensor(noise_std=0.026, rate_hz=10))
    dist = Disturbance(heave_force=-10.0)
    model = NonlinearModel(chen, U)
    assert load_offsets(model, chen, dist) == (-17.0, 0.0)
    ekf = ExtendedKalmanFilter(chen, U, DT)
    seeds = [1, 2, 3, 4]
    x0 = np.tile([0.0, 0.0, 0.0, 5.0], (len(seeds), 1))
    depth_error = {}
    for offset_free in (False, True):
        r = simulate(model, ctrl, x0, 10.0, t_end=120.0, dt=0.01, log=True, sensors=sensors,
                     estimator=ekf, seeds=seeds, disturbance=dist, offset_free=offset_free)
        assert all(r.ok), [r.message(i) for i in range(len(seeds))]
        m = r.metrics
        assert np.all(m["trim_settle_time"] < 30.0), m["trim_settle_time"]
        ratio = m["nis_mean"] / m["nis_dof_mean"]
        assert np.all((0.5 <= ratio) & (ratio <= 2.0)), m["nis_mean"]
        assert np.all(m["nis_dof_mean"] > 3.9)              # every sample taken
        assert np.all((2.0 <= m["nees_mean"]) & (m["nees_mean"] <= 8.0)), m["nees_mean"]
        assert np.all(m["est_rms_z"] < 0.02)                # better than the pressure sensor
        assert np.all(m["rejected_samples"] <= 2)
        for i in range(len(seeds)):
            ser = r.series(i)
            assert abs(ser["dZ_hat"][-1] + 17.0) < 1.7
        depth_error[offset_free] = np.mean([abs(r.series(i)["z"][-2000:].mean() - 10.0)
                                            for i in range(len(seeds))])
    assert depth_error[True] < 0.5 * depth_error[False], depth_error


# -- the linear filter, unchanged -------------------------------------------------------------

#: sha256 of the outputs, internals and state of every step of the sequence below, from the
#: linear filter's step before its update was shared with the EKF (commit 7788405): exact
#: binary fractions throughout, so that the digest does not depend on a LAPACK.
KALMAN_DIGEST = "7aed1a68ab7da3b322c2a5ec9dba7a97df4c2563b30fca9b1d9d62dfdbf5aeeb"


def _synthetic_kalman():
    n = 6
    Ad = np.eye(n) + np.array([[((3 * i + 5 * j) % 7 - 3) / 64 for j in range(n)]
                               for i in range(n)])
    Bd = np.array([(i - 2) / 128 for i in range(n)])
    Qd = np.array([[(1.0 / 1024 * (i + 1) if i == j else ((i + j) % 3 - 1) / 8192)
                    for j in range(n)] for i in range(n)])
    R = np.array([1 / 16, 1 / 64, 1 / 256, 1 / 32])
    P0 = np.array([1 / 4, 1 / 8, 1 / 8, 4.0, 64.0, 16.0])
    return KalmanParams(Ad, Bd, Qd, R, P0, 9.0)


def test_the_linear_filter_is_unchanged_bit_for_bit():
    """The sequence has refusals (spikes beyond the gate), a jump taken after
    MAX_REFUSED_IN_A_ROW refusals, a non-finite sample and missing channels."""
    ep, state, digest, rejected = _synthetic_kalman(), np.zeros(KF_STATE_SIZE), \
        hashlib.sha256(), 0.0
    for k in range(80):
        y = np.array([((k * 13 + c * 7) % 17 - 8) / 32 for c in range(4)])
        if 30 <= k < 38:
            y[3] += 6.0
        if k % 11 == 5:
            y[1] += 3.0
        if k == 50:
            y[2] = np.nan
        fresh = np.array([1.0 if (k + c) % 3 != 0 or k < 2 else 0.0 for c in range(4)])
        out, info = np.zeros(EST_OUT), np.zeros(EST_INFO_SIZE)
        estimator_step(ep, y, fresh, ((k * 5) % 9 - 4) / 64, 0.1, state, out, info)
        for a in (out, info, state):
            digest.update(np.ascontiguousarray(a).tobytes())
        rejected += info[3]
    assert rejected == 24.0
    assert digest.hexdigest() == KALMAN_DIGEST


# -- the noun ---------------------------------------------------------------------------------

def test_the_noun(chen):
    ekf = ExtendedKalmanFilter(chen, U, DT)
    assert ekf.name == "ekf" and ekf.disturbance_states and ekf.has_covariance
    assert ekf.state_size == STATE_SIZE <= MAX_EST_STATE
    assert np.array_equal(ekf.trim_target, trim_target(linear_model(chen, U)))
    d = ekf.describe()
    assert d["type"] == "ekf" and d["U"] == U and d["vehicle"] == "chen2019"
    assert d["substeps"] == 2 and d["noise"] == KalmanFilter(linear_model(chen, U), DT
                                                             ).describe()["noise"]
    assert ExtendedKalmanFilter(chen, U, 0.05).substeps == 1
    assert ExtendedKalmanFilter(chen, U, 0.12).substeps == 3
    # the first step starts from the samples, as the linear filter's does
    r = ekf.step([0.1, 0.0, 0.02, 5.0], [1, 1, 1, 1], 0.0, ekf.init())
    assert np.allclose(r.out[:6], [0.1, 0.0, 0.02, 5.0, 0.0, 0.0])
    assert r.info["nis_dof"] == 0.0


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"params": "chen2019"}, "params"),
    ({"U": 0.0}, "U"), ({"U": math.nan}, "U"), ({"U": True}, "U"), ({"U": "1.5"}, "U"),
    ({"dt": 0.0}, "dt"), ({"dt": math.inf}, "dt"),
    ({"noise": {"z_std": 0.02}}, "noise"),
    ({"initial_std": (1.0,) * 5}, "initial_std"), ({"initial_std": (1.0,) * 5 + (-1.0,)},
                                                   "initial_std"),
    ({"gate": 0.0}, "gate"), ({"gate": math.nan}, "gate"),
])
def test_bad_settings_name_their_key(chen, kwargs, key):
    args = {"params": chen, "U": U, "dt": DT}
    args.update(kwargs)
    with pytest.raises(InputError) as err:
        ExtendedKalmanFilter(**args)
    assert err.value.key == key


def test_noise_and_predict_inputs(chen):
    ekf = ExtendedKalmanFilter(chen, U, DT, noise=KalmanNoise(z_std=0.05))
    assert ekf.params.R[3] == pytest.approx(0.05 ** 2)
    with pytest.raises(InputError) as err:
        ekf.predict([0.0] * 5, 0.0)
    assert err.value.key == "s"
    with pytest.raises(InputError) as err:
        ekf.predict([0.0] * 6, math.nan)
    assert err.value.key == "u"
