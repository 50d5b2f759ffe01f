"""``afsmc paper``: the paper's figures and Table 3, ours beside theirs."""
from __future__ import annotations

import csv
import math
from pathlib import Path

from ..fuzzy.paper_units import aux_unit, main_unit
from ..outputs import write_json
from ..sim import SimResult
from ..scenario import Scenario
from ..scenario.controller_specs import SLIDING_TYPES
from .evidence import checks_document, model_record, scenario_checks, sliding_record
from .paper_setup import CASES, PUBLISHED, paper_scenario
from .plots import (FigurePool, plot_control_surface, plot_membership, plot_responses,
                    prepare_fuzzy_figures)
from .provenance import run_manifest

ERRORS = ("E_z", "E_u", "E_s")


def design_record(scenario: Scenario) -> dict:
    """Everything design.json holds: model, transform, blocks, gains, diagnostics. For a
    controller that is not a sliding-mode one: the model and the controller's gains.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose design is recorded.

    Returns
    -------
    dict
        The design model (:func:`afsmc.analysis.evidence.model_record`), for a sliding-mode
        controller M, the blocks of eq. (7), B2 and the design chain
        (:func:`afsmc.analysis.evidence.sliding_record`), and the controller's
        :meth:`~afsmc.control.Controller.describe`.
    """
    model = model_record(scenario.design_model())
    if scenario.spec.controller.type not in SLIDING_TYPES:
        return {**model, "controller": scenario.controller().describe()}
    rf = scenario.regular_form()
    return {
        **model, "M": rf.M.tolist(),
        "A11": rf.A11.tolist(), "A12": rf.A12.ravel().tolist(), "A21": rf.A21.ravel().tolist(),
        "A22": float(rf.A22[0, 0]), "B2": float(rf.B2[0, 0]),
        "integral_action": scenario.spec.controller.integral_action,
        **sliding_record(scenario.design()),
        "orthogonality_residual": rf.orthogonality_residual,
        "transform": rf.method,
        "controller": scenario.controller().describe(),
    }


def _json_number(x: float):
    return float(x) if math.isfinite(x) else None


def table3_rows(results: dict[tuple[str, str], SimResult]) -> list[dict]:
    """One row per run: ours, the paper's where published, the SMC/AFSMC ratios.

    Parameters
    ----------
    results : dict
        (controller, model) -> the run, for each of the paper's cases (``CASES``).

    Returns
    -------
    list of dict
        Per case: case, controller, model, our E_z, E_u, E_s (eq. (32); None where not
        finite), the published ones (``paper_*``), the status and the window; the AFSMC row
        also holds the SMC / AFSMC ratios, ours and the paper's.
    """
    rows = []
    ours = {key: res.scenario_metrics(0) for key, res in results.items()}
    for case, ctrl, mdl in CASES:
        m = ours[(ctrl, mdl)]
        row = {"case": case, "controller": ctrl, "model": mdl}
        row.update({e: _json_number(m[e]) for e in ERRORS})
        pub = PUBLISHED.get((ctrl, mdl), {})
        row.update({f"paper_{e}": pub.get(e) for e in ERRORS})
        row["status"] = results[(ctrl, mdl)].message(0)
        row["window_s"] = list(results[(ctrl, mdl)].window)
        rows.append(row)
    smc, af = ours[("smc", "uncertain")], ours[("afsmc", "uncertain")]
    for row in rows:
        if (row["controller"], row["model"]) == ("afsmc", "uncertain"):
            for e in ERRORS:
                row[f"ratio_smc_over_afsmc_{e}"] = _json_number(smc[e] / af[e]) if af[e] else None
                p = PUBLISHED
                row[f"paper_ratio_smc_over_afsmc_{e}"] = (p[("smc", "uncertain")][e]
                                                          / p[("afsmc", "uncertain")][e])
    return rows


def write_table3(rows: list[dict], out: Path) -> tuple[Path, Path]:
    """table3.csv and table3.json of the rows of :func:`table3_rows`.

    Parameters
    ----------
    rows : list of dict
        The rows (:func:`table3_rows`).
    out : Path
        The folder to write into (it must exist).

    Returns
    -------
    csv_path, json_path : Path
        The two files (in the CSV, None is an empty cell and a list is space-separated).
    """
    keys = list(dict.fromkeys(k for row in rows for k in row))
    csv_path, json_path = out / "table3.csv", out / "table3.json"
    with csv_path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for row in rows:
            w.writerow({k: (" ".join(map(str, v)) if isinstance(v, list) else
                            ("" if row.get(k) is None else v)) for k, v in
                        ((k, row.get(k)) for k in keys)})
    write_json(json_path, rows)
    return csv_path, json_path


def format_table(rows: list[dict]) -> str:
    """Table 3 as fixed-width text: each error ours beside the paper's.

    Parameters
    ----------
    rows : list of dict
        The rows (:func:`table3_rows`).

    Returns
    -------
    str
        A header, a rule and one line per case (``-`` where a value is missing).
    """
    head = f"{'case':<5}{'controller':<11}{'model':<10}" + "".join(
        f"{e + ' ours':>12}{e + ' paper':>12}" for e in ERRORS)
    lines = [head, "-" * len(head)]
    for r in rows:
        cells = "".join(f"{_fmt(r[e]):>12}{_fmt(r['paper_' + e]):>12}" for e in ERRORS)
        lines.append(f"{r['case']:<5}{r['controller']:<11}{r['model']:<10}{cells}")
    return "\n".join(lines)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def run_paper(out: Path) -> tuple[list[dict], list[Path]]:
    """Run the paper's cases (the shipped paper scenarios) and write every artefact: Table 3,
    design.json, checks.json (:mod:`afsmc.analysis.evidence`), manifest.json
    (:mod:`afsmc.analysis.provenance`) and the figures.

    Parameters
    ----------
    out : Path
        The output folder (created if missing).

    Returns
    -------
    rows : list of dict
        Table 3 (:func:`table3_rows`).
    paths : list of Path
        The files written: table3.csv, table3.json, design.json, checks.json,
        manifest.json and the figures (fig5, fig6, fig3, fig4, real_fins,
        main_unit_surface).
    """
    out.mkdir(parents=True, exist_ok=True)
    main, aux = main_unit(), aux_unit()
    prepare_fuzzy_figures(main, aux)
    with FigurePool() as figures:           # the fuzzy units' figures draw while the cases fly
        figures.draw(plot_membership, main, out / "fig3.png",
                     "Figure 3: main fuzzy unit (Table 1)", ["k1 s and k2 s_dot", "u_cr_dot / k3"])
        figures.draw(plot_membership, aux, out / "fig4.png",
                     "Figure 4: auxiliary fuzzy unit (Table 2, completed)",
                     ["a1 s", "a2 s_dot", "a3 (fraction of k3)"])
        figures.draw(plot_control_surface, main, out / "main_unit_surface.png",
                     "Main fuzzy unit: control surface", ["k1 s", "k2 s_dot", "u_cr_dot / k3"])
        scenarios = {(c, m): paper_scenario(c, m) for _, c, m in CASES}
        results = {key: s.run() for key, s in scenarios.items()}
        figures.draw(plot_responses, [("SMC, nominal model", results[("smc", "nominal")]),
                                      ("SMC, uncertain model", results[("smc", "uncertain")])],
                     out / "fig5.png", "Figure 5: SMC (eq. 30), nominal and uncertain")
        figures.draw(plot_responses, [("AFSMC, uncertain model", results[("afsmc", "uncertain")])],
                     out / "fig6.png", "Figure 6: AFSMC (eq. 31), uncertain model")
        with_, without = (Scenario.load(n) for n in ("nonlinear_step_remedies",
                                                     "nonlinear_step_paper_gains"))
        figures.draw(plot_responses, [("paper gains, raw step", without.run()),
                                      ("anti-windup + reference generator + re-designed gains",
                                       with_.run())],
                     out / "real_fins.png",
                     "Beyond the paper: nonlinear REMUS, +-15 deg stern planes")
        rows = table3_rows(results)
        paths = list(write_table3(rows, out))
        paths.append(write_json(out / "design.json", design_record(paper_scenario())))
        labels = {(c, m): f"Case {case}: {c.upper()}, {m} model" for case, c, m in CASES}
        paths.append(write_json(out / "checks.json", checks_document([
            scenario_checks(s, [(labels[key], s.controller(), results[key])])
            for key, s in scenarios.items()])))
        paths.append(write_json(out / "manifest.json", run_manifest(
            "paper", [(labels[key], s) for key, s in scenarios.items()])))
        fig3, fig4, surface, fig5, fig6, fins = figures.paths()
    paths += [fig5, fig6, fig3, fig4, fins, surface]
    return rows, paths
