"""Trim, linearisation about it, the envelope, feasibility warnings and "tracking lost"."""
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import fsolve

from afsmc.design import linearize, trim
from afsmc.errors import InputError
from afsmc.models import Disturbance, linear_model, no_uncertainty
from afsmc.models.nonlinear import coefficient_vector, nonlinear_rhs
from afsmc.params import load_vehicle_params
from afsmc.sim import Mission
from afsmc.sim.plant import PlantKind, plant_batch, rk4_step

FIN_15 = math.radians(15.0)


def rhs(p, U, x, ds, loads=(0.0, 0.0), v_c=0.0):
    dx = np.empty(5)
    nonlinear_rhs(np.asarray(x, dtype=float), float(ds), coefficient_vector(p, U), 0,
                  float(loads[0]), float(loads[1]), float(v_c), dx)
    return dx


def hold_fin(p, U, t, seconds, dt=1e-3, z0=10.0):
    """The compiled plant (RK4, the simulator's step) from the trim state with its fin held;
    returns the trajectory of [w, q, theta, z] sampled every step."""
    pb = plant_batch(PlantKind.NONLINEAR, [p], U, [no_uncertainty()], [Disturbance()], [0])
    x = np.array([t.w, 0.0, t.theta, z0, 0.0])
    ks = [np.zeros(5) for _ in range(5)]
    n = int(round(seconds / dt))
    out = np.empty((n + 1, 4))
    out[0] = x[:4]
    for k in range(n):
        rk4_step(k * dt, x, t.fin, dt, pb, 0, *ks)
        out[k + 1] = x[:4]
    return out


# Level-flight fin angles: docs/models.md (-9.1 deg prestero2001, -11.7 deg chen2019 at
# 1.5 m/s) and the issue that asked for the trim (prestero2001: about -17 deg at 1.0 m/s,
# -13 at 1.2, -5.5 at 2.0), each to the digits given there.
@pytest.mark.parametrize("name, U, fin_deg, digits", [
    ("prestero2001", 1.5, -9.1, 1), ("chen2019", 1.5, -11.7, 1), ("prestero2001", 1.0, -17.0, 1),
    ("prestero2001", 1.2, -13.0, 0), ("prestero2001", 2.0, -5.5, 1)])
def test_trim_reproduces_the_documented_fin_angles(name, U, fin_deg, digits):
    t = trim(load_vehicle_params(name), U)
    assert round(math.degrees(t.fin), digits) == fin_deg
    assert t.residual < 1e-10 and t.climb_rate == 0.0


def test_trim_solves_the_equations_an_independent_solver_solves():
    p = load_vehicle_params("prestero2001")
    kw = dict(climb_rate=0.2, loads=(3.0, -1.5), current=0.05)
    t = trim(p, 1.3, **kw)

    def residual(v):
        d = rhs(p, 1.3, [v[0], 0.0, v[1], 0.0, 0.0], v[2], kw["loads"], kw["current"])
        return [d[0], d[1], d[3] + kw["climb_rate"]]
    ref = fsolve(residual, [0.0, 0.0, 0.0], xtol=1e-13)
    assert np.allclose([t.w, t.theta, t.fin], ref, atol=1e-9)
    assert max(abs(v) for v in residual([t.w, t.theta, t.fin])) < 1e-10


def test_trim_is_an_equilibrium_of_the_compiled_plant():
    """60 s with the trim fin held: the state stays put within 1e-6 (measured: 7e-17). The
    vehicle is open-loop unstable at this speed (eigenvalues 0.385 +- 0.377j): an error of
    the trim along the unstable mode grows by e^(0.385 x 60) = 1e10 in that time, so this
    also says the trim is exact to round-off."""
    p = load_vehicle_params("prestero2001")
    t = trim(p, 1.5)
    assert np.max(np.linalg.eigvals(linearize(p, t).A).real) > 0.3
    traj = hold_fin(p, 1.5, t, 60.0)
    assert np.max(np.abs(traj - traj[0])) < 1e-6


def test_a_steady_dive_is_reproduced_by_simulation():
    """The trim for a 0.3 m/s dive: with its fin held the simulated vehicle dives at 0.3 m/s
    with w, q, theta constant."""
    p = load_vehicle_params("prestero2001")
    t = trim(p, 1.5, climb_rate=-0.3)
    assert t.theta < 0 and t.flight() == "diving at 0.30 m/s at 1.5 m/s"
    traj = hold_fin(p, 1.5, t, 20.0)
    rate = np.diff(traj[:, 3]) / 1e-3
    assert np.max(np.abs(rate - 0.3)) < 1e-6
    assert np.max(np.abs(traj[:, :3] - traj[0, :3])) < 1e-7


def test_linearize_equals_the_finite_difference_jacobian_of_the_plant():
    p = load_vehicle_params("prestero2001").replace(x_G=0.01, x_B=0.005)
    t = trim(p, 1.2, climb_rate=0.1, loads=(2.0, 0.5))
    m = linearize(p, t)
    x0 = np.array([t.w, 0.0, t.theta, 5.0, 0.0])
    h = 1e-8         # q|q| at q = 0 leaves a truncation error M_qq h / m55 in central differences
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(5)
        e[j] = h
        J[:, j] = (rhs(p, 1.2, x0 + e, t.fin, (2.0, 0.5)) - rhs(p, 1.2, x0 - e, t.fin,
                                                                (2.0, 0.5)))[:4] / (2 * h)
    Bfd = (rhs(p, 1.2, x0, t.fin + h, (2.0, 0.5)) - rhs(p, 1.2, x0, t.fin - h,
                                                        (2.0, 0.5)))[:4] / (2 * h)
    assert np.allclose(m.A, J, rtol=1e-6, atol=1e-6)
    assert np.allclose(m.B, Bfd, rtol=1e-6, atol=1e-6)
    assert m.operating_point == t.operating_point and m.U == 1.2


def test_linearize_of_the_neutral_vehicle_in_level_flight_is_eq4():
    p = load_vehicle_params("chen2019").replace(buoyancy=299.0)          # W = B, z_G = 0
    t = trim(p, 1.5)
    assert (t.w, t.theta, t.fin) == (0.0, 0.0, 0.0) and t.iterations == 0
    m, ref = linearize(p, t), linear_model(p, 1.5)
    assert np.allclose(m.A, ref.A, atol=1e-12) and np.allclose(m.B, ref.B, atol=1e-12)


def test_limits_and_the_warning_sentence():
    p = load_vehicle_params("prestero2001")
    slow = trim(p, 1.0, fin_limit=FIN_15)
    assert not slow.feasible and slow.fin_margin < 0
    assert slow.problems() == ["holding depth at 1 m/s needs -17.0 deg of fin; the limit is "
                               "15 deg"]
    steep = trim(p, 1.5, climb_rate=0.5, fin_limit=FIN_15, pitch_limit=math.radians(10))
    assert steep.fin_ok and not steep.pitch_ok
    assert steep.problems()[0].startswith("climbing at 0.50 m/s at 1.5 m/s needs 1")
    assert trim(p, 1.5, fin_limit=FIN_15).feasible


@pytest.mark.parametrize("kwargs, key, found", [
    ({"U": 0.0}, "U", "0.0"), ({"U": -1.0}, "U", "-1.0"), ({"U": math.nan}, "U", "nan"),
    ({"U": True}, "U", "True"), ({"U": 1.5, "climb_rate": math.inf}, "climb_rate", "inf"),
    ({"U": 1.5, "loads": (1.0,)}, "loads", "(1.0,)"),
    ({"U": 1.5, "loads": (1.0, "x")}, "loads[1]", "'x'"),
    ({"U": 1.5, "fin_limit": 0.0}, "fin_limit", "0.0"),
    ({"U": 0.2}, "U", "0.2 m/s: no such trim")])
def test_bad_input_gives_a_clear_message(kwargs, key, found):
    with pytest.raises(InputError) as err:
        trim(load_vehicle_params("prestero2001"), **kwargs)
    assert err.value.key == key and found in err.value.found


def test_linearize_refuses_a_trim_that_is_no_equilibrium_of_the_parameters():
    p = load_vehicle_params("prestero2001")
    for other in (load_vehicle_params("chen2019"), p.replace(M_uw=30.0)):   # same name too
        with pytest.raises(InputError, match="no equilibrium of them"):
            linearize(p, trim(other, 1.5))


def test_designs_made_on_a_trim_model_carry_its_operating_point():
    from afsmc.control import ADRC, LQR, PID
    from afsmc.design import adrc_design, lqr_design, pid_design
    p = load_vehicle_params("prestero2001")
    t = trim(p, 1.5)
    m = linearize(p, t)
    ctrls = [LQR(lqr_design(m, [1.0, 1.0, 1.0, 1.0], 10.0)),
             PID(pid_design(m, Kp_z=0.4, T_z=5.0, theta_max=0.5, w_theta=1.6, zeta=1.0)),
             ADRC(adrc_design(m, w_cz=0.3, w_oz=1.2, w_c=1.5, w_o=6.0, theta_max=0.5,
                              period=0.01))]
    assert all(c.operating_point == t.operating_point for c in ctrls)
    assert LQR(lqr_design(linear_model(p, 1.5), [1.0] * 4, 10.0)).operating_point == (0, 0, 0)


def test_mission_steady_rates_of_the_reference():
    sea = Mission.seabed([0.0, 100.0], [20.0, 20.0], 3.0)
    assert sea.steady_rates(1.5, 17.0) == (0.0, 0.0)       # starts on its reference


def test_mission_steady_rates():
    assert Mission.constant(10.0).steady_rates(1.5, 10.0) == (0.0, 0.0)
    assert Mission.constant(10.0).steady_rates(1.5, 0.0) == (0.0, 0.0)          # raw step
    assert Mission.constant(10.0, max_rate=0.3).steady_rates(1.5, 0.0) == (0.3, 0.0)
    assert Mission.yoyo(5.0, 15.0, 0.25, 2).steady_rates(1.5) == pytest.approx((0.25, 0.25))
    assert Mission.ramp(0.0, 10.0, 0.0, 20.0, max_rate=0.3).steady_rates(1.5) == (0.3, 0.0)
    sea = Mission.seabed([0.0, 100.0, 200.0], [20.0, 10.0, 20.0], 5.0)
    assert sea.steady_rates(2.0) == pytest.approx((0.2, 0.2))      # slope 0.1 at 2 m/s


def test_nonlinear_rhs_cached_by_the_kernel_is_safe_to_call_from_python(tmp_path):
    """The kernel is compiled without reference counting (``_nrt=False``), its callees
    inherit that, and the disk cache serves that build to every later caller; when the
    right-hand side returned its output array, a reference-counting caller in the next
    process released the array twice and corrupted the heap (found when the trim solver ran
    after a simulation). Compile a caller like the kernel, then trim and step the plant in a
    fresh process on the same cache."""
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    like_kernel = (
        "import numba, numpy as np\n"
        "from afsmc.models import Disturbance, no_uncertainty\n"
        "from afsmc.params import load_vehicle_params\n"
        "from afsmc.sim.plant import PlantKind, plant_batch, rk4_step\n"
        "@numba.njit(_nrt=False)\n"
        "def kernel(x, pb, k1, k2, k3, k4, xs):\n"
        "    rk4_step(0.0, x, -0.1, 1e-3, pb, 0, k1, k2, k3, k4, xs)\n"
        "p = load_vehicle_params('prestero2001')\n"
        "pb = plant_batch(PlantKind.NONLINEAR, [p], 1.5, [no_uncertainty()], [Disturbance()],"
        " [0])\n"
        "kernel(np.zeros(5), pb, *[np.zeros(5) for _ in range(5)])\n")
    after = (
        "import math, numpy as np\n"
        "from afsmc.params import load_vehicle_params\n"
        "from afsmc.design import trim\n"
        "from afsmc.models import Disturbance, no_uncertainty\n"
        "from afsmc.sim.plant import PlantKind, plant_batch, rk4_step\n"
        "p = load_vehicle_params('prestero2001')\n"
        "t = [trim(p, 1.0 + 0.01 * k) for k in range(50)][-1]\n"
        "pb = plant_batch(PlantKind.NONLINEAR, [p], t.U, [no_uncertainty()], [Disturbance()],"
        " [0])\n"
        "x = np.array([t.w, 0.0, t.theta, 10.0, 0.0]); ks = [np.zeros(5) for _ in range(5)]\n"
        "for k in range(20000):\n"
        "    rk4_step(k * 1e-3, x, t.fin, 1e-3, pb, 0, *ks)\n"
        "print('ok' if np.all(np.isfinite(x)) else 'nan')\n")
    for code in (like_kernel, after):
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "ok"


# -- scenarios: the design point, feasibility warnings and "tracking lost" ------------------
from afsmc.scenario import FeasibilityWarning, Scenario                    # noqa: E402
from afsmc.scenario.controller_specs import CONTROLLER_TYPES                 # noqa: E402
from afsmc.sim import RunStatus                                              # noqa: E402

HOLD = """schema_version = 1
name = "hold"
duration = 60.0
dt = 0.001
window = [40.0, 60.0]
max_pitch_deg = 90.0
log_every = 100

[plant]
model = "nonlinear"
parameters = "prestero2001"
speed = 1.5
design_point = "{point}"
initial = {{ z = 10.0 }}

[controller]
type = "lqr"
period = 0.01
anti_windup = true

[fins]
max_deg = 15.0
rate_deg_s = 30.0
tau = 0.05

[mission]
type = "constant"
depth = 10.0
"""


def _hold(tmp_path, point: str) -> Scenario:
    path = tmp_path / f"hold_{point}.toml"
    path.write_text(HOLD.format(point=point))
    return Scenario.load(path)


def test_a_design_about_the_trim_carries_its_fin_as_feed_forward(tmp_path):
    """LQR has no integrator: designed about the origin it holds the 7 N buoyant vehicle
    0.33 m off depth (measured); designed about the trim (the linearisation there, the trim
    fin as feed-forward) it holds depth."""
    origin, about = _hold(tmp_path, "origin"), _hold(tmp_path, "trim")
    t = trim(about.base_vehicle(), 1.5)
    assert about.operating_point() == t.operating_point
    assert np.allclose(about.design_model().A, linearize(about.base_vehicle(), t).A)
    sse = {}
    for sc in (origin, about):
        ctrl = sc.controller()
        res = sc.run(controller=ctrl)
        assert res.ok[0], res.message(0)
        sse[sc.spec.plant.design_point] = res.metrics["steady_state_error"][0]
    assert abs(sse["origin"]) > 0.2 and abs(sse["trim"]) < 1e-3, sse


def test_every_law_flies_deviations_from_its_operating_point(tmp_path, monkeypatch):
    """Contract: a law built about (w0, theta0, fin0) and fed y + (w0, 0, theta0, 0) commands
    fin0 plus what the same law about the origin commands for y, step after step (no fin
    limit: anti-windup acts on the total command, so a saturated step would differ)."""
    path = tmp_path / "free.toml"
    path.write_text(HOLD.format(point="origin").replace("max_deg = 15.0", "max_deg = inf")
                    .replace("anti_windup = true", "anti_windup = false"))
    sc = Scenario.load(path)
    op = trim(sc.base_vehicle(), 1.5).operating_point
    ys = np.array([[0.01, 0.02, 0.05, 10.3], [0.0, -0.01, 0.02, 10.2], [-0.02, 0.0, 0.0, 10.1]])
    shift = np.array([op.w, 0.0, op.theta, 0.0])
    model = sc.design_model()
    about_op = dataclasses.replace(model, operating_point=op)     # same A, B; moved to op
    for name in CONTROLLER_TYPES:
        plain, _ = sc.controller_named(name)
        monkeypatch.setattr(Scenario, "design_model", lambda self: about_op)
        moved, _ = sc.controller_named(name)
        monkeypatch.undo()
        assert moved.operating_point == op and plain.operating_point == (0.0, 0.0, 0.0)
        assert moved.describe()["operating_point"]["fin_deg"] == pytest.approx(
            math.degrees(op.fin))
        s1, s2 = plain.init(), moved.init()
        for y in ys:
            u1, s1, _ = plain.step(y, 10.0, s1)
            u2, s2, _ = moved.step(y + shift, 10.0, s2)
            assert u2 == pytest.approx(u1 + op.fin, abs=1e-12), name


def test_design_point_trim_needs_the_nonlinear_plant_and_a_trim(tmp_path):
    from afsmc.scenario.load import load_scenario
    text = HOLD.format(point="trim")
    bad = tmp_path / "linear.toml"
    bad.write_text(text.replace('model = "nonlinear"', 'model = "linear"'))
    with pytest.raises(InputError) as err:
        load_scenario(bad)
    assert err.value.key == "plant.design_point"
    slow = tmp_path / "slow.toml"
    slow.write_text(text.replace("speed = 1.5", "speed = 0.2"))
    with pytest.raises(InputError) as err:
        Scenario.load(slow).check()
    assert err.value.key == "plant.design_point" and "no such trim" in err.value.found


def test_the_slow_hold_is_flagged_and_ends_tracking_lost():
    """The issue's case: holding 10 m at 1.0 m/s on +-15 deg fins needs -17 deg of fin. The
    run warns before it starts, flies on, and ends "tracking lost" at the moment its depth
    error had stayed beyond 1 m for 30 s (checked against its own log)."""
    sc = Scenario.load("slow_hold_infeasible")
    assert sc.feasibility_warnings() == [
        "holding depth at 1 m/s needs -17.0 deg of fin; the limit is 15 deg"]
    with pytest.warns(FeasibilityWarning, match="needs -17.0 deg of fin"):
        res = sc.run()
    assert res.status[0] is RunStatus.TRACKING_LOST and not res.ok[0]
    ser = res.series(0)
    assert ser["t"][-1] == pytest.approx(sc.spec.duration)          # it flew to the end
    out = np.abs(ser["z_ref"] - ser["z"]) > 1.0
    first_out = ser["t"][np.argmax(out)]
    assert np.all(out[ser["t"] >= first_out])                        # and never came back
    assert res.t_diverged[0] == pytest.approx(first_out + 30.0, abs=0.011)   # log every 10 ms
    assert "tracking lost" in res.message(0) and f"{res.t_diverged[0]:.4f}" in res.message(0)
    assert np.mean(np.abs(ser["u_fin"]) >= math.radians(15) - 1e-9) > 0.8   # pinned


def test_shipped_scenarios_that_fly_inside_their_envelope_do_not_warn():
    from afsmc.scenario import shipped_scenarios
    for name in shipped_scenarios():
        sc = Scenario.load(name)
        expected = ["holding depth at 1 m/s needs -17.0 deg of fin; the limit is 15 deg"] \
            if name == "slow_hold_infeasible" else []
        assert sc.feasibility_warnings() == expected, name
    yoyo = Scenario.load("yoyo_noise_waves")
    kinds = [t.climb_rate for t in yoyo.feasibility()]
    assert kinds == [0.0, pytest.approx(-0.3), pytest.approx(0.3)]   # level, dive, climb


# -- afsmc envelope -------------------------------------------------------------------------
def test_envelope_command_writes_the_sweeps_and_the_minimum_speed(tmp_path, capsys):
    import csv
    import json
    from afsmc.cli import main
    out = tmp_path / "env"
    assert main(["envelope", "prestero2001", "--fin-max-deg", "15", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    record = json.loads((out / "envelope.json").read_text())
    v = record["min_speed_level_flight"]
    assert f"every speed from {v:.3f} m/s to 3 m/s holds depth" in printed
    # the minimum speed is where level flight needs exactly the fin limit
    assert 1.0 < v < 1.2
    assert abs(math.degrees(trim(load_vehicle_params("prestero2001"), v).fin)) == \
        pytest.approx(15.0, abs=0.01)
    rows = list(csv.DictReader((out / "envelope.csv").open()))
    level = [r for r in rows if r["sweep"] == "speed"]
    climbs = [r for r in rows if r["sweep"] == "climb_rate"]
    assert len(level) == len(climbs) == 55 and (out / "envelope.png").stat().st_size > 10_000
    at = {float(r["U"]): r for r in level}
    assert round(float(at[1.5]["fin_deg"]), 1) == -9.1 and at[1.5]["feasible"] == "yes"
    assert at[0.3]["feasible"] == "no trim" and at[0.3]["fin_deg"] == ""
    assert all(float(r["U"]) == 1.5 for r in climbs)
    # feasibility in the CSV is the limit test on its own numbers
    for r in rows:
        if r["feasible"] in ("yes", "no"):
            assert (r["feasible"] == "yes") == (abs(float(r["fin_deg"])) <= 15.0)


@pytest.mark.parametrize("args, key", [
    (["--fin-max-deg", "0"], "--fin-max-deg"), (["--pitch-max-deg", "-5"], "--pitch-max-deg"),
    (["--speed-range", "2", "1"], "--speed-range"), (["--speed", "0"], "--speed")])
def test_envelope_refuses_bad_options(tmp_path, capsys, args, key):
    from afsmc.cli import main
    out = tmp_path / "env"
    assert main(["envelope", "prestero2001", *args, "--out", str(out)]) == 2
    assert key in capsys.readouterr().err and not out.exists()


def test_envelope_names_a_missing_parameter_set(tmp_path, capsys):
    from afsmc.cli import main
    assert main(["envelope", "no_such_set", "--out", str(tmp_path / "e")]) == 2
    assert "no such set or file" in capsys.readouterr().err


def test_compare_warns_once_and_reports_tracking_lost(tmp_path, capsys):
    import csv
    import json
    from afsmc.cli import main
    out = tmp_path / "cmp"
    assert main(["compare", "slow_hold_infeasible", "--controllers", "afsmc,lqi",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("needs -17.0 deg of fin; the limit is 15 deg") == 1
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert [r["status"] for r in rows] == ["tracking_lost", "tracking_lost"]
    assert all(float(r["IAE"]) > 100 for r in rows)     # it flew to the end: metrics kept
    assert all(30.0 < float(r["t_diverged"]) < 200.0 for r in rows)
    record = json.loads((out / "comparison.json").read_text())
    assert all(c["notes"]["feasibility"].startswith("holding depth at 1 m/s")
               for c in record["controllers"])
    assert "- all: feasibility: holding depth at 1 m/s" in (out / "comparison.md").read_text()


def lost_at(t, e_abs, tol, hold):
    """The rule of afsmc.sim.closed_loop.RunLimits, written again over a logged series: the
    time at which tracking is lost, or None."""
    t_out, e_out = -1.0, 0.0
    for tk, ek in zip(t, e_abs):
        if ek > tol:
            if t_out < 0.0 or ek <= e_out - tol:
                t_out, e_out = tk, ek
            elif tk - t_out > hold:
                return tk
        else:
            t_out = -1.0
    return None


def _variant(name, **update):
    sc = Scenario.load(name)
    return Scenario(sc.spec.model_copy(update=update), sc.folder, sc.source)


def test_the_kernel_loses_tracking_exactly_where_the_rule_says():
    """Noisy yo-yo in waves (the error leaves and re-enters the band many times) and the slow
    hold, at several tolerances: the kernel's status and time equal the rule applied to the
    logged error, sample by sample."""
    from afsmc.scenario.schema import TrackingSpec
    cases = 0
    for name, dur in (("yoyo_noise_waves", 120.0), ("slow_hold_infeasible", 80.0)):
        for tol, hold in ((0.02, 2.0), (0.05, 1.0), (0.3, 5.0), (1.0, 30.0)):
            sc = _variant(name, duration=dur, log_every=1, window=None,
                          tracking=TrackingSpec(error=tol, time=hold))
            res = sc.run(controller=sc.controller(), warn=False)
            ser = res.series(0)
            e = np.abs(ser["z_ref"] - ser["z"])
            exits = int(np.sum(np.diff((e > tol).astype(int)) == 1))
            expected = lost_at(ser["t"], e, tol, hold)
            if expected is None:
                assert res.status[0] is RunStatus.OK, (name, tol, hold, res.message(0))
            else:
                assert res.status[0] is RunStatus.TRACKING_LOST, (name, tol, hold)
                assert res.t_diverged[0] == expected
                cases += exits > 1
    assert cases >= 1          # at least one loss came after the error had been back in


def test_a_large_step_being_closed_is_not_lost():
    """A raw 40 m step (1 m -> 41 m) at 1.5 m/s takes PID about a minute to close, far beyond 30 s out of
    the 1 m band, but the error keeps shrinking: the run ends "ok"."""
    sc = _variant("slow_hold_infeasible", duration=120.0, plant=Scenario.load(
        "slow_hold_infeasible").spec.plant.model_copy(update={"speed": 1.5, "initial":
        Scenario.load("slow_hold_infeasible").spec.plant.initial.model_copy(update={"z": 1.0})}),
        mission=Scenario.load("slow_hold_infeasible").spec.mission.model_copy(
            update={"depth": 41.0}))
    assert sc.feasibility_warnings() == []
    res = sc.run(controller=sc.controller_named("pid")[0])
    ser = res.series(0)
    e = np.abs(ser["z_ref"] - ser["z"])
    assert ser["t"][np.argmax(e <= 1.0)] > 40.0                # out of the band for > 30 s
    assert res.status[0] is RunStatus.OK and abs(ser["z"][-1] - 41.0) < 0.1


def test_divergence_after_a_loss_of_tracking_is_reported_as_divergence():
    from afsmc.scenario.schema import TrackingSpec
    base = _variant("nonlinear_step_paper_gains", log_every=1,
                    tracking=TrackingSpec(error=math.inf, time=1.0))
    first = base.run(warn=False)
    assert first.status[0] is RunStatus.DIVERGED_PITCH
    ser = first.series(0)
    e = np.abs(ser["z_ref"] - ser["z"])
    pairs = [(tol, hold) for tol in (0.5, 0.2, 0.05) for hold in (2.0, 1.0, 0.5)
             if (lost_at(ser["t"], e, tol, hold) or math.inf) < first.t_diverged[0]]
    assert pairs                                   # tracking is lost before it diverges
    tol, hold = pairs[0]
    res = _variant("nonlinear_step_paper_gains", tracking=TrackingSpec(error=tol, time=hold)
                   ).run(warn=False)
    assert res.status[0] is RunStatus.DIVERGED_PITCH
    assert res.t_diverged[0] == first.t_diverged[0]


def test_envelope_names_the_option_and_sweeps_a_speed_without_trim(tmp_path, capsys):
    from afsmc.cli import main
    assert main(["envelope", "prestero2001", "--heave-force", "nan", "--out",
                 str(tmp_path / "a")]) == 2
    assert "--heave-force" in capsys.readouterr().err
    out = tmp_path / "b"
    assert main(["envelope", "prestero2001", "--speed", "0.2", "--out", str(out)]) == 0
    assert "at 0.2 m/s: no feasible steady climb or dive" in capsys.readouterr().out


def test_anti_windup_looks_at_the_total_command(tmp_path, monkeypatch):
    """LQI about the trim (fin0 = -9.1 deg, fins +-15 deg): its integral is held when
    fin0 + its deviation command is beyond the limit, although the deviation alone is not."""
    sc = _hold(tmp_path, "origin")
    op = trim(sc.base_vehicle(), 1.5).operating_point
    about_op = dataclasses.replace(sc.design_model(), operating_point=op)
    monkeypatch.setattr(Scenario, "design_model", lambda self: about_op)
    lqi, _ = sc.controller_named("lqi")
    limit = math.radians(15.0)
    shift = np.array([op.w, 0.0, op.theta, 0.0])
    state = lqi.init()
    for dz, held in ((0.02, False), (0.4, True), (-0.4, False)):
        y = shift + np.array([0.0, 0.0, 0.0, 10.0 + dz])
        u, new, _ = lqi.step(y, 10.0, state)
        total_beyond = abs(u) >= limit
        assert total_beyond == held and abs(u - op.fin) < limit, (dz, u)
        assert (new[0] == state[0]) == held, dz
        state = new
