"""Super-twisting (second-order) sliding mode control on the paper's sliding surface
(Levant 1993; gains and their condition: :mod:`afsmc.design.super_twisting`).

With the nominal equivalent control u_n = -B2^-1 (L x1 + K s), which makes s' = 0 on the
design model (eq. (12) with K* = 0), the fin command is

    u = u_n + B2^-1 (-k1 |s|^(1/2) sign(s) + v),   v' = -k2 sign(s)

so that s' = -k1 |s|^(1/2) sign(s) + v + phi(t), phi the matched disturbance. The command is
continuous; s and s' reach zero in finite time when |phi'| <= L and the gains satisfy (ST-1).
v is integrated by forward Euler at the controller period and held while |u| >= u_limit and
the integration pushes u further out (anti-windup). Logged: s, u_eq (= u_n), u_cr (the
super-twisting term in fin radians) and the filtered s_dot.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ..design import SMCDesign
from ..design.super_twisting import SuperTwistingGains
from ..errors import InputError
from ..jit import njit
from ..models import ORIGIN, OperatingPoint
from . import laws
from .contract import check_params, register_law
from .sliding import SlidingModeController


class StsmcParams(NamedTuple):
    sa: laws.SlidingArrays
    k1: float
    k2: float
    u_limit: float
    tau_sdot: float


@register_law(StsmcParams)
@njit(forceinline=True)
def stsmc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 + u_n + B2^-1 (-k1 |s|^(1/2) sign(s) + v), v' = -k2 sign(s) (module docstring)."""
    sa = p.sa
    s, u_eq, s_dot = laws.sliding_update(sa, y, z_ref, theta_ref, dt, p.tau_sdot, state)
    u_n = u_eq - sa.K_star * s / sa.B2          # eq. (12) without the K* s term
    v = state[laws.U_CR]
    sgn = 0.0 if s == 0.0 else math.copysign(1.0, s)
    u_st = (-p.k1 * math.sqrt(abs(s)) * sgn + v) / sa.B2
    u = sa.op.fin + u_n + u_st
    dv = -p.k2 * sgn
    if not (abs(u) >= p.u_limit and dv / sa.B2 * u > 0.0):
        state[laws.U_CR] = v + dt * dv
    laws.integrate_depth_error(sa, u, p.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_n, u_st, s_dot)
    return u


class SuperTwistingSMC(SlidingModeController):
    """Super-twisting SMC on the sliding surface of ``design`` with ``gains`` from
    :func:`afsmc.design.super_twisting_gains` (checked there against condition ST-1).

    Parameters
    ----------
    design : SMCDesign
        The sliding design (:func:`afsmc.design.smc_design`): its surface and B2.
    gains : SuperTwistingGains
        k1, k2 (:func:`afsmc.design.super_twisting_gains`).
    dt : float
        Controller period, s (> 0).
    u_limit : float
        Anti-windup limit of the super-twisting integral v and the depth integral, rad
        (inf: off).
    tau_sdot : float
        Time constant of the logged, filtered s_dot, s (> 0).
    operating_point : OperatingPoint
        The equilibrium the design model was taken about (ORIGIN for eq. (4)).
    """

    name = "stsmc"

    def __init__(self, design: SMCDesign, gains: SuperTwistingGains, dt: float = 1e-3,
                 u_limit: float = math.inf, tau_sdot: float = 0.02,
                 operating_point: OperatingPoint = ORIGIN):
        if not isinstance(gains, SuperTwistingGains):
            raise InputError("<argument>", "gains", "a SuperTwistingGains "
                             "(afsmc.design.super_twisting_gains)", type(gains).__name__)
        self._init_sliding(design, dt, u_limit, tau_sdot, gains=gains,
                           operating_point=operating_point)
        check_params(self.params, allow_inf=("u_limit",))

    @property
    def params(self) -> StsmcParams:
        g = self.gains
        return StsmcParams(self.sliding, g.k1, g.k2, self.u_limit, self.tau_sdot)

    def design_warnings(self) -> list[str]:
        """What the design found wrong but flies anyway.

        Returns
        -------
        list of str
            One message when the gains do not satisfy condition ST-1, else none.
        """
        g = self.gains
        return [] if g.condition_st1 else [
            f"k1 = {g.k1:.4g}, k2 = {g.k2:.4g} do not satisfy condition ST-1 (L = {g.L:.4g})"]

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            The sliding design's record (:meth:`SlidingModeController.gains_record`) with
            k1, k2, L, L_fin, condition_st1 and k1_min.
        """
        g = self.gains
        return {**super().gains_record(), "k1": g.k1, "k2": g.k2, "L": g.L, "L_fin": g.L_fin,
                "condition_st1": g.condition_st1, "k1_min": g.k1_min}
