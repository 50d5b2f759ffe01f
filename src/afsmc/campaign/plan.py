"""The planner: which cases a campaign runs, their seeds and their factor values.

Seeds. Case i's seed sequence is ``SeedSequence(seed).spawn(n)[i]``, that is
``SeedSequence(seed, spawn_key=(i,))``, so it can be made for one case alone. The scenario
seed of the case (sensor noise, wave phases: :func:`afsmc.sim.plant.wave_generator`) is the
first 63 bits of its state, and under ``design = "monte_carlo"`` the factor values are drawn
from its child ``spawn_key=(i, 0)``: every random draw of a case depends on its seed alone.
Latin hypercube, Sobol and Saltelli designs are point sets, not independent draws: they are
made from the root ``SeedSequence(seed)`` for all n cases at once, and case i takes row i.
Either way the values are a function of the campaign file alone, never of chunks, workers or
executor.

Saltelli. ``design = "saltelli"`` takes the points of ``SALib.sample.sobol.sample`` (Saltelli's
scheme on a scrambled Sobol' sequence of dimension 2d, ``calc_second_order=False``) on
[0, 1)^d: n = N (d + 2) rows in blocks of d + 2 (A, the d matrices AB_j, B), the layout
``SALib.analyze.sobol.analyze`` reads (:mod:`afsmc.campaign.sensitivity`). SALib is given a
generator of the root ``SeedSequence(seed)`` as its ``seed``.

Values. Each design gives points u in [0, 1)^d; factor j maps u_j through its inverse
distribution function (uniform, log-uniform, normal, truncated normal: ``scipy.stats``;
choice: value floor(u k)). A grid design takes the product of the grids, the first factor
slowest. A choice or grid of strings (parameter sets: ``plant.parameters``) holds the index of
the value in the plan's array; :meth:`CampaignPlan.overrides` gives the string. A relative
path among such values is read from the campaign file's folder (made absolute in the plan).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.stats import qmc

from ..errors import InputError, parse_toml, read_input_bytes, read_text_file
from ..params import available_parameter_sets
from ..scenario import Gains, Scenario, apply_gains
from ..scenario.shipped import scenario_path, shipped_scenarios
from .spec import CampaignSpec, is_text_factor, load_campaign

#: Scenario keys whose string values are file paths (made absolute against the campaign
#: file's folder when a factor gives them).
_PATH_KEYS = ("plant.parameters", "mission.profile_csv")

#: spawn_key component of a case's factor draws under design = "monte_carlo".
FACTOR_STREAM = 0
#: Values at which a factor's range is checked against the scenario schema before a run.
_U_EDGE = 2.0**-53
#: Campaigns up to this many cases have every case's scenario checked before anything runs
#: (about 0.3 ms a case); larger ones check each factor at its extremes.
FULL_CHECK_CASES = 20_000


def case_seed_sequence(seed: int, case: int) -> np.random.SeedSequence:
    """Case ``case``'s seed sequence: ``SeedSequence(seed).spawn(n)[case]``."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(case),))


def case_seed(seed: int, case: int) -> int:
    """The scenario seed of case ``case`` (0 <= seed < 2**63).

    Parameters
    ----------
    seed : int
        The campaign's seed.
    case : int
        The case's index.

    Returns
    -------
    int
        The first 63 bits of the state of ``SeedSequence(seed, spawn_key=(case,))``.
    """
    return int(case_seed_sequence(seed, case).generate_state(1, np.uint64)[0] >> np.uint64(1))


def unit_points(spec: CampaignSpec) -> np.ndarray:
    """(n, d) points in [0, 1) of the design (grid: indices into the grids)."""
    n, d = spec.n_cases, len(spec.factors)
    if spec.design == "grid":
        sizes = [len(f.values) for f in spec.factors.values()]
        return np.array(np.unravel_index(np.arange(n), sizes)).T.astype(float).reshape(n, d)
    if d == 0:
        return np.zeros((n, 0))
    if spec.design == "monte_carlo":
        return np.array([np.random.default_rng(np.random.SeedSequence(
            spec.seed, spawn_key=(i, FACTOR_STREAM))).random(d) for i in range(n)])
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed))
    if spec.design == "saltelli":
        return saltelli_points(d, n, rng)
    if spec.design == "latin_hypercube":
        return qmc.LatinHypercube(d, rng=rng).random(n)
    with warnings.catch_warnings():          # balance needs n = 2^m; any n is still a design
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d, scramble=True, rng=rng).random(n)


def saltelli_points(d: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """The (n, d) points in [0, 1) of SALib's Saltelli sampling, n = N (d + 2) (module
    docstring)."""
    from SALib.sample import sobol as salib_sobol     # lazy: only this design needs it
    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0.0, 1.0]] * d}
    u = salib_sobol.sample(problem, n // (d + 2), calc_second_order=False, scramble=True,
                           seed=rng)
    if u.shape != (n, d):                      # spec.py refuses any other number of cases
        raise AssertionError(f"Saltelli design of {u.shape} points for {n} cases")
    return np.minimum(u, np.nextafter(1.0, 0.0))


def factor_values(spec: CampaignSpec, u: np.ndarray) -> np.ndarray:
    """Factor values (n, d) for the design points u (:func:`unit_points`)."""
    out = np.empty_like(u, dtype=float)
    for j, f in enumerate(spec.factors.values()):
        uj = np.clip(u[:, j], _U_EDGE, 1.0 - _U_EDGE)
        kind = f.distribution
        if kind == "uniform":
            out[:, j] = f.low + u[:, j] * (f.high - f.low)
        elif kind == "log_uniform":
            out[:, j] = np.exp(math.log(f.low) + u[:, j] * (math.log(f.high) - math.log(f.low)))
        elif kind == "normal":
            out[:, j] = stats.norm.ppf(uj, loc=f.mean, scale=f.std)
        elif kind == "truncated_normal":
            a, b = (f.low - f.mean) / f.std, (f.high - f.mean) / f.std
            out[:, j] = np.clip(stats.truncnorm.ppf(uj, a, b, loc=f.mean, scale=f.std),
                                f.low, f.high)
        elif kind == "choice":
            k = len(f.values)
            out[:, j] = _choices(f)[np.minimum((u[:, j] * k).astype(int), k - 1)]
        else:                                                     # grid: u holds indices
            out[:, j] = _choices(f)[u[:, j].astype(int)]
    return out


def _choices(f) -> np.ndarray:
    """The values of a choice or grid as numbers: themselves, or the indices of strings."""
    if is_text_factor(f):
        return np.arange(len(f.values), dtype=float)
    return np.asarray(f.values, dtype=float)


def factor_value(f, v: float):
    """The scenario value of factor ``f`` at its plan value ``v``: the string of a choice
    or grid of strings (``v`` its index), an integer for integer values, else the float.

    Parameters
    ----------
    f : Uniform, LogUniform, Normal, TruncatedNormal, Choice or Grid
        The factor.
    v : float
        Its value in the plan's array.

    Returns
    -------
    str, int or float
        The value a case's scenario takes.
    """
    if is_text_factor(f):
        return f.values[int(round(v))]
    return int(round(v)) if _integer_factor(f) else float(v)


def _integer_factor(f) -> bool:
    return f.distribution in ("choice", "grid") and all(
        isinstance(v, int) and not isinstance(v, bool) for v in f.values)


def set_key(raw: dict, path: str, value, source: str, key: str) -> None:
    """Set the dotted ``path`` of the scenario document ``raw`` to ``value`` (in place),
    creating tables on the way; refuse a path through a value that is not a table, a number
    onto a key that is not a number, or a string onto a key that is not a string."""
    node = raw
    parts = path.split(".")
    for j, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        elif not isinstance(nxt, dict):
            raise InputError(source, key, "a dotted path through tables of the scenario to a "
                             "numeric key", f"'{'.'.join(parts[:j + 1])}' is not a table")
        node = nxt
    old = node.get(parts[-1])
    if isinstance(value, str):
        if old is not None and not isinstance(old, str):
            kind = "a table" if isinstance(old, dict) else f"{type(old).__name__} {old!r}"
            raise InputError(source, key, "a text key of the scenario for string values "
                             "(plant.parameters, estimator.type)", kind)
    elif old is not None and (isinstance(old, bool) or not isinstance(old, (int, float))):
        kind = "a table" if isinstance(old, dict) else f"{type(old).__name__} {old!r}"
        raise InputError(source, key, "a numeric key of the scenario", kind)
    node[parts[-1]] = value


def _absolute(raw: dict, folder: Path) -> dict:
    """``raw`` with the relative file paths it names (parameter set, seabed profile) made
    absolute, so that a case written elsewhere still finds them."""
    out = copy.deepcopy(raw)
    plant = out.get("plant")
    if isinstance(plant, dict) and isinstance(plant.get("parameters"), str) and \
            plant["parameters"] not in available_parameter_sets():
        plant["parameters"] = str((folder / plant["parameters"]).resolve())
    mission = out.get("mission")
    if isinstance(mission, dict) and isinstance(mission.get("profile_csv"), str):
        mission["profile_csv"] = str((folder / mission["profile_csv"]).resolve())
    return out


@dataclass(frozen=True)
class CampaignPlan:
    """Every case of a campaign: the spec, the base scenario document and the factor values.

    Attributes
    ----------
    spec : CampaignSpec
    source : str            the campaign file
    base_raw : dict         the base scenario's TOML document, file paths made absolute
    base_source : str       the base scenario file
    values : ndarray (n, d) factor values, column j for ``spec.factor_names[j]``
    """

    spec: CampaignSpec
    source: str
    base_raw: dict
    base_source: str
    values: np.ndarray

    @property
    def n_cases(self) -> int:
        """The number of cases (the spec's)."""
        return self.spec.n_cases

    @property
    def chunk_size(self) -> int:
        """Cases per chunk (the spec's)."""
        return self.spec.chunk_size

    @property
    def n_chunks(self) -> int:
        """The number of chunks, the last one possibly short."""
        return -(-self.n_cases // self.chunk_size)

    def chunk_cases(self, chunk: int) -> range:
        """The cases of chunk ``chunk``.

        Parameters
        ----------
        chunk : int
            The chunk's index.

        Returns
        -------
        range
            Its case indices (the last chunk's up to ``n_cases``).
        """
        lo = chunk * self.chunk_size
        return range(lo, min(self.n_cases, lo + self.chunk_size))

    def seed(self, case: int) -> int:
        """The scenario seed of case ``case`` (:func:`case_seed`).

        Parameters
        ----------
        case : int
            The case's index.

        Returns
        -------
        int
            Its seed, 0 <= seed < 2**63.
        """
        return case_seed(self.spec.seed, case)

    def overrides(self, case: int) -> dict[str, float | int | str]:
        """The factor values of ``case`` by dotted key (integers where the factor's values
        are integers, strings where they are strings).

        Parameters
        ----------
        case : int
            The case's index.

        Returns
        -------
        dict
            Dotted scenario key -> the case's value, in the factors' order.
        """
        return {name: factor_value(f, float(self.values[case, j]))
                for j, (name, f) in enumerate(self.spec.factors.items())}

    def case_document(self, case: int) -> dict:
        """The scenario document of ``case``: the base with the factor values and the case
        seed (what ``afsmc campaign case`` writes).

        Parameters
        ----------
        case : int
            The case's index.

        Returns
        -------
        dict
            The scenario's TOML document, named ``<campaign>_case_<case>``.
        """
        raw = copy.deepcopy(self.base_raw)
        for name, v in self.overrides(case).items():
            set_key(raw, name, v, self.source, f"factors.{name}")
        raw["seed"] = self.seed(case)
        raw["name"] = f"{self.spec.name[:150]}_case_{case}"
        return raw

    def case_scenario(self, case: int) -> Scenario:
        """The scenario of ``case`` (:meth:`case_document`, read relative to the base
        scenario's folder).

        Parameters
        ----------
        case : int
            The case's index.

        Returns
        -------
        Scenario
            The validated scenario.
        """
        folder = Path(self.base_source).parent
        return Scenario.from_dict(self.case_document(case), folder,
                                  f"{self.base_source} (case {case} of {self.source})")

    def fingerprint(self, exclude: tuple[str, ...] = ()) -> str:
        """sha256 of everything in the files the results depend on: the campaign spec (with
        its factors' order), the base scenario document, the parameter set it names (its
        values) and a seabed profile's bytes; ``exclude``: campaign keys left out.

        Parameters
        ----------
        exclude : tuple of str
            Campaign keys left out of the fingerprint (``chunk_size``, ``tuning`` and
            ``requirements`` always are).

        Returns
        -------
        str
            The sha256 hex digest.
        """
        base = Scenario.from_dict(self.base_raw, Path(self.base_source).parent,
                                  self.base_source)
        vehicle = base.base_vehicle()
        payload = {"campaign": self.spec.model_dump(
                       mode="json", exclude={"chunk_size", "tuning", "requirements", *exclude}),
                   "factor_order": list(self.spec.factors),   # the design's columns
                   "scenario": {k: v for k, v in self.base_raw.items()
                                if k != "requirements"},
                   "vehicle": {k: repr(v) for k, v in sorted(vars(vehicle).items())}}
        for name, f in self.spec.factors.items():       # every parameter set a factor names
            if name == "plant.parameters" and is_text_factor(f):
                payload[f"vehicles.{name}"] = {
                    value: _vehicle_repr(self, name, value) for value in f.values}
        mission = self.base_raw.get("mission")
        if isinstance(mission, dict) and isinstance(mission.get("profile_csv"), str):
            try:
                payload["profile_csv"] = hashlib.sha256(
                    read_input_bytes(mission["profile_csv"])).hexdigest()
            except InputError:
                payload["profile_csv"] = None
        text = json.dumps(payload, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()


def _vehicle_repr(plan: "CampaignPlan", name: str, value: str):
    """The values of the parameter set a factor names (None if it cannot be read)."""
    raw = copy.deepcopy(plan.base_raw)
    set_key(raw, name, value, plan.source, f"factors.{name}")
    try:
        vehicle = Scenario.from_dict(raw, Path(plan.base_source).parent,
                                     plan.base_source).base_vehicle()
    except InputError:
        return None
    return {k: repr(v) for k, v in sorted(vars(vehicle).items())}


def _absolute_factors(spec: CampaignSpec, folder: Path) -> CampaignSpec:
    """``spec`` with the relative file paths among its string factor values (parameter
    files, seabed profiles) made absolute against the campaign file's folder."""
    factors = {}
    for name, f in spec.factors.items():
        if is_text_factor(f) and name in _PATH_KEYS:
            values = [v if (name == "plant.parameters" and v in available_parameter_sets())
                      or Path(v).is_absolute() else str((folder / v).resolve())
                      for v in f.values]
            f = type(f).model_validate({**f.model_dump(), "values": values})
        factors[name] = f
    return spec.model_copy(update={"factors": factors})


def make_plan(spec: CampaignSpec, folder: Path, source: str,
              gains: Gains | None = None) -> CampaignPlan:
    """Resolve the base scenario (with the overlay ``gains`` laid over it), draw the design
    and check every factor against the scenario schema at the smallest and largest value the
    cases take (InputError naming the campaign file and the factor).

    Parameters
    ----------
    spec : CampaignSpec
        The validated campaign.
    folder : Path
        The campaign file's folder (a relative base scenario path is read from it).
    source : str
        The campaign file, named in errors.
    gains : Gains, optional
        A gains overlay laid over the base scenario.

    Returns
    -------
    CampaignPlan
        The plan, the factor values drawn (read-only); up to ``FULL_CHECK_CASES`` cases,
        every case's scenario is checked too.

    Raises
    ------
    InputError
        For a base scenario that does not exist or is not valid, or factor values that the
        scenario refuses.
    """
    where = spec.scenario
    if where in shipped_scenarios():
        path = scenario_path(where)
    else:
        path = folder / where                      # an absolute ``where`` stays itself
        if not path.is_file():
            raise InputError(source, "scenario", "a shipped scenario (" +
                             ", ".join(shipped_scenarios()) + ") or a scenario file (relative "
                             "to the campaign file)", f"{where!r}: no such file") from None
    raw = parse_toml(read_text_file(path), str(path))
    base_raw = apply_gains(_absolute(raw, path.parent), gains)
    base_source = str(path) if gains is None else f"{path} with gains {gains.source}"
    Scenario.from_dict(base_raw, path.parent, base_source).check()
    spec = _absolute_factors(spec, Path(folder))
    values = factor_values(spec, unit_points(spec))
    plan = CampaignPlan(spec, source, base_raw, str(path), values)
    values.setflags(write=False)
    _check_factors(plan)
    if plan.n_cases <= FULL_CHECK_CASES:
        _check_cases(plan)
    return plan


def _check_cases(plan: CampaignPlan) -> None:
    """Every case's scenario and plant parameters, before anything runs: a combination of
    factor values the scenario refuses names the case and its values."""
    for i in range(plan.n_cases):
        try:
            plan.case_scenario(i).vehicle()
        except InputError as exc:
            values = ", ".join(f"{k} = {v!r}" for k, v in plan.overrides(i).items())
            raise InputError(plan.source, "factors", f"factor values every case's scenario "
                             f"accepts: {exc.key}: {exc.expected}", f"case {i} ({values}): "
                             f"{exc.found}") from None


def load_plan(path: str | Path, gains: Gains | None = None) -> CampaignPlan:
    """Read a campaign file (or a shipped campaign by name) and plan it (``gains``: an
    overlay laid over its base scenario).

    Parameters
    ----------
    path : str or Path
        The campaign file, or a shipped campaign's name.
    gains : Gains, optional
        A gains overlay laid over the base scenario.

    Returns
    -------
    CampaignPlan
        The plan (:func:`make_plan`).
    """
    spec, folder = load_campaign(path)
    return make_plan(spec, folder, str(path), gains)


def _check_factors(plan: CampaignPlan) -> None:
    """Each factor at its extreme values over the cases, the others at the base: the
    scenario must accept it and build every part of the run (controllers included)."""
    spec = plan.spec
    for j, (name, f) in enumerate(spec.factors.items()):
        key = f"factors.{name}"
        column = plan.values[:, j]
        if is_text_factor(f):                            # every string the cases take
            checks = [(f"value {f.values[int(i)]!r}", float(i)) for i in np.unique(column)]
        else:
            checks = [("smallest", float(column.min())), ("largest", float(column.max()))]
        for label, v in checks:
            raw = copy.deepcopy(plan.base_raw)
            value = factor_value(f, v)
            set_key(raw, name, value, plan.source, key)
            try:
                scenario = Scenario.from_dict(raw, Path(plan.base_source).parent,
                                              plan.base_source)
                scenario.check()
                scenario.vehicle()
                for c in spec.controllers:
                    scenario.controller_named(c)
            except InputError as exc:
                if exc.key == name and "unknown key" in exc.found:
                    raise InputError(plan.source, key, "a numeric key of scenario "
                                     f"'{spec.scenario}' (docs/scenarios.md)",
                                     "a key the scenario does not have") from None
                at = "" if exc.key == name else f" (then {exc.key}: {exc.found})"
                hint = " (an integer key: use a choice or grid of integers)" \
                    if "integer" in exc.expected and isinstance(value, float) else ""
                what = f"the {label}" if is_text_factor(f) else f"{value!r}, the {label} value"
                raise InputError(plan.source, key, f"values the scenario accepts: "
                                 f"{exc.expected}{hint}", f"{what} the cases take{at}") from None


def plan_from_manifest(manifest: dict) -> CampaignPlan:
    """The plan of a campaign folder, rebuilt from its manifest alone (the spec and the base
    scenario document it recorded; the design is drawn again from the spec's seed): what a
    report needs to fly one of its cases again. The caller compares
    :meth:`CampaignPlan.fingerprint` with the manifest's to know that the files it depends
    on (a parameter set, a seabed profile) did not change since."""
    spec = CampaignSpec.model_validate(manifest["spec"])
    values = factor_values(spec, unit_points(spec))
    values.setflags(write=False)
    return CampaignPlan(spec, manifest["source"], manifest["scenario"],
                        manifest["base_scenario"], values)
