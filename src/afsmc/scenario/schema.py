"""The scenario file schema (TOML), validated at the edge into frozen pydantic models.

Units: SI and radians, except keys ending in ``_deg`` (degrees) or ``_deg_s`` (deg/s).
Every table refuses unknown keys. Types are strict: a number must be a TOML number (an integer
is accepted where a float is expected), a boolean a TOML boolean; a string such as ``"1.5"`` or
``"true"`` is refused, never converted. The only string accepted for a number is ``"inf"`` for
the fin limits. See docs/scenarios.md for the reference.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (BaseModel, ConfigDict, Field, StrictBool, StrictStr, ValidationInfo,
                      field_validator, model_validator)

from ..params.vehicle import COEFFICIENTS
from ..sim.missions import MAX_MISSION_POINTS

Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(strict=True, ge=0, allow_inf_nan=False)]
Negative = Annotated[float, Field(strict=True, lt=0, allow_inf_nan=False)]
PositiveOrInf = Annotated[float, Field(strict=True, gt=0)]   # nan fails gt
Int = Annotated[int, Field(strict=True)]

#: Bounds that keep a scenario physical and its arithmetic finite (documented in
#: docs/scenarios.md): surge speed, wave height and period, seed.
MAX_SPEED = 20.0
MAX_HS, MIN_TP, MAX_TP = 30.0, 0.5, 40.0
MAX_SEED = 2**63 - 1


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class InitialState(_Strict):
    """Initial [w, q, theta, z]; pitch and pitch rate in radians or in degrees (one of each)."""

    w: Finite = 0.0
    q: Finite | None = None
    q_deg_s: Finite | None = None
    theta: Finite | None = None
    theta_deg: Finite | None = None
    z: Finite = 0.0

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
    parameters: StrictStr = "chen2019"
    speed: Annotated[float, Field(strict=True, gt=0, le=MAX_SPEED, allow_inf_nan=False)] = 1.5
    initial: InitialState = InitialState()


class UncertaintySpec(_Strict):
    """``paper``: Delta A(t), Delta B, N n(t) of eq. (5) as printed (linear plant only).
    ``coefficient_pct``: +-% change of named parameter-set coefficients (any plant)."""

    paper: StrictBool = False
    coefficient_pct: dict[Literal[COEFFICIENTS],  # type: ignore[valid-type]
                          Annotated[float, Field(strict=True, gt=-100, lt=100)]] = {}


class AfsmcSpec(_Strict):
    k1: Positive = 1.5
    k2: Positive = 1.0
    k3: Positive = 30.0
    a1: Positive = 1.0
    a2: Positive = 2.0
    tau_sdot: Positive = 0.02


class ControllerSpec(_Strict):
    """``transform`` is required: the fitted "paper" M (reading R5) or the Householder "qr"."""

    type: Literal["smc", "afsmc"]
    transform: Literal["paper", "qr"]
    integral_action: StrictBool = False
    C1: list[Finite] | None = None
    poles: list[Negative] | None = None
    K_star: Negative = -1.0
    Q: Positive = 2.3
    rho: NonNeg = 1.0
    sigma: Positive = 1.5
    r_D2: Positive = 0.8
    period: Positive = 1e-3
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

    max_deg: PositiveOrInf = math.inf
    rate_deg_s: PositiveOrInf = math.inf
    tau: NonNeg = 0.0

    @field_validator("max_deg", "rate_deg_s", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return math.inf if isinstance(v, str) and v.strip().lower() == "inf" else v


class SensorSpec(_Strict):
    noise_std: NonNeg = 0.0
    bias: Finite = 0.0
    rate_hz: NonNeg = 0.0


class SensorsSpec(_Strict):
    """Per channel, in its SI unit: w (m/s), q (rad/s), theta (rad), z (m)."""

    w: SensorSpec = SensorSpec()
    q: SensorSpec = SensorSpec()
    theta: SensorSpec = SensorSpec()
    z: SensorSpec = SensorSpec()


class WaveSpec(_Strict):
    Hs: Annotated[float, Field(strict=True, ge=0, le=MAX_HS, allow_inf_nan=False)] = 0.0
    Tp: Annotated[float, Field(strict=True, ge=MIN_TP, le=MAX_TP, allow_inf_nan=False)] = 8.0
    components: Annotated[int, Field(strict=True, ge=1, le=500)] = 30


class DisturbanceSpec(_Strict):
    heave_force: Finite = 0.0
    heave_force_amp: Finite = 0.0
    heave_force_omega: NonNeg = 0.0
    pitch_moment: Finite = 0.0
    pitch_moment_amp: Finite = 0.0
    pitch_moment_omega: NonNeg = 0.0
    vertical_current: Finite = 0.0
    hull_length: Positive = 1.6
    waves: WaveSpec = WaveSpec()


class _Limits(_Strict):
    max_rate: PositiveOrInf = math.inf
    max_accel: PositiveOrInf = math.inf


class ConstantMission(_Limits):
    type: Literal["constant"]
    depth: Finite


class StepsMission(_Limits):
    type: Literal["steps"]
    times: Annotated[list[NonNeg], Field(max_length=MAX_MISSION_POINTS // 2)]
    depths: Annotated[list[Finite], Field(max_length=MAX_MISSION_POINTS // 2)]

    @model_validator(mode="after")
    def _same_length(self):
        if len(self.times) != len(self.depths) or not self.times:
            raise ValueError("times and depths need the same, non-zero length")
        if any(b < a for a, b in zip(self.times, self.times[1:])):
            raise ValueError("times must be non-decreasing")
        return self


class RampMission(_Limits):
    type: Literal["ramp"]
    z0: Finite
    z1: Finite
    t0: NonNeg
    t1: NonNeg

    @model_validator(mode="after")
    def _order(self):
        if self.t1 <= self.t0:
            raise ValueError("t1 must be after t0")
        return self


class YoyoMission(_Limits):
    type: Literal["yoyo"]
    top: Finite
    bottom: Finite
    vertical_speed: Positive
    cycles: Annotated[int, Field(strict=True, ge=1, le=MAX_MISSION_POINTS // 2 - 1)]
    t_start: NonNeg = 0.0

    @model_validator(mode="after")
    def _depths(self):
        if self.top == self.bottom:
            raise ValueError("top and bottom must differ")
        return self


class SeabedMission(_Limits):
    type: Literal["seabed"]
    profile_csv: StrictStr
    altitude: Positive
    lookahead_s: NonNeg = 2.0


MISSION_TYPES = ("constant", "steps", "ramp", "yoyo", "seabed")
MissionSpec = Annotated[Union[ConstantMission, StepsMission, RampMission, YoyoMission,
                              SeabedMission], Field(discriminator="type")]


class ScenarioSpec(_Strict):
    schema_version: Literal[1]
    name: StrictStr
    description: StrictStr = ""
    duration: Positive
    dt: Positive = 1e-3
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0
    window: tuple[NonNeg, NonNeg] | None = None
    log_every: Annotated[int, Field(strict=True, ge=1)] = 1
    max_pitch_deg: PositiveOrInf = math.inf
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
            raise ValueError(f"duration ({self.duration} s) must be a whole number (>= 1) of "
                             f"steps dt ({self.dt} s)")
        if self.window is not None and not self.window[0] < self.window[1] <= self.duration:
            raise ValueError("window must be [t0, t1] with t0 < t1 <= duration")
        if self.uncertainty.paper and self.plant.model != "linear":
            raise ValueError("uncertainty.paper (eq. 5) applies to the linear plant only")
        ratio = self.controller.period / self.dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"controller.period ({self.controller.period} s) must be a whole "
                             f"multiple of dt ({self.dt} s)")
        return self
