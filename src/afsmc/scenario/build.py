"""From a validated scenario to objects, a run, and its files."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control import AFSMC, SMC, AfsmcGains
from ..design import (RegularForm, SMCDesign, augment_with_integral, regular_form,
                      sliding_surface, smc_design)
from ..errors import DesignError, InputError
from ..models import (Disturbance, LinearModel, NonlinearModel, WaveField, linear_model,
                      no_uncertainty, paper_uncertainty)
from ..params import VehicleParams, available_parameter_sets, load_vehicle_params
from ..sim import Fins, Mission, Sensor, Sensors, SimResult, simulate
from ..sim.simulate import check_log_memory
from .load import load_scenario
from .schema import ScenarioSpec


@dataclass(frozen=True)
class Scenario:
    """A validated scenario and everything built from it."""

    spec: ScenarioSpec
    folder: Path
    source: str

    @classmethod
    def load(cls, name_or_path) -> "Scenario":
        spec, folder = load_scenario(name_or_path)
        return cls(spec, folder, str(name_or_path))

    # -- plant -----------------------------------------------------------------------
    def base_vehicle(self) -> VehicleParams:
        """The parameter set as named (a shipped name, or a .toml path relative to the file)."""
        p = self.spec.plant.parameters
        where = p if p in available_parameter_sets() else self.folder / p
        try:
            return load_vehicle_params(where)
        except InputError as exc:
            if exc.key != "<file>" or exc.source != str(where):
                raise                           # a mistake inside the parameter file: names it
            raise InputError(self.source, "plant.parameters", exc.expected,
                             f"{p!r}: {exc.found}") from None

    def vehicle(self) -> VehicleParams:
        """The plant's parameters: the set with ``uncertainty.coefficient_pct`` applied."""
        base = self.base_vehicle()
        pct = self.spec.uncertainty.coefficient_pct
        for name in pct:
            if getattr(base, name) == 0.0 and pct[name] != 0.0:
                raise InputError(self.source, f"uncertainty.coefficient_pct.{name}",
                                 f"a coefficient that is not 0 in '{base.name}' (a percentage of "
                                 "0 changes nothing)", f"{name} = 0.0")
        changes = {k: getattr(base, k) * (1 + v / 100) for k, v in pct.items()}
        if "mass" in pct and "weight" not in pct:        # W = m g: the weight follows the mass
            changes["weight"] = base.weight * (1 + pct["mass"] / 100)
        try:
            return base.replace(**changes)
        except InputError as exc:
            name = exc.key.rsplit(".", 1)[-1]
            key = "uncertainty.coefficient_pct" + (f".{name}" if name in pct else "")
            raise InputError(self.source, key, f"{exc.expected} (in {exc.key}, after the change)",
                             exc.found) from None

    def design_model(self) -> LinearModel:
        """The nominal linear model the controller is designed on (no coefficient change)."""
        return linear_model(self.base_vehicle(), self.spec.plant.speed)

    def plant(self) -> LinearModel | NonlinearModel:
        params, U = self.vehicle(), self.spec.plant.speed
        return linear_model(params, U) if self.spec.plant.model == "linear" else \
            NonlinearModel(params, U)

    # -- controller ------------------------------------------------------------------
    def regular_form(self) -> RegularForm:
        """Eqs. (6)-(7) for the design model (augmented with the depth integral if asked)."""
        c = self.spec.controller
        model = self.design_model()
        A, B = model.A, model.B
        if c.integral_action:
            A, B = augment_with_integral(A, B)
        return regular_form(A, B, c.transform)

    def design(self) -> SMCDesign:
        """The SMC design of eqs. (6)-(15); an impossible one is refused naming the key."""
        c = self.spec.controller
        try:
            rf = self.regular_form()
        except DesignError as exc:
            raise InputError(self.source, "controller.transform", "a transform that puts the "
                             "design model in regular form (eqs. 6-7)", str(exc)) from None
        key = "controller.C1" if c.C1 is not None else "controller.poles"
        try:
            surface = (sliding_surface(rf, C1=np.array(c.C1)) if c.C1 is not None
                       else sliding_surface(rf, poles=c.poles))
        except (DesignError, ValueError) as exc:
            raise InputError(self.source, key, "a sliding surface (eq. 9) whose sliding-mode "
                             "poles are all in the open left half-plane", str(exc)) from None
        try:
            return smc_design(rf, surface, c.K_star, c.Q, c.rho, c.sigma, c.r_D2)
        except DesignError as exc:
            raise InputError(self.source, "controller", "a feasible SMC design (eqs. 10-15)",
                             str(exc)) from None

    def controller(self, design: SMCDesign | None = None):
        c = self.spec.controller
        design = design or self.design()
        limit = math.radians(self.spec.fins.max_deg) if c.anti_windup else math.inf
        if c.type == "smc":
            return SMC(design, c.period, u_limit=limit)
        return AFSMC(design, c.period, AfsmcGains(**c.afsmc.model_dump(), u_limit=limit))

    # -- environment -----------------------------------------------------------------
    # The spec tables use the field names of the core dataclasses: build them by keyword.
    def fins(self) -> Fins:
        return Fins(**self.spec.fins.model_dump())

    def sensors(self) -> Sensors:
        s = self.spec.sensors
        return Sensors(**{ch: Sensor(**getattr(s, ch).model_dump())
                          for ch in ("w", "q", "theta", "z")})

    def disturbance(self) -> Disturbance:
        d = self.spec.disturbance
        return Disturbance(**d.model_dump(exclude={"waves"}),
                           waves=WaveField(**d.waves.model_dump()))

    def mission(self) -> Mission:
        try:
            return self._mission()
        except InputError as exc:
            if exc.key == "<file>":                        # the profile CSV cannot be read
                raise InputError(self.source, "mission.profile_csv", exc.expected,
                                 f"{exc.found} ({exc.source})") from None
            if exc.source != "<mission>":
                raise
            raise InputError(self.source, f"mission.{exc.key}", exc.expected, exc.found) from None

    def _mission(self) -> Mission:
        m = self.spec.mission
        lim = {"max_rate": m.max_rate, "max_accel": m.max_accel}
        if m.type == "constant":
            return Mission.constant(m.depth, **lim)
        if m.type == "steps":
            return Mission.steps(m.times, m.depths, **lim)
        if m.type == "ramp":
            return Mission.ramp(m.z0, m.z1, m.t0, m.t1, **lim)
        if m.type == "yoyo":
            return Mission.yoyo(m.top, m.bottom, m.vertical_speed, m.cycles, m.t_start, **lim)
        return Mission.seabed_csv(self.folder / m.profile_csv, m.altitude,
                                  lookahead_s=m.lookahead_s, **lim)

    def check(self) -> None:
        """Build every part of the run (plant, design, controller, fins, sensors, disturbance,
        mission) and check that its log fits in memory, so that a mistake is reported before
        anything runs or is written. Raises InputError naming this file and the key."""
        self.plant()
        self.controller()
        self.fins()
        self.sensors()
        self.disturbance()
        self.mission()
        self._check_log()

    def _check_log(self) -> None:
        s = self.spec
        check_log_memory(1, int(round(s.duration / s.dt)), s.log_every, self.source,
                         "duration / log_every", "shorten the duration or set log_every = k "
                         "in the file (keep every k-th sample)")

    def run(self, log: bool = True) -> SimResult:
        """Simulate the scenario; every random draw comes from ``seed`` alone."""
        s = self.spec
        if log:
            self._check_log()
        unc = paper_uncertainty() if s.uncertainty.paper else no_uncertainty()
        window = s.window if s.window is not None else (0.0, None)
        return simulate(self.plant(), self.controller(), np.array(s.plant.initial.vector()),
                        0.0, unc, disturbance=self.disturbance(), fins=self.fins(),
                        sensors=self.sensors(), mission=self.mission(), seeds=[s.seed],
                        t_end=s.duration, dt=s.dt, log=log, log_every=s.log_every,
                        window=window, max_pitch_deg=s.max_pitch_deg)
