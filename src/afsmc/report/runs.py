"""The pages of ``simulate``, ``compare`` and ``paper`` folders."""
from __future__ import annotations

import math

from ..analysis.metrics import METRICS as RUN_METRICS, worst_step
from ..analysis.paper_setup import READINGS
from ..campaign.columns import ONLINE_NAMES
from ..errors import InputError, short_repr
from .common import (design_section, provenance_section, ref, requirements_section,
                     scenario_rows)
from .document import Items, Para, Section, num, png_figure, table, text
from .folder import Folder, check_fields
from .navigation import compare_section, simulate_section
from .requirements import NOT_MEASURED, judge_run, parse_requirements

RUN_UNITS = dict(RUN_METRICS)


def _manifest(folder: Folder):
    return folder.json("manifest.json", required=False)


def _common_tail(folder: Folder, manifest) -> list[Section]:
    """Design, scenario settings and provenance (each when the folder holds its file)."""
    out = []
    checks = folder.json("checks.json", required=False)
    if checks is not None:
        out.append(design_section(checks))
    else:
        out.append(Section("Design and its checks", "design").add(Para(
            "This folder has no checks.json (written by afsmc before reports existed); run "
            "the command again to get the design and its checks here.", "note")))
    if manifest is not None:
        sec = Section("Scenario", "scenario")
        for s in manifest["scenarios"]:
            sec.add(table(("setting", "value"), scenario_rows(s["spec"]),
                          f"{s['label']}: {s['source']}", "manifest.json"))
        out.append(sec)
    out.append(provenance_section(manifest, "manifest.json",
                                  folder.json(".afsmc-output.json", required=False)))
    return out


def _requirements(manifest, judge, override, data: str) -> Section:
    """The first scenario's [requirements] (or ``override``: a table and its source), judged
    by ``judge(requirement)``."""
    reqs, source = (), "the scenario file"
    if override is not None:
        reqs, source = parse_requirements(*override), override[1]
    elif manifest is not None and manifest["scenarios"]:
        s = manifest["scenarios"][0]
        source = s["source"]
        reqs = parse_requirements(s["spec"].get("requirements"), source)
    return requirements_section([v for r in reqs for v in judge(r)], False, source, data)


#: The keys of a simulate folder's metrics.json the page reads, and their kinds.
METRICS_FIELDS = {"scenario": "text", "status": "text", "message": "text", "window": "list",
                  "window.0": "number", "window.1": "number", "metrics": "table"}


def _checked_metrics(folder: Folder) -> dict:
    """metrics.json, refused (naming the file and the key) where a hand edit broke it."""
    info = folder.json("metrics.json")
    source = str(folder.path / "metrics.json")
    check_fields(info, source, METRICS_FIELDS)
    for k, v in info["metrics"].items():
        values = v if isinstance(v, list) else [v]
        for x in values:
            if x is not None and not (isinstance(x, (int, float)) and not isinstance(x, bool)
                                      and math.isfinite(x)):
                raise InputError(source, f"metrics.{k}", "a finite number or null (as afsmc "
                                 "simulate writes it)", short_repr(v))
    if not isinstance(info.get("warnings", []), list):
        raise InputError(source, "warnings", "a list of strings", short_repr(info["warnings"]))
    return info


def simulate_page(folder: Folder, requirements=None) -> tuple[str, list[Section]]:
    info = _checked_metrics(folder)
    manifest = _manifest(folder)
    m = info["metrics"]

    def judge(r):
        key = r.metric if r.metric in m else ONLINE_NAMES.get(r.metric)
        value = m.get(key, NOT_MEASURED) if key else NOT_MEASURED
        return [judge_run(r, info["scenario"], info["status"] == "ok", value,
                          ref("metrics.json", "metrics", key))]

    res = Section("Result", "result").add(
        Para(f"Status: {info['message']}. Window of E_z, E_u, E_s: t in "
             f"[{info['window'][0]:g}, {info['window'][1]:g}] s.",
             "good" if info["status"] == "ok" else "bad"),
        *[Para(f"Feasibility warning: {w}", "note") for w in info.get("warnings", [])],
        table(("metric", "value"), [(k, num(v, ref("metrics.json", "metrics", k)))
                                    for k, v in m.items()],
              "Metrics of the run (docs/metrics.md; units: " + info.get("units", "") + ")",
              "metrics.json"),
        png_figure(folder.path / "response.png", "Depth, sliding variable (or pitch) and fin "
                                                 "angle against time"))
    nav = simulate_section(info)
    if nav is not None and (folder.path / "navigation.png").exists():
        nav = nav.add(png_figure(folder.path / "navigation.png", "The estimate against the "
                                 "truth: depth, heave velocity, the heave-force offset, the "
                                 "NIS and the covariance's trace"))
    return (f"afsmc simulate: {info['scenario']}",
            [_requirements(manifest, judge, requirements, "metrics.json"), res,
             *([nav] if nav is not None else []), *_common_tail(folder, manifest)])


def compare_page(folder: Folder, requirements=None) -> tuple[str, list[Section]]:
    rec = folder.json("comparison.json")
    manifest = _manifest(folder)
    ctrls = rec["controllers"]

    def value(c, k):
        v = c["metrics"].get(k)
        return worst_step(v) if isinstance(v, list) else v

    def judge(r):
        return [judge_run(r, c.get("label", c["name"]), c["status"] == "ok",
                          value(c, r.metric) if r.metric in c["metrics"] else NOT_MEASURED,
                          cell(i, c, r.metric).ref if r.metric in c["metrics"] else None)
                for i, c in enumerate(ctrls)]

    def cell(i, c, k):
        steps = isinstance(c["metrics"].get(k), list)          # the worst of its steps
        return num(value(c, k), ref("comparison.json", "controllers", i, "metrics", k,
                                    *(["worst-step"] if steps else [])))

    rows = [(f"{k}, {RUN_UNITS[k]}", *[cell(i, c, k) for i, c in enumerate(ctrls)])
            for k in RUN_UNITS]
    res = Section("Results", "results").add(
        Para(f"Every controller flew scenario {rec['scenario']} with seed {rec['seed']}: "
             f"{rec['common_random_numbers']}. Metrics with several depth steps show the worst "
             "step (comparison.csv has each step)."),
        table(("controller", "gains from", "status"),
              [(c.get("label", c["name"]), c["gains_from"], text(c["message"],
                                                 "pass" if c["status"] == "ok" else "fail"))
               for c in ctrls], "Controllers", "comparison.json"),
        table(("metric", *[c.get("label", c["name"]) for c in ctrls]), rows,
              "Metrics per controller (docs/metrics.md; lower is better, but for min_depth "
              "and min_clearance)", "comparison.json"),
        png_figure(folder.path / "overlay.png", "Depth, pitch and fin angle of every "
                                                "controller"),
        png_figure(folder.path / "metrics.png", "Each metric over the largest value"))
    notes = [f"{c.get('label', c['name'])}: {k}: {t}" for c in ctrls
             for k, t in c.get("notes", {}).items()]
    if notes:
        res.add(Para("Notes of the comparison:"), Items(tuple(notes)))
    nav = compare_section(rec)
    return (f"afsmc compare: {rec['scenario']}",
            [_requirements(manifest, judge, requirements, "comparison.json"), res,
             *([nav] if nav is not None else []), *_common_tail(folder, manifest)])


TABLE3 = ("E_z", "E_u", "E_s")


def paper_page(folder: Folder, requirements=None) -> tuple[str, list[Section]]:
    rows = folder.json("table3.json")
    manifest = _manifest(folder)
    body = []
    for i, r in enumerate(rows):
        cells = [r["case"], r["controller"], r["model"]]
        for e in TABLE3:
            cells += [num(r[e], ref("table3.json", i, e)),
                      num(r[f"paper_{e}"], ref("table3.json", i, f"paper_{e}"))]
        body.append(cells + [r["status"]])
    t3 = table(("case", "controller", "model",
                *[f"{e} {w}" for e in TABLE3 for w in ("ours", "paper")],
                "status"), body,
               "Table 3: ours beside the paper's (window t in [15, 50] s, reading R13; the "
               "nominal Case-1 run has no published row, R14)", "table3.json")
    last = next(i for i, r in enumerate(rows) if "ratio_smc_over_afsmc_E_z" in r)
    ratio = table(("error", "SMC / AFSMC ours", "SMC / AFSMC paper"),
                  [(e, num(rows[last][f"ratio_smc_over_afsmc_{e}"],
                           ref("table3.json", last, f"ratio_smc_over_afsmc_{e}")),
                    num(rows[last][f"paper_ratio_smc_over_afsmc_{e}"],
                        ref("table3.json", last, f"paper_ratio_smc_over_afsmc_{e}")))
                   for e in TABLE3],
                  "The paper's claim: AFSMC's errors below SMC's (uncertain model)",
                  "table3.json")
    figs = [("fig3.png", "Figure 3: the main fuzzy unit (Table 1)"),
            ("fig4.png", "Figure 4: the auxiliary fuzzy unit (Table 2, completed: R10)"),
            ("fig5.png", "Figure 5: SMC (eq. 30), nominal and uncertain model"),
            ("fig6.png", "Figure 6: AFSMC (eq. 31), uncertain model (finding R15)"),
            ("main_unit_surface.png", "The main unit's control surface"),
            ("real_fins.png", "Beyond the paper: nonlinear REMUS with +-15 deg stern planes")]
    res = Section("Table 3 and Figures 3-6", "table3").add(
        Para("The paper's runs are the shipped scenarios paper_case1_smc_nominal, "
             "paper_case1_smc_uncertain and paper_case2_afsmc_uncertain (docs/paper-reading.md "
             "says how each unclear point of the paper is read)."),
        t3, ratio, *[png_figure(folder.path / f, c) for f, c in figs])
    readings = Section("Readings of the paper behind these numbers", "readings").add(
        Para("Where the paper is damaged or silent, afsmc reads it as below; each reading is "
             "argued in docs/paper-reading.md under its tag."),
        table(("tag", "reading", "the numbers it acts on"),
              [(tag, title, acts or "none (a finding, not a choice)")
               for tag, title, acts in READINGS]))
    return ("afsmc paper: Chen et al. (2019) reproduced",
            [res, readings, *_common_tail(folder, manifest)])
