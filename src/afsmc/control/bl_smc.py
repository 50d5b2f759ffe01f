"""The paper's SMC with a boundary layer (Slotine & Li, *Applied Nonlinear Control*, 1991,
sec. 7.2): the classic remedy for chattering.

The smoothed switching term of eq. (14), rho v / (|v| + sigma) with v = B2^T P s, is replaced
by rho sign(B2 P) sat(s / phi):

    u = u_eq - r_D2^-1 [B2 P s + rho sign(B2 P) sat(s / phi)],   sat(a) = min(1, max(-1, a))

with u_eq of eq. (12). Outside the layer |s| <= phi the switching term has the full magnitude
rho, as the sign function; inside it is linear in s, so the fin signal is continuous and the
tracking error is bounded in proportion to phi (Slotine & Li, eq. 7.39).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ..jit import njit
from ..models import ORIGIN, OperatingPoint
from . import laws
from .contract import check_gain, register_law
from .sliding import SlidingModeController


class BlSmcParams(NamedTuple):
    sa: laws.SlidingArrays
    phi: float
    u_limit: float
    tau_sdot: float


@register_law(BlSmcParams)
@njit(forceinline=True)
def bl_smc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 + u_eq - r_D2^-1 [B2 P s + rho sign(B2 P) sat(s / phi)] (module docstring)."""
    sa = p.sa
    s, u_eq, s_dot = laws.sliding_update(sa, y, z_ref, theta_ref, dt, p.tau_sdot, state)
    v = sa.B2 * sa.P * s
    layer = min(1.0, max(-1.0, s / p.phi))
    u_cr = -(v + sa.rho * math.copysign(1.0, sa.B2 * sa.P) * layer) / sa.r_D2
    u = sa.op.fin + u_cr + u_eq
    laws.integrate_depth_error(sa, u, p.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_eq, u_cr, s_dot)
    return u


class BoundaryLayerSMC(SlidingModeController):
    """The SMC of eqs. (11)-(14) with the switching term in a boundary layer of width ``phi``
    (units of s). ``u_limit``: anti-windup limit of the depth integral (inf: off).

    Parameters
    ----------
    design : SMCDesign
        The sliding design (:func:`afsmc.design.smc_design`).
    phi : float
        Boundary-layer width, in the units of s (> 0): sat(s / phi) replaces sign(s).
    dt : float
        Controller period, s (> 0).
    u_limit : float
        Anti-windup limit of the depth integral, rad (inf: off).
    tau_sdot : float
        Time constant of the logged, filtered s_dot, s (> 0).
    operating_point : OperatingPoint
        The equilibrium the design model was taken about (ORIGIN for eq. (4)).
    """

    name = "bl_smc"

    def __init__(self, design, phi: float, dt: float = 1e-3, u_limit: float = math.inf,
                 tau_sdot: float = 0.02, operating_point: OperatingPoint = ORIGIN):
        self._init_sliding(design, dt, u_limit, tau_sdot, phi=check_gain(phi, "phi"),
                           operating_point=operating_point)

    @property
    def params(self) -> BlSmcParams:
        return BlSmcParams(self.sliding, self.phi, self.u_limit, self.tau_sdot)

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            The sliding design's record (:meth:`SlidingModeController.gains_record`) with phi.
        """
        return {**super().gains_record(), "phi": self.phi}
