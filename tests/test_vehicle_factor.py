"""The vehicle as a campaign factor (a choice over parameter sets), direct coefficient values
(``[plant.coefficients]``, M_uw across 0), results that name each case's vehicle, and
``afsmc compare --parameters``."""
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
from pandas.api.types import is_string_dtype

from afsmc.campaign import load, load_plan, run_campaign
from afsmc.campaign.chunk import design_for, design_key
from afsmc.campaign.shipped import shipped_path
from afsmc.cli import main
from afsmc.errors import InputError
from afsmc.params import available_parameter_sets
from afsmc.params.vehicle import CHANGED_BY_USER
from afsmc.scenario import Scenario

BASE = """
schema_version = 1
name = "vehicle_base"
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
name = "vehicles_small"
scenario = "base.toml"
controllers = ["pid", "afsmc"]
cases = 8
seed = 7
chunk_size = 3
design = "latin_hypercube"

[factors."plant.parameters"]
distribution = "choice"
values = ["remus100_fossen", "prestero2001", "npsauv2", "my_remus.toml"]

[factors."plant.coefficients.M_uw"]
distribution = "uniform"
low = -20.0
high = 20.0
"""


def _files(tmp_path, campaign=CAMPAIGN):
    (tmp_path / "base.toml").write_text(BASE)
    # a parameter file next to the campaign file: a relative path among the choices
    text = resources.files("afsmc.params").joinpath("data", "remus100_fossen.toml").read_text()
    (tmp_path / "my_remus.toml").write_text(text.replace('name = "remus100_fossen"',
                                                         'name = "my_remus"'))
    path = tmp_path / "c.toml"
    path.write_text(campaign)
    return path


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("vehicles")
    path = _files(tmp)
    run_campaign(load_plan(path), tmp / "out", progress=False)
    return path, load(tmp / "out"), tmp / "out"


def test_every_case_names_its_vehicle_and_the_factor_its_value(ran):
    path, df, _ = ran
    plan = load_plan(path)
    assert is_string_dtype(df["plant.parameters"]) and is_string_dtype(df["vehicle"])
    for case in range(plan.n_cases):
        row = df[df["case"] == case].iloc[0]
        value = plan.overrides(case)["plant.parameters"]
        assert row["plant.parameters"] == value
        name = "my_remus" if value.endswith("my_remus.toml") else value
        assert row["vehicle"] == f"{name} (changed)"            # M_uw is set in every case
        assert row["plant.coefficients.M_uw"] == plan.overrides(case)["plant.coefficients.M_uw"]
    # a latin hypercube over 4 choices: each vehicle in 2 of the 8 cases
    assert df.groupby("plant.parameters")["case"].nunique().tolist() == [2, 2, 2, 2]
    # the relative path was read from the campaign file's folder, and recorded absolute
    paths = [v for v in plan.spec.factors["plant.parameters"].values if v.endswith(".toml")]
    assert paths == [str((path.parent / "my_remus.toml").resolve())]
    assert (df["plant.coefficients.M_uw"] < 0).any() and (df["plant.coefficients.M_uw"] > 0).any()


def test_a_case_of_another_vehicle_reruns_alone_with_the_same_numbers(ran, tmp_path, capsys):
    path, df, _ = ran
    plan = load_plan(path)
    cases = {plan.overrides(i)["plant.parameters"]: i for i in range(plan.n_cases)}
    for value in ("remus100_fossen", "npsauv2"):
        case = cases[value]
        out = tmp_path / f"case{case}.toml"
        assert main(["campaign", "case", str(path), "--case", str(case), "--write",
                     str(out)]) == 0
        assert value in capsys.readouterr().out
        sc = Scenario.load(out)
        assert sc.spec.plant.parameters == value
        for name in ("pid", "afsmc"):
            res = sc.run(log=False, controller=sc.controller_named(name)[0], warn=False)
            row = df[(df["case"] == case) & (df["controller"] == name)].iloc[0]
            assert row["IAE"] == res.metrics["IAE"][0] and row["E_z"] == res.metrics["E_z"][0]


def test_the_designs_are_taken_on_each_cases_vehicle(ran):
    path, _, _ = ran
    plan = load_plan(path)
    fp = plan.fingerprint()
    keys = set()
    for i in range(plan.n_cases):
        sc = plan.case_scenario(i)
        shared, fresh = design_for(sc, "afsmc", fp), sc.controller_named("afsmc")[0]
        for a, b in zip(_leaves(shared.params), _leaves(fresh.params)):
            np.testing.assert_array_equal(a, b)
        keys.add(design_key(sc, "afsmc"))
        assert sc.design_model().B.tolist() != \
            Scenario.load(path.parent / "base.toml").design_model().B.tolist() or \
            sc.spec.plant.parameters == "prestero2001"
    assert len(keys) == plan.n_cases                # each vehicle and M_uw: its own design


def _leaves(params) -> list:
    if isinstance(params, tuple):
        return [leaf for p in params for leaf in _leaves(p)]
    return [np.asarray(params)]


def test_the_summary_compares_the_controllers_per_vehicle(ran):
    _, _, out = ran
    text = (out / "summary.md").read_text()
    assert "### `plant.parameters`" in text
    for value in ("= remus100_fossen", "= prestero2001", "= npsauv2"):
        assert value in text
    assert "| `plant.parameters` | choice (values = [" in text


def test_the_fingerprint_holds_every_vehicle_of_the_choice(tmp_path):
    path = _files(tmp_path)
    before = load_plan(path).fingerprint()
    own = tmp_path / "my_remus.toml"
    text = own.read_text()
    i_yy = re.search(r"^I_yy = ([0-9.]+)", text, flags=re.M)
    own.write_text(text.replace(i_yy.group(0), f"I_yy = {float(i_yy.group(1)) * 1.01}"))
    assert load_plan(path).fingerprint() != before


# -- [plant.coefficients] ------------------------------------------------------------------
def _scenario(tmp_path, coefficients: str, parameters="remus100_fossen") -> Scenario:
    text = BASE.replace('parameters = "prestero2001"', f'parameters = "{parameters}"')
    path = tmp_path / "s.toml"
    path.write_text(text + f"\n[plant.coefficients]\n{coefficients}\n")
    return Scenario.load(path)


@pytest.mark.parametrize("value", [-5.0, 5.0])
def test_a_coefficient_set_across_zero_changes_the_vehicle_and_its_design(tmp_path, value):
    sc = _scenario(tmp_path, f"M_uw = {value}")          # 0 in remus100_fossen
    v = sc.base_vehicle()
    assert v.M_uw == value and v.sources["M_uw"] == CHANGED_BY_USER
    assert sc.vehicle().M_uw == value                     # the plant flies it
    assert sc.vehicle_name() == "remus100_fossen (changed)"
    plain = Scenario.load(tmp_path / "s.toml").spec.plant.coefficients
    assert plain == {"M_uw": value}
    other = _scenario(tmp_path, "M_uw = 0.0")
    assert not np.array_equal(sc.design_model().A, other.design_model().A)
    res = sc.run(log=False, warn=False)
    assert res.ok[0]


def test_a_percentage_applies_on_top_of_a_set_coefficient(tmp_path):
    text = BASE.replace('parameters = "prestero2001"', 'parameters = "remus100_fossen"')
    path = tmp_path / "s.toml"
    path.write_text(text + "\n[plant.coefficients]\nM_uw = -4.0\n\n[uncertainty]\n"
                    "coefficient_pct = { M_uw = 50.0 }\n")
    sc = Scenario.load(path)
    assert sc.base_vehicle().M_uw == -4.0 and sc.vehicle().M_uw == -6.0


@pytest.mark.parametrize("line, key, found", [
    ("M_uwx = 1.0", "plant.coefficients.M_uwx", "M_uwx"),
    ("Z_ww = 3.0", "plant.coefficients.Z_ww", "3.0"),       # damping opposes motion: <= 0
    ("M_qq = 1.0", "plant.coefficients.M_qq", "1.0"),
    ("mass = -1.0", "plant.coefficients.mass", "-1.0"),
    ('M_uw = "-5"', "plant.coefficients.M_uw", "'-5'"),
])
def test_a_bad_coefficient_is_refused_naming_its_key(tmp_path, capsys, line, key, found):
    with pytest.raises(InputError) as exc:
        _scenario(tmp_path, line).base_vehicle()
    assert exc.value.key == key and found in exc.value.found
    assert main(["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert key in err and "s.toml" in err and not (tmp_path / "o").exists()


# -- bad factors over vehicles ---------------------------------------------------------------
@pytest.mark.parametrize("factor, key, text", [
    ('[factors."plant.parameters"]\ndistribution = "choice"\nvalues = ["prestero2001", '
     '"no_such_set"]', "factors.plant.parameters", "no_such_set"),
    ('[factors."plant.parameters"]\ndistribution = "choice"\nvalues = ["prestero2001", 1.0]',
     "factors.plant.parameters", "one kind"),
    ('[factors."plant.parameters"]\ndistribution = "choice"\nvalues = [1.0, 2.0]',
     "factors.plant.parameters", "found str 'prestero2001'"),
    ('[factors."plant.speed"]\ndistribution = "choice"\nvalues = ["fast", "slow"]',
     "factors.plant.speed", "text key"),
    ('[factors."plant.parameters"]\ndistribution = "choice"\nvalues = ["npsauv2", "npsauv2"]',
     "factors.plant.parameters", "each parameter set once"),
    ('[factors."plant.coefficients.Z_ww"]\ndistribution = "uniform"\nlow = -10.0\nhigh = 10.0',
     "factors.plant.coefficients.Z_ww", "<= 0"),
])
def test_bad_vehicle_factors_are_refused_naming_the_factor(tmp_path, capsys, factor, key, text):
    head = CAMPAIGN.split("[factors.")[0]
    path = _files(tmp_path, head + factor + "\n")
    assert main(["campaign", "run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert key in err and text in err and not (tmp_path / "o").exists()


# -- CLI -------------------------------------------------------------------------------------
def test_help_texts_list_every_shipped_set(capsys):
    for argv in (["envelope", "--help"], ["params", "show", "--help"], ["compare", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        out = " ".join(capsys.readouterr().out.split())
        for name in available_parameter_sets():
            assert name in out, (argv, name)


def test_compare_flies_another_vehicle(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(BASE)
    out = tmp_path / "cmp"
    assert main(["compare", str(tmp_path / "base.toml"), "--controllers", "pid,lqi",
                 "--parameters", "npsauv2", "--speed", "1.634", "--out", str(out)]) == 0
    md = (out / "comparison.md").read_text()
    assert "with plant.parameters = npsauv2 with plant.speed = 1.634" in md
    sc = Scenario.load(tmp_path / "base.toml", plant={"parameters": "npsauv2", "speed": 1.634})
    assert sc.base_vehicle().name == "npsauv2" and sc.spec.plant.speed == 1.634
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "base.toml"), "--parameters", "nope",
                 "--out", str(tmp_path / "x")]) == 2
    assert "plant.parameters" in capsys.readouterr().err


def test_the_shipped_vehicles_campaign_plans_over_four_vehicles():
    plan = load_plan("vehicles")
    values = {plan.overrides(i)["plant.parameters"] for i in range(plan.n_cases)}
    assert values == {"remus100_fossen", "prestero2001", "prestero2001_sea", "npsauv2"}
    assert plan.n_cases * len(plan.spec.controllers) <= 1000
    spec = tomllib.loads(shipped_path("vehicles").read_text())
    assert spec["controllers"] == ["afsmc", "smc", "pid", "lqi", "bl_smc", "stsmc", "adrc"]
