"""Gain tuning (afsmc.tune): a known optimum, resume, pruning, the overlay, the objective."""
from __future__ import annotations

import csv
import math
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

from afsmc.errors import InputError
from afsmc.scenario import Scenario, load_gains
from afsmc.tune import load_setup, risk, run_tuning
from afsmc.tune.ensemble import evaluate
from afsmc.tune.objective import score
from afsmc.tune.runner import tuning_ensemble

#: Q0 = diag(1, 1, 1, 100), R0 = 1: far from Bryson's weights (the given Q here), so that the
#: given gains are not the optimum (they cost 2.9 times as much).
Q0, R0 = [1.0, 1.0, 1.0, 100.0], 1.0
LQ_SCENARIO = """
schema_version = 1
name = "lq_regulation"
duration = 30.0
dt = 0.01
[plant]
model = "linear"
parameters = "chen2019"
speed = 1.5
initial = { z = 1.0 }
[controller]
type = "lqr"
R = 1.0
period = 0.01
[mission]
type = "constant"
depth = 0.0
"""
LQ_CAMPAIGN = """
schema_version = 1
name = "lq_tune"
scenario = "lq.toml"
controllers = ["lqr"]
cases = 4
seed = 1
design = "latin_hypercube"
[factors."plant.initial.z"]
distribution = "uniform"
low = -2.0
high = 2.0
[factors."plant.initial.theta"]
distribution = "uniform"
low = -0.2
high = 0.2
[tuning]
holdout_cases = 3
[tuning.objective]
weights = { ISE_w = 1.0, ISE_q = 1.0, ISE_theta = 1.0, ISE = 100.0, ISU = 1.0 }
"""


def _files(folder, campaign_extra: str = "", campaign: str = LQ_CAMPAIGN):
    (folder / "lq.toml").write_text(textwrap.dedent(LQ_SCENARIO))
    path = folder / "lqc.toml"
    path.write_text(textwrap.dedent(campaign) + textwrap.dedent(campaign_extra))
    return path


@pytest.fixture(scope="module")
def lq_tuned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lq")
    camp = _files(folder)
    setup = load_setup(str(camp), ["lqr"])
    run_tuning(setup, folder / "out", 60, workers=2, progress=False)
    return setup, folder


def test_tuned_lqr_weights_reach_the_known_optimum(lq_tuned):
    """The objective is the quadratic cost of (Q0, R0) (eq. LQ-1's, through ISE_w, ISE_q,
    ISE_theta, ISE and ISU): its minimiser is the LQR designed with Q0, R0 itself."""
    setup, folder = lq_tuned
    ens = tuning_ensemble(setup)
    base = setup.candidates["lqr"].table

    def cost(table):
        return score(evaluate(ens, "lqr", table, 2), setup.tuning, ens.durations).objective

    optimum = cost({**base, "Q": Q0, "R": R0})
    given = cost(base)                                    # Bryson's Q with R0
    tuned = cost(load_gains(folder / "out" / "best.toml").tables["lqr"])
    assert given > 2.0 * optimum                          # the test is not trivial
    assert tuned <= 1.05 * optimum
    assert tuned >= 0.99 * optimum                        # nothing beats the optimum


def test_tuning_folder_has_every_output(lq_tuned):
    setup, folder = lq_tuned
    out = folder / "out"
    for name in ("best.toml", "trials.csv", "summary.csv", "summary.md", "paired.csv",
                 "convergence.png", "importance.png", "tuning.json", "evaluation.parquet",
                 "study.db"):
        assert (out / name).is_file(), name
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert len(rows) == 60 and {r["state"] for r in rows} == {"complete"}
    from afsmc.design.lqr import bryson_weights
    assert [float(rows[0][f"Q[{j}]"]) for j in range(4)] == bryson_weights(False)[0]
    assert min(float(r["objective"]) for r in rows) <= float(rows[0]["objective"])
    assert all(math.isfinite(float(r["objective"])) for r in rows)
    summary = list(csv.DictReader(open(out / "summary.csv")))
    got = {(r["gains"], r["ensemble"]) for r in summary}
    assert got == {("tuned", "tuning"), ("tuned", "held-out"), ("given", "tuning"),
                   ("given", "held-out")}
    md = (out / "summary.md").read_text()
    assert "held-out / tuning" in md and "budget: lqr 60 trials" in md
    assert "gives its recorded objective: lqr yes" in md        # flown again: the same
    ev = pq.read_table(out / "evaluation.parquet").to_pandas()
    assert len(ev) == 2 * (4 + 3)


def test_held_out_cases_are_fresh(lq_tuned):
    setup, _ = lq_tuned
    held = setup.holdout
    assert held.n_cases == 3 and setup.fresh_holdout_values
    tuning_seeds = {setup.plan.seed(i) for i in range(setup.n_tuning)}
    assert not tuning_seeds & {held.seed(i) for i in range(3)}
    assert not np.isin(held.values, setup.plan.values[:setup.n_tuning]).any()


def test_overlay_round_trips_into_simulate(lq_tuned, tmp_path):
    """best.toml laid over case 2's scenario (afsmc campaign case) flies exactly the numbers
    the tuning recorded for that case."""
    setup, folder = lq_tuned
    out = folder / "out"
    ev = pq.read_table(out / "evaluation.parquet").to_pandas()
    row = ev[(ev.gains == "tuned") & (ev.ensemble == "tuning") & (ev.case == 2)].iloc[0]
    from afsmc.campaign.toml_out import toml_text
    case_file = tmp_path / "case2.toml"
    case_file.write_text(toml_text(setup.plan.case_document(2)))
    scenario = Scenario.load(case_file, load_gains(out / "best.toml"))
    assert scenario.spec.controller.Q == load_gains(out / "best.toml").tables["lqr"]["Q"]
    m = scenario.run(log=False, warn=False).scenario_metrics(0)
    assert m["IAE"] == row["IAE"] and m["ISU"] == row["ISU"] and m["ISE_q"] == row["ISE_q"]


def test_resumed_study_continues_and_asks_the_same_trials(tmp_path):
    camp = _files(tmp_path)
    setup = load_setup(str(camp), ["lqr"])
    run_tuning(setup, tmp_path / "a", 4, workers=1, progress=False)
    first = list(csv.DictReader(open(tmp_path / "a" / "trials.csv")))
    run_tuning(setup, tmp_path / "a", 7, workers=1, progress=False)     # continued
    resumed = list(csv.DictReader(open(tmp_path / "a" / "trials.csv")))
    run_tuning(setup, tmp_path / "b", 7, workers=1, progress=False)     # in one go
    straight = list(csv.DictReader(open(tmp_path / "b" / "trials.csv")))
    assert len(first) == 4 and len(resumed) == 7
    assert resumed[:4] == [dict(r, seconds=resumed[i]["seconds"],
                                cpu_seconds=resumed[i]["cpu_seconds"])
                           for i, r in enumerate(first)]
    keys = [k for k in straight[0] if k.startswith("Q[") or k == "objective"]
    assert [[r[k] for k in keys] for r in resumed] == [[r[k] for k in keys] for r in straight]
    # a changed objective is a different study: refused, not mixed in
    other = _files(tmp_path, campaign=LQ_CAMPAIGN.replace("ISU = 1.0", "ISU = 10.0"))
    with pytest.raises(InputError, match="different setup"):
        run_tuning(load_setup(str(other), ["lqr"]), tmp_path / "a", 8, progress=False)


def test_an_interrupted_trial_does_not_count_and_changes_nothing(tmp_path):
    """Ctrl-C marks the running trial failed; the continued study asks the trials an
    uninterrupted one asks (TPE)."""
    import optuna
    from optuna.trial import TrialState
    camp = _files(tmp_path)
    setup = load_setup(str(camp), ["lqr"])
    run_tuning(setup, tmp_path / "a", 3, workers=1, progress=False)
    study = optuna.load_study(study_name="lqr", storage=f"sqlite:///{tmp_path / 'a' / 'study.db'}")
    cut = study.ask()                                  # what a trial cut short leaves behind
    study.tell(cut, state=TrialState.FAIL)
    run_tuning(setup, tmp_path / "a", 6, workers=1, progress=False)
    run_tuning(setup, tmp_path / "b", 6, workers=1, progress=False)
    a, b = (list(csv.DictReader(open(tmp_path / o / "trials.csv"))) for o in ("a", "b"))
    done = [r for r in a if r["state"] != "fail"]
    assert len(done) == 6 and sum(r["state"] == "fail" for r in a) == 1
    keys = [k for k in b[0] if k.startswith("Q[") or k == "objective"]
    assert [[r[k] for k in keys] for r in done] == [[r[k] for k in keys] for r in b]


def test_a_study_file_of_another_tool_is_refused_untouched(tmp_path):
    import sqlite3
    camp = _files(tmp_path)
    setup = load_setup(str(camp), ["lqr"])
    out = tmp_path / "out"
    out.mkdir()
    con = sqlite3.connect(out / "study.db")
    con.execute("CREATE TABLE mine (x)")
    con.commit()
    con.close()
    before = (out / "study.db").read_bytes()
    with pytest.raises(InputError, match="without Optuna's tables"):
        run_tuning(setup, out, 2, progress=False)
    assert (out / "study.db").read_bytes() == before
    (out / "study.db").write_text("not a database")
    with pytest.raises(InputError, match="not an SQLite database"):
        run_tuning(setup, out, 2, progress=False)


def test_campaign_factors_on_the_controller_are_carried_or_refused(tmp_path):
    """A factor on a key the tuning does not search reaches every candidate (as in the
    campaign); one on a searched key is refused."""
    carried = """
        [factors."controller.R"]
        distribution = "uniform"
        low = 0.5
        high = 2.0
        """
    camp = _files(tmp_path, campaign=LQ_CAMPAIGN.split("[tuning]")[0] + textwrap.dedent(
        carried) + "[tuning]\nholdout_cases = 2\n")
    setup = load_setup(str(camp), ["lqr"])
    ens = tuning_ensemble(setup)
    r_values = setup.plan.values[:, list(setup.plan.spec.factor_names).index("controller.R")]
    table = {**setup.candidates["lqr"].table, "Q": Q0}
    got = evaluate(ens, "lqr", table, 1).column("ISU").to_pylist()
    for case in range(4):                  # each case flies its own R, like the campaign
        doc = setup.plan.case_document(case)
        doc["controller"]["Q"] = Q0
        alone = Scenario.from_dict(doc, tmp_path, "case").run(log=False, warn=False)
        assert alone.scenario_metrics(0)["ISU"] == got[case]
        assert doc["controller"]["R"] == r_values[case]
    camp = _files(tmp_path, campaign=LQ_CAMPAIGN.split("[tuning]")[0] + textwrap.dedent(
        carried) + "[tuning.space.lqr.R]\nlow = 0.1\nhigh = 10.0\nlog = true\n")
    with pytest.raises(InputError, match="does not search") as info:
        load_setup(str(camp), ["lqr"])
    assert info.value.key == "factors.controller.R"


def test_cmaes_sampler_is_reproducible(tmp_path):
    camp = _files(tmp_path)
    setup = load_setup(str(camp), ["lqr"], sampler="cmaes", seed=3)
    for out in ("a", "b"):
        run_tuning(setup, tmp_path / out, 5, workers=1, progress=False)
    a, b = (list(csv.DictReader(open(tmp_path / o / "trials.csv"))) for o in ("a", "b"))
    assert [r["Q[0]"] for r in a] == [r["Q[0]"] for r in b]
    assert len({r["Q[0]"] for r in a}) == 5


SMC_SCENARIO = LQ_SCENARIO.replace('''[controller]
type = "lqr"
R = 1.0
period = 0.01''', '''[controller]
type = "smc"
transform = "qr"
poles = [-0.5, -0.6, -0.7]
period = 0.01''')


def test_unstable_sliding_surface_is_pruned_with_its_reason(tmp_path):
    (tmp_path / "lq.toml").write_text(textwrap.dedent(SMC_SCENARIO))
    camp = tmp_path / "smc.toml"
    camp.write_text(textwrap.dedent(LQ_CAMPAIGN).replace('["lqr"]', '["smc"]')
                    .split("[tuning]")[0] + textwrap.dedent("""
        [tuning]
        holdout_cases = 2
        startup_trials = 20
        [tuning.space.smc.poles]
        search = false
        [tuning.space.smc.C1]
        low = -3.0
        high = 3.0
        """))
    setup = load_setup(str(camp), ["smc"])
    assert "poles" not in [p.key for p in setup.candidates["smc"].params]
    run_tuning(setup, tmp_path / "out", 12, workers=1, progress=False)
    rows = list(csv.DictReader(open(tmp_path / "out" / "trials.csv")))
    pruned = [r for r in rows if r["state"] == "pruned"]
    assert pruned and len(rows) == 12
    assert all("left half-plane" in r["pruned_reason"] and "C1" in r["pruned_reason"]
               for r in pruned)
    assert all(r["objective"] == "" for r in pruned)
    assert "pruned" in (tmp_path / "out" / "summary.md").read_text()


def test_equal_budget_for_every_controller(tmp_path):
    camp = _files(tmp_path, campaign=LQ_CAMPAIGN.replace('["lqr"]', '["lqr", "pid"]'))
    setup = load_setup(str(camp), ["lqr", "pid"])
    run_tuning(setup, tmp_path / "out", 3, workers=1, progress=False)
    rows = list(csv.DictReader(open(tmp_path / "out" / "trials.csv")))
    assert sum(r["controller"] == "lqr" for r in rows) == 3
    assert sum(r["controller"] == "pid" for r in rows) == 3
    gains = load_gains(tmp_path / "out" / "best.toml")
    assert gains.names == ["lqr", "pid"]
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "(equal)" in md
    # the paired comparison of the two on the 3 held-out cases: every metric and failures,
    # too few cases to test (no p-value, no best)
    assert "## Paired comparisons" in md and "On the held-out cases, tuned gains" in md
    paired = list(csv.DictReader(open(tmp_path / "out" / "paired.csv")))
    assert {(r["a"], r["b"]) for r in paired} == {("lqr", "pid")}
    assert paired[-1]["metric"] == "failed" and {r["n"] for r in paired} <= {"0", "3"}
    assert all(r["p"] == "" for r in paired) and "| IAE | none" in md
    # one controller again into the same folder: the other study is named, not dropped silently
    run_tuning(load_setup(str(camp), ["lqr"]), tmp_path / "out", 3, workers=1, progress=False)
    assert "not in this run" in (tmp_path / "out" / "summary.md").read_text()
    assert load_gains(tmp_path / "out" / "best.toml").names == ["lqr"]


# -- the objective ---------------------------------------------------------------------------
def test_risk_measures_on_known_values():
    x = np.array([5.0, 1.0, 3.0, 2.0, 4.0, 10.0, 6.0, 7.0, 8.0, 9.0])
    assert risk(x, "cvar", 0.5) == pytest.approx(8.0)     # the worst 5
    assert risk(x, "mean", 0.9) == pytest.approx(5.5)
    assert risk(x, "quantile", 0.5) == pytest.approx(5.5)
    assert risk(x, "quantile", 0.9) == pytest.approx(9.1)
    assert risk(x, "cvar", 0.9) == 10.0                   # the worst 10 %: one case
    assert risk(x, "cvar", 0.8) == 9.5                    # the worst two
    assert risk(x, "cvar", 0.75) == pytest.approx(9.0)    # ceil(2.5) = 3 worst


def test_a_constraint_can_have_its_own_risk_measure():
    import pyarrow as pa
    from afsmc.tune.spec import TuningSpec
    table = pa.table({"IAE": [1.0, 2.0, 3.0, 10.0], "failed": [False] * 4,
                      "fin_limit_pct": [0.0, 0.0, 0.0, 40.0]})
    spec = TuningSpec.model_validate({"objective": {"risk": "cvar", "level": 0.75},
                                      "constraints": {"fin_limit_pct": {"max": 20.0,
                                                                        "risk": "mean"},
                                                      "IAE": 5.0}})
    s = score(table, spec, np.full(4, 60.0))
    assert s.objective == 10.0                               # the worst quarter
    assert s.constraints["fin_limit_pct"] == (10.0, 20.0)    # its own risk: the mean
    assert s.constraints["IAE"] == (10.0, 5.0)               # the objective's: CVaR 0.75
    assert not s.feasible and s.value == pytest.approx(10.0 + 1000.0 * (10.0 - 5.0) / 5.0)


def test_a_diverged_case_costs_failure_cost_never_nan():
    import pyarrow as pa
    from afsmc.tune.spec import TuningSpec
    table = pa.table({"IAE": [1.0, None, 3.0], "failed": [False, True, False],
                      "settling_time": [None, None, 5.0], "fin_limit_pct": [None, None, 20.0],
                      "overshoot_pct": [3.0, None, 1.0]})
    spec = TuningSpec.model_validate({"objective": {"weights": {"IAE": 1.0,
                                                                "settling_time": 0.1}},
                                      "constraints": {"max_failure_pct": 10.0,
                                                      "fin_limit_pct": 5.0}})
    s = score(table, spec, np.array([60.0, 60.0, 60.0]))
    # case 0: not settled -> the duration; case 1 failed -> failure_cost
    assert s.costs.tolist() == pytest.approx([1.0 + 6.0, 1000.0, 3.0 + 0.5])
    assert s.objective == pytest.approx((7.0 + 1000.0 + 3.5) / 3)
    assert s.constraints["max_failure_pct"][0] == pytest.approx(100 / 3)
    assert s.constraints["fin_limit_pct"][0] == pytest.approx(10.0)   # null (no limit) -> 0
    assert not s.feasible and s.value > s.objective and math.isfinite(s.value)
    inf = pa.table({"IAE": [1.0, math.inf], "failed": [False, False],
                    "settling_time": [None, None], "fin_limit_pct": [None, None],
                    "overshoot_pct": [None, None]})
    s = score(inf, spec, np.array([60.0, 60.0]))
    # no depth step (overshoot null): the settling time counts 0; an infinite cost: a failure
    assert s.costs.tolist() == [1.0, 1000.0] and math.isfinite(s.value)


# -- bad input ---------------------------------------------------------------------------
@pytest.mark.parametrize("extra, key, text", [
    ("[tuning]\nbogus = 1\n", "tuning.bogus", "unknown key"),
    ("[tuning.objective]\nweights = { IAEE = 1.0 }\n", "tuning.objective.weights", "IAE"),
    ("[tuning.objective]\nweights = { IAE = 1.0 }\nrisk = \"cvar\"\nlevel = 1.5\n",
     "tuning.objective.level", "less than 1"),
    ("[tuning.objective]\nweights = { E_s = 1.0 }\n", "tuning.objective.weights", "IAE"),
    ("[tuning]\ncases = 9\n", "tuning.cases", "at most the campaign's 4"),
    ("[tuning]\nsampler = \"grid\"\n", "tuning.sampler", "tpe"),
    ("[tuning.space.lqr.Qx]\nlow = 1.0\nhigh = 2.0\n", "tuning.space.lqr.Qx",
     "a key of the lqr controller table"),
    ("[tuning.space.lqr.Q]\nlow = 2.0\nhigh = 1.0\n", "tuning.space.lqr.Q", "low < high"),
    ("[tuning.space.lqr.Q]\nlow = -1.0\nhigh = 1.0\nlog = true\n", "tuning.space.lqr.Q",
     "one sign"),
    ("[tuning.space.lqr.R]\nhigh = 2.0\n", "tuning.space.lqr.R", "low and high"),
    ("[tuning.space.lqr.R]\nsearch = false\n", "tuning.space.lqr.R", "shipped space"),
    ("[tuning.space.lqr.Q]\nsearch = false\n", "tuning.space.lqr", "at least one key"),
    ("[tuning.constraints]\nfin_rate = 1.0\n", "tuning.constraints", "max_failure_pct"),
    ("[tuning.constraints]\nmax_failure_pct = 101.0\n", "tuning.constraints", "[0, 100]"),
    ("[tuning.objective]\nweights = { IAE = \"2\" }\n", "tuning.objective.weights.IAE",
     "number"),
    ("[tuning]\nholdout_seed = 1\n", "tuning.holdout_seed", "other than the campaign's"),
    ("[tuning.constraints]\nIAE = { max = 1.0, risk = \"worst\" }\n",
     "tuning.constraints.IAE", "mean"),
    ("[tuning.constraints]\nmax_failure_pct = { max = 1.0 }\n", "tuning.constraints",
     "not a risk measure"),
    ("[tuning.space.smc.C1]\nlow = -1.0\nhigh = 1.0\n", "tuning.space.smc.C1", "not both"),
])
def test_bad_tuning_tables_are_refused(tmp_path, extra, key, text):
    base = LQ_CAMPAIGN.split("[tuning]")[0]
    if "smc" in extra:
        base = base.replace('["lqr"]', '["smc"]')
        (tmp_path / "lq.toml").write_text(textwrap.dedent(SMC_SCENARIO))
    camp = _files(tmp_path, campaign=base, campaign_extra=extra)
    if "smc" in extra:
        (tmp_path / "lq.toml").write_text(textwrap.dedent(SMC_SCENARIO))
    with pytest.raises(InputError) as info:
        load_setup(str(camp), ["smc" if "smc" in extra else "lqr"])
    assert info.value.source == str(camp)
    assert info.value.key.startswith(key), info.value.key
    assert text in str(info.value)


def test_tune_cli_refuses_bad_arguments(tmp_path, capsys):
    from afsmc.cli import main
    camp = _files(tmp_path)
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    cases = [["--controller", "lqr", "--controllers", "lqr,pid"],
             ["--controllers", "lqr,nope"],
             ["--controller", "lqr", "--trials", "0"],
             ["--controller", "lqr", "--out", str(tmp_path / "foreign")]]
    for extra in cases:
        args = ["tune", str(camp), "--trials", "2", "--out", str(tmp_path / "o"), *extra]
        assert main(args) == 2, extra
        err = capsys.readouterr().err
        assert "error" in err and "Traceback" not in err
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"


def test_gains_overlay_is_validated(tmp_path):
    bad = tmp_path / "g.toml"
    bad.write_text("[controllers.lqr]\nQ = [1.0, 2.0]\n")
    with pytest.raises(InputError, match="4 weights") as info:
        load_gains(bad)
    assert info.value.key == "controllers.lqr.Q"
    bad.write_text("[controllers.lqr]\ntype = \"pid\"\n")
    with pytest.raises(InputError, match="the table's name"):
        load_gains(bad)
    bad.write_text("[controller]\ntype = \"lqr\"\n")
    with pytest.raises(InputError, match="only \\[controllers.NAME\\]"):
        load_gains(bad)


def test_design_and_compare_take_the_gains_overlay(tmp_path, capsys):
    """--gains reaches afsmc design (the scenario's [controller] is of a type the file holds)
    and afsmc compare (its [controllers.NAME] entry)."""
    import json
    from afsmc.cli import main
    from afsmc.scenario import Scenario
    g = tmp_path / "g.toml"
    g.write_text('[controllers.smc]\ntype = "smc"\ntransform = "qr"\n'
                 'poles = [-0.3, -0.6, -0.9]\nperiod = 0.001\n')
    assert main(["design", "paper_case1_smc_uncertain", "--gains", str(g)]) == 0
    poles = sorted(p[0] for p in json.loads(capsys.readouterr().out)["sliding_poles"])
    assert poles == pytest.approx([-0.9, -0.6, -0.3])
    scenario = Scenario.load("paper_case2_afsmc_uncertain", load_gains(g))
    assert scenario.spec.controller.type == "afsmc"          # not the overlay's type: kept
    assert scenario.controller_named("smc")[1] == "[controllers.smc]"
    assert "with gains" in scenario.source


def test_campaign_run_refuses_a_bad_tuning_table(tmp_path, capsys):
    """afsmc campaign run does not use [tuning], but a mistake in it is still refused (the
    file is validated at the edge), before anything runs or is written."""
    from afsmc.cli import main
    camp = _files(tmp_path, campaign_extra="[tuning.objective]\nrisk = \"worst\"\n",
                  campaign=LQ_CAMPAIGN.split("[tuning]")[0])
    assert main(["campaign", "run", str(camp), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "tuning.objective.risk" in err and str(camp) in err
    assert not (tmp_path / "out").exists()


def test_every_controller_type_ships_a_search_space():
    from afsmc.scenario.controller_specs import CONTROLLER_TYPES
    from afsmc.tune import DEFAULT_SPACES
    assert set(DEFAULT_SPACES) == set(CONTROLLER_TYPES)


def test_a_full_disk_after_the_trials_says_they_are_kept_and_the_command_continues(
        tmp_path, capsys, monkeypatch):
    """Hardening 2: an I/O error of an incremental writer says what is on disk. The trials
    are in study.db; the same command, with room again, continues from them."""
    import errno
    from afsmc.cli import main
    from afsmc.tune import report
    camp = _files(tmp_path)
    real = report.write_outputs

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "t" / "x"))

    monkeypatch.setattr(report, "write_outputs", full)
    args = ["tune", str(camp), "--controller", "lqr", "--trials", "2", "--out",
            str(tmp_path / "t"), "--quiet", "--workers", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "nothing was written" not in err
    assert "trials are kept in" in err and "same command continues" in err
    monkeypatch.setattr(report, "write_outputs", real)
    assert main(args) == 0                 # the two trials are not searched again
    rows = list(csv.DictReader(open(tmp_path / "t" / "trials.csv")))
    assert len(rows) == 2 and (tmp_path / "t" / "best.toml").is_file()
