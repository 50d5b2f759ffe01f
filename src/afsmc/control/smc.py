"""The robust sliding mode controller of Chen et al. (2019), eqs. (11)-(14), (30).

u = fin0 + u_eq + u_cr (fin0: the fin angle of the design's operating point) with
u_eq = -B2^-1 [L x1 + (K - K*) s] (eq. (12)) and the continuous robust term
u_cr = -r_D2^-1 (1 + rho / (|B2^T P s| + sigma)) B2^T P s (eq. (14)).
"""
from __future__ import annotations

from typing import NamedTuple

from ..jit import njit
from ..models import ORIGIN, OperatingPoint
from . import laws
from .contract import register_law
from .sliding import SlidingModeController


class SmcParams(NamedTuple):
    sa: laws.SlidingArrays
    u_limit: float
    tau_sdot: float


@register_law(SmcParams)
@njit(forceinline=True)
def smc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 + u_eq + u_cr (eqs. (11), (12), (14), (30)); the depth integral of a design
    with integral action is held while |u| >= u_limit."""
    s, u_eq, s_dot = laws.sliding_update(p.sa, y, z_ref, theta_ref, dt, p.tau_sdot, state)
    u_cr = laws.robust_control(p.sa, s)
    u = p.sa.op.fin + u_cr + u_eq
    laws.integrate_depth_error(p.sa, u, p.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_eq, u_cr, s_dot)
    return u


class SMC(SlidingModeController):
    """The robust SMC of eqs. (11)-(14), (30). ``u_limit`` (rad): the anti-windup limit of the
    depth integral of a design with integral action (inf: off).

    Parameters
    ----------
    design : SMCDesign
        The sliding design (:func:`afsmc.design.smc_design`).
    dt : float
        Controller period, s (> 0).
    u_limit : float
        Anti-windup limit of the depth integral, rad (inf: off).
    tau_sdot : float
        Time constant of the logged, filtered s_dot, s (> 0).
    operating_point : OperatingPoint
        The equilibrium the design model was taken about (ORIGIN for eq. (4)).
    """

    name = "smc"

    def __init__(self, design, dt: float = 1e-3, u_limit: float = float("inf"),
                 tau_sdot: float = 0.02, operating_point: OperatingPoint = ORIGIN):
        self._init_sliding(design, dt, u_limit, tau_sdot, operating_point=operating_point)

    @property
    def params(self) -> SmcParams:
        return SmcParams(self.sliding, self.u_limit, self.tau_sdot)
