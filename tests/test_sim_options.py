"""SimOptions: one frozen, validated settings object shared by simulate and Scenario."""
import dataclasses
import math

import numpy as np
import pytest

from afsmc.errors import InputError
from afsmc.scenario import Scenario
from afsmc.sim import SimOptions, simulate


@pytest.mark.parametrize("field,value", [
    ("t_end", 0.0), ("t_end", math.inf), ("t_end", 1.0005), ("dt", -1e-3), ("dt", True),
    ("log", "yes"), ("log_every", 0), ("log_every", 1.5), ("log_dtype", "float16"),
    ("log_columns", "z"), ("log_columns", [1, 2]), ("window", (5.0, 1.0)),
    ("window", (0.0, 99.0)), ("window", "all"), ("bound", math.nan), ("max_pitch_deg", 0.0),
    ("tracking_error", -1.0), ("tracking_time", math.inf), ("workers", 0), ("workers", 1.0),
])
def test_each_setting_is_refused_naming_its_key(field, value):
    with pytest.raises(InputError) as exc:
        SimOptions(**{"t_end": 10.0, field: value})
    assert exc.value.key == field


def test_defaults_are_the_documented_ones_and_frozen():
    o = SimOptions()
    assert (o.t_end, o.dt, o.log, o.log_every, o.log_dtype, o.window, o.bound) == \
        (50.0, 1e-3, True, 1, "float64", (0.0, None), 1e4)
    assert math.isinf(o.max_pitch_deg) and math.isinf(o.tracking_error)
    assert o.n_steps == 50_000 and o.window_bounds == (0.0, 50.0)
    assert SimOptions(log=1).log is True and SimOptions(log=0).log is False
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.t_end = 1.0


def test_replace_validates_and_refuses_unknown_names():
    o = SimOptions(t_end=10.0)
    assert o.replace(log_columns=["z"]).log_columns == ("z",)
    with pytest.raises(InputError) as exc:
        o.replace(t_ned=5.0)
    assert exc.value.key == "t_ned" and "SimOptions" in exc.value.expected
    with pytest.raises(InputError):
        o.replace(t_end=-1.0)


def test_simulate_takes_options_or_the_same_keywords_with_the_same_numbers():
    sc = Scenario.load("paper_case1_smc_uncertain")
    ctrl, x0 = sc.controller(), sc.initial_state()
    a = simulate(sc.plant(), ctrl, x0, options=SimOptions(t_end=5.0, log=False))
    b = simulate(sc.plant(), ctrl, x0, t_end=5.0, log=False)
    c = simulate(sc.plant(), ctrl, x0, options=SimOptions(t_end=20.0, log=True), t_end=5.0,
                 log=False)                                     # keywords on top of options
    for r in (b, c):
        assert r.log is None
        assert all(np.array_equal(a.metrics[k], r.metrics[k], equal_nan=True)
                   for k in a.metrics)
    with pytest.raises(InputError) as exc:
        simulate(sc.plant(), ctrl, x0, t_ned=5.0)
    assert exc.value.key == "t_ned"
    with pytest.raises(InputError) as exc:
        simulate(sc.plant(), ctrl, x0, options={"t_end": 5.0})
    assert exc.value.key == "options"


def test_a_scenario_gives_its_file_settings_as_options():
    sc = Scenario.load("sea_state_hold")
    o = sc.sim_options()
    s = sc.spec
    assert (o.t_end, o.dt, o.log_every, o.max_pitch_deg, o.tracking_error, o.tracking_time) \
        == (s.duration, s.dt, s.log_every, s.max_pitch_deg, s.tracking.error, s.tracking.time)
    assert sc.run_options()["options"] == o
    assert sc.sim_options(log=False).log is False
