"""Super-twisting SMC: finite-time s = 0 under a matched disturbance the paper's SMC cannot
reject, and Levant's gain condition (ST-1) checked at design time."""
import math

import numpy as np
import pytest

from afsmc.control import SMC, SuperTwistingSMC
from afsmc.design import super_twisting_gains
from afsmc.errors import DesignError
from afsmc.models import Uncertainty
from afsmc.scenario import Scenario
from afsmc.sim import simulate


def test_s_reaches_zero_in_finite_time_under_a_matched_disturbance():
    """A fin-equivalent disturbance d(t) = 0.05 + 0.05 sin(0.5 t) rad (|d'| <= 0.025 rad/s,
    inside L_fin = 0.05) on the paper's linear plant and surface: the super-twisting law holds
    |s| at the level of the sampling error after a few seconds; the paper's SMC (continuous,
    sigma = 1.5) leaves |s| at the disturbance's scale for ever."""
    sc = Scenario.load("paper_case1_smc_nominal")
    model, d = sc.design_model(), sc.design()
    dist = Uncertainty(N=model.B, n_const=0.05, n_amp=0.05, omega_n=0.5)
    x0 = np.array(sc.spec.plant.initial.vector())
    gains = super_twisting_gains(float(d.B2[0, 0]), 0.05)
    late = {}
    for name, ctrl in (("smc", SMC(d, 1e-3)), ("stsmc", SuperTwistingSMC(d, gains, 1e-3))):
        res = simulate(model, ctrl, x0, 0.0, dist, t_end=40.0, dt=1e-3)
        ser = res.series(0)
        late[name] = np.abs(ser["s"][ser["t"] >= 10.0]).max()
        if name == "stsmc":
            s_abs, t = np.abs(ser["s"]), ser["t"]
            reached = t[np.flatnonzero(s_abs > 1e-5)[-1]]
            assert reached < 10.0                       # and never leaves again
            assert abs(ser["s"][0]) > 0.1               # it did start off the surface
    assert late["stsmc"] < 1e-5
    assert late["smc"] > 1e-2 and late["smc"] > 1000 * late["stsmc"]


def test_default_gains_satisfy_levant_condition():
    g = super_twisting_gains(-1.6, 0.05)
    assert g.L == pytest.approx(1.6 * 0.05)
    assert g.condition_st1 and g.k2 > g.L
    assert g.k1**2 >= 4 * g.L * (g.k2 + g.L) / (g.k2 - g.L)


def test_gains_that_fail_the_condition_are_refused_unless_asked():
    L = 1.6 * 0.05
    with pytest.raises(DesignError, match="Levant"):
        super_twisting_gains(-1.6, 0.05, k1=0.1, k2=4 * L)
    with pytest.raises(DesignError, match="Levant"):
        super_twisting_gains(-1.6, 0.05, k1=10.0, k2=0.5 * L)       # k2 <= L
    # Levant's 1998 choice 1.5 sqrt(L), 1.1 L works in practice but fails (ST-1)
    g = super_twisting_gains(-1.6, 0.05, k1=1.5 * math.sqrt(L), k2=1.1 * L,
                             require_condition=False)
    assert not g.condition_st1


def test_super_twisting_term_is_held_at_the_fin_limit():
    sc = Scenario.load("paper_case1_smc_nominal")
    d = sc.design()
    ctrl = SuperTwistingSMC(d, super_twisting_gains(float(d.B2[0, 0]), 0.05), 0.01,
                            u_limit=math.radians(15))
    state = ctrl.init()
    u, state, _ = ctrl.step([0, 0, 0, 20.0], 0.0, state)            # far off: saturated
    assert abs(u) >= math.radians(15) and state[0] == 0.0
    free = SuperTwistingSMC(d, ctrl.gains, 0.01)                    # no limit: integrates
    _, state, _ = free.step([0, 0, 0, 20.0], 0.0, free.init())
    assert state[0] != 0.0
