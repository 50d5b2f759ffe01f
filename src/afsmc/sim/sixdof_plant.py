"""The 6-DOF plant in the kernel: Fossen's REMUS 100 with its heading autopilot, batched.

Every depth law flies it unchanged (:mod:`afsmc.sim.plant_contract`): the law commands the
stern plane, as on the vertical-plane plants, and reads the depth-plane view
x = [w, q, theta, z, s] of the 6-DOF state, where s is the horizontal distance flown (m), which
seabed profiles and distance missions are functions of (on a straight run it is the north
position x_n of the vertical-plane plants).

The plant's own state px (``N_PX``, layout ``P_*``)::

    px[0:15]   the state of afsmc.models.sixdof: [x, y, z, phi, theta, psi, u, v, w, p, q, r,
               delta_r, delta_s, n]
    px[P_S]    s, the horizontal distance flown: s' = sqrt(x'^2 + y'^2)
    px[P_HEADING:P_HEADING + 4]   the heading autopilot's state [psi_d, r_d, a_d, int e_psi]
               (afsmc.control.heading)
    px[P_RUDDER]   the rudder command it holds (rad)
    px[P_NEXT]     the time of its next call (s)

Each integration step from t: the heading autopilot, when due (every ``period`` s, from
t = 0), computes the rudder command from the state at t and the heading plan's reference;
then one classical RK4 step of [px[0:15], s] with the rudder command, the stern plane u and the
propeller command held (the Euler angles' sines and cosines evaluated at the step's start and
turned on to each stage, :func:`turned`), and the constant loads (heave force, pitch moment, vertical current of
the scenario's :class:`afsmc.models.Disturbance`). The actuator states are clipped to their
limits before each step, as in the reference traces (:func:`afsmc.models.sixdof.clip_actuators`).

Not on this plant (refused by :func:`sixdof_batch`): waves, sinusoidal loads, the linear
plant's uncertainty of eq. (5), per-scenario vertical-plane parameter sets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

from ..control.heading import (N_HEADING_STATE, PSI_D, HeadingAutopilot, HeadingParams,
                              heading_step)
from ..errors import InputError, is_finite_number
from ..jit import njit
from ..models import Disturbance
from ..models.sixdof import (N_COEF6, N_RPM, N_STATE6, PHI, PSI, Q, R, THETA, W, X_N, Y_E,
                             Z_D,
                             SixDofModel, clip_actuators, sixdof_rhs_trig, sixdof_trim)
from .plant import rk4_array_finish, rk4_array_stage
from .plant_contract import PlantFunctions, register_plant
from .status import STATUS_NONFINITE, divergence

#: Layout of the plant state px (module docstring).
P_S = N_STATE6
P_HEADING = P_S + 1
P_RUDDER = P_HEADING + N_HEADING_STATE
P_NEXT = P_RUDDER + 1
N_PX = P_NEXT + 1
#: Layout of a scenario row: the coefficient vector, then these.
R6_U, R6_RPM, R6_Z, R6_M, R6_VC = range(N_COEF6, N_COEF6 + 5)
ROW6_SIZE = N_COEF6 + 5
#: The most entries of a heading plan.
MAX_HEADING_STEPS = 10_000


@dataclass(frozen=True)
class HeadingPlan:
    """The heading reference of a 6-DOF run and the autopilot that flies it: piecewise
    constant, ``headings[j]`` (rad) from ``times[j]`` (s) on, ``times[0]`` = 0, increasing;
    Fossen's integral sliding-mode heading autopilot (:mod:`afsmc.control.heading`) with
    ``gains``, called every ``period`` s.

    Parameters
    ----------
    times : sequence of float
        Start of each heading (s): first 0, increasing.
    headings : sequence of float
        The headings (rad, not wrapped: a turn from 350 to 370 deg is a 20 deg turn).
    gains : HeadingParams
        The autopilot's gains (default: PythonVehicleSimulator's REMUS 100 values).
    period : float
        The autopilot's sample time (s, > 0; default 0.02 s, PVS's).

    Raises
    ------
    InputError
        For times that do not start at 0 or do not increase, lengths that differ, values
        that are not finite, a period that is not > 0.
    """

    times: tuple = (0.0,)
    headings: tuple = (0.0,)
    gains: HeadingParams = field(default_factory=HeadingParams)
    period: float = 0.02

    def __post_init__(self):
        times = tuple(float(t) for t in self.times)
        heads = tuple(float(h) for h in self.headings)
        if not (1 <= len(times) <= MAX_HEADING_STEPS and len(times) == len(heads)):
            raise InputError("<argument>", "heading", f"1 to {MAX_HEADING_STEPS} (time, "
                             "heading) pairs", f"{len(times)} times, {len(heads)} headings")
        if not all(math.isfinite(v) for v in times + heads):
            raise InputError("<argument>", "heading", "finite times and headings",
                             repr((times, heads)))
        if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise InputError("<argument>", "heading.times", "increasing times from 0 s",
                             repr(list(times)))
        if not (is_finite_number(self.period) and self.period > 0):
            raise InputError("<argument>", "heading.period", "a finite time > 0 s",
                             repr(self.period))
        object.__setattr__(self, "gains", HeadingAutopilot(self.gains).params)  # checked
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "headings", heads)

    @classmethod
    def steps(cls, times: Sequence[float], headings_deg: Sequence[float],
              **kw) -> "HeadingPlan":
        """Headings in degrees from the given times.

        Parameters
        ----------
        times : sequence of float
            Start of each heading (s): first 0, increasing.
        headings_deg : sequence of float
            The headings (deg).
        **kw
            ``gains``, ``period`` (:class:`HeadingPlan`).

        Returns
        -------
        HeadingPlan
        """
        return cls(tuple(times), tuple(math.radians(h) for h in headings_deg), **kw)

    @classmethod
    def lawnmower(cls, leg_time: float, legs: int, first_deg: float = 0.0,
                  turn_deg: float = 180.0, **kw) -> "HeadingPlan":
        """A lawnmower survey: ``legs`` legs of ``leg_time`` s, each turning ``turn_deg``
        from the last, alternately to starboard and to port (0, 180, 0, ... from north).

        Parameters
        ----------
        leg_time : float
            Time on each leg (s, > 0), turn included.
        legs : int
            Number of legs (>= 1).
        first_deg : float
            Heading of the first leg (deg).
        turn_deg : float
            The turn between legs (deg).
        **kw
            ``gains``, ``period`` (:class:`HeadingPlan`).

        Returns
        -------
        HeadingPlan
        """
        if not (is_finite_number(leg_time) and leg_time > 0):
            raise InputError("<argument>", "heading.leg_time", "a finite time > 0 s",
                             repr(leg_time))
        if not (isinstance(legs, int) and 1 <= legs <= MAX_HEADING_STEPS):
            raise InputError("<argument>", "heading.legs", f"an integer in [1, "
                             f"{MAX_HEADING_STEPS}]", repr(legs))
        heads = [first_deg + (turn_deg if k % 2 else 0.0) for k in range(legs)]
        return cls.steps([k * float(leg_time) for k in range(legs)], heads, **kw)

    def schedule(self) -> np.ndarray:
        """The plan as the kernel reads it.

        Returns
        -------
        ndarray (2, K)
            The times (s) and the headings (rad).
        """
        return np.array([self.times, self.headings], dtype=float)


class SixDofBatch(NamedTuple):
    """n scenarios of the 6-DOF plant (module docstring), as the kernel reads them.

    Parameters
    ----------
    rows : ndarray (n, ROW6_SIZE)
        Per scenario: the coefficient vector of :func:`afsmc.models.sixdof.sixdof_coefficients`,
        then the design speed U (m/s), the propeller command (rpm), the heave force (N), the
        pitch moment (N m) and the vertical current (m/s).
    schedule : ndarray (2, K)
        The heading plan's times (s) and headings (rad).
    gains : HeadingParams
        The heading autopilot's gains.
    period : float
        Its sample time (s).
    waves : None
        No waves on this plant (the plant cache's size is read from it).
    """

    rows: np.ndarray
    schedule: np.ndarray
    gains: HeadingParams
    period: float
    waves: None = None


def sixdof_batch(model: SixDofModel, U: float, heading: HeadingPlan,
                 disturbances: Sequence[Disturbance], rpm: float | None = None
                 ) -> SixDofBatch:
    """The batch of n scenarios of ``model`` (n = ``len(disturbances)``).

    Parameters
    ----------
    model : SixDofModel
        The vehicle.
    U : float
        The speed (m/s) the propeller holds in level flight (its trim), and the one the
        reference's pitch is taken at.
    heading : HeadingPlan
        The heading reference and autopilot.
    disturbances : sequence of Disturbance
        One per scenario: constant heave force, pitch moment and vertical current only.
    rpm : float, optional
        The propeller command (rpm); default the level trim's at U
        (:func:`afsmc.models.sixdof.sixdof_trim`).

    Returns
    -------
    SixDofBatch

    Raises
    ------
    InputError
        For a disturbance this plant does not model (waves, sinusoidal loads), a speed the
        propeller cannot hold, an rpm that is not finite.
    """
    n = len(disturbances)
    if rpm is None:
        rpm = sixdof_trim(model.params, U).n_rpm
    if not is_finite_number(rpm):
        raise InputError("<argument>", "rpm", "a finite propeller speed (rpm)", repr(rpm))
    rows = np.zeros((n, ROW6_SIZE))
    for i, d in enumerate(disturbances):
        if d.waves.Hs > 0 or d.heave_force_amp != 0.0 or d.pitch_moment_amp != 0.0:
            raise InputError("<argument>", "disturbance", "constant loads and a vertical "
                             "current on the 6-DOF plant (waves and sinusoidal loads are "
                             "not modelled on it)", repr(d))
        rows[i, :N_COEF6] = model.coefficients
        rows[i, R6_U:] = [U, rpm, d.heave_force, d.pitch_moment, d.vertical_current]
    return SixDofBatch(rows, heading.schedule(), heading.gains, float(heading.period))


def initial_state(model: SixDofModel, U: float, x0, heading: HeadingPlan,
                  rpm: float | None = None) -> np.ndarray:
    """The plant states (n, N_PX) of depth-plane initial states ``x0`` (n, 5)
    [w, q, theta, z, s]: the level trim at U (surge u = U, roll and propeller speed of
    :func:`afsmc.models.sixdof.sixdof_trim`, the fins at 0), at x = y = 0, heading the plan's
    first, with x0's heave velocity, pitch rate, pitch and depth; the autopilot's reference
    model starts at that heading.

    Parameters
    ----------
    model : SixDofModel
    U : float
        Speed (m/s).
    x0 : ndarray (n, 5)
        Depth-plane initial states.
    heading : HeadingPlan
    rpm : float, optional
        The propeller speed at the start (default the trim's).

    Returns
    -------
    ndarray (n, N_PX)
    """
    trim = sixdof_trim(model.params, U)
    x0 = np.asarray(x0, dtype=float)
    out = np.zeros((x0.shape[0], N_PX))
    out[:, :N_STATE6] = trim.state
    out[:, N_RPM] = trim.n_rpm if rpm is None else rpm
    out[:, W], out[:, Q], out[:, THETA], out[:, Z_D] = x0[:, 0], x0[:, 1], x0[:, 2], x0[:, 3]
    out[:, P_S] = x0[:, 4]
    out[:, PSI] = heading.headings[0]
    out[:, P_HEADING + PSI_D] = heading.headings[0]
    return out


@njit(forceinline=True)
def heading_reference(schedule, t):
    """The plan's heading at t: the last heading whose time is at most t."""
    j = 0
    K = schedule.shape[1]
    while j + 1 < K and schedule[0, j + 1] <= t:
        j += 1
    return schedule[1, j]


#: Below this angle (rad) a stage's sine and cosine are turned on from the step's start by a
#: series (its first omitted terms are below 1e-20 there); beyond it, evaluated directly.
SMALL_TURN = 1e-2


@njit(forceinline=True)
def turned(s0, c0, a0, a):
    """(sin a, cos a) from (s0, c0) = (sin a0, cos a0): sin(a0 + d) = s0 cos d + c0 sin d,
    cos(a0 + d) = c0 cos d - s0 sin d with d = a - a0 and sin d, cos d by their series to the
    seventh and sixth power when |d| < SMALL_TURN (an RK4 stage turns the Euler angles by about
    1e-4 rad), else directly. Agrees with math.sin, math.cos to a few units in the last place
    (tested)."""
    d = a - a0
    if abs(d) >= SMALL_TURN:
        return math.sin(a), math.cos(a)
    d2 = d * d
    sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)))
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@njit(forceinline=True)
def _rhs(x, px, trig, rudder, u, rpm, row, z_ext, m_ext, v_c, dx):
    """The 6-DOF right-hand side at the stage state x into dx[0:15], and s' into dx[P_S];
    the sines and cosines of x's Euler angles turned on from those of px (``trig``, at the
    step's start)."""
    sph, cph = turned(trig[0], trig[1], px[PHI], x[PHI])
    sth, cth = turned(trig[2], trig[3], px[THETA], x[THETA])
    sps, cps = turned(trig[4], trig[5], px[PSI], x[PSI])
    sixdof_rhs_trig(x, rudder, u, rpm, row, 0, z_ext, m_ext, v_c, sph, cph, sth, cth, sps, cps,
                    dx)
    dx[P_S] = math.sqrt(dx[X_N] * dx[X_N] + dx[Y_E] * dx[Y_E])


@njit(forceinline=True)
def _start(p, i, x0, px, x):
    for r in range(N_PX):
        px[r] = x0[r]
    _project(px, x)


@njit(forceinline=True)
def _project(px, x):
    x[0], x[1], x[2], x[3], x[4] = px[W], px[Q], px[THETA], px[Z_D], px[P_S]


@njit(forceinline=True)
def _advance(t, px, u, dt, p, i, k1, k2, k3, k4, xs, cache):
    """The heading autopilot when due, then RK4 on [px[0:15], s] (module docstring)."""
    row = p.rows[i]
    if t >= px[P_NEXT] - 1e-9 * p.period:
        px[P_RUDDER] = heading_step(p.gains, px[PSI], px[R], heading_reference(p.schedule, t),
                                    p.period, px[P_HEADING:P_HEADING + N_HEADING_STATE])
        px[P_NEXT] += p.period
    rudder, rpm = px[P_RUDDER], row[R6_RPM]
    z_ext, m_ext, v_c = row[R6_Z], row[R6_M], row[R6_VC]
    clip_actuators(px, row, 0)
    n = P_S + 1
    trig = (math.sin(px[PHI]), math.cos(px[PHI]), math.sin(px[THETA]), math.cos(px[THETA]),
            math.sin(px[PSI]), math.cos(px[PSI]))
    for r in range(n):
        xs[r] = px[r]
    for stage in range(4):                     # the tableau of afsmc.sim.plant: k2 sums
        _rhs(xs, px, trig, rudder, u, rpm, row, z_ext, m_ext, v_c, k1)
        rk4_array_stage(stage, n, px, xs, k1, k2, dt)
    rk4_array_finish(n, px, k2, dt)


@njit(forceinline=True)
def _diverged(px, x, limits):
    """STATUS_NONFINITE for any non-finite entry of px, else the depth-plane test
    (:func:`afsmc.sim.status.divergence`)."""
    for r in range(N_PX):
        if not math.isfinite(px[r]):
            return STATUS_NONFINITE
    return divergence(x, limits)


@njit(forceinline=True)
def _speed(p, i):
    return p.rows[i, R6_U]


register_plant(SixDofBatch, PlantFunctions(n_state=N_PX, start=_start, advance=_advance,
                                           project=_project, diverged=_diverged,
                                           speed=_speed))
