"""Monte Carlo campaigns (issue 9): seeded plans, bit-identical results whatever the chunking,
threads or executor, resume after a kill, the statistics, and bad campaign files."""
import math
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from afsmc.campaign import (LocalExecutor, case_seed, load, load_plan, make_plan, open_existing,
                            parse_campaign, run_campaign, wilson_interval)
from afsmc.campaign.chunk import design_for
from afsmc.campaign.plan import unit_points
from afsmc.campaign.summary import quantile_interval
from afsmc.campaign.toml_out import toml_text
from afsmc.cli import main
from afsmc.errors import InputError
from afsmc.scenario import Scenario, shipped_scenarios

# A short, cheap scenario with every source of randomness: waves, noisy sampled sensors.
BASE = """
schema_version = 1
name = "campaign_base"
duration = 4.0
dt = 0.01
seed = 5
max_pitch_deg = 60.0

[plant]
model = "nonlinear"
parameters = "prestero2001"
speed = 1.5
initial = { z = 8.0 }

[controller]
type = "pid"
period = 0.01
anti_windup = true

[fins]
max_deg = 15.0
rate_deg_s = 30.0
tau = 0.05

[sensors]
z = { noise_std = 0.02, rate_hz = 10.0 }
theta = { noise_std = 0.0035, rate_hz = 50.0 }

[disturbance.waves]
Hs = 1.0
Tp = 7.0
components = 10

[mission]
type = "constant"
depth = 10.0
max_rate = 0.3
max_accel = 0.05
"""

CAMPAIGN = """
schema_version = 1
name = "small"
scenario = "base.toml"
controllers = ["pid", "afsmc"]
cases = 14
seed = 99
chunk_size = {chunk}
design = "{design}"

[factors."disturbance.waves.Hs"]
distribution = "uniform"
low = 0.0
high = 2.0

[factors.uncertainty.coefficient_pct.M_uw]
distribution = "normal"
mean = 0.0
std = 10.0

[factors."plant.initial.z"]
distribution = "choice"
values = [6.0, 8.0, 9.0]
{extra}
"""

SENSOR_FACTOR = """
[factors."sensors.z.noise_std"]
distribution = "log_uniform"
low = 0.005
high = 0.1
"""


def _campaign(tmp_path, chunk=7, design="monte_carlo", extra="", name="c.toml"):
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / name
    path.write_text(CAMPAIGN.format(chunk=chunk, design=design, extra=extra))
    return path


def _run(path, out, **kw):
    kw.setdefault("progress", False)
    run_campaign(load_plan(path), out, **kw)
    return load(out)


# -- plan -----------------------------------------------------------------------------------
def test_case_seeds_come_from_seed_sequence_spawn(tmp_path):
    plan = load_plan(_campaign(tmp_path))
    children = np.random.SeedSequence(99).spawn(plan.n_cases)
    for i, child in enumerate(children):
        expected = int(child.generate_state(1, np.uint64)[0]) >> 1
        assert plan.seed(i) == case_seed(99, i) == expected
    assert len({plan.seed(i) for i in range(plan.n_cases)}) == plan.n_cases


def test_monte_carlo_values_of_a_case_depend_on_its_seed_alone(tmp_path):
    """Case 9's values drawn alone from its own child seed equal row 9 of the plan, and a
    plan with more cases keeps the first cases' values."""
    plan = load_plan(_campaign(tmp_path))
    u = np.random.default_rng(np.random.SeedSequence(99).spawn(14)[9].spawn(1)[0]).random(3)
    assert plan.values[9, 0] == 2.0 * u[0]
    assert plan.values[9, 1] == pytest.approx(stats.norm.ppf(u[1], 0.0, 10.0), rel=1e-15)
    spec = plan.spec.model_copy(update={"cases": 40})
    more = make_plan(spec, tmp_path, "more")
    np.testing.assert_array_equal(more.values[:14], plan.values)


def test_distributions_map_to_their_laws():
    spec = parse_campaign(tomllib.loads("""
schema_version = 1
name = "laws"
scenario = "nonlinear_step_remedies"
controllers = ["pid"]
cases = 4000
seed = 1
[factors.a]
distribution = "uniform"
low = -2.0
high = 3.0
[factors.b]
distribution = "normal"
mean = 5.0
std = 2.0
[factors.c]
distribution = "truncated_normal"
mean = 0.0
std = 1.0
low = -0.5
high = 2.0
[factors.d]
distribution = "log_uniform"
low = 0.01
high = 100.0
[factors.e]
distribution = "choice"
values = [1, 2, 7]
"""), "laws.toml")
    from afsmc.campaign.plan import factor_values
    v = factor_values(spec, unit_points(spec))
    n = len(v)
    assert -2.0 <= v[:, 0].min() and v[:, 0].max() <= 3.0
    assert abs(v[:, 0].mean() - 0.5) < 4 * 5.0 / math.sqrt(12 * n)
    assert abs(v[:, 1].mean() - 5.0) < 4 * 2.0 / math.sqrt(n)
    assert abs(v[:, 1].std() - 2.0) < 0.1
    assert -0.5 <= v[:, 2].min() and v[:, 2].max() <= 2.0
    tn = stats.truncnorm(-0.5, 2.0)
    assert abs(v[:, 2].mean() - tn.mean()) < 4 * tn.std() / math.sqrt(n)
    logd = np.log10(v[:, 3])                       # log-uniform: log10 uniform on [-2, 2]
    assert -2.0 <= logd.min() and logd.max() <= 2.0 and abs(logd.mean()) < 4 * 4 / math.sqrt(12 * n)
    assert set(np.unique(v[:, 4])) == {1.0, 2.0, 7.0}
    counts = np.array([(v[:, 4] == c).sum() for c in (1, 2, 7)])
    assert np.all(np.abs(counts - n / 3) < 4 * math.sqrt(n * 2 / 9))


def test_latin_hypercube_has_one_point_per_stratum_and_grid_is_the_product(tmp_path):
    plan = load_plan(_campaign(tmp_path, design="latin_hypercube"))
    u = unit_points(plan.spec)
    for j in range(u.shape[1]):
        assert sorted(np.floor(u[:, j] * plan.n_cases).astype(int)) == list(range(plan.n_cases))
    grid = tmp_path / "grid.toml"
    grid.write_text("""
schema_version = 1
name = "grid"
scenario = "base.toml"
controllers = ["pid"]
seed = 1
design = "grid"
[factors."disturbance.waves.Hs"]
distribution = "grid"
values = [0.0, 1.0, 2.0]
[factors."disturbance.waves.components"]
distribution = "grid"
values = [5, 10]
""")
    g = load_plan(grid)
    assert g.n_cases == 6
    assert g.values.tolist() == [[0, 5], [0, 10], [1, 5], [1, 10], [2, 5], [2, 10]]
    assert g.overrides(1) == {"disturbance.waves.Hs": 0.0, "disturbance.waves.components": 10}
    assert isinstance(g.overrides(1)["disturbance.waves.components"], int)


# -- results do not depend on how they are computed -----------------------------------------
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run: chunks of 7, 2 threads."""
    tmp = tmp_path_factory.mktemp("campaign_ref")
    path = _campaign(tmp, chunk=7, extra=SENSOR_FACTOR)
    return path, _run(path, tmp / "out", executor=LocalExecutor(2))


def test_the_table_has_every_case_and_controller(reference):
    path, df = reference
    assert len(df) == 14 * 2
    assert df["case"].tolist() == [i for i in range(14) for _ in range(2)]
    assert df["controller"].tolist() == ["pid", "afsmc"] * 14
    assert df["status"].isin(["ok", "tracking_lost", "diverged_bound", "diverged_pitch",
                              "diverged_nonfinite"]).all()
    ok = df["status"] == "ok"
    assert df.loc[ok, "IAE"].gt(0).all() and df.loc[ok, "t_diverged"].isna().all()
    assert (df["failed"] == ~ok).all()
    plan = load_plan(path)
    for i in (0, 13):
        row = df[df["case"] == i].iloc[0]
        assert row["seed"] == plan.seed(i)
        assert row["disturbance.waves.Hs"] == plan.values[i, 0]
    # the two controllers of a case saw the same seed (same noise and waves)
    assert (df.groupby("case")["seed"].nunique() == 1).all()


@pytest.mark.parametrize("chunk, workers", [(100, 1), (7, 1), (3, 2)])
def test_bit_identical_whatever_the_chunk_size_and_threads(tmp_path, reference, chunk, workers):
    _, ref = reference
    path = _campaign(tmp_path, chunk=chunk, extra=SENSOR_FACTOR)
    df = _run(path, tmp_path / "out", executor=LocalExecutor(workers))
    pd.testing.assert_frame_equal(df, ref, check_exact=True)


def test_bit_identical_on_a_dask_local_cluster_of_worker_processes(tmp_path, reference):
    pytest.importorskip("distributed")
    from afsmc.campaign import DaskExecutor
    _, ref = reference
    path = _campaign(tmp_path, chunk=7, extra=SENSOR_FACTOR)
    df = _run(path, tmp_path / "out", executor=DaskExecutor(local_workers=2))
    pd.testing.assert_frame_equal(df, ref, check_exact=True)


def test_a_case_rerun_alone_from_its_scenario_file_gives_the_same_numbers(tmp_path, reference,
                                                                           capsys):
    path, df = reference
    out = tmp_path / "case5.toml"
    assert main(["campaign", "case", str(path), "--case", "5", "--write", str(out)]) == 0
    assert "seed" in capsys.readouterr().out
    sc = Scenario.load(out)
    for name in ("pid", "afsmc"):
        res = sc.run(log=False, controller=sc.controller_named(name)[0], warn=False)
        row = df[(df["case"] == 5) & (df["controller"] == name)].iloc[0]
        assert row["IAE"] == res.metrics["IAE"][0] and row["E_z"] == res.metrics["E_z"][0]
        assert row["peak_fin"] == res.metrics["max_abs_u"][0]


def _leaves(params) -> list:
    """The arrays and numbers of a (nested) controller parameter tuple."""
    if isinstance(params, tuple):
        return [leaf for p in params for leaf in _leaves(p)]
    return [np.asarray(params)]


def test_designs_are_shared_only_where_the_design_inputs_agree(tmp_path):
    plan = load_plan(_campaign(tmp_path))
    fp = plan.fingerprint()
    for i in (0, 3, 11):
        sc = plan.case_scenario(i)
        for name in ("pid", "afsmc"):
            shared, fresh = design_for(sc, name, fp), sc.controller_named(name)[0]
            a, b = _leaves(shared.params), _leaves(fresh.params)
            assert len(a) == len(b) > 3
            for x, y in zip(a, b):
                np.testing.assert_array_equal(x, y)
    # the speed changes the design; a coefficient change of the plant does not
    from afsmc.campaign.chunk import design_key
    doc = tomllib.loads(BASE)
    faster = Scenario.from_dict({**doc, "plant": {**doc["plant"], "speed": 1.2}}, tmp_path, "a")
    changed = Scenario.from_dict({**doc, "uncertainty": {"coefficient_pct": {"M_uw": 10.0}}},
                                 tmp_path, "b")
    base = Scenario.from_dict(doc, tmp_path, "c")
    assert design_key(faster, "pid") != design_key(base, "pid")
    assert design_key(changed, "pid") == design_key(base, "pid")


def test_settling_and_overshoot_only_for_a_depth_step(tmp_path, reference):
    from afsmc.campaign.chunk import is_depth_step
    doc = tomllib.loads(BASE)
    assert is_depth_step(Scenario.from_dict(doc, tmp_path, "a"))
    level = {**doc, "plant": {**doc["plant"], "initial": {"z": 10.0}}}
    assert not is_depth_step(Scenario.from_dict(level, tmp_path, "b"))
    yoyo = {**doc, "mission": {"type": "yoyo", "top": 5.0, "bottom": 9.0,
                               "vertical_speed": 0.3, "cycles": 1}}
    assert not is_depth_step(Scenario.from_dict(yoyo, tmp_path, "c"))
    _, df = reference                      # every case steps from 6, 8 or 9 m to 10 m
    assert df.loc[~df["status"].str.startswith("diverged"), "overshoot_pct"].notna().all()


def test_an_unsettled_step_is_null_in_the_table_not_inf(reference):
    """A step still outside the settling band at the end has no settling time: null in the
    campaign table (the online metric's inf stays in the kernel), so that the quantiles and
    the report count it as "not settled" instead of an infinite time."""
    _, df = reference
    from afsmc.sim import RunStatus
    flown = df[df["status"].isin([RunStatus.OK.value, RunStatus.TRACKING_LOST.value])]
    unsettled = flown["settling_time"].isna()
    assert unsettled.any() and not unsettled.all()     # 4 s is too short for most steps
    assert not np.isinf(flown["settling_time"].to_numpy(dtype=float)).any()


def test_waves_of_a_scenario_do_not_depend_on_the_rest_of_the_batch():
    from afsmc.models import Disturbance, WaveField
    from afsmc.sim import simulate
    sc = Scenario.load("sea_state_hold")
    ctrl = sc.controller()
    opts = {**sc.run_options(), "window": (0.0, None)}
    few, many = (Disturbance(waves=WaveField(1.5, 7.0, k)) for k in (5, 40))
    alone = simulate(sc.plant(), ctrl, sc.initial_state(), disturbance=few, seeds=[3],
                     log=False, **{**opts, "t_end": 5.0})
    batch = simulate(sc.plant(), ctrl, np.array([sc.initial_state()] * 3),
                     disturbance=[many, few, many], seeds=[8, 3, 9], log=False,
                     **{**opts, "t_end": 5.0})
    for k in alone.metrics:
        assert alone.metrics[k][0] == batch.metrics[k][1] or (
            math.isnan(alone.metrics[k][0]) and math.isnan(batch.metrics[k][1]))


# -- interruption and resume ------------------------------------------------------------------
def test_interrupted_then_resumed_equals_uninterrupted(tmp_path, reference):
    _, ref = reference
    path = _campaign(tmp_path, chunk=7, extra=SENSOR_FACTOR)
    out = tmp_path / "out"

    def kill_after_first(c):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(load_plan(path), out, progress=False, after_chunk=kill_after_first)
    store = open_existing(out)
    assert len(store.done()) == 1 and not (out / "summary.csv").exists()
    with pytest.raises(InputError, match="1 of 2 chunks done"):
        load(out)
    assert len(load(out, allow_partial=True)) == 14
    outcome = run_campaign(load_plan(path), out, progress=False)
    assert (outcome.computed, outcome.resumed) == (1, 1)
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)


def test_sigkill_mid_run_then_the_same_command_finishes_it(tmp_path, reference):
    _, ref = reference
    path = _campaign(tmp_path, chunk=2, extra=SENSOR_FACTOR)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "afsmc.cli", "campaign", "run", str(path), "--out", str(out),
           "--quiet", "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    chunks = out / "chunks"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:
        if chunks.is_dir() and len(list(chunks.glob("chunk-*.parquet"))) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(open_existing(out).done())
    assert 2 <= done < 7
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "resumed" in r.stdout
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)


def test_a_changed_campaign_in_the_same_folder_is_refused_unless_overwrite(tmp_path, capsys):
    path = _campaign(tmp_path, chunk=7)
    out = tmp_path / "out"
    assert main(["campaign", "run", str(path), "--out", str(out), "--quiet"]) == 0
    assert "afsmc" in capsys.readouterr().out
    path.write_text(path.read_text().replace("seed = 99", "seed = 100"))
    assert main(["campaign", "run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "another campaign's output" in err and "--overwrite" in err
    assert main(["campaign", "run", str(path), "--out", str(out), "--quiet", "--chunk-size",
                 "5", "--overwrite"]) == 0
    assert open_existing(out).manifest["seed"] == 100
    assert main(["campaign", "run", str(path), "--out", str(out), "--quiet",
                 "--chunk-size", "7"]) == 2
    assert "--chunk-size 5" in capsys.readouterr().err
    assert main(["campaign", "status", str(out)]) == 0
    assert "14 of 14 cases done" in capsys.readouterr().out
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["campaign", "run", str(path), "--out", str(tmp_path / "other")]) == 2
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


# -- statistics -----------------------------------------------------------------------------
@pytest.mark.parametrize("k, n, lo, hi", [
    (0, 10, 0.0, 0.2775),          # worked by hand: z = 1.95996, centre 0.13877
    (5, 10, 0.2366, 0.7634),       # worked by hand: half-width 0.26340
    (81, 263, 0.2553, 0.3662),     # Newcombe (1998), Stat. Med. 17, Table II, example (a)
    (10, 10, 0.7225, 1.0),         # the mirror of 0/10
])
def test_wilson_interval_against_values_worked_by_hand(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=5e-5) and b == pytest.approx(hi, abs=5e-5)


def test_bootstrap_interval_of_a_median_against_scipy_and_theory():
    """N(0, 1), n = 2000: the interval equals scipy.stats.bootstrap's with the same generator,
    covers the true median 0, and its width is that of the asymptotic normal interval of the
    sample median, 2 z sqrt(pi / 2) / sqrt(n) (within 20 %)."""
    x = np.random.default_rng(4).standard_normal(2000)
    lo, hi = quantile_interval(x, 0.5, np.random.default_rng(7))
    ref = stats.bootstrap((x,), lambda s, axis: np.quantile(s, 0.5, axis=axis),
                          n_resamples=2000, method="BCa", rng=np.random.default_rng(7))
    assert (lo, hi) == (ref.confidence_interval.low, ref.confidence_interval.high)
    assert lo < 0.0 < hi
    width = 2 * 1.959964 * math.sqrt(math.pi / 2) / math.sqrt(2000)
    assert hi - lo == pytest.approx(width, rel=0.2)
    assert quantile_interval(np.ones(10), 0.5, np.random.default_rng(0)) == (1.0, 1.0)


def test_bootstrap_of_a_large_sample_is_the_percentile_method_in_bounded_batches():
    """Beyond BCA_MAX values BCa's O(n^2) jackknife is avoided: the percentile interval, equal
    to scipy's with the same generator (a 100,000-case campaign needs this)."""
    from afsmc.campaign.summary import BCA_MAX
    x = np.random.default_rng(5).exponential(size=BCA_MAX + 1000)
    lo, hi = quantile_interval(x, 0.95, np.random.default_rng(2))
    ref = stats.bootstrap((x,), lambda s, axis: np.quantile(s, 0.95, axis=axis),
                          n_resamples=2000, method="percentile", rng=np.random.default_rng(2))
    assert (lo, hi) == pytest.approx((ref.confidence_interval.low, ref.confidence_interval.high),
                                     rel=1e-12)
    assert lo < -math.log(0.05) < hi          # the exponential's 95th percentile, ln 20


def test_summary_files(reference):
    path, df = reference
    out = path.parent / "out"
    summary = pd.read_csv(out / "summary.csv")
    for name in ("pid", "afsmc"):
        fr = summary[(summary.controller == name) & (summary.statistic == "failure_rate")].iloc[0]
        k = int(df[df.controller == name]["failed"].sum())
        assert fr["value"] == pytest.approx(k / 14) and fr["n"] == 14
        assert (fr["ci_low"], fr["ci_high"]) == pytest.approx(wilson_interval(k, 14), abs=1e-11)
        med = summary[(summary.controller == name) & (summary.statistic == "median")
                      & (summary.metric == "IAE")].iloc[0]
        x = df[(df.controller == name)]["IAE"].dropna()
        assert med["value"] == pytest.approx(float(np.median(x)), rel=1e-11)
        assert med["ci_low"] <= med["value"] <= med["ci_high"]
    text = (out / "summary.md").read_text()
    assert "Wilson" in text and "## Factors that matter" in text
    for fig in ("ecdf.png", "failure_map.png"):
        assert (out / fig).read_bytes()[:4] == b"\x89PNG"


def test_the_summary_gives_the_answer_and_gives_it_again(reference, tmp_path):
    """summary.md holds the paired comparisons, where each controller wins and what matters,
    with their data files; `campaign summary` again writes the same bytes (seeded)."""
    import shutil
    from afsmc.campaign.store import open_existing
    from afsmc.campaign.summary import write_summary
    path, df = reference
    out = path.parent / "out"
    text = (out / "summary.md").read_text()
    for head in ("## Paired comparisons", "## Where each controller wins", "## What matters"):
        assert head in text
    paired = pd.read_csv(out / "paired.csv")
    assert set(paired["metric"]) >= {"IAE", "failed"} and len(paired) >= 2
    table = pd.read_parquet(out / "conditional.parquet")
    assert set(table["controller"]) == {"pid", "afsmc"}
    assert (out / "sensitivity.csv").is_file() and (out / "winner_map.png").is_file()
    again = tmp_path / "again"
    shutil.copytree(out, again)
    write_summary(open_existing(again))
    for name in ("summary.md", "paired.csv", "sensitivity.csv"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


def test_shipped_campaigns_plan_and_scenarios_round_trip_through_toml():
    for name in ("paper_robustness", "sea_state"):
        plan = load_plan(name)
        assert plan.n_cases in (500, 1000)
        assert plan.case_scenario(plan.n_cases - 1).spec.seed == plan.seed(plan.n_cases - 1)
    for name in shipped_scenarios():
        sc = Scenario.load(name)
        doc = tomllib.loads((sc.folder / f"{name}.toml").read_text())
        assert tomllib.loads(toml_text(doc)) == doc


# -- bad campaign files ----------------------------------------------------------------------
GOOD = CAMPAIGN.format(chunk=7, design="monte_carlo", extra="")


@pytest.mark.parametrize("edit, key, found", [
    (("seed = 99", "seed = 99\ncolour = 1"), "colour", "unknown key"),
    (("cases = 14\n", ""), "cases", "missing"),
    (("cases = 14", "cases = 0"), "cases", "0"),
    (("cases = 14", "cases = 14.0"), "cases", "14.0"),
    (('["pid", "afsmc"]', '["pid", "pid"]'), "controllers", "pid"),
    (('["pid", "afsmc"]', '["pid", "hinf"]'), "controllers.1", "hinf"),
    (('["pid", "afsmc"]', '[]'), "controllers", "[]"),
    (("low = 0.0\nhigh = 2.0", "low = 2.0\nhigh = 1.0"), "factors.disturbance.waves.Hs",
     "low = 2.0"),
    (("low = 0.0\nhigh = 2.0", "low = 0.0\nhigh = 50.0"), "factors.disturbance.waves.Hs",
     "largest value"),
    (('"disturbance.waves.Hs"', '"disturbance.waves.colour"'),
     "factors.disturbance.waves.colour", "does not have"),
    (('"disturbance.waves.Hs"', '"plant.model"'), "factors.plant.model", "str"),
    (('"disturbance.waves.Hs"', '"seed"'), "factors.seed", "seed"),
    (('"disturbance.waves.Hs"', '"plant.speed.x"'), "factors.plant.speed.x", "not a table"),
    (("std = 10.0", "std = 0.0"), "factors.uncertainty.coefficient_pct.M_uw.std", "0.0"),
    (("std = 10.0", "std = nan"), "factors.uncertainty.coefficient_pct.M_uw.std", "nan"),
    (('distribution = "normal"', 'distribution = "gamma"'),
     "factors.uncertainty.coefficient_pct.M_uw.distribution", "gamma"),
    (('distribution = "choice"', 'distribution = "grid"'), "factors.plant.initial.z.distribution",
     "grid"),
    (('design = "monte_carlo"', 'design = "halton"'), "design", "halton"),
    (("values = [6.0, 8.0, 9.0]", "values = []"), "factors.plant.initial.z.values", "[]"),
    (("values = [6.0, 8.0, 9.0]", "values = [6.0, \"deep\"]"), "factors.plant.initial.z.values",
     "deep"),
    (('scenario = "base.toml"', 'scenario = "nowhere.toml"'), "scenario", "no such file"),
    (("chunk_size = 7", "chunk_size = 0"), "chunk_size", "0"),
    (("[factors.uncertainty.coefficient_pct.M_uw]", "[factors.uncertainty.coefficient_pct.M_qx]"),
     "factors.uncertainty.coefficient_pct.M_qx", "M_uq"),
    # M_q is a coefficient (speed-independent pitch damping) that prestero2001 has at 0
    (("[factors.uncertainty.coefficient_pct.M_uw]", "[factors.uncertainty.coefficient_pct.M_q]"),
     "factors.uncertainty.coefficient_pct.M_q", "changes nothing"),
])
def test_bad_campaign_files_are_refused_naming_file_and_key(tmp_path, capsys, edit, key, found):
    (tmp_path / "base.toml").write_text(BASE)
    f = tmp_path / "bad_campaign.toml"
    assert edit[0] in GOOD
    f.write_text(GOOD.replace(edit[0], edit[1], 1))
    out = tmp_path / "out"
    assert main(["campaign", "run", str(f), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad_campaign.toml" in err and f"key '{key}'" in err and found in err, err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("text, key", [
    ("schema_version = 1\nname = \"x\"\n[[", "<file>"),
    (GOOD.replace('design = "monte_carlo"', 'design = "grid"'), "cases"),
    (GOOD.replace("[factors.\"plant.initial.z\"]", "[factors.plant.initial.z.deeper]"),
     "factors.plant.initial.z.deeper"),
])
def test_more_bad_campaign_files(tmp_path, capsys, text, key):
    (tmp_path / "base.toml").write_text(BASE)
    f = tmp_path / "bad_campaign.toml"
    f.write_text(text)
    assert main(["campaign", "run", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad_campaign.toml" in err and f"key '{key}'" in err, err


def test_bad_command_lines(tmp_path, capsys):
    path = _campaign(tmp_path)
    for argv, needle in [
        (["--workers", "0"], "--workers"),
        (["--chunk-size", "0"], "--chunk-size"),
        (["--scheduler", "tcp://a:1", "--local-cluster", "2"], "one of the two"),
        (["--workers", "2", "--local-cluster", "2"], "--workers"),
    ]:
        assert main(["campaign", "run", str(path), "--out", str(tmp_path / "o")] + argv) == 2
        assert needle in capsys.readouterr().err
    assert main(["campaign", "status", str(tmp_path)]) == 2
    assert "manifest.json" in capsys.readouterr().err
    assert main(["campaign", "case", str(path), "--case", "14"]) == 2
    assert "[0, 13]" in capsys.readouterr().err
    assert main(["campaign", "run", "no_such_campaign", "--out", str(tmp_path / "o")]) == 2
    assert "sea_state" in capsys.readouterr().err


# -- found in review ---------------------------------------------------------------------------
def test_the_order_of_the_factors_is_part_of_the_fingerprint(tmp_path):
    a = load_plan(_campaign(tmp_path, name="a.toml"))
    text = CAMPAIGN.format(chunk=7, design="monte_carlo", extra="")
    first = text[text.index('[factors."disturbance.waves.Hs"]'):
                 text.index("[factors.uncertainty")]
    (tmp_path / "b.toml").write_text(text.replace(first, "") + "\n" + first)
    b = load_plan(tmp_path / "b.toml")
    assert list(a.spec.factors) != list(b.spec.factors)
    assert a.fingerprint() != b.fingerprint()


def test_every_case_is_checked_before_anything_runs(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(BASE)
    f = tmp_path / "bad_campaign.toml"
    f.write_text(GOOD + '\n[factors.duration]\ndistribution = "choice"\n'
                 'values = [4.0, 4.005, 5.0]\n')
    assert main(["campaign", "run", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "key 'factors'" in err and "case " in err and "duration = 4.005" in err, err
    assert not (tmp_path / "out").exists()
    long_name = GOOD.replace('name = "small"', f'name = "{"x" * 199}"')
    f.write_text(long_name)
    plan = load_plan(f)                       # the case names stay within the schema's 200
    assert len(plan.case_scenario(13).spec.name) <= 200


def test_overwrite_puts_the_old_folder_back_when_the_run_fails_first(tmp_path, reference,
                                                                      capsys):
    pytest.importorskip("distributed")
    import shutil
    path, _ = reference
    old = path.parent / "out"
    out = tmp_path / "out"
    shutil.copytree(old, out)
    other = _campaign(tmp_path, chunk=7)
    assert main(["campaign", "run", str(other), "--out", str(out), "--quiet", "--overwrite",
                 "--scheduler", "foo://nowhere"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    assert open_existing(out).manifest == open_existing(old).manifest
    assert sorted(p.name for p in (out / "chunks").iterdir()) == \
        sorted(p.name for p in (old / "chunks").iterdir())
    assert not list(tmp_path.glob(".out.old-*"))


def test_a_second_run_into_the_same_folder_is_refused(tmp_path):
    from afsmc.campaign.store import open_store
    plan = load_plan(_campaign(tmp_path))
    first, _ = open_store(tmp_path / "out", plan)
    try:
        with pytest.raises(InputError, match="holds its lock"):
            open_store(tmp_path / "out", plan)
    finally:
        first.release()
    second, resumed = open_store(tmp_path / "out", plan)
    assert resumed
    second.release()
