"""The controller contract: every law through the same kernel, fins and user loop."""
import json
import math
import os
import subprocess
import sys
from typing import NamedTuple

import numba
import numpy as np
import pytest

from afsmc.control import Controller, register_law
from afsmc.control.contract import INFO_SIZE, law_command, law_has_update, law_update
from afsmc.jit import njit
from afsmc.models import NonlinearModel, linear_model
from afsmc.params import load_vehicle_params
from afsmc.scenario import Scenario
from afsmc.scenario.controller_specs import CONTROLLER_TYPES
from afsmc.sim import simulate


def _scenario(duration=20.0, **update):
    sc = Scenario.load("nonlinear_step_remedies")
    spec = sc.spec.model_copy(update={"duration": duration, "window": None, **update})
    return Scenario(spec, sc.folder, sc.source)


@pytest.fixture(scope="module")
def runs():
    """Every controller type on the nonlinear step with +-15 deg, 30 deg/s fins."""
    sc = _scenario(60.0)
    out = {}
    for name in CONTROLLER_TYPES:
        ctrl, _ = sc.controller_named(name)
        out[name] = (ctrl, sc.run(controller=ctrl))
    return sc, out


def test_every_controller_flies_the_step_and_never_leaves_the_fin_limits(runs):
    sc, out = runs
    limit = math.radians(sc.spec.fins.max_deg)
    for name, (ctrl, res) in out.items():
        assert res.ok[0], (name, res.message(0))
        ser = res.series(0)
        assert ctrl.name == name and res.controller == name
        assert np.abs(ser["u_fin"]).max() <= limit * (1 + 1e-12), name
        assert np.all(np.isfinite(ser["u_cmd"])), name
        # 2 m -> 0 m in 60 s; LQR has no integral: it keeps the buoyancy offset (test_lqr)
        assert abs(ser["z"][-1]) < (0.5 if name == "lqr" else 0.05), (name, ser["z"][-1])
        assert set(ctrl.info_names) <= set(ser) and len(ctrl.info_names) <= INFO_SIZE


def test_user_loop_step_reproduces_the_simulator_command(runs):
    """Replaying the logged measurements through ctrl.step() gives the logged u_cmd: the
    noun and the kernel run the same compiled law (perfect sensors, period = dt)."""
    sc, out = runs
    for name, (ctrl, res) in out.items():
        ser = res.series(0)
        state = ctrl.init()
        for k in range(0, 3000):
            x = [ser["w"][k], ser["q"][k], ser["theta"][k], ser["z"][k]]
            u, state, info = ctrl.step(x, ser["z_ref"][k], state, ser["theta_ref"][k])
            assert u == pytest.approx(ser["u_cmd"][k], abs=1e-12), (name, k)
        assert info.as_dict().keys() == set(ctrl.info_names)


@pytest.mark.parametrize("params", ["chen2019", "prestero2001"])
def test_stern_plane_sign(params):
    """A positive fin angle pitches the vehicle the way the parameter set's M_uu_ds says (and
    a nose-down pitch takes it deeper): checked on the nonlinear plant with a user-defined
    constant-fin controller, which also exercises the contract from outside the package."""
    p = load_vehicle_params(params)
    res = simulate(NonlinearModel(p, 1.5), ConstantFin(0.05), [0, 0, 0, 10.0], 10.0,
                   t_end=2.0, dt=1e-3)
    ser = res.series(0)
    assert res.controller == "constant_fin" and np.all(ser["u_fin"] == 0.05)
    q_sign = np.sign(ser["q"][200])                                  # 0.2 s in
    assert q_sign == np.sign(p.M_uu_ds) and q_sign == np.sign(linear_model(p, 1.5).B[1])
    if p.M_uu_ds < 0:
        assert ser["theta"][-1] < 0 and ser["z"][-1] > 10.0          # nose down, deeper


class ConstantParams(NamedTuple):
    u: float


@register_law(ConstantParams)
@njit(forceinline=True)
def constant_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    info[0] = y[2]
    return p.u


class ConstantFin(Controller):
    name = "constant_fin"
    info_names = ("theta_seen",)

    def __init__(self, u):
        self._u = u

    dt = 1e-3
    state_size = 0

    @property
    def params(self):
        return ConstantParams(self._u)


def test_controller_type_is_refused_with_a_clear_error():
    from afsmc.errors import InputError
    with pytest.raises(InputError, match="afsmc.control.Controller"):
        simulate(linear_model(load_vehicle_params("chen2019")), object(), [0, 0, 0, 1])


SCRIPT = """
import json, sys
from afsmc.scenario import Scenario
sc = Scenario.load(sys.argv[1])
spec = sc.spec.model_copy(update={"duration": 0.3, "window": None})
sc = Scenario(spec, sc.folder, sc.source)
out = {}
for name in sys.argv[2].split(","):
    ctrl, _ = sc.controller_named(name)
    res = sc.run(controller=ctrl)
    out[name] = res.log[0, : res.n_logged[0]].tolist()
print(json.dumps(out))
"""


def test_every_compiled_law_equals_its_plain_python_run():
    """NUMBA_DISABLE_JIT=1 runs the very code a reader reads; each law agrees to 1e-12 on the
    noisy, wavy yo-yo (nonlinear plant, fins, sampled sensors)."""
    names = ",".join(CONTROLLER_TYPES)
    logs = {}
    for jit in (True, False):
        env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
        out = subprocess.run([sys.executable, "-c", SCRIPT, "yoyo_noise_waves", names],
                             env=env, capture_output=True, text=True, check=True).stdout
        logs[jit] = json.loads(out)
    for name in CONTROLLER_TYPES:
        a, b = np.array(logs[True][name]), np.array(logs[False][name])
        assert a.shape == b.shape and a.shape[0] == 301, name
        assert np.abs(a - b).max() < 1e-12, name


def test_every_controller_names_its_state_slots(runs):
    """state_names: one distinct name per state entry (the generated C and python-control
    name the slots with them); a user's law without names gets x0, x1, ..."""
    _, out = runs
    for name, (ctrl, _) in out.items():
        names = ctrl.state_names
        assert len(names) == ctrl.state_size == len(set(names)), name
        assert all(n.isidentifier() for n in names), (name, names)
        assert names != tuple(f"x{k}" for k in range(ctrl.state_size)), name   # not fallback
    assert ConstantFin(0.1).state_names == ()

    class TwoStates(ConstantFin):
        state_size = 2
    assert TwoStates(0.1).state_names == ("x0", "x1")


def test_state_names_of_the_wrong_length_are_a_bug_not_a_fallback():
    class Wrong(ConstantFin):
        state_size = 2
        STATE_NAMES = ("only_one",)
    with pytest.raises(TypeError, match="STATE_NAMES"):
        Wrong(0.1).state_names


def _afsmc_step_in_one(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """The AFSMC's step as one function, in the order of its form before the split
    (5546dd5), from the same compiled pieces (control/laws.py) called from Python: the
    reference the split step is held to."""
    from afsmc.control import laws
    sa, ap = p.sa, p.ap
    s, u_eq, s_dot = laws.sliding_update(sa, y, z_ref, theta_ref, dt, ap.gains.tau_sdot, state)
    u_cr = state[laws.U_CR]
    rate = laws.fuzzy_rate(ap, sa.B2, s, s_dot, scratch)
    u = sa.op.fin + u_cr + u_eq
    if abs(u) >= ap.gains.u_limit and rate * u > 0.0:
        rate = 0.0
    state[laws.U_CR] = u_cr + dt * rate
    laws.integrate_depth_error(sa, u, ap.gains.u_limit, dt, y[3] - z_ref, state)
    laws.log_sliding(info, s, u_eq, u_cr, s_dot)
    return u


@numba.njit
def _through_the_kernels_dispatch(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """The command and the update as the lockstep kernel resolves them (the overloads)."""
    u = law_command(p, y, z_ref, theta_ref, dt, state, info, scratch)
    law_update(p, u, dt, state, scratch)
    return u, law_has_update(p)


def _sweep(k, dt):
    """Measurements that sweep the sliding variable across the fuzzy units' terms."""
    t = k * dt * 25
    return np.array([0.2 * math.sin(0.7 * t), 0.1 * math.cos(1.3 * t), 0.3 * math.sin(t),
                     1.0 + 2.0 * math.sin(0.5 * t)])


@pytest.mark.parametrize("scenario", ["paper_case2_afsmc_uncertain", "nonlinear_step_remedies"])
def test_a_split_step_is_its_command_then_its_update_bit_for_bit(scenario):
    """Every controller type whose step is registered in two parts (contract.register_split;
    the AFSMC) on 400 samples that sweep s across the fuzzy units' terms, as designed by the
    paper's Case 2 (4 states, no anti-windup limit) and by nonlinear_step_remedies (integral
    action, 15 deg limit: the hold is exercised): its compiled command then its update, the
    same two through the kernel's dispatch (law_command, law_update), and its compiled whole
    step give the command, the state and the logged internals of the AFSMC's step in its
    order before the split, to the last bit; the update alone moves u_cr."""
    from afsmc.control.contract import registered_split
    from afsmc.control.laws import U_CR
    sc = Scenario.load(scenario)
    splits = [n for n in CONTROLLER_TYPES if law_has_update(sc.controller_named(n)[0].params)]
    assert splits == ["afsmc"]
    for name in splits:
        ctrl = sc.controller_named(name)[0]
        p, dt = ctrl.params, ctrl.dt
        command, update = registered_split(p)
        states = [ctrl.init() for _ in range(4)]
        infos = [np.zeros(INFO_SIZE) for _ in range(4)]
        scratch = np.zeros(ctrl.scratch_size)
        moved = held = 0
        for k in range(400):
            y = _sweep(k, dt)
            args = (y, 1.0, 0.01, dt)
            u_ref = _afsmc_step_in_one(p, *args, states[0], infos[0], scratch)
            u_whole = ctrl.law(p, *args, states[1], infos[1], scratch)
            u_dispatch, has = _through_the_kernels_dispatch(p, *args, states[2], infos[2],
                                                            scratch)
            u_parts = command(p, *args, states[3], infos[3], scratch)
            before = states[3][U_CR]
            update(p, u_parts, dt, states[3], scratch)
            moved += states[3][U_CR] != before
            held += abs(u_parts) >= ctrl.gains.u_limit
            assert has and u_ref == u_whole == u_dispatch == u_parts, k
            for st, inf in zip(states[1:], infos[1:]):
                assert np.array_equal(st, states[0]) and np.array_equal(inf, infos[0]), k
        assert moved > 150
        assert held > 0 or ctrl.gains.u_limit == math.inf


class TwiceParams(NamedTuple):
    u: float


@register_law(TwiceParams)
@njit(forceinline=True)
def twice_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    return p.u


@njit(forceinline=True)
def twice_update(p, u, dt, state, scratch):
    return None


def test_a_split_is_registered_once_beside_its_law_and_only_for_a_law():
    from afsmc.control.afsmc import AfsmcParams
    from afsmc.control.contract import register_split, registered_split

    class NoLaw(NamedTuple):
        u: float
    with pytest.raises(TypeError, match="register_law first"):
        register_split(NoLaw, twice_step, twice_update)
    with pytest.raises(TypeError, match="compiled functions"):
        register_split(TwiceParams, twice_step, None)
    with pytest.raises(ValueError, match="beside its law"):      # not afsmc's module
        register_split(AfsmcParams, twice_step, twice_update)
    register_split(TwiceParams, twice_step, twice_update)
    register_split(TwiceParams, twice_step, twice_update)        # the same pair again: fine
    with pytest.raises(ValueError, match="already has a split"):
        register_split(TwiceParams, twice_update, twice_update)
    assert registered_split(TwiceParams(0.1)) == (twice_step, twice_update)
    with pytest.raises(TypeError, match="no law is registered"):
        law_update(NoLaw(0.0), 0.0, 1e-3, np.zeros(1), np.zeros(1))
