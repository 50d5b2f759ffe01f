"""LQR and LQI depth control: u = -K e with the gains of :func:`afsmc.design.lqr_design`.

u = fin0 - K e, e = [w - w0, q, theta - theta0 - theta_ref, z - z_ref] (LQR; w0, theta0, fin0:
the operating point of the design model, zero for eq. (4)) or the same with
zeta = int (z - z_ref) dt (LQI). zeta is integrated by forward Euler at the controller period and held while
|u| >= u_limit (anti-windup by conditional integration, as the sliding-mode laws).
Logged: e_z = z - z_ref, zeta, and the integral's share -K_zeta zeta of u (LQI).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..design.lqr import LQRDesign
from ..errors import InputError
from ..jit import njit
from ..models import OperatingPoint
from .contract import (DesignedController, check_gain, check_operating_point, check_params,
                       check_period, register_law)

STATE_NAMES = ("zeta",)
ZETA = 0


class LqrParams(NamedTuple):
    K: np.ndarray          # (4,) or (5,)
    u_limit: float
    op: OperatingPoint     # the design model's operating point (w0, theta0, fin0)


@register_law(LqrParams)
@njit(forceinline=True)
def lqr_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """u = fin0 - K [w - w0, q, theta - theta0 - theta_ref, z - z_ref(, zeta)]."""
    e_z = y[3] - z_ref
    u = p.op.fin - (p.K[0] * (y[0] - p.op.w) + p.K[1] * y[1]
                    + p.K[2] * (y[2] - p.op.theta - theta_ref) + p.K[3] * e_z)
    u_int = 0.0
    if p.K.shape[0] == 5:
        u_int = -p.K[4] * state[ZETA]
        u += u_int
        if not (abs(u) >= p.u_limit):
            state[ZETA] += dt * e_z
    info[0] = e_z
    info[1] = state[ZETA]
    info[2] = u_int
    return u


class _StateFeedback(DesignedController):
    info_names = ("e_z", "zeta", "u_int")
    integral: bool
    STATE_LENGTH = len(STATE_NAMES)
    STATE_NAMES = STATE_NAMES

    def __init__(self, design: LQRDesign, dt: float = 1e-3, u_limit: float = math.inf,
                 operating_point: OperatingPoint | None = None):
        if not isinstance(design, LQRDesign) or design.integral_action != self.integral:
            raise InputError("<argument>", "design", "an LQRDesign (afsmc.design.lqr_design) "
                             f"with integral_action={self.integral}",
                             type(design).__name__ if not isinstance(design, LQRDesign) else
                             f"integral_action={design.integral_action}")
        u_limit = check_gain(u_limit, "u_limit", allow_inf=True)
        self._set(design=design)
        self._set(period=check_period(dt))
        self._set(u_limit=u_limit)
        self._set(_operating_point=check_operating_point(
            design.operating_point if operating_point is None else operating_point))
        self._set(_params=check_params(LqrParams(np.ascontiguousarray(design.K, dtype=float),
                                                 u_limit, self._operating_point)))

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            K, the diagonal of Q, R, the closed-loop poles (as strings), integral_action and
            u_limit.
        """
        d = self.design
        return {"K": d.K.tolist(), "Q_diag": np.diag(d.Q).tolist(), "R": d.R,
                "poles": [str(complex(p)) for p in d.poles], "integral_action": d.integral_action,
                "u_limit": self.u_limit}


class LQR(_StateFeedback):
    """State feedback u = -K e from an LQR design (no integral action).

    Parameters
    ----------
    design : LQRDesign
        A design of :func:`afsmc.design.lqr_design` with ``integral_action=False``.
    dt : float
        Controller period, s (> 0).
    u_limit : float
        Anti-windup limit, rad (inf: off; without integral action nothing winds up).
    operating_point : OperatingPoint, optional
        The equilibrium the law sees deviations from; default the design's.
    """

    name = "lqr"
    integral = False


class LQI(_StateFeedback):
    """LQR with integral action on depth (a design with ``integral_action=True``).

    Parameters
    ----------
    design : LQRDesign
        A design of :func:`afsmc.design.lqr_design` with ``integral_action=True``.
    dt : float
        Controller period, s (> 0): zeta is integrated by forward Euler at it.
    u_limit : float
        Anti-windup limit, rad: zeta is held while |u| >= u_limit (inf: off).
    operating_point : OperatingPoint, optional
        The equilibrium the law sees deviations from; default the design's.
    """

    name = "lqi"
    integral = True
