"""The paper's data, transcribed literally from its text, against what the package uses.

Each constant below is copied by hand from Chen et al. (2019) (the text in shared/paper), not
derived from the package's arrays: a wrong transcription in ``fuzzy/paper_units.py``, a
parameter file or a scenario file fails here. Readings (how a printed number is used) are
cited by their tag in docs/paper-reading.md.
"""
import numpy as np
import pytest

from afsmc.analysis.paper_setup import CASES, PUBLISHED, paper_scenario, run_case
from afsmc.control.laws import AfsmcGains, STARTED, STATE_SIZE, filtered_s_dot
from afsmc.fuzzy.paper_units import aux_unit, main_unit
from afsmc.params import load_vehicle_params

# Table 1 as printed: header row k2 s_dot, then one row per k1 s term.
TABLE1_TEXT = """\
NB	PB	PB	PB	PB	PM	PS	ZE
NM	PB	PB	PB	PM	PS	ZE	NS
NS	PB	PB	PM	PS	ZE	NS	NM
ZE	PB	PM	PS	ZE	NS	NM	NB
PS	PM	PS	ZE	NS	NM	NB	NB
PM	PS	ZE	NS	NM	NB	NB	NB
PB	ZE	NS	NM	NB	NB	NB	NB"""
TABLE1_COLUMNS = "NB	NM	NS	ZE	PS	PM	PB"

# Table 2 as printed (rows NB, NM, NS only; columns NE, ZE, PE).
TABLE2_TEXT = """\
NB	PB	PB	PB
NM	PB	PB	PB
NS	PB	PB	PM"""
TABLE2_COLUMNS = "NE	ZE	PE"

# "Simulation results": central values of the membership functions.
MAIN_INPUT_CENTRES = "-2; -0.5; -0.33; -0.08; 0; 0.08; 0.33; 0.5; 2"
MAIN_OUTPUT_CENTRES = "-2.4; -2; -1.67; -1.33; -0.01; 0; 0.01; 1.33; 1.67; 2; 2.4"
AUX_INPUT_CENTRES = "-5; -1; -0.5; 0; 0.5; 1; 5"
# "With selected constants k1 = 1.5, k2 = 1, k3 = 30, a1 = 1, a2 = 2"
PAPER_GAINS = {"k1": 1.5, "k2": 1.0, "k3": 30.0, "a1": 1.0, "a2": 2.0}
# "sigma = 1.5, r_D1 = 1.5 and r_D2 = 0.8"; "Q and K* ... 2.3 and -1"; C1 = [1.02, -1, -1.46]
PAPER_DESIGN = {"sigma": 1.5, "r_D2": 0.8, "Q": 2.3, "K_star": -1.0}
PAPER_C1 = [1.02, -1.0, -1.46]
# Coefficients of "Simulation results" (reading R2 for the names M_qdot, Z_uu_ds, M_uu_ds).
PAPER_COEFFICIENTS = {
    "mass": 30.48, "weight": 299.0, "buoyancy": 306.0, "I_yy": 3.45,
    "Z_wdot": -35.5, "Z_qdot": -1.93, "M_wdot": -1.93, "M_qdot": -4.88,
    "Z_uw": -28.6, "Z_uq": -5.22, "M_uw": 24.0, "M_uq": -2.0,
    "Z_ww": -131.0, "Z_qq": -0.632, "M_ww": 3.18, "M_qq": -188.0,
    "Z_uu_ds": -6.15, "M_uu_ds": -6.15,
}
# Table 3 as printed (E_z, E_u, E_s).
TABLE3 = {("smc", "uncertain"): (0.0201, 0.0010, 0.0203),
          ("afsmc", "uncertain"): (7.9704e-06, 2.0950e-04, 1.7104e-05)}


def _table(text):
    return {line.split("\t")[0]: tuple(line.split("\t")[1:]) for line in text.splitlines()}


def _numbers(text):
    return [float(v) for v in text.split(";")]


def test_table1_literal():
    fis = main_unit()
    assert fis.input2.names == tuple(TABLE1_COLUMNS.split("\t"))
    printed = _table(TABLE1_TEXT)
    assert fis.input1.names == tuple(printed)
    for i, row in enumerate(printed.values()):
        assert fis.rules[i] == row


def test_table2_printed_rows_literal():
    fis = aux_unit()
    assert fis.input2.names == tuple(TABLE2_COLUMNS.split("\t"))
    for term, row in _table(TABLE2_TEXT).items():
        assert fis.rules[fis.input1.names.index(term)] == row


def test_main_unit_breakpoints_literal():
    """Reading R9: 9 numbers for 7 input terms (triangles over consecutive triples with
    shoulders), 11 numbers for 7 output triangles."""
    fis = main_unit()
    p = _numbers(MAIN_INPUT_CENTRES)
    assert fis.input1.universe == (p[0], p[-1])
    for j in range(7):
        a, b, c, d = fis.input1.mf[j]
        assert (a, d) == (p[j], p[j + 2])
        assert (b, c) == ((p[0], p[1]) if j == 0 else (p[-2], p[-1]) if j == 6
                          else (p[j + 1], p[j + 1]))
    q = _numbers(MAIN_OUTPUT_CENTRES)
    triangles = [(q[0], q[1], q[2]), (q[1], q[2], q[3]), (q[2], q[3], q[4]), (q[4], q[5], q[6]),
                 (q[6], q[7], q[8]), (q[7], q[8], q[9]), (q[8], q[9], q[10])]
    assert [tuple(m[[0, 1, 3]]) for m in fis.output.mf] == triangles
    assert fis.output.centres.tolist() == [-2, -1.67, -1.33, 0, 1.33, 1.67, 2]


def test_aux_unit_peaks_literal():
    fis = aux_unit()
    peaks = _numbers(AUX_INPUT_CENTRES)
    plateau_mid = 0.5 * (fis.input1.mf[:, 1] + fis.input1.mf[:, 2])
    assert plateau_mid.tolist() == peaks
    assert fis.input1.universe == (peaks[0], peaks[-1])


def test_paper_gains_are_the_defaults_and_in_the_paper_scenario():
    g = AfsmcGains()
    assert {k: getattr(g, k) for k in PAPER_GAINS} == PAPER_GAINS
    spec = paper_scenario().spec.controller
    assert {k: getattr(spec.afsmc, k) for k in PAPER_GAINS} == PAPER_GAINS
    for _, ctrl, model in CASES:
        c = paper_scenario(ctrl, model).spec.controller
        assert {k: getattr(c, k) for k in PAPER_DESIGN} == PAPER_DESIGN
        assert c.C1 == PAPER_C1 and c.transform == "paper"


def test_chen2019_coefficients_literal():
    p = load_vehicle_params("chen2019")
    assert {k: getattr(p, k) for k in PAPER_COEFFICIENTS} == PAPER_COEFFICIENTS


def test_published_table3_literal():
    for key, (ez, eu, es) in TABLE3.items():
        assert PUBLISHED[key] == {"E_z": ez, "E_u": eu, "E_s": es}


# Regression, not reproduction: our own Table 3 as computed on 2026-12-14 (numba 0.68.1,
# x86_64). A change in any of these numbers means the simulation changed; if the change is
# intended, update them and say why in the commit. The comparison with the paper is
# tests/test_controllers.py::test_paper_finding_table3_Ez and docs/paper-reading.md.
TABLE3_REGRESSION = {
    ("smc", "nominal"): (2.156869584252119e-05, 5.658218321108341e-05, 2.3773980205328725e-12),
    ("smc", "uncertain"): (0.013995558803690952, 0.00020007157249083226, 0.10139952593628873),
    ("afsmc", "uncertain"): (6.14340406924774e-06, 3.0028520621827046e-05,
                             4.060090030870525e-11),
}


@pytest.mark.parametrize("case", list(TABLE3_REGRESSION))
def test_table3_regression(case):
    m = run_case(*case).scenario_metrics(0)
    ez, eu, es = TABLE3_REGRESSION[case]
    assert m["E_z"] == pytest.approx(ez, rel=1e-6)
    assert m["E_u"] == pytest.approx(eu, rel=1e-6)
    # E_s of the AFSMC (4e-11) is a sum of squares of s at round-off level; the CPU's use of
    # fused multiply-adds may move it in the 6th digit, so it also gets an absolute 1e-15
    assert m["E_s"] == pytest.approx(es, rel=1e-6, abs=1e-15)


def test_s_dot_filter_step_response():
    """Reading R11: s_dot is the backward difference of s through a first-order low-pass
    (backward Euler, alpha = dt / (tau + dt)). A ramp s = r t has the true derivative r; the
    filtered estimate rises to it as 1 - (1 - alpha)^k: its step response."""
    dt, tau, r = 1e-3, 0.02, 0.5
    alpha = dt / (tau + dt)
    state = np.zeros(STATE_SIZE)
    out = [filtered_s_dot.py_func(r * k * dt, dt, tau, state) for k in range(200)]
    assert out[0] == 0.0 and state[STARTED] == 1.0          # first sample: no derivative yet
    k = np.arange(1, 200)
    assert np.allclose(out[1:], r * (1 - (1 - alpha) ** k), rtol=1e-12, atol=1e-15)
    # time constant: 63 % of the step after tau / dt samples (backward Euler: close to it)
    assert out[21] / r == pytest.approx(1 - np.exp(-1), abs=0.01)
