"""The Python side the sliding-mode nouns share: a design (eqs. (6)-(15)), a period, the
anti-windup limit and the s_dot filter (reading R11)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..design import SMCDesign
from ..errors import InputError
from ..models import ORIGIN, OperatingPoint
from . import laws
from .contract import Controller, check_gain, check_operating_point, check_period


@dataclass(frozen=True, eq=False)
class SlidingModeController(Controller):
    """Base of SMC, AFSMC, BoundaryLayerSMC and SuperTwistingSMC.

    ``u_limit`` (rad): anti-windup limit of the integrators (the depth integral of a design
    with integral action, the AFSMC's u_cr, the super-twisting term); inf: off.
    ``operating_point``: the equilibrium the design model was taken about (the law sees
    deviations from it and adds its fin angle; :func:`afsmc.design.linearize`). The sliding
    design chain works on A and B, not on the model, so it cannot carry it: pass
    ``model.operating_point`` when the design's model is a linearisation about a trim (the
    scenario builder does).
    ``tau_sdot`` (s): time constant of the filtered s_dot that is logged (the AFSMC's fuzzy
    units use it; reading R11)."""

    design: SMCDesign
    period: float = 1e-3
    u_limit: float = math.inf
    tau_sdot: float = 0.02
    operating_point: OperatingPoint = ORIGIN
    sliding: laws.SlidingArrays = field(init=False, repr=False, compare=False)

    info_names = laws.SLIDING_INFO
    sliding_variable = True
    STATE_NAMES = laws.STATE_NAMES

    def _init_sliding(self, design, dt, u_limit, tau_sdot, **extra) -> None:
        """Set the shared fields (and ``extra`` ones) and validate: the subclasses' __init__."""
        for name, value in {"design": design, "period": dt, "u_limit": u_limit,
                            "tau_sdot": tau_sdot, **extra}.items():
            object.__setattr__(self, name, value)
        self.__post_init__()

    def __post_init__(self):
        if not isinstance(self.design, SMCDesign):
            raise InputError("<argument>", "design", "an SMCDesign (afsmc.design.smc_design)",
                             type(self.design).__name__)
        object.__setattr__(self, "period", check_period(self.period))
        object.__setattr__(self, "u_limit", check_gain(self.u_limit, "u_limit", allow_inf=True))
        object.__setattr__(self, "tau_sdot", check_gain(self.tau_sdot, "tau_sdot"))
        object.__setattr__(self, "operating_point", check_operating_point(self.operating_point))
        object.__setattr__(self, "sliding", laws.sliding_arrays(self.design,
                                                                self.operating_point))

    @property
    def dt(self) -> float:
        return self.period

    @property
    def state_size(self) -> int:
        return laws.STATE_SIZE

    def gains_record(self) -> dict:
        """The sliding design's gains as plain numbers (for reports).

        Returns
        -------
        dict
            C1, the sliding poles (real numbers, or strings when complex), K_star, rho,
            sigma, r_D2, integral_action and u_limit.
        """
        d = self.design
        return {"C1": d.C1.ravel().tolist(), "sliding_poles": [complex(p).real if
                abs(complex(p).imag) < 1e-12 else str(p) for p in d.sliding_poles],
                "K_star": d.K_star.ravel().tolist(), "rho": d.rho, "sigma": d.sigma,
                "r_D2": d.r_D2, "integral_action": d.M.shape[0] == 5, "u_limit": self.u_limit}
