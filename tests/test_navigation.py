"""The navigation layer (afsmc.sim.navigation) and the estimators in the loop.

What could go wrong and is checked here: the layer changes a run that has no navigation
feature (bit for bit against today's kernel); a sensor feature or fault does something else
than its docstring says (each checked on the log, sample by sample); the compiled Kalman
filter is not the filter of its design (steady state against scipy's DARE, consistency over a
Monte Carlo with the filter's own noise model); a fault puts a NaN into a command; an
estimator that breaks ends a run silently.
"""
import math
from typing import NamedTuple

import numpy as np
import pytest
from scipy import stats

from afsmc.control import LQR, PID
from afsmc.design import lqr_design
from afsmc.design.kalman import sequential_update
from afsmc.errors import InputError
from afsmc.estimators import ComplementaryFilter, Estimator, KalmanFilter, register_estimator
from afsmc.jit import njit
from afsmc.models import Disturbance, NonlinearModel, WaveField, linear_model, no_uncertainty
from afsmc.params import load_vehicle_params
from afsmc.sim import Fault, Fins, RunStatus, Sensor, Sensors, simulate
from afsmc.sim.navigation import FAULT_KINDS, NAV_METRIC_NAMES

DT, PERIOD = 0.01, 0.1


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle_params("chen2019")


@pytest.fixture(scope="module")
def lin(vehicle):
    return linear_model(vehicle, 1.5)


@pytest.fixture(scope="module")
def lqr(lin):
    return LQR(lqr_design(lin, [1, 1, 1, 1], 1.0), dt=PERIOD)


def noisy(**top):
    """Navigation-grade sensors at 10 Hz (depth 2 cm, DVL 0.026 m/s)."""
    return Sensors(z=Sensor(noise_std=0.02, rate_hz=10), theta=Sensor(noise_std=0.003, rate_hz=10),
                   q=Sensor(noise_std=0.005, rate_hz=10), w=Sensor(noise_std=0.026, rate_hz=10),
                   **top)


def test_a_run_through_the_navigation_layer_without_features_is_todays_run(lin, lqr):
    """A fault that never comes routes the run through the navigation layer: its samples,
    the law's commands, the states and the metrics are today's, bit for bit."""
    s = noisy()
    kw = dict(t_end=20.0, dt=DT, log=True, sensors=s, seeds=[7])
    plain = simulate(lin, lqr, [0, 0, 0, 1.0], 3.0, **kw)
    later = simulate(lin, lqr, [0, 0, 0, 1.0], 3.0,
                     faults=[Fault("bias_step", "z", start=1e6, value=1.0)], **kw)
    a, b = plain.series(0), later.series(0)
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    for name in plain.metrics:
        assert np.array_equal(plain.metrics[name], later.metrics[name], equal_nan=True), name
    assert set(NAV_METRIC_NAMES) <= set(later.metrics) and not set(NAV_METRIC_NAMES) & set(
        plain.metrics)
    assert "w_meas" in b and "w_meas" not in a


def _kalman_reference(kf, ys, us):
    """The filter's equations in numpy, step by step (all channels fresh): the prediction,
    then design.kalman's own sequential update (Joseph form, written independently)."""
    d = kf.design
    x = np.r_[ys[0], 0.0, 0.0]
    P = np.diag(kf.params.P0)
    P[:4, :4] = np.diag(d.R)
    for y, u in zip(ys[1:], us[1:]):
        x = d.Ad @ x + d.Bd * u
        P = d.Ad @ P @ d.Ad.T + d.Qd
        x, P, _, _ = sequential_update(x, P, y, np.ones(4, bool), d.H, d.R)
    return x, P


def test_the_compiled_filter_is_its_equations_and_its_steady_state_is_the_dare(lin):
    kf = KalmanFilter(lin, PERIOD, gate=math.inf)
    rng = np.random.default_rng(3)
    ys = rng.normal(size=(400, 4)) * [0.03, 0.01, 0.01, 0.05] + [0, 0, 0, 5.0]
    us = 0.05 * np.sin(np.arange(400) / 7.0)
    st = kf.init()
    for y, u in zip(ys, us):
        out, st, info = kf.step(y, np.ones(4), u, st)
    x, P = _kalman_reference(kf, ys, us)
    # two orders of rounding (the Joseph form and the compiled symmetric update)
    assert np.max(np.abs(out[:6] - x)) <= 1e-10 * max(1.0, np.max(np.abs(x)))
    assert np.max(np.abs(out[6:].reshape(4, 4) - P[:4, :4])) <= 1e-10 * np.max(np.abs(P))
    # after 400 steps the covariance is the a-posteriori steady state of the DARE's
    P_post = kf.design.P_post
    assert np.max(np.abs(P - P_post)) <= 1e-9 * np.max(np.abs(P_post))


def test_the_filter_is_consistent_on_its_own_noise_model(lin):
    """Bar-Shalom et al. (2001), sec. 5.4: over M runs of the filter's own model (process
    and measurement noise as it assumes them), the mean NEES (6 states) at each step is a
    chi2(6 M) / M variable: its time average lies in the 95 % band, and so do most steps."""
    kf = KalmanFilter(lin, PERIOD, gate=math.inf)
    d = kf.design
    M, K = 60, 150
    rng = np.random.default_rng(11)
    Lq = np.linalg.cholesky(d.Qd + 1e-300 * np.eye(6))
    nees = np.zeros((M, K))
    for m in range(M):
        x = np.r_[rng.normal(size=4) * 0.1, rng.normal() * 10.0, rng.normal() * 2.0]
        st = kf.init()
        out, st, _ = kf.step(x[:4] + rng.normal(size=4) * np.sqrt(d.R), np.ones(4), 0.0, st)
        for k in range(K):
            u = 0.02 * math.sin(0.3 * k)
            x = d.Ad @ x + d.Bd * u + Lq @ rng.normal(size=6)
            y = x[:4] + rng.normal(size=4) * np.sqrt(d.R)
            out, st, _ = kf.step(y, np.ones(4), u, st)
            P = st[7:43].reshape(6, 6)
            e = out[:6] - x
            nees[m, k] = e @ np.linalg.solve(P, e)
    per_step = nees[:, 20:].mean(axis=0)              # after the start's transient
    lo, hi = stats.chi2.ppf([0.025, 0.975], 6 * M) / M
    inside = np.mean((per_step >= lo) & (per_step <= hi))
    assert lo <= per_step.mean() <= hi, per_step.mean()
    assert inside >= 0.85, inside


def test_a_ten_newton_buoyancy_offset_is_estimated_and_offset_free_flight_removes_the_error(
        lin, lqr):
    """ArduSub's depth-hold test (+10 N of added buoyancy, ArduPilot PR 15247) on the linear
    plant: the heave-offset estimate settles within 10 % in under 30 s; the LQR (no integral)
    then holds the depth with an offset, which offset-free flight removes."""
    kw = dict(t_end=120.0, dt=DT, log=True, sensors=noisy(), seeds=[5],
              disturbance=Disturbance(heave_force=-10.0))
    kf = KalmanFilter(lin, PERIOD)
    plain = simulate(lin, lqr, [0, 0, 0, 5.0], 5.0, estimator=kf, **kw)
    free = simulate(lin, lqr, [0, 0, 0, 5.0], 5.0, estimator=kf, offset_free=True, **kw)
    for r in (plain, free):
        assert r.status == (RunStatus.OK,)
        assert r.metrics["trim_settle_time"][0] < 30.0
        dz = r.series(0)["dZ_hat"]
        assert abs(dz[-1000:].mean() + 10.0) < 1.0
    sse_plain = abs(plain.metrics["steady_state_error"][0])
    sse_free = abs(free.metrics["steady_state_error"][0])
    assert sse_plain > 0.1 and sse_free < 0.1 * sse_plain, (sse_plain, sse_free)


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_every_fault_ends_with_a_status_and_never_a_nan_command(lin, lqr, kind):
    channel = "fin" if kind.startswith("fin") else ("z" if kind != "stuck" else "theta")
    value = {"bias_step": 0.5, "delay": 0.3, "fin_jam": 0.2, "fin_offset": 0.05}.get(kind, 0.0)
    fault = Fault(kind, channel, start=5.0, end=15.0, value=value)
    r = simulate(lin, lqr, [0, 0, 0, 1.0], 3.0, t_end=25.0, dt=DT, log=True, sensors=noisy(),
                 seeds=[2], estimator=KalmanFilter(lin, PERIOD), faults=[fault])
    assert r.status[0] in tuple(RunStatus)
    s = r.series(0)
    assert np.all(np.isfinite(s["u_cmd"])) and np.all(np.isfinite(s["z_hat"]))
    win = (s["t"] >= 5.0 + 0.2) & (s["t"] < 15.0)
    if kind == "fin_jam":
        assert np.all(s["u_fin"][win] == 0.2)
    if kind == "nan":
        assert r.metrics["rejected_samples"][0] >= 99          # 10 Hz for 10 s


def test_sensor_faults_do_what_they_say_on_the_samples(lin, lqr):
    """Perfect sensors at every step, so that each sample is the truth but for its fault."""
    faults = [[Fault("delay", "z", 2.0, 4.0, 0.25)], [Fault("stuck", "z", 2.0, 4.0)],
              [Fault("dropout", "theta", 2.0, 4.0)], [Fault("bias_step", "q", 2.0, 4.0, 0.1)]]
    r = simulate(lin, lqr, [[0, 0, 0, 1.0]] * 4, 3.0, t_end=6.0, dt=DT, log=True,
                 faults=faults, sensors=Sensors(dvl_max_altitude=1e6))
    t = r.series(0)["t"]
    win = (t >= 2.0) & (t < 4.0)
    k = np.flatnonzero(win)
    s = r.series(0)                                       # delay: 25 steps behind
    assert np.array_equal(s["z_meas"][k], s["z"][k - 25])
    s = r.series(1)                                       # stuck at the sample before
    assert np.all(s["z_meas"][k] == s["z"][k[0] - 1])
    s = r.series(2)                                       # dropout: held
    assert np.all(s["theta_meas"][k] == s["theta"][k[0] - 1])
    s = r.series(3)
    assert np.allclose(s["q_meas"][k] - s["q"][k], 0.1, rtol=0, atol=1e-15)
    for i in range(4):                                    # outside the window: the truth
        s = r.series(i)
        out = ~win
        assert np.array_equal(s["z_meas"][out & (t >= 4.3)], s["z"][out & (t >= 4.3)])


def test_quantum_spikes_bottom_lock_and_dvl_absence(lin, lqr):
    sens = [Sensors(z=Sensor(resolution=0.002), dvl_max_altitude=1e6),
            Sensors(dvl_max_altitude=20.0),
            Sensors(z=Sensor(noise_std=0.02, spike_prob=0.05, spike_std=2.0, rate_hz=10),
                    w=Sensor(rate_hz=10), q=Sensor(rate_hz=10), theta=Sensor(rate_hz=10))]
    r = simulate(lin, lqr, [[0, 0, 0, 10.0]] * 3, [10.0, 40.0, 10.0], t_end=60.0, dt=DT,
                 log=True, sensors=sens, seeds=[1, 2, 3], estimator=KalmanFilter(lin, PERIOD),
                 seabed_depth=50.0, surface=True)
    zq = r.series(0)["z_meas"]
    assert np.allclose(zq / 0.002, np.round(zq / 0.002), rtol=0, atol=1e-9)
    s = r.series(1)                       # bottom lock only within 20 m of the 50 m seabed
    locked = 50.0 - s["z"] <= 20.0
    assert locked[-1] and not locked[0]
    first = np.argmax(locked)
    assert np.all(s["w_meas"][:first] == 0.0) and np.any(s["w_meas"][first:] != 0.0)
    assert r.metrics["rejected_samples"][2] > 10              # the spikes, refused by the gate
    assert r.metrics["est_rms_z"][2] < 0.05
    with pytest.raises(InputError, match="dvl"):
        simulate(lin, lqr, [0, 0, 0, 10.0], 10.0, t_end=1.0, dt=DT, sensors=Sensors(dvl=False))


def test_the_pressure_sensor_reads_the_waves_head(vehicle, lin, lqr):
    """With ``wave_pressure`` the depth sample is z - sum a_i e^(-k_i z) cos(phase_i) at the
    vehicle (linear wave theory's dynamic pressure head), from the plant's own wave
    components, recomputed here in numpy from the batch the simulator packs."""
    from afsmc.sim.simulate import pack_plant
    nl = NonlinearModel(vehicle, 1.5)
    dist = Disturbance(waves=WaveField(Hs=1.0, Tp=6.0, components=20))
    sens = Sensors(wave_pressure=True)
    r = simulate(nl, lqr, [0, 0, 0, 5.0], 5.0, t_end=10.0, dt=DT, log=True, sensors=sens,
                 seeds=[4], disturbance=dist)
    plant = pack_plant(nl, [vehicle], [no_uncertainty()], [dist], [sens], [4], None, DT,
                       np.zeros((1, 5)))[0]
    a, omega, k, phase = plant.waves[:, 0, :]
    s = r.series(0)
    z = np.maximum(s["z"], 0.0)
    head = -np.sum(a * np.exp(-np.outer(z, k)) * np.cos(np.outer(s["x"], k)
                                                        + np.outer(s["t"], omega) + phase), 1)
    assert np.std(head) > 0.05                                  # a sea the sensor feels
    assert np.allclose(s["z_meas"] - s["z"], head, rtol=0, atol=1e-12)


class Broken(NamedTuple):
    """A test estimator whose estimate turns NaN at its 30th step."""

    U: float


@register_estimator(Broken)
@njit(forceinline=True)
def broken_step(ep, y, fresh, u, dt, state, out, info):
    state[0] += 1.0
    for r in range(4):
        out[r] = y[r] if state[0] < 30.0 else math.nan
    for r in range(4, out.shape[0]):
        out[r] = math.nan if r >= 6 else 0.0
    for r in range(info.shape[0]):
        info[r] = 0.0


class BrokenEstimator(Estimator):
    name = "broken"
    has_covariance = False
    dt = PERIOD
    params = Broken(1.5)
    state_size = 1


def test_an_estimator_that_breaks_ends_the_run_with_its_status_and_time(lin, lqr):
    r = simulate(lin, lqr, [0, 0, 0, 1.0], 1.0, t_end=5.0, dt=DT, estimator=BrokenEstimator(),
                 log=True)
    assert r.status == (RunStatus.ESTIMATOR_DIVERGED,)
    assert r.t_diverged[0] == pytest.approx(29 * PERIOD)
    assert "estimator diverged" in r.message(0)
    assert np.all(np.isfinite(r.series(0)["u_cmd"]))


def test_navigation_is_refused_where_it_does_not_apply(lin, lqr):
    with pytest.raises(InputError, match="offset_free"):
        simulate(lin, lqr, [0, 0, 0, 1.0], 1.0, t_end=1.0, dt=DT, offset_free=True)
    with pytest.raises(InputError, match="estimator.dt"):
        simulate(lin, lqr, [0, 0, 0, 1.0], 1.0, t_end=1.0, dt=DT,
                 estimator=KalmanFilter(lin, 0.2))
    with pytest.raises(InputError, match="fault.kind"):
        Fault("melt", "z")
    with pytest.raises(InputError, match="fault.channel"):
        Fault("fin_jam", "z")
    with pytest.raises(InputError, match="delay"):
        simulate(lin, lqr, [0, 0, 0, 1.0], 1.0, t_end=1.0, dt=DT,
                 faults=[Fault("delay", "z", value=10.0)])
    with pytest.raises(InputError, match="sensor.spike_prob"):
        Sensor(spike_prob=2.0)


def test_the_six_dof_vehicle_flies_on_an_estimate_without_a_dvl():
    from afsmc.scenario import Scenario
    sc = Scenario.load("sixdof_lawnmower")
    ctrl = sc.controller()
    sens = noisy(dvl=False)
    r = simulate(sc.plant(), ctrl, sc.initial_state(), 0.0, sensors=sens, seeds=[1],
                 estimator=KalmanFilter(sc.design_model(), ctrl.dt), fins=sc.fins(),
                 mission=sc.mission(), heading=sc.heading_plan(),
                 options=sc.sim_options(log=True, t_end=30.0))
    assert r.status == (RunStatus.OK,)
    s = r.series(0)
    assert np.all(s["w_meas"] == 0.0)                          # never sampled
    assert r.metrics["est_rms_w"][0] < 0.05 and r.metrics["est_rms_z"][0] < 0.05


def test_a_stuck_sensor_from_the_start_repeats_its_first_sample_and_counts_are_kept(lin, lqr):
    r = simulate(lin, lqr, [[0, 0, 0, 3.0]] * 2, 3.0, t_end=2.0, dt=DT, log=True,
                 faults=[[Fault("stuck", "z", 0.0, 1.0)], []], sensors=noisy(), seeds=[3, 3],
                 estimator=ComplementaryFilter(1.5, PERIOD))
    s = r.series(0)
    win = s["t"] < 1.0
    assert np.all(s["z_meas"][win] == s["z_meas"][0]) and s["z_meas"][0] > 2.5
    assert math.isnan(r.metrics["trim_settle_time"][0])        # no load offsets to settle
    kf = simulate(lin, lqr, [0, 0, 0, 3.0], 3.0, t_end=2.0, dt=DT, sensors=noisy(), seeds=[3],
                  estimator=KalmanFilter(lin, PERIOD))
    # 10 Hz samples, the law at 10 Hz: a NIS at every step but the first (the start)
    assert kf.metrics["nis_steps"][0] == kf.metrics["est_steps"][0] - 1
    assert kf.metrics["nees_steps"][0] == kf.metrics["est_steps"][0]
