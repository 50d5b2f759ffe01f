"""A tuning folder's files: the best gains, every trial, the held-out check, the figures.

Every file is written whole into a temporary folder inside ``DIR`` first, then each is
renamed into place, ``tuning.json`` last: a file is never half written, and a
``tuning.json`` as new as the others marks a complete set.
"""
from __future__ import annotations

import csv
import io
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..campaign.summary import (BOOTSTRAP_RESAMPLES, CONFIDENCE, paired_interval,
                                wilson_interval)
from ..campaign.paired import best_by_metric, paired_csv, paired_markdown, paired_rows
from ..campaign.toml_out import toml_text
from ..outputs import command_line, dumps_json, library_versions, short_number
from .ensemble import InvalidCandidate, evaluate, prepare_ensemble
from .objective import risk, score
from .space import describe, values_of
from .spec import describe_objective
from .study import best_trial, completed_trials, done_trials

ENSEMBLES = ("tuning", "held-out")
#: Tag mixed into the held-out seed for the paired bootstrap's random numbers.
PAIRED_TAG = 0x50414952                                   # "PAIR"
GAINS = ("tuned", "given")
#: The intervals' level as printed: from the one CONFIDENCE that computes them.
LEVEL = f"{100 * CONFIDENCE:g} %"


def write_outputs(setup, studies, target: Path, workers: int, ensemble,
                  progress: bool, others: list[str] = ()) -> list[Path]:
    """Evaluate the best and the given gains of every controller on both ensembles and write
    the folder's files (module docstring of :mod:`afsmc.tune.runner`)."""
    best = {n: best_trial(s) for n, s in studies.items()}
    held = prepare_ensemble(setup.holdout, range(setup.n_holdout), "the held-out ensemble")
    ensembles = {"tuning": ensemble, "held-out": held}
    tables, scores, refused = [], {}, {}
    for name, cand in setup.candidates.items():
        gains = {"given": cand.table}
        if best[name] is not None:
            gains["tuned"] = best[name].user_attrs["table"]
        for label, table in gains.items():
            for ens_name, ens in ensembles.items():
                if progress:
                    print(f"  evaluating {name} ({label} gains) on the {ens_name} ensemble "
                          f"({len(ens.cases)} cases)", file=sys.stderr)
                try:
                    t = evaluate(ens, name, table, workers)
                except InvalidCandidate as exc:
                    refused[(name, label)] = exc.reason
                    break
                scores[(name, label, ens_name)] = score(t, setup.tuning, ens.durations)
                n = t.num_rows
                t = t.append_column("ensemble", pa.array([ens_name] * n))
                tables.append(t.append_column("gains", pa.array([label] * n)))
    for old in target.glob(".tune-*"):                 # left by a run that was killed
        shutil.rmtree(old, ignore_errors=True)
    with tempfile.TemporaryDirectory(dir=target, prefix=".tune-") as tmp:
        tmp = Path(tmp)
        files = [_write_best(tmp, setup, best),
                 _write_trials(tmp, setup, studies),
                 _write_parquet(tmp, tables),
                 *_write_summary(tmp, setup, studies, best, scores, refused, others,
                                 tables),
                 _plot_convergence(tmp, setup, studies),
                 _plot_importance(tmp, setup, studies),
                 _write_manifest(tmp, setup, studies, best, held, scores)]
        out = []
        for p in files:
            dest = target / p.name
            shutil.move(str(p), str(dest))
            out.append(dest)
    return out


def _write_best(tmp: Path, setup, best) -> Path:
    tuning = setup.tuning
    lines = [f"# Gains tuned by afsmc tune {__version__} on campaign {setup.plan.spec.name} "
             f"({setup.source}), first {setup.n_tuning} cases",
             f"# objective: {describe_objective(tuning)}",
             f"# sampler {tuning.sampler}, seed {tuning.sampler_seed}; use with "
             "--gains FILE (afsmc simulate / compare / design / campaign run / campaign case)"]
    tables = {}
    for name, t in best.items():
        if t is None:
            lines.append(f"# {name}: no finished trial, no gains")
            continue
        status = "feasible on the tuning cases" if t.user_attrs.get("feasible") else \
            "NO FEASIBLE TRIAL: least penalised"
        lines.append(f"# {name}: trial {t.number}, objective {t.user_attrs['objective']:.6g} "
                     f"({status})")
        tables[name] = t.user_attrs["table"]
    text = "\n".join(lines) + "\n\n" + (toml_text({"controllers": tables}) if tables else "")
    path = tmp / "best.toml"
    path.write_text(text)
    return path


def _trial_rows(setup, studies) -> list[dict]:
    rows = []
    for name, study in studies.items():
        params = setup.candidates[name].params
        for t in study.get_trials(deepcopy=False):
            if t.state.name not in ("COMPLETE", "PRUNED", "FAIL"):
                continue                              # waiting or running: not a trial yet
            row = {"controller": name, "trial": t.number, "state": t.state.name.lower(),
                   "value": t.value, "objective": t.user_attrs.get("objective"),
                   "feasible": t.user_attrs.get("feasible"),
                   "n_failed": t.user_attrs.get("n_failed"),
                   "n_cases": t.user_attrs.get("n_cases")}
            for k, (v, _) in t.user_attrs.get("constraints", {}).items():
                row[f"constraint:{k}"] = v
            if t.params:
                try:
                    row.update(values_of(t.params, params))
                except KeyError:
                    pass
            row["seconds"] = t.user_attrs.get("seconds")
            row["cpu_seconds"] = t.user_attrs.get("cpu_seconds")
            row["pruned_reason"] = t.user_attrs.get("pruned_reason", "")
            rows.append(row)
    return rows


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):                       # numpy floats too: plain digits
        return repr(float(v)) if math.isfinite(v) else ""
    return str(v)


def _write_trials(tmp: Path, setup, studies) -> Path:
    rows = _trial_rows(setup, studies)
    head = ["controller", "trial", "state", "value", "objective", "feasible", "n_failed",
            "n_cases"]
    rest = []
    for r in rows:
        for k in r:
            if k not in head and k not in rest and k not in ("seconds", "cpu_seconds",
                                                            "pruned_reason"):
                rest.append(k)
    return _write_csv(tmp / "trials.csv", rows,
                      head + rest + ["seconds", "cpu_seconds", "pruned_reason"])


def _write_csv(path: Path, rows: list[dict], cols: list[str]) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    path.write_text(buf.getvalue())
    return path


def _write_parquet(tmp: Path, tables) -> Path:
    path = tmp / "evaluation.parquet"
    if tables:
        pq.write_table(pa.concat_tables(tables), path, compression="zstd")
    else:
        pq.write_table(pa.table({"controller": pa.array([], pa.string())}), path)
    return path


def summary_rows(setup, studies, best, scores) -> list[dict]:
    """Rows of summary.csv: one per controller, gains (tuned / given) and ensemble."""
    rows = []
    for name in setup.candidates:
        done = done_trials(studies[name])
        pruned = sum(t.state.name == "PRUNED" for t in done)
        for gains in GAINS:
            for ens in ENSEMBLES:
                s = scores.get((name, gains, ens))
                if s is None:
                    continue
                lo, hi = wilson_interval(s.n_failed, s.n_cases)
                row = {"controller": name, "gains": gains, "ensemble": ens,
                       "trials": len(done), "pruned": pruned,
                       "best_trial": best[name].number if best[name] is not None else None,
                       "objective": s.objective, "value": s.value, "feasible": s.feasible,
                       "n_cases": s.n_cases, "n_failed": s.n_failed,
                       "n_skipped_infeasible": s.n_skipped,
                       "failure_pct": 100.0 * s.n_failed / max(s.n_cases, 1),
                       "failure_pct_ci_low": 100.0 * lo, "failure_pct_ci_high": 100.0 * hi}
                for k, (v, b) in s.constraints.items():
                    row[f"constraint:{k}"] = v
                rows.append(row)
    return rows


def held_out_paired(setup, tables) -> tuple[list[dict], dict]:
    """The paired comparisons (:func:`afsmc.campaign.paired.paired_rows`) of the tuned
    controllers on the held-out cases, and the best of each metric where one is separated
    (:func:`afsmc.campaign.paired.best_by_metric`); ([], {}) with fewer than two tuned
    controllers flown on them."""
    if not tables:
        return [], {}
    df = pa.concat_tables(tables).to_pandas()
    df = df[(df["ensemble"] == "held-out") & (df["gains"] == "tuned")]
    names = [n for n in setup.candidates if n in set(df["controller"])]
    if len(names) < 2:
        return [], {}
    rows = paired_rows(df, names, seed=setup.holdout_seed)
    return rows, best_by_metric(rows, names)


def _write_summary(tmp: Path, setup, studies, best, scores, refused,
                   others, tables=()) -> list[Path]:
    rows = summary_rows(setup, studies, best, scores)
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    csv_path = _write_csv(tmp / "summary.csv", rows, cols)
    paired, separated = held_out_paired(setup, list(tables))
    paired_path = tmp / "paired.csv"
    paired_path.write_text(paired_csv(paired))
    md_path = tmp / "summary.md"
    md_path.write_text(_markdown(setup, studies, best, scores, refused, others) + "\n"
                       + paired_markdown(paired, separated,
                                         scope="the held-out cases, tuned gains"))
    return [csv_path, paired_path, md_path]


def _markdown(setup, studies, best, scores, refused, others=()) -> str:
    t = setup.tuning
    spec = setup.plan.spec
    budgets = {n: len(done_trials(s)) for n, s in studies.items()}
    equal = len(set(budgets.values())) == 1
    def con(k):
        bound, kind, level = t.constraint(k)
        if k == "max_failure_pct":
            return f"failed cases <= {bound:g} %"
        how = "mean" if kind == "mean" else f"{kind} {level:g}"
        return f"{how} of {k} <= {bound:g}"
    cons = ", ".join(con(k) for k in t.constraints) or "none"
    out = [f"# Tuning on campaign {spec.name}", "",
           f"- objective: {describe_objective(t)}",
           f"- constraints: {cons} (a metric's over the cases that did not fail); a failed "
           f"case costs {t.failure_cost:g}"
           + ("; cases without a feasible trim are not scored" if t.skip_infeasible else ""),
           f"- sampler: {t.sampler}, seed {t.sampler_seed}"
           + (f", {t.startup_trials} random start-up trials" if t.sampler == "tpe" else ""),
           "- budget: " + ", ".join(f"{n} {k} trials" for n, k in budgets.items())
           + (" (equal)" if equal else " (UNEQUAL: run the same command again to complete)"),
           f"- tuning ensemble: the first {setup.n_tuning} cases of the campaign (seed "
           f"{spec.seed}, design {spec.design}); held-out ensemble: {setup.n_holdout} "
           + (f"fresh cases of the same factors (seed {setup.holdout_seed}), never seen in "
              "tuning" if setup.fresh_holdout_values else f"cases: the same grid of factor "
              f"values with fresh case seeds (seed {setup.holdout_seed}: sensor noise and "
              "wave phases)"),
           *([f"- **also in study.db, not in this run** (and not in best.toml): "
              f"{', '.join(others)}; run with --controllers "
              f"{','.join([*setup.candidates, *others])} "
              "to report them together"] if others else []),
           "", "J: the objective above (lower is better); *given*: the gains the campaign "
           "flies without tuning (trial 0). A held-out / tuning ratio of the tuned gains well "
           "above the given gains' ratio is the sign of gains fitted to the tuning cases.", "",
           "| controller | best trial | feasible trials | J tuning, tuned | J tuning, given | "
           "J held-out, tuned | J held-out, given | held-out / tuning, tuned | held-out / "
           "tuning, given | held-out failures, tuned (95 % CI) | held-out failures, given |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]

    def key(name):
        s = scores.get((name, "tuned", "held-out"))
        return (s is None, s.value if s else 0.0)
    def ratio(a, b):
        return b.objective / a.objective if a and b and a.objective > 0 else None

    def fails(sc):
        if not sc:
            return "n/a"
        lo, hi = wilson_interval(sc.n_failed, sc.n_cases)
        return f"{sc.n_failed}/{sc.n_cases} ({100 * lo:.2g}-{100 * hi:.2g} %)"

    def j(sc):
        if not sc:
            return "n/a"
        return short_number(sc.objective) + ("" if sc.feasible else " (infeasible)")
    for name in sorted(setup.candidates, key=key):
        tt, th = scores.get((name, "tuned", "tuning")), scores.get((name, "tuned", "held-out"))
        gt, gh = scores.get((name, "given", "tuning")), scores.get((name, "given", "held-out"))
        given = fails(gh) if gh else f"refused: {refused.get((name, 'given'), 'n/a')}"
        b = best[name]
        n_feasible = sum(bool(t.user_attrs.get("feasible"))
                         for t in completed_trials(studies[name]))
        feas = f"{n_feasible} / {budgets[name]}"
        out.append(f"| {name} | {b.number if b else 'none'} | {feas} | {j(tt)} | {j(gt)} | "
                   f"{j(th)} | {j(gh)} | {short_number(ratio(tt, th))} | "
                   f"{short_number(ratio(gt, gh))} | "
                   f"{fails(th)} | {given} |")
    pairs = paired_table(setup, scores)
    if pairs:
        ref = pairs[0][1]
        out += ["", f"Paired on the held-out cases (same cases, same seeds), tuned gains: J of "
                f"each controller minus J of {ref}, with a {LEVEL} bootstrap interval over the "
                "cases (an interval that excludes 0: the difference is not the luck of the "
                "draw):", "", f"| controller | J - J({ref}) | {LEVEL} interval |",
                "|---|---:|---|"]
        out += [f"| {n} | {d:+.4g} | [{lo:+.4g}, {hi:+.4g}] |" for n, _, d, lo, hi in pairs]
    gains = tuned_vs_given(setup, scores)
    if gains:
        out += ["", "Tuned minus given gains, paired on the held-out cases (negative: tuning "
                "helped):", "", f"| controller | J tuned - J given | {LEVEL} interval |",
                "|---|---:|---|"]
        out += [f"| {n} | {d:+.4g} | [{lo:+.4g}, {hi:+.4g}] |" for n, d, lo, hi in gains]
        worse = [n for n, d, lo, hi in gains if lo > 0]
        if worse:
            out += ["", "**The tuned gains are worse than the given ones on the held-out cases "
                    f"for {', '.join(worse)}** (the interval excludes 0): keep the given gains "
                    "for them, or search again with more trials or other bounds."]
    again = reproduced(best, scores)
    if again:
        out += ["", "Each best trial flown again on the tuning ensemble gives its recorded "
                "objective: " + ", ".join(f"{n} {'yes' if ok else 'NO'}"
                                          for n, ok in again.items()) + "."]
    skipped = {ens: max((sc.n_skipped for (_, _, e), sc in scores.items() if e == ens),
                        default=0) for ens in ENSEMBLES}
    if any(skipped.values()):
        out += ["", f"Cases without a feasible trim, not scored: {skipped['tuning']} of the "
                f"tuning ensemble, {skipped['held-out']} of the held-out ensemble."]
    out += ["", "## Search spaces and the gains found", ""]
    for name, cand in setup.candidates.items():
        b = best[name]
        out.append(f"**{name}** (given gains from {setup.gains_from[name]}; "
                   f"{budgets[name]} trials)")
        out += [f"- {line}" for line in describe(cand.params)]
        if b is not None:
            vals = values_of(b.params, cand.params)
            out.append("- best: " + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items()))
        reasons: dict[str, int] = {}
        for tr in done_trials(studies[name]):
            r = tr.user_attrs.get("pruned_reason")
            if r:
                reasons[r] = reasons.get(r, 0) + 1
        for r, k in sorted(reasons.items(), key=lambda kv: -kv[1])[:5]:
            out.append(f"- pruned {k}x: {r}")
        out.append("")
    return "\n".join(out) + "\n"


def paired_difference(a: np.ndarray, b: np.ndarray, kind: str, level: float, seed: int,
                      resamples: int = BOOTSTRAP_RESAMPLES) -> tuple[float, float, float]:
    """rho(a) - rho(b) over paired cases (the same cases and seeds under two controllers) and
    its 95 % percentile-bootstrap interval, resampling the cases: the campaign summary's
    :func:`afsmc.campaign.summary.paired_interval` with the objective's risk measure rho
    (:func:`afsmc.tune.objective.risk`) as the statistic."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), PAIRED_TAG]))
    return paired_interval(a, b, lambda x: risk(x, kind, level), rng, CONFIDENCE, resamples)


def paired_table(setup, scores) -> list[tuple[str, str, float, float, float]]:
    """(controller, reference, delta J, low, high) on the held-out ensemble, tuned gains:
    each controller against the one with the least held-out value (T-3)."""
    held = {n: sc for (n, g, e), sc in scores.items() if g == "tuned" and e == "held-out"}
    if len(held) < 2:
        return []
    ref = min(held, key=lambda n: (held[n].value, n))
    obj = setup.tuning.objective
    out = []
    for n, sc in held.items():
        if n == ref or len(sc.costs) != len(held[ref].costs):
            continue
        d, lo, hi = paired_difference(sc.costs, held[ref].costs, obj.risk, obj.level,
                                      setup.holdout_seed)
        out.append((n, ref, d, lo, hi))
    return out


def tuned_vs_given(setup, scores) -> list[tuple[str, float, float, float]]:
    """(controller, delta J, low, high): tuned minus given gains on the held-out cases,
    paired."""
    obj = setup.tuning.objective
    out = []
    for n in setup.candidates:
        t, g = scores.get((n, "tuned", "held-out")), scores.get((n, "given", "held-out"))
        if t is not None and g is not None and len(t.costs) == len(g.costs):
            out.append((n, *paired_difference(t.costs, g.costs, obj.risk, obj.level,
                                              setup.holdout_seed)))
    return out


def reproduced(best, scores) -> dict[str, bool]:
    """Whether each best trial, flown again on the tuning ensemble, gives the objective it
    recorded (bit for bit)."""
    return {n: scores[(n, "tuned", "tuning")].objective == b.user_attrs["objective"]
            for n, b in best.items()
            if b is not None and (n, "tuned", "tuning") in scores}


def _plot_convergence(tmp: Path, setup, studies) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for name, study in studies.items():
        done = completed_trials(study)
        if not done:
            continue
        k = np.array([t.number for t in done])
        obj = np.array([t.user_attrs["objective"] for t in done])
        feas = np.array([bool(t.user_attrs.get("feasible")) for t in done])
        line = ax.plot([], [], label=name if feas.any() else f"{name} (no feasible trial)")[0]
        ax.scatter(k[feas], obj[feas], s=9, alpha=0.45, color=line.get_color())
        ax.scatter(k[~feas], obj[~feas], s=9, alpha=0.45, facecolors="none",
                   edgecolors=line.get_color())
        best = np.minimum.accumulate(np.where(feas, obj, np.inf))
        ax.step(k, best, where="post", color=line.get_color())
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective J (dot: a trial, hollow: infeasible;\nline: best feasible so far)")
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(f"Tuning convergence, campaign {setup.plan.spec.name}", fontsize=10)
    if ax.get_legend_handles_labels()[0]:         # no study has a finished trial: no line
        ax.legend(fontsize=8)
    path = tmp / "convergence.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def importances(study) -> dict[str, float] | str:
    """PED-ANOVA importances of the study's parameters (Optuna's evaluator: how much each
    parameter's distribution differs between the best 10 % of trials and all of them), or
    why there are none."""
    import optuna
    if len(completed_trials(study)) < 4:
        return "fewer than 4 finished trials"
    try:
        return optuna.importance.get_param_importances(
            study, evaluator=optuna.importance.PedAnovaImportanceEvaluator())
    except (RuntimeError, ValueError) as exc:
        return str(exc)


def _plot_importance(tmp: Path, setup, studies) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(studies)
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.2 + 1.6 * n), layout="constrained",
                             squeeze=False)
    for ax, (name, study) in zip(axes[:, 0], studies.items()):
        imp = importances(study)
        ax.set_title(name, fontsize=9, loc="left")
        if isinstance(imp, str):
            ax.text(0.5, 0.5, f"no importances: {imp}", ha="center", va="center",
                    transform=ax.transAxes, fontsize=8)
            ax.set_axis_off()
            continue
        names = [k.replace(" magnitude", " (magnitude)") for k in imp]
        ax.barh(names[::-1], list(imp.values())[::-1])
        ax.tick_params(labelsize=7)
        ax.set_xlim(0, 1)
    axes[-1, 0].set_xlabel("importance (PED-ANOVA, normalised to sum 1)")
    path = tmp / "importance.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _write_manifest(tmp: Path, setup, studies, best, held, scores) -> Path:
    rec = {"command": "tune", "afsmc": __version__, "libraries": library_versions(),
           "command_line": command_line(),
           "campaign": setup.plan.spec.name, "source": setup.source,
           "campaign_fingerprint": setup.plan.fingerprint(),
           "fingerprints": setup.fingerprints,
           "tuning": setup.tuning.model_dump(mode="json"),
           "objective": describe_objective(setup.tuning),
           "tuning_cases": setup.n_tuning, "holdout_cases": setup.n_holdout,
           "holdout_seed": setup.holdout_seed,
           "holdout_fresh_factor_values": setup.fresh_holdout_values,
           "holdout_fingerprint": held.plan.fingerprint(),
           "trials": {n: len(done_trials(s)) for n, s in studies.items()},
           "best": {n: (None if b is None else {"trial": b.number,
                                                "objective": b.user_attrs["objective"],
                                                "feasible": b.user_attrs["feasible"],
                                                "table": b.user_attrs["table"]})
                    for n, b in best.items()},
           "best_reproduced": reproduced(best, scores),
           "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    path = tmp / "tuning.json"
    path.write_text(dumps_json(rec) + "\n")
    return path

