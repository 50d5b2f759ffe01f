"""Trim, linearisation about it, the envelope, feasibility warnings and "tracking lost"."""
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
    """60 s with the trim fin held: the state stays put within 1e-6 (the vehicle is
    open-loop unstable at this speed, eigenvalues 0.385 +- 0.377j, so this also says that
    the trim is exact to round-off: an error of 1e-12 would have grown past 1e-3)."""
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


def test_linearize_refuses_a_trim_of_another_vehicle():
    t = trim(load_vehicle_params("chen2019"), 1.5)
    with pytest.raises(InputError, match="a trim of 'prestero2001'"):
        linearize(load_vehicle_params("prestero2001"), t)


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
        "pb = plant_batch(PlantKind.NONLINEAR, [p], 1.5, [no_uncertainty()], [Disturbance()], [0])\n"
        "kernel(np.zeros(5), pb, *[np.zeros(5) for _ in range(5)])\n")
    after = (
        "import math, numpy as np\n"
        "from afsmc.params import load_vehicle_params\n"
        "from afsmc.design import trim\n"
        "from afsmc.models import Disturbance, no_uncertainty\n"
        "from afsmc.sim.plant import PlantKind, plant_batch, rk4_step\n"
        "p = load_vehicle_params('prestero2001')\n"
        "t = [trim(p, 1.0 + 0.01 * k) for k in range(50)][-1]\n"
        "pb = plant_batch(PlantKind.NONLINEAR, [p], t.U, [no_uncertainty()], [Disturbance()], [0])\n"
        "x = np.array([t.w, 0.0, t.theta, 10.0, 0.0]); ks = [np.zeros(5) for _ in range(5)]\n"
        "for k in range(20000):\n"
        "    rk4_step(k * 1e-3, x, t.fin, 1e-3, pb, 0, *ks)\n"
        "print('ok' if np.all(np.isfinite(x)) else 'nan')\n")
    for code in (like_kernel, after):
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "ok"
