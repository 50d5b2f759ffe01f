"""Sections every report shares: provenance, the scenario, the design and its checks, and
the requirements' verdicts."""
from __future__ import annotations

from .document import Items, Para, Section, num, table, text, verdict
from .requirements import FAILURE, Verdict

STATE = ("w", "q", "theta", "z")


def ref(source: str, *path) -> str:
    """``file:key/key/...``: where a number of the page was read."""
    return f"{source}:" + "/".join(str(p) for p in path)


def flat(value) -> str:
    """A value as short text: numbers to 6 digits, lists in brackets, tables as k = v."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(flat(v) for v in value) + "]"
    if isinstance(value, dict):
        return ", ".join(f"{k} = {flat(v)}" for k, v in value.items())
    return "n/a" if value is None else str(value)


def provenance_section(manifest: dict | None, source: str, marker: dict | None) -> Section:
    """Versions, command line, time, and each scenario's name, source, seed and hash."""
    sec = Section("Provenance", "provenance")
    if manifest is None:
        sec.add(Para(f"This folder has no {source} (written by afsmc before reports existed): "
                     "only its marker is known: " + flat(marker or {}) + ".", "note"))
        return sec
    rows = [("afsmc", manifest.get("afsmc")),
            ("command line", manifest.get("command_line") or "not recorded"),
            ("written", manifest.get("written") or manifest.get("created"))]
    rows += [(k, v) for k, v in (manifest.get("libraries") or {}).items()]
    if "fingerprint" in manifest:
        rows.append(("campaign fingerprint (sha256)", manifest["fingerprint"]))
    sec.add(table(("item", "value"), [(k, text(v, "mono")) for k, v in rows],
                  "Software and command", source))
    scen = manifest.get("scenarios")
    if scen:
        sec.add(table(("run", "scenario", "source", "seed", "scenario sha256"),
                      [(s["label"], s["name"], s["source"], text(s["seed"]),
                        text(s["spec_sha256"], "mono")) for s in scen],
                      "Scenarios flown (the sha256 is of the validated document: every "
                      "default filled in, gains overlays applied)", source))
    return sec


def scenario_rows(spec: dict) -> list[tuple[str, str]]:
    """The settings of a scenario document a reviewer asks about first."""
    p, f, sens, d = (spec.get(k) or {} for k in ("plant", "fins", "sensors", "disturbance"))
    waves = d.get("waves") or {}
    mission = spec.get("mission") or {}
    noise = {k: v.get("noise_std") for k, v in sens.items() if isinstance(v, dict)}
    return [("name", spec.get("name")), ("description", spec.get("description")),
            ("duration, s / dt, s", f"{flat(spec.get('duration'))} / {flat(spec.get('dt'))}"),
            ("seed", spec.get("seed")),
            ("plant", f"{p.get('model')} ({p.get('parameters')}), U = {flat(p.get('speed'))} "
                      f"m/s, design point {p.get('design_point')}"),
            ("uncertainty", flat(spec.get("uncertainty"))),
            ("fins", f"max {flat(f.get('max_deg'))} deg (n/a: none), rate "
                     f"{flat(f.get('rate_deg_s'))} deg/s, tau {flat(f.get('tau'))} s"),
            ("sensor noise std", flat(noise)),
            ("waves", flat(waves) if waves else "none"),
            ("other disturbance", flat({k: v for k, v in d.items() if k != "waves"})),
            ("mission", flat(mission)),
            ("controller", flat(spec.get("controller")))]


def matrix_table(rows, caption: str, source: str, key: tuple, labels=STATE,
                 columns=None, row_vector: bool = False) -> object:
    """A matrix (list of lists), a vector as one column, or (``row_vector``) a vector as one
    row, with its cells' refs (``key/i/j`` of a matrix, ``key/i`` of a vector)."""
    if row_vector:
        body = [[text(labels[0])] + [num(v, ref(source, *key, j)) for j, v in enumerate(rows)]]
        return table(columns, body, caption, source)
    mat = [r if isinstance(r, list) else [r] for r in rows]
    columns = columns or (["row"] + (list(labels[:len(mat[0])]) if len(mat[0]) > 1
                                     else ["value"]))
    body = [[text(labels[i] if i < len(labels) else i)] +
            [num(v, ref(source, *key, i, j) if len(mat[0]) > 1 else ref(source, *key, i))
             for j, v in enumerate(r)] for i, r in enumerate(mat)]
    return table(columns, body, caption, source)


def _poles(pairs) -> str:
    return ", ".join(f"{re:.4g}" + (f" {'+' if im >= 0 else '-'} {abs(im):.4g}j" if im else "")
                     for re, im in pairs)


SLIDING_KEYS = (("K", "K = A22 + C1 A12 (eq. 10)"), ("K_star", "K* (eq. 13)"),
                ("Q", "Q (eq. 15)"), ("P", "P: K*' P + P K* - P B2 B2' P + Q = 0 (eq. 15)"),
                ("riccati_residual", "Riccati residual max|lhs| (eq. 15)"),
                ("rho", "rho (eq. 14)"), ("sigma", "sigma (eq. 14)"),
                ("r_D2", "r_D2 (eq. 14)"),
                ("boundary_layer", "boundary layer s_b = sqrt(2 rho sigma / lambda_min(Q)) "
                                   "(eq. 25, R17)"))


def design_section(checks: dict, source: str = "checks.json") -> Section:
    """Design model, each controller's design and the checks, from a checks document."""
    sec = Section("Design and its checks", "design")
    for i, sc in enumerate(checks["scenarios"]):
        key = ("scenarios", i)
        label = f" ({sc['scenario']})" if len(checks["scenarios"]) > 1 else ""
        m = sc["model"]
        sec.add(Para(f"Design model{label}: parameter set {m['parameter_set']}, U = "
                     f"{m['U']:g} m/s; open-loop poles {_poles(m['open_loop_poles'])}."))
        if i == 0 or m != checks["scenarios"][i - 1]["model"]:
            sec.add(matrix_table(m["A"], f"A of the design model{label} (eq. 4)", source,
                                 (*key, "model", "A"),
                                 columns=["row", *STATE]),
                    matrix_table(m["B"], f"B of the design model{label} (eq. 4)", source,
                                 (*key, "model", "B")))
        for j, run in enumerate(sc["runs"]):
            sec.add(*_controller_blocks(run, source, (*key, "runs", j)))
        sec.add(_checks_table(sc, source, key), *_trim_blocks(sc, source, key))
    return sec


def _controller_blocks(run: dict, source: str, key: tuple) -> list:
    out = []
    s = run.get("sliding")
    if s is None:
        gains = run["gains"]
        out.append(table(("gain", "value"), [(k, _gain_cell(v, source, (*key, "gains", k)))
                                             for k, v in gains.items()],
                         f"{run['label']}: {run['type']} gains", source))
        return out
    rows = [("sliding poles eig(A11 - A12 C1)", text(_poles(s["sliding_poles"]), "mono"))]
    rows += [(what, num(s[k], ref(source, *key, "sliding", k))) for k, what in SLIDING_KEYS]
    out.append(table(("quantity", "value"), rows,
                     f"{run['label']}: {run['type']} sliding-mode design (eqs. 6-15)", source))
    x1 = [f"x_hat{r + 1}" for r in range(len(s["C1"]))]
    for name, what in (("C1", "C1 (eq. 9)"), ("L", "L = A21 - A22 C1 + C1 H (eq. 10, R7)")):
        out.append(matrix_table(s[name], f"{run['label']}: {what}", source,
                                (*key, "sliding", name), labels=[name],
                                columns=["row", *x1], row_vector=True))
    out.append(matrix_table(s["H"], f"{run['label']}: H = A11 - A12 C1 (eq. 10)", source,
                            (*key, "sliding", "H"), labels=x1, columns=["row", *x1]))
    out.append(matrix_table(s["M"], f"{run['label']}: transform M (eq. 6, R5); rows: "
                            "x1_hat, x2_hat", source, (*key, "sliding", "M"),
                            labels=[f"x_hat{r + 1}" for r in range(len(s["M"]))],
                            columns=["row", *STATE, *(["zeta"] if len(s["M"]) == 5 else [])]))
    return out


def _gain_cell(value, source: str, key: tuple):
    """A gain: a number cell with its ref, or text (a list, a table, a name)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return num(value, ref(source, *key))
    return text(flat(value), "mono")


def _checks_table(sc: dict, source: str, key: tuple):
    rows = []
    for j, run in enumerate(sc["runs"]):
        s, r = run.get("sliding"), run.get("reaching")
        rk = (*key, "runs", j, "reaching")
        rows.append((run["label"], run["type"],
                     verdict(s["sliding_poles_stable"]) if s else text("n/a (not sliding mode)"),
                     num(s["riccati_residual"], ref(source, *key, "runs", j, "sliding",
                                                    "riccati_residual")) if s else text("n/a"),
                     num(r["outside"], ref(source, *rk, "outside")) if r else text("n/a"),
                     num(r["not_decreasing"], ref(source, *rk, "not_decreasing")) if r
                     else text("n/a"),
                     num(100 * r["share_not_decreasing"]) if r else text("n/a"),
                     text("; ".join(run.get("design_warnings", [])) or "none")))
    return table(("run", "controller", "sliding poles in the left half-plane",
                  "Riccati residual", "samples outside the boundary layer",
                  "of which V = s P s not decreasing", "share not decreasing, %",
                  "design warnings"), rows,
                 "Checks: the surface, eq. (15), and the reaching condition along the run "
                 "(eqs. 16, 25; reading R17)", source)


def _trim_blocks(sc: dict, source: str, key: tuple) -> list:
    if not sc["trim"]:
        return [Para(sc.get("trim_note") or "no trim")]
    rows = []
    for k, t in enumerate(sc["trim"]):
        tk = (*key, "trim", k)
        if "fin_deg" not in t:
            rows.append((t["flight"], "", "", "", "", "", verdict(False)))
            continue
        rows.append((t["flight"], num(t["fin_deg"], ref(source, *tk, "fin_deg")),
                     num(t["theta_deg"], ref(source, *tk, "theta_deg")),
                     num(t["fin_limit_deg"], ref(source, *tk, "fin_limit_deg")),
                     num(t["fin_margin_deg"], ref(source, *tk, "fin_margin_deg")),
                     num(t["fin_used_pct"], ref(source, *tk, "fin_used_pct")),
                     verdict(t["feasible"])))
    return [table(("flight", "fin trim, deg", "pitch trim, deg", "fin limit, deg",
                   "authority left, deg", "limit used by the trim, %", "feasible"), rows,
                  f"Trim and fin authority at {sc['speed']:g} m/s (the flights the run needs)",
                  source)]


def requirements_section(verdicts: list[Verdict], campaign: bool, source: str,
                         data: str) -> Section:
    """The requirements of the file ``source`` with pass/fail (and, for a campaign, at 95 %
    confidence), the values read from ``data``."""
    sec = Section("Requirements", "requirements")
    if not verdicts:
        return sec.add(Para("The file declares no [requirements] table (docs/report.md shows "
                            "how to add one, e.g. overshoot_pct = 10, failure_pct = 1)."))
    n_fail = sum(v.passed is False for v in verdicts)
    n_pass = sum(v.passed is True for v in verdicts)
    n_na = len(verdicts) - n_fail - n_pass
    sec.add(Para(f"{n_pass} of {len(verdicts)} checks pass" +
                 (f"; {n_fail} fail" if n_fail else "") +
                 (f"; {n_na} not measured by this command" if n_na else "") + ".",
                 "bad" if n_fail else "good"))
    cols = ["requirement", "controller", "value"]
    if campaign:
        cols += ["upper end of the 95 % interval"]
    cols += ["verdict"] + (["verdict at 95 % confidence"] if campaign else [])
    rows = []
    for v in verdicts:
        row = [v.requirement.text(campaign), v.controller,
               num(v.value, v.ref)]
        if campaign:
            row.append(num(v.upper))
        row.append(verdict(v.passed))
        if campaign:
            row.append(verdict(v.passed_confident))
        rows.append(row)
    sec.add(table(cols, rows, f"The requirements of {source}, checked", data))
    if any(v.requirement.metric == FAILURE for v in verdicts) and campaign:
        sec.add(Items(("The failure rate's interval is the 95 % Wilson score interval; a "
                       "median's or p95's the 95 % bootstrap interval of the summary; the "
                       "worst value has none (its verdict is the value's).",)))
    return sec

