"""The metrics of a controller comparison, each defined once (docs/metrics.md).

Computed from a logged run (:class:`afsmc.sim.SimResult` with its log) and the kernel's online
metrics; a metric that does not apply to a run is ``None`` with the reason in ``notes``
(settling on a yo-yo, time at the fin limit with unlimited fins, E_s without a sliding
variable), never inf. A diverged run has only its status and time of divergence: numbers
over a run cut short are not comparable with the others.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..sim import RunStatus, SimResult
from ..sim.online_metrics import SETTLING_BAND, boundary_metrics, pitch_rms, settling_band

#: Fin-angle power above this frequency counts as chattering (Hz).
CHATTER_HZ = 1.0

#: Every metric of a comparison row, in table order, with its unit.
METRICS = (
    ("IAE", "m s"), ("ISE", "m^2 s"), ("rms_depth_error", "m"), ("steady_state_error", "m"),
    ("settling_time", "s"), ("overshoot_pct", "%"), ("rms_fin", "rad"), ("peak_fin", "rad"),
    ("rms_fin_rate", "rad/s"), ("fin_total_variation", "rad"), ("fin_limit_pct", "%"),
    ("chattering_index", "-"), ("E_z", "m^2"), ("E_u", "rad^2"), ("E_s", "(s)^2"),
    ("min_depth", "m"), ("max_depth", "m"), ("surface_time", "s"),
    ("surface_clearance", "m"), ("min_clearance", "m"),
    ("peak_depth_error", "m"), ("pitch_rms", "rad"),
)
METRIC_NAMES = tuple(name for name, _ in METRICS)


@dataclass(frozen=True)
class Step:
    """One depth step of a mission: from ``t0`` (s) to ``t1``, ``z_from`` -> ``z_to`` (m).

    Parameters
    ----------
    t0 : float
        Time the step is commanded (s).
    t1 : float
        Time the step ends (s): the next step's ``t0``, or the end of the run.
    z_from : float
        Depth commanded before the step (m, positive down): the mission's previous depth, or
        the initial depth for the first step.
    z_to : float
        Depth the step commands (m, positive down).
    """

    t0: float
    t1: float
    z_from: float
    z_to: float


def mission_steps(mission_spec, z0: float, duration: float) -> list[Step] | None:
    """The steps of a ``constant`` or ``steps`` mission (the first from the initial depth
    ``z0``); None for missions without steps (ramp, yo-yo, seabed).

    Parameters
    ----------
    mission_spec : MissionSpec
        A scenario file's ``[mission]`` (``Scenario.spec.mission``, of
        :mod:`afsmc.scenario.schema`): its ``type``, and the ``depth`` of a constant mission
        or the ``times`` (s) and ``depths`` (m) of a steps mission.
    z0 : float
        The vehicle's initial depth (m, positive down): where the first step starts from.
    duration : float
        The run's duration (s): the end of the last step.

    Returns
    -------
    list of Step or None
        A constant mission: one step over the whole run, ``z0`` -> its depth. A steps
        mission: one step from each time to the next (the last to ``duration``), steps that
        do not last (a time repeated, or at or after ``duration``) left out. None for the
        other missions.
    """
    kind = mission_spec.type
    if kind == "constant":
        return [Step(0.0, duration, z0, mission_spec.depth)]
    if kind != "steps":
        return None
    out, z_prev = [], z0
    times = list(mission_spec.times)
    for j, (t, z) in enumerate(zip(times, mission_spec.depths)):
        t_next = times[j + 1] if j + 1 < len(times) else duration
        if t_next > t:
            out.append(Step(float(t), float(t_next), z_prev, float(z)))
        z_prev = float(z)
    return out


def step_response(t: np.ndarray, z: np.ndarray, step: Step) -> tuple[float | None, float | None]:
    """(settling time, overshoot %) of one step: the settling time is the last time, after
    ``step.t0``, that |z - z_to| exceeds the settling band (SETTLING_BAND, 2 %, of
    |z_to - z_from|: :func:`afsmc.sim.online_metrics.settling_band`, the online metrics'
    band) within the step (plus one sample), None if z is still outside the band at the
    step's end; the overshoot is the largest excursion past z_to in the step's direction, in
    % of the step (>= 0).

    Parameters
    ----------
    t : ndarray (samples,)
        The log's times (s), increasing.
    z : ndarray (samples,)
        The logged depth (m, positive down) at ``t``.
    step : Step
        The step; the samples with ``step.t0 <= t <= step.t1`` are judged. Its size
        ``z_to - z_from`` must not be 0 (:func:`run_metrics` does not call it for such a
        step).

    Returns
    -------
    settling_time : float or None
        Seconds from ``step.t0`` to the sample after the last one outside the band; 0 if no
        sample of the step is outside it; None if the last sample is, or if fewer than 2
        samples fall within the step.
    overshoot_pct : float or None
        The largest excursion past ``z_to`` in the step's direction, in % of |z_to - z_from|
        (0 when z never passes ``z_to``); None if fewer than 2 samples fall within the step.
    """
    size = step.z_to - step.z_from
    sel = (t >= step.t0) & (t <= step.t1)
    ts, zs = t[sel], z[sel]
    if len(ts) < 2:
        return None, None
    err = zs - step.z_to
    outside = np.abs(err) > settling_band(size)
    if outside[-1]:
        settling = None
    elif not outside.any():
        settling = 0.0
    else:
        last = int(np.flatnonzero(outside)[-1])
        settling = float(ts[last + 1] - step.t0)
    overshoot = max(0.0, float(np.max(err * math.copysign(1.0, size))) / abs(size) * 100.0)
    return settling, overshoot


def chattering_index(u: np.ndarray, dt: float, cutoff_hz: float = CHATTER_HZ) -> float | None:
    """Fraction of the fin angle's power (mean removed) above ``cutoff_hz``: sum of |U_k|^2
    over f_k > cutoff over the sum over f_k > 0 (one-sided periodogram of the logged
    samples). None when the log's Nyquist frequency is not above the cut-off; 0 for a fin
    that is constant to within 1e-12 of its magnitude (rounding has no spectrum to judge).

    Parameters
    ----------
    u : ndarray (samples,)
        The logged fin angle (rad), evenly sampled.
    dt : float
        The log's sample interval (s): the integration step times ``log_every``.
    cutoff_hz : float
        Power above this frequency (Hz) counts as chattering (default CHATTER_HZ, 1 Hz).

    Returns
    -------
    float or None
        The fraction, in [0, 1]; None for fewer than 4 samples or a Nyquist frequency
        0.5 / dt not above ``cutoff_hz``.
    """
    if len(u) < 4 or 0.5 / dt <= cutoff_hz:
        return None
    power = np.abs(np.fft.rfft(u - u.mean()))**2
    f = np.fft.rfftfreq(len(u), dt)
    total = float(power[1:].sum())
    if total <= len(u)**2 * (1e-12 * float(np.abs(u).max()))**2:
        return 0.0                      # constant to rounding: no motion to speak of
    return float(power[f > cutoff_hz].sum()) / total


def worst_step(value):
    """One number for a metric: the value itself, or for a per-step metric the worst (largest)
    step; None when not applicable or when a step did not settle.

    Parameters
    ----------
    value : float, None or list of (float or None)
        A value of the ``metrics`` of :func:`run_metrics`: a number, None, or (settling time
        and overshoot) one entry per step.

    Returns
    -------
    float or None
        ``value`` itself when it is not a list; for a list, its largest entry, or None when
        the list is empty or any entry is None.
    """
    if isinstance(value, list):
        return None if not value or any(v is None for v in value) else max(value)
    return value


def run_metrics(result: SimResult, i: int = 0, *, fin_max: float = math.inf,
                steps: Sequence[Step] | None = None) -> tuple[dict, dict]:
    """(metrics, notes) of scenario ``i`` of a logged ``result``.

    Parameters
    ----------
    result : SimResult
        A batch run with its log (``log=True``; :meth:`afsmc.sim.SimResult.series` refuses
        one without).
    i : int
        The scenario of the batch.
    fin_max : float
        The fin limit (rad; inf: none): the share of samples at it is ``fin_limit_pct``.
    steps : sequence of Step or None
        The mission's steps (:func:`mission_steps`; None: not a step mission, no settling
        time or overshoot).

    Returns
    -------
    metrics : dict
        Maps each of METRIC_NAMES, in order, to a number, None, or (settling time and
        overshoot) a list with one entry per step. Every value is None for a run cut short
        (diverged or interrupted): numbers over part of a run are not compared.
    notes : dict of str
        Says why a value is None (by metric name; "all" for a run cut short), and gives the
        run's status (key "status") for a run that lost tracking but flew to the end.
    """
    notes: dict[str, str] = {}
    if not result.flew_to_end[i]:                                           # cut short
        return {k: None for k in METRIC_NAMES}, {"all": f"not compared: {result.message(i)}"}
    if result.status[i] is not RunStatus.OK:                # flew to the end: all metrics
        notes["status"] = result.message(i)
    ser = result.series(i)
    m = result.scenario_metrics(i)
    t, z, u = ser["t"], ser["z"], ser["u_fin"]
    dt_log = float(t[1] - t[0]) if len(t) > 1 else math.nan
    out: dict = {"IAE": m["IAE"], "ISE": m["ISE"], "rms_depth_error": math.sqrt(m["E_z"]),
                 "steady_state_error": m["steady_state_error"]}
    if steps is None:
        out["settling_time"] = out["overshoot_pct"] = None
        notes["settling_time"] = notes["overshoot_pct"] = "not applicable: the mission has " \
            "no depth steps (ramp, yo-yo or seabed)"
    else:
        resp = [step_response(t, z, s) if s.z_to != s.z_from else (None, None) for s in steps]
        out["settling_time"] = [r[0] for r in resp]
        out["overshoot_pct"] = [r[1] for r in resp]
        if any(s.z_to == s.z_from for s in steps):
            notes["settling_time"] = "null for a step of zero size"
        if any(r[0] is None for r, s in zip(resp, steps) if s.z_to != s.z_from):
            notes["settling_time"] = ("null: not settled within the step "
                                      f"({100 * SETTLING_BAND:g} % band)")
    out["rms_fin"] = float(np.sqrt(np.mean(u**2)))
    out["peak_fin"] = m["max_abs_u"]                    # online, every integration step
    out["rms_fin_rate"] = float(np.sqrt(np.mean((np.diff(u) / dt_log)**2))) if len(u) > 1 \
        else None
    out["fin_total_variation"] = m["total_variation_u"]  # online, every integration step
    if math.isinf(fin_max):
        out["fin_limit_pct"] = None
        notes["fin_limit_pct"] = "not applicable: the fins have no angle limit"
    else:
        out["fin_limit_pct"] = float(np.mean(np.abs(u) >= fin_max * (1 - 1e-9)) * 100.0)
    out["chattering_index"] = chattering_index(u, dt_log)
    if out["chattering_index"] is None:
        notes["chattering_index"] = f"not applicable: the log's Nyquist frequency is not above " \
            f"{CHATTER_HZ:g} Hz (lower log_every)"
    out["E_z"], out["E_u"] = m["E_z"], m["E_u"]
    if result.sliding_variable:
        out["E_s"] = m["E_s"]
    else:
        out["E_s"] = None
        notes["E_s"] = "not applicable: the controller has no sliding variable"
    out.update(boundary_metrics(m, notes, result.surface_z))
    out["peak_depth_error"] = m["peak_depth_error"]
    out["pitch_rms"] = pitch_rms(m, float(t[-1])) if len(t) > 1 and t[-1] > 0 else None
    return {k: out[k] for k in METRIC_NAMES}, notes

