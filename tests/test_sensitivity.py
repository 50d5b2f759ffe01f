"""What matters (afsmc.campaign.sensitivity) and the saltelli design (afsmc.campaign.plan).

The estimators are checked on synthetic tables shaped like a campaign's (columns case,
controller, failed, the factors' dotted keys, metrics) against analytic indices: the Ishigami
function on the saltelli design's own points, a linear model on Latin hypercube and Monte
Carlo samples. One small real campaign runs on the saltelli design.
"""
import csv
import math

import numpy as np
import pandas as pd
import pytest

from afsmc.campaign.plan import factor_values, load_plan, plan_from_manifest, unit_points
from afsmc.campaign.sensitivity import (COLUMNS, NO_TOTAL, RBD_MIN_RUNS, failure_ranking_note,
                                        sensitivity_markdown, sensitivity_rows,
                                        write_sensitivity_csv)
from afsmc.campaign.spec import CampaignSpec, parse_campaign, saltelli_base_size
from afsmc.errors import InputError

PI = math.pi


def _spec(design, cases, factors, seed=11):
    return CampaignSpec.model_validate({
        "schema_version": 1, "name": "synthetic", "scenario": "x.toml",
        "controllers": ["pid", "lqr"], "cases": cases, "seed": seed, "design": design,
        "factors": factors})


def _uniform(names, low, high):
    return {k: {"distribution": "uniform", "low": low, "high": high} for k in names}


def _table(spec, model, controllers=("pid",)):
    """A campaign-shaped table: every case flown by every controller, metric = model(x)."""
    x = factor_values(spec, unit_points(spec))
    frames = []
    for c in controllers:
        frame = pd.DataFrame(x, columns=list(spec.factor_names))
        frame.insert(0, "controller", c)
        frame.insert(0, "case", np.arange(spec.n_cases))
        frame["IAE"] = model(x)
        frame["failed"] = False
        frame["status"] = "ok"
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def _manifest(spec):
    return {"design": spec.design, "factors": list(spec.factor_names),
            "n_cases": spec.n_cases}


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a=7.0, b=0.1):
    """Analytic S1 and ST of the Ishigami function on U(-pi, pi)^3."""
    v1 = 0.5 * (1 + b * PI**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * PI**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


# -- the saltelli design --------------------------------------------------------------------
def _raw(cases, n_factors=4, design="saltelli"):
    return {"schema_version": 1, "name": "s", "scenario": "x.toml", "controllers": ["pid"],
            "cases": cases, "seed": 3, "design": design,
            "factors": _uniform([f"f.k{j}" for j in range(n_factors)], 0.0, 1.0)}


@pytest.mark.parametrize("cases", [95, 97, 100, 144, 5, 6 * 3, 6 * 12])
def test_saltelli_refuses_cases_not_n_d_plus_2_with_n_a_power_of_two(cases):
    with pytest.raises(InputError) as err:
        parse_campaign(_raw(cases), "c.toml")
    e = err.value
    assert e.source == "c.toml" and e.key == "cases"
    assert "N (d + 2) of the 4 factors + 2 with N a power of two" in e.expected
    assert str(cases) in e.found
    # the sizes offered are valid ones, about the one found
    offered = [int(s.replace(",", "")) for s in e.expected.split(": ")[-1].split(", ")
               if s.replace(",", "").isdigit()]
    assert offered and all(saltelli_base_size(4, s) for s in offered)
    assert any(s > cases for s in offered)


def test_saltelli_message_names_the_sizes_near_the_one_found():
    with pytest.raises(InputError) as err:
        parse_campaign(_raw(100), "c.toml")
    assert "..., 96, 192, 384, ..." in err.value.expected


@pytest.mark.parametrize("cases", [6, 12, 96, 192, 6 * 1024])
def test_saltelli_accepts_n_d_plus_2(cases):
    spec = parse_campaign(_raw(cases), "c.toml")
    assert unit_points(spec).shape == (cases, 4)


def test_saltelli_needs_a_factor():
    raw = {**_raw(8), "factors": {}}
    with pytest.raises(InputError) as err:
        parse_campaign(raw, "c.toml")
    assert err.value.key == "factors"


def test_saltelli_points_are_salib_blocks_deterministic_for_a_seed():
    """Rows come in blocks A, AB_1 .. AB_d, B (AB_j: A with column j from B), in [0, 1); the
    same seed gives the same points, another seed others."""
    spec = parse_campaign(_raw(6 * 16), "c.toml")
    u = unit_points(spec)
    assert ((u >= 0) & (u < 1)).all()
    blocks = u.reshape(16, 6, 4)
    a, b = blocks[:, 0], blocks[:, 5]
    for j in range(4):
        expect = a.copy()
        expect[:, j] = b[:, j]
        np.testing.assert_array_equal(blocks[:, 1 + j], expect)
    np.testing.assert_array_equal(u, unit_points(parse_campaign(_raw(6 * 16), "c.toml")))
    other = parse_campaign({**_raw(6 * 16), "seed": 4}, "c.toml")
    assert not np.allclose(u, unit_points(other))


SALTELLI_CAMPAIGN = """
schema_version = 1
name = "saltelli_small"
scenario = "base.toml"
controllers = ["pid"]
cases = 16
seed = 21
chunk_size = 5
design = "saltelli"

[factors."disturbance.waves.Hs"]
distribution = "uniform"
low = 0.0
high = 2.0

[factors."plant.initial.z"]
distribution = "uniform"
low = 6.0
high = 9.0
"""


def _saltelli_campaign(tmp_path):
    from test_campaign import BASE
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "s.toml"
    path.write_text(SALTELLI_CAMPAIGN)
    return path


def test_saltelli_case_values_identical_when_the_plan_is_made_again(tmp_path):
    path = _saltelli_campaign(tmp_path)
    plan, again = load_plan(path), load_plan(path)
    np.testing.assert_array_equal(plan.values, again.values)
    assert plan.values.shape == (16, 2)
    manifest = {"spec": plan.spec.model_dump(mode="json"), "source": str(path),
                "scenario": plan.base_raw, "base_scenario": plan.base_source}
    rebuilt = plan_from_manifest(manifest)
    for i in (0, 7, 15):
        assert rebuilt.case_document(i) == plan.case_document(i)


def test_a_small_saltelli_campaign_runs_and_is_analysed(tmp_path):
    from afsmc.campaign import load, run_campaign
    plan = load_plan(_saltelli_campaign(tmp_path))
    run_campaign(plan, tmp_path / "out", progress=False)
    df = load(tmp_path / "out")
    assert len(df) == 16
    rows = sensitivity_rows(df, plan, ["pid"], metrics=("IAE", "rms_fin"), seed=1)
    assert [(r["metric"], r["factor"]) for r in rows] == [
        (m, f) for m in ("IAE", "rms_fin") for f in plan.spec.factor_names]
    for r in rows:
        assert r["n"] == 16
        if df["IAE"].notna().all():
            assert r["method"].startswith("sobol") and r["ST"] is not None
        else:
            assert r["method"].startswith("not computed")


# -- the estimators -------------------------------------------------------------------------
def test_sobol_indices_of_ishigami_on_the_saltelli_design():
    """N = 1024 (5,120 runs): each estimate within 1.5 times its reported 95 % half-width of
    the analytic value (about 2.9 bootstrap standard deviations: a failure would be a
    p < 0.004 event for any one index, not seed luck), and the intervals narrow (< 0.1)."""
    names = ("x.a", "x.b", "x.c")
    spec = _spec("saltelli", 1024 * 5, _uniform(names, -PI, PI))
    df = _table(spec, ishigami)
    rows = sensitivity_rows(df, _manifest(spec), ["pid"], metrics=("IAE",), seed=2)
    s1, st = ishigami_indices()
    assert np.allclose(s1, (0.314, 0.442, 0.0), atol=1e-3)
    assert np.allclose(st, (0.558, 0.442, 0.244), atol=1e-3)
    assert [r["factor"] for r in rows] == list(names)
    for j, r in enumerate(rows):
        assert r["method"].startswith("sobol") and r["n"] == 5120
        for key, true in (("S1", s1[j]), ("ST", st[j])):
            half = (r[f"{key}_ci_high"] - r[f"{key}_ci_low"]) / 2
            assert 0 < half < 0.1
            assert abs(r[key] - true) <= 1.5 * half, (key, j, r)
    again = sensitivity_rows(df, _manifest(spec), ["pid"], metrics=("IAE",), seed=2)
    assert again == rows                                   # seeded intervals


@pytest.mark.parametrize("design", ["latin_hypercube", "monte_carlo"])
def test_rbd_fast_on_a_linear_model_ranks_x1_first_and_x3_near_zero(design):
    """Y = 3 x1 + x2 on U(0, 1)^3: S1 = (0.9, 0.1, 0); no total index off the saltelli design."""
    names = ("m.x1", "m.x2", "m.x3")
    spec = _spec(design, 1000, _uniform(names, 0.0, 1.0))
    df = _table(spec, lambda x: 3 * x[:, 0] + x[:, 1])
    rows = sensitivity_rows(df, spec_plan(spec), ["pid"], metrics=("IAE",), seed=0)
    by = {r["factor"]: r for r in rows}
    assert max(by, key=lambda f: by[f]["S1"]) == "m.x1"
    assert abs(by["m.x1"]["S1"] - 0.9) < 0.05
    assert abs(by["m.x2"]["S1"] - 0.1) < 0.05
    assert abs(by["m.x3"]["S1"]) < 0.05
    assert by["m.x3"]["S1_ci_low"] <= 0.02
    for r in rows:
        assert r["method"].startswith("rbd_fast") and NO_TOTAL in r["method"]
        assert r["ST"] is None and r["ST_ci_low"] is None and r["n"] == 1000


def spec_plan(spec):
    """An object with a ``spec``, as a CampaignPlan is."""
    class Plan:
        pass
    p = Plan()
    p.spec = spec
    return p


def test_rbd_fast_ties_of_a_choice_factor_do_not_alias_the_design_order():
    """A grid, first factor slowest: sorted on the second factor the ties are in the order of
    the first, whose pattern would alias into RBD-FAST's spectrum; the shuffle breaks it."""
    grid = {"g.a": {"distribution": "grid", "values": list(np.linspace(0, 1, 40))},
            "g.b": {"distribution": "grid", "values": [0.0, 1.0, 2.0, 3.0, 4.0]}}
    spec = CampaignSpec.model_validate({
        "schema_version": 1, "name": "g", "scenario": "x.toml", "controllers": ["pid"],
        "seed": 1, "design": "grid", "factors": grid})
    df = _table(spec, lambda x: np.sin(2 * PI * 3 * x[:, 0]))
    rows = sensitivity_rows(df, _manifest(spec), ["pid"], metrics=("IAE",), seed=0)
    by = {r["factor"]: r for r in rows}
    assert by["g.a"]["S1"] > 0.8
    assert abs(by["g.b"]["S1"]) < 0.1


def test_null_metrics_on_saltelli_not_computed_and_elsewhere_dropped():
    names = ("x.a", "x.b", "x.c")
    spec = _spec("saltelli", 64 * 5, _uniform(names, -PI, PI))
    df = _table(spec, ishigami, controllers=("pid", "lqr"))
    cut = df.index[(df["controller"] == "pid")][[3, 10, 11]]
    df.loc[cut, "IAE"] = np.nan
    df.loc[cut, "failed"] = True
    rows = sensitivity_rows(df, _manifest(spec), ["pid", "lqr"], metrics=("IAE",))
    pid = [r for r in rows if r["controller"] == "pid"]
    lqr = [r for r in rows if r["controller"] == "lqr"]
    assert all(r["method"].startswith("not computed: 3 runs failed or have no value") for r in pid)
    assert all(r["S1"] is None and r["ST"] is None for r in pid)
    assert all(r["method"].startswith("sobol") and r["ST"] is not None for r in lqr)
    # a case that did not run at all
    short = df[~((df["controller"] == "lqr") & (df["case"] == 5))]
    rows = sensitivity_rows(short, _manifest(spec), ["lqr"], metrics=("IAE",))
    assert all("1 of 320 cases have no run" in r["method"] for r in rows)

    lhs = _spec("latin_hypercube", 400, _uniform(names, -PI, PI))
    df = _table(lhs, ishigami)
    df.loc[[0, 5, 9, 100], "IAE"] = np.nan
    rows = sensitivity_rows(df, _manifest(lhs), ["pid"], metrics=("IAE",))
    assert all(r["n"] == 396 and "4 runs that failed or have no value left out" in r["method"]
               for r in rows)
    assert all(r["S1"] is not None for r in rows)
    few = _table(_spec("monte_carlo", RBD_MIN_RUNS - 1, _uniform(names, -PI, PI)), ishigami)
    rows = sensitivity_rows(few, {"design": "monte_carlo", "factors": list(names),
                                  "n_cases": RBD_MIN_RUNS - 1}, ["pid"], metrics=("IAE",))
    assert all(r["method"].startswith("not computed") and r["S1"] is None for r in rows)


def test_missing_metric_or_factor_column_is_refused():
    spec = _spec("latin_hypercube", 200, _uniform(("m.x1",), 0.0, 1.0))
    df = _table(spec, lambda x: x[:, 0])
    with pytest.raises(InputError) as err:
        sensitivity_rows(df, _manifest(spec), ["pid"], metrics=("nope",))
    assert err.value.key == "metrics" and "'nope'" in err.value.found
    with pytest.raises(InputError) as err:
        sensitivity_rows(df.drop(columns=["m.x1"]), _manifest(spec), ["pid"],
                         metrics=("IAE",))
    assert err.value.key == "factors"


# -- the failure note -----------------------------------------------------------------------
def _failures(k, n=1200):
    failed = np.zeros(n, dtype=bool)
    failed[np.random.default_rng(0).choice(n, k, replace=False)] = True
    return pd.DataFrame({"failed": failed,
                         "status": np.where(failed, "diverged", "ok")})


def test_failure_note_present_for_4_failures_in_1200_absent_for_300():
    note = failure_ranking_note(_failures(4))
    assert note is not None and "4 of 1,200" in note and "too few" in note
    assert failure_ranking_note(_failures(300)) is None
    assert failure_ranking_note(_failures(10)) is None
    assert failure_ranking_note(_failures(9)) is not None
    assert failure_ranking_note(_failures(0)) is None
    assert "did not fail" in failure_ranking_note(_failures(1195))
    assert "Every one" in failure_ranking_note(_failures(1200))
    assert failure_ranking_note(_failures(4).drop(columns=["failed"])) == note


# -- outputs --------------------------------------------------------------------------------
def _mixed_rows():
    names = ("x.a", "x.b", "x.c")
    spec = _spec("saltelli", 64 * 5, _uniform(names, -PI, PI))
    df = _table(spec, ishigami, controllers=("pid", "lqr"))
    df.loc[df.index[df["controller"] == "pid"][0], "IAE"] = np.nan
    rows = sensitivity_rows(df, _manifest(spec), ["pid", "lqr"], metrics=("IAE",))
    rows[-1] = {**rows[-1], "S1": float("nan"), "ST_ci_high": float("inf")}
    return rows


def test_csv_is_strict(tmp_path):
    rows = _mixed_rows()
    path = write_sensitivity_csv(rows, tmp_path / "sensitivity.csv")
    text = path.read_text()
    assert not any(w in text.lower() for w in ("nan", "inf", "none"))
    table = list(csv.reader(text.splitlines()))
    assert tuple(table[0]) == COLUMNS and len(table) == len(rows) + 1
    for line in table[1:]:
        assert len(line) == len(COLUMNS)
        for cell in line[4:]:
            assert cell == "" or math.isfinite(float(cell))
    assert table[1][5] == ""                                 # pid: not computed
    assert float(table[-2][5]) == pytest.approx(rows[-2]["S1"], rel=1e-11)
    assert table[-1][5] == "" and table[-1][10] == ""        # NaN, inf: empty cells


def test_markdown_states_method_and_warning():
    rows = _mixed_rows()
    text = sensitivity_markdown(rows, "Only 4 of 1,200 runs failed.")
    assert text.startswith("## What matters")
    assert "**Warning.** Only 4 of 1,200 runs failed." in text
    assert "### IAE, pid" in text and "not computed: 1 runs failed or have no value" in text
    lqr = text.split("### IAE, lqr")[1]
    assert "Method: sobol" in lqr
    order = [line.split("`")[1] for line in lqr.splitlines() if line.startswith("| `")]
    assert order[0] == "x.a"                              # largest ST first (0.558)
    assert "No factors" in sensitivity_markdown([], None)


def test_failed_runs_with_a_value_are_left_out_of_the_indices():
    """A lost track flies on and has a value; a few such outliers must not drive the indices:
    Y = x1 on the runs that flew, 12 failed runs with a huge Y where x2 is large. Left out,
    x1 carries the variance and x2 none."""
    import pandas as pd
    from afsmc.campaign.sensitivity import sensitivity_rows
    rng = np.random.default_rng(3)
    n = 1200
    x = rng.uniform(size=(n, 2))
    y = x[:, 0].copy()
    failed = np.zeros(n, dtype=bool)
    failed[np.argsort(x[:, 1])[-12:]] = True         # the 12 runs with the largest x2
    y[failed] = 500.0
    df = pd.DataFrame({"case": np.arange(n), "controller": "pid", "failed": failed,
                       "IAE": y, "f1": x[:, 0], "f2": x[:, 1]})
    manifest = {"design": "monte_carlo", "factors": {"f1": {}, "f2": {}}, "n_cases": n}
    rows = {r["factor"]: r for r in sensitivity_rows(df, manifest, ["pid"], ["IAE"], seed=1)}
    assert rows["f1"]["S1"] > 0.8 and abs(rows["f2"]["S1"]) < 0.1
    assert rows["f1"]["n"] == n - 12 and "left out" in rows["f1"]["method"]
