"""Missions, the reference generator, scenario files and ``afsmc simulate``."""
import csv
import json

import numpy as np
import pytest

from afsmc.cli import main
from afsmc.errors import InputError
from afsmc.scenario import Scenario, shipped_scenarios
from afsmc.sim.missions import Mission, profile, reference_update


def _generate(mission, t_end=60.0, dt=0.01, x_speed=1.5, z0=0.0):
    arr = mission.arrays()
    st = np.array([z0, 0.0])
    out = [reference_update(k * dt, k * dt * x_speed, 1.5, arr, 0.0, dt, st)
           for k in range(int(t_end / dt))]
    return np.array(out)


def test_profiles():
    m = Mission.steps([0, 10, 20], [1.0, 5.0, 2.0])
    xs, zs = m.arrays().xs, m.arrays().zs
    assert profile(xs, zs, 5.0)[0] == 1.0 and profile(xs, zs, 10.0)[0] == 5.0
    assert profile(xs, zs, 25.0)[0] == 2.0
    r = Mission.ramp(0.0, 10.0, 5.0, 15.0).arrays()
    assert profile(r.xs, r.zs, 10.0) == (5.0, 1.0)
    y = Mission.yoyo(5.0, 15.0, 0.5, 2).arrays()
    assert profile(y.xs, y.zs, 20.0)[0] == 15.0 and profile(y.xs, y.zs, 40.0)[0] == 5.0
    assert profile(y.xs, y.zs, 30.0) == (10.0, -0.5)


def test_generator_respects_rate_and_acceleration():
    ref = _generate(Mission.constant(10.0, max_rate=0.5, max_accel=0.1))
    z, v = ref[:, 0], ref[:, 1]
    assert np.abs(v).max() <= 0.5 + 1e-12
    assert np.abs(np.diff(v)).max() <= 0.1 * 0.01 + 1e-12
    assert abs(z[-1] - 10.0) < 0.01 and z.max() < 10.0 + 0.01   # arrives, no overshoot
    raw = _generate(Mission.constant(10.0))
    assert np.all(raw[:, 0] == 10.0)                            # no limits: the raw step


def test_seabed_csv(tmp_path):
    f = tmp_path / "bed.csv"
    f.write_text("x,depth\n0,20\n100,30\n")
    m = Mission.seabed_csv(f, altitude=3.0, lookahead_s=0.0)
    ref = _generate(m, t_end=10.0)                              # x = 1.5 t
    assert ref[-1, 0] == pytest.approx(20 + 10 * (1.5 * 9.99) / 100 - 3.0, abs=1e-9)
    f.write_text("x,depth\n0,20\nten,30\n")
    with pytest.raises(InputError, match="line 3"):
        Mission.seabed_csv(f, altitude=3.0)
    with pytest.raises(InputError, match="no such file"):
        Mission.seabed_csv(tmp_path / "none.csv", altitude=3.0)


def test_shipped_scenarios_load_and_cover_the_issue():
    names = shipped_scenarios()
    for n in ("paper_case1_smc_nominal", "paper_case1_smc_uncertain",
              "paper_case2_afsmc_uncertain", "nonlinear_step_paper_gains",
              "nonlinear_step_remedies", "yoyo_noise_waves", "seabed_following"):
        assert n in names
        Scenario.load(n).controller()                          # builds without error


def test_real_fins_paper_gains_diverge_remedies_work():
    bad = Scenario.load("nonlinear_step_paper_gains").run()
    assert bad.status[0].name.startswith("DIVERGED") and np.isfinite(bad.t_diverged[0])
    good = Scenario.load("nonlinear_step_remedies").run().scenario_metrics(0)
    assert good["settling_time"] < 40 and abs(good["steady_state_error"]) < 0.01
    assert good["max_abs_u"] <= np.radians(15) + 1e-12


def test_bad_mission_values_name_the_scenario(tmp_path):
    text = _scenario_text().replace('type = "constant"\ndepth = 0.0',
                                    'type = "yoyo"\ntop = 5.0\nbottom = 5.0\n'
                                    'vertical_speed = 0.3\ncycles = 2')
    f = tmp_path / "yoyo_scenario.toml"
    f.write_text(text)
    with pytest.raises(InputError) as info:
        Scenario.load(f).mission()
    assert "yoyo_scenario.toml" in str(info.value) and info.value.key == "mission"
    assert "top and bottom must differ" in str(info.value)


def _scenario_text():
    return (Scenario.load("nonlinear_step_remedies").folder /
            "nonlinear_step_remedies.toml").read_text()


@pytest.mark.parametrize("edit, key, found", [
    (("[fins]", "[fins]\ncolour = 1"), "fins.colour", "unknown"),
    (("max_deg = 15.0", "max_deg = \"big\""), "fins.max_deg", "'big'"),
    (("max_deg = 15.0", "max_deg = -15.0"), "fins.max_deg", "-15.0"),
    (("duration = 60.0", ""), "duration", "missing"),
    (("type = \"constant\"", "type = \"spiral\""), "mission", "'spiral'"),
    (("poles = [-0.5, -0.6, -0.7, -0.8]", ""), "controller", "keys ["),
    (("period = 0.001", "period = 0.0015"), "controller.period", "multiple of dt"),
])
def test_bad_scenarios_are_refused_before_running(tmp_path, edit, key, found):
    f = tmp_path / "bad_scenario.toml"
    f.write_text(_scenario_text().replace(*edit))
    with pytest.raises(InputError) as info:
        Scenario.load(f)
    err = info.value
    assert "bad_scenario.toml" in str(err) and err.key.startswith(key), str(err)
    assert found in err.found or found in str(err), str(err)


def test_simulate_command_writes_files(tmp_path, capsys):
    assert main(["simulate", "nonlinear_step_remedies", "--out", str(tmp_path)]) == 0
    with (tmp_path / "timeseries.csv").open() as fh:
        header = next(csv.reader(fh))
    for col in ("t", "z", "z_ref", "theta", "q", "w", "s", "u_cmd", "u_fin"):
        assert col in header
    info = json.loads((tmp_path / "metrics.json").read_text())
    assert info["status"] == "ok" and info["metrics"]["E_z"] is not None
    assert (tmp_path / "response.png").stat().st_size > 0
    assert main(["simulate", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_yoyo_with_noise_and_waves_tracks():
    """The s_dot estimate survives sampled, noisy sensors and waves: the yo-yo is flown."""
    res = Scenario.load("yoyo_noise_waves").run()
    ser = res.series(0)
    assert res.status[0].name == "OK"
    err = ser["z_ref"] - ser["z"]
    assert np.sqrt(np.mean(err**2)) < 0.3 and ser["z"].max() > 14.5 and ser["z"].min() < 5.5
    assert np.abs(ser["u_fin"]).max() <= np.radians(15) + 1e-12


def test_seabed_following_keeps_altitude():
    res = Scenario.load("seabed_following").run()
    m = res.scenario_metrics(0)
    assert res.status[0].name == "OK" and m["IAE"] / 250.0 < 0.05    # mean |error| < 5 cm


def test_coefficient_pct_changes_the_plant_not_the_design(tmp_path):
    text = _scenario_text().replace("[fins]", "[uncertainty]\ncoefficient_pct = { M_uw = 10.0 }\n\n[fins]")
    f = tmp_path / "pct_scenario.toml"
    f.write_text(text)
    sc = Scenario.load(f)
    assert sc.vehicle().M_uw == pytest.approx(24.0 * 1.1)
    assert sc.design_model().params.M_uw == 24.0
    f.write_text(text.replace("M_uw = 10.0", "M_xx = 10.0"))
    with pytest.raises(InputError, match="coefficient_pct.M_xx"):
        Scenario.load(f).vehicle()


def test_anti_windup_holds_the_depth_integral_of_an_smc(tmp_path):
    """A raw 6 m step (no reference generator) saturates the fin for seconds: the depth integral
    of an SMC with integral action winds up and the vehicle is lost, unless anti-windup holds it."""
    text = (_scenario_text().replace('type = "afsmc"', 'type = "smc"')
            .replace("[controller.afsmc]\nk3 = 0.5\n", "")       # the AFSMC's table: refused
            .replace("max_rate = 0.3\nmax_accel = 0.05\n", "").replace("depth = 0.0", "depth = 8.0"))
    f = tmp_path / "smc_scenario.toml"
    f.write_text(text)
    on = Scenario.load(f).run()
    f.write_text(text.replace("anti_windup = true", "anti_windup = false"))
    off = Scenario.load(f).run()
    assert on.status[0].name == "OK" and on.scenario_metrics(0)["settling_time"] < 40
    assert off.status[0].name.startswith("DIVERGED")
