"""Fossen's successive-loop PID: the published preset, the inner loop's poles on the linear
heave-pitch dynamics (checked with python-control), and the anti-windup."""
import math

import numpy as np
import pytest

from afsmc.control import PID
from afsmc.design import pid_design
from afsmc.design.pid import PID_PRESETS
from afsmc.errors import DesignError, InputError
from afsmc.models import linear_model
from afsmc.params import load_vehicle_params

control = pytest.importorskip("control")

#: Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2021), ch. 16, and MSS
#: SIMremus100, as collected for this project ("Successive-loop PID depth autopilot (REMUS
#: 100)"), transcribed literally: a typo in the preset fails here.
FOSSEN_RULE = {"Kp_z": 0.1, "T_z": 100.0, "w_theta": 0.8, "zeta": 0.8, "ki_ratio": 0.1,
               "theta_max_deg": 30.0, "w_ref": 0.05}
#: PythonVehicleSimulator's remus100.depthHeadingAutopilot (tests/data/parity/
#: remus100_fossen_parameters.md, s. 9), transcribed literally.
FOSSEN_PVS = {"Kp_z": 0.1, "T_z": 100.0, "Kp_theta": 5.0, "Kd_theta": 2.0, "Ki_theta": 0.3,
              "K_w": 5.0, "w_ref": 0.02}


def test_fossen_presets_are_the_published_remus100_sets():
    p = PID_PRESETS["fossen_rule"]
    assert {k: p[k] for k in FOSSEN_RULE} == FOSSEN_RULE
    assert p["method"] == "pitch_channel"             # his rule, coupling neglected
    p = PID_PRESETS["fossen_remus100"]
    assert {k: p[k] for k in FOSSEN_PVS} == FOSSEN_PVS
    assert p["method"] == "given"


def test_given_gains_carry_the_sign_of_the_fin_and_report_the_pitch_channel():
    """Fossen's convention (a positive fin dives): delta = Kp e + Kd q + Ki int e + K_w w; on
    a fin of negative pitch authority the law's gains are their negatives, and the pitch
    channel's w_n, zeta follow from b Kp = w_n^2 + a_theta, b Kd = 2 zeta w_n + a_q."""
    model = linear_model(load_vehicle_params("prestero2001"), 1.5)
    d = pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, method="given",
                   gains=(5.0, 2.0, 0.3), K_w=5.0)
    b, a_q, a_th = model.B[1], model.A[1, 1], model.A[1, 2]
    assert b < 0 and (d.Kp_theta, d.Kd_theta, d.Ki_theta, d.K_w) == (-5.0, -2.0, -0.3, -5.0)
    assert d.w_theta == pytest.approx(math.sqrt(b * -5.0 - a_th), rel=1e-12)
    assert 2 * d.zeta * d.w_theta == pytest.approx(b * -2.0 - a_q, rel=1e-12)
    ctrl = PID(d, 0.02)
    u, _, _ = ctrl.step([0.1, 0, 0, 5.0], 5.0, ctrl.init())        # sinking at 0.1 m/s only
    assert u == pytest.approx(0.5)                                   # K_w w, as he writes it
    # the poles are those of the heave-pitch loop with the K_w feedback closed
    A = model.A[:3, :3] - np.outer(model.B[:3], [d.K_w, d.Kd_theta, d.Kp_theta])
    A4 = np.zeros((4, 4))
    A4[:3, :3], A4[:3, 3], A4[3, 2] = A, -model.B[:3] * d.Ki_theta, 1.0
    assert np.allclose(np.sort_complex(np.linalg.eigvals(A4)), d.inner_poles, atol=1e-10)


def test_design_refuses_a_gain_that_does_not_oppose_its_error_at_trim():
    """About prestero2001's level trim the z_G stiffness (-a_theta 0.71 1/s^2) exceeds
    w_n^2 = 0.64 of Fossen's rule: the rule's Kp and Ki change sign; the run with them
    diverged (issue 33). The design refuses, naming the gain and the remedy."""
    from afsmc.design import linearize, trim
    p = load_vehicle_params("prestero2001")
    at_trim = linearize(p, trim(p, 1.5))
    assert -at_trim.A[1, 2] > 0.8 ** 2
    with pytest.raises(DesignError, match=r"Kp_theta = .* does not oppose.*w_theta > 0\.84"):
        pid_design(at_trim, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=0.8, zeta=0.8,
                   method="pitch_channel")
    d = pid_design(at_trim, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=0.9, zeta=0.8,
                   method="pitch_channel")                       # above sqrt(0.71): designs
    assert d.b * d.Kp_theta > 0 and d.b * d.Ki_theta > 0
    d = pid_design(at_trim, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=0.8, zeta=0.8,
                   method="heave_pitch")
    assert d.b * d.Kp_theta > 0 and d.b * d.Ki_theta > 0 and d.inner_stable


def test_given_method_takes_gains_and_only_gains():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    with pytest.raises(DesignError, match="gains"):
        pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, method="given")
    with pytest.raises(DesignError, match="w_theta"):
        pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, method="given",
                   gains=(1, 1, 0), w_theta=1.0)
    with pytest.raises(DesignError, match="Kd"):
        pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, method="given",
                   gains=(1, -1, 0))
    with pytest.raises(DesignError, match="only with method 'given'"):
        pid_design(model, Kp_z=0.1, T_z=100.0, theta_max=0.5, w_theta=1.0, zeta=0.8,
                   gains=(1, 1, 0))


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


def _pid_scenario(tmp_path, **controller):
    """A short PID scenario with the controller table ``controller``."""
    from afsmc.scenario import Scenario
    doc = {"schema_version": 1, "name": "pid", "duration": 2.0, "dt": 0.01,
           "plant": {"model": "nonlinear", "parameters": "prestero2001", "speed": 1.5,
                     "initial": {"z": 5.0}},
           "boundaries": {"surface": False},
           "controller": {"type": "pid", "period": 0.02, **controller},
           "fins": {"max_deg": 15.0, "rate_deg_s": 30.0, "tau": 0.05},
           "mission": {"type": "constant", "depth": 5.0}}
    return Scenario.from_dict(doc, tmp_path, "pid.toml")


def test_scenario_keys_of_the_given_and_the_designed_methods(tmp_path):
    ctrl = _pid_scenario(tmp_path, preset="fossen_remus100").controller()
    assert ctrl.design.method == "given" and ctrl.design.K_w == -5.0
    ctrl = _pid_scenario(tmp_path, preset="fossen_remus100", Kp_theta=4.0).controller()
    assert ctrl.design.Kp_theta == -4.0
    # switching the method drops the preset's keys of the other kind
    ctrl = _pid_scenario(tmp_path, preset="fossen_remus100", method="heave_pitch",
                         w_theta=2.0, zeta=0.8, ki_ratio=0.1).controller()
    assert ctrl.design.method == "heave_pitch" and ctrl.design.K_w == -5.0
    with pytest.raises(InputError, match="w_theta") as err:
        _pid_scenario(tmp_path, preset="fossen_remus100", method="heave_pitch").controller()
    assert "missing" in str(err.value)
    with pytest.raises(InputError, match="controller.w_theta"):
        _pid_scenario(tmp_path, preset="fossen_remus100", w_theta=1.0).controller()
    with pytest.raises(InputError, match="controller.Kp_theta"):
        _pid_scenario(tmp_path, preset="tuned", Kp_theta=1.0).controller()
