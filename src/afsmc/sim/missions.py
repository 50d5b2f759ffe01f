"""Depth missions and the reference generator.

A mission is a piecewise-linear depth profile, over time (steps, ramps, yo-yo) or over
horizontal position (seabed following: z_ref = seabed(x_n + U T_look) - altitude). The raw
profile goes through a rate- and acceleration-limited generator (state [z_r, v_r]):

  v_target = clip(v_raw + sign(e) sqrt(2 a_max |e|), -v_max, v_max),   e = z_raw - z_r
  v_r <- v_r + clip(v_target - v_r, -a_max dt, a_max dt),   z_r <- z_r + v_r dt

started at the vehicle's initial depth. With no limits, z_r = z_raw (the paper's raw step).
The pitch reference that goes with a depth rate is theta_r = -asin(v_r / U) (from z' = -U sin
theta at w = 0), so that a controller is not asked to hold theta = 0 while diving.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
from ..jit import njit

from ..errors import InputError, read_text_file, short_repr

#: A header field shown in a message: a short name of letters, digits, _ and spaces.
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_ ]{0,31}")


def _header_summary(fields) -> str:
    """What a profile's first line holds, for a message: the column names when they look like
    names, else only how many fields it has. The line itself is never echoed (hardening 2: a
    system file given as a profile had its first line printed)."""
    if not fields:
        return "an empty file"
    names = [f for f in fields if isinstance(f, str) and _NAME.fullmatch(f.strip())]
    if len(names) == len(fields) and len(fields) <= 8:
        return "columns " + ", ".join(repr(f.strip()) for f in fields)
    return f"a first line of {len(fields)} field(s) that is not a header of column names"

MISSION_TIME, MISSION_SEABED = 0, 1
#: Largest number of profile points a mission may have (a yo-yo has 2 per cycle).
MAX_MISSION_POINTS = 100_000


class MissionArrays(NamedTuple):
    kind: int
    xs: np.ndarray
    zs: np.ndarray
    altitude: float
    lookahead: float
    v_max: float
    a_max: float


@dataclass(frozen=True)
class Mission:
    """A depth profile and the limits of its reference generator (SI units).

    The profile is piecewise linear through the points (xs[j], zs[j]), held beyond the ends;
    a repeated abscissa is a jump. Build one with the constructors (:meth:`constant`,
    :meth:`steps`, :meth:`ramp`, :meth:`yoyo`, :meth:`seabed`, :meth:`seabed_csv`).

    Parameters
    ----------
    xs : tuple of float
        The points' abscissae, finite and non-decreasing: time (s) for a mission over time,
        horizontal position x_n (m) for seabed following. 1 to MAX_MISSION_POINTS points.
    zs : tuple of float
        The points' depths (m, positive down), finite: the raw depth reference over time, or
        the seabed's depth for seabed following.
    kind : int
        MISSION_TIME (0: the profile is over time) or MISSION_SEABED (1: over position,
        z_ref = seabed(x_n + U lookahead_s) - altitude).
    altitude : float
        Seabed following: the height above the seabed to hold (m).
    lookahead_s : float
        Seabed following: the look-ahead time T_look (s); the seabed is read U T_look ahead
        of the vehicle.
    max_rate : float
        Largest depth rate v_max of the reference generator (m/s), > 0; inf: no limit.
    max_accel : float
        Largest depth acceleration a_max of the reference generator (m/s^2), > 0; inf: no
        limit.

    Raises
    ------
    InputError
        On creation, for points that are not matching lists of 1 to MAX_MISSION_POINTS
        finite values with non-decreasing abscissae, or limits that are not > 0.
    """

    xs: tuple[float, ...]
    zs: tuple[float, ...]
    kind: int = MISSION_TIME
    altitude: float = 0.0
    lookahead_s: float = 0.0
    max_rate: float = math.inf
    max_accel: float = math.inf

    def __post_init__(self):
        xs = np.asarray(self.xs, dtype=float)
        zs = np.asarray(self.zs, dtype=float)
        if xs.ndim != 1 or xs.shape != zs.shape or len(xs) < 1:
            raise InputError("<mission>", "points", "matching lists of at least one point",
                             f"{len(xs)} abscissae and {len(zs)} depths")
        if len(xs) > MAX_MISSION_POINTS:
            raise InputError("<mission>", "points", f"at most {MAX_MISSION_POINTS} points",
                             f"{len(xs)}")
        if np.any(np.diff(xs) < 0) or not np.all(np.isfinite(xs)) or not np.all(np.isfinite(zs)):
            raise InputError("<mission>", "points", "finite points with non-decreasing abscissae",
                             repr(xs.tolist()))
        if not (self.max_rate > 0 and self.max_accel > 0):
            raise InputError("<mission>", "max_rate / max_accel", "values > 0",
                             f"{self.max_rate}, {self.max_accel}")

    # constructors ----------------------------------------------------------------------
    @classmethod
    def constant(cls, depth: float, **limits) -> "Mission":
        """Hold one depth from t = 0 (the reference generator starts from the vehicle's
        initial depth, so with limits the step to it is a ramp).

        Parameters
        ----------
        depth : float
            The depth to hold (m, positive down).
        **limits
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2): the reference generator's limits
            (:class:`Mission`; default inf, none).

        Returns
        -------
        Mission
            A mission over time with one point.
        """
        return cls((0.0,), (float(depth),), **limits)

    @classmethod
    def steps(cls, times: Sequence[float], depths: Sequence[float], **limits) -> "Mission":
        """Depth ``depths[j]`` from ``times[j]`` on (times ascending, first usually 0).

        Each change of depth is a jump of the raw profile (a step), which the reference
        generator's limits, if any, turn into a ramp. Before ``times[0]`` the depth is
        ``depths[0]``.

        Parameters
        ----------
        times : sequence of float
            When each depth is commanded (s), non-decreasing.
        depths : sequence of float
            The depths (m, positive down), one per time.
        **limits
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2): the reference generator's limits
            (:class:`Mission`; default inf, none).

        Returns
        -------
        Mission
            A mission over time.
        """
        xs, zs = [], []
        for j, (t, z) in enumerate(zip(times, depths)):
            if j:
                xs.append(float(t))
                zs.append(zs[-1])
            xs.append(float(t))
            zs.append(float(z))
        return cls(tuple(xs), tuple(zs), **limits)

    @classmethod
    def ramp(cls, z0: float, z1: float, t0: float, t1: float, **limits) -> "Mission":
        """Depth ``z0`` until ``t0``, then at a constant rate to ``z1`` at ``t1``, held after.

        Parameters
        ----------
        z0, z1 : float
            The depths before and after the ramp (m, positive down).
        t0, t1 : float
            When the ramp starts and ends (s), 0 <= t0 <= t1.
        **limits
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2): the reference generator's limits
            (:class:`Mission`; default inf, none).

        Returns
        -------
        Mission
            A mission over time.
        """
        return cls((0.0, float(t0), float(t1)), (float(z0), float(z0), float(z1)), **limits)

    @classmethod
    def yoyo(cls, top: float, bottom: float, vertical_speed: float, cycles: int,
             t_start: float = 0.0, **limits) -> "Mission":
        """Sawtooth between ``top`` and ``bottom`` at ``vertical_speed`` m/s, from top.

        Holds ``top`` until ``t_start``, then flies ``cycles`` times down to ``bottom`` and
        back up, each leg lasting |bottom - top| / vertical_speed, and holds ``top`` after.

        Parameters
        ----------
        top, bottom : float
            The depths it turns at (m, positive down), different.
        vertical_speed : float
            The depth rate of the legs (m/s), > 0.
        cycles : int
            Down-and-up cycles, 1 <= cycles < MAX_MISSION_POINTS / 2.
        t_start : float
            When the first dive starts (s).
        **limits
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2): the reference generator's limits
            (:class:`Mission`; default inf, none).

        Returns
        -------
        Mission
            A mission over time.

        Raises
        ------
        InputError
            For a speed <= 0, a number of cycles out of range, or ``top == bottom``.
        """
        if not (isinstance(cycles, int) and vertical_speed > 0
                and 1 <= cycles < MAX_MISSION_POINTS // 2 and bottom != top):
            raise InputError("<mission>", "yoyo", "vertical_speed > 0, 1 <= cycles < "
                             f"{MAX_MISSION_POINTS // 2}, top != bottom",
                             f"{vertical_speed}, {cycles}, {top}, {bottom}")
        leg = abs(bottom - top) / vertical_speed
        xs, zs = [0.0, t_start], [top, top]
        for c in range(cycles):
            xs += [t_start + (2 * c + 1) * leg, t_start + (2 * c + 2) * leg]
            zs += [bottom, top]
        return cls(tuple(xs), tuple(float(z) for z in zs), **limits)

    @classmethod
    def seabed(cls, x: Sequence[float], depth: Sequence[float], altitude: float,
               lookahead_s: float = 2.0, **limits) -> "Mission":
        """Follow the seabed at a height: z_ref = seabed(x_n + U lookahead_s) - altitude.

        Parameters
        ----------
        x : sequence of float
            Horizontal positions of the profile (m), non-decreasing.
        depth : sequence of float
            The seabed's depth at each position (m, positive down).
        altitude : float
            The height above the seabed to hold (m).
        lookahead_s : float
            Look-ahead time T_look (s): the seabed is read U T_look ahead of the vehicle.
        **limits
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2): the reference generator's limits
            (:class:`Mission`; default inf, none).

        Returns
        -------
        Mission
            A seabed-following mission (kind MISSION_SEABED).
        """
        return cls(tuple(map(float, x)), tuple(map(float, depth)), MISSION_SEABED,
                   float(altitude), float(lookahead_s), **limits)

    @classmethod
    def seabed_csv(cls, path: str | Path, altitude: float, **kw) -> "Mission":
        """Seabed profile from a CSV with columns x (m) and depth (m, positive down).

        Parameters
        ----------
        path : str or Path
            The CSV file: a header naming the columns ``x`` and ``depth`` (others are
            ignored), then at least two rows of finite numbers, x strictly increasing.
        altitude : float
            The height above the seabed to hold (m).
        **kw
            Passed to :meth:`seabed`: ``lookahead_s`` (s), ``max_rate`` (m/s) and
            ``max_accel`` (m/s^2).

        Returns
        -------
        Mission
            A seabed-following mission (:meth:`seabed`).

        Raises
        ------
        InputError
            Naming the file (and the line) when it is missing or unreadable, lacks the
            columns, has a row that is not two finite numbers, or has fewer than two rows or
            an x that does not increase.
        """
        path = Path(path)
        if not path.exists():
            raise InputError(str(path), "<file>", "an existing CSV of x, depth", "no such file")
        xs, zs = [], []
        with io.StringIO(read_text_file(path), newline="") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is None or not {"x", "depth"} <= set(reader.fieldnames):
                raise InputError(str(path), "header", "columns 'x' and 'depth'",
                                 _header_summary(reader.fieldnames))
            for line, row in enumerate(reader, start=2):
                try:
                    x, z = float(row["x"]), float(row["depth"])
                except (TypeError, ValueError):
                    x = z = math.nan                        # refused below
                if not (math.isfinite(x) and math.isfinite(z)):
                    raise InputError(str(path), f"line {line}", "two finite numbers x, depth",
                                     short_repr(dict(row))) from None
                xs.append(x)
                zs.append(z)
        if len(xs) < 2 or np.any(np.diff(xs) <= 0):
            raise InputError(str(path), "x", "at least two rows with strictly increasing x",
                             f"{len(xs)} rows" if len(xs) < 2 else "x not increasing")
        return cls.seabed(xs, zs, altitude, **kw)

    def steady_rates(self, U: float, z_start: float | None = None) -> tuple[float, float]:
        """(steepest dive, steepest climb) rate the reference commands in steady flight, m/s,
        both >= 0: the profile's slopes (over x_n at speed U for seabed following), no more
        than ``max_rate``; a jump (a raw step, or from the start depth ``z_start`` to the
        profile's first depth) is no steady flight unless ``max_rate`` turns it into a ramp
        at that rate.

        Parameters
        ----------
        U : float
            Surge speed (m/s): turns a seabed profile's slopes over x_n into rates over time
            (not used for a mission over time).
        z_start : float or None
            The vehicle's initial depth (m, positive down), the reference's start; None: the
            profile's first depth (no jump to it).

        Returns
        -------
        dive, climb : float
            The steepest steady dive rate and climb rate (m/s), each >= 0 (0: none).
        """
        xs, zs = np.asarray(self.xs, dtype=float), np.asarray(self.zs, dtype=float)
        if self.kind == MISSION_SEABED:
            zs = zs - self.altitude                 # the depth reference, not the seabed
        if z_start is not None:
            xs, zs = np.concatenate([[xs[0]], xs]), np.concatenate([[z_start], zs])
        dx, dz = np.diff(xs), np.diff(zs)
        slopes = dz[dx > 0] / dx[dx > 0] * (U if self.kind == MISSION_SEABED else 1.0)
        jumps = dz[(dx == 0) & (dz != 0)]
        rates = list(np.clip(slopes, -self.max_rate, self.max_rate))
        if math.isfinite(self.max_rate):
            rates += [math.copysign(self.max_rate, j) for j in jumps]
        dive = max([r for r in rates if r > 0], default=0.0)
        climb = abs(min([r for r in rates if r < 0], default=0.0))
        return float(dive), float(climb)

    def arrays(self) -> MissionArrays:
        """The mission as the compiled reference generator reads it (:func:`reference_update`).

        Returns
        -------
        MissionArrays
            kind, xs and zs (float arrays), altitude (m), lookahead (s), v_max (m/s) and
            a_max (m/s^2).
        """
        return MissionArrays(int(self.kind), np.asarray(self.xs, dtype=float),
                             np.asarray(self.zs, dtype=float), float(self.altitude),
                             float(self.lookahead_s), float(self.max_rate),
                             float(self.max_accel))


@njit(forceinline=True)
def profile(xs, zs, x):
    """Piecewise-linear interpolation, held beyond the ends; returns (value, slope).
    A repeated abscissa is a jump (the later value holds from there)."""
    n = xs.shape[0]
    if x < xs[0] or n == 1:
        return zs[0], 0.0
    if x >= xs[n - 1]:
        return zs[n - 1], 0.0
    j, hi = 0, n - 1                     # xs[j] <= x < xs[hi]: bisect to adjacent points
    while hi - j > 1:
        mid = (j + hi) // 2
        if xs[mid] <= x:
            j = mid
        else:
            hi = mid
    dx = xs[j + 1] - xs[j]
    slope = (zs[j + 1] - zs[j]) / dx
    return zs[j] + slope * (x - xs[j]), slope


@njit(forceinline=True)
def raw_reference(t, x_n, U, mission):
    """(z_raw, dz_raw/dt) of the mission at time t and position x_n."""
    if mission.kind == MISSION_TIME:
        return profile(mission.xs, mission.zs, t)
    z, slope = profile(mission.xs, mission.zs, x_n + U * mission.lookahead)
    return z - mission.altitude, slope * U


@njit(forceinline=True)
def reference_update(t, x_n, U, mission, offset, dt, rstate):
    """Advance the generator (rstate = [z_r, v_r]) by dt and return (z_r, v_r)."""
    raw, v_raw = raw_reference(t, x_n, U, mission)
    raw += offset
    if math.isinf(mission.v_max) and math.isinf(mission.a_max):
        rstate[0], rstate[1] = raw, v_raw
        return raw, v_raw
    e = raw - rstate[0]
    if math.isinf(mission.a_max):                       # rate limit only
        rstate[1] = min(max(e / dt, -mission.v_max), mission.v_max)
    else:
        brake = math.copysign(math.sqrt(2.0 * mission.a_max * abs(e)), e)
        v_target = min(max(v_raw + brake, -mission.v_max), mission.v_max)
        rstate[1] += min(max(v_target - rstate[1], -mission.a_max * dt), mission.a_max * dt)
    rstate[0] += rstate[1] * dt
    return rstate[0], rstate[1]
