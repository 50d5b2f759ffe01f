"""The paper's simulation set-up ("Simulation results and discussions") in one place.

Every number here is printed in the paper except where a reading is named
(docs/paper-reading.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control import AFSMC, SMC, AfsmcGains
from ..design import SMCDesign, regular_form, sliding_surface, smc_design
from ..models import DEFAULT_SPEED, LinearModel, linear_model, no_uncertainty, paper_uncertainty
from ..params import load_vehicle_params
from ..sim import SimResult, simulate

#: Table 3 as published (E_z m^2, E_u, E_s). Case 1 is read as the uncertain model (R14).
PUBLISHED = {
    ("smc", "uncertain"): {"E_z": 0.0201, "E_u": 0.0010, "E_s": 0.0203},
    ("afsmc", "uncertain"): {"E_z": 7.9704e-06, "E_u": 2.0950e-04, "E_s": 1.7104e-05},
}


@dataclass(frozen=True)
class PaperSetup:
    """The paper's cases. Defaults are the paper's values and our documented readings."""

    params: str = "chen2019"
    U: float = DEFAULT_SPEED                       # R4
    transform: str = "paper"                       # R5
    C1: tuple[float, ...] = (1.02, -1.0, -1.46)
    K_star: float = -1.0
    Q: float = 2.3
    rho: float = 1.0                               # R8
    sigma: float = 1.5
    r_D2: float = 0.8
    gains: AfsmcGains = field(default_factory=AfsmcGains)
    x0: tuple[float, ...] = (0.02, 0.04, 0.1, 2.0)  # [w, q, theta, z]
    z_ref: float = 0.0
    t_end: float = 50.0                            # R13
    dt: float = 1e-3                               # R12: 1 kHz control and integration
    window: tuple[float, float] = (15.0, 50.0)     # R13

    def model(self) -> LinearModel:
        return linear_model(load_vehicle_params(self.params), self.U)

    def design(self, model: LinearModel | None = None) -> SMCDesign:
        model = model or self.model()
        rf = regular_form(model.A, model.B, self.transform)
        surface = sliding_surface(rf, C1=np.array(self.C1))
        return smc_design(rf, surface, self.K_star, self.Q, self.rho, self.sigma, self.r_D2)


CASES = (("1", "smc", "nominal"), ("1", "smc", "uncertain"), ("2", "afsmc", "uncertain"))


def run_case(setup: PaperSetup, controller: str, model_kind: str,
             model: LinearModel | None = None, design: SMCDesign | None = None) -> SimResult:
    """Simulate one of the paper's runs ("smc"/"afsmc" on "nominal"/"uncertain")."""
    model = model or setup.model()
    design = design or setup.design(model)
    ctrl = SMC(design, setup.dt) if controller == "smc" else AFSMC(design, setup.dt, setup.gains)
    unc = paper_uncertainty() if model_kind == "uncertain" else no_uncertainty()
    return simulate(model, ctrl, np.array(setup.x0), setup.z_ref, unc, t_end=setup.t_end,
                    dt=setup.dt, window=setup.window)
