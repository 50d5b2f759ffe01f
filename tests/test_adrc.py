"""Linear ADRC cascade: observer gains by bandwidth, rejection of an unmatched disturbance,
and the design's refusals."""
import math

import numpy as np
import pytest

from afsmc.control import ADRC
from afsmc.design import adrc_design
from afsmc.errors import DesignError
from afsmc.models import linear_model
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario


def test_observer_and_controller_gains_put_every_pole_at_its_bandwidth():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    d = adrc_design(model, w_cz=0.3, w_oz=1.2, w_c=1.5, w_o=6.0, theta_max=0.5, period=0.01)
    eso_theta = np.array([[-d.beta1, 1, 0], [-d.beta2, 0, 1], [-d.beta3, 0, 0]])
    eso_z = np.array([[-d.l1, 1], [-d.l2, 0]])
    assert np.allclose(np.linalg.eigvals(eso_theta), -6.0, atol=1e-3)     # triple pole
    assert np.allclose(np.linalg.eigvals(eso_z), -1.2, atol=1e-6)
    assert np.allclose(np.roots([1, d.kd, d.kp]), -1.5, atol=1e-6)
    assert d.b_z == -1.5 and d.b_theta == model.B[1]


def test_adrc_holds_depth_against_the_buoyancy_offset():
    """Prestero's REMUS is 1.4 % buoyant: the depth observer's total disturbance absorbs it and
    the depth error goes to zero (state feedback without an integral keeps 5+ cm,
    tests/test_lqr.py)."""
    sc = Scenario.load("nonlinear_step_remedies")
    spec = sc.spec.model_copy(update={"duration": 120.0, "window": (90.0, 120.0)})
    sc = Scenario(spec, sc.folder, sc.source)
    ctrl, where = sc.controller_named("adrc")
    assert where == "preset"
    res = sc.run(controller=ctrl)
    assert res.ok[0]
    assert abs(res.scenario_metrics(0)["steady_state_error"]) < 1e-3
    f_z = res.series(0)["f_z"]
    assert abs(f_z[-1]) > 1e-3                        # a non-zero disturbance was estimated


def test_design_refuses_what_cannot_work():
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    ok = dict(w_cz=0.3, w_oz=1.2, w_c=1.5, w_o=6.0, theta_max=0.5, period=0.01)
    with pytest.raises(DesignError, match="slower"):
        adrc_design(model, **{**ok, "w_cz": 2.0})
    with pytest.raises(DesignError, match="must be < 1"):
        adrc_design(model, **{**ok, "w_o": 150.0})
    with pytest.raises(DesignError, match="finite and > 0"):
        adrc_design(model, **{**ok, "w_c": math.nan})
    ctrl = ADRC(adrc_design(model, **ok))
    assert ctrl.dt == 0.01 and ctrl.state_size == 6


def test_both_observers_settle_on_the_disturbance_that_holds_the_vehicle_still():
    """A constant pitch acceleration of 0.05 rad/s^2 (N n in eq. 5) on the linear plant. At
    rest theta'' = 0 and z' = 0, so the discrete observers must end at f_theta = -b_theta delta
    and f_z = -b_z theta = U theta; a wrong observer update would not."""
    from afsmc.models import Uncertainty
    from afsmc.sim import simulate
    model = linear_model(load_vehicle_params("chen2019"), 1.5)
    ctrl = ADRC(adrc_design(model, w_cz=0.3, w_oz=1.2, w_c=1.5, w_o=6.0, theta_max=0.5,
                            period=0.01))
    push = Uncertainty(N=[0.0, 1.0, 0.0, 0.0], n_const=0.05)
    res = simulate(model, ctrl, [0, 0, 0, 0.0], 1.0, push, t_end=80.0, dt=1e-3)
    ser = res.series(0)
    assert res.ok[0] and abs(ser["z"][-1] - 1.0) < 1e-4
    f_theta, f_z = ser["f_theta"][-1], ser["f_z"][-1]
    assert abs(f_theta) > 0.01                            # the push is felt
    assert f_theta == pytest.approx(-model.B[1] * ser["u_fin"][-1], rel=1e-4)
    assert f_z == pytest.approx(1.5 * ser["theta"][-1], rel=1e-3, abs=1e-7)
