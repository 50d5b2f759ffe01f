"""Trim of the surge plant (:mod:`afsmc.models.surge`): the propeller command that holds a
speed, and the speed a fixed command holds.

At an equilibrium q = 0 and u' = w' = q' = 0. The heave and pitch equations at u = U are then
those of the vertical-plane trim (:func:`afsmc.design.trim`: w, theta and the fin at U and the
climb rate), and the surge equation::

  (1 - t_d) T(n, U) + X_u|u| U|U| + X_u exp(-X_u_fade U) U + X_uu_dsds U^2 ds^2
        - (W - B) sin(theta) = 0

gives the thrust, and from it the rpm: T_nn n^2 + T_nu U n = T for n > 0 (rev/s), the positive
root (:func:`surge_trim`). At a fixed command (rpm, or thrust for a set without a propeller
model) the speed of a steady flight is the root in U of that surge equation along the branch of
trims (:func:`steady_speed`, Brent's method). Residuals are those of the compiled plant
(:func:`afsmc.models.surge.surge_rhs`, u' included).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import InputError, is_finite_number
from ..models.surge import S_HOLD, check_surge_data, surge_rhs, surge_row
from ..params import VehicleParams
from .trim import TRIM_ACCEPT_RESIDUAL, NoTrimError, Trim, trim

#: Brent's method on the speed stops at this width (m/s).
SPEED_TOLERANCE = 1e-13
#: The bracket of a steady speed is searched from the guess by these factors, this many times.
BRACKET_FACTOR, BRACKET_STEPS = 1.2, 12


@dataclass(frozen=True)
class SurgeTrim:
    """An equilibrium of the surge plant: the vertical-plane trim at the speed, and the
    propeller command that holds it.

    Attributes
    ----------
    trim : Trim
        The heave-pitch trim at ``U`` (w, theta, fin, the limits: :class:`afsmc.design.Trim`).
    U : float
        The surge speed (m/s).
    thrust : float
        The thrust T (N) the surge equation needs.
    rpm : float
        The propeller command (rpm) giving it; nan for a set without a propeller model (a
        thrust command).
    residual : float
        The largest |u'|, |w'|, |q'|, |z' + climb_rate| of the compiled surge plant.
    """

    trim: Trim
    U: float
    thrust: float
    rpm: float
    residual: float

    @property
    def fin(self) -> float:
        """The stern plane (rad)."""
        return self.trim.fin

    @property
    def theta(self) -> float:
        """The pitch (rad)."""
        return self.trim.theta

    @property
    def w(self) -> float:
        """The heave velocity (m/s)."""
        return self.trim.w

    @property
    def feasible(self) -> bool:
        """Within the fin and pitch limits (:attr:`afsmc.design.Trim.feasible`)."""
        return self.trim.feasible

    @property
    def command(self) -> float:
        """The rpm, or the thrust (N) of a set without a propeller model."""
        return self.thrust if math.isnan(self.rpm) else self.rpm


def _command_row(params, U, rpm, thrust, t: Trim):
    return surge_row(params, U, 0.0 if rpm is None else rpm, 0.0 if thrust is None else thrust,
                     False, (t.heave_force, t.pitch_moment), t.current)


def surge_residual(params: VehicleParams, U: float, t: Trim, *, rpm: float | None = None,
                   thrust: float | None = None) -> np.ndarray:
    """[u', w', q', z' + climb_rate] of the compiled surge plant at the trim ``t`` flown at
    ``U`` with the command (rpm, or thrust for a set without a propeller model).

    Parameters
    ----------
    params : VehicleParams
    U : float
        Surge speed (m/s).
    t : Trim
        Its heave velocity, pitch, fin, climb rate, loads and current are read.
    rpm, thrust : float, optional
        The command (one of them).

    Returns
    -------
    ndarray (4,)
    """
    row = _command_row(params, U, rpm, thrust, t)
    dx = np.zeros(6)
    surge_rhs(np.array([t.w, 0.0, t.theta, 0.0, 0.0, U]), float(t.fin), row, float(row[-3]),
              float(row[-2]), float(row[-1]), dx)
    assert row[S_HOLD] == 0.0
    return np.array([dx[5], dx[0], dx[1], dx[3] + t.climb_rate])


def drag_thrust(params: VehicleParams, U: float, t: Trim) -> float:
    """The thrust T (N) that balances the surge equation at the trim ``t`` flown at ``U``.

    Parameters
    ----------
    params : VehicleParams
    U : float
        Surge speed (m/s).
    t : Trim

    Returns
    -------
    float
        -(X_u|u| U|U| + X_u exp(-X_u_fade U) U + X_uu_dsds U^2 fin^2 - (W - B) sin(theta))
        / (1 - t_d).
    """
    p = params
    force = (p.X_uu * U * abs(U) + p.X_u * math.exp(-p.X_u_fade * abs(U)) * U
             + p.X_uu_dsds * U * U * t.fin * t.fin - (p.weight - p.buoyancy) * math.sin(t.theta))
    return -force / (1.0 - p.t_d)


def rpm_for_thrust(params: VehicleParams, thrust: float, U: float) -> float:
    """The propeller command (rpm) of thrust T at speed U: the positive root of
    T_nn n^2 + T_nu U n = T (n in rev/s).

    Parameters
    ----------
    params : VehicleParams
        A set with a propeller model (T_nn > 0).
    thrust : float
        T (N, > 0).
    U : float
        Surge speed (m/s).

    Returns
    -------
    float

    Raises
    ------
    NoTrimError
        For a thrust that is not > 0 (the flight needs the propeller reversed).
    """
    if not thrust > 0:
        raise NoTrimError("<argument>", "U", "a flight the propeller drives forwards (thrust "
                          "> 0)", f"{U:g} m/s needs a thrust of {thrust:.4g} N")
    a, b = params.T_nn, params.T_nu * U
    ns = (-b + math.sqrt(b * b + 4.0 * a * thrust)) / (2.0 * a)
    return 60.0 * ns


def surge_trim(params: VehicleParams, U: float, *, climb_rate: float = 0.0,
               loads=(0.0, 0.0), current: float = 0.0, fin_limit: float = math.inf,
               pitch_limit: float = math.inf) -> SurgeTrim:
    """The equilibrium of the surge plant at speed ``U``: w, theta, fin (:func:`afsmc.design.trim`)
    and the propeller command (rpm, or thrust) that holds U (module docstring).

    Parameters
    ----------
    params : VehicleParams
        A set with surge data.
    U : float
        Surge speed through the water (m/s, > 0).
    climb_rate : float
        Steady vertical speed (m/s, up positive).
    loads : (float, float)
        Constant heave force (N) and pitch moment (N m).
    current : float
        Vertical current (m/s, down positive).
    fin_limit, pitch_limit : float
        The limits the trim's feasibility is checked against (rad).

    Returns
    -------
    SurgeTrim
        Its residual below TRIM_ACCEPT_RESIDUAL.

    Raises
    ------
    InputError
        For a set without surge data (naming ``surge.X_uu``) or an input :func:`trim` refuses.
    NoTrimError
        When the heave-pitch trim does not exist, or the flight needs reversed thrust.
    """
    check_surge_data(params)
    t = trim(params, U, climb_rate=climb_rate, loads=loads, current=current,
             fin_limit=fin_limit, pitch_limit=pitch_limit)
    T = drag_thrust(params, t.U, t)
    if params.T_nn > 0:
        rpm = rpm_for_thrust(params, T, t.U)
        res = surge_residual(params, t.U, t, rpm=rpm)
    else:
        rpm = math.nan
        res = surge_residual(params, t.U, t, thrust=T)
    worst = float(np.max(np.abs(res)))
    if not worst <= TRIM_ACCEPT_RESIDUAL:
        raise NoTrimError("<argument>", "U", "a trim of the surge plant within the residual "
                          f"{TRIM_ACCEPT_RESIDUAL:g}", f"{U:g} m/s: residual {worst:.3g}")
    return SurgeTrim(t, t.U, T, rpm, worst)


def steady_speed(params: VehicleParams, *, rpm: float | None = None,
                 thrust: float | None = None, climb_rate: float = 0.0, loads=(0.0, 0.0),
                 current: float = 0.0, guess: float = 1.5, fin_limit: float = math.inf,
                 pitch_limit: float = math.inf) -> SurgeTrim:
    """The steady flight at a fixed propeller command: the speed at which the surge equation
    balances along the branch of trims (module docstring).

    Parameters
    ----------
    params : VehicleParams
        A set with surge data.
    rpm : float, optional
        The propeller command (rpm), for a set with a propeller model.
    thrust : float, optional
        The thrust command (N), for a set without one.
    climb_rate : float
        Steady vertical speed (m/s, up positive).
    loads, current : see :func:`surge_trim`.
    guess : float
        Where the search for the speed starts (m/s, > 0).
    fin_limit, pitch_limit : float
        The limits feasibility is checked against (rad).

    Returns
    -------
    SurgeTrim
        At the steady speed (to SPEED_TOLERANCE), with the command given.

    Raises
    ------
    InputError
        For a command of the wrong kind for the set, or not finite.
    NoTrimError
        When no speed within the search (guess / 1.2^12 to guess 1.2^12) balances, or the
        trims there do not exist.
    """
    check_surge_data(params)
    prop = params.T_nn > 0
    key, cmd = ("rpm", rpm) if prop else ("thrust", thrust)
    other = thrust if prop else rpm
    if other is not None or not is_finite_number(cmd):
        raise InputError("<argument>", key, f"a finite {key} command (the set "
                         f"'{params.name}' has {'a' if prop else 'no'} propeller model)",
                         repr(cmd if other is None else other))
    kw = dict(climb_rate=climb_rate, loads=loads, current=current)

    def surge_force(U):
        t = trim(params, U, **kw)
        return surge_residual(params, U, t, rpm=rpm, thrust=thrust)[0]

    def safe(U):
        try:
            return surge_force(U)
        except NoTrimError:
            return math.nan

    lo = hi = float(guess)
    f_lo = f_hi = safe(lo)
    for _ in range(BRACKET_STEPS):
        if f_lo > 0 and f_hi < 0:
            break
        if not f_lo > 0:
            lo /= BRACKET_FACTOR
            f_lo = safe(lo)
        if not f_hi < 0:
            hi *= BRACKET_FACTOR
            f_hi = safe(hi)
    if not (f_lo > 0 and f_hi < 0):
        raise NoTrimError("<argument>", key, f"a {key} command that holds a steady flight "
                          f"(climb rate {climb_rate:g} m/s)", f"{cmd:.6g} {'rpm' if prop else 'N'}: "
                          f"no speed between "
                          f"{lo:.3g} and {hi:.3g} m/s balances the surge equation")
    U = brentq(surge_force, lo, hi, xtol=SPEED_TOLERANCE, rtol=1e-15)
    t = trim(params, U, fin_limit=fin_limit, pitch_limit=pitch_limit, **kw)
    res = surge_residual(params, U, t, rpm=rpm, thrust=thrust)
    T = float(thrust) if not prop else drag_thrust(params, U, t)
    return SurgeTrim(t, U, T, float(rpm) if prop else math.nan, float(np.max(np.abs(res))))
