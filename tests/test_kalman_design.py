"""The depth-plane Kalman filter's design (afsmc.design.kalman): discretisation against
independent integrations, the steady state against its own recursion, the trim target, the
sequential update against the joint one, and the refusals."""
import math
import sys

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm
from scipy.signal import cont2discrete

from afsmc.design import KalmanDesign, KalmanNoise, kalman_design, sequential_update, \
    steady_gain_by_iteration
from afsmc.design.kalman import augmented_model, trim_target
from afsmc.errors import DesignError, InputError
from afsmc.models import linear_model
from afsmc.params import load_vehicle_params

DT = 0.1


@pytest.fixture(scope="module")
def model():
    return linear_model(load_vehicle_params("chen2019"), 1.5)


@pytest.fixture(scope="module")
def design(model):
    return kalman_design(model, DT)


def rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def test_disturbance_enters_as_the_linear_plant_adds_it(model):
    """(KF-1): E d is what the compiled linear plant adds to [w', q'] for loads d."""
    from afsmc.models import Disturbance, no_uncertainty
    from afsmc.sim.plant import PlantKind, linear_plant_rhs, plant_batch
    p = model.params
    batch = plant_batch(PlantKind.LINEAR, [p], model.U, [no_uncertainty()],
                        [Disturbance(heave_force=10.0, pitch_moment=-3.0)])
    dx = np.zeros(5)
    linear_plant_rhs(0.0, np.zeros(5), 0.0, batch.rows[0], batch.waves, 0, dx)
    E = augmented_model(model)[2]
    assert np.allclose(dx[:4], E @ [10.0, -3.0], rtol=1e-13, atol=0)
    assert np.allclose(E[:2], np.linalg.inv(p.R), rtol=1e-14) and not np.any(E[2:])


def test_zero_order_hold_equals_cont2discrete_and_rk4(design):
    Ac, Bc = design.Ac, design.Bc
    Ad, Bd, *_ = cont2discrete((Ac, Bc[:, None], np.eye(6), np.zeros((6, 1))), DT, "zoh")
    assert rel(design.Ad, Ad) < 1e-12 and rel(design.Bd, Bd.ravel()) < 1e-12
    # RK4 on X' = M X, M = [[Ac, Bc], [0, 0]], X(0) = I: X(dt) = [[Ad, Bd], [0, 1]]
    M = np.zeros((7, 7))
    M[:6, :6], M[:6, 6] = Ac, Bc
    X, n = np.eye(7), 400
    h = DT / n
    for _ in range(n):
        k1 = M @ X
        k2 = M @ (X + 0.5 * h * k1)
        k3 = M @ (X + 0.5 * h * k2)
        k4 = M @ (X + h * k3)
        X = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert rel(design.Ad, X[:6, :6]) < 1e-12 and rel(design.Bd, X[:6, 6]) < 1e-12


def test_van_loan_equals_the_integral(design):
    Ac, Qc = design.Ac, design.Qc
    Qd, err = quad_vec(lambda t: expm(Ac * t) @ Qc @ expm(Ac * t).T, 0.0, DT, epsabs=0,
                       epsrel=1e-12)
    assert rel(design.Qd, Qd) < 1e-9
    assert np.allclose(design.Qd, design.Qd.T, rtol=0, atol=0)
    assert np.linalg.eigvalsh(design.Qd).min() > 0       # every state driven, through Ac


@pytest.mark.parametrize("sequential", [True, False])
def test_riccati_recursion_reaches_the_dare(design, sequential):
    P, K = steady_gain_by_iteration(design, sequential=sequential)
    assert rel(K, design.K_ss) < 1e-9
    assert rel(P, design.P_prior) < 1e-9
    assert design.dare_residual < 1e-12 * np.abs(design.P_prior).max()
    assert design.K_ss.shape == (6, 4) and design.P_post.shape == (6, 6)
    assert np.linalg.eigvalsh(design.P_post).min() > 0
    assert np.all(np.diag(design.P_post) <= np.diag(design.P_prior))


def test_recursion_refuses_bad_settings_and_reports_no_convergence(design):
    with pytest.raises(InputError, match="'tol'"):
        steady_gain_by_iteration(design, tol=0.0)
    with pytest.raises(InputError, match="'max_iter'"):
        steady_gain_by_iteration(design, max_iter=0)
    with pytest.raises(DesignError, match="did not converge in 3 steps"):
        steady_gain_by_iteration(design, max_iter=3)


def test_poles_and_observability(design):
    assert design.spectral_radius < 1
    assert np.allclose(np.sort_complex(design.poles), np.sort_complex(np.linalg.eigvals(
        (np.eye(6) - design.K_ss @ design.H) @ design.Ad)), rtol=1e-12)
    assert design.observability_rank == 6
    # z' = w - U theta gives w from depth and pitch: the offsets stay observable without a DVL
    assert design.observability_rank_without_dvl == 6 and design.observable_without_dvl
    assert np.all(design.time_constants() > 0)


def test_observability_rank_sees_an_unobservable_disturbance(model):
    """A pitch-only sensor set (theta) cannot tell the depth, so the rank drops."""
    from afsmc.design.kalman import observability_rank
    d = kalman_design(model, DT)
    assert observability_rank(d.Ad, d.H[[2]]) < 6


def test_a_10_newton_offset_converges(design):
    """The defaults' claim (KalmanNoise): +10 N of heave force estimated to 5 % in < 10 s
    (a-posteriori error of the steady-state filter, noiseless), and the noisy estimate's
    mean over 20-30 s within 1.5 N (0.67 N standard deviation)."""
    F = (np.eye(6) - design.K_ss @ design.H) @ design.Ad
    e, last = np.array([0, 0, 0, 0, -10.0, 0]), 0
    for k in range(1, 301):
        e = F @ e
        if abs(e[4]) > 0.5:
            last = k
    assert last * DT < 10.0
    rng = np.random.default_rng(7)
    Lq = np.linalg.cholesky(design.Qd)
    sd = np.sqrt(design.R)
    e, err = np.array([0, 0, 0, 0, -10.0, 0]), []
    I_KH = np.eye(6) - design.K_ss @ design.H
    for _ in range(300):
        e = I_KH @ (design.Ad @ e + Lq @ rng.standard_normal(6)) \
            - design.K_ss @ (sd * rng.standard_normal(4))
        err.append(e[4])
    assert abs(np.mean(err[200:])) < 1.5
    assert math.sqrt(design.P_post[4, 4]) < 1.0


def test_trim_target_is_an_equilibrium(model, design):
    rng = np.random.default_rng(3)
    A, B, E, U = model.A, model.B, design.E, model.U
    for _ in range(20):
        d = rng.normal(0, [20.0, 5.0])
        w, theta, u = design.G_trim @ d
        x = np.array([w, 0.0, theta, rng.normal()])          # any reference depth
        terms = [A @ x, B * u, E @ d]
        scale = max(np.abs(t).max() for t in terms)
        assert np.abs(sum(terms)).max() <= 1e-12 * scale
        assert w == pytest.approx(U * theta, rel=1e-15)


def test_trim_target_refuses_a_fin_without_authority(model):
    from dataclasses import replace
    B = np.array(model.B)
    B[:2] = 0.0
    with pytest.raises(DesignError, match="singular"):
        trim_target(replace(model, B=B))


@pytest.mark.parametrize("mask", [(1, 1, 1, 1), (0, 1, 1, 1), (1, 0, 0, 1), (0, 0, 0, 0)])
def test_sequential_update_equals_the_joint_update(design, mask):
    rng = np.random.default_rng(11)
    x = rng.normal(size=6)
    P = design.P_prior
    y = design.H @ x + np.sqrt(design.R) * rng.normal(size=4) * 3
    m = np.array(mask, dtype=bool)
    xs, Ps, nis, dof = sequential_update(x, P, y, m, design.H, design.R)
    H, R = design.H[m], np.diag(design.R[m])
    if not m.any():
        assert np.array_equal(xs, x) and np.array_equal(Ps, P) and nis == 0 and dof == 0
        return
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    nu = y[m] - H @ x
    xj = x + K @ nu
    J = np.eye(6) - K @ H
    Pj = J @ P @ J.T + K @ R @ K.T
    assert rel(xs, xj) < 1e-12 and rel(Ps, Pj) < 1e-12
    assert nis == pytest.approx(nu @ np.linalg.solve(S, nu), rel=1e-12)
    assert dof == m.sum()


def test_defaults_and_their_matrices():
    n = KalmanNoise()
    assert (n.z_std, n.w_std) == (0.02, 0.026)
    assert np.array_equal(n.R, np.array([0.026, n.q_std, n.theta_std, 0.02]) ** 2)
    assert np.array_equal(np.diag(n.Qc)[2:4], [0.0, 0.0])


@pytest.mark.parametrize(("key", "value", "match"), [
    ("heave_accel", -1.0, ">= 0"), ("pitch_moment_walk", math.nan, ">= 0"),
    ("heave_force_walk", math.inf, ">= 0"), ("pitch_accel", "0.1", ">= 0"),
    ("z_std", 0.0, "R > 0"), ("w_std", -0.1, "> 0"), ("theta_std", math.nan, "> 0"),
    ("q_std", True, "> 0")])
def test_bad_noise_is_refused_naming_the_key(key, value, match):
    with pytest.raises(InputError, match=match) as info:
        KalmanNoise(**{key: value})
    assert info.value.key == f"noise.{key}"


def test_zero_process_noise_is_allowed_and_a_design_refuses_bad_arguments(model):
    KalmanNoise(heave_accel=0.0)
    with pytest.raises(InputError, match="'dt'"):
        kalman_design(model, 0.0)
    with pytest.raises(InputError, match="'dt'"):
        kalman_design(model, math.nan)
    with pytest.raises(InputError, match="'noise'"):
        kalman_design(model, DT, noise={"z_std": 0.02})
    with pytest.raises(InputError, match="'model'"):
        kalman_design("chen2019", DT)


def test_no_process_noise_on_the_offsets_gives_no_stabilising_solution(model):
    """Without the offsets' random walks, dZ and dM are constants no noise drives: the
    steady-state filter stops estimating them (its gain on them 0, their poles on the unit
    circle to rounding)."""
    noise = KalmanNoise(heave_force_walk=0.0, pitch_moment_walk=0.0)
    with pytest.raises(DesignError, match="unit circle"):
        kalman_design(model, DT, noise)


def test_the_design_is_frozen(design):
    assert isinstance(design, KalmanDesign)
    with pytest.raises(AttributeError):
        design.dt = 0.2
    with pytest.raises(ValueError):
        design.K_ss[0, 0] = 1.0


def test_docstrings():
    """The module's public names pass tests/test_docstrings.py's checks."""
    import importlib.util
    from pathlib import Path
    spec = importlib.util.spec_from_file_location(
        "docstring_checks", Path(__file__).with_name("test_docstrings.py"))
    checks = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = checks               # for its dataclass
    try:
        spec.loader.exec_module(checks)
    finally:
        sys.modules.pop(spec.name, None)
    mine = [it for it in checks.ITEMS if it.qualname.startswith("afsmc.design.kalman.")]
    assert len(mine) >= 8
    bad = [f"{it.qualname}: {p}" for it in mine for c in checks.CHECKS
           for p in checks.problems(it, c)]
    assert not bad, "\n".join(bad)
