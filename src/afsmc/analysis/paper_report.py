"""``afsmc paper``: the paper's figures and Table 3, ours beside theirs."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..fuzzy.paper_units import aux_unit, main_unit
from ..outputs import write_json
from ..sim import SimResult
from ..scenario import Scenario
from ..scenario.controller_specs import SLIDING_TYPES
from .paper_setup import CASES, PUBLISHED, paper_scenario
from .plots import plot_control_surface, plot_membership, plot_responses

ERRORS = ("E_z", "E_u", "E_s")


def _pairs(z) -> list[list[float]]:
    return [[float(np.real(p)), float(np.imag(p))] for p in np.ravel(z)]


def design_record(scenario: Scenario) -> dict:
    """Everything design.json holds: model, transform, blocks, gains, diagnostics. For a
    controller that is not a sliding-mode one: the model and the controller's gains."""
    model = scenario.design_model()
    if scenario.spec.controller.type not in SLIDING_TYPES:
        return {"U": model.U, "parameter_set": model.params.name,
                "state": ["w", "q", "theta", "z"], "A": model.A.tolist(), "B": model.B.tolist(),
                "open_loop_poles": _pairs(np.sort_complex(np.linalg.eigvals(model.A))),
                "controller": scenario.controller().describe()}
    d = scenario.design()
    c = scenario.spec.controller
    rf = scenario.regular_form()
    return {
        "U": model.U, "parameter_set": model.params.name, "state": ["w", "q", "theta", "z"],
        "A": model.A.tolist(), "B": model.B.tolist(), "M": rf.M.tolist(),
        "A11": rf.A11.tolist(), "A12": rf.A12.ravel().tolist(), "A21": rf.A21.ravel().tolist(),
        "A22": float(rf.A22[0, 0]), "B2": float(rf.B2[0, 0]), "C1": d.C1.ravel().tolist(),
        "integral_action": c.integral_action,
        "K": float(d.K[0, 0]), "H": d.H.tolist(), "L": d.L.ravel().tolist(),
        "K_star": float(d.K_star[0, 0]), "Q": float(d.Q[0, 0]), "P": float(d.P[0, 0]),
        "riccati_residual": d.riccati_residual, "rho": d.rho, "sigma": d.sigma, "r_D2": d.r_D2,
        "sliding_poles": _pairs(d.sliding_poles),
        "open_loop_poles": _pairs(np.sort_complex(np.linalg.eigvals(model.A))),
        "orthogonality_residual": rf.orthogonality_residual,
        "transform": rf.method,
        "controller": scenario.controller().describe(),
    }


def _json_number(x: float):
    return float(x) if math.isfinite(x) else None


def table3_rows(results: dict[tuple[str, str], SimResult]) -> list[dict]:
    """One row per run: ours, the paper's where published, the SMC/AFSMC ratios."""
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
    """Run the paper's cases (the shipped paper scenarios) and write every artefact."""
    out.mkdir(parents=True, exist_ok=True)
    results = {(c, m): paper_scenario(c, m).run() for _, c, m in CASES}
    rows = table3_rows(results)
    paths = list(write_table3(rows, out))
    paths.append(write_json(out / "design.json", design_record(paper_scenario())))
    paths.append(plot_responses([("SMC, nominal model", results[("smc", "nominal")]),
                                 ("SMC, uncertain model", results[("smc", "uncertain")])],
                                out / "fig5.png", "Figure 5: SMC (eq. 30), nominal and uncertain"))
    paths.append(plot_responses([("AFSMC, uncertain model", results[("afsmc", "uncertain")])],
                                out / "fig6.png", "Figure 6: AFSMC (eq. 31), uncertain model"))
    main, aux = main_unit(), aux_unit()
    paths.append(plot_membership(main, out / "fig3.png",
                                 "Figure 3: main fuzzy unit (Table 1)",
                                 ["k1 s and k2 s_dot", "u_cr_dot / k3"]))
    paths.append(plot_membership(aux, out / "fig4.png",
                                 "Figure 4: auxiliary fuzzy unit (Table 2, completed)",
                                 ["a1 s", "a2 s_dot", "a3 (fraction of k3)"]))
    with_, without = (Scenario.load(n) for n in ("nonlinear_step_remedies",
                                                 "nonlinear_step_paper_gains"))
    paths.append(plot_responses([("paper gains, raw step", without.run()),
                                 ("anti-windup + reference generator + re-designed gains",
                                  with_.run())], out / "real_fins.png",
                                "Beyond the paper: nonlinear REMUS, +-15 deg stern planes"))
    paths.append(plot_control_surface(main, out / "main_unit_surface.png",
                                      "Main fuzzy unit: control surface",
                                      ["k1 s", "k2 s_dot", "u_cr_dot / k3"]))
    return rows, paths
