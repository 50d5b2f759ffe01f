"""LQR and LQI: against python-control, and what the integral buys on the nonlinear plant."""
import math

import numpy as np
import pytest

from afsmc.control import LQI, LQR
from afsmc.design import lqr_design
from afsmc.design.lqr import bryson_weights
from afsmc.errors import DesignError, InputError
from afsmc.models import linear_model
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario

control = pytest.importorskip("control")


@pytest.mark.parametrize("params", ["chen2019", "prestero2001"])
@pytest.mark.parametrize("integral", [False, True])
def test_gains_and_closed_loop_poles_equal_python_control(params, integral):
    model = linear_model(load_vehicle_params(params), 1.5)
    Q, R = bryson_weights(integral)
    d = lqr_design(model, Q, R, integral_action=integral)
    A, B = model.A, model.B.reshape(-1, 1)
    if integral:
        A = np.block([[A, np.zeros((4, 1))], [np.array([[0, 0, 0, 1.0, 0]])]])
        B = np.vstack([B, [[0.0]]])
    K, S, E = control.lqr(A, B, np.diag(Q), R)
    assert np.allclose(d.K, np.ravel(K), rtol=1e-9, atol=1e-12)
    assert np.allclose(np.sort_complex(d.poles), np.sort_complex(np.ravel(E)), rtol=1e-8)
    assert np.allclose(d.P, S, rtol=1e-8)
    assert d.riccati_residual < 1e-9 * np.abs(d.P).max()


def test_design_refuses_bad_weights():
    model = linear_model(load_vehicle_params("chen2019"))
    with pytest.raises(DesignError, match="4 weights"):
        lqr_design(model, [1, 1, 1], 1.0)
    with pytest.raises(DesignError, match="positive semi-definite"):
        lqr_design(model, [1, -1, 1, 1], 1.0)
    with pytest.raises(DesignError, match="R must be"):
        lqr_design(model, [1, 1, 1, 1], 0.0)
    with pytest.raises(DesignError, match="stabilising|not stable"):   # z unweighted: drifts
        lqr_design(model, [0, 0, 0, 0], 1.0)
    with pytest.raises(InputError, match="integral_action=True"):
        LQI(lqr_design(model, [1, 1, 1, 1], 1.0))
    with pytest.raises(InputError, match="integral_action=False"):
        LQR(lqr_design(model, [1, 1, 1, 1, 1], 1.0, integral_action=True))


def test_lqi_removes_the_buoyancy_offset_that_lqr_leaves():
    """Prestero's REMUS is 1.4 % buoyant (an unmatched disturbance): state feedback holds a
    depth offset, the depth integral removes it."""
    sc = Scenario.load("nonlinear_step_remedies")
    spec = sc.spec.model_copy(update={"duration": 120.0, "window": (90.0, 120.0)})
    sc = Scenario(spec, sc.folder, sc.source)
    off = {}
    for name in ("lqr", "lqi"):
        ctrl, _ = sc.controller_named(name)
        res = sc.run(controller=ctrl)
        assert res.ok[0], res.message(0)
        off[name] = res.scenario_metrics(0)["steady_state_error"]
    assert abs(off["lqr"]) > 0.05
    assert abs(off["lqi"]) < 1e-3


def test_lqi_integral_is_held_at_the_fin_limit():
    model = linear_model(load_vehicle_params("chen2019"))
    ctrl = LQI(lqr_design(model, [1, 1, 1, 1, 1], 1.0, integral_action=True), 0.01,
               u_limit=math.radians(15))
    state = ctrl.init()
    u, state, info = ctrl.step([0, 0, 0, 50.0], 0.0, state)          # far off: saturated
    assert abs(u) >= math.radians(15) and state[0] == 0.0
    u, state, info = ctrl.step([0, 0, 0, 0.01], 0.0, state)          # close: integrates
    assert abs(u) < math.radians(15) and state[0] == pytest.approx(0.01 * 0.01)
