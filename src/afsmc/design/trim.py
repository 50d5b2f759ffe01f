"""Trim: the equilibrium of the nonlinear vertical-plane model, and the linear model about it.

The nonlinear model (:mod:`afsmc.models.nonlinear`; Fossen 2011 eqs. (7.8)-(7.9) in the
vertical plane with Prestero's hydrodynamics) is in equilibrium at surge speed U when
q = 0 and w' = q' = 0, with the depth changing at a constant rate z' = -climb_rate:

  (Z_uw U + Z_w) w + Z_w|w| w|w| + Z_uu_ds U^2 ds + (W - B) cos(theta) + Z_ext = 0
  M_uw U w + M_w|w| w|w| + M_uu_ds U^2 ds - (z_G W - z_B B) sin(theta)
        - (x_G W - x_B B) cos(theta) + M_ext = 0
  -U sin(theta) + w cos(theta) + v_c = -climb_rate

three equations in the heave velocity through the water w, the pitch theta and the stern
plane ds. :func:`trim` solves them by Newton's method on the residual the compiled plant
itself computes ([w', q', z' + climb_rate] of :func:`afsmc.models.nonlinear.nonlinear_rhs`),
with the analytic Jacobian of :func:`afsmc.models.nonlinear.nonlinear_jacobian`, and follows
the branch of equilibria that starts at the neutral vehicle in level flight (w = theta = ds =
0 with W = B, no loads): net buoyancy, loads, current and climb rate are raised from 0 to
their values in steps (continuation), Newton converging at each. The model has other,
disconnected equilibria (at low speed a steep nose-down flight on the hull's cross-flow
drag); they are not the trim an autopilot flies and are not returned. :func:`linearize` is
the Jacobian at the trim.

The shipped REMUS sets are 7 N buoyant: at 1.5 m/s level flight needs ds = -9.1 deg
(``prestero2001``) and -11.7 deg (``chen2019``) (docs/models.md).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..models.linear import LinearModel, OperatingPoint
from ..models.nonlinear import coefficient_vector, nonlinear_jacobian, nonlinear_rhs
from ..params import VehicleParams

#: Newton stops when the largest residual (m/s^2, rad/s^2 and m/s) is below this.
TRIM_TOLERANCE = 1e-12
#: A trim is accepted when its largest residual (same units) is below this: Newton aims at
#: TRIM_TOLERANCE, but on a stiff branch the last step may stop a little above it.
TRIM_ACCEPT_RESIDUAL = 1e-10
#: :func:`linearize` takes a trim as an equilibrium of the parameters it is given when their
#: residual at it is below this: a check that the trim belongs to these parameters (a trim of
#: other ones is refused), not a second convergence test, so looser than the acceptance.
LINEARIZE_RESIDUAL = 1e-8
#: Newton steps per continuation step.
MAX_ITERATIONS = 30
#: Continuation steps from the neutral vehicle (net buoyancy, loads and climb rate scaled by
#: 0, 1/N, ..., 1), halved where the branch turns sharply.
HOMOTOPY_STEPS = 8
#: Beyond these angles the model's linear fin lift and small-angle hydrodynamics mean
#: nothing: a "solution" there is reported as no trim.
MAX_TRIM_ANGLE = math.radians(60.0)


class NoTrimError(InputError):
    """The vehicle has no equilibrium for what was asked (the request itself was valid).

    Raised by :func:`trim`; an :class:`afsmc.errors.InputError`, so the CLI reports it as one.

    Parameters
    ----------
    source : str
        The file, or ``"<argument>"`` for a value passed in code.
    key : str
        The key the trim was refused for (:func:`trim`: ``"U"``, the speed).
    expected : str
        What was needed: a speed at which the parameter set has an equilibrium within the
        angle limits, with what was asked (climb rate, loads, current).
    found : str
        The speed, and why it has no trim.
    """


@dataclass(frozen=True)
class Trim:
    """An equilibrium of the nonlinear vertical-plane model (see the module docstring).

    Attributes
    ----------
    params_name : str           the parameter set
    U : float                   surge speed through the water (m/s)
    climb_rate : float          vertical speed, up positive (m/s): z' = -climb_rate
    heave_force, pitch_moment : float   constant external loads Z_ext (N), M_ext (N m)
    current : float             vertical current v_c (m/s, down positive)
    w, theta, fin : float       heave velocity (m/s), pitch (rad), stern plane (rad)
    residual : float            largest |w'|, |q'|, |z' + climb_rate| of the compiled plant
    iterations : int            Newton steps taken
    fin_limit, pitch_limit : float   the limits checked (rad; inf: none)
    """

    params_name: str
    U: float
    climb_rate: float
    heave_force: float
    pitch_moment: float
    current: float
    w: float
    theta: float
    fin: float
    residual: float
    iterations: int
    fin_limit: float
    pitch_limit: float

    @property
    def fin_ok(self) -> bool:
        """|fin| within the fin limit."""
        return abs(self.fin) <= self.fin_limit

    @property
    def pitch_ok(self) -> bool:
        """|theta| within the pitch limit."""
        return abs(self.theta) <= self.pitch_limit

    @property
    def feasible(self) -> bool:
        """Inside both limits: the vehicle can hold this flight with authority to spare
        (:attr:`fin_margin`)."""
        return self.fin_ok and self.pitch_ok

    @property
    def fin_margin(self) -> float:
        """fin_limit - |fin| (rad): the stern-plane authority left on the trim's side."""
        return self.fin_limit - abs(self.fin)

    @property
    def operating_point(self) -> OperatingPoint:
        """(w, theta, fin) of the trim as an :class:`afsmc.models.OperatingPoint` (m/s, rad,
        rad): the equilibrium a controller designed about it takes deviations from."""
        return OperatingPoint(self.w, self.theta, self.fin)

    @property
    def state(self) -> np.ndarray:
        """[w, q, theta, z] of the trim at depth 0."""
        return np.array([self.w, 0.0, self.theta, 0.0])

    def flight(self) -> str:
        """"holding depth at 1.5 m/s" or "climbing at 0.30 m/s at 1.5 m/s".

        Returns
        -------
        str
            The flight the trim holds, in words: holding depth, or climbing or diving at
            |climb_rate| (m/s), at the surge speed U (m/s).
        """
        if self.climb_rate == 0.0:
            return f"holding depth at {self.U:g} m/s"
        verb = "climbing" if self.climb_rate > 0 else "diving"
        return f"{verb} at {abs(self.climb_rate):.2f} m/s at {self.U:g} m/s"

    def problems(self) -> list[str]:
        """One sentence per limit the trim exceeds (empty when feasible), e.g. "holding depth at
        1 m/s needs -17.0 deg of fin; the limit is 15 deg".

        Returns
        -------
        list of str
            The fin limit's sentence (if |fin| > fin_limit), then the pitch limit's (if
            |theta| > pitch_limit).
        """
        out = []
        if not self.fin_ok:
            out.append(f"{self.flight()} needs {math.degrees(self.fin):.1f} deg of fin; the "
                       f"limit is {math.degrees(self.fin_limit):g} deg")
        if not self.pitch_ok:
            out.append(f"{self.flight()} needs {math.degrees(self.theta):.1f} deg of pitch; the "
                       f"limit is {math.degrees(self.pitch_limit):g} deg")
        return out


def _number(value, key: str, expected: str, positive: bool = False, inf: bool = False) -> float:
    """``value`` as a float, or InputError naming ``key``."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and \
        not math.isnan(value) and (inf or math.isfinite(value)) and (not positive or value > 0)
    if not ok:
        raise InputError("<argument>", key, expected, repr(value))
    return float(value)


def trim_residual(params: VehicleParams, U: float, w: float, theta: float, fin: float,
                  climb_rate: float = 0.0, loads=(0.0, 0.0), current: float = 0.0
                  ) -> np.ndarray:
    """[w', q', z' + climb_rate] of the compiled plant at (w, q = 0, theta) with the fin held:
    zero at a trim."""
    c = coefficient_vector(params, U)
    dx = np.zeros(5)
    nonlinear_rhs(np.array([w, 0.0, theta, 0.0, 0.0]), float(fin), c, 0, float(loads[0]),
                  float(loads[1]), float(current), dx)
    return np.array([dx[0], dx[1], dx[3] + climb_rate])


def _scaled(params: VehicleParams, lam: float) -> VehicleParams:
    """``params`` with its net buoyancy and hydrostatic trim moment scaled by ``lam``
    (B -> W + lam (B - W), x_B B -> x_G W + lam (x_B B - x_G W)): neutral at 0, itself at 1."""
    if lam == 1.0:
        return params
    W = params.weight
    B = W + lam * (params.buoyancy - W)
    x_B = (params.x_G * W + lam * (params.x_B * params.buoyancy - params.x_G * W)) / B
    return params.replace(buoyancy=B, x_B=x_B)


def _newton(params, U, x0, climb, loads, v_c):
    """Newton's method on :func:`trim_residual` from x0 = (w, theta, fin); returns (x,
    residual, steps), x None when it does not converge to a trim within MAX_TRIM_ANGLE."""
    x = np.array(x0, dtype=float)
    res = trim_residual(params, U, *x, climb, loads, v_c)
    for n in range(MAX_ITERATIONS + 1):
        if np.max(np.abs(res)) <= TRIM_TOLERANCE:
            break
        if n == MAX_ITERATIONS:
            return None, res, n
        A, B = nonlinear_jacobian(params, U, [x[0], 0.0, x[1], 0.0])
        J = np.column_stack([A[[0, 1, 3]][:, [0, 2]], B[[0, 1, 3]]])
        try:
            x = x + np.linalg.solve(J, -res)
        except np.linalg.LinAlgError:
            return None, res, n
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[1:])) > MAX_TRIM_ANGLE:
            return None, res, n
        res = trim_residual(params, U, *x, climb, loads, v_c)
    return x, res, n


def trim(params: VehicleParams, U: float, *, climb_rate: float = 0.0, loads=(0.0, 0.0),
         current: float = 0.0, fin_limit: float = math.inf,
         pitch_limit: float = math.inf) -> Trim:
    """The equilibrium of the nonlinear model at surge speed ``U`` (module docstring).

    Parameters
    ----------
    params : VehicleParams
    U : float                   surge speed through the water, m/s (> 0)
    climb_rate : float          steady vertical speed, m/s, up positive (0: level flight)
    loads : (Z_ext, M_ext)      constant heave force (N) and pitch moment (N m)
    current : float             vertical current, m/s, down positive
    fin_limit, pitch_limit : float   limits (rad) :attr:`Trim.feasible` is checked against

    Returns
    -------
    Trim
        with its residual (below TRIM_ACCEPT_RESIDUAL) and whether it lies within the
        limits.

    Raises
    ------
    InputError
        for a speed <= 0 or non-finite input;
    NoTrimError (an InputError)
        when no equilibrium with |pitch| and |fin| below 60 deg exists on the branch from the
        neutral vehicle (the message gives the speed and what was asked).
    """
    if not isinstance(params, VehicleParams):
        raise InputError("<argument>", "params", "a VehicleParams", type(params).__name__)
    U = _number(U, "U", "a finite forward speed > 0 m/s", positive=True)
    climb = _number(climb_rate, "climb_rate", "a finite vertical speed (m/s)")
    try:
        z_ext, m_ext = loads
    except (TypeError, ValueError):
        raise InputError("<argument>", "loads", "(heave force N, pitch moment N m)",
                         repr(loads)) from None
    z_ext = _number(z_ext, "loads[0]", "a finite heave force (N)")
    m_ext = _number(m_ext, "loads[1]", "a finite pitch moment (N m)")
    v_c = _number(current, "current", "a finite vertical current (m/s)")
    fin_lim = _number(fin_limit, "fin_limit", "an angle > 0 rad (inf: none)", True, True)
    pitch_lim = _number(pitch_limit, "pitch_limit", "an angle > 0 rad (inf: none)", True, True)
    x = np.zeros(3)                              # w, theta, fin of the neutral vehicle
    lam, step, it, res = 0.0, 1.0 / HOMOTOPY_STEPS, 0, np.zeros(3)
    while lam < 1.0:
        trial = min(1.0, lam + step)
        x_new, res, n = _newton(_scaled(params, trial), U, x, trial * climb,
                                (trial * z_ext, trial * m_ext), trial * v_c)
        it += n
        if x_new is None:
            step *= 0.5                          # a sharp turn of the branch: smaller steps
            if step < 1.0 / (HOMOTOPY_STEPS * 2 ** 10):
                break
            continue
        lam, x = trial, x_new
    worst = float(np.max(np.abs(res)))
    if lam < 1.0 or not worst <= TRIM_ACCEPT_RESIDUAL:
        asked = (f"climb rate {climb:g} m/s, loads ({z_ext:g} N, {m_ext:g} N m), current "
                 f"{v_c:g} m/s")
        why = (f"the vertical speed through the water, {abs(climb + v_c):g} m/s, needs more "
               f"pitch than {math.degrees(MAX_TRIM_ANGLE):g} deg at this speed") if abs(climb + v_c) >= U * math.sin(
                   MAX_TRIM_ANGLE) else ("the fin's lift, Z_uu_ds U^2 and M_uu_ds U^2, is too "
                                         "small to balance the loads")
        raise NoTrimError("<argument>", "U", f"a speed at which '{params.name}' has an "
                          f"equilibrium with |pitch| and |fin| <= "
                          f"{math.degrees(MAX_TRIM_ANGLE):g} deg ({asked})",
                          f"{U:g} m/s: no such trim ({why})")
    return Trim(params.name, U, climb, z_ext, m_ext, v_c, float(x[0]), float(x[1]),
                float(x[2]), worst, it, fin_lim, pitch_lim)


def linearize(params: VehicleParams, trim_point: Trim) -> LinearModel:
    """x' = A x + B u about ``trim_point`` (x, u the deviations from it): the Jacobian of the
    nonlinear model (:func:`afsmc.models.nonlinear.nonlinear_jacobian`) at the trim, as a
    :class:`LinearModel` whose ``operating_point`` is the trim. ``T``, ``A_prime``, ``B_prime``
    are the mass matrix and T A, T B (the form of eq. (3)). With W = B, z_G = x_G = 0 in level
    flight this is :func:`afsmc.models.linear_model` (tested).

    Parameters
    ----------
    params : VehicleParams
        The parameter set: the one ``trim_point`` was solved for (or any other of which it is
        an equilibrium, to LINEARIZE_RESIDUAL).
    trim_point : Trim
        The equilibrium (:func:`trim`); its speed ``U`` is the model's.

    Returns
    -------
    LinearModel
        A (4, 4) and B (4,) on the deviations of [w, q, theta, z] and the stern plane from
        the trim, T, A_prime, B_prime (read-only), U, ``params`` and the trim's
        ``operating_point``.

    Raises
    ------
    InputError
        If ``trim_point`` is not a :class:`Trim`, or not an equilibrium of ``params``.
    """
    if not isinstance(trim_point, Trim):
        raise InputError("<argument>", "trim", "a Trim (afsmc.design.trim)",
                         type(trim_point).__name__)
    t = trim_point
    worst = float(np.max(np.abs(trim_residual(params, t.U, t.w, t.theta, t.fin, t.climb_rate,
                                               (t.heave_force, t.pitch_moment), t.current))))
    if not worst <= LINEARIZE_RESIDUAL:
        raise InputError("<argument>", "trim", f"a trim of these parameters ('{params.name}')",
                         f"a trim of '{t.params_name}' that is no equilibrium of them "
                         f"(residual {worst:.3g})")
    A, B = nonlinear_jacobian(params, trim_point.U, trim_point.state)
    T = np.eye(4)
    T[:2, :2] = params.mass_matrix
    A_prime, B_prime = T @ A, T @ B
    for arr in (A, B, T, A_prime, B_prime):
        arr.setflags(write=False)
    return LinearModel(A=A, B=B, T=T, A_prime=A_prime, B_prime=B_prime, U=trim_point.U,
                       params=params, operating_point=trim_point.operating_point)
