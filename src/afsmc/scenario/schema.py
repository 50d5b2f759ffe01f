"""The scenario file schema (TOML), validated at the edge into frozen pydantic models.

Units: SI and radians, except keys ending in ``_deg`` (degrees) or ``_deg_s`` (deg/s).
Every table refuses unknown keys. See docs/scenarios.md for the reference.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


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
    parameters: str = "chen2019"
    speed: Positive = 1.5
    initial: InitialState = InitialState()


class UncertaintySpec(_Strict):
    """``paper``: Delta A(t), Delta B, N n(t) of eq. (5) as printed (linear plant only).
    ``coefficient_pct``: +-% change of named parameter-set coefficients (any plant)."""

    paper: bool = False
    coefficient_pct: dict[str, Annotated[float, Field(gt=-100, lt=100)]] = {}


class AfsmcSpec(_Strict):
    k1: Positive = 1.5
    k2: Positive = 1.0
    k3: Positive = 30.0
    a1: Positive = 1.0
    a2: Positive = 2.0
    tau_sdot: Positive = 0.02


class ControllerSpec(_Strict):
    type: Literal["smc", "afsmc"]
    transform: Literal["paper", "qr"] = "paper"
    C1: list[Finite] | None = None
    poles: list[Finite] | None = None
    integral_action: bool = False
    K_star: Annotated[float, Field(lt=0, allow_inf_nan=False)] = -1.0
    Q: Positive = 2.3
    rho: NonNeg = 1.0
    sigma: Positive = 1.5
    r_D2: Positive = 0.8
    period: Positive = 1e-3
    anti_windup: bool = False
    afsmc: AfsmcSpec = AfsmcSpec()

    @model_validator(mode="after")
    def _surface(self):
        if (self.C1 is None) == (self.poles is None):
            raise ValueError("give exactly one of C1 and poles (real sliding-mode poles)")
        return self


class FinSpec(_Strict):
    max_deg: Positive = math.inf
    rate_deg_s: Positive = math.inf
    tau: NonNeg = 0.0

    @field_validator("max_deg", "rate_deg_s", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return math.inf if isinstance(v, str) and v.lower() in ("inf", "none") else v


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
    Hs: NonNeg = 0.0
    Tp: Positive = 8.0
    components: Annotated[int, Field(ge=1, le=500)] = 30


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
    max_rate: Positive = math.inf
    max_accel: Positive = math.inf


class ConstantMission(_Limits):
    type: Literal["constant"]
    depth: Finite


class StepsMission(_Limits):
    type: Literal["steps"]
    times: list[NonNeg]
    depths: list[Finite]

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
    cycles: Annotated[int, Field(ge=1)]
    t_start: NonNeg = 0.0


class SeabedMission(_Limits):
    type: Literal["seabed"]
    profile_csv: str
    altitude: Positive
    lookahead_s: NonNeg = 2.0


MissionSpec = Annotated[Union[ConstantMission, StepsMission, RampMission, YoyoMission,
                              SeabedMission], Field(discriminator="type")]


class ScenarioSpec(_Strict):
    schema_version: Literal[1]
    name: str
    description: str = ""
    duration: Positive
    dt: Positive = 1e-3
    seed: Annotated[int, Field(ge=0)] = 0
    window: tuple[NonNeg, NonNeg] | None = None
    max_pitch_deg: Annotated[float, Field(gt=0)] = math.inf
    plant: PlantSpec = PlantSpec()
    uncertainty: UncertaintySpec = UncertaintySpec()
    controller: ControllerSpec
    fins: FinSpec = FinSpec()
    sensors: SensorsSpec = SensorsSpec()
    disturbance: DisturbanceSpec = DisturbanceSpec()
    mission: MissionSpec = ConstantMission(type="constant", depth=0.0)

    @model_validator(mode="after")
    def _consistent(self):
        if self.window is not None and not self.window[0] < self.window[1] <= self.duration:
            raise ValueError("window must be [t0, t1] with t0 < t1 <= duration")
        if self.uncertainty.paper and self.plant.model != "linear":
            raise ValueError("uncertainty.paper (eq. 5) applies to the linear plant only")
        ratio = self.controller.period / self.dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"controller.period ({self.controller.period} s) must be a whole "
                             f"multiple of dt ({self.dt} s)")
        return self
