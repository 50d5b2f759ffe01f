"""Fossen's successive-loop PID: the published preset, the inner loop's poles on the linear
heave-pitch dynamics (checked with python-control), and the anti-windup."""
import math

import numpy as np
import pytest

from afsmc.control import PID
from afsmc.design import pid_design
from afsmc.design.pid import PID_PRESETS
from afsmc.errors import DesignError
from afsmc.models import linear_model
from afsmc.params import load_vehicle_params

control = pytest.importorskip("control")

#: Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2021), ch. 16, and MSS
#: SIMremus100, as collected for this project ("Successive-loop PID depth autopilot (REMUS
#: 100)"), transcribed literally: a typo in the preset fails here.
FOSSEN_PUBLISHED = {"Kp_z": 0.1, "T_z": 100.0, "w_theta": 0.8, "zeta": 0.8, "ki_ratio": 0.1,
                    "theta_max_deg": 30.0, "w_ref": 0.05}


def test_fossen_preset_is_the_published_remus100_set():
    p = PID_PRESETS["fossen_remus100"]
    assert {k: p[k] for k in FOSSEN_PUBLISHED} == FOSSEN_PUBLISHED
    assert p["method"] == "pitch_channel"             # his rule, coupling neglected


def _inner_loop_poles_by_python_control(model, d):
    """Close the pitch PID around the full linear model [w, q, theta, z] with python-control:
    delta = -Kp theta - Kd q - Ki xi, xi' = theta (theta_d = 0)."""
    plant = control.ss(model.A, model.B.reshape(-1, 1), np.eye(4), np.zeros((4, 1)))
    integ = control.ss([[0.0]], [[0.0, 0.0, 1.0, 0.0]], [[d.Ki_theta]], [[0.0, 0.0, 0.0, 0.0]])
    pd = control.ss([[0.0]], [[0.0, 0.0, 0.0, 0.0]], [[0.0]],
                    [[0.0, d.Kd_theta, d.Kp_theta, 0.0]])
    controller = control.parallel(integ, pd)
    loop = control.feedback(plant, controller, sign=-1)
    return np.sort_complex(control.poles(loop))


@pytest.mark.parametrize("params", ["chen2019", "prestero2001"])
@pytest.mark.parametrize("w_theta", [0.8, 1.6, 3.0])
def test_inner_loop_has_its_designed_poles_on_the_heave_pitch_dynamics(params, w_theta):
    """(PID-4): the dominant pair at w_n, zeta and the integral pole at -ki_ratio w_n, on
    the coupled model (heave included); z adds its free integrator at 0."""
    model = linear_model(load_vehicle_params(params), 1.5)
    d = pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=w_theta, zeta=0.8)
    poles = _inner_loop_poles_by_python_control(model, d)
    wanted = [complex(-0.8 * w_theta, w_theta * 0.6), complex(-0.8 * w_theta, -w_theta * 0.6),
              complex(-0.1 * w_theta, 0.0), 0.0]
    for p in wanted:
        assert np.min(np.abs(poles - p)) < 1e-6 * max(1.0, w_theta), (p, poles)
    assert d.inner_stable and np.all(np.sort_complex(d.inner_poles).real < 0)
    # theta / theta_d on the full linear model reaches at least the designed w_n (the PID's
    # zero lifts the -3 dB bandwidth above the pure second-order value, docs/controllers.md)
    A = np.zeros((5, 5))
    A[:4, :4] = model.A
    b = model.B
    A[:4, 1] -= b * d.Kd_theta
    A[:4, 2] -= b * d.Kp_theta
    A[:4, 4] = -b * d.Ki_theta
    A[4, 2] = 1.0
    Bin = np.r_[b * d.Kp_theta, -1.0].reshape(-1, 1)
    keep = [0, 1, 2, 4]                                  # drop z: it does not feed back
    loop = control.ss(A[np.ix_(keep, keep)], Bin[keep], [[0, 0, 1.0, 0]], [[0.0]])
    assert 1.0 <= control.bandwidth(loop) / w_theta <= 2.0


def test_fossens_pitch_channel_rule_misses_the_munk_moment_on_chen2019():
    """(PID-3) neglects the heave coupling; at 0.8 rad/s on chen2019 at 1.5 m/s the coupled
    loop is unstable (a finding, docs/controllers.md); the design says so."""
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    d = pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=0.8, zeta=0.8,
                   method="pitch_channel")
    assert not d.inner_stable
    poles = _inner_loop_poles_by_python_control(model, d)
    assert poles.real.max() > 0.1
    assert np.allclose(np.sort_complex(poles[np.abs(poles) > 1e-9]),
                       np.sort_complex(d.inner_poles), atol=1e-8)


def test_gains_follow_the_sign_of_the_fin():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    d = pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=1.0, zeta=0.8)
    assert model.B[1] < 0 and d.Kp_theta < 0 and d.Kd_theta < 0 and d.Ki_theta < 0
    ctrl = PID(d, 0.01)
    u, _, _ = ctrl.step([0, 0, 0.1, 5.0], 5.0, ctrl.init())       # nose up 0.1 rad, on depth
    assert u > 0                                                   # fin positive: nose down


def test_depth_integral_is_held_while_the_pitch_command_is_saturated():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    d = pid_design(model, Kp_z=0.5, T_z=10.0, theta_max=math.radians(20), w_theta=1.0,
                   zeta=0.8)
    ctrl = PID(d, 0.01)
    state = ctrl.init()
    for _ in range(100):                                           # 10 m too shallow
        u, state, info = ctrl.step([0, 0, 0, 0.0], 10.0, state)
        assert info.theta_d == pytest.approx(-math.radians(20))
    assert state[0] == 0.0                                         # int_z never grew
    u, state, info = ctrl.step([0, 0, 0, 9.99], 10.0, state)       # inside: integrates
    assert state[0] == pytest.approx(-0.01 * 0.01)


def test_design_refuses_bad_values():
    model = linear_model(load_vehicle_params("chen2019"))
    with pytest.raises(DesignError, match="Kp_z"):
        pid_design(model, Kp_z=-1, T_z=10, theta_max=0.5, w_theta=1, zeta=0.8)
    with pytest.raises(DesignError, match="method"):
        pid_design(model, Kp_z=1, T_z=10, theta_max=0.5, w_theta=1, zeta=0.8, method="x")
    with pytest.raises(DesignError, match="theta_max"):
        pid_design(model, Kp_z=1, T_z=10, theta_max=2.0, w_theta=1, zeta=0.8)


def test_pitch_integral_is_held_while_the_fin_is_at_its_limit():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    d = pid_design(model, Kp_z=0.1, T_z=10.0, theta_max=math.radians(20), w_theta=1.0,
                   zeta=0.8)
    limited, free = PID(d, 0.01, u_limit=math.radians(15)), PID(d, 0.01)
    for ctrl, held in ((limited, True), (free, False)):
        state = ctrl.init()
        u, state, _ = ctrl.step([0, 0, 0.5, 5.0], 5.01, state)    # nose up 0.5 rad, 1 cm high
        assert abs(u) > math.radians(15)
        assert (state[1] == 0.0) == held and (state[0] == 0.0) == held
