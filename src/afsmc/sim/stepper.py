"""The plant side of the closed loop, one controller period at a time, for a controller that
lives outside the kernel: generated C (:mod:`afsmc.export`), a reinforcement-learning agent
(:mod:`afsmc.gym`), a user's own loop.

The same compiled pieces as the batch kernel (:func:`afsmc.sim.closed_loop.run_one`), in the
same order, per integration step k (t = k dt): the sensors sample and hold, the reference
generator advances, (every ``ratio`` steps the controller's command is taken), the fin follows
the command (saturation, rate, lag), RK4 advances the plant with the fin held. So a controller
flown through a :class:`PlantStepper` sees, sample for sample, the measurements it would see in
:func:`afsmc.sim.simulate` (tested: the same numbers, bit for bit).

Its state is one float vector with the named slots ``LS_*`` (:data:`LOOP_LAYOUT`); nothing is
allocated per step.
"""
from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..jit import njit
from ..models import LinearModel, NonlinearModel
from ..models.nonlinear import C_U
from .actuator import Fins, fin_update
from .closed_loop import (STATUS_NONFINITE, STATUS_OK, RunLimits, contact_status, divergence,
                          pitch_reference, seabed_under)
from .missions import Mission, reference_update
from .plant import N_STATE, R_COEF, plant_cache, reset_plant_cache, rk4_advance
from .sensors import measure

#: The slots of the loop's state vector, in order: (name, length).
LOOP_LAYOUT = (("x", N_STATE), ("meas", 4), ("ref_gen", 2), ("delta", 1), ("k", 1),
               ("z_ref", 1), ("theta_ref", 1), ("u_cmd", 1), ("status", 1), ("t_end", 1))


def _offsets(layout) -> dict[str, int]:
    out, at = {}, 0
    for name, size in layout:
        out[name] = at
        at += size
    out["size"] = at
    return out


_AT = _offsets(LOOP_LAYOUT)
LS_X, LS_MEAS, LS_REF_GEN, LS_DELTA, LS_K = (_AT["x"], _AT["meas"], _AT["ref_gen"],
                                             _AT["delta"], _AT["k"])
LS_Z_REF, LS_THETA_REF, LS_U_CMD, LS_STATUS, LS_T_END = (_AT["z_ref"], _AT["theta_ref"],
                                                         _AT["u_cmd"], _AT["status"],
                                                         _AT["t_end"])
LS_SIZE = _AT["size"]
#: RK4's scratch vectors (k1..k4, xs of :func:`afsmc.sim.plant.rk4_advance`): rows of the work
#: array.
N_WORK = 5


class LoopArrays(NamedTuple):
    """What the compiled step reads: one scenario of the batch kernel's inputs."""

    plant: tuple          # a PlantBatch of one scenario
    fin: tuple            # FinArrays
    sensors: tuple        # SensorArrays of one scenario
    seed: np.uint64
    mission: tuple        # MissionArrays
    z_offset: float
    dt: float
    ratio: int            # integration steps per controller period
    period: float         # the controller's period (what its law is called with)
    limits: RunLimits


@njit(forceinline=True)
def _sample(ls, a):
    """Step k = ls[LS_K]: the sensors sample, the reference generator advances (as the
    kernel does at the start of every step)."""
    k = int(ls[LS_K])
    t = k * a.dt
    x = ls[LS_X:LS_X + N_STATE]
    measure(x, k, a.seed, a.sensors, 0, ls[LS_MEAS:LS_MEAS + 4])
    U = a.plant.rows[0, R_COEF + C_U]
    z_ref, v_ref = reference_update(t, x[4], U, a.mission, a.z_offset, a.dt,
                                    ls[LS_REF_GEN:LS_REF_GEN + 2])
    ls[LS_Z_REF] = z_ref
    ls[LS_THETA_REF] = pitch_reference(v_ref, U)


@njit(nogil=True)
def loop_reset(ls, work, pcache, a, x0):
    """Start at x0 (N_STATE,), t = 0, the fin at 0: the first sample is taken."""
    ls[:] = 0.0
    work[:, :] = 0.0
    reset_plant_cache(pcache)
    for r in range(N_STATE):
        ls[LS_X + r] = x0[r]
    ls[LS_REF_GEN] = x0[3]
    _sample(ls, a)


@njit(nogil=True)
def loop_advance(ls, work, pcache, a, u_cmd):
    """One controller period (``a.ratio`` integration steps) with the command ``u_cmd`` held,
    then the next sample. Returns the status (``STATUS_*`` of :mod:`.closed_loop`); a
    diverged loop keeps its status and the time in ``ls[LS_T_END]`` and does not move. A
    contact with the surface or the seabed ends the loop at the sample it happens, as in the
    batch kernel; there the law's command at that sample runs first, so a non-finite command
    at a contact's sample is "non-finite" in the kernel and the contact here."""
    if ls[LS_STATUS] != STATUS_OK:
        return int(ls[LS_STATUS])
    ls[LS_U_CMD] = u_cmd
    x = ls[LS_X:LS_X + N_STATE]
    k = int(ls[LS_K])
    if not math.isfinite(u_cmd):
        ls[LS_STATUS] = STATUS_NONFINITE
        ls[LS_T_END] = k * a.dt
        return STATUS_NONFINITE
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    for j in range(a.ratio):
        if j > 0:
            _sample(ls, a)
        t = k * a.dt
        delta = fin_update(ls[LS_DELTA], u_cmd, a.dt, a.fin)
        ls[LS_DELTA] = delta
        rk4_advance(t, x, delta, a.dt, a.plant, 0, k1, k2, k3, k4, xs, pcache)
        k += 1
        ls[LS_K] = k
        status = divergence(x, a.limits)
        if status != STATUS_OK:
            ls[LS_STATUS] = status
            ls[LS_T_END] = t + a.dt
            return status
        if a.limits.contact_stop:             # at the sample k, as the kernel's record of it
            status = contact_status(x[3], seabed_under(x[4], a.limits, a.mission), a.limits)
            if status != STATUS_OK:
                ls[LS_STATUS] = status
                ls[LS_T_END] = k * a.dt
                return status
    _sample(ls, a)
    return STATUS_OK


def fresh_mask(period_steps, k: int, ratio: int) -> np.ndarray:
    """Which channels have a new sample at the controller sample of integration step ``k``:
    1.0 for channel c when it was sampled (every ``period_steps[c]`` steps, from step 0) at a
    step of (k - ratio, k], the steps since the previous controller sample; at k = 0 every
    channel (each is sampled at step 0). This is the estimator's ``fresh``
    (:mod:`afsmc.estimators.contract`) as the navigation layer sets it for sensors without
    navigation features (:func:`afsmc.sim.navigation.nav_measure`: a channel is marked when it
    samples and cleared after the estimator's step); with perfect sensors (every period 1)
    every channel is fresh at every sample.

    Parameters
    ----------
    period_steps : sequence of 4 int
        The channels' sample periods in integration steps (>= 1; ``SensorArrays.period_steps``
        of one scenario).
    k : int
        The integration step of the controller sample (a multiple of ``ratio``), >= 0.
    ratio : int
        Integration steps per controller period, >= 1.

    Returns
    -------
    ndarray (4,)
        1.0 for a fresh channel, else 0.0.
    """
    k, ratio = int(k), int(ratio)
    out = np.zeros(4)
    for c in range(4):
        p = int(period_steps[c])
        # a multiple of p in (k - ratio, k]: floor division counts them (k - ratio may be < 0)
        if k == 0 or k // p != (k - ratio) // p:
            out[c] = 1.0
    return out


def stepper_kwargs(scenario) -> dict:
    """The keyword arguments of :class:`PlantStepper` for ``scenario`` but the period and
    the seed: its plant, initial state, uncertainty, disturbance, fins, sensors, mission,
    integration step, and its limits (pitch, sea surface, seabed: ``options``)."""
    s = scenario.spec
    return dict(model=scenario.plant(), x0=scenario.initial_state(), z_ref=0.0,
                uncertainty=scenario.uncertainty(), disturbance=scenario.disturbance(),
                fins=scenario.fins(), sensors=scenario.sensors(), mission=scenario.mission(),
                dt=s.dt, options=scenario.sim_options())


class PlantStepper:
    """The package's plant, fins, sensors and mission, advanced one controller period at a
    time by a command from outside (module docstring).

    Parameters
    ----------
    model : LinearModel (eq. (5)) or NonlinearModel
    x0 : (4,) or (5,)  initial [w, q, theta, z(, x_n)]
    period : the controller's sample period (s), a whole number of integration steps ``dt``
    z_ref, uncertainty, disturbance, params, fins, sensors, mission, seed, dt : as for
    :func:`afsmc.sim.simulate` (one scenario; ``seed`` an integer)
    options : the :class:`afsmc.sim.SimOptions` whose limits end the loop (``bound``,
    ``max_pitch_deg``, the sea surface and seabed with ``on_contact`` "stop"; its duration,
    log and tracking tolerance are not read); default ``SimOptions()``
    bound, max_pitch_deg : set on top of ``options`` when given

    After :meth:`reset` (done on construction), :attr:`measured`, :attr:`z_ref` and
    :attr:`theta_ref` are what the controller sees at sample ``n`` = :attr:`samples`;
    :meth:`advance` (u) flies one period with the fin command u and returns the status.
    """

    def __init__(self, model, x0, period: float, z_ref: float = 0.0, uncertainty=None, *,
                 disturbance=None, params=None, fins: Fins | None = None, sensors=None,
                 mission: Mission | None = None, seed: int = 0, dt: float = 1e-3,
                 options=None, bound: float | None = None,
                 max_pitch_deg: float | None = None):
        from .options import SimOptions, check_positive
        from .simulate import (check_start_in_water, pack_plant, run_limits, scenario_inputs,
                               steps_per_period)
        if not isinstance(model, (LinearModel, NonlinearModel)):
            raise InputError("<argument>", "model", "a LinearModel or NonlinearModel",
                             type(model).__name__)
        if options is not None and not isinstance(options, SimOptions):
            raise InputError("<argument>", "options", "an afsmc.sim.SimOptions",
                             type(options).__name__)
        given = {k: v for k, v in (("bound", bound), ("max_pitch_deg", max_pitch_deg))
                 if v is not None}
        opts = (options or SimOptions()).replace(**given).for_plant(model)
        check_positive({"dt": dt, "period": period})
        ratio = steps_per_period(period, dt)
        if not (isinstance(seed, numbers.Integral) and not isinstance(seed, bool)
                and 0 <= seed < 2**64):
            raise InputError("<argument>", "seed", "an integer in [0, 2**64)", repr(seed))
        x0b, zr, dists, prm, uncs, sens = scenario_inputs(
            model, x0, z_ref, uncertainty, disturbance, params, sensors)
        if x0b.shape[0] != 1:
            raise InputError("<argument>", "x0", "one initial state (4,) or (5,)",
                             f"shape {np.shape(x0)}")
        if sens[0].navigation:
            raise InputError("<argument>", "sensors", "sensors without navigation features "
                             "(a PlantStepper samples as afsmc.sim.sensors does: noise, bias, "
                             "rate; fly quanta, bias walks, spikes and the DVL's lock in "
                             "afsmc.sim.simulate)", "a navigation feature "
                             "(Sensors.navigation)")
        plant, sens_arrays, seeds, _ = pack_plant(model, prm, uncs, dists, sens, [seed], None,
                                                  dt, x0b)
        self.model = model
        self.dt = float(dt)
        self.period = float(period)
        self._x0 = x0b[0]
        mission = mission or Mission.constant(0.0)
        self._options = opts
        self._mission = mission
        check_start_in_water(x0b, opts, mission)
        self._arrays = LoopArrays(plant, (fins or Fins()).arrays, sens_arrays, seeds[0],
                                  mission.arrays(), float(zr[0]), float(dt), int(ratio),
                                  float(period),
                                  run_limits(opts)._replace(track_error=math.inf,
                                                            track_time=math.inf))
        self._ls = np.zeros(LS_SIZE)
        self._work = np.zeros((N_WORK, N_STATE))
        self._cache = plant_cache(plant)
        self.reset()

    @classmethod
    def from_scenario(cls, scenario, seed: int | None = None,
                      period: float | None = None) -> "PlantStepper":
        """The plant side of a :class:`afsmc.scenario.Scenario` (its plant, fins, sensors,
        disturbance, mission, initial state, seed, limits; :func:`stepper_kwargs`) for a
        controller of ``period`` (default: its ``[controller]``'s). The scenario's tracking
        tolerance is not judged here: only divergence and, with ``on_contact`` "stop", the
        surface and the seabed end the loop (with "fly_on" a contact is not reported: the
        stepper keeps no metrics)."""
        faults = getattr(scenario, "faults", lambda: ())()
        if faults:
            raise InputError(scenario.source, "faults", "no [faults.NAME] tables (a "
                             "PlantStepper flies no faults: afsmc.sim.simulate does)",
                             ", ".join(f.kind for f in faults))
        period = scenario.controller().dt if period is None else period
        return cls(period=period, seed=scenario.spec.seed if seed is None else seed,
                   **stepper_kwargs(scenario))

    def loop_parts(self) -> tuple:
        """(loop vector, RK4 work rows, plant cache, :class:`LoopArrays`, initial state): the
        arguments of the compiled :func:`loop_reset` / :func:`loop_advance`, for a compiled
        step of one's own (:mod:`afsmc.gym` runs a law and the loop in one call). The arrays
        are the stepper's own: what the compiled code writes, the stepper sees."""
        return self._ls, self._work, self._cache, self._arrays, np.ascontiguousarray(self._x0)

    def reset(self, x0=None) -> None:
        """Back to t = 0 at the initial state (or ``x0``), the fin at 0, the first sample
        taken: the same noise and waves as the first time (they come from the seed)."""
        x = self._x0 if x0 is None else np.asarray(x0, dtype=float)
        if x.shape == (4,):
            x = np.append(x, 0.0)
        if x.shape != (N_STATE,) or not np.all(np.isfinite(x)):
            raise InputError("<argument>", "x0", "finite [w, q, theta, z(, x_n)]",
                             repr(np.asarray(x0).tolist()))
        from .simulate import check_start_in_water
        check_start_in_water(x[None, :], self._options, self._mission)
        loop_reset(self._ls, self._work, self._cache, self._arrays, np.ascontiguousarray(x))

    def advance(self, u_cmd: float) -> int:
        """Fly one controller period with the fin command ``u_cmd`` (rad) held; returns the
        status (0: flying; else a ``closed_loop.STATUS_*`` and the loop stays where it
        ended, :attr:`t_end` the time)."""
        return loop_advance(self._ls, self._work, self._cache, self._arrays, float(u_cmd))

    @property
    def measured(self) -> np.ndarray:
        """The held measurements [w, q, theta, z] the controller sees now (a read-only view)."""
        v = self._ls[LS_MEAS:LS_MEAS + 4]
        v.flags.writeable = False
        return v

    @property
    def fresh(self) -> np.ndarray:
        """The channels of :attr:`measured` sampled since the previous controller sample
        (1.0, else 0.0; every one at the first sample): the estimator's ``fresh`` mask
        (:func:`fresh_mask` of the sensors' sample periods)."""
        return fresh_mask(self._arrays.sensors.period_steps[0], int(self._ls[LS_K]),
                          self._arrays.ratio)

    @property
    def fin_limit(self) -> float:
        """The fins' angle limit (rad; inf: none), to which the navigation layer clips the
        command it gives the estimator as the last period's fin."""
        return float(self._arrays.fin.max_angle)

    @property
    def state(self) -> np.ndarray:
        """The true plant state [w, q, theta, z, x_n] (a copy)."""
        return self._ls[LS_X:LS_X + N_STATE].copy()

    @property
    def z_ref(self) -> float:
        return float(self._ls[LS_Z_REF])

    @property
    def theta_ref(self) -> float:
        return float(self._ls[LS_THETA_REF])

    @property
    def fin(self) -> float:
        """The fin angle (rad) after the last period."""
        return float(self._ls[LS_DELTA])

    @property
    def t(self) -> float:
        """Time of the current sample (s)."""
        return float(self._ls[LS_K]) * self.dt

    @property
    def samples(self) -> int:
        """Controller periods flown since the reset."""
        return int(self._ls[LS_K]) // self._arrays.ratio

    @property
    def status(self) -> int:
        return int(self._ls[LS_STATUS])

    @property
    def t_end(self) -> float:
        """When the loop diverged (s), or nan while it flies."""
        return float(self._ls[LS_T_END]) if self.status != STATUS_OK else math.nan
