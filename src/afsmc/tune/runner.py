"""``afsmc tune``: set up, search every controller with the same budget, then check the best
gains on a held-out ensemble and write the folder.

The folder (docs/tuning.md): ``study.db`` (the Optuna studies, one per controller: the
resumable state), and, rewritten whole at the end of every run, ``best.toml`` (the gains
overlay), ``trials.csv``, ``evaluation.parquet`` (every case of the tuning and held-out
ensembles under the tuned and the given gains), ``summary.csv``, ``summary.md``,
``paired.csv`` (the paired comparisons of the tuned controllers on the held-out cases),
``convergence.png``, ``importance.png`` and ``tuning.json``.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ..campaign.plan import CampaignPlan, make_plan
from ..campaign.spec import load_campaign
from ..campaign.store import lock_folder
from ..errors import InputError
from ..outputs import MARKER as OUTPUT_MARKER
from ..outputs import refuse_foreign
from ..scenario import Gains, Scenario
from ..scenario.controller_specs import CONTROLLER_TYPES
from .ensemble import Ensemble, controller_factors, prepare_ensemble
from .space import given_values, search_space
from .spec import TuningSpec, parse_tuning
from .study import (STUDY_FILE, Candidate, check_storage, done_trials, fingerprint, open_study,
                    run_trials, study_names)

COMMAND = "tune"
MARKER_FILES = (STUDY_FILE, "tuning.json")


@dataclass(frozen=True)
class TuningSetup:
    """A validated tuning: the campaign plan, the ``[tuning]`` table, what each controller's
    study tunes (``candidates``) and where its given gains come from, the tuning ensemble's
    size, the held-out plan, and each study's fingerprint.

    Attributes
    ----------
    plan : CampaignPlan
        The campaign the candidates are scored on.
    tuning : TuningSpec
        The ``[tuning]`` table (with the command line's sampler and seed).
    source : str
        The campaign file.
    candidates : dict
        Controller type -> what its study tunes (base table, search space, given values).
    gains_from : dict
        Controller type -> where its base table comes from.
    n_tuning : int
        Cases of the tuning ensemble.
    holdout : CampaignPlan
        The held-out ensemble (the campaign with another seed).
    fingerprints : dict
        Controller type -> its study's fingerprint.
    """

    plan: CampaignPlan
    tuning: TuningSpec
    source: str
    candidates: dict
    gains_from: dict
    n_tuning: int
    holdout: CampaignPlan
    fingerprints: dict

    @property
    def n_holdout(self) -> int:
        """Cases of the held-out ensemble."""
        return self.holdout.n_cases

    @property
    def holdout_seed(self) -> int:
        """The held-out ensemble's campaign seed."""
        return self.holdout.spec.seed

    @property
    def fresh_holdout_values(self) -> bool:
        """False for a grid design: the held-out ensemble is the same grid, fresh seeds."""
        return self.plan.spec.design != "grid"


def parse_names(text: str, option: str = "--controllers") -> list[str]:
    """Controller names from ``--controllers a,b`` (or ``--controller a``)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in CONTROLLER_TYPES]
    if not names or bad:
        what = "a name" if option == "--controller" else "comma-separated names"
        raise InputError(option, "", f"{what} from " + ", ".join(CONTROLLER_TYPES),
                         repr(bad[0] if bad else text))
    if len(set(names)) != len(names):
        raise InputError(option, "", "each controller once", repr(text))
    return names


def load_setup(campaign: str, names: list[str], sampler: str | None = None,
               seed: int | None = None, gains: Gains | None = None) -> TuningSetup:
    """Read the campaign file and its ``[tuning]`` table, plan the campaign and the held-out
    ensemble, and resolve each controller's base table and search space (InputError on any
    mistake, before anything flies).

    Parameters
    ----------
    campaign : str
        A campaign file with a ``[tuning]`` table, or a shipped campaign's name.
    names : list of str
        The controller types to tune.
    sampler : str, optional
        The sampler, instead of the table's.
    seed : int, optional
        The sampler's seed, in [0, 2**32), instead of the table's.
    gains : Gains, optional
        A gains overlay laid over the base scenario.

    Returns
    -------
    TuningSetup
        The plans, the tuning table and each controller's candidate and fingerprint.
    """
    spec, folder = load_campaign(campaign)
    tuning = parse_tuning(spec, str(campaign))
    update = {}
    if sampler is not None:
        update["sampler"] = sampler
    if seed is not None:
        if not 0 <= seed < 2**32:
            raise InputError("--seed", "", "an integer in [0, 2**32)", str(seed))
        update["sampler_seed"] = seed
    if update:
        tuning = TuningSpec.model_validate({**tuning.model_dump(), **update})
    plan = make_plan(spec, folder, str(campaign), gains)
    base = Scenario.from_dict(plan.base_raw, Path(plan.base_source).parent, plan.base_source)
    own = plan.base_raw.get("controller", {}).get("type")
    candidates, where = {}, {}
    for name in names:
        table, where[name] = base.controller_table(name)
        params = search_space(name, table, tuning, str(campaign))
        _check_factors(spec.factor_names, name, own, params, str(campaign))
        candidates[name] = Candidate(name, table, params, given_values(name, table, params))
    n_tuning = tuning.cases or plan.n_cases
    n_holdout = plan.n_cases if spec.design == "grid" else (tuning.holdout_cases or n_tuning)
    hseed = tuning.holdout_seed_for(spec.seed)
    update = {"seed": hseed} if spec.design == "grid" else {"seed": hseed, "cases": n_holdout}
    held = make_plan(spec.model_copy(update=update), folder, str(campaign), gains)
    fps = {n: fingerprint(plan, tuning, c, n_tuning) for n, c in candidates.items()}
    return TuningSetup(plan, tuning, str(campaign), candidates, where, n_tuning, held, fps)


def _check_factors(factors, name: str, own_type, params, source: str) -> None:
    """A campaign factor may vary a key of the tuned controller's table (it is carried onto
    each candidate), but not one the search varies."""
    for factor, sub in controller_factors(factors, name, own_type):
        for p in params:
            if sub == p.key or sub.startswith(p.key + ".") or p.key.startswith(sub + "."):
                raise InputError(source, f"factors.{factor}", f"a factor on a key the tuning "
                                 f"of {name} does not search (or [tuning.space.{name}."
                                 f"{p.key}] search = false)", f"{name}'s {p.key} is searched")


def check_trials(n_trials: int) -> None:
    if not 1 <= n_trials <= 100_000:
        raise InputError("--trials", "", "an integer in [1, 100000]", str(n_trials))


def check_folder(out: Path, overwrite: bool, create: bool = True) -> Path:
    """``out`` must be new, empty, or a tuning folder (``study.db``/``tuning.json``);
    another folder is refused unless ``overwrite``. Created when ``create``."""
    target = Path(os.path.abspath(out))
    try:
        if target.exists() and not target.is_dir():
            raise InputError(f"--out {out}", "", "a folder (new, or a previous afsmc tune "
                             "output)", "an existing file")
        ours = target.is_dir() and any((target / m).exists()
                                       for m in (*MARKER_FILES, OUTPUT_MARKER))
        refuse_foreign(target, f"--out {out}", ours)
        if target.is_dir() and any(target.iterdir()) and not overwrite and \
                not any((target / m).exists() for m in MARKER_FILES):
            raise InputError(f"--out {out}", "", "a new or empty folder, or a previous output "
                             "of 'afsmc tune' (or pass --overwrite)", "the output of another "
                             "afsmc command")
        if create:
            target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}", "", "a location where a folder can be written",
                         f"{exc.filename or out}: {exc.strerror or type(exc).__name__}"
                         ) from None
    return target


@dataclass
class TuningOutcome:
    folder: Path
    trials: dict
    files: list


def run_tuning(setup: TuningSetup, out, n_trials: int, workers: int | None = None,
               overwrite: bool = False, progress: bool = True) -> TuningOutcome:
    """Tune every controller of ``setup`` to ``n_trials`` trials (continuing the studies in
    ``out``), evaluate the best gains on the held-out ensemble and write the folder.

    Parameters
    ----------
    setup : TuningSetup
        The tuning (:func:`load_setup`).
    out : str or Path
        The tuning folder: new, empty, or a tuning folder to continue.
    n_trials : int
        Trials per study, in [1, 100000] (a study that has them is not searched further).
    workers : int, optional
        Threads; default the number of cores.
    overwrite : bool
        Start the studies afresh in an existing folder.
    progress : bool
        Report progress on stderr.

    Returns
    -------
    TuningOutcome
        The folder, the trials done per study and the files written.
    """
    from .report import write_outputs
    check_trials(n_trials)
    workers = max(1, workers or os.cpu_count() or 1)
    target = check_folder(Path(out), overwrite)
    lock = lock_folder(target, out, COMMAND)
    try:
        check_storage(target / STUDY_FILE, overwrite, f"--out {out}")
        storage = f"sqlite:///{target / STUDY_FILE}"
        studies = {n: open_study(storage, n, setup.fingerprints[n], overwrite,
                                 f"--out {out}") for n in setup.candidates}
        others = sorted(set(study_names(storage)) - set(setup.candidates))
        if others and progress:
            print(f"  note: {STUDY_FILE} also holds studies of {', '.join(others)}, not in "
                  "this run (nor in best.toml)", file=sys.stderr)
        ensemble = None
        for name, candidate in setup.candidates.items():
            study = studies[name]
            if len(done_trials(study)) >= n_trials:
                if progress:
                    print(f"  {name}: {len(done_trials(study))} trials done (--trials "
                          f"{n_trials}): nothing to search", file=sys.stderr)
                continue
            if ensemble is None:
                ensemble = tuning_ensemble(setup)
            run_trials(study, candidate, ensemble, setup.tuning, n_trials, workers,
                       on_trial=_progress(name, n_trials, study) if progress else None)
            if progress:
                print(file=sys.stderr)
        files = write_outputs(setup, studies, target, workers,
                              ensemble or tuning_ensemble(setup), progress, others)
    finally:
        if lock is not None:
            lock.close()
    return TuningOutcome(target, {n: len(done_trials(s)) for n, s in studies.items()}, files)


def tuning_ensemble(setup: TuningSetup) -> Ensemble:
    """The tuning ensemble, prepared; refused when ``skip_infeasible`` would leave no case
    to score."""
    ens = prepare_ensemble(setup.plan, range(setup.n_tuning), "the tuning ensemble")
    if setup.tuning.skip_infeasible and ens.prepared.feasible and \
            all(f is False for f in ens.prepared.feasible):
        raise InputError(setup.source, "tuning.cases", "a tuning ensemble with at least one "
                         "case whose trim is feasible (or tuning.skip_infeasible = false)",
                         f"all {setup.n_tuning} cases infeasible: "
                         f"{ens.prepared.notes[0]}")
    return ens


def _progress(name: str, n_trials: int, study):
    from .study import best_trial
    start = len(done_trials(study))

    def show(study, score) -> None:
        k = len(done_trials(study))
        best = best_trial(study)
        text = f"best {best.user_attrs['objective']:.4g} (trial {best.number})" if best \
            else "no finished trial yet"
        print(f"\r  {name}: trial {k}/{n_trials} ({k - start} this run), {text}   ",
              end="", file=sys.stderr, flush=True)
    return show
