"""Eqs. (6)-(15): regular form, sliding surface, K/H/L, Riccati, with python-control as oracle."""
import control
import numpy as np
import pytest
from scipy.linalg import expm

from afsmc.design import regular_form, sliding_surface, smc_design, solve_riccati
from afsmc.errors import DesignError

PAPER_C1 = [1.02, -1.0, -1.46]


@pytest.mark.parametrize("method", ["qr", "paper"])
def test_eq6_7_regular_form(model, method):
    rf = regular_form(model.A, model.B, method)
    M = rf.M
    assert np.abs(M @ M.T - np.eye(4)).max() < 1e-14          # orthogonal
    MB = M @ model.B
    assert np.abs(MB[:3]).max() < 1e-15 and MB[3] == pytest.approx(rf.B2[0, 0])
    assert rf.B2[0, 0] > 0
    Ah = M @ model.A @ M.T
    assert np.allclose(np.block([[rf.A11, rf.A12], [rf.A21, rf.A22]]), Ah, atol=1e-15)
    # similarity transform keeps the open-loop poles
    assert np.allclose(np.sort_complex(np.linalg.eigvals(Ah)),
                       np.sort_complex(np.linalg.eigvals(model.A)), atol=1e-12)


def test_regular_form_refuses_non_orthogonal(model):
    with pytest.raises(DesignError, match="orthogonal"):
        regular_form(model.A, model.B, 2 * np.eye(4))


def test_eq9_paper_C1_needs_its_transform(model):
    # reading R5: the paper's C1 gives a stable sliding mode with the "paper" M ...
    s = sliding_surface(regular_form(model.A, model.B, "paper"), C1=PAPER_C1)
    assert np.all(s.poles.real < 0)
    assert s.poles == pytest.approx(np.sort_complex(
        np.array([-2.08247495, -0.28533418 - 1.09891759j, -0.28533418 + 1.09891759j])), abs=1e-7)
    # ... and is refused, with a clear message, with the Householder M
    with pytest.raises(DesignError, match="left half-plane"):
        sliding_surface(regular_form(model.A, model.B, "qr"), C1=PAPER_C1)


@pytest.mark.parametrize("poles", [[-1, -2, -3], [-0.5, -1 + 1j, -1 - 1j]])
def test_eq9_pole_placement(model, poles):
    rf = regular_form(model.A, model.B, "qr")
    s = sliding_surface(rf, poles=poles)
    achieved = np.sort_complex(np.linalg.eigvals(rf.A11 - rf.A12 @ s.C1))
    assert np.abs(achieved - np.sort_complex(np.array(poles, complex))).max() < 1e-9
    assert s.placement_error < 1e-9
    # oracle: python-control's place gives the same gain (single input: unique)
    assert np.allclose(control.place(rf.A11, rf.A12, poles), s.C1, atol=1e-8)


def test_eq9_refuses_unstable_request(model):
    rf = regular_form(model.A, model.B, "qr")
    with pytest.raises(DesignError, match="left half-plane"):
        sliding_surface(rf, poles=[-1, -2, 0.5])
    with pytest.raises(DesignError, match="exactly one"):
        sliding_surface(rf)


def test_eq15_riccati_general_form(design):
    assert design.riccati_residual < 1e-10
    Ks, B2, Q = design.K_star[0, 0], design.B2[0, 0], design.Q[0, 0]
    closed = (Ks + np.sqrt(Ks**2 + B2**2 * Q)) / B2**2            # scalar root, P > 0
    assert design.P[0, 0] == pytest.approx(closed, rel=1e-12)
    P_ctrl, _, _ = control.care(design.K_star, design.B2, design.Q)
    assert np.allclose(P_ctrl, design.P, rtol=1e-10)
    # matrix case: 2x2
    P, res = solve_riccati(-np.eye(2), np.array([[1.0, 0.2], [0.0, 1.5]]), np.diag([2.0, 1.0]))
    assert res < 1e-10 and np.all(np.linalg.eigvalsh(P) > 0)


def test_eq10_s_dot_identity(model, design, rng):
    """s' = K s + L x1 + B2 u on the nominal model (eq. (10) with D = eta = 0), corrected L."""
    M, C1 = design.M, design.C1[0]
    for _ in range(10):
        x, u = rng.normal(size=4), rng.normal()
        xdot = model.A @ x + model.B * u
        xh, xhdot = M @ x, M @ xdot
        s = C1 @ xh[:3] + xh[3]
        s_dot = C1 @ xhdot[:3] + xhdot[3]
        predicted = design.K[0, 0] * s + design.L[0] @ xh[:3] + design.B2[0, 0] * u
        assert s_dot == pytest.approx(predicted, abs=1e-12)
    # the paper's printed L = A12 - A22 C1 + C1 H would not satisfy it (reading R7)
    rf = regular_form(model.A, model.B, "paper")
    printed = rf.A12.T - rf.A22 @ design.C1 + design.C1 @ design.H
    assert np.abs(printed - design.L).max() > 0.1


def test_eq12_13_equivalent_control_gives_K_star(model, design):
    """With u = u_eq alone on the nominal model, s(t) = s(0) exp(K* t) (eq. (13))."""
    M, C1, B2 = design.M, design.C1[0], design.B2[0, 0]
    F = -(design.L[0] @ M[:3] + (design.K - design.K_star)[0, 0] * (C1 @ M[:3] + M[3])) / B2
    Acl = model.A + np.outer(model.B, F)          # u_eq is linear in x
    x0 = np.array([0.02, 0.04, 0.1, 2.0])
    s_of = lambda x: C1 @ (M @ x)[:3] + (M @ x)[3]  # noqa: E731
    for t in (0.5, 1.0, 3.0):
        assert s_of(expm(Acl * t) @ x0) == pytest.approx(s_of(x0) * np.exp(-t), rel=1e-9)


def test_design_refusals(model):
    rf = regular_form(model.A, model.B, "paper")
    s = sliding_surface(rf, C1=PAPER_C1)
    with pytest.raises(DesignError, match="Hurwitz"):
        smc_design(rf, s, K_star=0.5)
    with pytest.raises(DesignError, match="positive definite"):
        smc_design(rf, s, Q=-1)
    with pytest.raises(DesignError, match="sigma"):
        smc_design(rf, s, sigma=0)


def test_single_input_pole_placement_agrees_with_scipy(rng):
    """Ackermann's formula (the single-input path of sliding_surface) against SciPy's
    place_poles on random controllable systems of 2-5 states, real and complex poles."""
    from scipy.signal import place_poles

    from afsmc.design.surface import ackermann_gain
    for _ in range(100):
        k = int(rng.integers(2, 6))
        A, b = rng.normal(size=(k, k)), rng.normal(size=(k, 1))
        poles = -np.sort(rng.uniform(0.2, 3.0, k)).astype(complex)
        if rng.random() < 0.5:
            poles[:2] = complex(poles[0].real, 0.8), complex(poles[0].real, -0.8)
        ctrb = np.hstack([np.linalg.matrix_power(A, i) @ b for i in range(k)])
        if np.linalg.cond(ctrb) > 1e6:
            continue
        K = ackermann_gain(A, ctrb, poles)
        assert K.shape == (1, k)
        assert np.allclose(K, place_poles(A, b, poles).gain_matrix, rtol=1e-8, atol=1e-8)
        got = np.sort_complex(np.linalg.eigvals(A - b @ K))
        assert np.allclose(got, np.sort_complex(poles), atol=1e-7)
