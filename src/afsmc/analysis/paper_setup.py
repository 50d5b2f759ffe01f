"""The paper's cases, as the shipped scenario files ``paper_case*.toml``.

Every number of the paper's set-up lives in those files (and the readings they cite in
docs/paper-reading.md); this module only names them and holds the published Table 3.
"""
from __future__ import annotations

from ..scenario import Scenario
from ..sim import SimResult

#: Table 3 as published (E_z m^2, E_u, E_s). Case 1 is read as the uncertain model (R14).
PUBLISHED = {
    ("smc", "uncertain"): {"E_z": 0.0201, "E_u": 0.0010, "E_s": 0.0203},
    ("afsmc", "uncertain"): {"E_z": 7.9704e-06, "E_u": 2.0950e-04, "E_s": 1.7104e-05},
}

#: The readings of docs/paper-reading.md (the text lives there, once): tag, its bold title
#: there, and the numbers of ``afsmc paper`` it acts on ("" for a finding that changes none).
#: A test checks each tag and title against the document and that no reading is missing.
READINGS = (
    ("R1", "A' entry (1,2)", "A: every run"),
    ("R2", "coefficient names", "A and B: every run"),
    ("R3", "B'", "B: every run"),
    ("R4", "forward speed", "A and B at U = 1.5 m/s: every run"),
    ("R5", "the transform M (eq. 6)", "M, hence s, the sliding poles and E_s"),
    ("R6", "C1 (eq. 9)", "the sliding surface of both laws"),
    ("R7", "L (eq. 10)", "the equivalent control of both laws"),
    ("R8", "rho (eq. 14)", "the SMC's robust term (Case 1)"),
    ("R9", "main unit breakpoints", "the AFSMC's main fuzzy unit (Case 2, Figure 3)"),
    ("R10", "auxiliary unit", "the AFSMC's scale factor (Case 2, Figure 4)"),
    ("R11", "s_dot", "the fuzzy units' second input (Case 2)"),
    ("R12", "steps", "the integration of every run (1 kHz RK4)"),
    ("R13", "the window and u_d of eq. (32)", "E_z, E_u, E_s of Table 3"),
    ("R14", "which Case-1 run Table 3 reports", "which Case-1 row is set beside the paper's"),
    ("R15", "Figure 6 undershoots by 31 %, although the paper says the AFSMC \"performs "
            "extremely well in overshoots elimination\"", ""),
    ("R16", "with the `prestero2001` set the paper's disturbance is no longer matched", ""),
    ("R17", "the reaching condition checked along a run (eqs. 16, 25)",
     "the reaching check of the report (not Table 3)"),
)

CASES = (("1", "smc", "nominal"), ("1", "smc", "uncertain"), ("2", "afsmc", "uncertain"))
SCENARIOS = {("smc", "nominal"): "paper_case1_smc_nominal",
             ("smc", "uncertain"): "paper_case1_smc_uncertain",
             ("afsmc", "uncertain"): "paper_case2_afsmc_uncertain"}


def paper_scenario(controller: str = "afsmc", model: str = "uncertain") -> Scenario:
    """The shipped scenario of one of the paper's runs.

    Parameters
    ----------
    controller : str
        ``"smc"`` or ``"afsmc"``.
    model : str
        ``"nominal"`` or ``"uncertain"`` (the AFSMC's run is on the uncertain model only).

    Returns
    -------
    Scenario
        The shipped ``paper_case*`` scenario of that run.
    """
    return Scenario.load(SCENARIOS[(controller, model)])


def run_case(controller: str, model: str) -> SimResult:
    """Simulate one of the paper's runs ("smc"/"afsmc" on "nominal"/"uncertain").

    Parameters
    ----------
    controller : str
        ``"smc"`` or ``"afsmc"``.
    model : str
        ``"nominal"`` or ``"uncertain"`` (:func:`paper_scenario`).

    Returns
    -------
    SimResult
        The run of :func:`paper_scenario`.
    """
    return paper_scenario(controller, model).run()
