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

CASES = (("1", "smc", "nominal"), ("1", "smc", "uncertain"), ("2", "afsmc", "uncertain"))
SCENARIOS = {("smc", "nominal"): "paper_case1_smc_nominal",
             ("smc", "uncertain"): "paper_case1_smc_uncertain",
             ("afsmc", "uncertain"): "paper_case2_afsmc_uncertain"}


def paper_scenario(controller: str = "afsmc", model: str = "uncertain") -> Scenario:
    """The shipped scenario of one of the paper's runs."""
    return Scenario.load(SCENARIOS[(controller, model)])


def run_case(controller: str, model: str) -> SimResult:
    """Simulate one of the paper's runs ("smc"/"afsmc" on "nominal"/"uncertain")."""
    return paper_scenario(controller, model).run()
