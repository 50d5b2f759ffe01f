"""The search: an Optuna study per controller in ``DIR/study.db``, trial by trial.

Trial 0 flies the given gains (the table the campaign would fly, when its values lie inside
the bounds), so the best trial is never worse than them on the tuning ensemble.

Reproducible and resumable. The sampler is made afresh for each trial with a seed that
depends only on ``sampler_seed`` and the number of trials already done (finished or pruned;
a trial cut short by Ctrl-C is marked failed and does not count), so a study interrupted
and continued asks for exactly the trials an uninterrupted one would. ``--trials N`` is the
study's total: running the same command again continues until N trials are done.

Samplers: TPE (``optuna.samplers.TPESampler``, multivariate, the first ``startup_trials``
trials drawn at random, told each constraint's violation by ``Trial.set_constraint``) or CMA-ES (``optuna.samplers.CmaEsSampler``,
through the ``cmaes`` package). Both minimise the penalised value (T-3) of
:mod:`afsmc.tune.objective`.
"""
from __future__ import annotations

import hashlib
import json
import math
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


def fingerprint(plan_fingerprint: str, tuning: TuningSpec, candidate: Candidate,
                cases: int) -> str:
    """sha256 of everything a study's trials depend on: the campaign's fingerprint, the
    tuning ensemble, the objective, constraints, sampler and its seed, the base table and
    the search space. The held-out settings are not part of it."""
    payload = {"campaign": plan_fingerprint, "cases": cases, "controller": candidate.name,
               "table": candidate.table,
               "space": [vars(p) for p in candidate.params], "start": candidate.start,
               "tuning": tuning.model_dump(mode="json", include={
                   "sampler", "sampler_seed", "startup_trials", "failure_cost", "penalty",
                   "skip_infeasible", "objective", "constraints"})}
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def open_study(storage: str, name: str, fp: str, overwrite: bool, source: str):
    """The controller's study in ``storage``: created, or continued when its fingerprint
    matches; a study of another setup is refused (or deleted with ``overwrite``)."""
    optuna = _optuna()
    names = {s.study_name for s in optuna.get_all_study_summaries(storage)}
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


def done_trials(study) -> list:
    """The trials that count toward the budget: finished or pruned."""
    from optuna.trial import TrialState
    return [t for t in study.get_trials(deepcopy=False)
            if t.state in (TrialState.COMPLETE, TrialState.PRUNED)]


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
        k = len(done_trials(study))
        if k >= n_trials:
            return
        study.sampler = make_sampler(tuning, trial_seed(tuning.sampler_seed, k))
        if k == 0 and candidate.start is not None:
            study.enqueue_trial(candidate.start)     # trial 0: the given gains
        trial = study.ask()
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            values = suggest(trial, candidate.params)
            table = candidate.table_for(values)
            try:
                result = evaluate(ensemble, candidate.name, table, workers, stop)
            except InvalidCandidate as exc:
                trial.set_user_attr("pruned_reason", exc.reason)
                trial.set_user_attr("table", table)
                study.tell(trial, state=TrialState.PRUNED)
                if on_trial:
                    on_trial(study, None)
                continue
            s = score(result, tuning, durations)
            record(trial, s, table, time.perf_counter() - t0, time.process_time() - c0,
                   constraints=tuning.sampler == "tpe")
        except BaseException:
            study.tell(trial, state=TrialState.FAIL)
            raise
        study.tell(trial, s.value if math.isfinite(s.value) else tuning.failure_cost * 1e6)
        if on_trial:
            on_trial(study, s)


def best_trial(study):
    """The feasible finished trial with the least objective; without one, the finished
    trial with the least penalised value; None without finished trials."""
    from optuna.trial import TrialState
    done = [t for t in study.get_trials(deepcopy=False) if t.state is TrialState.COMPLETE]
    if not done:
        return None
    feasible = [t for t in done if t.user_attrs.get("feasible")]
    if feasible:
        return min(feasible, key=lambda t: (t.user_attrs["objective"], t.number))
    return min(done, key=lambda t: (t.value, t.number))
