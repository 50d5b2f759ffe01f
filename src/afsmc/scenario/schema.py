"""The scenario file schema (TOML), validated at the edge into frozen pydantic models.

Units: SI and radians, except keys ending in ``_deg`` (degrees) or ``_deg_s`` (deg/s).
Every table refuses unknown keys. Types are strict: a number must be a TOML number (an integer
is accepted where a float is expected), a boolean a TOML boolean; a string such as ``"1.5"`` or
``"true"`` is refused, never converted. The only string accepted for a number is ``"inf"``,
for the keys that allow inf (the fin limits, ``sensors.dvl_max_altitude``, ``estimator.gate``,
a fault's ``end``). Every number has a physical range (below, and docs/scenarios.md): a value
outside it (1e308 N, a 1e-300 s step) is a mistake, refused before anything runs.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (Field, StrictBool, ValidationError,
                      field_validator, model_validator)
from pydantic_core import InitErrorDetails, PydanticCustomError

from ..params.vehicle import COEFFICIENTS
from ..sim.closed_loop import L_INFO, LOG_COLUMNS
from ..errors import InputError
from ..models import LinearModel, NonlinearModel
from ..sim.missions import MAX_MISSION_POINTS
from ..sim.navigation import NAV_LOG_COLUMNS
from ..sim.options import MAX_HULL_RADIUS, ON_CONTACT, SimOptions
from .controller_specs import (AFSMC_PRESET, CONTROLLER_TYPES, SLIDING_PRESET, SLIDING_TYPES,
                               SURFACE_DEFINING, SURFACE_KEYS, ControllerSpec)
from .estimator_specs import FAULT_NAME, MAX_FAULTS, EstimatorSpec, FaultSpec, check_delay
from .ranges import (MAX_DEPTH, MAX_DT, MAX_HS, MAX_SEED, MAX_SPEED, MAX_TIME, MAX_TP, MIN_DT,
                     MIN_SPEED, MIN_TP, Depth, Load, Name, Omega, Strict, Text, Time, bounded)


def _refuse(key: str, message: str, value):
    """Raise a validation error located at the dotted ``key`` (for checks across tables)."""
    raise ValidationError.from_exception_data("ScenarioSpec", [InitErrorDetails(
        type=PydanticCustomError("value_error", "{message}", {"message": message}),
        loc=tuple(key.split(".")), input=value)])


class InitialState(Strict):
    """Initial [w, q, theta, z]; pitch and pitch rate in radians or in degrees (one of each)."""

    w: bounded(-10.0, 10.0) = 0.0                       # m/s
    q: bounded(-10.0, 10.0) | None = None               # rad/s
    q_deg_s: bounded(-573.0, 573.0) | None = None
    theta: bounded(-math.pi, math.pi) | None = None
    theta_deg: bounded(-180.0, 180.0) | None = None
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


class HeadingSpec(Strict):
    """The 6-DOF plant's heading plan (``[plant.heading]``, afsmc.sim.sixdof_plant.HeadingPlan):
    ``type = "steps"`` with ``times`` (s, from 0, increasing) and ``headings_deg``, or
    ``type = "lawnmower"`` with ``leg_time`` (s), ``legs``, ``first_deg``, ``turn_deg``;
    ``period``: the heading autopilot's sample time (s)."""

    type: Literal["steps", "lawnmower"] = "steps"
    times: Annotated[list[Time], Field(min_length=1, max_length=10_000)] | None = None
    headings_deg: Annotated[list[bounded(-36000.0, 36000.0)],
                            Field(min_length=1, max_length=10_000)] | None = None
    leg_time: bounded(0.0, MAX_TIME, lo_open=True) | None = None
    legs: Annotated[int, Field(strict=True, ge=1, le=10_000)] | None = None
    first_deg: bounded(-360.0, 360.0) = 0.0
    turn_deg: bounded(-360.0, 360.0) = 180.0
    period: bounded(MIN_DT, 10.0) = 0.02

    @model_validator(mode="after")
    def _keys_of_type(self):
        need = {"steps": ("times", "headings_deg"), "lawnmower": ("leg_time", "legs")}
        other = {"steps": ("leg_time", "legs"), "lawnmower": ("times", "headings_deg")}
        for k in need[self.type]:
            if getattr(self, k) is None:
                raise ValueError(f"type \"{self.type}\" needs {k}")
        for k in other[self.type]:
            if getattr(self, k) is not None:
                raise ValueError(f"{k} is not a key of type \"{self.type}\"")
        if self.type == "steps":
            if len(self.times) != len(self.headings_deg):
                raise ValueError(f"as many headings_deg as times ({len(self.times)}), not "
                                 f"{len(self.headings_deg)}")
            if self.times[0] != 0.0 or any(b <= a for a, b in zip(self.times, self.times[1:])):
                raise ValueError(f"times increasing from 0 s, not {self.times}")
        return self


class PlantSpec(Strict):
    """``design_point``: the equilibrium the controllers' linear design model is taken about:
    ``"origin"`` (eq. (4): w = theta = 0, fin 0) or ``"trim"`` (the level-flight trim of the
    nonlinear plant at ``speed`` with the constant loads and current; the controllers add its
    fin angle as feed-forward: afsmc.design.trim, linearize). ``model = "6dof"``: the coupled
    6-DOF vehicle (afsmc.sim.sixdof_plant) of the 6-DOF set ``sixdof_parameters`` (default:
    the set of the name ``parameters``), its propeller at ``rpm`` (default: the level trim's
    at ``speed``), its heading autopilot flying ``[plant.heading]`` (default: heading 0);
    the depth laws are designed on the vertical-plane set ``parameters``. ``model =
    "surge"``: the vertical plane with a surge state and a propeller (afsmc.sim.surge_plant)
    of a set with surge data, its propeller at ``rpm`` (default: the level trim's at
    ``speed``; a set without a propeller model holds the thrust that balances its drag there);
    the laws are designed at the level-flight speed of that command."""

    model: Literal["linear", "nonlinear", "6dof", "surge"] = "linear"
    parameters: Annotated[str, Field(strict=True, min_length=1, max_length=4000)] = "chen2019"
    sixdof_parameters: Annotated[str, Field(strict=True, min_length=1,
                                            max_length=4000)] | None = None
    speed: bounded(MIN_SPEED, MAX_SPEED) = 1.5
    rpm: bounded(-1e5, 1e5) | None = None
    design_point: Literal["origin", "trim"] = "origin"
    initial: InitialState = InitialState()
    heading: HeadingSpec | None = None
    #: ``[plant.coefficients]``: coefficient name -> its value (SI units, any sign the set's
    #: schema allows), laid over the parameter set: the vehicle flown and designed on
    #: (afsmc.scenario.build.Scenario.base_vehicle; docs/scenarios.md).
    coefficients: dict[Literal[COEFFICIENTS],  # type: ignore[valid-type]
                       Annotated[float, Field(strict=True, allow_inf_nan=False)]] = {}

    @model_validator(mode="after")
    def _sixdof_keys(self):
        if self.model != "6dof":
            for k in ("sixdof_parameters", "heading"):
                if getattr(self, k) is not None:
                    raise ValueError(f"{k} is a key of the 6-DOF plant (model = \"6dof\"), "
                                     f"not of model = \"{self.model}\"")
        if self.model not in ("6dof", "surge") and self.rpm is not None:
            raise ValueError("rpm is a key of the plants with a propeller (model = \"6dof\" "
                             f"or \"surge\"), not of model = \"{self.model}\"")
        return self


class TrackingSpec(Strict):
    """A run whose depth error |z_ref - z| stays beyond ``error`` (m) for longer than ``time``
    (s) without coming ``error`` nearer ends as "tracking lost" (it flies on to the end;
    ``error = inf``: never; afsmc.sim.closed_loop.RunLimits)."""

    error: bounded(0.0, MAX_DEPTH, lo_open=True, inf=True) = 1.0
    time: bounded(0.0, MAX_TIME, lo_open=True) = 30.0


class BoundariesSpec(Strict):
    """The sea surface and the seabed (``[boundaries]``): ``surface`` (z is the depth below
    it; false: a deviation from an operating depth), ``hull_radius`` (m), ``seabed_depth``
    (m, the water's depth; none: no seabed but a seabed mission's), ``on_contact`` ("stop"
    or "fly_on"). A key left out takes :class:`afsmc.sim.SimOptions`' default, and the rules
    across keys are SimOptions' own (checked here, at load)."""

    surface: StrictBool | None = None
    hull_radius: bounded(0.0, MAX_HULL_RADIUS) | None = None
    seabed_depth: bounded(0.0, MAX_DEPTH, lo_open=True, inf=True) | None = None
    on_contact: Literal[ON_CONTACT] | None = None   # type: ignore[valid-type]

    def given(self) -> dict:
        """The keys the file gives, as fields of :class:`afsmc.sim.SimOptions`."""
        return {k: v for k, v in self.model_dump().items() if v is not None}

    @model_validator(mode="after")
    def _consistent(self):
        try:
            SimOptions(**self.given())
        except InputError as exc:
            raise ValueError(f"{exc.key}: expected {exc.expected}, found {exc.found}") \
                from None
        return self


class UncertaintySpec(Strict):
    """``paper``: Delta A(t), Delta B, N n(t) of eq. (5) as printed (linear plant only).
    ``coefficient_pct``: +-% change of named parameter-set coefficients (any plant)."""

    paper: StrictBool = False
    coefficient_pct: dict[Literal[COEFFICIENTS],  # type: ignore[valid-type]
                          Annotated[float, Field(strict=True, gt=-100, lt=100)]] = {}


class FinSpec(Strict):
    """``max_deg`` and ``rate_deg_s`` accept ``inf`` (TOML) or ``"inf"`` for "no limit"."""

    max_deg: bounded(0.0, 90.0, lo_open=True, inf=True) = math.inf
    rate_deg_s: bounded(0.0, 1e6, lo_open=True, inf=True) = math.inf
    tau: bounded(0.0, 1e3) = 0.0

    @field_validator("max_deg", "rate_deg_s", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return math.inf if isinstance(v, str) and v.strip().lower() == "inf" else v


class SensorSpec(Strict):
    """One channel (afsmc.sim.Sensor), in its unit: noise, bias, rate; and the navigation
    features (afsmc.sim.navigation): the quantum, the bias's random walk (unit/sqrt(s)),
    spikes (their probability per sample and the standard deviation of their size)."""

    noise_std: bounded(0.0, 1e3) = 0.0
    bias: bounded(-1e3, 1e3) = 0.0
    rate_hz: bounded(0.0, 1e6) = 0.0
    resolution: bounded(0.0, 1e3) = 0.0
    bias_walk: bounded(0.0, 1e3) = 0.0
    spike_prob: bounded(0.0, 1.0) = 0.0
    spike_std: bounded(0.0, 1e4) = 0.0

    def navigation_keys(self) -> list[str]:
        """The navigation features this channel uses (not at their defaults)."""
        return [k for k in NAV_SENSOR_KEYS if getattr(self, k) != 0.0]


#: A channel's keys that are navigation features (flown by the navigation layer).
NAV_SENSOR_KEYS = ("resolution", "bias_walk", "spike_prob", "spike_std")


class SensorsSpec(Strict):
    """Per channel, in its SI unit: w (m/s), q (rad/s), theta (rad), z (m); and the DVL
    (``dvl``: the vehicle has one; ``dvl_max_altitude``: its bottom-lock range, m above the
    seabed, inf or "inf": always locked; ``dvl_dropout``: the probability a sample is lost)
    and ``wave_pressure`` (the pressure depth also reads the waves' pressure head)."""

    w: SensorSpec = SensorSpec()
    q: SensorSpec = SensorSpec()
    theta: SensorSpec = SensorSpec()
    z: SensorSpec = SensorSpec()
    dvl: StrictBool = True
    dvl_max_altitude: bounded(0.0, MAX_DEPTH, lo_open=True, inf=True) = math.inf
    dvl_dropout: bounded(0.0, 1.0) = 0.0
    wave_pressure: StrictBool = False

    @field_validator("dvl_max_altitude", mode="before")
    @classmethod
    def _inf_allowed(cls, v):
        return math.inf if isinstance(v, str) and v.strip().lower() == "inf" else v

    def navigation_keys(self) -> list[str]:
        """The keys of this table that need the navigation layer (afsmc.sim.Sensors.
        navigation), dotted from ``sensors``."""
        keys = [f"sensors.{ch}.{k}" for ch in ("w", "q", "theta", "z")
                for k in getattr(self, ch).navigation_keys()]
        for key, default in (("dvl", True), ("dvl_max_altitude", math.inf),
                             ("dvl_dropout", 0.0), ("wave_pressure", False)):
            if getattr(self, key) != default:
                keys.append(f"sensors.{key}")
        return keys


class WaveSpec(Strict):
    Hs: bounded(0.0, MAX_HS) = 0.0
    Tp: bounded(MIN_TP, MAX_TP) = 8.0
    components: Annotated[int, Field(strict=True, ge=1, le=500)] = 30


class DisturbanceSpec(Strict):
    heave_force: Load = 0.0
    heave_force_amp: Load = 0.0
    heave_force_omega: Omega = 0.0
    pitch_moment: Load = 0.0
    pitch_moment_amp: Load = 0.0
    pitch_moment_omega: Omega = 0.0
    vertical_current: bounded(-10.0, 10.0) = 0.0
    hull_length: bounded(0.0, 100.0, lo_open=True) = 1.6
    waves: WaveSpec = WaveSpec()


class _Limits(Strict):
    max_rate: bounded(0.0, 100.0, lo_open=True, inf=True) = math.inf
    max_accel: bounded(0.0, 100.0, lo_open=True, inf=True) = math.inf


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
    vertical_speed: bounded(0.0, 10.0, lo_open=True)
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
    altitude: bounded(0.0, MAX_DEPTH, lo_open=True)
    lookahead_s: bounded(0.0, 1e3) = 2.0


MISSION_TYPES = ("constant", "steps", "ramp", "yoyo", "seabed")
MissionSpec = Annotated[Union[ConstantMission, StepsMission, RampMission, YoyoMission,
                              SeabedMission], Field(discriminator="type")]


#: What ``log_columns`` may name: the plant's and the reference's columns, "internals" (the
#: controller's logged internals, by their names) and, for a run with navigation, the
#: navigation layer's columns (afsmc.sim.navigation.NAV_LOG_COLUMNS).
LOGGABLE = LOG_COLUMNS[:L_INFO] + ("internals",) + NAV_LOG_COLUMNS


class ScenarioSpec(Strict):
    schema_version: Annotated[int, Field(strict=True, ge=1, le=1)]
    name: Name
    description: Text = ""
    duration: bounded(0.0, MAX_TIME, lo_open=True)
    dt: bounded(MIN_DT, MAX_DT) = 1e-3
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0
    window: tuple[Time, Time] | None = None
    log_every: Annotated[int, Field(strict=True, ge=1)] = 1
    #: The number type of a logged run's samples (afsmc.sim.options.LOG_DTYPES): "float32"
    #: halves the memory of a long run; campaigns (metrics only) ignore it.
    log_dtype: Literal["float64", "float32"] = "float64"
    #: The columns a logged run keeps (afsmc.scenario.build.Scenario.log_columns): these and
    #: the ones afsmc's figures and checks read; None: every column.
    log_columns: list[Literal[LOGGABLE]] | None = None  # type: ignore[valid-type]
    max_pitch_deg: bounded(0.0, 180.0, lo_open=True, inf=True) = math.inf
    tracking: TrackingSpec = TrackingSpec()
    boundaries: BoundariesSpec = BoundariesSpec()
    plant: PlantSpec = PlantSpec()
    uncertainty: UncertaintySpec = UncertaintySpec()
    controller: ControllerSpec
    controllers: dict[Literal[CONTROLLER_TYPES], ControllerSpec] = {}  # type: ignore[valid-type]
    fins: FinSpec = FinSpec()
    sensors: SensorsSpec = SensorsSpec()
    #: ``[estimator]``: what the law flies on (afsmc.scenario.estimator_specs).
    estimator: EstimatorSpec = EstimatorSpec()
    #: ``[faults.NAME]``: the sensor and fin faults of the run, by a name of the file's.
    faults: dict[Annotated[str, Field(strict=True, max_length=64)], FaultSpec] = {}
    disturbance: DisturbanceSpec = DisturbanceSpec()
    mission: MissionSpec = ConstantMission(type="constant", depth=0.0)
    #: The ``[requirements]`` table: pass/fail bounds a report checks (afsmc.report.requirements,
    #: validated at the CLI edge); the run does not read it.
    requirements: dict | None = None

    @model_validator(mode="before")
    @classmethod
    def _controller_types(cls, data):
        """In ``[controllers.NAME]`` the type is NAME: filled in when absent, refused when
        another type is given. Every entry takes ``period`` and ``anti_windup`` from
        ``[controller]`` unless it gives them (one sample period for a comparison); a
        sliding-mode entry that gives none of transform, integral_action, C1, poles takes the
        whole surface (those and K_star, Q, rho, sigma, r_D2) from a sliding-mode
        ``[controller]``, or the sliding-mode preset (SLIDING_PRESET) when ``[controller]`` is
        not a sliding-mode one; an entry that gives any of them gives its whole surface."""
        table = data.get("controllers") if isinstance(data, dict) else None
        base = data.get("controller") if isinstance(data, dict) else None
        base_sliding = isinstance(base, dict) and base.get("type") in SLIDING_TYPES
        if isinstance(table, dict):
            filled = {}
            for name, entry in table.items():
                if isinstance(entry, dict):
                    given = entry.get("type", name)
                    if given != name:
                        _refuse(f"controllers.{name}.type", f"'{name}' (the table's name) or "
                                "nothing", given)
                    entry = {**entry, "type": name}
                    keys = ("period", "anti_windup")
                    own_surface = any(k in entry for k in SURFACE_DEFINING)
                    if name in SLIDING_TYPES and not own_surface:
                        if base_sliding:
                            keys = SURFACE_KEYS
                        else:
                            entry = {**SLIDING_PRESET,
                                     **(AFSMC_PRESET if name == "afsmc" else {}), **entry}
                    if isinstance(base, dict):
                        entry = {**{k: base[k] for k in keys if k in base}, **entry}
                filled[name] = entry
            data = {**data, "controllers": filled}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        steps = self.duration / self.dt
        if steps < 1 or abs(steps - round(steps)) > 1e-9 * steps:
            _refuse("duration", f"a whole number (>= 1) of steps dt = {self.dt} s", self.duration)
        if self.window is not None and not (self.window[0] + self.dt <= self.window[1]
                                            <= self.duration):
            _refuse("window", f"[t0, t1] with t0 + dt <= t1 <= duration ({self.duration} s)",
                    list(self.window))
        if self.plant.design_point == "trim" and self.plant.model not in ("nonlinear",
                                                                           "surge"):
            _refuse("plant.design_point", "\"origin\" with the linear plant (a trim is an "
                    "equilibrium of the nonlinear plant's buoyancy and fin lift)", "trim")
        if self.plant.model == "surge" and (
                self.disturbance.waves.Hs > 0 or self.disturbance.heave_force_amp != 0.0
                or self.disturbance.pitch_moment_amp != 0.0):
            _refuse("disturbance", "constant loads and a vertical current only with the "
                    "surge plant (waves and sinusoidal loads are not modelled on it)",
                    "waves or a sinusoidal load")
        if self.plant.model == "6dof" and self.plant.heading is not None:
            ratio = self.plant.heading.period / self.dt
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                _refuse("plant.heading.period", f"a whole multiple of dt ({self.dt} s): the "
                        "heading autopilot is called at a step", self.plant.heading.period)
        if self.plant.model == "6dof":
            for key, bad in (("uncertainty.coefficient_pct", self.uncertainty.coefficient_pct),
                             ("uncertainty.paper", self.uncertainty.paper),
                             ("plant.coefficients", self.plant.coefficients)):
                if bad:
                    _refuse(key, "none with the 6-DOF plant (its coefficients are the 6-DOF "
                            "set's; change them in a copy of that file)", bad)
            if self.disturbance.waves.Hs > 0 or self.disturbance.heave_force_amp != 0.0 \
                    or self.disturbance.pitch_moment_amp != 0.0:
                _refuse("disturbance", "constant loads and a vertical current only with the "
                        "6-DOF plant (waves and sinusoidal loads are not modelled on it)",
                        "waves or a sinusoidal load")
        if self.uncertainty.paper and self.plant.model != "linear":
            _refuse("uncertainty.paper", "false with the nonlinear plant (eq. 5 is the linear "
                    "plant's uncertainty)", True)
        tables = [("controller", self.controller)] + [
            (f"controllers.{name}", c) for name, c in self.controllers.items()]
        for key, c in tables:
            ratio = c.period / self.dt
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                _refuse(f"{key}.period", f"a whole multiple of dt ({self.dt} s)", c.period)
            if c.period > self.duration:
                _refuse(f"{key}.period", f"at most the duration ({self.duration} s)", c.period)
        for ch in ("w", "q", "theta", "z"):
            rate = getattr(self.sensors, ch).rate_hz
            if rate * self.dt > 1.0 + 1e-9 or 0 < rate * self.duration < 1.0:
                _refuse(f"sensors.{ch}.rate_hz", f"0 (every step) or between one sample per "
                        f"run (1/duration = {1 / self.duration:g} Hz) and the integration rate "
                        f"(1/dt = {1 / self.dt:g} Hz)", rate)
        self._navigation_consistent()
        sea = SimOptions(**self.boundaries.given()).for_plant(
            LinearModel if self.plant.model == "linear" else NonlinearModel)
        z0 = self.plant.initial.z
        if sea.on_contact == "stop" and not sea.surface_z <= z0 <= sea.seabed_z:
            where = ("below the surface by at least the hull's radius" if z0 < sea.surface_z
                     else "above the seabed by at least the hull's radius")
            _refuse("plant.initial.z", f"a depth {where} ({sea.surface_z} m <= z <= "
                    f"{sea.seabed_z} m; [boundaries] surface = false for depths relative to "
                    "an operating depth, on_contact = \"fly_on\" to count and fly on)", z0)
        m = self.mission
        first = {"steps": ("times", lambda: max(m.times)), "ramp": ("t0", lambda: m.t0),
                 "yoyo": ("t_start", lambda: m.t_start)}.get(m.type)
        if first is not None and first[1]() > self.duration:
            _refuse(f"mission.{first[0]}", f"times within the run (<= duration, "
                    f"{self.duration} s)", getattr(m, first[0]))
        return self

    def navigation_keys(self) -> list[str]:
        """The keys that need the navigation layer (afsmc.sim.navigation): an estimator,
        faults, offset-free flight, or sensors with navigation features. Empty: the run
        flies today's kernel, bit for bit."""
        if self.estimator.type == "truth":          # true state: sensors are not read
            return [f"faults.{name}" for name, f in self.faults.items()
                    if f.kind in ("fin_jam", "fin_offset")]
        keys = self.sensors.navigation_keys()
        if self.estimator.type != "none":
            keys.insert(0, "estimator.type")
        keys += [f"faults.{name}" for name in self.faults]
        return keys

    def _navigation_consistent(self):
        """The rules across tables of the navigation layer (sensors, estimator, faults)."""
        nav = self.navigation_keys()
        if not self.sensors.dvl and self.estimator.type == "none":
            _refuse("sensors.dvl", "true with estimator type \"none\" (a law needs w: without "
                    "a DVL an estimator gives it from depth and pitch; [estimator] type = "
                    "\"kalman\")", False)
        if math.isfinite(self.sensors.dvl_max_altitude) and \
                self.boundaries.seabed_depth in (None, math.inf) and \
                self.mission.type != "seabed":
            _refuse("sensors.dvl_max_altitude", "inf without a seabed (a bottom-lock range "
                    "needs a bottom: [boundaries] seabed_depth or a seabed mission; "
                    "sensors.dvl = false for a vehicle that never has bottom lock)",
                    self.sensors.dvl_max_altitude)
        est = self.estimator
        if est.tau is not None:
            periods = [self.controller.period] + [c.period for c in self.controllers.values()]
            if not est.tau > 2 * max(periods):
                _refuse("estimator.tau", f"more than two controller periods (2 x "
                        f"{max(periods)} s): the filter's Euler step is then stable", est.tau)
        if len(self.faults) > MAX_FAULTS:
            _refuse("faults", f"at most {MAX_FAULTS} faults", dict(self.faults))
        for name, f in self.faults.items():
            if not FAULT_NAME.fullmatch(name):
                _refuse(f"faults.{name}", "a name of letters, digits and _, not starting with "
                        "a digit (the key a campaign factor names: faults.NAME.start)", name)
            if f.start >= self.duration:
                _refuse(f"faults.{name}.start", f"a time within the run (< duration, "
                        f"{self.duration} s)", f.start)
            if f.kind == "delay":
                why = check_delay(f.value, self.dt)
                if why is not None:
                    _refuse(f"faults.{name}.value", why, f.value)
        if not nav:
            for name in self.log_columns or ():
                if name in NAV_LOG_COLUMNS:
                    _refuse("log_columns", f"columns of this run ({name} is a column of the "
                            "navigation layer: an estimator, faults or sensor features)",
                            name)

