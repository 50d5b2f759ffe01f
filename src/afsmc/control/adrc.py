"""Linear ADRC of depth through pitch: the cascade (ADRC-1), (ADRC-2) of
:mod:`afsmc.design.adrc` (Gao 2003), observers by forward Euler at the controller period.

At step k: the laws use the estimates of step k; then each observer advances with the
measurement of step k and the input that was applied (the measured pitch for the depth
observer; for the pitch observer the fin command limited to u_limit, so that a saturated fin
does not wind the estimate of f_theta up). Both observers start at the first measurement with
zero derivative and disturbance estimates. Logged: theta_d, the estimates f_z and f_theta, and
the depth estimate z1.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ..design.adrc import ADRCDesign
from ..errors import InputError
from ..jit import njit
from ..models import OperatingPoint
from .contract import (DesignedController, check_gain, check_operating_point, check_params,
                       check_period, register_law)

STATE_NAMES = ("z1", "z2", "x1", "x2", "x3", "started")
Z1, Z2, X1, X2, X3, STARTED = range(len(STATE_NAMES))


class AdrcParams(NamedTuple):
    w_cz: float
    l1: float
    l2: float
    b_z: float
    theta_max: float
    kp: float
    kd: float
    beta1: float
    beta2: float
    beta3: float
    b_theta: float
    u_limit: float
    theta0: float          # pitch and fin of the operating point (rad)
    fin0: float


@register_law(AdrcParams)
@njit(forceinline=True)
def adrc_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """(ADRC-1), (ADRC-2) and one forward-Euler step of both observers, in deviations from
    the operating point: theta - theta0, u = fin0 + the ADRC command."""
    th = y[2] - p.theta0
    if state[STARTED] == 0.0:
        state[STARTED] = 1.0
        state[Z1] = y[3]
        state[X1] = th
    theta_d = (p.w_cz * (z_ref - state[Z1]) - state[Z2]) / p.b_z
    theta_d = min(max(theta_d, -p.theta_max), p.theta_max)
    u = p.fin0 + (p.kp * (theta_d - state[X1]) - p.kd * state[X2] - state[X3]) / p.b_theta
    u_applied = min(max(u, -p.u_limit), p.u_limit) - p.fin0
    ez = y[3] - state[Z1]
    z1 = state[Z1] + dt * (state[Z2] + p.b_z * th + p.l1 * ez)
    state[Z2] += dt * p.l2 * ez
    state[Z1] = z1
    ex = th - state[X1]
    x1 = state[X1] + dt * (state[X2] + p.beta1 * ex)
    x2 = state[X2] + dt * (state[X3] + p.b_theta * u_applied + p.beta2 * ex)
    state[X3] += dt * p.beta3 * ex
    state[X1] = x1
    state[X2] = x2
    info[0] = theta_d
    info[1] = state[Z2]
    info[2] = state[X3]
    info[3] = state[Z1]
    return u


class ADRC(DesignedController):
    """Linear ADRC cascade with the gains of an :class:`ADRCDesign` (its period is the
    controller's: the observers are discretised at it).

    Parameters
    ----------
    design : ADRCDesign
        The gains (:func:`afsmc.design.adrc_design`); its ``period`` is the controller period.
    u_limit : float
        Fin command limit the pitch observer is fed with, rad (> 0; inf: off).
    operating_point : OperatingPoint, optional
        The equilibrium the law sees deviations from; default the design's.
    """

    name = "adrc"
    STATE_LENGTH = len(STATE_NAMES)
    STATE_NAMES = STATE_NAMES
    info_names = ("theta_d", "f_z", "f_theta", "z_hat")

    def __init__(self, design: ADRCDesign, u_limit: float = math.inf,
                 operating_point: OperatingPoint | None = None):
        if not isinstance(design, ADRCDesign):
            raise InputError("<argument>", "design", "an ADRCDesign (afsmc.design.adrc_design)",
                             type(design).__name__)
        u_limit = check_gain(u_limit, "u_limit", allow_inf=True)
        d = design
        self._set(design=d)
        self._set(period=check_period(d.period))
        self._set(u_limit=u_limit)
        op = check_operating_point(design.operating_point if operating_point is None
                                   else operating_point)
        self._set(_operating_point=op)
        self._set(_params=check_params(AdrcParams(
            d.w_cz, d.l1, d.l2, d.b_z, d.theta_max, d.kp, d.kd, d.beta1, d.beta2, d.beta3,
            d.b_theta, u_limit, op.theta, op.fin)))

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            The four bandwidths (rad/s), b_z, b_theta, theta_max_deg (degrees) and u_limit.
        """
        d = self.design
        return {"w_cz": d.w_cz, "w_oz": d.w_oz, "w_c": d.w_c, "w_o": d.w_o, "b_z": d.b_z,
                "b_theta": d.b_theta, "theta_max_deg": math.degrees(d.theta_max),
                "u_limit": self.u_limit}
