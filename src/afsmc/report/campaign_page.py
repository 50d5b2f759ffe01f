"""The page of a ``campaign`` folder: failures and metric distributions with their intervals,
the figures, the worst and the median case of each controller flown again, the design's
checks on the base scenario, and the requirements."""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..campaign.columns import METRICS
from .common import (design_section, provenance_section, ref, requirements_section,
                     scenario_rows)
from .document import Figure, Para, Section, num, png_figure, png_uri, shown, table, text
from .folder import Folder, check_fields
from .navigation import campaign_section
from .requirements import FAILURE, judge_statistic, parse_requirements

UNITS = dict(METRICS)
#: The metric that ranks the cases for "worst" and "median".
RANK_METRIC = "IAE"


#: The columns of a campaign's summary.csv and how each is read.
SUMMARY_COLUMNS = {"controller": "text", "statistic": "text", "metric": "text",
                   "value": "number", "ci_low": "number", "ci_high": "number", "n": "int"}
#: The keys of a campaign's manifest.json the page reads, and their kinds.
MANIFEST_FIELDS = {"campaign": "text", "controllers": "list", "n_cases": "int",
                   "design": "text", "seed": "int", "source": "text",
                   "base_scenario": "text", "scenario": "table", "fingerprint": "text",
                   "spec": "table", "spec.scenario": "text", "spec.factors": "table"}


class _Summary(dict):
    """summary.csv by (controller, statistic, metric); a missing row is an InputError
    naming the file and the row."""

    def __init__(self, rows, source: str):
        super().__init__(rows)
        self.source = source

    def __missing__(self, key):
        c, stat, metric = key
        raise InputError(self.source, "", f"a row for controller {c}, statistic {stat}"
                         + (f", metric {metric}" if metric else "") + " (as afsmc campaign "
                         "summary writes it)", "no such row")


def _summary(folder: Folder) -> dict[tuple[str, str, str], dict]:
    """summary.csv by (controller, statistic, metric), values as floats (None: empty)."""
    out = {}
    for r in folder.csv_rows("summary.csv", SUMMARY_COLUMNS):
        out[(r["controller"], r["statistic"], r["metric"])] = {
            **{k: r[k] for k in ("value", "ci_low", "ci_high")}, "n": r["n"]}
    return _Summary(out, str(folder.path / "summary.csv"))


def _sref(c: str, stat: str, metric: str, field: str) -> str:
    return ref("summary.csv", c, stat, metric or "-", field)


def _failures_table(summary, controllers):
    rows = []
    for c in controllers:
        s = summary[(c, "failure_rate", "")]
        rows.append((c, num(s["n"]), num(s["value"], _sref(c, "failure_rate", "", "value")),
                     num(s["ci_low"], _sref(c, "failure_rate", "", "ci_low")),
                     num(s["ci_high"], _sref(c, "failure_rate", "", "ci_high"))))
    return table(("controller", "runs", "failure rate (share)", "95 % Wilson low", "high"),
                 rows, "Failures: any status but ok (diverged, tracking lost, broke the surface, "
                 "struck the seabed)",
                 "summary.csv")


def _metrics_table(summary, controllers):
    metrics = list(dict.fromkeys(m for (_, st, m) in summary if st == "median"))
    rows = []
    for m in metrics:
        for c in controllers:
            md, p95, w = (summary.get((c, st, m)) for st in ("median", "p95", "worst"))
            if md is None:
                continue
            rows.append((f"{m}, {UNITS.get(m.strip('|'), '')}", c, num(md["n"]),
                         *[num(s[f], _sref(c, st, m, f)) for st, s in (("median", md),
                                                                      ("p95", p95))
                           for f in ("value", "ci_low", "ci_high")],
                         num(w["value"], _sref(c, "worst", m, "value"))))
    return table(("metric", "controller", "runs", "median", "95 % low", "high", "p95",
                  "95 % low", "high", "worst"), rows,
                 "Metrics over the runs that flew to the end: median and 95th percentile "
                 "with 95 % bootstrap intervals, and the worst value (no interval: the "
                 "bootstrap is not consistent for a maximum)", "summary.csv")


def _requirements(manifest, summary, controllers, override) -> Section:
    if override is not None:
        reqs, source = parse_requirements(*override), override[1]
    else:
        source = manifest["source"]
        reqs = parse_requirements(manifest["spec"].get("requirements"), source)
    verdicts = []
    for r in reqs:
        for c in controllers:
            if r.metric == FAILURE:
                s = summary[(c, "failure_rate", "")]
                v = judge_statistic(r, c, 100 * s["value"], 100 * s["ci_high"])
            else:
                m = "|steady_state_error|" if r.metric == "steady_state_error" else r.metric
                s = summary.get((c, r.statistic, m)) or {"value": None, "ci_high": None}
                v = judge_statistic(r, c, s["value"], s["ci_high"],
                                    _sref(c, r.statistic, m, "value"))
            verdicts.append(v)
    return requirements_section(verdicts, True, source, "summary.csv")


def _pick_cases(df, controller: str) -> list[tuple[str, int]]:
    """("worst", case) and ("median", case) of ``controller`` by RANK_METRIC among the runs
    that flew to the end; a failed run, if any, is the worst."""
    sub = df[df["controller"] == controller]
    failed = sub[sub["failed"]]
    flown = sub[np.isfinite(sub[RANK_METRIC].to_numpy(dtype=float))]
    out = []
    if len(failed):
        out.append(("worst (failed)", int(failed["case"].iloc[0])))
    elif len(flown):
        out.append(("worst", int(flown.loc[flown[RANK_METRIC].idxmax(), "case"])))
    if len(flown):
        order = flown.sort_values([RANK_METRIC, "case"], kind="stable")
        out.append(("median", int(order["case"].iloc[(len(order) - 1) // 2])))
    return out


def _fly_again(plan, df, controller: str, what: str, case: int):
    """One case of one controller flown again with logging: its table row and the run."""
    scenario = plan.case_scenario(case)
    ctrl, _ = scenario.controller_named(controller)
    res = scenario.run(controller=ctrl, warn=False)
    row = df[(df["controller"] == controller) & (df["case"] == case)].iloc[0]
    stored = float(row[RANK_METRIC]) if row[RANK_METRIC] is not None else math.nan
    flew = bool(res.flew_to_end[0])
    again = res.scenario_metrics(0)[RANK_METRIC] if flew else math.nan
    same = str(row["status"]) == res.status[0].name.lower() and (
        stored == again or (math.isnan(stored) and math.isnan(again)))
    cells = (controller, what, num(case), num(row["seed"]), text(row["status"]),
             num(stored, ref("chunks", controller, case, RANK_METRIC)), text(res.message(0)),
             num(again), text("yes, exactly" if same else "NO", "pass" if same else "fail"))
    return cells, (f"{controller}, {what} case {case}", ctrl, res)


def _resimulated(manifest, df, controllers) -> tuple[Section, dict | None]:
    """Fly the worst and median case of each controller again (logged) and plot them; the
    table says whether each run reproduces the campaign's numbers exactly."""
    from ..analysis.evidence import checks_document, scenario_checks
    from ..campaign.plan import plan_from_manifest
    sec = Section("The worst and the median case, flown again", "cases")
    plan = plan_from_manifest(manifest)
    if plan.fingerprint() != manifest["fingerprint"]:
        sec.add(Para("The files this campaign depends on (a parameter set, a seabed profile) "
                     "changed since it ran: the cases below are flown with today's files and "
                     "may not reproduce the table.", "bad"))
    rows, runs, figures = [], [], []
    import sys

    from tqdm import tqdm                 # progress: the first flight of a type compiles
    for c in tqdm(controllers, desc="afsmc report: flying the worst and median cases again",
                  unit="controller", file=sys.stderr, dynamic_ncols=True):
        flown = [_fly_again(plan, df, c, what, case) for what, case in _pick_cases(df, c)]
        rows += [cells for cells, _ in flown]
        runs += [run for _, run in flown]
        if flown:
            figures.append(_plot([(label, res) for _, (label, _, res) in flown],
                                 f"{c}: the worst and the median case by {RANK_METRIC}"))
    sec.add(table(("controller", "case", "number", "seed", "status in the table",
                   f"{RANK_METRIC} in the table", "status flown again",
                   f"{RANK_METRIC} flown again", "reproduced"), rows,
                  f"Cases flown again (ranked by {RANK_METRIC}); the table's numbers are read "
                  "from the campaign's Parquet files", "chunks/*.parquet"), *figures)
    checks = checks_document([scenario_checks(plan.case_scenario(0), runs)]) if runs else None
    return sec, checks


def _plot(runs, title) -> Figure:
    """plot_responses into an inlined PNG (it writes a file: a temporary one)."""
    import tempfile
    from pathlib import Path

    from ..analysis.plots import plot_responses
    with tempfile.TemporaryDirectory() as tmp:
        path = plot_responses(runs, Path(tmp) / "cases.png", title)
        return Figure(png_uri(path.read_bytes()), title)


#: The columns of paired.csv the page reads (afsmc.campaign.paired.COLUMNS).
PAIRED_COLUMNS = {"metric": "text", "a": "text", "b": "text", "better": "text", "n": "int",
                  "difference": "number", "ci_low": "number", "ci_high": "number",
                  "wins": "int", "ties": "int", "losses": "int", "p_holm": "number"}
#: The columns of sensitivity.csv the page reads (afsmc.campaign.sensitivity).
SENSITIVITY_COLUMNS = {"controller": "text", "metric": "text", "factor": "text",
                       "method": "text", "n": "int", "S1": "number", "S1_ci_low": "number",
                       "S1_ci_high": "number", "ST": "number"}
#: The metric the page's pair table and "what matters" show.
ANSWER_METRIC = "IAE"


def _nan(v):
    return math.nan if v is None else float(v)


def _answer(folder: Folder, controllers) -> Section | None:
    """The answer of the campaign's summary (paired comparisons, where each controller wins,
    what matters) from paired.csv, conditional.png, winner_map.png and sensitivity.csv;
    None for a folder written before them."""
    from ..campaign.paired import best_by_metric, verdict
    if not folder.has("paired.csv"):
        return None
    rows = [{**r, **{k: _nan(r[k]) for k in ("difference", "ci_low", "ci_high", "p_holm")}}
            for r in folder.csv_rows("paired.csv", PAIRED_COLUMNS)]
    sec = Section("The answer", "answer").add(Para(
        "Every controller flew the same cases: each pair is compared case by case (median "
        "paired difference with its 95 % bootstrap interval, Wilcoxon signed-rank p-value "
        "Holm-adjusted over the pairs of a metric; failures: McNemar). A controller is best "
        "only where it is separated from every other one (summary.md, docs/campaigns.md)."))
    if rows and len(controllers) > 1:
        best = best_by_metric(rows, controllers)
        sec.add(table(("metric", "best (separated from every other controller)"),
                      [(m, b or "none separated") for m, b in best.items()],
                      "Best on each metric", "paired.csv"))
        pairs = [r for r in rows if r["metric"] == ANSWER_METRIC]
        sec.add(table(("pair (a - b)", "n", "median a - b [95 %]", "a better / tied / worse",
                       "p (Holm)", "separated"),
                      [(f"{r['a']} - {r['b']}", num(r["n"]),
                        f"{shown(r['difference'])} [{shown(r['ci_low'])}, "
                        f"{shown(r['ci_high'])}]",
                        f"{r['wins']} / {r['ties']} / {r['losses']}",
                        num(r["p_holm"], ref("paired.csv", r["a"], r["b"], ANSWER_METRIC, "p_holm")),
                        verdict(r) or "no") for r in pairs],
                      f"{ANSWER_METRIC}, every pair", "paired.csv"))
    for name, caption in (("conditional.png", f"Where each controller wins: {ANSWER_METRIC} "
                           "per bin of each factor (background: the bin's winner, grey where "
                           "none is separated)"),
                          ("winner_map.png", "The winner over two factors")):
        fig = png_figure(folder.path / name, caption)
        if fig is not None:
            sec.add(fig)
    if folder.has("sensitivity.csv"):
        srows = [r for r in folder.csv_rows("sensitivity.csv", SENSITIVITY_COLUMNS)
                 if r["metric"] == ANSWER_METRIC and r["S1"] is not None]
        top = {}
        for r in srows:
            if r["controller"] not in top or r["S1"] > top[r["controller"]]["S1"]:
                top[r["controller"]] = r
        if top:
            sec.add(table(("controller", "factor with the largest S1", "S1 [95 %]", "method"),
                          [(c, r["factor"], f"{shown(r['S1'])} ["
                            f"{shown(r['S1_ci_low'])}, {shown(r['S1_ci_high'])}]",
                            r["method"].split(":")[0]) for c, r in top.items()],
                          f"What matters to {ANSWER_METRIC}", "sensitivity.csv"))
    return sec


def campaign_page(folder: Folder, requirements=None, resimulate: bool = True):
    from ..campaign.store import load
    manifest = folder.json("manifest.json")
    check_fields(manifest, str(folder.path / "manifest.json"), MANIFEST_FIELDS)
    for i, c in enumerate(manifest["controllers"]):
        if not isinstance(c, str):
            raise InputError(str(folder.path / "manifest.json"), f"controllers.{i}",
                             "a controller name (a string)", repr(c))
    if not folder.has("summary.csv"):
        raise InputError(str(folder.path / "summary.csv"), "", "a finished campaign (its "
                         "summary is written at the end of afsmc campaign run)",
                         "no summary.csv: run the same command again to finish it")
    summary = _summary(folder)
    controllers = manifest["controllers"]
    spec = manifest["spec"]
    head = Section("Campaign", "campaign").add(
        Para(f"{manifest['n_cases']:,} cases x {len(controllers)} controllers "
             f"({', '.join(controllers)}); design {manifest['design']}, seed "
             f"{manifest['seed']}; base scenario {spec['scenario']}. Every controller flies "
             "the same cases with the same seeds (common random numbers)."))
    if spec.get("factors"):
        head.add(table(("factor", "distribution", "parameters"),
                       [(k, f["distribution"], ", ".join(f"{p} = {v}" for p, v in f.items()
                                                         if p != "distribution"))
                        for k, f in spec["factors"].items()], "Factors", "manifest.json"))
    res = Section("Results", "results").add(
        _failures_table(summary, controllers), _metrics_table(summary, controllers),
        png_figure(folder.path / "ecdf.png", "Empirical distribution functions"),
        png_figure(folder.path / "failure_map.png", "The cases over the two factors most "
                                                    "associated with failure (or IAE)"))
    sections = [_requirements(manifest, summary, controllers, requirements), head, res]
    answer = _answer(folder, controllers)
    if answer is not None:
        sections.append(answer)
    df = load(folder.path)
    nav = campaign_section(df)
    if nav is not None:
        sections.append(nav)
    if resimulate:
        cases, checks = _resimulated(manifest, df, controllers)
        sections.append(cases)
        if checks is not None:
            design = design_section(checks, "the cases flown again (computed by this report)")
            design.blocks.insert(0, Para("The design of each controller on the campaign's "
                                         "first case, and the reaching check along the "
                                         "worst and median runs flown above (computed by "
                                         "this report with afsmc.analysis.evidence; no file "
                                         "of the folder holds them)."))
            sections.append(design)
    else:
        sections.append(Section("The worst and the median case", "cases").add(Para(
            "Not flown again (--no-resimulate): no design checks or case plots.", "note")))
    sections.append(Section("Base scenario", "scenario").add(
        table(("setting", "value"), scenario_rows(_validated(manifest)),
              f"Base scenario: {manifest['base_scenario']}", "manifest.json")))
    sections.append(provenance_section(manifest, "manifest.json", None))
    return f"afsmc campaign: {manifest['campaign']}", sections


def _validated(manifest) -> dict:
    """The base scenario document with every default filled in (as the runs saw it, before
    the factors)."""
    from pathlib import Path

    from ..analysis.provenance import spec_document
    from ..scenario import Scenario
    where = manifest["base_scenario"]
    return spec_document(Scenario.from_dict(manifest["scenario"], Path(where).parent, where))
