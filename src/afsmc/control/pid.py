"""The successive-loop PID depth autopilot of Fossen's handbook (equations (PID-1)-(PID-3) and
the gains: :mod:`afsmc.design.pid`).

With heave-velocity feedback (``K_w``, Fossen's REMUS 100 autopilot), (PID-2) gains
-K_w (w - w_0).

Discrete form at the controller period h: the integrals by forward Euler, the pitch-rate filter
q_f <- q_f + h / (T_f + h) (q - q_f) (backward Euler; T_f = 0: q_f = q), the reference filter
z_d <- z_ref + (z_d - z_ref) exp(-w_ref h) (exact for a held z_ref; w_ref = 0: z_d = z_ref),
started at the first measured depth. Conditional integration on both integrators: the depth
integral is held while theta_d is at theta_max and the error pushes it further (part of the
autopilot's structure: theta_max is its own limit), and, with a finite u_limit (the scenario's
``anti_windup``), while the fin command is at u_limit; the pitch integral is held while
|delta| >= u_limit and the error pushes delta further.
Logged: theta_d, z_d and the two integrals.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ..design.pid import PIDDesign
from ..errors import InputError
from ..jit import njit
from ..models import OperatingPoint
from .contract import (DesignedController, check_gain, check_operating_point, check_params,
                       check_period, register_law)

STATE_NAMES = ("int_z", "int_theta", "q_f", "z_d", "started")
INT_Z, INT_TH, Q_F, Z_D, STARTED = range(len(STATE_NAMES))


class PidParams(NamedTuple):
    Kp_z: float
    inv_T_z: float        # 1 / T_z (0: no outer integral)
    theta_max: float
    Kp_theta: float
    Kd_theta: float
    Ki_theta: float
    T_f: float
    w_ref: float
    u_limit: float
    theta0: float         # pitch and fin of the operating point (rad)
    fin0: float
    K_w: float            # heave-velocity feedback, fin rad per m/s (sign of the fin; 0: none)
    w0: float             # heave velocity of the operating point (m/s)


@register_law(PidParams)
@njit(forceinline=True)
def pid_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """(PID-1), (PID-2) with the filters and the anti-windup of the module docstring."""
    if state[STARTED] == 0.0:
        state[STARTED] = 1.0
        state[Z_D] = y[3] if p.w_ref > 0.0 else z_ref
        state[Q_F] = y[1]
    else:
        if p.w_ref > 0.0:
            state[Z_D] = z_ref + (state[Z_D] - z_ref) * math.exp(-p.w_ref * dt)
        else:
            state[Z_D] = z_ref
        if p.T_f > 0.0:
            state[Q_F] += dt / (p.T_f + dt) * (y[1] - state[Q_F])
        else:
            state[Q_F] = y[1]
    e_z = y[3] - state[Z_D]
    raw = p.Kp_z * (e_z + p.inv_T_z * state[INT_Z])
    theta_d = min(max(raw, -p.theta_max), p.theta_max)
    e_th = y[2] - p.theta0 - theta_d
    u = (p.fin0 - p.Kp_theta * e_th - p.Kd_theta * state[Q_F] - p.Ki_theta * state[INT_TH]
         - p.K_w * (y[0] - p.w0))
    fin_at_limit = abs(u) >= p.u_limit
    if not ((abs(raw) >= p.theta_max and e_z * raw > 0.0) or fin_at_limit):
        state[INT_Z] += dt * e_z
    if not (fin_at_limit and -p.Ki_theta * e_th * u > 0.0):   # u: the total command
        state[INT_TH] += dt * e_th
    info[0] = theta_d
    info[1] = state[Z_D]
    info[2] = state[INT_Z]
    info[3] = state[INT_TH]
    return u


class PID(DesignedController):
    """Fossen's successive-loop depth PID with the gains of a :class:`PIDDesign`.

    Parameters
    ----------
    design : PIDDesign
        The gains (:func:`afsmc.design.pid_design`).
    dt : float
        Controller period h, s (> 0).
    u_limit : float
        Anti-windup limit of the integrators, rad (inf: off).
    operating_point : OperatingPoint, optional
        The equilibrium the law sees deviations from; default the design's.
    """

    name = "pid"
    STATE_LENGTH = len(STATE_NAMES)
    STATE_NAMES = STATE_NAMES
    info_names = ("theta_d", "z_d", "int_z", "int_theta")

    def __init__(self, design: PIDDesign, dt: float = 1e-3, u_limit: float = math.inf,
                 operating_point: OperatingPoint | None = None):
        if not isinstance(design, PIDDesign):
            raise InputError("<argument>", "design", "a PIDDesign (afsmc.design.pid_design)",
                             type(design).__name__)
        u_limit = check_gain(u_limit, "u_limit", allow_inf=True)
        self._set(design=design)
        self._set(period=check_period(dt))
        self._set(u_limit=u_limit)
        op = check_operating_point(design.operating_point if operating_point is None
                                   else operating_point)
        self._set(_operating_point=op)
        d = design
        self._set(_params=check_params(PidParams(
            d.Kp_z, 0.0 if math.isinf(d.T_z) else 1.0 / d.T_z, d.theta_max, d.Kp_theta,
            d.Kd_theta, d.Ki_theta, d.T_f, d.w_ref, u_limit, op.theta, op.fin, d.K_w, op.w)))

    def design_warnings(self) -> list[str]:
        """What the design found wrong but flies anyway.

        Returns
        -------
        list of str
            One message when the pitch loop is unstable on the linear heave-pitch model
            (naming its rightmost pole), else none.
        """
        d = self.design
        if d.inner_stable:
            return []
        worst = max(d.inner_poles, key=lambda p: p.real)
        return [f"the pitch loop ({d.method}) is unstable on the linear heave-pitch model "
                f"(pole {complex(worst):.3g}); docs/controllers.md"]

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (for reports).

        Returns
        -------
        dict
            The gains and design values of the :class:`PIDDesign` (theta_max in degrees,
            the inner poles as strings) and u_limit.
        """
        d = self.design
        return {"Kp_z": d.Kp_z, "T_z": d.T_z, "theta_max_deg": math.degrees(d.theta_max),
                "Kp_theta": d.Kp_theta, "Kd_theta": d.Kd_theta, "Ki_theta": d.Ki_theta,
                "K_w": d.K_w, "w_theta": d.w_theta, "zeta": d.zeta, "T_f": d.T_f, "w_ref": d.w_ref,
                "method": d.method, "inner_stable": d.inner_stable,
                "inner_poles": [str(complex(p)) for p in d.inner_poles],
                "u_limit": self.u_limit}
