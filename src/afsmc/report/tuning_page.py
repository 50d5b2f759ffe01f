"""The page of a ``tune`` folder: the objective and constraints, tuned against given gains on
the tuning and the held-out ensemble, the convergence, the best gains."""
from __future__ import annotations

from ..errors import InputError
from .common import flat, provenance_section, ref
from .document import Para, Pre, Section, num, png_figure, table, text, verdict
from .folder import Folder


#: The columns of a tuning's summary.csv the page reads, and how each is read.
SUMMARY_COLUMNS = {"controller": "text", "gains": "text", "ensemble": "text",
                   "objective": "number", "value": "number", "feasible": "text",
                   "n_cases": "number", "n_failed": "number", "failure_pct": "number",
                   "failure_pct_ci_high": "number"}


def tune_page(folder: Folder, requirements=None):
    if requirements is not None:
        raise InputError("--requirements", "", "a folder of simulate, compare or campaign (a "
                         "tuning is judged by its own constraints)", "a tuning folder")
    rec = folder.json("tuning.json")
    head_row = folder.csv_rows("summary.csv")[:1]
    extra = {k: "number" for k in (head_row[0] if head_row else {})
             if k.startswith("constraint:")}
    rows = folder.csv_rows("summary.csv", {**SUMMARY_COLUMNS, **extra})
    t = rec["tuning"]
    head = Section("Tuning", "tuning").add(
        Para(f"Campaign {rec['campaign']} ({rec['source']}). Objective: {rec['objective']}. "
             f"Tuning ensemble: the first {rec['tuning_cases']} cases; held-out ensemble: "
             f"{rec['holdout_cases']} cases, seed {rec['holdout_seed']}"
             + (" (fresh factor values)" if rec.get("holdout_fresh_factor_values") else
                " (the same factor values, fresh case seeds)") + "."),
        table(("constraint", "bound"), [(k, text(flat(v))) for k, v in t["constraints"].items()],
              "Constraints (a trial that breaks one is infeasible)", "tuning.json"),
        table(("controller", "trials", "best trial", "best objective (tuning cases)",
               "feasible", "best reproduced when flown again"),
              [(n, num(rec["trials"][n]),
                num(b["trial"]) if b else text("none"),
                num(b["objective"], ref("tuning.json", "best", n, "objective")) if b
                else text("n/a"),
                verdict(b["feasible"]) if b else text("n/a"),
                verdict((rec.get("best_reproduced") or {}).get(n)))
               for n, b in rec["best"].items()], "Studies", "tuning.json"))
    cons = [k for k in (rows[0] if rows else {}) if k.startswith("constraint:")]
    body = []
    for i, r in enumerate(rows):
        key = (r["controller"], r["gains"], r["ensemble"])
        body.append((*key, num(r["objective"], ref("summary.csv", *key, "objective")),
                     num(r["value"], ref("summary.csv", *key, "value")),
                     verdict(r["feasible"].lower() == "true"),
                     num(r["n_cases"]), num(r["n_failed"]),
                     num(r["failure_pct"], ref("summary.csv", *key, "failure_pct")),
                     num(r["failure_pct_ci_high"],
                         ref("summary.csv", *key, "failure_pct_ci_high")),
                     *[num(r[c], ref("summary.csv", *key, c)) for c in cons]))
    res = Section("Tuned against given gains", "results").add(
        Para("Every controller's tuned gains (the best feasible trial) and its given gains "
             "(the scenario's, trial 0), on the tuning cases and on the held-out cases that "
             "no trial saw. The held-out rows are the check that the tuning did not fit the "
             "tuning cases only."),
        table(("controller", "gains", "ensemble", "objective", "objective + penalty",
               "feasible", "cases", "failed", "failed, %", "failed 95 % high, %",
               *[c.removeprefix("constraint:") for c in cons]), body,
              "Objective and constraints per controller, gains and ensemble", "summary.csv"),
        png_figure(folder.path / "convergence.png", "Convergence: objective of each trial and "
                                                    "the best so far"),
        png_figure(folder.path / "importance.png", "Which gains mattered (PED-ANOVA)"))
    texts = Section("The study's own summary and the best gains", "best")
    for name in ("summary.md", "best.toml"):
        if folder.has(name):
            texts.add(Pre((folder.path / name).read_text(), name))
    return (f"afsmc tune: {rec['campaign']}",
            [head, res, texts, provenance_section(rec, "tuning.json", None)])
