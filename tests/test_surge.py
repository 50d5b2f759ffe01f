"""The surge plant (afsmc.models.surge, afsmc.sim.surge_plant): with u held it is the 3-DOF
nonlinear plant; its level trim's rpm balances the drag; the speed a fixed command holds in a
0.5 m/s dive and climb (issue 33, item 2); every shipped law flies a yo-yo on it; its scenario
keys are checked; compiled and Python right-hand sides agree."""
import math

import numpy as np
import pytest

from afsmc.design import NoTrimError, steady_speed, surge_trim
from afsmc.errors import InputError
from afsmc.models import Disturbance, NonlinearModel, SurgeModel
from afsmc.models.environment import WaveField
from afsmc.models.nonlinear import coefficient_vector, nonlinear_rhs
from afsmc.models.surge import S_HOLD, surge_rhs, surge_row
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario
from afsmc.sim import Mission, simulate
from afsmc.sim.plant import plant_batch, PlantKind, rk4_step
from afsmc.sim.surge_plant import SurgeBatch, _advance, initial_state, surge_batch
from afsmc.sim.surge_plant import command as surge_command
from afsmc.models.nonlinear import C_U
from afsmc.models import no_uncertainty

SETS = ("remus100_fossen", "prestero2001")


def _states(n=40, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 6)) * [0.3, 0.2, 0.5, 10.0, 50.0, 0.0]
    x[:, 5] = rng.uniform(0.8, 2.2, n)
    return x, rng.uniform(-0.25, 0.25, n)


@pytest.mark.parametrize("name", SETS)
def test_u_held_is_the_3dof_plant(name):
    """Right-hand side at 40 states, and 2000 RK4 steps of both plants with the fin held."""
    p = load_vehicle_params(name)
    xs, fins = _states()
    for x, ds in zip(xs, fins):
        row = surge_row(p, x[5], 0.0, 0.0, hold=True, loads=(1.5, -0.3), current=0.05)
        a, b = np.zeros(6), np.zeros(5)
        surge_rhs(x, ds, row, 1.5, -0.3, 0.05, a)
        nonlinear_rhs(x[:5].copy(), ds, coefficient_vector(p, x[5]), 0, 1.5, -0.3, 0.05, b)
        assert np.max(np.abs(a[:5] - b)) <= 1e-12 and a[5] == 0.0
    x0 = np.array([0.05, 0.01, 0.1, 10.0, 0.0, 1.3])
    sb = SurgeBatch(surge_row(p, 1.3, 0.0, 0.0, hold=True)[None, :])
    pb = plant_batch(PlantKind.NONLINEAR, [p], 1.3, [no_uncertainty()], [Disturbance()])
    s, n = x0.copy(), x0[:5].copy()
    k = [np.zeros(6) for _ in range(5)]
    for step in range(2000):
        _advance(step * 0.01, s, -0.05, 0.01, sb, 0, *k, None)
        rk4_step(step * 0.01, n, -0.05, 0.01, pb, 0, *[np.zeros(5) for _ in range(5)])
    assert np.max(np.abs(s[:5] - n)) <= 1e-12 and s[5] == 1.3


def test_compiled_and_python_rhs_agree():
    p = load_vehicle_params("remus100_fossen")
    xs, fins = _states(seed=5)
    for x, ds in zip(xs, fins):
        row = surge_row(p, 1.5, 900.0, 0.0)
        a, b = np.zeros(6), np.zeros(6)
        surge_rhs(x, ds, row, 0.7, 0.1, 0.0, a)
        surge_rhs.py_func(x, ds, row, 0.7, 0.1, 0.0, b)
        assert np.max(np.abs(a - b)) <= 1e-12 * (1 + np.max(np.abs(b)))


def test_level_trim_rpm_balances_the_drag():
    """Fossen's REMUS 100 at 1.5 m/s: 896.2433 rpm (field-anchors.md, and the 6-DOF set's
    trim); Prestero's REMUS (no propeller model) holds the thrust that balances its drag."""
    f = surge_trim(load_vehicle_params("remus100_fossen"), 1.5)
    assert f.rpm == pytest.approx(896.2432764, abs=2e-3) and f.residual < 1e-10
    assert f.fin == 0.0 and f.thrust == pytest.approx(15.30178, abs=1e-4)
    p = load_vehicle_params("prestero2001")
    t = surge_trim(p, 1.5)
    assert math.isnan(t.rpm) and t.residual < 1e-10
    assert t.thrust == pytest.approx(1.62 * 2.25 - 7.0 * math.sin(t.theta), rel=1e-12)
    assert math.degrees(t.fin) == pytest.approx(-9.129, abs=1e-3)
    back = steady_speed(p, thrust=t.thrust)
    assert back.U == pytest.approx(1.5, abs=1e-12) and back.residual < 1e-10


def _yoyo(p, cmd):
    lv = surge_trim(p, 1.5)
    out = {}
    for rate in (-0.5, 0.5):
        try:
            s = steady_speed(p, climb_rate=rate, **{cmd: getattr(lv, cmd)})
        except NoTrimError:
            out[rate] = None
            continue
        same = surge_trim(p, 1.5, climb_rate=rate)
        assert s.residual < 1e-10
        out[rate] = (100 * (s.U / 1.5 - 1), math.degrees(s.fin), math.degrees(same.fin))
    return out


def test_dive_and_climb_speed_at_the_level_trims_command():
    """Issue 33: "at fixed rpm, a 0.5 m/s yo-yo changes the surge speed by -8.6 % diving and
    +4.4 % climbing on a 7 N buoyant vehicle, worth up to 5.7 deg of fin". Measured:

    - prestero2001 (its own surge data: X_u|u| -1.62 kg/m, a constant thrust as the thesis
      models the propeller): diving at 0.5 m/s has no steady flight (the speed falls until the
      fins cannot hold the buoyancy), climbing speeds it up by 25.1 %; the issue's numbers are
      not this set's.
    - remus100_fossen made 7 N buoyant (B = W + 7 N) at its level-trim rpm: -8.74 % and
      +4.37 %, the fin 6.04 deg beyond the constant-speed trim's diving: the issue's figures
      to about 0.1 % and 0.3 deg, on Fossen's hull and propeller.
    - remus100_fossen as shipped (neutral): -1.54 % both ways; the dive needs 15.52 deg of fin
      at fixed rpm against 14.78 deg at constant speed (over the 15 deg limit only when coupled).
    """
    pr = _yoyo(load_vehicle_params("prestero2001"), "thrust")
    assert pr[-0.5] is None
    assert pr[0.5][0] == pytest.approx(25.08, abs=0.01)
    f = load_vehicle_params("remus100_fossen")
    b7 = _yoyo(f.replace(buoyancy=f.weight + 7.0), "rpm")
    assert b7[-0.5][0] == pytest.approx(-8.74, abs=0.01)
    assert b7[0.5][0] == pytest.approx(4.37, abs=0.01)
    assert b7[-0.5][1] - b7[-0.5][2] == pytest.approx(6.04, abs=0.01)
    assert b7[0.5][1] - b7[0.5][2] == pytest.approx(1.34, abs=0.01)
    neutral = _yoyo(f, "rpm")
    assert neutral[-0.5][0] == pytest.approx(-1.54, abs=0.01)
    assert neutral[0.5][0] == pytest.approx(neutral[-0.5][0], abs=1e-9)
    assert neutral[-0.5][1] == pytest.approx(15.52, abs=0.01)
    assert neutral[-0.5][2] == pytest.approx(14.78, abs=0.01)


def _doc(**plant):
    return {"schema_version": 1, "name": "s", "duration": 40.0, "dt": 0.005, "log_every": 10,
            "max_pitch_deg": 60.0,
            "plant": {"model": "surge", "parameters": "remus100_fossen", "speed": 1.5,
                      "initial": {"z": 8.0}, **plant},
            "controller": {"type": "pid", "preset": "fossen_remus100", "period": 0.02},
            "fins": {"max_deg": 15.0},
            "mission": {"type": "yoyo", "top": 8.0, "bottom": 12.0, "vertical_speed": 0.3,
                        "cycles": 1, "t_start": 2.0}}


@pytest.mark.parametrize("law", ["afsmc", "smc", "pid", "lqi", "bl_smc", "stsmc", "adrc"])
def test_every_shipped_law_flies_a_yoyo_on_the_surge_plant(law):
    sc = Scenario.from_dict(_doc(), ".", "s.toml")
    r = sc.run(controller=sc.controller_named(law)[0], warn=False)
    assert r.status[0].value == "ok", r.message(0)
    log = r.series(0)
    assert np.all(np.isfinite(log["z"])) and np.ptp(log["z"]) > 0.5     # it follows the yo-yo
    assert np.max(np.abs(log["z"] - log["z_ref"])) < 6.0     # slow laws (Fossen's PID) lag


def test_the_surge_state_moves_and_the_design_speed_is_the_operating_point():
    """At 1100 rpm the level-flight speed is the steady one of that rpm, and the run starts
    there and changes it in the yo-yo."""
    sc = Scenario.from_dict(_doc(rpm=1100.0), ".", "s.toml")
    U = sc.design_speed()
    p = load_vehicle_params("remus100_fossen")
    assert U == pytest.approx(steady_speed(p, rpm=1100.0).U, abs=1e-12) and 1.8 < U < 1.9
    assert sc.design_model().U == U
    model = sc.plant()
    px = initial_state(model, np.zeros((1, 5)), surge_batch(model, [model.params],
                                                           [Disturbance()]))
    assert px[0, 5] == U
    r = simulate(model, sc.controller(), [0, 0, 0, 10.0], mission=Mission.steps(
        [0.0, 1.0], [10.0, 14.0]), t_end=20.0, dt=0.005, log=False)
    assert r.status[0].value == "ok"


@pytest.mark.parametrize("change, key", [
    (dict(parameters="chen2019"), "plant.model"),
    (dict(parameters="prestero2001", rpm=1000.0), "plant.rpm"),
])
def test_sets_the_surge_plant_cannot_fly_are_refused(change, key):
    sc = Scenario.from_dict(_doc(**change), ".", "s.toml")
    with pytest.raises(InputError) as err:
        sc.plant()
    assert err.value.key == key
    if key == "plant.model":
        assert "surge.X_uu" in str(err.value)


@pytest.mark.parametrize("doc_change, key, words", [
    (dict(plant={"model": "nonlinear", "rpm": 900.0}), "plant", "rpm is a key"),
    (dict(plant={"model": "surge", "heading": {"type": "steps", "times": [0.0],
                                               "headings_deg": [0.0]}}), "plant",
     "heading is a key of the 6-DOF plant"),
    (dict(disturbance={"waves": {"Hs": 1.0}}), "disturbance", "waves"),
    (dict(plant={"model": "surge", "rpm": math.inf}), "plant.rpm", "rpm"),
])
def test_scenario_keys_are_checked(doc_change, key, words):
    doc = _doc()
    for k, v in doc_change.items():
        doc[k] = {**doc.get(k, {}), **v}
    with pytest.raises(InputError) as err:
        Scenario.from_dict(doc, ".", "s.toml")
    assert err.value.key == key and words in str(err.value), str(err.value)


def test_what_the_surge_plant_does_not_model_is_refused():
    p = load_vehicle_params("remus100_fossen")
    with pytest.raises(InputError, match="surge.X_uu"):
        SurgeModel(load_vehicle_params("chen2019"))
    with pytest.raises(InputError, match="thrust"):
        SurgeModel(p, thrust=10.0)
    with pytest.raises(InputError, match="rpm"):
        SurgeModel(load_vehicle_params("prestero2001"), rpm=900.0)
    sc = Scenario.from_dict(_doc(), ".", "s.toml")
    with pytest.raises(InputError, match="waves"):
        simulate(SurgeModel(p), sc.controller(), [0, 0, 0, 10.0], disturbance=Disturbance(
            waves=WaveField(Hs=1.0)), seeds=[1], t_end=1.0, dt=0.005)


def test_envelope_surge_lines():
    from afsmc.analysis.envelope import surge_summary
    lines = surge_summary(load_vehicle_params("remus100_fossen"), 1.5, math.radians(15.0))
    assert "896.24 rpm" in lines[0] and "-1.54 %" in lines[1] and "beyond the limits" in lines[1]


def test_a_case_gets_the_same_command_and_speed_alone_as_in_a_batch():
    """The command is the nominal set's (its level trim at plant.speed), whatever the
    coefficients a case flies; each row's speed is a function of its own set: so a case of a
    campaign flies the same numbers alone as in any group (review of issue 33)."""
    base = _doc()
    cases = []
    for pct in (20.0, -20.0):
        doc = {**base, "uncertainty": {"coefficient_pct": {"X_uu": pct}}}
        cases.append(Scenario.from_dict(doc, ".", f"s{pct}.toml"))
    nominal = Scenario.from_dict(base, ".", "s.toml").plant()
    rpm = surge_command(nominal)[0]
    for sc in cases:
        assert surge_command(sc.plant())[0] == rpm
    params = [sc.vehicle() for sc in cases]
    group = surge_batch(cases[0].plant(), params, [Disturbance()] * 2)
    alone = surge_batch(cases[1].plant(), params[1:], [Disturbance()])
    assert np.array_equal(group.rows[1], alone.rows[0])
    assert group.rows[0, C_U] != group.rows[1, C_U]      # the drag changed: another speed
