"""The scenario file schema (TOML), validated at the edge into frozen pydantic models.

Units: SI and radians, except keys ending in ``_deg`` (degrees) or ``_deg_s`` (deg/s).
Every table refuses unknown keys. Types are strict: a number must be a TOML number (an integer
is accepted where a float is expected), a boolean a TOML boolean; a string such as ``"1.5"`` or
``"true"`` is refused, never converted. The only string accepted for a number is ``"inf"`` for
the fin limits. Every number has a physical range (below, and docs/scenarios.md): a value
outside it (1e308 N, a 1e-300 s step) is a mistake, refused before anything runs.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, StrictBool, StrictStr,
                      ValidationError, ValidationInfo, field_validator, model_validator)
from pydantic_core import InitErrorDetails, PydanticCustomError

from ..params.vehicle import COEFFICIENTS
from ..sim.missions import MAX_MISSION_POINTS


def _range(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False, inf: bool = False):
    """A strict float in [lo, hi] (open ends as asked); ``inf``: +inf allowed too, meaning
    "no limit". NaN never passes."""
    bounds = {("gt" if lo_open else "ge"): lo} if lo is not None else {}
    if inf:
        def upper(v: float) -> float:
            if hi is not None and not (v == math.inf or (v < hi if hi_open else v <= hi)):
                raise ValueError(f"a number {'<' if hi_open else '<='} {hi:g}, or inf")
            return v
        return Annotated[float, Field(strict=True, **bounds), AfterValidator(upper)]
    if hi is not None:
        bounds["lt" if hi_open else "le"] = hi
    return Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]


#: The ranges (documented in docs/scenarios.md). Magnitudes: forces in N, moments in N m.
MAX_SPEED, MIN_SPEED = 20.0, 0.05          # m/s
MAX_HS, MIN_TP, MAX_TP = 30.0, 0.5, 40.0   # m, s
MAX_DEPTH = 1e4                            # m (the simulator's divergence bound)
MAX_TIME = 1e8                             # s (about three years)
MIN_DT, MAX_DT = 1e-6, 1.0                 # s
MAX_GAIN = 1e6
MAX_LOAD = 1e6                             # N, N m
MAX_OMEGA = 1e3                            # rad/s
MAX_SEED = 2**63 - 1

Depth = _range(-MAX_DEPTH, MAX_DEPTH)
Time = _range(0.0, MAX_TIME)
Gain = _range(0.0, MAX_GAIN, lo_open=True)
NonNegGain = _range(0.0, MAX_GAIN)
NegativeGain = _range(-MAX_GAIN, 0.0, hi_open=True)
Load = _range(-MAX_LOAD, MAX_LOAD)
Omega = _range(0.0, MAX_OMEGA)
Name = Annotated[str, Field(strict=True, min_length=1, max_length=200)]
Text = Annotated[str, Field(strict=True, max_length=4000)]


def _refuse(key: str, message: str, value):
    """Raise a validation error located at the dotted ``key`` (for checks across tables)."""
    raise ValidationError.from_exception_data("ScenarioSpec", [InitErrorDetails(
        type=PydanticCustomError("value_error", "{message}", {"message": message}),
        loc=tuple(key.split(".")), input=value)])


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class InitialState(_Strict):
    """Initial [w, q, theta, z]; pitch and pitch rate in radians or in degrees (one of each)."""

    w: _range(-10.0, 10.0) = 0.0                       # m/s
    q: _range(-10.0, 10.0) | None = None               # rad/s
    q_deg_s: _range(-573.0, 573.0) | None = None
    theta: _range(-math.pi, math.pi) | None = None
    theta_deg: _range(-180.0, 180.0) | None = None
    z: Depth = 0.0

    @model_validator(mode="after")
    def _one_unit(self):
        for rad, deg in (("q", "q_deg_s"), ("theta", "theta_deg")):
            if getattr(self, rad) is not None and getattr(self, deg) is not None:
                raise ValueError(f"give {rad} (rad) or {deg}, not both")
        return self

    def vector(self) -> list[float]:
        q = self.q if self.q is not None else math.radians(self.q_deg_s or 0.0)
        th = self.theta if self.theta is not None else math.radians(self.theta_deg or 0.0)
        return [self.w, q, th, self.z]


class PlantSpec(_Strict):
    model: Literal["linear", "nonlinear"] = "linear"
    parameters: Annotated[str, Field(strict=True, min_length=1, max_length=4000)] = "chen2019"
    speed: _range(MIN_SPEED, MAX_SPEED) = 1.5
    initial: InitialState = InitialState()


class UncertaintySpec(_Strict):
    """``paper``: Delta A(t), Delta B, N n(t) of eq. (5) as printed (linear plant only).
    ``coefficient_pct``: +-% change of named parameter-set coefficients (any plant)."""

    paper: StrictBool = False
    coefficient_pct: dict[Literal[COEFFICIENTS],  # type: ignore[valid-type]
                          Annotated[float, Field(strict=True, gt=-100, lt=100)]] = {}


class AfsmcSpec(_Strict):
    k1: Gain = 1.5
    k2: Gain = 1.0
    k3: Gain = 30.0
    a1: Gain = 1.0
    a2: Gain = 2.0
    tau_sdot: _range(0.0, 1e3, lo_open=True) = 0.02


class ControllerSpec(_Strict):
    """``transform`` is required: the fitted "paper" M (reading R5) or the Householder "qr"."""

    type: Literal["smc", "afsmc"]
    transform: Literal["paper", "qr"]
    integral_action: StrictBool = False
    C1: list[_range(-MAX_GAIN, MAX_GAIN)] | None = None
    poles: list[NegativeGain] | None = None
    K_star: NegativeGain = -1.0
    Q: Gain = 2.3
    rho: NonNegGain = 1.0
    sigma: Gain = 1.5
    r_D2: Gain = 0.8
    period: _range(MIN_DT, MAX_TIME) = 1e-3
    anti_windup: StrictBool = False
    afsmc: AfsmcSpec = AfsmcSpec()

    @field_validator("C1", "poles")
    @classmethod
    def _surface_size(cls, v, info: ValidationInfo):
        if v is None:
            return v
        integral = info.data.get("integral_action", False)
        n = 5 if integral else 4
        what = "values" if info.field_name == "C1" else "poles"
        if len(v) != n - 1:
            raise ValueError(f"{n - 1} {what} for a {n}-state design"
                             f"{' (with integral action)' if integral else ''}, not {len(v)}")
        if info.field_name == "poles" and len(set(v)) != len(v):
            raise ValueError("distinct poles (a single fin places each real pole once)")
        return v

    @model_validator(mode="after")
    def _surface(self):
        if (self.C1 is None) == (self.poles is None):
            raise ValueError("give exactly one of C1 and poles (real sliding-mode poles)")
        return self


class FinSpec(_Strict):
    """``max_deg`` and ``rate_deg_s`` accept ``inf`` (TOML) or ``"inf"`` for "no limit"."""

    max_deg: _range(0.0, 90.0, lo_open=True, inf=True) = math.inf
    rate_deg_s: _range(0.0, 1e6, lo_open=True, inf=True) = math.inf
    tau: _range(0.0, 1e3) = 0.0

    @field_validator("max_deg", "rate_deg_s", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return math.inf if isinstance(v, str) and v.strip().lower() == "inf" else v


class SensorSpec(_Strict):
    noise_std: _range(0.0, 1e3) = 0.0
    bias: _range(-1e3, 1e3) = 0.0
    rate_hz: _range(0.0, 1e6) = 0.0


class SensorsSpec(_Strict):
    """Per channel, in its SI unit: w (m/s), q (rad/s), theta (rad), z (m)."""

    w: SensorSpec = SensorSpec()
    q: SensorSpec = SensorSpec()
    theta: SensorSpec = SensorSpec()
    z: SensorSpec = SensorSpec()


class WaveSpec(_Strict):
    Hs: _range(0.0, MAX_HS) = 0.0
    Tp: _range(MIN_TP, MAX_TP) = 8.0
    components: Annotated[int, Field(strict=True, ge=1, le=500)] = 30


class DisturbanceSpec(_Strict):
    heave_force: Load = 0.0
    heave_force_amp: Load = 0.0
    heave_force_omega: Omega = 0.0
    pitch_moment: Load = 0.0
    pitch_moment_amp: Load = 0.0
    pitch_moment_omega: Omega = 0.0
    vertical_current: _range(-10.0, 10.0) = 0.0
    hull_length: _range(0.0, 100.0, lo_open=True) = 1.6
    waves: WaveSpec = WaveSpec()


class _Limits(_Strict):
    max_rate: _range(0.0, 100.0, lo_open=True, inf=True) = math.inf
    max_accel: _range(0.0, 100.0, lo_open=True, inf=True) = math.inf


class ConstantMission(_Limits):
    type: Literal["constant"]
    depth: Depth


class StepsMission(_Limits):
    type: Literal["steps"]
    times: Annotated[list[Time], Field(max_length=MAX_MISSION_POINTS // 2)]
    depths: Annotated[list[Depth], Field(max_length=MAX_MISSION_POINTS // 2)]

    @model_validator(mode="after")
    def _same_length(self):
        if len(self.times) != len(self.depths) or not self.times:
            raise ValueError("times and depths need the same, non-zero length")
        if any(b < a for a, b in zip(self.times, self.times[1:])):
            raise ValueError("times must be non-decreasing")
        return self


class RampMission(_Limits):
    type: Literal["ramp"]
    z0: Depth
    z1: Depth
    t0: Time
    t1: Time

    @model_validator(mode="after")
    def _order(self):
        if self.t1 <= self.t0:
            raise ValueError("t1 must be after t0")
        return self


class YoyoMission(_Limits):
    type: Literal["yoyo"]
    top: Depth
    bottom: Depth
    vertical_speed: _range(0.0, 10.0, lo_open=True)
    cycles: Annotated[int, Field(strict=True, ge=1, le=MAX_MISSION_POINTS // 2 - 1)]
    t_start: Time = 0.0

    @model_validator(mode="after")
    def _depths(self):
        if self.top == self.bottom:
            raise ValueError("top and bottom must differ")
        return self


class SeabedMission(_Limits):
    type: Literal["seabed"]
    profile_csv: Annotated[str, Field(strict=True, min_length=1, max_length=4000)]
    altitude: _range(0.0, MAX_DEPTH, lo_open=True)
    lookahead_s: _range(0.0, 1e3) = 2.0


MISSION_TYPES = ("constant", "steps", "ramp", "yoyo", "seabed")
MissionSpec = Annotated[Union[ConstantMission, StepsMission, RampMission, YoyoMission,
                              SeabedMission], Field(discriminator="type")]


class ScenarioSpec(_Strict):
    schema_version: Annotated[int, Field(strict=True, ge=1, le=1)]
    name: Name
    description: Text = ""
    duration: _range(0.0, MAX_TIME, lo_open=True)
    dt: _range(MIN_DT, MAX_DT) = 1e-3
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0
    window: tuple[Time, Time] | None = None
    log_every: Annotated[int, Field(strict=True, ge=1)] = 1
    max_pitch_deg: _range(0.0, 180.0, lo_open=True, inf=True) = math.inf
    plant: PlantSpec = PlantSpec()
    uncertainty: UncertaintySpec = UncertaintySpec()
    controller: ControllerSpec
    fins: FinSpec = FinSpec()
    sensors: SensorsSpec = SensorsSpec()
    disturbance: DisturbanceSpec = DisturbanceSpec()
    mission: MissionSpec = ConstantMission(type="constant", depth=0.0)

    @model_validator(mode="after")
    def _consistent(self):
        steps = self.duration / self.dt
        if steps < 1 or abs(steps - round(steps)) > 1e-9 * steps:
            _refuse("duration", f"a whole number (>= 1) of steps dt = {self.dt} s", self.duration)
        if self.window is not None and not (self.window[0] + self.dt <= self.window[1]
                                            <= self.duration):
            _refuse("window", f"[t0, t1] with t0 + dt <= t1 <= duration ({self.duration} s)",
                    list(self.window))
        if self.uncertainty.paper and self.plant.model != "linear":
            _refuse("uncertainty.paper", "false with the nonlinear plant (eq. 5 is the linear "
                    "plant's uncertainty)", True)
        c = self.controller
        ratio = c.period / self.dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            _refuse("controller.period", f"a whole multiple of dt ({self.dt} s)", c.period)
        if c.period > self.duration:
            _refuse("controller.period", f"at most the duration ({self.duration} s)", c.period)
        for ch in ("w", "q", "theta", "z"):
            rate = getattr(self.sensors, ch).rate_hz
            if rate * self.dt > 1.0 + 1e-9 or 0 < rate * self.duration < 1.0:
                _refuse(f"sensors.{ch}.rate_hz", f"0 (every step) or between one sample per "
                        f"run (1/duration = {1 / self.duration:g} Hz) and the integration rate "
                        f"(1/dt = {1 / self.dt:g} Hz)", rate)
        m = self.mission
        first = {"steps": ("times", lambda: max(m.times)), "ramp": ("t0", lambda: m.t0),
                 "yoyo": ("t_start", lambda: m.t_start)}.get(m.type)
        if first is not None and first[1]() > self.duration:
            _refuse(f"mission.{first[0]}", f"times within the run (<= duration, "
                    f"{self.duration} s)", getattr(m, first[0]))
        return self
