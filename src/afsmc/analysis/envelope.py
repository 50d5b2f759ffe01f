"""The flight envelope of a parameter set: trim fin angle and pitch against speed and against
climb rate (:func:`afsmc.design.trim`), the feasible region and the slowest speed at which
depth can be held inside the fin and pitch limits."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import NoTrimError, Trim, trim
from ..errors import InputError
from ..outputs import format_number, write_json
from ..params import VehicleParams

#: Speeds of the level-flight sweep when none are given (m/s).
DEFAULT_SPEEDS = (0.3, 3.0)
#: Points of each sweep.
SWEEP_POINTS = 55
#: Bisection of the slowest feasible speed stops at this width (m/s).
SPEED_RESOLUTION = 1e-4


@dataclass(frozen=True)
class Envelope:
    """Trims of one parameter set: ``level`` over speed, ``climbs`` over climb rate at
    ``speed`` (None where no trim exists), the limits (rad), the speed intervals in which
    level flight is feasible and ``min_speed``: the slowest speed from which every faster
    speed of the range is feasible (None: the fastest is not).

    Attributes
    ----------
    params : VehicleParams
        The parameter set.
    speeds : ndarray
        The speeds of the level-flight sweep, m/s.
    level : list of Trim or None
        The level-flight trim at each of ``speeds`` (None: no trim).
    speed : float
        The speed of the climb-rate sweep, m/s.
    climb_rates : ndarray
        The climb rates of that sweep, m/s, up positive.
    climbs : list of Trim or None
        The trim at each climb rate (None: no trim).
    fin_limit, pitch_limit : float
        The limits feasibility is checked against, rad.
    feasible_speeds : list of tuple of float
        The (lo, hi) intervals of feasible level flight, m/s (:func:`feasible_speeds`).
    min_speed : float or None
        The slowest speed to hold depth, m/s (None: not even the fastest).
    loads : tuple of float
        The constant heave force (N) and pitch moment (N m) of the trims.
    current : float
        The vertical current of the trims, m/s, down positive.
    """

    params: VehicleParams
    speeds: np.ndarray
    level: list[Trim | None]
    speed: float
    climb_rates: np.ndarray
    climbs: list[Trim | None]
    fin_limit: float
    pitch_limit: float
    feasible_speeds: list[tuple[float, float]]
    min_speed: float | None
    loads: tuple[float, float]
    current: float


def _trim_or_none(params, U, **kw) -> Trim | None:
    try:
        return trim(params, U, **kw)
    except NoTrimError:
        return None


def _feasible(t: Trim | None) -> bool:
    return t is not None and t.feasible


def _boundary(params, a: float, b: float, **kw) -> float:
    """Bisect [a, b] (feasibility differs at the two ends) to SPEED_RESOLUTION; returns the
    end of the final bracket on the feasible side."""
    fa = _feasible(_trim_or_none(params, a, **kw))
    while b - a > SPEED_RESOLUTION:
        mid = 0.5 * (a + b)
        if _feasible(_trim_or_none(params, mid, **kw)) == fa:
            a = mid
        else:
            b = mid
    return a if fa else b


def feasible_speeds(params: VehicleParams, lo: float, hi: float,
                    **kw) -> list[tuple[float, float]]:
    """The speed intervals in [lo, hi] in which level flight is feasible (a 0.05 m/s scan,
    each boundary bisected to SPEED_RESOLUTION). There can be more than one: at low speed a
    bottom-heavy vehicle can hold depth nose-down, on its z_G righting moment.

    Parameters
    ----------
    params : VehicleParams
        The parameter set.
    lo, hi : float
        The speed range, m/s.
    **kw
        ``loads``, ``current``, ``fin_limit``, ``pitch_limit`` of :func:`afsmc.design.trim`.

    Returns
    -------
    list of tuple of float
        The (start, end) intervals of feasible level flight, m/s, in increasing order.
    """
    scan = np.unique(np.append(np.arange(lo, hi, 0.05), hi))
    ok = [_feasible(_trim_or_none(params, float(U), **kw)) for U in scan]
    out, start = [], (float(scan[0]) if ok[0] else None)
    for k in range(1, len(scan)):
        if ok[k] != ok[k - 1]:
            edge = _boundary(params, float(scan[k - 1]), float(scan[k]), **kw)
            if ok[k]:
                start = edge
            else:
                out.append((start, edge))
                start = None
    if start is not None:
        out.append((start, float(scan[-1])))
    return out


def flight_envelope(params: VehicleParams, fin_limit: float, pitch_limit: float = math.inf,
                    speeds=DEFAULT_SPEEDS, speed: float = 1.5, climb_max: float | None = None,
                    loads=(0.0, 0.0), current: float = 0.0,
                    points: int = SWEEP_POINTS) -> Envelope:
    """Level trims over ``speeds`` (lo, hi) and trims over climb rates in
    [-climb_max, climb_max] (default: half the speed) at ``speed``.

    Parameters
    ----------
    params : VehicleParams
        The parameter set.
    fin_limit : float
        Fin angle limit of feasibility, rad.
    pitch_limit : float
        Pitch limit of feasibility, rad (inf: none).
    speeds : tuple of float
        (lo, hi) of the level-flight sweep, m/s, 0 < lo < hi.
    speed : float
        Speed of the climb-rate sweep, m/s.
    climb_max : float, optional
        Largest climb rate of that sweep, m/s (> 0); default half of ``speed``.
    loads : tuple of float
        Constant heave force (N) and pitch moment (N m).
    current : float
        Vertical current, m/s, down positive.
    points : int
        Points of each sweep.

    Returns
    -------
    Envelope
        The two sweeps, the feasible speed intervals and the slowest speed to hold depth.

    Raises
    ------
    InputError
        For a bad speed range or climb rate, or what :func:`afsmc.design.trim` refuses.
    """
    lo, hi = (float(v) for v in speeds)
    if not (0 < lo < hi and math.isfinite(hi)):
        raise InputError("<argument>", "speeds", "0 < lo < hi (m/s)", repr(speeds))
    kw = dict(loads=loads, current=current, fin_limit=fin_limit, pitch_limit=pitch_limit)
    _trim_or_none(params, speed, **kw)    # a bad speed, limit or load: its InputError here
    grid = np.linspace(lo, hi, points)
    level = [_trim_or_none(params, float(U), **kw) for U in grid]
    c_max = 0.5 * speed if climb_max is None else float(climb_max)
    if not (c_max > 0 and math.isfinite(c_max)):
        raise InputError("<argument>", "climb_max", "a climb rate > 0 m/s", repr(climb_max))
    rates = np.linspace(-c_max, c_max, points)
    climbs = [_trim_or_none(params, speed, climb_rate=float(r), **kw) for r in rates]
    intervals = feasible_speeds(params, lo, hi, **kw)
    min_speed = intervals[-1][0] if intervals and intervals[-1][1] >= hi else None
    return Envelope(params, grid, level, float(speed), rates, climbs, float(fin_limit),
                    float(pitch_limit), intervals, min_speed,
                    (float(loads[0]), float(loads[1])), float(current))


ENVELOPE_COLUMNS = ("sweep", "U", "climb_rate", "w", "theta_deg", "fin_deg", "fin_margin_deg",
                    "residual", "feasible")


def _row(sweep: str, U: float, rate: float, t: Trim | None) -> list[str]:
    if t is None:                                 # no trim: empty cells (docs/metrics.md)
        return [sweep, format_number(U), format_number(rate), "", "", "", "", "", "no trim"]
    return [sweep, format_number(U), format_number(rate), format_number(t.w),
            format_number(math.degrees(t.theta)), format_number(math.degrees(t.fin)),
            "" if math.isinf(t.fin_margin) else format_number(math.degrees(t.fin_margin)),
            format_number(t.residual), "yes" if t.feasible else "no"]


def write_envelope(env: Envelope, out: Path) -> list[Path]:
    """envelope.csv (both sweeps), envelope.json (limits, slowest speed) and envelope.png.

    Parameters
    ----------
    env : Envelope
        The envelope (:func:`flight_envelope`).
    out : Path
        The output folder (created if missing).

    Returns
    -------
    list of Path
        envelope.csv, envelope.json and envelope.png.
    """
    from .plots import plot_envelope
    out.mkdir(parents=True, exist_ok=True)
    path = out / "envelope.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(ENVELOPE_COLUMNS)
        for U, t in zip(env.speeds, env.level):
            w.writerow(_row("speed", float(U), 0.0, t))
        for r, t in zip(env.climb_rates, env.climbs):
            w.writerow(_row("climb_rate", env.speed, float(r), t))
    record = {"parameters": env.params.name, "source": env.params.source,
              "fin_limit_deg": math.degrees(env.fin_limit),
              "pitch_limit_deg": math.degrees(env.pitch_limit),
              "loads": {"heave_force_N": env.loads[0], "pitch_moment_Nm": env.loads[1]},
              "vertical_current": env.current,
              "min_speed_level_flight": env.min_speed,
              "feasible_speed_intervals": [list(i) for i in env.feasible_speeds],
              "climb_sweep_speed": env.speed,
              "definitions": "afsmc.design.trim: q = 0, w' = q' = 0, z' = -climb_rate; "
                             "feasible: |fin| <= fin limit and |pitch| <= pitch limit"}
    js = write_json(out / "envelope.json", record)
    fig = plot_envelope(env, out / "envelope.png")
    return [path, js, fig]


def summary(env: Envelope) -> list[str]:
    """The lines ``afsmc envelope`` prints.

    Parameters
    ----------
    env : Envelope
        The envelope (:func:`flight_envelope`).

    Returns
    -------
    list of str
        The parameter set and limits, the slowest speed, the feasible speeds and the feasible
        climb rates.
    """
    lim = f"|fin| <= {math.degrees(env.fin_limit):g} deg" + (
        "" if math.isinf(env.pitch_limit) else
        f", |pitch| <= {math.degrees(env.pitch_limit):g} deg")
    lo, hi = float(env.speeds[0]), float(env.speeds[-1])
    lines = [f"{env.params.name}: trim for level flight and steady climbs ({lim})"]
    if env.min_speed is None:
        lines.append(f"  depth cannot be held at {hi:g} m/s (the top of the range)")
    else:
        lines.append(f"  every speed from {env.min_speed:.3f} m/s to {hi:g} m/s holds depth "
                     "(the lowest speed of the top feasible band)")
    if env.feasible_speeds:
        lines.append("  feasible level-flight speeds: " + ", ".join(
            f"{a:.3f}-{b:.3f} m/s" for a, b in env.feasible_speeds))
    else:
        lines.append(f"  no speed in [{lo:g}, {hi:g}] m/s can hold depth")
    ok = [r for r, t in zip(env.climb_rates, env.climbs) if _feasible(t)]
    if ok:
        lines.append(f"  at {env.speed:g} m/s: feasible climb rates {min(ok):+.2f} to "
                     f"{max(ok):+.2f} m/s (of the +-{env.climb_rates[-1]:.2f} m/s swept)")
    else:
        lines.append(f"  at {env.speed:g} m/s: no feasible steady climb or dive in the sweep")
    return lines


#: Climb rates (m/s) of the surge plant's fixed-command lines (``afsmc envelope --plant surge``).
SURGE_CLIMB_RATES = (-0.5, -0.25, 0.25, 0.5)


def surge_summary(params: VehicleParams, U: float, fin_limit: float,
                  pitch_limit: float = math.inf, loads=(0.0, 0.0), current: float = 0.0,
                  climb_rates=SURGE_CLIMB_RATES) -> list[str]:
    """The lines ``afsmc envelope --plant surge`` adds: the propeller command that holds ``U``
    in level flight (:func:`afsmc.design.surge_trim`), and at that fixed command the steady
    speed and fin of each climb rate (:func:`afsmc.design.steady_speed`) against the fin a
    constant speed U would need.

    Parameters
    ----------
    params : VehicleParams
        A set with surge data.
    U : float
        The speed of the level trim (m/s).
    fin_limit, pitch_limit : float
        Limits (rad).
    loads : (float, float)
        Constant heave force (N) and pitch moment (N m).
    current : float
        Vertical current (m/s, down positive).
    climb_rates : sequence of float
        Steady vertical speeds (m/s, up positive).

    Returns
    -------
    list of str

    Raises
    ------
    InputError
        For a set without surge data (naming ``surge.X_uu``), or no level trim at U.
    """
    from ..design import steady_speed, surge_trim
    kw = dict(loads=loads, current=current)
    lv = surge_trim(params, U, **kw)
    prop = params.T_nn > 0
    cmd = dict(rpm=lv.rpm) if prop else dict(thrust=lv.thrust)
    what = f"{lv.rpm:.2f} rpm" if prop else f"a thrust command of {lv.thrust:.4g} N"
    lines = [f"  surge plant: level flight at {U:g} m/s needs {what} (fin "
             f"{math.degrees(lv.fin):.2f} deg); at that fixed command:"]
    for rate in climb_rates:
        verb = "climbing" if rate > 0 else "diving"
        try:
            s = steady_speed(params, climb_rate=rate, guess=U, fin_limit=fin_limit,
                             pitch_limit=pitch_limit, **cmd, **kw)
        except NoTrimError:
            lines.append(f"    {verb} at {abs(rate):.2f} m/s: no steady flight")
            continue
        try:
            same = f"{math.degrees(trim(params, U, climb_rate=rate, **kw).fin):.2f} deg"
        except NoTrimError:
            same = "no trim"
        ok = "" if s.trim.feasible else " (beyond the limits)"
        lines.append(f"    {verb} at {abs(rate):.2f} m/s: {s.U:.4f} m/s "
                     f"({100 * (s.U / U - 1):+.2f} %), fin {math.degrees(s.fin):.2f} deg"
                     f"{ok}; at constant speed {same}")
    return lines
