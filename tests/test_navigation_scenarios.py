"""Navigation from scenario files (``[sensors]`` features, ``[estimator]``, ``[faults.NAME]``),
campaigns, ``afsmc compare --estimator`` and the report.

What could go wrong and is checked here: a scenario without the new keys is no longer today's
run; a key of another estimator type, or a fault that cannot be, is flown instead of refused
(or refused with a traceback, or without naming the key); the filter is not told the
scenario's own sensor noise; the scenario's run is not the run its objects make; a campaign
case on an estimator or a fault does not re-run alone with the same numbers, or depends on
its chunk; a comparison on estimators mislabels its rows; the chi-square bands are wrong.
"""
import copy
import csv
import json
import math
import tomllib

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from afsmc.analysis.compare import (build_controllers, parse_estimators, run_comparison)
from afsmc.analysis.consistency import chi2_band, consistency
from afsmc.campaign import load, load_plan, run_campaign
from afsmc.campaign.chunk import group_key
from afsmc.campaign.columns import NAV_METRIC_NAMES as TABLE_NAV
from afsmc.campaign.store import RESULTS_VERSION
from afsmc.cli import main
from afsmc.design import KalmanNoise
from afsmc.errors import InputError
from afsmc.estimators import ComplementaryFilter, KalmanFilter
from afsmc.scenario import Scenario
from afsmc.scenario.estimator_specs import ESTIMATOR_TYPES, ESTIMATORS
from afsmc.sim import Fault, Sensors, simulate
from afsmc.sim.navigation import NAV_METRIC_NAMES

BASE = """
schema_version = 1
name = "nav_base"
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
z = { noise_std = 0.02, rate_hz = 10.0, resolution = 0.002 }
theta = { noise_std = 0.0035, rate_hz = 50.0 }

[estimator]
type = "kalman"

[faults.zbias]
kind = "bias_step"
channel = "z"
start = 2.0
value = 0.1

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
name = "navsmall"
scenario = "base.toml"
controllers = ["pid"]
cases = 6
seed = 99
chunk_size = {chunk}

[factors."estimator.type"]
distribution = "choice"
values = ["none", "kalman", "complementary"]

[factors."faults.zbias.value"]
distribution = "uniform"
low = 0.0
high = 0.3

[factors."sensors.z.noise_std"]
distribution = "log_uniform"
low = 0.005
high = 0.1
"""


def _doc(**changes) -> dict:
    """BASE with dotted keys set (a value None removes the key)."""
    doc = tomllib.loads(BASE)
    for key, value in changes.items():
        node, parts = doc, key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    return doc


def _scenario(**changes) -> Scenario:
    return Scenario.from_dict(_doc(**changes), ".", "nav.toml")


def _plain_doc() -> dict:
    doc = _doc(estimator=None, faults=None)
    doc["sensors"]["z"].pop("resolution")
    return doc


# -- the schema ------------------------------------------------------------------------------
def test_no_navigation_keys_and_their_defaults_are_todays_scenario():
    plain = Scenario.from_dict(_plain_doc(), ".", "a.toml")
    explicit = copy.deepcopy(_plain_doc())
    explicit["estimator"] = {"type": "none", "offset_free": False}
    explicit["faults"] = {}
    explicit["sensors"].update(dvl=True, dvl_max_altitude="inf", dvl_dropout=0.0,
                               wave_pressure=False)
    explicit["sensors"]["q"] = {"resolution": 0.0, "bias_walk": 0.0, "spike_prob": 0.0,
                                "spike_std": 0.0}
    same = Scenario.from_dict(explicit, ".", "b.toml")
    assert plain.spec == same.spec
    for sc in (plain, same):
        assert not sc.navigation() and sc.estimator() is None and sc.faults() == ()
        assert sc.navigation_options() == {} and not sc.sensors().navigation
        assert sc.estimator_settings() is None


@pytest.mark.parametrize("changes, key, expected", [
    ({"estimator.tau": 2.0}, "estimator.tau", "tau is a key of type complementary"),
    ({"estimator.type": "complementary", "estimator.gate": 9.0}, "estimator.gate",
     "gate is a key of type kalman"),
    ({"estimator.type": "complementary", "estimator.offset_free": True},
     "estimator.offset_free", "load offsets"),
    ({"estimator.type": "none", "estimator.z_std": 0.1}, "estimator.z_std", "no z_std"),
    ({"estimator.type": "particle"}, "estimator.type", "'kalman'"),
    ({"estimator.type": "complementary", "estimator.tau": 0.015}, "estimator.tau",
     "two controller periods"),
    ({"estimator.initial_std": [1.0, 1.0]}, "estimator.initial_std", "6"),
    ({"estimator.gate": 0.0}, "estimator.gate", "greater than 0"),
    ({"estimator.gate": "infinite"}, "estimator.gate", ""),
    ({"estimator.heave_accel": -1.0}, "estimator.heave_accel", "greater than or equal to 0"),
    ({"estimator.z_std": 0.0}, "estimator.z_std", "greater than 0"),
    ({"estimator.offset_free": 1}, "estimator.offset_free", "boolean"),
    ({"sensors.z.resolution": -0.1}, "sensors.z.resolution", "greater than or equal to 0"),
    ({"sensors.q.bias_walk": math.nan}, "sensors.q.bias_walk", ""),
    ({"sensors.theta.spike_prob": 1.5}, "sensors.theta.spike_prob", "less than or equal to 1"),
    ({"sensors.z.spike_std": "0.1"}, "sensors.z.spike_std", "number"),
    ({"sensors.dvl_dropout": -0.1}, "sensors.dvl_dropout", "greater than or equal to 0"),
    ({"sensors.dvl_max_altitude": 0.0}, "sensors.dvl_max_altitude", "greater than 0"),
    ({"sensors.dvl_max_altitude": 50.0}, "sensors.dvl_max_altitude", "seabed"),
    ({"sensors.wave_pressure": "yes"}, "sensors.wave_pressure", "boolean"),
    ({"estimator.type": "none", "faults": None, "sensors.dvl": False}, "sensors.dvl",
     "an estimator gives it"),
    ({"faults.zbias.kind": "melt"}, "faults.zbias.kind", "'bias_step'"),
    ({"faults.zbias.channel": None}, "faults.zbias.channel", "a sensor"),
    ({"faults.zbias.channel": "fin"}, "faults.zbias.channel", "a sensor"),
    ({"faults.zbias.value": None}, "faults.zbias.value", "required"),
    ({"faults.zbias.kind": "dropout"}, "faults.zbias.value", "no value"),
    ({"faults.zbias.end": 1.0}, "faults.zbias.end", "after start"),
    ({"faults.zbias.start": 4.0}, "faults.zbias.start", "within the run"),
    ({"faults.zbias.start": -1.0}, "faults.zbias.start", "greater than or equal to 0"),
    ({"faults.zbias.kind": "delay", "faults.zbias.value": 0.015}, "faults.zbias.value",
     "whole number of steps"),
    ({"faults.zbias.kind": "delay", "faults.zbias.value": 3.0}, "faults.zbias.value",
     "at most 255"),
    ({"faults.zbias.kind": "fin_jam", "faults.zbias.value": 2.0}, "faults.zbias.channel",
     "\"fin\" or nothing"),
    ({"faults.zbias.kind": "fin_jam", "faults.zbias.channel": None, "faults.zbias.value": 2.0},
     "faults.zbias.value", "pi/2"),
    ({"faults.zbias.extra": 1.0}, "faults.zbias.extra", "documented keys"),
    ({"faults.9lives": {"kind": "nan", "channel": "z"}}, "faults.9lives", "letters, digits"),
    ({"faults": {f"f{i}": {"kind": "fin_offset", "value": 0.01} for i in range(17)}},
     "faults", "at most 16"),
    ({"estimator": None, "faults": None, "sensors.z.resolution": None,
      "log_columns": ["w_hat"]}, "log_columns", "navigation layer"),
])
def test_bad_navigation_keys_are_refused_naming_the_key(changes, key, expected):
    with pytest.raises(InputError) as err:
        _scenario(**changes).check(log=False)
    assert err.value.source == "nav.toml" and err.value.key == key
    assert expected in err.value.expected + err.value.found, err.value


def test_inf_is_allowed_where_the_table_says_so():
    sc = _scenario(**{"sensors.dvl_max_altitude": "inf", "estimator.gate": "inf",
                      "faults.zbias.end": "INF"})
    assert sc.spec.sensors.dvl_max_altitude == math.inf and sc.estimator().gate == math.inf
    assert sc.faults() == (Fault("bias_step", "z", 2.0, math.inf, 0.1),)
    sc = _scenario(**{"boundaries.seabed_depth": 30.0, "sensors.dvl_max_altitude": 25.0,
                      "plant.initial.z": 8.0})
    assert sc.sensors().dvl_max_altitude == 25.0


def test_a_fin_fault_needs_no_channel():
    sc = _scenario(**{"faults.zbias": {"kind": "fin_jam", "start": 1.0, "value": 0.05},
                      "faults.off": {"kind": "fin_offset", "channel": "fin", "value": -0.01}})
    assert sc.faults() == (Fault("fin_jam", "fin", 1.0, math.inf, 0.05),
                           Fault("fin_offset", "fin", 0.0, math.inf, -0.01))


# -- the estimator a scenario builds ----------------------------------------------------------
def test_the_filter_is_told_the_scenarios_own_sensor_noise():
    """R: estimator.<ch>_std, else the sensor's noise_std when > 0, else KalmanNoise's."""
    sc = _scenario(**{"estimator.q_std": 0.01, "estimator.heave_force_walk": 2.0})
    noise = sc.filter_noise()
    default = KalmanNoise()
    assert noise.z_std == 0.02 and noise.theta_std == 0.0035          # the sensors'
    assert noise.q_std == 0.01                                        # the file's own
    assert noise.w_std == default.w_std                               # a perfect DVL
    assert noise.heave_force_walk == 2.0 and noise.pitch_accel == default.pitch_accel
    kf = sc.estimator()
    assert isinstance(kf, KalmanFilter) and kf.dt == 0.01
    assert kf.design.noise == noise
    np.testing.assert_array_equal(kf.design.Ad, KalmanFilter(sc.design_model(), 0.01,
                                                             noise).design.Ad)
    assert sc.estimator_settings()["noise"]["z_std"] == 0.02


def test_the_estimator_runs_at_the_period_of_the_controller_flown():
    sc = _scenario(**{"controllers.lqr": {"period": 0.05}})
    lqr, _ = sc.controller_named("lqr")
    assert sc.estimator(lqr).dt == 0.05 and sc.estimator().dt == 0.01


def test_the_complementary_filter_is_built_at_the_design_speed():
    sc = _scenario(**{"estimator": {"type": "complementary", "tau": 1.5, "dvl_gain": 0.4}})
    cf = sc.estimator()
    assert isinstance(cf, ComplementaryFilter) and (cf.tau, cf.dvl_gain) == (1.5, 0.4)
    assert cf.params.U == sc.design_speed() == 1.5
    assert "noise" not in sc.estimator_settings()


def test_the_ekf_is_built_on_the_nominal_vehicle_at_the_design_speed():
    from afsmc.estimators import ExtendedKalmanFilter
    sc = _scenario(**{"estimator": {"type": "ekf", "offset_free": True, "gate": 30.0},
                      "uncertainty.coefficient_pct": {"M_uw": 20.0}})
    ekf = sc.estimator()
    assert isinstance(ekf, ExtendedKalmanFilter) and ekf.vehicle == sc.base_vehicle()
    assert ekf.vehicle != sc.vehicle()                    # the plant flies the changed set
    assert (ekf.U, ekf.dt, ekf.gate) == (1.5, 0.01, 30.0)
    assert ekf.design.noise == sc.filter_noise()
    res = sc.run(log=False, warn=False)
    assert res.ok[0] and res.metrics["est_steps"][0] == 401
    assert math.isfinite(res.metrics["nees_mean"][0])


def test_the_registry_has_one_entry_per_estimator_of_afsmc_estimators():
    import afsmc.estimators as est
    assert ESTIMATOR_TYPES[0] == "none" and {"kalman", "complementary"} <= set(ESTIMATORS)
    assert ("ekf" in ESTIMATORS) == hasattr(est, "ExtendedKalmanFilter")
    for name, kind in ESTIMATORS.items():
        assert kind.estimator_class.name == name


def test_with_estimator_keeps_the_keys_the_type_takes():
    sc = _scenario(**{"estimator.gate": 9.0, "estimator.offset_free": True})
    none = sc.with_estimator("none")
    assert none.spec.estimator.type == "none" and none.estimator() is None
    assert none.source == "nav.toml with estimator.type = none"
    cf = sc.with_estimator("complementary")
    assert cf.spec.estimator.given() == {} and isinstance(cf.estimator(), ComplementaryFilter)
    assert sc.with_estimator("kalman") is sc
    blind = _scenario(**{"sensors.dvl": False})
    with pytest.raises(InputError) as err:
        blind.with_estimator("none")
    assert err.value.source == "--estimator" and "sensors.dvl" in err.value.expected
    with pytest.raises(InputError):
        parse_estimators("kalman,kalman")
    with pytest.raises(InputError):
        parse_estimators("kalman,magic")
    assert parse_estimators(" kalman, none ") == ["kalman", "none"]


def test_the_scenarios_run_is_the_run_of_its_objects():
    """Scenario.run passes the estimator, faults and offset-free flight to simulate."""
    sc = _scenario(**{"estimator.offset_free": True})
    res = sc.run(log=False, warn=False)
    ctrl = sc.controller()
    direct = simulate(sc.plant(), ctrl, sc.initial_state(), 0.0, sc.uncertainty(),
                      disturbance=sc.disturbance(), sensors=sc.sensors(), seeds=[5],
                      estimator=KalmanFilter(sc.design_model(), 0.01, sc.filter_noise()),
                      faults=[Fault("bias_step", "z", 2.0, math.inf, 0.1)], offset_free=True,
                      log=False, **sc.run_options())
    assert set(NAV_METRIC_NAMES) <= set(res.metrics)
    for k, v in direct.metrics.items():
        np.testing.assert_array_equal(res.metrics[k], v, err_msg=k)
    assert res.metrics["est_steps"][0] == 401


# -- campaigns --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("navcampaign")
    (tmp / "base.toml").write_text(BASE)
    out = {}
    for chunk in (4, 1):
        path = tmp / f"c{chunk}.toml"
        path.write_text(CAMPAIGN.format(chunk=chunk))
        run_campaign(load_plan(path), tmp / f"out{chunk}", progress=False)
        out[chunk] = (path, load(tmp / f"out{chunk}"))
    return tmp, out


def test_the_campaign_table_names_each_cases_estimator(ran):
    _, out = ran
    path, df = out[4]
    assert RESULTS_VERSION >= 6 and tuple(TABLE_NAV) == NAV_METRIC_NAMES
    assert set(TABLE_NAV) <= set(df.columns)
    assert (df["estimator"] == df["estimator.type"]).all()
    assert set(df["estimator"]) == {"none", "kalman", "complementary"}
    on = df["estimator"] != "none"
    assert df.loc[on, "est_steps"].eq(401).all() and df.loc[~on, "est_steps"].eq(0).all()
    assert df.loc[~on, "est_rms_z"].isna().all() and df.loc[on, "est_rms_z"].gt(0).all()
    kalman = df["estimator"] == "kalman"
    assert df.loc[kalman, "nees_mean"].gt(0).all()
    assert df.loc[df["estimator"] == "complementary", "nees_mean"].isna().all()


def test_the_campaign_does_not_depend_on_its_chunks(ran):
    _, out = ran
    pd.testing.assert_frame_equal(out[4][1], out[1][1], check_exact=True)


def test_every_case_reruns_alone_with_the_same_numbers(ran, tmp_path, capsys):
    """From its scenario file (``afsmc campaign case``), every column of every case."""
    _, out = ran
    path, df = out[4]
    for case in range(6):
        file = tmp_path / f"case{case}.toml"
        assert main(["campaign", "case", str(path), "--case", str(case), "--write",
                     str(file)]) == 0
        sc = Scenario.load(file)
        res = sc.run(log=False, controller=sc.controller_named("pid")[0], warn=False)
        row = df[df["case"] == case].iloc[0]
        m = res.scenario_metrics(0)
        assert row["IAE"] == m["IAE"] and row["E_z"] == m["E_z"]
        for k in NAV_METRIC_NAMES:
            want = m.get(k, math.nan)
            got = row[k]
            assert (got == want) or (math.isnan(got) and not math.isfinite(want)), (case, k)
    capsys.readouterr()


def test_kernel_groups_share_an_estimator_only_with_its_noise_model():
    a = _scenario()
    b = _scenario(**{"sensors.z.noise_std": 0.05})                   # another R
    c = _scenario(**{"estimator": {"type": "none"}, "faults": None})
    d = _scenario(**{"faults.zbias.value": 0.2})                      # per case
    assert group_key(a) != group_key(b) and group_key(a) != group_key(c)
    assert group_key(a) == group_key(d)
    plain = Scenario.from_dict(_plain_doc(), ".", "p.toml")
    noisier = _plain_doc()
    noisier["sensors"]["z"]["noise_std"] = 0.05
    assert group_key(plain) == group_key(Scenario.from_dict(noisier, ".", "q.toml"))
    featured = _plain_doc()
    featured["sensors"]["z"]["spike_prob"] = 0.01                    # navigation: its own call
    assert group_key(plain) != group_key(Scenario.from_dict(featured, ".", "r.toml"))


# -- compare and the report -------------------------------------------------------------------
@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("navcompare")
    (tmp / "s.toml").write_text(BASE)
    out = tmp / "cmp"
    assert main(["compare", str(tmp / "s.toml"), "--controllers", "pid", "--estimator",
                 "kalman,none", "--out", str(out)]) == 0
    assert main(["report", str(out)]) == 0
    return out


def test_compare_on_estimators_gives_both_rows_per_controller(compared):
    rows = list(csv.DictReader((compared / "comparison.csv").open()))
    assert [(r["controller"], r["estimator"]) for r in rows] == [("pid", "kalman"),
                                                                ("pid", "none")]
    assert float(rows[0]["est_rms_z"]) > 0 and rows[1]["est_rms_z"] == ""
    rec = json.loads((compared / "comparison.json").read_text())
    labels = [c["label"] for c in rec["controllers"]]
    assert labels == ["pid (kalman)", "pid (none)"]
    first = rec["controllers"][0]
    assert first["estimator_settings"]["type"] == "kalman"
    assert set(first["navigation"]) == set(NAV_METRIC_NAMES)
    md = (compared / "comparison.md").read_text()
    assert "| controller | estimator |" in md and "NEES in 95 % band" in md
    manifest = json.loads((compared / "manifest.json").read_text())
    assert [s["label"] for s in manifest["scenarios"]] == ["nav_base", "nav_base (none)"]


def test_the_same_comparison_flown_alone_gives_the_same_numbers(compared):
    rec = json.loads((compared / "comparison.json").read_text())
    sc = Scenario.from_dict(tomllib.loads(BASE), ".", "s.toml")
    rows = run_comparison(sc, build_controllers(sc, ["pid"]), ["none"])
    assert rows[0].label == "pid (none)"
    assert rows[0].metrics["IAE"] == rec["controllers"][1]["metrics"]["IAE"]


def test_the_report_shows_the_navigation_table_with_its_bands(compared):
    html = (compared / "report.html").read_text()
    assert 'id="navigation"' in html and "NEES 95 % band" in html
    rec = json.loads((compared / "comparison.json").read_text())
    nav = rec["controllers"][0]["navigation"]
    ref = 'data-ref="comparison.json:controllers/0/navigation/nees_mean"'
    assert ref in html and repr(float(nav["nees_mean"])) in html
    assert not [c for c in consistency(nav) if c["statistic"] == "NEES"]
    band = [c for c in consistency(nav) if c["statistic"] == "NIS"][0]
    assert f"[{band['low']:.4g}, {band['high']:.4g}]" in html


def test_compare_without_an_estimator_keeps_its_columns(tmp_path):
    f = tmp_path / "plain.toml"
    doc = _plain_doc()
    f.write_text(BASE.replace('[estimator]\ntype = "kalman"\n', "").replace(
        '[faults.zbias]\nkind = "bias_step"\nchannel = "z"\nstart = 2.0\nvalue = 0.1\n', "")
        .replace(", resolution = 0.002", ""))
    assert Scenario.load(f).spec == Scenario.from_dict(doc, ".", "x").spec
    sc = Scenario.load(f)
    rows = run_comparison(sc, build_controllers(sc, ["pid"]))
    assert rows[0].label == "pid" and not rows[0].shown and rows[0].navigation == {}


def test_simulate_prints_the_estimator(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(BASE)
    assert main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 0
    printed = capsys.readouterr().out
    assert "estimator = kalman" in printed and "nees_mean = " in printed
    info = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert info["estimator"]["type"] == "kalman" and info["metrics"]["est_steps"] == 401
    header = (tmp_path / "o" / "timeseries.csv").open().readline().strip().split(",")
    assert header[-11:] == ["w_meas", "q_meas", "theta_meas", "w_hat", "q_hat", "theta_hat",
                            "z_hat", "dZ_hat", "dM_hat", "nis", "trace_P"]


# -- the bands --------------------------------------------------------------------------------
@pytest.mark.parametrize("n, dof", [(1, 4.0), (10, 2.0), (401, 2.6), (60000, 4.0)])
def test_the_band_of_a_mean_of_chi_squares(n, dof):
    lo, hi = chi2_band(n, dof)
    assert lo == pytest.approx(stats.chi2.ppf(0.025, n * dof) / n, rel=1e-12)
    assert hi == pytest.approx(stats.chi2.ppf(0.975, n * dof) / n, rel=1e-12)
    assert lo < dof < hi
    # the mean of n draws falls inside 95 % of the time (a seeded check of the band)
    rng = np.random.default_rng(3)
    means = rng.chisquare(dof, size=(4000, n)).mean(axis=1) if n <= 401 else None
    if means is not None:
        inside = np.mean((means >= lo) & (means <= hi))
        assert 0.93 < inside < 0.97


def test_consistency_reads_the_metrics():
    rows = consistency({"nees_mean": 4.1, "nis_mean": 9.0, "nis_dof_mean": 2.0,
                        "est_steps": 1000})
    # a run's NEES gets no band (its errors are correlated in time): the NIS only
    assert [(r["statistic"], r["inside"], r["n"], r["n_from"]) for r in rows] == [
        ("NIS", False, 1000, "est_steps")]
    assert consistency({"nees_mean": None, "nis_mean": 2.0, "nis_dof_mean": 2.0,
                        "est_steps": 10, "nis_steps": 9})[0]["n"] == 9
    assert consistency({"est_steps": 0, "nees_mean": None}) == []
    assert all(math.isnan(v) for v in chi2_band(0, 4.0))                  # no steps


def test_the_truth_arm_reads_the_true_state_and_keeps_the_fin_faults():
    """``estimator.type = "truth"``: perfect sensors, no estimator, no sensor faults, the fin
    faults kept; a run of it is the run of the same scenario without sensors and estimator."""
    jam = {"kind": "fin_jam", "start": 1.0, "end": 2.0, "value": 0.1}
    sc = _scenario(**{"estimator.type": "truth", "faults.jam": jam})
    assert sc.sensors() == Sensors() and sc.estimator() is None
    assert [f.kind for f in sc.faults()] == ["fin_jam"]
    assert sc.spec.navigation_keys() == ["faults.jam"]
    ideal = _doc(estimator=None, faults={"jam": jam})
    ideal.pop("sensors")
    a = sc.run(log=True)
    b = Scenario.from_dict(ideal, ".", "ideal.toml").run(log=True)
    for name in ("z", "u_cmd", "u_fin"):
        assert np.array_equal(a.series(0)[name], b.series(0)[name]), name
    with pytest.raises(InputError, match="estimator"):
        _scenario(**{"estimator.type": "truth", "estimator.offset_free": True})
    assert Scenario.load("realistic_navigation").with_estimator("truth").navigation() is False


def test_simulate_plots_the_estimators_internals(tmp_path):
    from afsmc.analysis.run_report import write_run
    sc = _scenario()
    paths = write_run(sc, sc.run(log=True), tmp_path)
    assert (tmp_path / "navigation.png") in paths and (tmp_path / "navigation.png").stat().st_size
    plain = Scenario.from_dict(_plain_doc(), ".", "plain.toml")
    assert not any(p.name == "navigation.png" for p in write_run(plain, plain.run(log=True),
                                                                 tmp_path / "plain"))
