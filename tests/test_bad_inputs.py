"""Bad input is refused at the edge with file, key, expected and found; never a traceback,
never silently accepted (hardening issue, items 3, 5, 8 and 10). What a refusal must name is
the bad-input corpus' rule (bad_input_helpers.assert_names); the corpus itself runs in
test_bad_input_corpus.py."""
import math

import numpy as np
import pytest

from afsmc.control import AFSMC, SMC, AfsmcGains
from afsmc.errors import InputError
from afsmc.fuzzy import FuzzySystem, TermSet
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario
from bad_input_helpers import assert_names

BASE = (Scenario.load("nonlinear_step_remedies").folder / "nonlinear_step_remedies.toml").read_text()
PAPER = (Scenario.load("paper_case2_afsmc_uncertain").folder /
         "paper_case2_afsmc_uncertain.toml").read_text()


def _refused(tmp_path, text, build=False, name="bad_scenario.toml", key=None):
    """The InputError of a scenario file, whose message names the file (and ``key``) by the
    bad-input corpus' rule."""
    f = tmp_path / name
    f.write_text(text) if isinstance(text, str) else f.write_bytes(text)
    with pytest.raises(InputError) as info:
        sc = Scenario.load(f)
        if build:
            sc.check()
    assert_names(info.value, file=name, key=key)
    return info.value


@pytest.mark.parametrize("edit, key, found", [
    (("duration = 60.0", 'duration = "60"'), "duration", "a string"),
    (("anti_windup = true", 'anti_windup = "true"'), "controller.anti_windup", "a string"),
    (("anti_windup = true", "anti_windup = 1"), "controller.anti_windup", "an integer"),
    (("k3 = 0.5", "k3 = true"), "controller.afsmc.k3", "a boolean"),
    (("seed = 1", "seed = 1.0"), "seed", "a float"),
    (("seed = 1", "seed = -1"), "seed", "-1"),
    (("duration = 60.0", "duration = nan"), "duration", "nan"),
    (("speed = 1.5", "speed = inf"), "plant.speed", "inf"),
    (("speed = 1.5", "speed = 1e300"), "plant.speed", "1e+300"),
    (("transform = \"qr\"\n", ""), "controller.transform", "missing"),
    (("poles = [-0.5, -0.6, -0.7, -0.8]", "poles = [-0.5, -0.6, -0.7]"), "controller.poles",
     "4 poles for a 5-state design"),
    (("poles = [-0.5, -0.6, -0.7, -0.8]", "poles = [-0.5, -0.5, -0.7, -0.8]"),
     "controller.poles", "distinct"),
    (("poles = [-0.5, -0.6, -0.7, -0.8]", "poles = [-0.5, 0.6, -0.7, -0.8]"),
     "controller.poles", "0.6"),
    (("dt = 0.001", "dt = 0.7"), "duration", "whole number"),
    (("dt = 0.001", "dt = 100.0"), "dt", "less than or equal to 1"),
    (("speed = 1.5", "speed = 1e-300"), "plant.speed", "greater than or equal to 0.05"),
    (("z = 2.0", "z = 2e4"), "plant.initial.z", "20000.0"),
    (("k3 = 0.5", "k3 = 1e308"), "controller.afsmc.k3", "1e+308"),
    (("name = \"nonlinear_step_remedies\"", "name = \"\""), "name", "at least 1 character"),
    (("schema_version = 1", "schema_version = 1.0"), "schema_version", "a float"),
    (("schema_version = 1", "schema_version = true"), "schema_version", "a boolean"),
    (("duration = 60.0", "duration = 60.0005"), "duration", "whole number"),
    (("rate_deg_s = 30.0", "rate_deg_s = nan"), "fins.rate_deg_s", "nan"),
    (("[mission]", "[disturbance.waves]\nHs = -1.0\n\n[mission]"), "disturbance.waves.Hs",
     "-1.0"),
    (("[mission]", "[disturbance.waves]\ncomponents = 1000000\n\n[mission]"),
     "disturbance.waves.components", "1000000"),
])
def test_scenario_values_refused(tmp_path, edit, key, found):
    err = _refused(tmp_path, BASE.replace(*edit), key=key)
    assert err.key.startswith(key), str(err)
    assert found in str(err), str(err)


def test_c1_of_the_wrong_length_names_the_key(tmp_path):
    err = _refused(tmp_path, PAPER.replace("C1 = [1.02, -1.0, -1.46]", "C1 = [1.02, -1.0]"))
    assert err.key == "controller.C1" and "3 values for a 4-state design" in str(err)


def test_unstable_surface_from_c1_names_the_key(tmp_path):
    err = _refused(tmp_path, PAPER.replace('transform = "paper"', 'transform = "qr"'),
                   build=True)
    assert err.key == "controller.C1" and "left half-plane" in str(err)


def test_coefficient_pct_keys_and_results(tmp_path):
    add = lambda table: BASE.replace("[fins]", f"[uncertainty]\ncoefficient_pct = {table}\n\n[fins]")  # noqa: E731
    err = _refused(tmp_path, add('{ name = 10.0 }'))
    assert err.key == "uncertainty.coefficient_pct.name"
    err = _refused(tmp_path, add('{ M_uw = "10" }'))
    assert err.key == "uncertainty.coefficient_pct.M_uw"
    # the changed set is validated like a file (W = m g): the weight follows the mass unless
    # it is given too, and then it must agree
    f = tmp_path / "pct.toml"
    f.write_text(add('{ mass = -10.0 }'))
    v = Scenario.load(f).vehicle()
    assert v.mass == pytest.approx(30.48 * 0.9) and v.weight == pytest.approx(299.0 * 0.9)
    err = _refused(tmp_path, add('{ mass = -10.0, weight = 5.0 }'), build=True)
    assert "m g" in str(err) and "after the change" in str(err)
    # a percentage of a coefficient that is 0 (x_G here) would silently change nothing
    assert _refused(tmp_path, add('{ x_G = 50.0 }'), build=True).key == \
        "uncertainty.coefficient_pct.x_G"


def test_integral_action_works_with_the_paper_transform(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(BASE.replace('transform = "qr"', 'transform = "paper"'))
    d = Scenario.load(f).design()
    assert d.M.shape == (5, 5) and np.all(d.sliding_poles.real < 0)
    assert np.abs(d.M @ d.M.T - np.eye(5)).max() < 1e-14


def test_fins_inf_as_documented(tmp_path):
    for value in ('"inf"', "inf"):
        f = tmp_path / "s.toml"
        f.write_text(BASE.replace("max_deg = 15.0", f"max_deg = {value}"))
        assert math.isinf(Scenario.load(f).fins().max_deg)
    _refused(tmp_path, BASE.replace("max_deg = 15.0", 'max_deg = "none"'))


def test_unreadable_scenario_files(tmp_path):
    assert "UTF-8" in str(_refused(tmp_path, b"name = \"\xff\xfe\"\n"))
    deep = "x = " + "[" * 3000 + "]" * 3000 + "\n"
    assert "nest" in str(_refused(tmp_path, deep))
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(InputError, match="folder"):
        Scenario.load(tmp_path / "folder.toml")
    err = _refused(tmp_path, BASE.replace('name = "nonlinear_step_remedies"',
                                          'name = "' + "x" * 100_000 + '"').replace(
        "duration = 60.0", 'duration = "' + "y" * 100_000 + '"'))
    assert len(str(err)) < 1000                              # huge values are shortened


def test_missing_parameter_set_names_the_scenario_key(tmp_path):
    err = _refused(tmp_path, BASE.replace('"prestero2001"', '"nowhere.toml"'), build=True)
    assert err.key == "plant.parameters" and "nowhere.toml" in err.found


def test_yoyo_cycles_and_mission_size_are_bounded(tmp_path):
    text = BASE.replace('type = "constant"\ndepth = 0.0',
                        'type = "yoyo"\ntop = 5.0\nbottom = 15.0\nvertical_speed = 0.3\n'
                        'cycles = 100000000')
    assert _refused(tmp_path, text).key == "mission.cycles"


def test_a_log_too_large_for_memory_names_the_file(tmp_path):
    err = _refused(tmp_path, BASE.replace("duration = 60.0", "duration = 1e7"), build=True)
    assert "GiB" in err.found and "log_every" in err.found


def test_parameter_sets_that_validate_also_simulate(tmp_path):
    """x_G = 0.8325 m makes the nonlinear mass matrix singular for prestero2001."""
    from importlib import resources
    text = (resources.files("afsmc.params") / "data" / "prestero2001.toml").read_text()
    f = tmp_path / "v.toml"
    f.write_text(text.replace("x_G = 0.0 ", "x_G = 0.8325 "))
    with pytest.raises(InputError) as info:
        load_vehicle_params(f)
    assert "mass matrix of the nonlinear plant" in info.value.key
    assert "singular" in info.value.found or "not positive definite" in info.value.found
    f.write_bytes(text.encode().replace(b"REMUS", b"REMUS \xff"))
    with pytest.raises(InputError, match="UTF-8"):
        load_vehicle_params(f)
    f.write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")       # the scenario reader's guard
    with pytest.raises(InputError, match="nested"):
        load_vehicle_params(f)


def test_controller_step_checks_its_inputs(design):
    ctrl = AFSMC(design)
    state = ctrl.init()
    x = np.array([0.02, 0.04, 0.1, 2.0])
    with pytest.raises(InputError, match="state"):
        ctrl.step(x, 0.0, state[:3])                  # would be written past its end
    with pytest.raises(InputError, match="x"):
        ctrl.step(x[:3], 0.0, state)
    with pytest.raises(InputError, match="z_ref"):
        ctrl.step(x, math.nan, state)
    with pytest.raises(InputError, match="gains.k3"):
        AFSMC(design, gains=AfsmcGains(k3=math.nan))
    with pytest.raises(InputError, match="dt"):
        SMC(design, dt=0.0)


def test_a_nan_sample_does_not_poison_the_controller(design):
    """Refused, state untouched: skipping the bad sample gives exactly the run without it."""
    ctrl = AFSMC(design)
    xs = [np.array([0.02, 0.04, 0.1, 2.0 - 0.01 * k]) for k in range(20)]
    clean, state = [], ctrl.init()
    for x in xs:
        u, state, _ = ctrl.step(x, 0.0, state)
        clean.append(u)
    dropped, state = [], ctrl.init()
    for k, x in enumerate(xs):
        if k == 7:
            before = state.copy()
            with pytest.raises(InputError, match="finite"):
                ctrl.step(np.array([np.nan, 0.0, 0.1, 2.0]), 0.0, state)
            assert np.array_equal(state, before) and np.all(np.isfinite(state))
        u, state, _ = ctrl.step(x, 0.0, state)
        dropped.append(u)
    assert dropped == clean


def test_evaluate_batch_with_more_input2_terms_than_outputs():
    """The batch path's scratch holds the input-2 degrees too (it was sized by the outputs)."""
    t1 = TermSet.from_breakpoints(("A", "B"), (-1, -1, 1, 1))
    t2 = TermSet.from_breakpoints(tuple("abcdefg"), np.linspace(-1, 1, 9))
    out = TermSet.from_triangles(("Y",), ((0, 1, 2),))
    fis = FuzzySystem(t1, t2, out, [["Y"] * 7, ["Y"] * 7])
    x1, x2 = np.linspace(-1, 1, 50), np.linspace(1, -1, 50)
    batch = fis(x1, x2)
    assert np.array_equal(batch, [fis(a, b) for a, b in zip(x1, x2)])


@pytest.mark.parametrize("edit, key", [
    (('type = "constant"\ndepth = 0.0', 'type = "steps"\ntimes = [0.0, 90.0]\ndepths = [0.0, 1.0]'),
     "mission.times"),
    (("[fins]", "[sensors.z]\nrate_hz = 1e-6\n\n[fins]"), "sensors.z.rate_hz"),
    (("[fins]", "[sensors.z]\nrate_hz = 5000.0\n\n[fins]"), "sensors.z.rate_hz"),
    (("window = [30.0, 60.0]", "window = [30.0, 30.0005]"), "window"),
    (("period = 0.001", "period = 61.0"), "controller.period"),
])
def test_checks_across_tables_name_the_key(tmp_path, edit, key):
    err = _refused(tmp_path, BASE.replace(*edit), key=key)
    assert err.key == key, str(err)


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "folder"])
def test_an_input_that_is_not_a_regular_file_is_refused_before_reading(tmp_path, kind):
    """Hardening 2: a FIFO as a scenario, gains, campaign, profile or vehicle file hung for
    ever, /dev/zero was read until memory ran out. Every input file is read through
    errors.read_input_bytes, which refuses anything but a regular file before reading. The
    FIFO has no writer: a read would block this test for ever (pytest's timeout is CI's)."""
    import os
    from afsmc.campaign.spec import load_campaign
    from afsmc.errors import read_text_file
    from afsmc.scenario import load_gains
    path = {"fifo": tmp_path / "pipe.toml", "dev_zero": "/dev/zero",
            "folder": tmp_path / "dir.toml"}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    found = {"fifo": "named pipe", "dev_zero": "character device", "folder": "a folder"}[kind]
    for reader in (read_text_file, Scenario.load, load_gains, load_campaign,
                   load_vehicle_params):
        with pytest.raises(InputError) as info:
            reader(path)
        assert str(path) in info.value.source and found in info.value.found, reader


def test_a_profile_that_is_not_one_is_refused_without_echoing_its_first_line(tmp_path):
    """Hardening 2: a system file given as profile_csv had its first line printed in the
    message; now only its column names (when they look like names) or its field count."""
    from afsmc.sim import Mission
    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin\n")
    with pytest.raises(InputError) as info:
        Mission.seabed_csv(secret, altitude=2.0)
    assert info.value.key == "header" and "/bin/bash" not in str(info.value)
    assert "root:x" not in str(info.value)
    assert "1 field" in info.value.found
    named = tmp_path / "named.csv"
    named.write_text("distance,z\n0,1\n1,2\n")
    with pytest.raises(InputError) as info:
        Mission.seabed_csv(named, altitude=2.0)
    assert info.value.found == "columns 'distance', 'z'"
