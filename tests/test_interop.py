"""afsmc.interop: the plant and the controllers as python-control systems, and the paper's
closed loop in python-control against afsmc's own simulator."""
from __future__ import annotations

import ast
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

ct = pytest.importorskip("control")

from afsmc.control import LQR  # noqa: E402
from afsmc.design import linearize, lqr_design, trim  # noqa: E402
from afsmc.design.lqr import bryson_weights  # noqa: E402
from afsmc.errors import InputError, parse_toml  # noqa: E402
from afsmc.interop import (CONTROLLER_INPUTS, CONTROLLER_OUTPUT, FIN_INPUT,  # noqa: E402
                           OptionalDependencyError, to_iosystem, to_statespace)
from afsmc.models import (Disturbance, NonlinearModel, OperatingPoint,  # noqa: E402
                          linear_model)
from afsmc.models.linear import STATE_NAMES  # noqa: E402
from afsmc.params import load_vehicle_params  # noqa: E402
from afsmc.scenario import Scenario  # noqa: E402
from afsmc.scenario.controller_specs import CONTROLLER_TYPES  # noqa: E402
from afsmc.scenario.shipped import scenario_path  # noqa: E402
from afsmc.sim import Sensors, simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python-control.md"
#: Agreement asked of python-control's loop and afsmc's (depth m, pitch rad, fin rad).
TOLERANCE = 1e-6


def _scenario(paper_uncertainty: bool = False, **changes) -> Scenario:
    """The paper's Case 2 (AFSMC, eq. (31)) as shipped, without the uncertainty of eq. (5)
    unless asked: the StateSpace is the nominal model, so the comparison is like for like."""
    path = scenario_path("paper_case2_afsmc_uncertain")
    raw = parse_toml(path.read_text(), str(path))
    raw["uncertainty"] = {"paper": paper_uncertainty}
    raw.pop("window", None)
    raw.update(changes)
    return Scenario.from_dict(raw, path.parent, f"{path} (test variant)")


def _loop(model, ctrl, *, deviations: bool = False, operating_point=None):
    """The plant, sampled with a zero-order hold at the controller period, under ``ctrl``:
    inputs z_ref, theta_ref; outputs z, theta and the fin command."""
    plant = ct.sample_system(to_statespace(model, operating_point=operating_point), ctrl.dt,
                             "zoh", name="auv")
    law = to_iosystem(ctrl, name="ctrl", deviations=deviations)
    connections = [["auv.delta", "ctrl.u_cmd"]] + [[f"ctrl.{s}", f"auv.{s}"]
                                                   for s in STATE_NAMES]
    return ct.interconnect([plant, law], connections=connections,
                           inplist=["ctrl.z_ref", "ctrl.theta_ref"],
                           outlist=["auv.z", "auv.theta", "ctrl.u_cmd"], name="loop")


def _like_for_like(sc: Scenario) -> None:
    """The run is the linear model, ideal fins, perfect sensors, no loads or uncertainty."""
    assert sc.spec.plant.model == "linear" and not sc.spec.uncertainty.paper
    assert not sc.spec.uncertainty.coefficient_pct
    assert sc.fins().ideal and sc.sensors() == Sensors() and sc.disturbance() == Disturbance()


def _python_control_run(sc: Scenario, ctrl, ser: dict) -> dict:
    """python-control's closed loop on the references afsmc's run logged, at the controller
    samples; returns z, theta, u_cmd there."""
    every = round(ctrl.dt / sc.spec.dt)
    samples = slice(None, None, every)
    x0 = np.concatenate([sc.initial_state(), ctrl.init()])
    resp = ct.input_output_response(_loop(sc.plant(), ctrl), ser["t"][samples],
                                    [ser["z_ref"][samples], ser["theta_ref"][samples]], x0)
    return dict(zip(("z", "theta", "u_cmd"), resp.outputs))


def _worst(at_samples: dict, series: dict, every: int) -> dict:
    """Largest |difference| of each signal of ``at_samples`` (python-control's, one value a
    controller sample) from afsmc's logged ``series`` (one value a step of dt)."""
    return {k: float(np.max(np.abs(series[k][::every] - v))) for k, v in at_samples.items()}


# -- to_statespace ---------------------------------------------------------------------------
def test_statespace_is_eq4_with_named_signals():
    model = _scenario().plant()
    sys_ = to_statespace(model)
    assert isinstance(sys_, ct.StateSpace) and sys_.isctime() and sys_.dt == 0
    np.testing.assert_array_equal(sys_.A, model.A)
    np.testing.assert_array_equal(sys_.B, model.B.reshape(4, 1))
    np.testing.assert_array_equal(sys_.C, np.eye(4))
    np.testing.assert_array_equal(sys_.D, np.zeros((4, 1)))
    assert sys_.state_labels == ["w", "q", "theta", "z"] == sys_.output_labels
    assert sys_.input_labels == [FIN_INPUT] == ["delta"] and sys_.name == "auv"
    # eq. (4) has no restoring moment (W = B, z_G = 0 in eq. (3)): theta and z integrate,
    # two poles at 0 beside the heave-pitch pair
    poles = np.sort_complex(sys_.poles())
    assert np.sum(np.abs(poles) < 1e-12) == 2
    np.testing.assert_allclose(poles, np.sort_complex(np.linalg.eigvals(model.A)), atol=1e-12)
    assert to_statespace(model, name="remus").name == "remus"


def test_statespace_of_a_nonlinear_model_is_its_linearisation_about_a_trim():
    params = load_vehicle_params("prestero2001")
    nl = NonlinearModel(params, 1.5)
    level = trim(params, 1.5)
    assert abs(level.fin) > 0.1                       # 7 N buoyant: a real trim, not eq. (4)
    expected = linearize(params, level)
    sys_ = to_statespace(nl)                          # default: the level-flight trim
    np.testing.assert_array_equal(sys_.A, expected.A)
    np.testing.assert_array_equal(sys_.B, expected.B.reshape(4, 1))
    climbing = trim(params, 1.5, climb_rate=0.2)
    sys_c = to_statespace(nl, operating_point=climbing)
    np.testing.assert_array_equal(sys_c.A, linearize(params, climbing).A)
    assert not np.allclose(sys_c.A, sys_.A)
    assert sys_c.state_labels == list(STATE_NAMES) and sys_c.input_labels == ["delta"]


# -- the closed loop against afsmc's simulator -----------------------------------------------
def test_afsmc_loop_in_python_control_reproduces_the_simulator():
    """The paper's Case 2 (AFSMC at 1 kHz, RK4 at 1 ms) without the uncertainty: the plant
    sampled with a zero-order hold and the controller's io system give afsmc's trajectory."""
    sc = _scenario(duration=8.0)
    _like_for_like(sc)
    ctrl = sc.controller()
    assert ctrl.name == "afsmc" and ctrl.dt == sc.spec.dt
    res = sc.run(controller=ctrl, warn=False)
    assert res.ok[0], res.message(0)
    ser = res.series(0)
    theirs = _python_control_run(sc, ctrl, ser)
    worst = _worst(theirs, ser, 1)
    assert all(v < TOLERANCE for v in worst.values()), worst
    # a trajectory worth comparing: the 2 m offset is flown out, with fin and undershoot
    assert ser["z"][0] == 2.0 and ser["z"].min() < -0.3 and np.abs(ser["u_cmd"]).max() > 0.5
    # and a comparison that can fail: with the paper's Delta A(t), n(t) in the plant
    # (eq. (5)), afsmc's run leaves the nominal StateSpace's by far more than the tolerance
    uncertain = _scenario(paper_uncertainty=True, duration=8.0).run(controller=ctrl, warn=False)
    off = _worst(theirs, uncertain.series(0), 1)
    assert off["z"] > 1e3 * TOLERANCE, off


@pytest.mark.parametrize("name", ["lqi", "pid"])
def test_baseline_loops_reproduce_the_simulator_with_a_held_command(name):
    """LQI and PID at 100 Hz over RK4 at 1 kHz (the command held over ten steps: the
    zero-order hold), on a climbing ramp, so that theta_ref is not zero."""
    sc = _scenario(duration=20.0, mission={"type": "ramp", "z0": 2.0, "z1": 0.0, "t0": 1.0,
                                           "t1": 11.0},
                   controllers={name: {"type": name, "period": 0.01}})
    _like_for_like(sc)
    ctrl, _ = sc.controller_named(name)
    every = round(ctrl.dt / sc.spec.dt)
    assert ctrl.name == name and every == 10
    res = sc.run(controller=ctrl, warn=False)
    assert res.ok[0], res.message(0)
    ser = res.series(0)
    assert ser["theta_ref"].max() > 0.1              # the 0.2 m/s climb: -asin(v / U)
    theirs = _python_control_run(sc, ctrl, ser)
    worst = _worst(theirs, ser, every)
    assert all(v < TOLERANCE for v in worst.values()), worst
    assert np.abs(ser["z"][-1]) < 0.2 and np.abs(ser["u_cmd"]).max() > 0.05


# -- to_iosystem ------------------------------------------------------------------------------
def test_iosystem_of_every_controller_is_its_step_bit_for_bit():
    """Signals, timebase and states of each of the eight controllers' io systems, and their
    update and output functions against Controller.step over a run of samples."""
    sc = _scenario()
    rng = np.random.default_rng(7)
    for name in CONTROLLER_TYPES:
        ctrl, _ = sc.controller_named(name)
        io = to_iosystem(ctrl)
        assert isinstance(io, ct.NonlinearIOSystem) and io.isdtime(strict=True), name
        assert io.dt == ctrl.dt and io.name == name
        assert io.input_labels == list(CONTROLLER_INPUTS) == [
            "w", "q", "theta", "z", "z_ref", "theta_ref"]
        assert io.output_labels == [CONTROLLER_OUTPUT] == ["u_cmd"]
        assert io.state_labels == list(ctrl.state_names) and io.nstates == ctrl.state_size
        state = ctrl.init()
        for k in range(25):
            x = np.array([0.02, 0.04, 0.1, 2.0]) + 0.05 * rng.standard_normal(4)
            refs = (float(rng.uniform(-1, 1)), float(rng.uniform(-0.1, 0.1)))
            u = np.concatenate([x, refs])
            out = io.output(k * ctrl.dt, state, u)
            new = io.dynamics(k * ctrl.dt, state, u)
            want, want_state, _ = ctrl.step(x, refs[0], state, refs[1])
            assert out.shape == (1,) and out[0] == want, (name, k)
            np.testing.assert_array_equal(new, want_state, err_msg=f"{name} sample {k}")
            state = want_state
        if name != "lqr":                             # (LQR: no integral, zeta stays 0)
            assert np.any(state != ctrl.init()), name     # the law's state moved


def test_iosystem_in_deviations_closes_the_loop_about_a_trim():
    """An LQR designed on the nonlinear REMUS linearised about its level-flight trim
    (fin0 = -9 deg): in deviations, the trim is the closed loop's equilibrium and a small
    depth offset flies as afsmc's nonlinear simulation flies it, to second order in the
    offset; in absolute coordinates the controller would see the trim as an error."""
    params = load_vehicle_params("prestero2001")
    nl = NonlinearModel(params, 1.5)
    level = trim(params, 1.5)
    ctrl = LQR(lqr_design(linearize(params, level), *bryson_weights(False)), dt=0.01)
    assert ctrl.operating_point == level.operating_point and level.fin < -0.1
    dev, absolute = to_iosystem(ctrl, deviations=True), to_iosystem(ctrl)
    at_trim = np.zeros(6)
    assert dev.output(0.0, ctrl.init(), at_trim)[0] == 0.0
    assert absolute.output(0.0, ctrl.init(), at_trim)[0] == pytest.approx(
        level.fin - ctrl.params.K @ [-level.w, 0.0, -level.theta, 0.0], abs=1e-15)

    def errors(offset, deviations=True):
        """Largest |python-control - afsmc| of z, theta, u_cmd, and python-control's final
        depth, after a depth offset from the trim."""
        x_abs = level.state + [0.0, 0.0, 0.0, offset]
        res = simulate(nl, ctrl, x_abs, t_end=30.0, dt=1e-3, surface=False)   # deviations
        assert res.ok[0]
        ser = res.series(0)
        assert abs(ser["z"][-1]) < 1e-3 * offset             # afsmc flew the offset out
        x0 = np.concatenate([x_abs - level.state, ctrl.init()])
        z, theta, u = ct.input_output_response(_loop(nl, ctrl, deviations=deviations),
                                               ser["t"][::10], 0.0, x0).outputs
        return np.array([np.max(np.abs(z - ser["z"][::10])),
                         np.max(np.abs(theta + level.theta - ser["theta"][::10])),
                         np.max(np.abs(u + level.fin - ser["u_cmd"][::10]))]), z[-1]

    (big, z_end), (small, _) = errors(0.05), errors(0.025)
    assert abs(z_end) < 1e-3 * 0.05 and big[0] < 0.01 * 0.05    # z within 1 % of the offset
    assert np.all((3.5 < big / small) & (big / small < 4.5)), big / small   # second order
    wrong, _ = errors(0.05, deviations=False)    # absolute coordinates: it flies elsewhere
    assert wrong[0] > 0.05, wrong


def test_a_nonfinite_measurement_is_refused_naming_the_input_and_the_time():
    ctrl = _scenario().controller()
    io = to_iosystem(ctrl)
    good = np.array([0.02, 0.04, 0.1, 2.0, 0.0, 0.0])
    for k, label in enumerate(CONTROLLER_INPUTS):
        bad = good.copy()
        bad[k] = np.nan
        with pytest.raises(InputError) as err:
            io.output(0.25, ctrl.init(), bad)
        assert err.value.key == label and "t = 0.25 s" in str(err.value)
        assert err.value.source == "<io system 'afsmc'>"
    state = ctrl.init()
    state[0] = np.inf
    with pytest.raises(InputError, match="state u_cr"):
        io.dynamics(0.0, state, good)
    # mid-run, the response stops at the sample; python-control's input map (a matrix
    # product: 0 * nan = nan) has carried the NaN to every input of the controller
    T = np.arange(101) * ctrl.dt
    theta_ref = np.where(T >= 0.05 - ctrl.dt / 2, np.nan, 0.0)
    with pytest.raises(InputError) as err:
        ct.input_output_response(_loop(_scenario().plant(), ctrl), T, [0.0, theta_ref],
                                 np.concatenate([[0.02, 0.04, 0.1, 2.0], ctrl.init()]))
    assert "t = 0.05 s" in str(err.value) and "theta_ref)" in str(err.value)
    assert err.value.found.startswith("nan at t = 0.05 s (non-finite: w, q, theta, z")
    with pytest.raises(InputError) as err:
        io.output(0.0, ctrl.init(), good[:4])
    assert err.value.key == "u" and "shape (4,)" in str(err.value)
    with pytest.raises(InputError) as err:
        io.output(0.0, np.zeros(2), good)
    assert err.value.key == "x"


# -- refusals ---------------------------------------------------------------------------------
def test_wrong_arguments_are_refused_naming_the_argument():
    sc = _scenario()
    model, ctrl = sc.plant(), sc.controller()
    params = load_vehicle_params("prestero2001")
    nl = NonlinearModel(params, 1.5)
    cases = [
        (lambda: to_statespace("chen2019"), "model", "str"),
        (lambda: to_statespace(model.A), "model", "ndarray"),
        (lambda: to_statespace(model, operating_point=trim(params, 1.5)), "operating_point",
         "Trim"),
        (lambda: to_statespace(nl, operating_point=OperatingPoint()), "operating_point",
         "OperatingPoint"),
        (lambda: to_statespace(nl, operating_point=trim(params, 2.0)), "operating_point",
         "2 m/s"),
        (lambda: to_statespace(NonlinearModel(load_vehicle_params("chen2019"), 1.5),
                               operating_point=trim(params, 1.5)), "operating_point",
         "prestero2001"),
        (lambda: to_statespace(model, name="auv.plant"), "name", "auv.plant"),
        (lambda: to_statespace(model, name=""), "name", "''"),
        (lambda: to_iosystem(model), "controller", "LinearModel"),
        (lambda: to_iosystem(ctrl.params), "controller", "AfsmcParams"),
        (lambda: to_iosystem(ctrl, name=3), "name", "3"),
        (lambda: to_iosystem(ctrl, deviations="yes"), "deviations", "yes"),
    ]
    for call, key, found in cases:
        with pytest.raises(InputError) as err:
            call()
        assert err.value.key == key and found in err.value.found, (key, err.value)


def test_without_python_control_the_error_names_the_extra(monkeypatch):
    model, ctrl = linear_model(load_vehicle_params("chen2019")), _scenario().controller()
    monkeypatch.setitem(sys.modules, "control", None)      # import control -> ImportError
    for call in (lambda: to_statespace(model), lambda: to_iosystem(ctrl)):
        with pytest.raises(ImportError) as err:
            call()
        assert isinstance(err.value, OptionalDependencyError)
        assert "pip install 'afsmc[control]'" in str(err.value)
        assert "not installed" in str(err.value)
    monkeypatch.setitem(sys.modules, "control", types.SimpleNamespace(__version__="0.9.4"))
    with pytest.raises(OptionalDependencyError, match=r">= 0\.10 \(found: version 0\.9\.4\)"):
        to_statespace(model)


# -- the layer rule ---------------------------------------------------------------------------
def test_importing_afsmc_imports_neither_python_control_nor_interop():
    code = ("import sys, afsmc, afsmc.scenario, afsmc.sim, afsmc.control, afsmc.interop\n"
            "from afsmc.interop import to_statespace, to_iosystem\n"
            "assert 'control' not in sys.modules, 'control imported'\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr


def test_nothing_in_the_package_imports_interop():
    package = ROOT / "src" / "afsmc"
    offenders = []
    for path in package.rglob("*.py"):
        if "interop" in path.relative_to(package).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            if any(re.search(r"(^|\.)interop(\.|$)", n) for n in names):
                offenders.append(f"{path.relative_to(package)}:{node.lineno}")
    assert not offenders


# -- the docs ---------------------------------------------------------------------------------
def test_the_docs_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), {})
    assert "agree" in capsys.readouterr().out
