"""The search: an Optuna study per controller in ``DIR/study.db``, trial by trial.

Trial 0 flies the given gains (the table the campaign would fly, when its values lie inside
the bounds), so the best trial is never worse than them on the tuning ensemble.

Reproducible and resumable. The sampler is made afresh for each trial with a seed that
depends only on ``sampler_seed`` and the number of trials already done (finished or pruned;
a trial cut short by Ctrl-C is marked failed and does not count), so a TPE study
interrupted and continued asks for exactly the trials an uninterrupted one would. (CMA-ES:
Optuna seeds each of its samples with the trial's number, which counts the interrupted
trial too; after an interruption a CMA-ES study continues, but with other trials than an
uninterrupted one.) A candidate whose evaluation raises any other error is pruned with the
error as its reason, so that one bad point cannot block the study. ``--trials N`` is the
study's total: running the same command again continues until N trials are done.

Samplers: TPE (``optuna.samplers.TPESampler``, multivariate, the first ``startup_trials``
trials drawn at random, told each constraint's violation by ``Trial.set_constraint``) or
CMA-ES (``optuna.samplers.CmaEsSampler``, through the ``cmaes`` package). Both minimise
the penalised value (T-3) of :mod:`afsmc.tune.objective`.
"""
from __future__ import annotations

import hashlib
import json
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .ensemble import Ensemble, InvalidCandidate, evaluate
from .objective import Score, score
from .space import Param, apply_values, suggest
from .spec import TuningSpec

STUDY_FILE = "study.db"


def _optuna():
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def trial_seed(sampler_seed: int, k: int) -> int:
    """The sampler's seed for the study's k-th trial (k from 0)."""
    return int(np.random.SeedSequence([int(sampler_seed), int(k)]).generate_state(1)[0])


def make_sampler(tuning: TuningSpec, seed: int):
    """The study's sampler for one trial (module docstring)."""
    optuna = _optuna()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if tuning.sampler == "cmaes":
            return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False,
                                                n_startup_trials=0)
        return optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                          n_startup_trials=tuning.startup_trials)


@dataclass(frozen=True)
class Candidate:
    """What a study tunes: controller ``name``, its base ``table`` and the ``params``."""

    name: str
    table: dict
    params: list[Param]
    start: dict | None = None

    def table_for(self, values: dict[str, float]) -> dict:
        return apply_values(self.table, self.params, values)


def fingerprint(plan, tuning: TuningSpec, candidate: Candidate, cases: int) -> str:
    """sha256 of everything a study's trials depend on: the campaign's factors, design and
    seed, the base scenario and parameter set (:meth:`CampaignPlan.fingerprint`, without the
    campaign's name, description and controller list), the tuning ensemble, the objective,
    constraints, sampler and its seed, the base table and the search space, and the versions
    that can change a trial's numbers (afsmc, its results version, numpy, scipy, numba,
    optuna). The held-out settings are not part of it."""
    from .. import __version__
    from ..campaign.store import RESULTS_VERSION, library_versions
    import optuna
    versions = {k: v for k, v in library_versions().items()
                if k in ("numpy", "scipy", "numba")}
    payload = {"campaign": plan.fingerprint(exclude=("name", "description", "controllers")),
               "cases": cases, "controller": candidate.name, "table": candidate.table,
               "space": [vars(p) for p in candidate.params], "start": candidate.start,
               "versions": {"afsmc": __version__, "results": RESULTS_VERSION,
                            "optuna": optuna.__version__, **versions},
               "tuning": tuning.model_dump(mode="json", include={
                   "sampler", "sampler_seed", "startup_trials", "failure_cost", "penalty",
                   "skip_infeasible", "objective", "constraints"})}
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def check_storage(path, overwrite: bool, source: str) -> None:
    """``path`` (``DIR/study.db``) must be absent or an Optuna storage; anything else is
    refused, or removed with ``overwrite``. Read-only: nothing is written into a file that is
    not a study."""
    import sqlite3
    from pathlib import Path
    path = Path(path)
    if not path.exists():
        return
    reason = None
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in con.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
        if not {"studies", "trials", "version_info"} <= tables:
            reason = "an SQLite file without Optuna's tables"
    except sqlite3.Error as exc:
        reason = f"not an SQLite database ({exc})"
    if reason is None:
        return
    if overwrite:
        path.unlink()
        return
    raise InputError(source, STUDY_FILE, "an Optuna study storage written by afsmc tune (or "
                     "pass --overwrite to replace it, or another --out)", reason)


def study_names(storage: str) -> list[str]:
    """The studies in ``storage`` (a checked Optuna storage)."""
    optuna = _optuna()
    return [s.study_name for s in optuna.get_all_study_summaries(storage)]


def open_study(storage: str, name: str, fp: str, overwrite: bool, source: str):
    """The controller's study in ``storage``: created, or continued when its fingerprint
    matches; a study of another setup is refused (or deleted with ``overwrite``)."""
    optuna = _optuna()
    try:
        names = set(study_names(storage))
    except Exception as exc:             # noqa: BLE001 - e.g. a storage of a newer Optuna
        raise InputError(source, STUDY_FILE, "an Optuna study storage this Optuna can read "
                         "(or pass --overwrite, or another --out)",
                         f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}") from None
    if name in names:
        study = optuna.load_study(study_name=name, storage=storage)
        if study.user_attrs.get("fingerprint") == fp:
            return study
        if not overwrite:
            raise InputError(source, f"study '{name}'", "the same campaign, tuning table, "
                             "sampler and search space as the study the folder holds "
                             "(--overwrite starts it again)", "a different setup")
        optuna.delete_study(study_name=name, storage=storage)
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize")
    study.set_user_attr("fingerprint", fp)
    return study


def done_trials(study, trials: list | None = None) -> list:
    """The trials that count toward the budget: finished or pruned (of ``trials``, the
    study's trials already read, or read now)."""
    from optuna.trial import TrialState
    trials = study.get_trials(deepcopy=False) if trials is None else trials
    return [t for t in trials if t.state in (TrialState.COMPLETE, TrialState.PRUNED)]


def completed_trials(study) -> list:
    """The trials that flew and were scored (not pruned, not cut short)."""
    from optuna.trial import TrialState
    return [t for t in study.get_trials(deepcopy=False) if t.state is TrialState.COMPLETE]


def record(trial, s: Score, table: dict, seconds: float, cpu: float,
           constraints: bool = True) -> None:
    """Store the score on the trial: user attributes for the files, and (``constraints``)
    each constraint's violation as an Optuna constraint (> 0: infeasible), which TPE takes
    into account (CMA-ES does not: it sees the penalty only)."""
    if constraints:
        for name, v in zip(s.constraints, s.violations):
            trial.set_constraint(name, v)
    trial.set_user_attr("objective", s.objective)
    trial.set_user_attr("feasible", s.feasible)
    trial.set_user_attr("violations", s.violations)
    trial.set_user_attr("constraints", {k: list(v) for k, v in s.constraints.items()})
    trial.set_user_attr("n_failed", s.n_failed)
    trial.set_user_attr("n_cases", s.n_cases)
    trial.set_user_attr("n_skipped", s.n_skipped)
    trial.set_user_attr("table", table)
    trial.set_user_attr("seconds", seconds)
    trial.set_user_attr("cpu_seconds", cpu)


def run_trials(study, candidate: Candidate, ensemble: Ensemble, tuning: TuningSpec,
               n_trials: int, workers: int, on_trial=None) -> None:
    """Ask, evaluate and tell until the study has ``n_trials`` done trials. A candidate
    whose design is refused is pruned with the reason; Ctrl-C marks the running trial
    failed (it does not count) and propagates."""
    from optuna.trial import TrialState
    durations = ensemble.durations
    stop = np.zeros(1, dtype=np.int64)
    while True:
        trials = study.get_trials(deepcopy=False)
        k = len(done_trials(study, trials))
        if k >= n_trials:
            return
        study.sampler = make_sampler(tuning, trial_seed(tuning.sampler_seed, k))
        waiting = any(t.state is TrialState.WAITING for t in trials)
        if k == 0 and candidate.start is not None and not waiting:
            study.enqueue_trial(candidate.start)     # trial 0: the given gains
        trial = study.ask()
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            values = suggest(trial, candidate.params)
            table = candidate.table_for(values)
            trial.set_user_attr("table", table)
            try:
                result = evaluate(ensemble, candidate.name, table, workers, stop)
                s = score(result, tuning, durations)
            except InvalidCandidate as exc:
                reason = exc.reason
            except Exception as exc:                 # noqa: BLE001 - kept as the reason
                reason = f"error: {type(exc).__name__}: {exc}"
            else:
                reason = None
        except BaseException:                        # Ctrl-C: the trial does not count
            study.tell(trial, state=TrialState.FAIL)
            raise
        if reason is not None:
            trial.set_user_attr("pruned_reason", reason)
            study.tell(trial, state=TrialState.PRUNED)
        else:
            record(trial, s, table, time.perf_counter() - t0, time.process_time() - c0,
                   constraints=tuning.sampler == "tpe")
            study.tell(trial, s.value)
        if on_trial:
            on_trial(study, None if reason else s)


def best_trial(study):
    """The feasible finished trial with the least objective; without one, the finished
    trial with the least penalised value; None without finished trials."""
    done = completed_trials(study)
    if not done:
        return None
    feasible = [t for t in done if t.user_attrs.get("feasible")]
    if feasible:
        return min(feasible, key=lambda t: (t.user_attrs["objective"], t.number))
    return min(done, key=lambda t: (t.value, t.number))
