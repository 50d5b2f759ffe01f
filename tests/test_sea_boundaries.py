"""The sea surface and the seabed (hardening 2, item 1): a run whose hull leaves the water or
strikes the seabed ends with that status at that sample (or flies on and counts it), in the
scalar kernel, the lockstep kernel and the plant stepper alike; min_depth, surface_time and
min_clearance are metrics; campaigns count a contact as a failure; bad settings are refused.

Every expected time and metric here is recomputed from the run's own log (every sample
logged), not written down: the first logged sample with z < hull radius is the contact."""
from __future__ import annotations

import math
import tomllib
from importlib.resources import files

import numpy as np
import pytest

from afsmc.campaign import LocalExecutor, load, load_plan, run_campaign
from afsmc.errors import InputError
from afsmc.models import linear_model, paper_uncertainty
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario
from afsmc.sim import Mission, RunStatus, SimOptions, simulate
from afsmc.sim.stepper import PlantStepper
from afsmc.sim import closed_loop as cl
from afsmc.sim.missions import profile
from afsmc.sim.options import REMUS100_HULL_RADIUS

R = REMUS100_HULL_RADIUS
simulate_module = __import__("sys").modules["afsmc.sim.simulate"]


def _sea(depth=1.0, hs=2.0, duration=60.0, boundaries=None, waves=True):
    """The shipped sea_state_hold (nonlinear REMUS, AFSMC, noisy sensors, waves) holding
    ``depth`` from the start in a sea of ``hs`` (m), logged every sample."""
    raw = tomllib.loads((files("afsmc") / "scenarios/sea_state_hold.toml").read_text())
    raw["plant"]["initial"] = {"z": depth}
    raw["mission"] = {"type": "constant", "depth": depth}
    raw["duration"], raw["window"] = duration, [0.0, duration]
    raw.pop("tracking")
    if waves:
        raw["disturbance"]["waves"]["Hs"] = hs
    else:
        raw.pop("disturbance")
    if boundaries is not None:
        raw["boundaries"] = boundaries
    return Scenario.from_dict(raw, ".", "sea_state_hold (test copy)")


def _first(mask):
    """Index of the first True of ``mask`` (which must have one)."""
    assert mask.any()
    return int(np.argmax(mask))


@pytest.fixture(scope="module")
def near_surface():
    """One 1 m hold in a 2 m sea flown three ways: stopping at the surface (the default of
    the nonlinear plant), flying on and counting, and without a surface."""
    return {mode: _sea(boundaries=b).run() for mode, b in (
        ("stop", None), ("fly_on", {"on_contact": "fly_on"}), ("none", {"surface": False}))}


def test_a_hold_near_the_surface_ends_at_the_first_sample_out_of_the_water(near_surface):
    stop, fly = near_surface["stop"], near_surface["fly_on"]
    ser = fly.series(0)
    k = _first(ser["z"] < R)                         # the hull's top above the water
    assert stop.status[0] is RunStatus.BROKE_SURFACE
    assert stop.t_diverged[0] == ser["t"][k] > 1.0
    assert "broke the surface" in stop.message(0)
    cut = stop.series(0)
    assert len(cut["t"]) == k + 1 and cut["t"][-1] == ser["t"][k] and cut["z"][-1] < R
    assert np.array_equal(cut["z"], ser["z"][:k + 1])       # the same flight up to there
    assert not stop.flew_to_end[0]


def test_flying_on_counts_the_time_out_of_the_water_and_the_least_depth(near_surface):
    fly, none = near_surface["fly_on"], near_surface["none"]
    ser = fly.series(0)
    dt = float(ser["t"][1] - ser["t"][0])
    assert fly.status[0] is RunStatus.BROKE_SURFACE and fly.flew_to_end[0]
    assert fly.message(0).endswith("flown on to the end (on_contact = fly_on)")
    assert "flown on" not in near_surface["stop"].message(0)
    assert fly.t_diverged[0] == ser["t"][_first(ser["z"] < R)]
    assert fly.n_logged[0] == len(ser["t"]) == round(60.0 / dt) + 1
    m = fly.scenario_metrics(0)
    assert m["surface_time"] == np.count_nonzero(ser["z"] < R) * dt > 1.0
    assert m["min_depth"] == ser["z"].min() < 0.0          # the centre itself out of the water
    assert m["min_clearance"] == math.inf                  # no seabed
    # without a surface the same flight is not a contact: same depths, no status, no time
    assert none.status[0] is not RunStatus.BROKE_SURFACE
    assert np.array_equal(none.series(0)["z"], ser["z"])
    assert none.scenario_metrics(0)["surface_time"] == 0.0
    assert none.scenario_metrics(0)["min_depth"] == m["min_depth"]


def test_a_deeper_hold_in_the_same_sea_stays_in_the_water():
    res = _sea(depth=3.0, duration=30.0).run()
    m, z = res.scenario_metrics(0), res.series(0)["z"]
    assert res.status[0] is RunStatus.OK
    assert m["surface_time"] == 0.0 and m["min_depth"] == z.min() > R


def test_the_seabed_ends_a_run_that_reaches_within_a_hull_radius_of_it():
    """A hold at 10 m over a seabed at 10.05 m: the hull (radius 0.095 m) must touch it on
    the way down; over one at 10.5 m it keeps a clearance, the log's own."""
    hit = _sea(depth=8.0, waves=False, duration=40.0,
               boundaries={"seabed_depth": 10.05})
    hit = Scenario.from_dict({**hit.spec.model_dump(exclude_none=True), "mission": {
        "type": "constant", "depth": 10.0, "max_rate": 0.3, "max_accel": 0.05}}, ".", "hit")
    fly = Scenario.from_dict({**hit.spec.model_dump(exclude_none=True), "boundaries": {
        "seabed_depth": 10.05, "on_contact": "fly_on"}}, ".", "fly")
    res, ser = hit.run(), fly.run().series(0)
    k = _first(ser["z"] > 10.05 - R)
    assert res.status[0] is RunStatus.STRUCK_SEABED and res.t_diverged[0] == ser["t"][k]
    clear = Scenario.from_dict({**hit.spec.model_dump(exclude_none=True), "boundaries": {
        "seabed_depth": 10.5}}, ".", "clear").run()
    z = clear.series(0)["z"]
    assert clear.status[0] is RunStatus.OK
    assert clear.scenario_metrics(0)["min_clearance"] == np.min(10.5 - R - z) > 0.2


def test_a_seabed_mission_measures_clearance_over_its_own_profile():
    sc = Scenario.load("seabed_following")
    res = sc.run()
    ser, m = res.series(0), res.scenario_metrics(0)
    xs, zs = (np.asarray(v, dtype=float) for v in (sc.mission().xs, sc.mission().zs))
    bed = np.array([profile(xs, zs, x)[0] for x in ser["x"]])
    assert res.status[0] is RunStatus.OK
    assert m["min_clearance"] == np.min(bed - R - ser["z"])
    assert 1.0 < m["min_clearance"] < sc.spec.mission.altitude
    low = Scenario.from_dict({**sc.spec.model_dump(exclude_none=True), "mission": {
        **sc.spec.mission.model_dump(exclude_none=True), "altitude": 0.05}},
        files("afsmc") / "scenarios", "too low").run()
    assert low.status[0] is RunStatus.STRUCK_SEABED


@pytest.mark.parametrize("on_contact", ["stop", "fly_on"])
def test_the_lockstep_kernel_ends_contacts_where_the_scalar_kernel_does(monkeypatch,
                                                                        on_contact):
    """Eleven scenarios of the paper's linear plant with a surface and a seabed: raw steps
    from 0.2-2.7 m to 1.5 m overshoot out of the water or not, one starts at 3.15 m nose down
    toward a seabed at 3.3 m; both kernels give the same statuses, times, metrics and
    logs."""
    from afsmc.scenario import Scenario as Sc
    sc = Sc.load("paper_case2_afsmc_uncertain")
    x0 = np.tile(sc.initial_state(), (11, 1))
    x0[:, 3] = np.linspace(0.2, 3.0, 11)
    x0[-1, 2:4] = -0.5, 3.15
    opts = SimOptions(t_end=15.0, log_every=3, surface=True, seabed_depth=3.3,
                      on_contact=on_contact, workers=2)
    mission = Mission.constant(1.5)
    model = linear_model(load_vehicle_params("chen2019"))
    lock = simulate(model, sc.controller(), x0, 0.0, paper_uncertainty(), mission=mission,
                    options=opts)
    monkeypatch.setattr(simulate_module, "MIN_LOCKSTEP", 10**9)
    scalar = simulate(model, sc.controller(), x0, 0.0, paper_uncertainty(), mission=mission,
                      options=opts)
    assert lock.status == scalar.status
    assert set(lock.status) == {RunStatus.BROKE_SURFACE, RunStatus.OK,
                                RunStatus.STRUCK_SEABED}, lock.status
    assert np.array_equal(lock.t_diverged, scalar.t_diverged)
    assert np.array_equal(lock.n_logged, scalar.n_logged)
    for key in lock.metrics:
        assert np.array_equal(lock.metrics[key], scalar.metrics[key], equal_nan=True), key
    assert np.array_equal(lock.log, scalar.log, equal_nan=True)


def test_the_plant_stepper_stops_at_the_surface_when_the_kernel_does(near_surface):
    sc = _sea()
    ctrl = sc.controller()
    stepper = PlantStepper.from_scenario(sc)
    state, status = ctrl.init(), cl.STATUS_OK
    while status == cl.STATUS_OK and stepper.t < 60.0:
        u, state, _ = ctrl.step(stepper.measured, stepper.z_ref, state, stepper.theta_ref)
        status = stepper.advance(u)
    assert status == cl.STATUS_SURFACE
    assert stepper.t_end == near_surface["stop"].t_diverged[0]


def test_a_campaign_counts_a_hull_out_of_the_water_as_a_failure(tmp_path):
    """The sea_state_hold base from 3.5 m to a hold at 1 m or 6 m in a 2 m sea: the shallow
    cases break the surface and fail; the deep ones fly with their least depth measured."""
    text = (files("afsmc") / "scenarios/sea_state_hold.toml").read_text()
    for a, b in (("initial = { z = 8.0 }", "initial = { z = 3.5 }"), ("Hs = 1.0", "Hs = 2.0")):
        assert a in text
        text = text.replace(a, b)
    (tmp_path / "base.toml").write_text(text)
    (tmp_path / "c.toml").write_text("""
schema_version = 1
name = "near_surface"
scenario = "base.toml"
controllers = ["afsmc"]
cases = 6
seed = 5
chunk_size = 6

[factors."mission.depth"]
distribution = "choice"
values = [1.0, 6.0]
""")
    run_campaign(load_plan(tmp_path / "c.toml"), tmp_path / "out", progress=False,
                 executor=LocalExecutor(1))
    df = load(tmp_path / "out")
    shallow = df["mission.depth"] == 1.0
    assert 0 < shallow.sum() < len(df)
    assert (df.loc[shallow, "status"] == "broke_surface").all()
    assert df.loc[shallow, "failed"].all() and df.loc[shallow, "IAE"].isna().all()
    deep = df[~shallow]
    assert (deep["status"] == "ok").all() and not deep["failed"].any()
    assert (deep["min_depth"] > R).all() and (deep["surface_time"] == 0.0).all()
    assert deep["min_clearance"].isna().all()               # no seabed: not applicable


# -- refusals -----------------------------------------------------------------------------
@pytest.mark.parametrize("kw, key", [
    ({"hull_radius": -0.1}, "hull_radius"), ({"hull_radius": math.inf}, "hull_radius"),
    ({"hull_radius": True}, "hull_radius"), ({"seabed_depth": 0.0}, "seabed_depth"),
    ({"seabed_depth": 0.15}, "seabed_depth"), ({"seabed_depth": math.nan}, "seabed_depth"),
    ({"on_contact": "bounce"}, "on_contact"), ({"on_contact": None}, "on_contact"),
    ({"surface": "yes"}, "surface"), ({"surface": 1}, "surface")])
def test_bad_boundary_settings_are_refused_by_name(kw, key):
    with pytest.raises(InputError) as err:
        SimOptions(**kw)
    assert err.value.key == key


@pytest.mark.parametrize("table, key", [
    ('[boundaries]\nhull_radius = -1.0\n', "boundaries.hull_radius"),
    ('[boundaries]\non_contact = "bounce"\n', "boundaries.on_contact"),
    ('[boundaries]\nsurface = "false"\n', "boundaries.surface"),
    ('[boundaries]\nseabed_depth = 0.1\n', "boundaries"),
    ('[boundaries]\nseabed = 40.0\n', "boundaries.seabed"),
    ('[boundaries]\nseabed_depth = 5.0\n', "plant.initial.z")])     # starts at 8 m
def test_a_scenario_files_bad_boundaries_are_refused_naming_file_and_key(tmp_path, table,
                                                                          key):
    text = (files("afsmc") / "scenarios/sea_state_hold.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("\n[plant]", "\n" + table + "\n[plant]", 1))
    with pytest.raises(InputError) as err:
        Scenario.load(path)
    assert err.value.source == str(path) and err.value.key == key


def test_a_start_out_of_the_water_is_refused_unless_counted_or_relative():
    model = Scenario.load("sea_state_hold").plant()
    ctrl = Scenario.load("sea_state_hold").controller()
    with pytest.raises(InputError, match="hull's radius") as err:
        simulate(model, ctrl, [0.0, 0.0, 0.0, 0.05], t_end=1.0, dt=0.01)
    assert err.value.key == "x0" and "0.05" in err.value.found
    for kw in ({"on_contact": "fly_on"}, {"surface": False}):
        assert simulate(model, ctrl, [0.0, 0.0, 0.0, 0.05], t_end=1.0, dt=0.01,
                        **kw).n_logged[0] == 101
    text = (files("afsmc") / "scenarios/sea_state_hold.toml").read_text()
    with pytest.raises(InputError, match="plant.initial.z"):
        Scenario.from_dict(tomllib.loads(text.replace("z = 8.0", "z = 0.0")), ".", "s")


def test_the_plants_own_reading_of_depth_is_the_default():
    """None: the nonlinear plant of the sea has a surface, the paper's linear model (about an
    operating depth) has none; a value given wins."""
    lin = linear_model(load_vehicle_params("chen2019"))
    nl = Scenario.load("sea_state_hold").plant()
    assert SimOptions().for_plant(nl).surface is True
    assert SimOptions().for_plant(lin).surface is False
    assert SimOptions(surface=True).for_plant(lin).surface is True
    assert SimOptions().surface_z == -math.inf and SimOptions(surface=True).surface_z == R


# -- review follow-ups: more is better, other paths, precedence ------------------------------
def test_a_summary_takes_the_least_depth_as_the_worst_and_its_low_tail():
    """min_depth and min_clearance: more is better, so the worst is the least value and
    "p95" the 5th percentile; for IAE the worst is still the largest."""
    import pandas as pd
    from afsmc.campaign.columns import METRIC_NAMES
    from afsmc.campaign.summary import summarize
    x = np.linspace(0.0, 9.9, 100)
    df = pd.DataFrame({m: np.full(100, np.nan) for m in METRIC_NAMES})
    df["min_depth"], df["IAE"] = x, x
    df["controller"], df["failed"] = "pid", False
    rows = {(r["statistic"], r["metric"]): r["value"] for r in summarize(df, ["pid"], 1)}
    assert rows[("worst", "min_depth")] == 0.0 and rows[("worst", "IAE")] == 9.9
    assert rows[("p95", "min_depth")] == pytest.approx(np.quantile(x, 0.05), abs=1e-12)
    assert rows[("p95", "IAE")] == pytest.approx(np.quantile(x, 0.95), abs=1e-12)


@pytest.mark.parametrize("metric", ["min_depth", "min_clearance"])
def test_a_requirement_refuses_a_metric_where_more_is_better(metric):
    from afsmc.report.requirements import parse_requirements
    with pytest.raises(InputError, match="more .* is better") as err:
        parse_requirements({metric: 2.0}, "req.toml")
    assert err.value.source == "req.toml" and metric in err.value.key
    assert parse_requirements({"surface_time": 1.0}, "req.toml")[0].metric == "surface_time"


def test_a_start_in_a_seabed_missions_seabed_is_refused_naming_the_file_and_key():
    sc = Scenario.load("seabed_following")
    raw = sc.spec.model_dump(exclude_none=True)
    raw["plant"]["initial"] = {"z": 19.95}           # the profile starts at 20 m
    bad = Scenario.from_dict(raw, files("afsmc") / "scenarios", "deep.toml")
    with pytest.raises(InputError) as err:
        bad.run()
    assert err.value.source == "deep.toml" and err.value.key == "plant.initial.z"
    raw["boundaries"] = {"on_contact": "fly_on"}
    counted = Scenario.from_dict(raw, files("afsmc") / "scenarios", "deep.toml")
    assert counted.mission().kind == 1                # flies, counting the contact


def test_flying_too_low_over_a_seabed_mission_strikes_it_at_the_logs_first_contact():
    sc = Scenario.load("seabed_following")
    raw = sc.spec.model_dump(exclude_none=True)
    raw["mission"]["altitude"] = 0.05
    raw["duration"] = 60.0
    stop = Scenario.from_dict(raw, files("afsmc") / "scenarios", "low").run()
    raw["boundaries"] = {"on_contact": "fly_on"}
    fly = Scenario.from_dict(raw, files("afsmc") / "scenarios", "low").run()
    ser = fly.series(0)
    xs, zs = (np.asarray(v, dtype=float) for v in (sc.mission().xs, sc.mission().zs))
    bed = np.array([profile(xs, zs, x)[0] for x in ser["x"]]) - R
    k = _first(ser["z"] > bed)
    assert stop.status[0] is fly.status[0] is RunStatus.STRUCK_SEABED
    assert stop.t_diverged[0] == fly.t_diverged[0] == ser["t"][k]
    assert fly.scenario_metrics(0)["min_clearance"] == np.min(bed - ser["z"]) < 0.0


def test_the_plant_stepper_stops_at_a_flat_seabed_when_the_kernel_does():
    raw = tomllib.loads((files("afsmc") / "scenarios/sea_state_hold.toml").read_text())
    raw.pop("disturbance")
    raw["boundaries"] = {"seabed_depth": 10.05}
    sc = Scenario.from_dict(raw, ".", "hit")
    res = sc.run()
    ctrl, stepper = sc.controller(), PlantStepper.from_scenario(sc)
    state, status = ctrl.init(), cl.STATUS_OK
    while status == cl.STATUS_OK and stepper.t < sc.spec.duration:
        u, state, _ = ctrl.step(stepper.measured, stepper.z_ref, state, stepper.theta_ref)
        status = stepper.advance(u)
    assert res.status[0] is RunStatus.STRUCK_SEABED and status == cl.STATUS_SEABED
    assert stepper.t_end == res.t_diverged[0]


def test_both_kernels_agree_over_a_seabed_missions_profile(monkeypatch):
    """The lockstep comparison over a seabed mission (the profile read under each lane's
    own x_n): the linear plant at 1.5 m/s over a ridge, held 0.5 m above it, the lanes
    starting at different depths and positions."""
    sc = Scenario.load("paper_case2_afsmc_uncertain")
    x0 = np.tile(np.append(sc.initial_state(), 0.0), (9, 1))
    x0[:, 3] = np.linspace(1.0, 2.6, 9)
    x0[:, 4] = np.linspace(0.0, 8.0, 9)
    mission = Mission.seabed([0.0, 10.0, 20.0, 40.0], [3.0, 3.0, 1.6, 3.0], altitude=0.5)
    opts = SimOptions(t_end=25.0, log_every=5, surface=True, on_contact="fly_on", workers=2)
    model = linear_model(load_vehicle_params("chen2019"))
    args = (model, sc.controller(), x0, 0.0, paper_uncertainty())
    lock = simulate(*args, mission=mission, options=opts)
    monkeypatch.setattr(simulate_module, "MIN_LOCKSTEP", 10**9)
    scalar = simulate(*args, mission=mission, options=opts)
    assert lock.status == scalar.status
    assert np.array_equal(lock.t_diverged, scalar.t_diverged)
    for key in lock.metrics:
        assert np.array_equal(lock.metrics[key], scalar.metrics[key], equal_nan=True), key
    clear = lock.metrics["min_clearance"]
    assert np.isfinite(clear).all() and len(set(clear.tolist())) >= 5   # each lane's own


def test_offline_boundary_metrics_equal_the_kernels(near_surface):
    from afsmc.sim.online_metrics import metrics_of_series
    fly = near_surface["fly_on"]
    ser = fly.series(0)
    again = metrics_of_series(ser["t"], ser["z_ref"] - ser["z"], ser["s"], ser["u_fin"], 0.0,
                              60.0, z=ser["z"], surface_z=R)
    for key in ("min_depth", "surface_time", "min_clearance"):
        assert again[key] == fly.scenario_metrics(0)[key], key


def test_campaign_figures_of_runs_without_metrics_warn_about_nothing(tmp_path):
    """Every run of a controller cut short (no IAE, no RMS error): the ECDF has no curve and
    the failure map its one status; neither may warn ("No artists with labels ...")."""
    import warnings

    import pandas as pd
    from afsmc.campaign.figures import plot_ecdf, plot_failure_map
    from afsmc.campaign.store import CampaignStore
    df = pd.DataFrame({"case": [0, 1], "controller": ["pid", "pid"],
                       "status": ["broke_surface"] * 2, "failed": [True, True],
                       "IAE": [np.nan, np.nan], "rms_depth_error": [np.nan, np.nan]})
    store = CampaignStore(tmp_path, {})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plot_ecdf(df, ["pid"], store, "t").is_file()
        assert plot_failure_map(df, ["pid", "afsmc"], [], store, "t").is_file()
