"""The batch simulator: RK4 order, zero-order hold, batching, divergence, metrics (eq. (32))."""
import math
import numpy as np
import pytest
from scipy.linalg import expm

from afsmc.control import AFSMC, SMC
from afsmc.errors import InputError
from afsmc.models import Uncertainty, no_uncertainty, paper_uncertainty
from afsmc.sim import RunStatus, linear_batch, rk4_step, simulate
from afsmc.sim.online_metrics import metrics_of_series

X0 = np.array([0.02, 0.04, 0.1, 2.0])


def test_rk4_fourth_order(model):
    pb = linear_batch(model, [no_uncertainty()])
    u, T = 0.1, 1.0
    Aa = np.zeros((5, 5))
    Aa[:4, :4], Aa[:4, 4] = model.A, model.B * u     # x' = A x + B u with u constant
    exact = np.r_[(expm(Aa * T) @ np.r_[X0, 1.0])[:4], model.U * T]
    errors = []
    for n in (50, 100, 200):
        x = np.r_[X0, 0.0]
        for k in range(n):
            rk4_step(k * T / n, x, u, T / n, pb, 0, *np.empty((5, 5)))
        errors.append(np.abs(x - exact).max())
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(14 < r < 18 for r in ratios), ratios     # ~16x per halving of dt


def test_rk4_fourth_order_with_time_varying_forcing(model):
    """x' = A x + N n_amp sin(w t): a wrong stage time (t instead of t + dt/2, ...) passes a
    constant-input test but drops the order here. Exact solution: the linear system augmented
    with the oscillator [sin(w t), cos(w t)], through expm."""
    w, amp = 3.0, 2.0
    N = np.array([0.3, -1.0, 0.0, 0.0])
    pb = linear_batch(model, [Uncertainty(N=N, n_amp=amp, omega_n=w)])
    T = 2.0
    Aa = np.zeros((6, 6))
    Aa[:4, :4], Aa[:4, 4] = model.A, N * amp
    Aa[4, 5], Aa[5, 4] = w, -w                      # d/dt [sin, cos] = [w cos, -w sin]
    exact = (expm(Aa * T) @ np.r_[X0, 0.0, 1.0])[:4]
    errors = []
    for n in (40, 80, 160):
        x = np.r_[X0, 0.0]
        for k in range(n):
            rk4_step(k * T / n, x, 0.0, T / n, pb, 0, *np.empty((5, 5)))
        errors.append(np.abs(x[:4] - exact).max())
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(13 < r < 19 for r in ratios), (errors, ratios)


def test_waves_belong_to_the_scenario_seed():
    """Scenario i of a batch with waves and noisy sensors gives the same numbers as scenario i
    run alone with its seed, whatever the batch size or order."""
    from afsmc.scenario import Scenario
    sc = Scenario.load("yoyo_noise_waves")
    model, ctrl = sc.plant(), sc.controller()
    kw = dict(disturbance=sc.disturbance(), fins=sc.fins(), sensors=sc.sensors(),
              mission=sc.mission(), t_end=20.0, dt=sc.spec.dt, log=True, log_every=100)
    x0 = np.array(sc.spec.plant.initial.vector())
    seeds = [11, 22, 33, 44, 55]
    batch = simulate(model, ctrl, np.tile(x0, (5, 1)), seeds=seeds, **kw)
    alone = simulate(model, ctrl, x0, seeds=[33], **kw)
    reordered = simulate(model, ctrl, np.tile(x0, (2, 1)), seeds=[33, 11], **kw)
    assert np.array_equal(batch.log[2], alone.log[0])
    assert np.array_equal(batch.log[2], reordered.log[0])
    assert np.array_equal(batch.log[0], reordered.log[1])
    assert not np.array_equal(batch.log[0], batch.log[1])          # seeds do differ


def test_a_log_that_would_not_fit_is_refused_before_running(model, design):
    with pytest.raises(InputError) as info:
        simulate(model, SMC(design), X0, t_end=1e9, dt=1e-3)
    assert "GiB" in info.value.found and "log=False" in info.value.found
    res = simulate(model, SMC(design), X0, t_end=1.0, log_every=100)
    assert res.n_logged[0] == 11


def test_kernel_stop_flag_ends_a_run_as_interrupted(model, design):
    """The flag Ctrl-C raises, raised while the kernel is deep in its loop (after 0.5 s of
    running): the run must end within a second, as INTERRUPTED, well before its end."""
    from afsmc.sim import closed_loop as cl
    import threading
    import time
    ctrl = SMC(design)
    simulate(model, ctrl, X0, t_end=0.01, log=False, workers=1)        # compiled beforehand
    done, calls = {}, {}

    def run():
        done["res"] = simulate(model, ctrl, X0, t_end=1e5, log=False, workers=1)

    real = cl.run_batch
    import inspect
    at = list(inspect.signature(real.py_func).parameters).index("stop")

    def spy(*args):
        calls["stop"] = args[at]
        return real(*args)

    cl.run_batch = spy
    try:
        t = threading.Thread(target=run, daemon=True)
        t.start()
        deadline = time.time() + 30
        while "stop" not in calls:
            assert t.is_alive() and time.time() < deadline
            t.join(0.01)
        time.sleep(0.5)
        assert t.is_alive()                                  # still running: 1e8 steps
        t0 = time.time()
        calls["stop"][0] = 1
        t.join(10)
        elapsed = time.time() - t0
    finally:
        cl.run_batch = real
    assert not t.is_alive() and elapsed < 1.0, elapsed
    res = done["res"]
    assert res.status[0] is RunStatus.INTERRUPTED and 0.4 < res.t_diverged[0] < 1e5


def test_batch_equals_single_runs_and_workers(model, design):
    rng = np.random.default_rng(7)
    x0 = X0 + rng.normal(scale=0.1, size=(6, 4))
    z_ref = rng.uniform(-1, 1, 6)
    uncs = [paper_uncertainty(), no_uncertainty()] * 3
    ctrl = AFSMC(design)
    batch = simulate(model, ctrl, x0, z_ref, uncs, t_end=5.0, workers=2)
    serial = simulate(model, ctrl, x0, z_ref, uncs, t_end=5.0, workers=1)
    assert np.array_equal(batch.log, serial.log)
    for i in (0, 3, 5):
        one = simulate(model, ctrl, x0[i], z_ref[i], uncs[i], t_end=5.0)
        assert np.array_equal(one.log[0], batch.log[i])
        assert one.scenario_metrics(0) == batch.scenario_metrics(i)


def test_zero_order_hold(model, design):
    ctrl = SMC(design, dt=0.01)
    res = simulate(model, ctrl, X0, t_end=1.0, dt=0.001)
    u = res.series(0)["u_cmd"]
    blocks = u[:1000].reshape(100, 10)
    assert np.all(blocks == blocks[:, :1])             # held between control samples
    assert np.any(np.diff(blocks[:, 0]) != 0)
    with pytest.raises(InputError, match="divisor"):
        simulate(model, ctrl, X0, t_end=0.9, dt=0.003)


def test_divergence_is_a_status_not_a_crash(model, design):
    # a strongly destabilising Delta A: the pitch mode grows without bound
    dA = np.zeros((4, 4))
    dA[1, 1] = 40.0
    res = simulate(model, SMC(design), X0, uncertainty=Uncertainty(dA_const=dA), t_end=20.0)
    assert res.status[0] is RunStatus.DIVERGED_BOUND
    assert 0 < res.t_diverged[0] < 20.0
    assert "diverged" in res.message(0) and f"{res.t_diverged[0]:.4f}" in res.message(0)
    ser = res.series(0)
    assert len(ser["t"]) == res.n_logged[0] and ser["t"][-1] < res.t_diverged[0]
    assert all(np.all(np.isfinite(v)) for v in ser.values())
    ok = simulate(model, SMC(design), X0, t_end=1.0)
    assert ok.status[0] is RunStatus.OK and ok.t_diverged[0] == np.inf


def test_metrics_of_series_reference_values():
    t = np.arange(0, 10.001, 0.01)
    e = np.where(t < 5, 1.0, 0.01)
    s = np.full_like(t, 0.5)
    u = np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    m = metrics_of_series(t, e, s, u, 6.0, 10.0)
    assert m["E_z"] == pytest.approx(1e-4)                   # mean e^2 over the window
    assert m["E_s"] == pytest.approx(0.25)
    assert m["E_u"] == pytest.approx(1.0, rel=1e-3)          # variance of +-1
    assert m["steady_state_error"] == pytest.approx(0.01)
    assert m["settling_time"] == pytest.approx(5.0, abs=0.011)  # inside 2 % of e0 from t = 5
    assert m["overshoot_pct"] == 0.0
    never = metrics_of_series(t, np.where(t < 5, 1.0, 0.1), s, u, 6.0, 10.0)
    assert never["settling_time"] == np.inf                  # still outside the band at the end
    assert m["total_variation_u"] == pytest.approx(2.0 * (len(t) - 1))
    assert m["max_abs_u"] == 1.0
    assert m["IAE"] == pytest.approx(5.0 + 0.05, abs=0.02)


def test_online_metrics_equal_series_metrics(model, design):
    res = simulate(model, AFSMC(design), X0, uncertainty=paper_uncertainty(), t_end=20.0,
                   window=(5.0, None))
    ser = res.series(0)
    again = metrics_of_series(ser["t"], ser["z_ref"] - ser["z"], ser["s"], ser["u_fin"], 5.0,
                              20.0, w=ser["w"], q=ser["q"], theta=ser["theta"], z=ser["z"])
    assert again == pytest.approx(res.scenario_metrics(0), rel=1e-12)
    blind = metrics_of_series(ser["t"], ser["z_ref"] - ser["z"], ser["s"], ser["u_fin"], 5.0,
                              20.0)                  # no depth given: its metrics not measured
    assert all(math.isnan(blind[k]) for k in ("min_depth", "surface_time", "min_clearance"))


def test_metrics_only_mode_keeps_memory_small(model, design):
    res = simulate(model, SMC(design), np.tile(X0, (50, 1)), t_end=2.0, log=False)
    assert res.log is None and res.metrics["E_z"].shape == (50,)
    with pytest.raises(ValueError, match="log=False"):
        res.series(0)


def test_bad_simulation_inputs(model, design):
    with pytest.raises(InputError, match="x0"):
        simulate(model, SMC(design), [1.0, 2.0])
    with pytest.raises(InputError, match="t_end"):
        simulate(model, SMC(design), X0, t_end=-1.0)
    with pytest.raises(InputError, match="uncertainty"):
        simulate(model, SMC(design), np.tile(X0, (3, 1)), uncertainty=[no_uncertainty()] * 2)
    with pytest.raises(InputError, match="t_end"):
        simulate(model, SMC(design), X0, t_end=1e-4, dt=1e-3)          # shorter than dt
    with pytest.raises(InputError, match="x0"):
        simulate(model, SMC(design), [0.0, np.nan, 0.0, 1.0])
    with pytest.raises(InputError, match="window"):
        simulate(model, SMC(design), X0, t_end=1.0, window=(2.0, 3.0))
    with pytest.raises(InputError, match="seeds"):
        simulate(model, SMC(design), X0, t_end=1.0, seeds=[1, 2])
    with pytest.raises(InputError, match="controller"):
        simulate(model, object(), X0, t_end=1.0)
    from afsmc.models import Disturbance
    with pytest.raises(InputError, match="heave_force"):
        Disturbance(heave_force=np.nan)


def test_fin_use_and_quadratic_metrics_on_known_series():
    import math
    t = np.arange(0, 10.001, 0.01)
    n = len(t)
    u = np.where(np.arange(n) % 100 < 50, 0.2, -0.2)     # a square wave: 1 Hz, +-0.2 rad
    m = metrics_of_series(t, np.zeros(n), np.zeros(n), u, 0.0, 10.0, step=1.0,
                          w=np.full(n, 2.0), q=np.full(n, 0.5), theta=np.zeros(n), u_max=0.2)
    assert m["rms_u"] == pytest.approx(0.2)
    # 20 jumps of 0.4 rad (at k = 50, 100, ..., 1000) over 1000 steps of 0.01 s
    assert m["rms_u_rate"] == pytest.approx(math.sqrt(20 * 0.4**2 / (n - 1)) / 0.01)
    assert m["limit_pct"] == 100.0
    assert m["reversals_per_s"] == pytest.approx(19 / 10.0)   # the first jump is no reversal
    assert m["ISE_w"] == pytest.approx(4.0 * 10.0) and m["ISE_q"] == pytest.approx(2.5)
    assert m["ISU"] == pytest.approx(0.04 * 10.0)
    dither = metrics_of_series(t, np.zeros(n), np.zeros(n), 1e-3 * np.sin(40 * t), 0.0, 10.0)
    assert dither["reversals_per_s"] == 0.0                  # below the 0.1 deg band
    assert dither["limit_pct"] == 0.0                        # no fin limit


def test_online_fin_metrics_equal_the_comparison_metrics():
    """With every step logged, the kernel's online rms_fin, rms_fin_rate and fin_limit_pct
    (the campaign's and the tuning's) equal afsmc compare's metrics of the log; the other
    online ones equal metrics_of_series of the log."""
    import math
    import tomllib
    from afsmc.analysis.metrics import run_metrics
    from afsmc.scenario import Scenario
    from afsmc.scenario.load import scenario_path
    path = scenario_path("nonlinear_step_remedies")
    raw = tomllib.loads(path.read_text())
    raw.update(duration=30.0, window=[10.0, 30.0])
    raw["fins"]["max_deg"] = 12.0                        # at the limit part of the time
    res = Scenario.from_dict(raw, path.parent, "test").run(warn=False)
    online = res.scenario_metrics(0)
    logged, _ = run_metrics(res, 0, fin_max=math.radians(12.0))
    assert 0.0 < logged["fin_limit_pct"] < 100.0
    assert online["limit_pct"] == pytest.approx(logged["fin_limit_pct"], rel=1e-12)
    assert online["rms_u"] == pytest.approx(logged["rms_fin"], rel=1e-12)
    assert online["rms_u_rate"] == pytest.approx(logged["rms_fin_rate"], rel=1e-9)
    ser = res.series(0)
    again = metrics_of_series(ser["t"], ser["z_ref"] - ser["z"], ser["s"], ser["u_fin"], 10.0,
                              30.0, step=raw["mission"]["depth"] - ser["z"][0], w=ser["w"],
                              q=ser["q"], theta=ser["theta"], u_max=math.radians(12.0))
    for k in ("ISE_w", "ISE_q", "ISE_theta", "ISU", "reversals_per_s"):
        assert again[k] == pytest.approx(online[k], rel=1e-12), k


@pytest.mark.parametrize("step", [math.nan, math.inf, -math.inf])
def test_the_overshoot_of_a_step_that_is_not_finite_is_zero(step):
    """The overshoot is accumulated in metres and divided by the step once at the end; a
    step that is not a number gives 0 %, as dividing every sample by it did."""
    t = np.linspace(0.0, 1.0, 11)
    e = np.array([1.0, 0.5, -0.2, -math.inf, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    m = metrics_of_series(t, e, np.zeros_like(t), np.zeros_like(t), 0.0, 1.0, step=step)
    assert m["overshoot_pct"] == 0.0
