"""The ``[estimator]`` and ``[faults.NAME]`` tables of a scenario file: which estimator the
law flies on (:mod:`afsmc.estimators`), its settings, and the sensor and fin faults of the run
(:class:`afsmc.sim.Fault`).

``estimator.type`` is ``"none"`` (the default: the law reads the held samples, as without
these tables), ``"truth"`` (the law reads the true state: the scenario's sensors and sensor
faults are left out, its fin faults kept; the paper's assumption, the reference arm of a
comparison on estimates) or a name of :data:`ESTIMATORS`, the registry: one line per estimator, giving
the class of :mod:`afsmc.estimators` (an entry whose class is not in this afsmc is left out),
the keys of ``[estimator]`` it takes and the model it is built on. A key of another type is
refused. Every estimator runs at the controller's period and is built on the design's vehicle
at the scenario's design speed (:meth:`afsmc.scenario.Scenario.estimator`); the Kalman filter
on eq. (4) about the origin, whatever the laws' design point: it reads absolute samples and
the absolute fin, and its load offsets take the trim's.

**The filter's own noise model** (:func:`filter_noise`, the one place of this rule): a filter
with a noise model (kalman, ekf) takes the process noise densities of ``[estimator]``
(default :class:`afsmc.design.KalmanNoise`'s) and, for each channel's measurement standard
deviation (``w_std``, ``q_std``, ``theta_std``, ``z_std``), the value ``[estimator]`` gives,
else the scenario's own sensor's ``noise_std`` when it is > 0, else KalmanNoise's default
(R must be > 0: a perfect sensor has no noise for the filter to be told).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Annotated, Callable, Literal

from pydantic import Field, StrictBool, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from .. import estimators
from ..design.kalman import KalmanNoise
from ..models import linear_model
from ..sim.navigation import FAULT_KINDS, MAX_DELAY_STEPS, MAX_FAULTS, Fault
from ..sim.sensors import CHANNELS
from .ranges import MAX_LOAD, MAX_TIME, Strict, Time, bounded

#: The ``[estimator]`` keys of a filter's noise model (:class:`afsmc.design.KalmanNoise`).
NOISE_KEYS = KalmanNoise.PROCESS_KEYS + KalmanNoise.MEASUREMENT_KEYS
#: The keys of the filters with a noise model (kalman, ekf), besides ``type``.
MODEL_FILTER_KEYS = ("offset_free", *NOISE_KEYS, "gate", "initial_std")


@dataclass(frozen=True)
class EstimatorContext:
    """What an estimator entry needs of its scenario to build the estimator.

    Parameters
    ----------
    design_model : callable
        ``design_model()`` -> the :class:`afsmc.models.LinearModel` the laws are designed on.
    vehicle : callable
        ``vehicle()`` -> the nominal :class:`afsmc.params.VehicleParams` (the design's).
    speed : float
        The design speed (m/s).
    dt : float
        The estimator's period (s): the controller's.
    noise : KalmanNoise
        The filter's own noise model (:func:`filter_noise`).
    """

    design_model: Callable
    vehicle: Callable
    speed: float
    dt: float
    noise: KalmanNoise


@dataclass(frozen=True)
class EstimatorKind:
    """One entry of :data:`ESTIMATORS`.

    Parameters
    ----------
    cls : str
        The class's name in :mod:`afsmc.estimators`.
    keys : tuple of str
        The ``[estimator]`` keys it takes besides ``type`` (noise keys: its noise model;
        ``offset_free``: a simulate argument; the others: the constructor's keywords).
    args : callable
        ``args(ctx)`` -> the constructor's leading positional arguments, from an
        :class:`EstimatorContext`.
    """

    cls: str
    keys: tuple[str, ...]
    args: Callable

    @property
    def estimator_class(self):
        """The class of :mod:`afsmc.estimators` (None when this afsmc has none of that
        name)."""
        return getattr(estimators, self.cls, None)

    def build(self, ctx: EstimatorContext, settings: dict):
        """The estimator of ``settings`` (the constructor's keywords that the file gives).

        Parameters
        ----------
        ctx : EstimatorContext
        settings : dict

        Returns
        -------
        afsmc.estimators.Estimator
        """
        return self.estimator_class(*self.args(ctx), **settings)


#: The registry: ``estimator.type`` -> its entry, one line per estimator (an entry whose
#: class is not in :mod:`afsmc.estimators` is left out).
ESTIMATORS = {name: kind for name, kind in (
    ("kalman", EstimatorKind("KalmanFilter", MODEL_FILTER_KEYS,
                             lambda c: (linear_model(c.vehicle(), c.speed), c.dt, c.noise))),
    ("ekf", EstimatorKind("ExtendedKalmanFilter", MODEL_FILTER_KEYS,
                          lambda c: (c.vehicle(), c.speed, c.dt, c.noise))),
    ("complementary", EstimatorKind("ComplementaryFilter", ("tau", "dvl_gain"),
                                    lambda c: (c.speed, c.dt))),
) if kind.estimator_class is not None}
#: The values of ``estimator.type``.
ESTIMATOR_TYPES = ("none", "truth", *ESTIMATORS)
#: The types without an estimator: the held samples, the true state.
NO_ESTIMATOR = ("none", "truth")
#: The estimators with load-offset states (``offset_free`` needs one).
OFFSET_ESTIMATORS = tuple(name for name, kind in ESTIMATORS.items()
                          if getattr(kind.estimator_class, "disturbance_states", False))
#: The keys of ``[estimator]`` that are settings of some type (all but ``type``).
SETTING_KEYS = tuple(dict.fromkeys(k for kind in ESTIMATORS.values() for k in kind.keys))


def estimator_keys(kind: str) -> tuple[str, ...]:
    """The ``[estimator]`` keys (besides ``type``) estimator type ``kind`` takes.

    Parameters
    ----------
    kind : str
        A value of :data:`ESTIMATOR_TYPES`.

    Returns
    -------
    tuple of str
        Empty for ``"none"`` and ``"truth"``.
    """
    return () if kind in NO_ESTIMATOR else ESTIMATORS[kind].keys


def _refuse(key: str, message: str, value):
    """A validation error located at the dotted ``key`` of the table being validated."""
    raise ValidationError.from_exception_data("EstimatorSpec", [InitErrorDetails(
        type=PydanticCustomError("value_error", "{message}", {"message": message}),
        loc=tuple(key.split(".")), input=value)])


def _inf(v):
    """``"inf"`` (any case) as inf, for the keys that allow it."""
    return math.inf if isinstance(v, str) and v.strip().lower() == "inf" else v


Std = bounded(0.0, 1e3, lo_open=True)
Density = bounded(0.0, 1e3)


class EstimatorSpec(Strict):
    """``[estimator]`` (module docstring): ``type``, and the keys of that type."""

    type: Literal[ESTIMATOR_TYPES] = "none"  # type: ignore[valid-type]
    #: The law flies the estimate less the estimated trim (an estimator with load offsets).
    offset_free: StrictBool = False
    heave_accel: Density | None = None            # m/s^2/sqrt(Hz)
    pitch_accel: Density | None = None            # rad/s^2/sqrt(Hz)
    heave_force_walk: bounded(0.0, MAX_LOAD) | None = None      # N/sqrt(s)
    pitch_moment_walk: bounded(0.0, MAX_LOAD) | None = None     # N m/sqrt(s)
    w_std: Std | None = None
    q_std: Std | None = None
    theta_std: Std | None = None
    z_std: Std | None = None
    gate: bounded(0.0, 1e6, lo_open=True, inf=True) | None = None
    initial_std: Annotated[list[bounded(0.0, 1e6, lo_open=True)],
                           Field(min_length=6, max_length=6)] | None = None
    tau: bounded(0.0, 1e3, lo_open=True) | None = None              # s
    dvl_gain: bounded(0.0, 1.0) | None = None

    @field_validator("gate", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return _inf(v)

    def given(self) -> dict:
        """The settings the file gives (``type`` and ``offset_free = false`` left out).

        Returns
        -------
        dict
        """
        out = {k: v for k, v in self.model_dump(exclude={"type", "offset_free"}).items()
               if v is not None}
        if self.offset_free:
            out["offset_free"] = True
        return out

    @model_validator(mode="after")
    def _keys_of_type(self):
        allowed = estimator_keys(self.type)
        for key, value in self.given().items():
            if key in allowed:
                continue
            takers = [n for n, k in ESTIMATORS.items() if key in k.keys]
            if key == "offset_free":
                _refuse(key, "false with estimator type \"" + self.type + "\" (offset-free "
                        "flight needs an estimator with load offsets: " +
                        ", ".join(OFFSET_ESTIMATORS) + ")", value)
            _refuse(key, f"no {key} with estimator type \"{self.type}\" ({key} is a key of "
                    f"type {' and '.join(takers)}; type \"{self.type}\" takes " +
                    (", ".join(allowed) if allowed else "no other key") + ")", value)
        return self


#: The channel of a fault: a sensor, or the fin.
FAULT_CHANNELS = (*CHANNELS, "fin")
_FIN_FAULTS = ("fin_jam", "fin_offset")
#: What ``value`` is for the faults that take one.
FAULT_VALUES = {"bias_step": "the bias added, in the channel's unit",
                "delay": "the delay, s", "fin_jam": "the angle the fin is stuck at, rad",
                "fin_offset": "the offset added to the plant's fin, rad"}
#: A fault's NAME in ``[faults.NAME]``: an identifier.
FAULT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class FaultSpec(Strict):
    """``[faults.NAME]``: one fault of the run in the window [start, end) (s; ``end`` inf or
    ``"inf"``: to the end): ``kind`` (:data:`afsmc.sim.navigation.FAULT_KINDS`), ``channel``
    (w, q, theta, z; ``fin`` or nothing for the fin's faults) and ``value``
    (:data:`FAULT_VALUES`; refused for dropout, nan and stuck)."""

    kind: Literal[FAULT_KINDS]  # type: ignore[valid-type]
    channel: Literal[FAULT_CHANNELS] | None = None  # type: ignore[valid-type]
    start: Time = 0.0
    end: bounded(0.0, MAX_TIME, lo_open=True, inf=True) = math.inf
    value: bounded(-1e3, 1e3) | None = None

    @field_validator("end", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return _inf(v)

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind in _FIN_FAULTS:
            if self.channel not in (None, "fin"):
                _refuse("channel", f"\"fin\" or nothing for a {self.kind} fault",
                        self.channel)
        elif self.channel is None:
            _refuse("channel", f"a sensor ({', '.join(CHANNELS)}) for a {self.kind} fault "
                    "(required key)", None)
        elif self.channel == "fin":
            _refuse("channel", f"a sensor ({', '.join(CHANNELS)}) for a {self.kind} fault "
                    "(the fin's faults: fin_jam, fin_offset)", "fin")
        if not self.end > self.start:
            _refuse("end", f"a time after start ({self.start} s), or inf", self.end)
        if self.kind in FAULT_VALUES:
            if self.value is None:
                _refuse("value", f"a value for a {self.kind} fault ({FAULT_VALUES[self.kind]}"
                        "; required key)", None)
            if self.kind == "delay" and self.value < 0:
                _refuse("value", "a delay >= 0 s", self.value)
            if self.kind in _FIN_FAULTS and not abs(self.value) <= math.pi / 2:
                _refuse("value", "a fin angle within +-pi/2 rad", self.value)
        elif self.value is not None:
            _refuse("value", f"no value for a {self.kind} fault (value is a key of "
                    f"{', '.join(FAULT_VALUES)})", self.value)
        return self

    def fault(self) -> Fault:
        """The :class:`afsmc.sim.Fault` of this table.

        Returns
        -------
        Fault
        """
        return Fault(self.kind, self.channel or "fin", self.start, self.end,
                     0.0 if self.value is None else self.value)


def check_delay(value: float, dt: float) -> str | None:
    """What is wrong with a delay fault of ``value`` s at integration step ``dt`` (None: it
    is a whole number of steps, at most MAX_DELAY_STEPS).

    Parameters
    ----------
    value : float
    dt : float

    Returns
    -------
    str or None
        The expectation it fails.
    """
    steps = round(value / dt)
    if steps > MAX_DELAY_STEPS or abs(steps * dt - value) > 1e-9 * max(value, dt):
        return (f"a delay of a whole number of steps dt = {dt} s, at most {MAX_DELAY_STEPS} "
                f"of them ({MAX_DELAY_STEPS * dt:g} s)")
    return None


def filter_noise(estimator: EstimatorSpec, sensors) -> KalmanNoise:
    """The filter's own noise model (module docstring): the process densities ``[estimator]``
    gives (else KalmanNoise's), and each channel's measurement standard deviation from
    ``[estimator]``, else the sensor's ``noise_std`` when > 0, else KalmanNoise's default.

    Parameters
    ----------
    estimator : EstimatorSpec
        The ``[estimator]`` table.
    sensors : SensorsSpec
        The scenario's ``[sensors]`` table (channels w, q, theta, z with ``noise_std``).

    Returns
    -------
    KalmanNoise
    """
    values = {k: getattr(estimator, k) for k in KalmanNoise.PROCESS_KEYS
              if getattr(estimator, k) is not None}
    for ch in CHANNELS:
        key = f"{ch}_std"
        given = getattr(estimator, key)
        own = getattr(sensors, ch).noise_std
        if given is not None:
            values[key] = given
        elif own > 0:
            values[key] = own
    return KalmanNoise(**values)

