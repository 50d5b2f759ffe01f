"""The 6-DOF plant in the kernel: every depth law flies it unchanged, Fossen's autopilot
through afsmc's PID reproduces his closed-loop traces (an independent simulator's,
tests/data/parity/), the vertical plane reduces to the 3-DOF plant, and what the plant does not
model is refused."""
import math
from pathlib import Path

import numpy as np
import pytest

from afsmc.control import PID
from afsmc.design import pid_design
from afsmc.design.pid import PID_PRESETS
from afsmc.errors import InputError
from afsmc.control import HeadingParams
from afsmc.models import (Disturbance, NonlinearModel, SixDofModel, linear_model,
                          paper_uncertainty)
from afsmc.models.environment import WaveField
from afsmc.params import load_sixdof_params, load_vehicle_params
from afsmc.scenario import Scenario
from afsmc.sim import Mission, simulate
import afsmc.models.sixdof as S6
from afsmc.sim.sixdof_plant import N_PX, P_S, HeadingPlan, heading_reference, initial_state

DATA = Path(__file__).parent / "data" / "parity"
COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


def _trace(name):
    ref = np.loadtxt(DATA / f"{name}.csv.gz", delimiter=",", skiprows=1)
    return {c: ref[:, k] for k, c in enumerate(COLUMNS)}


def _nrmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / (b.max() - b.min()))


def _fossen_pid():
    """The fossen_remus100 preset designed on the vertical-plane set of the same vehicle."""
    g = PID_PRESETS["fossen_remus100"]
    d = pid_design(linear_model(load_vehicle_params("remus100_fossen"), 1.5), Kp_z=g["Kp_z"],
                   T_z=g["T_z"], theta_max=math.radians(g["theta_max_deg"]), method="given",
                   gains=(g["Kp_theta"], g["Kd_theta"], g["Ki_theta"]), K_w=g["K_w"],
                   w_ref=g["w_ref"])
    return PID(d, 0.02)


def _fly(mission, heading=None, t_end=150.0, model=None):
    model = model or SixDofModel(load_sixdof_params("remus100_fossen"), U=1.5)
    r = simulate(model, _fossen_pid(), [0, 0, 0, 10.0, 0], 0.0, mission=mission, t_end=t_end,
                 dt=0.005, log_every=10, surface=False, heading=heading)
    assert r.status[0].value == "ok"
    return r.series(0)


def test_fossens_autopilot_through_the_kernel_reproduces_his_depth_step():
    """PVS's depth autopilot (z_ref 10 -> 15 m at 10 s, every 0.02 s) is afsmc's PID with the
    preset fossen_remus100, flown by the compiled kernel on the 6-DOF plant: the issue asks
    NRMSE <= 1 % on depth and pitch; measured about 1e-11 (the traces' own floor)."""
    ref = _trace("closedloop_depth_autopilot")
    log = _fly(Mission.steps([0.0, 10.0], [10.0, 15.0]))
    n = len(ref["t"])
    assert np.allclose(log["t"][:n], ref["t"], atol=1e-9)
    for ch in ("z", "theta", "w", "q"):
        assert _nrmse(log[ch][:n], ref[ch]) < 1e-6, ch


def test_heading_plan_in_the_plant_reproduces_his_turn():
    """The heading autopilot inside the plant (ψ_ref 0 -> 90 deg at 10 s) while the PID holds
    10 m: depth and pitch move by millimetres and hundredths of a degree (the small couplings,
    NRMSE <= 10 % asked); the distance flown s is the trace's path length."""
    ref = _trace("closedloop_heading_turn")
    log = _fly(Mission.constant(10.0), HeadingPlan.steps([0.0, 10.0], [0.0, 90.0]))
    n = len(ref["t"])
    for ch in ("z", "theta", "w", "q"):
        assert _nrmse(log[ch][:n], ref[ch]) < 1e-6, ch
    path = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(ref["x"]), np.diff(ref["y"])))])
    assert _nrmse(log["x"][:n], path) < 1e-6          # s, against the polyline's length


def test_the_vertical_plane_reduces_to_the_3dof_plant():
    """With the same coefficients (remus100_fossen's vertical-plane set is Fossen's model
    restricted to the plane) a 5 m step on the 6-DOF plant and on the 3-DOF nonlinear plant:
    the issue asks a depth RMS difference below 1 cm (it is about 0.1 mm: the 6-DOF run rolls
    0.35 deg and its surge speed moves)."""
    mission = Mission.steps([0.0, 5.0], [10.0, 15.0])
    six = _fly(mission, t_end=200.0)
    three = _fly(mission, t_end=200.0,
                 model=NonlinearModel(load_vehicle_params("remus100_fossen"), 1.5))
    rms = float(np.sqrt(np.mean((six["z"] - three["z"]) ** 2)))
    assert 0.0 < rms < 0.01
    assert abs(six["z"][-1] - 15.0) < 0.05


@pytest.mark.parametrize("law", ["afsmc", "smc", "pid", "lqi", "bl_smc", "stsmc", "adrc"])
def test_every_shipped_law_flies_the_6dof_plant_unchanged(law):
    sc = Scenario.load("sixdof_lawnmower")
    ctrl = sc.controller_named(law)[0]
    r = sc.run(controller=ctrl)
    assert r.status[0].value == "ok", r.message(0)
    log = r.series(0)
    assert np.all(np.isfinite(log["z"])) and abs(log["z"][-1] - 5.0) < 0.5


def test_heading_plans():
    plan = HeadingPlan.lawnmower(60.0, 4, first_deg=10.0)
    assert plan.times == (0.0, 60.0, 120.0, 180.0)
    assert np.allclose(np.degrees(plan.headings), [10.0, 190.0, 10.0, 190.0])
    sched = plan.schedule()
    assert heading_reference(sched, 0.0) == plan.headings[0]
    assert heading_reference(sched, 59.999) == plan.headings[0]
    assert heading_reference(sched, 60.0) == plan.headings[1]
    assert heading_reference(sched, 1e6) == plan.headings[3]
    for bad in (dict(times=(1.0,), headings=(0.0,)), dict(times=(0.0, 0.0), headings=(0, 1)),
                dict(times=(0.0,), headings=(math.nan,)), dict(times=(0.0,), headings=(0, 1)),
                dict(period=0.0)):
        with pytest.raises(InputError):
            HeadingPlan(**bad)


def test_initial_state_is_the_level_trim_with_the_depth_plane_given():
    model = SixDofModel(load_sixdof_params("remus100_fossen"), U=1.5)
    px = initial_state(model, 1.5, np.array([[0.1, 0.01, 0.05, 7.0, 3.0]]),
                       HeadingPlan.steps([0.0], [30.0]))
    assert px.shape == (1, N_PX)
    ref = _trace("openloop_stern_step")
    assert px[0, S6.PHI] == pytest.approx(ref["phi"][0], abs=1e-12)     # the trim roll
    assert px[0, S6.U] == 1.5 and px[0, S6.V] == 0.0
    assert px[0, S6.N_RPM] == pytest.approx(896.2432764490, abs=1e-8)
    assert (px[0, S6.W], px[0, S6.Q], px[0, S6.THETA], px[0, S6.Z_D]) == (0.1, 0.01, 0.05, 7.0)
    assert px[0, S6.PSI] == pytest.approx(math.radians(30.0)) and px[0, P_S] == 3.0


def test_what_the_6dof_plant_does_not_model_is_refused():
    model = SixDofModel(load_sixdof_params("remus100_fossen"), U=1.5)
    ctrl = _fossen_pid()
    with pytest.raises(InputError, match="params"):
        simulate(model, ctrl, [0, 0, 0, 10.0], params=[load_vehicle_params("prestero2001")],
                 t_end=1.0, dt=0.005)
    with pytest.raises(InputError, match="waves"):
        simulate(model, ctrl, [0, 0, 0, 10.0], disturbance=Disturbance(
            waves=WaveField(Hs=1.0)), seeds=[1], t_end=1.0, dt=0.005)
    with pytest.raises(InputError, match="heading"):
        simulate(NonlinearModel(load_vehicle_params("remus100_fossen"), 1.5), ctrl,
                 [0, 0, 0, 10.0], heading=HeadingPlan(), t_end=1.0, dt=0.005)
    with pytest.raises(InputError, match="U"):
        SixDofModel(load_sixdof_params("remus100_fossen"), U=-1.0)
    with pytest.raises(InputError, match="uncertainty"):
        simulate(model, ctrl, [0, 0, 0, 10.0], 0.0, paper_uncertainty(), t_end=1.0, dt=0.005)
    with pytest.raises(InputError, match="heading.period"):     # 0.03 s is not k x 0.02 s
        simulate(model, ctrl, [0, 0, 0, 10.0], heading=HeadingPlan(period=0.03), t_end=1.0,
                 dt=0.02)
    with pytest.raises(InputError, match="params.K_nomoto"):
        HeadingPlan(gains=HeadingParams(K_nomoto=0.0))
    with pytest.raises(InputError, match="params"):
        simulate(model, ctrl, [0, 0, 0, 10.0], params=load_vehicle_params("prestero2001"),
                 t_end=1.0, dt=0.005)


def _doc(**plant):
    return {"schema_version": 1, "name": "s", "duration": 2.0, "dt": 0.005,
            "plant": {"model": "6dof", "parameters": "remus100_fossen", "speed": 1.5,
                      "initial": {"z": 5.0}, **plant},
            "controller": {"type": "pid", "preset": "fossen_remus100", "period": 0.02},
            "mission": {"type": "constant", "depth": 5.0}}


@pytest.mark.parametrize("change, key, words", [
    (dict(model="nonlinear", heading={"type": "steps", "times": [0.0], "headings_deg": [0.0]}),
     "plant", "heading is a key of the 6-DOF plant"),
    (dict(model="nonlinear", rpm=900.0), "plant", "rpm is a key of the plants with a propeller"),
    (dict(heading={"type": "steps", "times": [1.0], "headings_deg": [0.0]}), "plant.heading",
     "times increasing from 0 s"),
    (dict(heading={"type": "lawnmower", "legs": 2}), "plant.heading", "needs leg_time"),
    (dict(heading={"type": "steps", "times": [0.0], "headings_deg": [0.0], "legs": 2}),
     "plant.heading", "legs is not a key of type"),
    (dict(heading={"type": "steps", "times": [0.0], "headings_deg": [0.0], "period": 0.0125}),
     "plant.heading.period", "whole multiple of dt"),
])
def test_scenario_plant_keys_are_checked(tmp_path, change, key, words):
    with pytest.raises(InputError) as err:
        Scenario.from_dict(_doc(**change), tmp_path, "s.toml")
    assert err.value.key == key and words in str(err.value), str(err.value)


def test_scenario_refuses_what_the_6dof_plant_cannot_fly(tmp_path):
    doc = _doc()
    doc["uncertainty"] = {"coefficient_pct": {"M_uw": 10.0}}
    with pytest.raises(InputError, match="coefficient_pct"):
        Scenario.from_dict(doc, tmp_path, "s.toml")
    doc = _doc()
    doc["disturbance"] = {"waves": {"Hs": 1.0}}
    with pytest.raises(InputError, match="disturbance"):
        Scenario.from_dict(doc, tmp_path, "s.toml")
    with pytest.raises(InputError, match="6-DOF parameter set") as err:
        Scenario.from_dict(_doc(parameters="prestero2001"), tmp_path, "s.toml").plant()
    assert err.value.key == "plant.parameters"
