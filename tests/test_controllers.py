"""Eqs. (11)-(14), (29)-(31): the SMC and AFSMC laws and the paper's finding."""
import numpy as np
import pytest

from afsmc.analysis.paper_setup import PUBLISHED, run_case
from afsmc.control import AFSMC, SMC
from afsmc.design import regular_form, sliding_surface, smc_design
from afsmc.fuzzy.paper_units import aux_unit, main_unit
from afsmc.models import Uncertainty, paper_uncertainty
from afsmc.sim import simulate

X0 = np.array([0.02, 0.04, 0.1, 2.0])


@pytest.fixture(scope="module")
def paper_runs():
    return {(c, m): run_case(c, m)
            for c, m in (("smc", "nominal"), ("smc", "uncertain"), ("afsmc", "uncertain"))}


def test_paper_finding_table3_Ez(paper_runs):
    smc = paper_runs[("smc", "uncertain")].scenario_metrics(0)["E_z"]
    afsmc = paper_runs[("afsmc", "uncertain")].scenario_metrics(0)["E_z"]
    assert afsmc * 100 <= smc                                   # AFSMC >= 100x better
    for key, ours in ((("smc", "uncertain"), smc), (("afsmc", "uncertain"), afsmc)):
        published = PUBLISHED[key]["E_z"]
        assert published / 10 <= ours <= published * 10, (key, ours, published)


def test_fitted_transform_selection_criterion_settling_near_15_s(paper_runs):
    """NOT an independent reproduction: the "paper" transform M (reading R5) was *selected*
    as the candidate whose sliding poles give the ~15 s of Figure 5's text ("about 15 s from
    the initial state to the desired depth"). This test guards that fitted choice."""
    m = paper_runs[("smc", "nominal")].scenario_metrics(0)
    assert 10.0 < m["settling_time"] < 16.0
    # and the uncertain model keeps "a large steady-state error"
    assert abs(paper_runs[("smc", "uncertain")].scenario_metrics(0)["steady_state_error"]) > 0.05


def test_eq14_lyapunov_decrease_on_nominal(paper_runs, design):
    """Eqs. (17)-(25): V = s P s decreases in the reaching phase. (Near s = 0 the 1 ms
    zero-order hold leaves |s| ~ 1e-4, which the continuous-time proof does not see.)"""
    s = paper_runs[("smc", "nominal")].series(0)["s"]
    V = design.P[0, 0] * s**2
    big = np.abs(s[:-1]) > 1e-3
    assert np.all(np.diff(V)[big] < 0)


def _matched(model, design, ctrl_cls):
    # a constant disturbance in the range of B (matched): N = 0.3 B, n = 1
    unc = Uncertainty(N=0.3 * model.B, n_const=1.0)
    res = simulate(model, ctrl_cls(design), X0, 0.0, unc, t_end=40.0, window=(30.0, None))
    return res.series(0), res.scenario_metrics(0)


def test_afsmc_integral_removes_matched_disturbance(model, design):
    ser_a, m_a = _matched(model, design, AFSMC)
    ser_s, m_s = _matched(model, design, SMC)
    assert np.abs(ser_a["s"][-5000:]).max() < 1e-3 and abs(m_a["steady_state_error"]) < 1e-3
    assert abs(ser_a["u_cr"][-1] + 0.3) < 0.01          # u_cr has learned -0.3 (the disturbance)
    assert np.abs(ser_s["s"][-5000:]).min() > 0.05      # the SMC keeps an offset on s


def test_sign_of_B2_is_handled(model, design):
    """Flipping x2_hat (B2 < 0) and C1 describes the same surface: same trajectory."""
    rf = regular_form(model.A, model.B, np.diag([1, 1, 1, -1.0]) @ design.M)
    assert rf.B2[0, 0] < 0
    flipped = smc_design(rf, sliding_surface(rf, C1=-design.C1), design.K_star, design.Q,
                         design.rho, design.sigma, design.r_D2)
    a = simulate(model, AFSMC(design), X0, uncertainty=paper_uncertainty(), t_end=20.0)
    b = simulate(model, AFSMC(flipped), X0, uncertainty=paper_uncertainty(), t_end=20.0)
    assert np.abs(a.series(0)["z"] - b.series(0)["z"]).max() < 1e-9
    assert np.allclose(a.series(0)["s"], -b.series(0)["s"], atol=1e-9)


def test_eq29_u_cr_integrates_the_fuzzy_rate(design):
    ctrl = AFSMC(design, dt=0.01)
    x = np.array([0.0, 0.0, 0.05, 0.3])
    state = ctrl.init()
    u0, state, info0 = ctrl.step(x, 0.0, state)
    for _ in range(9):
        u, state, info = ctrl.step(x, 0.0, state)
    g = ctrl.gains
    s = info0.s
    rate = np.sign(design.B2[0, 0]) * g.k3 * aux_unit()(g.a1 * s, 0.0) * main_unit()(g.k1 * s, 0.0)
    # constant x: s_dot estimate is 0 after the first sample; u_cr(10) = 10 dt rate
    assert state[0] == pytest.approx(10 * 0.01 * rate, rel=1e-12)
    assert u == pytest.approx(info.u_eq + info.u_cr) and info.u_cr == pytest.approx(9 * 0.01 * rate)


def test_controller_step_is_pure_and_matches_simulator(model, design):
    ctrl = AFSMC(design)
    state = ctrl.init()
    before = state.copy()
    u, new_state, info = ctrl.step(X0, 0.0, state)
    assert np.array_equal(state, before) and not np.array_equal(new_state, before)
    res = simulate(model, ctrl, X0, t_end=0.002)
    assert res.series(0)["u_cmd"][0] == u and res.series(0)["s"][0] == info.s


def test_eq30_smc_law_terms(design):
    ctrl = SMC(design)
    u, _, info = ctrl.step(X0, 0.0, ctrl.init())
    B2, P, s = design.B2[0, 0], design.P[0, 0], info.s
    u_cr = -(1 / design.r_D2) * (1 + design.rho / (abs(B2 * P * s) + design.sigma)) * B2 * P * s
    xh = design.M @ X0
    u_eq = -(design.L[0] @ xh[:3] + (design.K - design.K_star)[0, 0] * s) / B2
    assert info.u_cr == pytest.approx(u_cr, rel=1e-13) and info.u_eq == pytest.approx(u_eq, rel=1e-13)
    assert u == pytest.approx(u_cr + u_eq, rel=1e-13)


def test_afsmc_with_mamdani_units_runs_in_the_kernel(model, design):
    """The centroid path compiles into the allocation-free kernel and behaves."""
    from afsmc.fuzzy import AndMethod, Defuzzifier
    mamdani = AFSMC(design, main=main_unit(AndMethod.MIN, Defuzzifier.CENTROID),
                    aux=aux_unit(AndMethod.MIN, Defuzzifier.CENTROID))
    res = simulate(model, mamdani, X0, uncertainty=paper_uncertainty(), t_end=30.0)
    ser = res.series(0)
    assert res.status[0].name == "OK" and np.all(np.isfinite(ser["u_cmd"]))
    assert abs(ser["z"][-1]) < 0.05                      # still reaches the depth
    # and the noun's step agrees with the kernel's first sample
    u, _, _ = mamdani.step(X0, 0.0, mamdani.init())
    assert u == ser["u_cmd"][0]
