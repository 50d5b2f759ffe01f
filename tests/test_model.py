"""Eqs. (3)-(5): the linear model and the uncertain model."""
import numpy as np
import pytest

from afsmc.errors import InputError
from afsmc.models import linear_model, paper_uncertainty
from afsmc.params import load_vehicle_params
from afsmc.sim.plant import linear_batch, linear_plant_rhs


def test_eq3_A_is_T_inverse_A_prime(model):
    # residual of T A = A', T B = B' (eq. 3)
    assert np.abs(model.T @ model.A - model.A_prime).max() < 1e-12
    assert np.abs(model.T @ model.B - model.B_prime).max() < 1e-12
    p = model.params
    U = model.U
    # readings R1 and R3: (Z_uq + m) U and fin lift ~ U^2
    assert model.A_prime[0, 1] == pytest.approx((p.Z_uq + p.mass) * U)
    assert model.B_prime[:2] == pytest.approx([p.Z_uu_ds * U**2, p.M_uu_ds * U**2])
    # kinematics rows of eq. (2) linearised: theta' = q, z' = w - U theta
    assert model.A[2].tolist() == [0, 1, 0, 0] and model.A[3].tolist() == [1, 0, -U, 0]


def test_fin_lift_scales_with_U_squared():
    p = load_vehicle_params("chen2019")
    b1, b2 = linear_model(p, 1.0).B, linear_model(p, 2.0).B
    assert np.allclose(b2, 4 * b1)


def test_open_loop_poles(model):
    # z is a pure integrator and theta integrates q: two poles at 0; the Munk moment M_uw > 0
    # makes the heave-pitch pair unstable (one positive real pole). Values at U = 1.5 m/s.
    poles = np.sort(np.linalg.eigvals(model.A).real)
    assert poles[0] < 0 and abs(poles[1]) < 1e-12 and abs(poles[2]) < 1e-12 and poles[3] > 0


def test_bad_speed():
    with pytest.raises(InputError, match="U"):
        linear_model(load_vehicle_params("chen2019"), -1.0)


def test_eq5_compiled_rhs_matches_matrix_form(model, rng):
    unc = paper_uncertainty()
    pb = linear_batch(model, [unc])
    for _ in range(20):
        t, x, u = rng.uniform(0, 50), rng.normal(size=4), rng.normal()
        expected = (model.A + unc.delta_A(t)) @ x + (model.B + unc.dB) * u + unc.N * unc.n(t)
        got = np.empty(5)
        linear_plant_rhs(t, np.r_[x, 0.0], u, pb.rows[0], pb.waves, 0, got)
        assert np.abs(got[:4] - expected).max() < 1e-13 and got[4] == model.U
    # the paper's single time-varying entry 0.1 sin t at (4, 1)
    assert unc.delta_A(np.pi / 2)[3, 0] == pytest.approx(0.1)
