"""From a validated scenario to objects, a run, and its files."""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pydantic import TypeAdapter

from ..control import Controller
from ..design import NoTrimError, RegularForm, SMCDesign, Trim, linearize, trim
from ..design.trim import MAX_TRIM_ANGLE
from ..errors import InputError, parse_toml, read_text_file
from ..models import (Disturbance, LinearModel, NonlinearModel, OperatingPoint, SixDofModel,
                      SurgeModel, WaveField, linear_model, no_uncertainty, paper_uncertainty,
                      sixdof_trim)
from ..params import (SixDofParams, VehicleParams, available_parameter_sets,
                      available_sixdof_sets, load_sixdof_params, load_vehicle_params)
from ..sim import Fins, Mission, Sensor, Sensors, SimOptions, SimResult, simulate
from ..design.kalman import KalmanNoise
from ..errors import DesignError
from ..estimators import Estimator
from ..sim.navigation import NAV_LOG_COLUMNS, Fault
from ..control.contract import INFO_SIZE
from ..sim.closed_loop import L_NAV, LOG_COLUMNS
from ..sim.options import LOG_DTYPES
from ..sim.missions import MISSION_SEABED
from ..sim.simulate import check_log_memory, check_start_in_water
from ..sim.sixdof_plant import HeadingPlan
from ..sim.surge_plant import command as surge_command, operating_speed
from ..design.surge_trim import steady_speed
from .controller_specs import (AFSMC_PRESET, CONTROLLER_TYPES, SLIDING_PRESET, SLIDING_TYPES,
                               BuildContext, ControllerSpec, SlidingSpec)
from .estimator_specs import (ESTIMATOR_TYPES, ESTIMATORS, NO_ESTIMATOR, NOISE_KEYS,
                              SETTING_KEYS,
                              EstimatorContext, estimator_keys, filter_noise)
from .gains import Gains, apply_gains
from .load import load_scenario, scenario_path, validate_scenario
from .schema import ScenarioSpec


class FeasibilityWarning(UserWarning):
    """The scenario asks for more fin or pitch than the vehicle's trim allows (the run still
    flies: :meth:`Scenario.feasibility_warnings`)."""


#: The columns every logged run keeps when a scenario names ``log_columns``: the ones afsmc's
#: figures, metrics and checks read (with the sliding variable s of a controller that has one).
ALWAYS_LOGGED = ("t", "z", "z_ref", "theta", "u_cmd", "u_fin")



def _flight(rate: float) -> str:
    """A steady flight in words: "holding depth", "diving at 0.50 m/s", ..."""
    if rate == 0:
        return "holding depth"
    return f"{'climbing' if rate > 0 else 'diving'} at {abs(rate):.2f} m/s"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario and everything built from it.

    Build one with :meth:`load` (a shipped scenario or a file, optionally with a gains
    overlay) or :meth:`from_dict` (a parsed document); each method builds one part of the run
    (plant, controllers, fins, sensors, disturbance, mission, options) from the spec, and
    :meth:`run` flies it.

    Parameters
    ----------
    spec : ScenarioSpec
        The validated scenario file (:mod:`afsmc.scenario.schema`).
    folder : pathlib.Path
        The folder that the file's relative paths (``plant.parameters``,
        ``mission.profile_csv``) refer to: the scenario file's own.
    source : str
        The name of the scenario in error messages: the name or path it was loaded from
        (with the gains overlay, if any).
    """

    spec: ScenarioSpec
    folder: Path
    source: str

    @classmethod
    def load(cls, name_or_path, gains: Gains | None = None,
             plant: dict | None = None) -> "Scenario":
        """A shipped scenario by name or a file; ``gains``: an overlay laid over it
        (:mod:`afsmc.scenario.gains`); ``plant``: ``[plant]`` keys laid over it (another
        vehicle: ``{"parameters": "npsauv2", "speed": 1.634}``).

        Parameters
        ----------
        name_or_path : str or pathlib.Path
            The name of a shipped scenario (:func:`afsmc.scenario.shipped_scenarios`) or the
            path of a scenario TOML file.
        gains : Gains or None
            A gains overlay (:func:`afsmc.scenario.load_gains`) laid over the document before
            it is validated (:func:`afsmc.scenario.apply_gains`); None: the file as it is.
        plant : dict or None
            Keys of ``[plant]`` (``parameters``, ``speed``, ...) that replace the file's,
            validated with the rest; a relative ``parameters`` path is read from the current
            folder. None: the file's.

        Returns
        -------
        Scenario
            The validated scenario; its ``folder`` is the file's folder and its ``source``
            the name or path given (followed by "with gains FILE" with an overlay, and by
            "with plant.KEY = VALUE" for each ``plant`` key).

        Raises
        ------
        InputError
            If the file does not exist, cannot be read or parsed, or is not a valid scenario
            (with the overlay), naming the file and the key.
        """
        if gains is None and not plant:
            spec, folder = load_scenario(name_or_path)
            return cls(spec, folder, str(name_or_path))
        path = scenario_path(name_or_path)
        raw = parse_toml(read_text_file(path), str(path))
        source = str(name_or_path)
        if gains is not None:
            raw = apply_gains(raw, gains)
            source += f" with gains {gains.source}"
        if plant:
            table = raw.get("plant", {})
            table = dict(table) if isinstance(table, dict) else {}
            for key, value in plant.items():
                if key == "parameters" and str(value) not in available_parameter_sets():
                    value = str(Path(value).resolve())     # from the current folder
                table[key] = value
                source += f" with plant.{key} = {value}"
            raw = {**raw, "plant": table}
        return cls(validate_scenario(raw, source), path.parent, source)

    @classmethod
    def from_dict(cls, raw: dict, folder, source: str) -> "Scenario":
        """A scenario from a parsed TOML document; relative paths refer to ``folder``;
        ``source`` names it in error messages.

        Parameters
        ----------
        raw : dict
            The parsed scenario document (TOML tables as dicts), validated here.
        folder : str or pathlib.Path
            The folder that the document's relative paths (``plant.parameters``,
            ``mission.profile_csv``) refer to.
        source : str
            The name of the document in error messages (a file name, or e.g. ``"<argument>"``).

        Returns
        -------
        Scenario
            The validated scenario.

        Raises
        ------
        InputError
            If ``raw`` is not a valid scenario, naming ``source`` and the key.
        """
        return cls(validate_scenario(raw, source), Path(folder), source)

    # -- plant -----------------------------------------------------------------------
    def base_vehicle(self) -> VehicleParams:
        """The parameter set as named (a shipped name, or a .toml path relative to the file).

        Returns
        -------
        VehicleParams
            The parameter set ``plant.parameters`` names, with the values of
            ``[plant.coefficients]`` laid over it (their sources say "changed by the
            user"); no ``uncertainty.coefficient_pct`` change: :meth:`vehicle` applies those.

        Raises
        ------
        InputError
            If the set is neither a shipped name nor a readable parameter file (naming this
            scenario and ``plant.parameters``), a value inside the parameter file is refused
            (naming that file and its key), or a ``[plant.coefficients]`` value makes the set
            invalid (naming ``plant.coefficients.NAME``).
        """
        p = self.spec.plant.parameters
        where = p if p in available_parameter_sets() else self.folder / p
        try:
            params = load_vehicle_params(where)
        except InputError as exc:
            if exc.key != "<file>" or exc.source != str(where):
                raise                           # a mistake inside the parameter file: names it
            raise InputError(self.source, "plant.parameters", exc.expected,
                             f"{p!r}: {exc.found}") from None
        return self._with_coefficients(params)

    def vehicle_name(self) -> str:
        """The name of the vehicle flown, as results name it.

        Returns
        -------
        str
            The parameter set's ``name`` (``"remus100_fossen"``), followed by " (changed)"
            when ``[plant.coefficients]`` changes it (the campaign table's ``vehicle``
            column).
        """
        name = self.base_vehicle().name
        return f"{name} (changed)" if self.spec.plant.coefficients else name

    def _with_coefficients(self, params: VehicleParams) -> VehicleParams:
        """``params`` with ``[plant.coefficients]`` laid over it (validated like a file: a
        value of the wrong sign is refused naming ``plant.coefficients.NAME``)."""
        given = self.spec.plant.coefficients
        if not given:
            return params
        changes = dict(given)
        if "mass" in given and "weight" not in given:    # W = m g: the weight follows the mass
            changes["weight"] = params.weight * given["mass"] / params.mass
        try:
            return params.replace(**changes)
        except InputError as exc:
            name = exc.key.rsplit(".", 1)[-1]
            key = "plant.coefficients" + (f".{name}" if name in given else "")
            raise InputError(self.source, key, f"{exc.expected} (in {exc.key} of "
                             f"'{params.name}', after the change)", exc.found) from None

    def vehicle(self) -> VehicleParams:
        """The plant's parameters: the set with ``uncertainty.coefficient_pct`` applied.

        Returns
        -------
        VehicleParams
            :meth:`base_vehicle` with each named coefficient multiplied by (1 + pct / 100);
            a change of ``mass`` changes ``weight`` (W = m g) in proportion unless ``weight``
            is named too.

        Raises
        ------
        InputError
            Naming ``uncertainty.coefficient_pct``: a percentage of a coefficient that is 0 in
            the set, or a change that makes the parameter set invalid.
        """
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
        """The nominal linear model the controllers are designed on (``[plant.coefficients]``
        included, no ``uncertainty.coefficient_pct`` change):
        eq. (4) about the origin, or the nonlinear plant linearised about its level-flight
        trim (``plant.design_point = "trim"``).

        Returns
        -------
        LinearModel
            The model of :meth:`base_vehicle` at :meth:`design_speed` (m/s): ``linear_model``
            (operating point at the origin), or ``linearize`` about :meth:`design_trim`.

        Raises
        ------
        InputError
            If the parameter set cannot be read, or (``"trim"``) it has no trim within the
            fin and pitch limits (naming ``plant.design_point``).
        """
        if self.spec.plant.design_point == "trim":
            return linearize(self.base_vehicle(), self.design_trim())
        return linear_model(self.base_vehicle(), self.design_speed())

    def surge_model(self, params: VehicleParams | None = None) -> SurgeModel:
        """The surge plant of ``params`` (default :meth:`vehicle`) at ``plant.speed`` and
        ``plant.rpm`` (``plant.model = "surge"``).

        Parameters
        ----------
        params : VehicleParams, optional

        Returns
        -------
        SurgeModel

        Raises
        ------
        InputError
            Naming ``plant.model`` for a set without surge data (the message names the
            missing coefficient, ``surge.X_uu``), ``plant.rpm`` for an rpm given to a set
            without a propeller model.
        """
        params = self.vehicle() if params is None else params
        try:
            nominal = SurgeModel(self.base_vehicle(), self.spec.plant.speed, self.spec.plant.rpm)
            if params == nominal.params:
                return nominal
            # the command is the nominal set's (its level trim at plant.speed unless plant.rpm
            # is given), whatever the coefficients flown: a case of a campaign then gets the
            # same command alone as in any batch (afsmc.sim.surge_plant.row_speed)
            rpm, thrust = surge_command(nominal)
            prop = nominal.has_propeller
            return SurgeModel(params, self.spec.plant.speed, rpm if prop else None,
                              None if prop else thrust)
        except InputError as exc:
            key = "plant.rpm" if exc.key == "rpm" else "plant.model"
            raise InputError(self.source, key, f"{exc.expected} (in '{params.name}': "
                             f"{exc.key})", exc.found) from None

    def design_speed(self) -> float:
        """The speed (m/s) the controllers are designed at: ``plant.speed``; on the surge plant
        the level-flight speed of its propeller command (``plant.speed`` for the default
        command, the steady speed of ``plant.rpm`` otherwise: afsmc.sim.surge_plant.
        operating_speed).

        Returns
        -------
        float
        """
        if self.spec.plant.model == "surge":
            return operating_speed(self.surge_model(self.base_vehicle()))
        return self.spec.plant.speed

    def _trim(self, params: VehicleParams, climb_rate: float = 0.0) -> Trim:
        """The trim of ``params`` at the scenario's design speed, constant loads and current,
        checked against its fin and pitch limits."""
        s, d = self.spec, self.spec.disturbance
        return trim(params, self.design_speed(), climb_rate=climb_rate,
                    loads=(d.heave_force, d.pitch_moment), current=d.vertical_current,
                    fin_limit=math.radians(s.fins.max_deg),
                    pitch_limit=math.radians(s.max_pitch_deg))

    def design_trim(self) -> Trim:
        """The level-flight trim of the nominal parameter set the design is taken about.

        Returns
        -------
        Trim
            The equilibrium of :meth:`base_vehicle` holding depth at ``plant.speed`` (m/s)
            under the constant loads ``disturbance.heave_force`` (N), ``pitch_moment`` (N m)
            and ``vertical_current`` (m/s), within ``fins.max_deg`` and ``max_pitch_deg``.

        Raises
        ------
        InputError
            Naming ``plant.design_point``, if there is no such trim.
        """
        try:
            return self._trim(self.base_vehicle())
        except InputError as exc:
            raise InputError(self.source, "plant.design_point", "\"origin\", or a speed with a "
                             f"trim: {exc.expected}", exc.found) from None

    def operating_point(self) -> OperatingPoint:
        """Where the controllers' design model is taken about (their feed-forward): the
        design model's operating point.

        Returns
        -------
        OperatingPoint
            (w, theta, fin) of :meth:`design_model` (m/s, rad, rad): all zero about the
            origin, the trim's about ``"trim"``.
        """
        return self.design_model().operating_point

    def feasibility(self) -> list[Trim | str]:
        """The trims this run needs of its plant (coefficient changes applied; nonlinear plant
        only, the linear plant has no trim): level flight, and the steepest dive and climb
        its reference commands (:meth:`afsmc.sim.Mission.steady_rates`). A flight with no
        trim at all is given as a sentence instead.

        Returns
        -------
        list of Trim or str
            Holding depth, then the steepest dive and the steepest climb (when the mission
            has them), each a :class:`afsmc.design.Trim` at ``plant.speed`` (m/s) checked
            against ``fins.max_deg`` and ``max_pitch_deg``, or a sentence saying that flight
            has no trim with |pitch| and |fin| <= ``MAX_TRIM_ANGLE`` (60 deg). Empty for
            the linear plant.
        """
        if self.spec.plant.model == "surge":
            return self._surge_feasibility()
        if self.spec.plant.model != "nonlinear":
            return []
        params = self.vehicle()
        out: list[Trim | str] = []
        for rate in self._flight_rates():
            try:
                out.append(self._trim(params, rate))
            except NoTrimError as exc:
                out.append(f"{_flight(rate)} at {self.spec.plant.speed:g} m/s has no trim with "
                           f"|pitch| and |fin| <= {math.degrees(MAX_TRIM_ANGLE):g} deg "
                           f"({exc.found})")
        return out

    def _flight_rates(self) -> list[float]:
        """The climb rates (m/s, up positive) :meth:`feasibility` trims: level flight, then
        the mission's steepest dive and climb when it has them."""
        dive, climb = self.mission().steady_rates(self.spec.plant.speed,
                                                  self.spec.plant.initial.z)
        return [0.0] + ([-dive] if dive > 0 else []) + ([climb] if climb > 0 else [])

    def _surge_feasibility(self) -> list[Trim | str]:
        """:meth:`feasibility` on the surge plant: each flight at the steady speed of the
        fixed propeller command (afsmc.design.steady_speed), not at ``plant.speed``."""
        s, d = self.spec, self.spec.disturbance
        model = self.surge_model()
        rpm, T = surge_command(model)
        cmd = dict(rpm=rpm) if model.has_propeller else dict(thrust=T)
        out: list[Trim | str] = []
        for rate in self._flight_rates():
            try:
                out.append(steady_speed(model.params, climb_rate=rate, guess=model.U,
                                        loads=(d.heave_force, d.pitch_moment),
                                        current=d.vertical_current,
                                        fin_limit=math.radians(s.fins.max_deg),
                                        pitch_limit=math.radians(s.max_pitch_deg), **cmd).trim)
            except NoTrimError as exc:
                out.append(f"{_flight(rate)} at the fixed propeller command has no steady "
                           f"flight ({exc.found})")
        return out

    def feasibility_warnings(self) -> list[str]:
        """One line per trim of :meth:`feasibility` that needs more fin or pitch than the
        scenario allows (``fins.max_deg``, ``max_pitch_deg``), e.g. "holding depth at 1 m/s
        needs -17.0 deg of fin; the limit is 15 deg".

        Returns
        -------
        list of str
            The sentences (a trim's :meth:`afsmc.design.Trim.problems`, or the sentence of a
            flight with no trim); empty when every trim is within the limits, and for the
            linear plant.
        """
        lines = []
        for t in self.feasibility():
            lines += [t] if isinstance(t, str) else t.problems()
        return lines

    def plant(self) -> LinearModel | NonlinearModel | SixDofModel | SurgeModel:
        """The plant the run flies: ``plant.model`` of :meth:`vehicle` at ``plant.speed``.

        Returns
        -------
        LinearModel, NonlinearModel or SixDofModel
            Eq. (4) (``"linear"``) or the nonlinear model (``"nonlinear"``) of the parameter
            set with ``uncertainty.coefficient_pct`` applied, at the surge speed (m/s); or
            (``"6dof"``) the 6-DOF vehicle of :meth:`sixdof_vehicle` at that speed and
            ``plant.rpm``; or (``"surge"``) :meth:`surge_model`.
        """
        params, U = self.vehicle(), self.spec.plant.speed
        if self.spec.plant.model == "surge":
            return self.surge_model(params)
        if self.spec.plant.model == "6dof":
            model = SixDofModel(self.sixdof_vehicle(), U, self.spec.plant.rpm)
            try:
                sixdof_trim(model.params, U)          # the run starts from this trim
            except InputError as exc:
                raise InputError(self.source, "plant.speed", f"{exc.expected} (the 6-DOF "
                                 "plant starts from its level trim at plant.speed)",
                                 exc.found) from None
            return model
        return linear_model(params, U) if self.spec.plant.model == "linear" else \
            NonlinearModel(params, U)

    def sixdof_vehicle(self) -> SixDofParams:
        """The 6-DOF parameter set of a ``plant.model = "6dof"`` run: ``plant.sixdof_parameters``
        (a shipped 6-DOF set's name or a path relative to the file), by default the 6-DOF set
        of the name ``plant.parameters``.

        Returns
        -------
        SixDofParams

        Raises
        ------
        InputError
            Naming ``plant.sixdof_parameters`` (or ``plant.parameters``) when there is no such
            set or file, or the file is not valid.
        """
        given = self.spec.plant.sixdof_parameters
        name = given if given is not None else self.spec.plant.parameters
        key = "plant.sixdof_parameters" if given is not None else "plant.parameters"
        if name in available_sixdof_sets():
            return load_sixdof_params(name)
        path = self.folder / name
        if given is None or not path.is_file():
            raise InputError(self.source, key, "the name of a 6-DOF parameter set ("
                             f"{', '.join(available_sixdof_sets())}) or, in "
                             "plant.sixdof_parameters, a 6-DOF TOML file", repr(name))
        return load_sixdof_params(path)

    def heading_plan(self) -> HeadingPlan | None:
        """The 6-DOF plant's heading plan (``[plant.heading]``; heading 0 when the table is
        left out), None for the other plants.

        Returns
        -------
        HeadingPlan or None
        """
        if self.spec.plant.model != "6dof":
            return None
        h = self.spec.plant.heading
        if h is None:
            return HeadingPlan()
        if h.type == "lawnmower":
            return HeadingPlan.lawnmower(h.leg_time, h.legs, h.first_deg, h.turn_deg,
                                         period=h.period)
        return HeadingPlan.steps(h.times, h.headings_deg, period=h.period)

    # -- controller ------------------------------------------------------------------
    def _sliding_spec(self):
        c = self.spec.controller
        if not isinstance(c, SlidingSpec):
            raise InputError(self.source, "controller.type", "a sliding-mode controller (" +
                             ", ".join(SLIDING_TYPES) + ") for a sliding-mode design", c.type)
        return c

    def regular_form(self) -> RegularForm:
        """Eqs. (6)-(7) for the design model (augmented with the depth integral if asked);
        sliding-mode controllers only.

        Returns
        -------
        RegularForm
            The regular form of :meth:`design_model` under the ``[controller]`` table's
            transform (and ``integral_action``).

        Raises
        ------
        InputError
            Naming ``controller.type``, if ``[controller]`` is not a sliding-mode controller.
        """
        return self._sliding_spec().regular_form(self.design_model())

    def design(self) -> SMCDesign:
        """The SMC design of eqs. (6)-(15) of a sliding-mode ``[controller]``; an impossible
        one is refused naming the key.

        Returns
        -------
        SMCDesign
            The surface, K, H, L, K*, P and the robust gains of ``[controller]`` on
            :meth:`design_model`.

        Raises
        ------
        InputError
            Naming ``controller.type`` if ``[controller]`` is not a sliding-mode controller,
            or the key of ``[controller]`` that makes the design impossible.
        """
        return self._sliding_spec().design(self.design_model(), self.source, "controller")

    def build_context(self) -> BuildContext:
        """What this scenario's controller tables need to build their laws.

        Returns
        -------
        BuildContext
            The file, the fin limit and :meth:`design_model`.
        """
        return BuildContext(self.source, self.spec.fins.max_deg, self.design_model)

    def controller(self) -> Controller:
        """The controller of the ``[controller]`` table.

        Returns
        -------
        Controller
            The law ``[controller]`` describes, built (designed, for the sliding-mode types)
            on :meth:`build_context`.

        Raises
        ------
        InputError
            Naming the key of ``[controller]`` whose value cannot be built.
        """
        return self.spec.controller.build(self.build_context(), "controller")

    def _named_spec(self, name: str):
        """(spec, key, where, defaulted) of :meth:`controller_named`: ``defaulted`` when the
        table is not in the file (a preset or the ``[controller]`` surface)."""
        if name not in CONTROLLER_TYPES:
            raise InputError("--controllers", "", "names from " + ", ".join(CONTROLLER_TYPES),
                             repr(name))
        if name in self.spec.controllers:
            table = self.spec.controllers[name]
            where = f"[controllers.{name}]" + (f" on preset {table.preset_name}"
                                                if table.preset_name else "")
            return table, f"controllers.{name}", where, False
        base = self.spec.controller
        if base.type == name:
            return base, "controller", "[controller]", False
        common = {"type": name, "period": base.period, "anti_windup": base.anti_windup}
        if name in SLIDING_TYPES:
            if isinstance(base, SlidingSpec):
                keys, where = {**base.surface_keys(), **common}, \
                    "[controller] surface, type defaults"
            else:
                keys = {**SLIDING_PRESET, **(AFSMC_PRESET if name == "afsmc" else {}), **common}
                where = "sliding-mode preset"
        else:
            keys, where = common, "preset"
        spec = TypeAdapter(ControllerSpec).validate_python(keys)
        if spec.preset_name:
            where = f"preset {spec.preset_name}"
        return spec, f"controllers.{name}", where, True

    def controller_table(self, name: str) -> tuple[dict, str]:
        """The controller table :meth:`controller_named` flies for ``name`` (as a
        ``[controllers.NAME]`` entry would give it: keys left to a preset stay out) and where
        its gains come from.

        Parameters
        ----------
        name : str
            A controller type (``afsmc.scenario.controller_specs.CONTROLLER_TYPES``).

        Returns
        -------
        table : dict
            The table's keys and values (None values left out), with ``type``.
        where : str
            Where its gains come from, as :meth:`controller_named` gives it (e.g.
            ``"[controllers.afsmc]"``, ``"[controller]"``, ``"preset ..."``).

        Raises
        ------
        InputError
            If ``name`` is not a controller type (naming ``--controllers``).
        """
        spec, _, where, _ = self._named_spec(name)
        return spec.model_dump(exclude_none=True), where

    def controller_named(self, name: str) -> tuple[Controller, str]:
        """The controller of type ``name`` for a comparison, and where its gains come from:
        ``[controllers.NAME]`` if the file has it, else ``[controller]`` if that is of this
        type, else the type's preset (sliding-mode types on the ``[controller]`` surface
        when that is a sliding-mode one; period and anti_windup from ``[controller]``).

        Parameters
        ----------
        name : str
            A controller type (``afsmc.scenario.controller_specs.CONTROLLER_TYPES``).

        Returns
        -------
        controller : Controller
            The law, built on :meth:`build_context`.
        where : str
            Where its gains come from: ``"[controllers.NAME]"`` (with the preset it is laid
            on, if any), ``"[controller]"``, ``"[controller] surface, type defaults"``,
            ``"sliding-mode preset"``, ``"preset"`` or ``"preset NAME"``.

        Raises
        ------
        InputError
            If ``name`` is not a controller type (naming ``--controllers``), or its table
            cannot be built (naming the table's key; for a defaulted table, asking for a
            ``[controllers.NAME]`` table).
        """
        spec, key, where, defaulted = self._named_spec(name)
        if not defaulted:
            return spec.build(self.build_context(), key), where
        base = self.spec.controller
        try:
            return spec.build(self.build_context(), key), where
        except InputError as exc:
            raise InputError(self.source, key, f"gains for {name} that work "
                             f"in this scenario: the {where} (period {base.period} s from "
                             "[controller]) does not; give a [controllers."
                             f"{name}] table", exc.found) from None

    # -- environment -----------------------------------------------------------------
    # The spec tables use the field names of the core dataclasses: build them by keyword.
    def fins(self) -> Fins:
        """The stern plane's limits of the ``[fins]`` table.

        Returns
        -------
        Fins
            ``max_deg`` (deg), ``rate_deg_s`` (deg/s) and ``tau`` (s) as the file gives them.
        """
        return Fins(**self.spec.fins.model_dump())

    def sensors(self) -> Sensors:
        """The four channels of the ``[sensors]`` table.

        Returns
        -------
        Sensors
            w (m/s), q (rad/s), theta (rad) and z (m), each with the file's ``noise_std``,
            ``bias`` (the channel's unit), ``rate_hz`` (Hz) and navigation features
            (``resolution``, ``bias_walk``, ``spike_prob``, ``spike_std``), and the DVL's
            ``dvl``, ``dvl_max_altitude``, ``dvl_dropout`` and ``wave_pressure``; perfect
            sensors (every step, no noise) with ``estimator.type = "truth"``.
        """
        if self.spec.estimator.type == "truth":
            return Sensors()
        s = self.spec.sensors
        return Sensors(**{ch: Sensor(**getattr(s, ch).model_dump())
                          for ch in ("w", "q", "theta", "z")},
                       dvl=s.dvl, dvl_max_altitude=s.dvl_max_altitude,
                       dvl_dropout=s.dvl_dropout, wave_pressure=s.wave_pressure)

    # -- navigation ------------------------------------------------------------------
    def navigation(self) -> bool:
        """Whether a run of this scenario flies the navigation layer
        (:mod:`afsmc.sim.navigation`): an estimator, faults, or sensors with navigation
        features (:attr:`afsmc.sim.Sensors.navigation`). False: today's kernel, bit for bit.

        Returns
        -------
        bool
        """
        return bool(self.spec.navigation_keys())

    def filter_noise(self) -> KalmanNoise:
        """The filter's own noise model: the ``[estimator]`` noise keys, the measurement
        standard deviations defaulting to the scenario's sensors
        (:func:`afsmc.scenario.estimator_specs.filter_noise`, the rule's one statement).

        Returns
        -------
        KalmanNoise
        """
        return filter_noise(self.spec.estimator, self.spec.sensors)

    def estimator_settings(self) -> dict | None:
        """The estimator a run flies on, as plain data: ``type``, ``offset_free``, the
        settings of ``[estimator]`` and, for a filter with a noise model, the noise model it
        is given (:meth:`filter_noise`, every key); None for ``type = "none"``.

        Returns
        -------
        dict or None
            What makes two estimators of this scenario the same (a campaign's kernel calls
            share one), and what reports show.
        """
        est = self.spec.estimator
        if est.type in NO_ESTIMATOR:
            return None
        out = {"type": est.type, "offset_free": est.offset_free,
               **{k: v for k, v in est.given().items() if k not in NOISE_KEYS}}
        if any(k in NOISE_KEYS for k in estimator_keys(est.type)):
            noise = self.filter_noise()
            out["noise"] = {k: getattr(noise, k) for k in NOISE_KEYS}
        return out

    def estimator(self, controller: Controller | None = None) -> Estimator | None:
        """The estimator of ``[estimator]`` (None for ``type = "none"``), at the period of
        ``controller`` (default: ``[controller]``'s), built on the design: the Kalman
        filter on eq. (4) of :meth:`base_vehicle` at :meth:`design_speed` (about the origin
        whatever ``plant.design_point``: it reads absolute samples, and its load offsets
        take a trim's), the EKF on :meth:`base_vehicle` at :meth:`design_speed`, the
        complementary filter at :meth:`design_speed`
        (:data:`afsmc.scenario.estimator_specs.ESTIMATORS`).

        Parameters
        ----------
        controller : Controller, optional
            The law the estimator runs before (its ``dt`` is the estimator's period).

        Returns
        -------
        Estimator or None

        Raises
        ------
        InputError
            Naming ``estimator.KEY`` and this scenario, for settings the estimator refuses
            or a filter design that fails.
        """
        est = self.spec.estimator
        if est.type in NO_ESTIMATOR:
            return None
        dt = controller.dt if controller is not None else self.spec.controller.period
        kind = ESTIMATORS[est.type]
        settings = {k: v for k, v in est.given().items()
                    if k not in NOISE_KEYS and k != "offset_free"}
        ctx = EstimatorContext(self.design_model, self.base_vehicle, self.design_speed(), dt,
                               self.filter_noise() if any(k in NOISE_KEYS for k in kind.keys)
                               else None)
        try:
            return kind.build(ctx, settings)
        except InputError as exc:
            key = exc.key.rsplit(".", 1)[-1]
            key = f"estimator.{key}" if key in SETTING_KEYS or key in NOISE_KEYS \
                else "estimator.type"
            raise InputError(self.source, key, f"{exc.expected} (in the {est.type} "
                             f"estimator, period {dt:g} s)", exc.found) from None
        except DesignError as exc:
            raise InputError(self.source, "estimator.type", f"an estimator whose design works "
                             f"on this scenario's design model (at {self.design_speed():g} "
                             "m/s; change its noise keys or the type)", str(exc)) from None

    def faults(self) -> tuple[Fault, ...]:
        """The faults of ``[faults.NAME]``, in the file's order.

        Returns
        -------
        tuple of Fault
            Empty when the file has none; with ``estimator.type = "truth"`` the fin faults
            only (the law does not read the sensors).
        """
        fin_only = self.spec.estimator.type == "truth"
        return tuple(f.fault() for f in self.spec.faults.values()
                     if not fin_only or f.kind in ("fin_jam", "fin_offset"))

    def with_estimator(self, kind: str) -> "Scenario":
        """This scenario flown on estimator type ``kind`` instead of its own: the settings of
        its ``[estimator]`` that ``kind`` takes are kept, the others left out (they are the
        file's settings of another estimator).

        Parameters
        ----------
        kind : str
            A value of :data:`afsmc.scenario.estimator_specs.ESTIMATOR_TYPES`.

        Returns
        -------
        Scenario
            The same scenario (source "... with estimator.type = KIND") or, when ``kind``
            is its own type, itself.

        Raises
        ------
        InputError
            Naming ``--estimator``, for an unknown type or one the scenario cannot fly (no
            DVL without an estimator, the 6-DOF plant).
        """
        if kind not in ESTIMATOR_TYPES:
            raise InputError("--estimator", "", "names from " + ", ".join(ESTIMATOR_TYPES),
                             repr(kind))
        if kind == self.spec.estimator.type:
            return self
        keys = estimator_keys(kind)
        table = {"type": kind, **{k: v for k, v in self.spec.estimator.given().items()
                                  if k in keys}}
        raw = {**self.spec.model_dump(), "estimator": table}
        source = f"{self.source} with estimator.type = {kind}"
        try:
            return Scenario(validate_scenario(raw, source), self.folder, source)
        except InputError as exc:
            raise InputError("--estimator", "", f"an estimator this scenario can fly "
                             f"({exc.key}: {exc.expected})", f"{kind!r}: {exc.found}") from None

    def disturbance(self) -> Disturbance:
        """The external loads of the ``[disturbance]`` table.

        Returns
        -------
        Disturbance
            The heave force (N) and pitch moment (N m), constant and sinusoidal, the
            vertical current (m/s), the hull length (m) and the waves of
            ``[disturbance.waves]`` (Hs in m, Tp in s).
        """
        d = self.spec.disturbance
        return Disturbance(**d.model_dump(exclude={"waves"}),
                           waves=WaveField(**d.waves.model_dump()))

    def mission(self) -> Mission:
        """The depth profile of the ``[mission]`` table and its reference limits.

        Returns
        -------
        Mission
            The ``mission.type`` constructor's profile (constant, steps, ramp, yoyo, or a
            seabed profile read from ``profile_csv``, relative to the scenario's folder) with
            ``max_rate`` (m/s) and ``max_accel`` (m/s^2).

        Raises
        ------
        InputError
            Naming ``mission.KEY`` and this scenario: a profile the constructor refuses, or
            a ``profile_csv`` that cannot be read; naming ``plant.initial.z`` for a start in a
            seabed mission's seabed (with ``on_contact`` "stop": the run would end at once).
        """
        try:
            mission = self._mission()
            if mission.kind == MISSION_SEABED:
                x0 = np.append(self.initial_state(), 0.0)[None, :]
                check_start_in_water(x0, self.sim_options().for_plant(self.plant()), mission)
            return mission
        except InputError as exc:
            if exc.key == "x0":
                raise InputError(self.source, "plant.initial.z", exc.expected + " (the seabed "
                                 "of mission.profile_csv; [boundaries] on_contact = \"fly_on\""
                                 " to count and fly on)", exc.found) from None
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

    def check(self, log: bool = True) -> None:
        """Build every part of the run (plant, design, controller and the ``[controllers]``
        tables, fins, sensors, disturbance, mission) and (``log``) check that its log fits in
        memory, so that a mistake is reported before anything runs or is written.

        Parameters
        ----------
        log : bool
            Also check that the log of one run fits in memory (:meth:`check_log`); False for
            a use that logs nothing.

        Raises
        ------
        InputError
            Naming this file and the key.
        """
        self.plant()
        self.controller()
        for name, spec in self.spec.controllers.items():
            spec.build(self.build_context(), f"controllers.{name}")
        self.fins()
        self.sensors()
        self.estimator()
        self.faults()
        self.disturbance()
        self.mission()
        if log:
            self.check_log()

    @property
    def n_steps(self) -> int:
        """Integration steps of a run (duration / dt, a whole number by the schema)."""
        return int(round(self.spec.duration / self.spec.dt))

    def log_columns(self, controller: Controller) -> list[str] | None:
        """The columns a logged run of this scenario under ``controller`` keeps: every one
        (None) unless the file names ``log_columns``; then those ("internals": the
        controller's ``info_names``) and the ones afsmc's figures and checks read,
        :data:`ALWAYS_LOGGED` and the sliding variable s of a controller that has one.

        Parameters
        ----------
        controller : Controller
            The controller the run flies: its ``info_names`` are the internals it logs
            (whether it has ``"s"``, what ``"internals"`` stands for).

        Returns
        -------
        list of str or None
            The column names, each once, :data:`ALWAYS_LOGGED` first (the
            ``log_columns`` of :class:`afsmc.sim.SimOptions`); None: every column.
        """
        chosen = self.spec.log_columns
        if chosen is None:
            return None
        names = list(ALWAYS_LOGGED) + (["s"] if "s" in controller.info_names else [])
        for name in chosen:
            names += list(controller.info_names) if name == "internals" else [name]
        return list(dict.fromkeys(names))

    def _log_width(self) -> int:
        """At most how many columns a logged run keeps (:meth:`log_columns`)."""
        chosen = self.spec.log_columns
        every = L_NAV + (len(NAV_LOG_COLUMNS) if self.navigation() else 0)
        if chosen is None:
            return every
        width = len((set(ALWAYS_LOGGED) | set(chosen) | {"s"}) - {"internals"})
        return min(every, width + (INFO_SIZE if "internals" in chosen else 0))

    def check_log(self, runs: int = 1) -> None:
        """Refuse (InputError naming this file) logs of ``runs`` runs of this scenario that
        would not fit in memory.

        The size is ``runs`` x (n_steps // log_every + 1) samples x the columns
        (:meth:`log_columns`, at most) x the bytes of ``log_dtype``.

        Parameters
        ----------
        runs : int
            How many logged runs are held at once (e.g. one per controller of a comparison).

        Raises
        ------
        InputError
            Naming this file and ``duration / log_every``, with what would make the log
            smaller.
        """
        itemsize = np.dtype(LOG_DTYPES[self.spec.log_dtype]).itemsize
        check_log_memory(runs, self.n_steps, self.spec.log_every, self.source,
                         "duration / log_every", "shorten the duration" +
                         (", compare fewer controllers" if runs > 1 else "") +
                         " or set log_every = k in the file (keep every k-th sample)" +
                         (', or log_dtype = "float32"' if itemsize == 8 else "") +
                         (", or log_columns = [...] (keep fewer columns)"
                          if self.spec.log_columns is None else ""),
                         columns=self._log_width(), itemsize=itemsize)

    def run(self, log: bool = True, controller: Controller | None = None,
            warn: bool = True) -> SimResult:
        """Simulate the scenario under its ``[controller]`` (or ``controller``), on its
        ``[estimator]`` with its ``[faults]`` (:meth:`navigation_options`); every random
        draw comes from ``seed`` alone, so two controllers see the same noise and waves.
        With ``warn``, each of :meth:`feasibility_warnings` is issued first as a
        :class:`FeasibilityWarning` (the run still flies; its status says what happened).

        Parameters
        ----------
        log : bool
            Keep the log (checked to fit in memory first: :meth:`check_log`), in the file's
            ``log_dtype`` and :meth:`log_columns`; False: metrics only.
        controller : Controller or None
            The controller to fly instead of ``[controller]`` (its period a whole number of
            ``dt``); None: :meth:`controller`.
        warn : bool
            Issue :meth:`feasibility_warnings` as :class:`FeasibilityWarning` first.

        Returns
        -------
        SimResult
            The outcome of the one run (a batch of one scenario): status, metrics and, with
            ``log``, the log.

        Raises
        ------
        InputError
            If a part of the run cannot be built or its log would not fit in memory, naming
            this file and the key.
        """
        if log:
            self.check_log()
        if warn:
            for line in self.feasibility_warnings():
                warnings.warn(line, FeasibilityWarning, stacklevel=2)
        controller = controller if controller is not None else self.controller()
        opts = self.sim_options(log=log,
                                log_dtype=self.spec.log_dtype if log else "float64",
                                log_columns=self.log_columns(controller) if log else None)
        return simulate(self.plant(), controller, self.initial_state(), 0.0,
                        self.uncertainty(), disturbance=self.disturbance(),
                        sensors=self.sensors(), seeds=[self.spec.seed], fins=self.fins(),
                        mission=self.mission(), options=opts, heading=self.heading_plan(),
                        **self.navigation_options(controller))

    def navigation_options(self, controller: Controller | None = None) -> dict:
        """The navigation keyword arguments of :func:`afsmc.sim.simulate` for a run under
        ``controller``: ``estimator`` (:meth:`estimator`), ``faults`` (:meth:`faults`, None
        when there are none) and ``offset_free``; empty for a scenario without an estimator
        or faults (the call is then today's).

        Parameters
        ----------
        controller : Controller, optional
            The law flown (its period is the estimator's); default ``[controller]``'s.

        Returns
        -------
        dict
        """
        est = self.estimator(controller)
        faults = self.faults()
        if est is None and not faults:
            return {}
        return dict(estimator=est, faults=faults or None,
                    offset_free=self.spec.estimator.offset_free)

    def initial_state(self) -> np.ndarray:
        """[w, q, theta, z] at t = 0.

        Returns
        -------
        ndarray (4,)
            ``plant.initial``: w (m/s), q (rad/s), theta (rad), z (m); a pitch or pitch rate
            given in degrees is converted to radians.
        """
        return np.array(self.spec.plant.initial.vector())

    def uncertainty(self):
        """Delta A, Delta B, N n(t) of eq. (5) when ``uncertainty.paper``, else none.

        Returns
        -------
        Uncertainty
            :func:`afsmc.models.paper_uncertainty` when ``uncertainty.paper``, else
            :func:`afsmc.models.no_uncertainty` (all zero).
        """
        return paper_uncertainty() if self.spec.uncertainty.paper else no_uncertainty()

    def sim_options(self, **changes) -> SimOptions:
        """The file's settings of a run as a :class:`afsmc.sim.SimOptions`: ``duration``,
        ``dt``, ``log_every``, ``window``, ``max_pitch_deg``, ``[tracking]`` and
        ``[boundaries]``.

        Parameters
        ----------
        **changes
            Fields of SimOptions to set on top (``log=False``, ``workers=2``, ...).

        Returns
        -------
        SimOptions
            ``t_end`` = ``duration`` (s), ``dt`` (s), ``log_every``, ``window`` (s; (0, None)
            when the file gives none: the whole run), ``max_pitch_deg`` (deg),
            ``tracking_error`` (m), ``tracking_time`` (s) and the sea surface and seabed
            (``surface``, ``hull_radius``, ``seabed_depth``, ``on_contact``), with
            ``changes`` applied.

        Raises
        ------
        InputError
            Naming the field, for a change that SimOptions refuses.
        """
        s = self.spec
        return SimOptions(t_end=s.duration, dt=s.dt, log_every=s.log_every,
                          window=s.window if s.window is not None else (0.0, None),
                          max_pitch_deg=s.max_pitch_deg, tracking_error=s.tracking.error,
                          tracking_time=s.tracking.time,
                          **s.boundaries.given()).replace(**changes)

    def run_options(self) -> dict:
        """The keyword arguments of :func:`afsmc.sim.simulate` that a batch of runs must share
        (everything but the plant's parameters, disturbance, uncertainty, sensors, initial
        state, seed and the controller).

        Returns
        -------
        dict
            ``fins``, ``mission``, ``options`` (:meth:`sim_options`) and ``heading``
            (:meth:`heading_plan`).
        """
        return dict(fins=self.fins(), mission=self.mission(), options=self.sim_options(),
                    heading=self.heading_plan())
