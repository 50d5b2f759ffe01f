"""Generated C with a state estimator (afsmc.export, ``generate_c(estimator=)``): the Kalman and
complementary filters written out in C99 with the navigation step, compiled with the strict
flags, flown in closed loop against the package's plant on its held, sampled measurements and
the mask of fresh samples, the Python estimator and controller stepped on the same samples:
the fin command and the estimate agree at every sample (double: 1e-12; measured 0)."""
import copy
import json
import math
import re
import tomllib
from importlib.resources import files

import numpy as np
import pytest

from afsmc.cli import main
from afsmc.errors import InputError
from afsmc.estimators import ComplementaryFilter, KalmanFilter
from afsmc.estimators import kalman as kalman_module
from afsmc.export import (CNavigator, check_c, compile_shared, find_compiler, generate_c,
                          nav_reference_step)
from afsmc.export.c_check import C_FLAGS
from afsmc.models import linear_model
from afsmc.scenario import Scenario
from afsmc.sim.stepper import PlantStepper, fresh_mask

needs_cc = pytest.mark.skipif(find_compiler() is None,
                              reason="no C compiler (cc, gcc, clang or $CC) on this machine: "
                                     "the generated C cannot be compiled here")
LAWS = ("lqr", "pid", "afsmc")
#: (estimator, offset_free) of the closed-loop proofs.
NAVIGATIONS = (("kalman", False), ("kalman", True), ("complementary", False))
SAMPLES = 3000                               # 30 s of sea_state_hold at 100 Hz


@pytest.fixture(scope="module")
def sea():
    """sea_state_hold: nonlinear REMUS, waves, noisy sensors sampled at 10 Hz (w, z), 50 Hz
    (theta) and 100 Hz (q) against an integration step of 100 Hz, +-15 deg fins."""
    sc = Scenario.load("sea_state_hold")
    return sc, PlantStepper.from_scenario(sc)


def make_estimator(sc, name: str, dt: float, **settings):
    """The estimator the CLI builds: on the scenario's design model at its design speed."""
    if name == "kalman":
        return KalmanFilter(linear_model(sc.base_vehicle(), sc.design_speed()), dt, **settings)
    return ComplementaryFilter(sc.design_speed(), dt, **settings)


def fin_limit(sc) -> float:
    return sc.fins().arrays.max_angle


# -- the fresh mask ---------------------------------------------------------------------------

def test_fresh_mask_marks_the_channels_sampled_since_the_last_sample():
    periods = [10, 1, 2, 3]
    # ratio 1: a channel of period p is fresh at the steps k that are multiples of p
    for k in range(0, 40):
        expect = [1.0 if k % p == 0 else 0.0 for p in periods]
        assert fresh_mask(periods, k, 1).tolist() == expect, k
    # ratio 2 (the controller every second step): sampled at a step of (k - 2, k]
    assert fresh_mask(periods, 0, 2).tolist() == [1, 1, 1, 1]          # all sampled at 0
    assert fresh_mask(periods, 2, 2).tolist() == [0, 1, 1, 0]
    assert fresh_mask(periods, 4, 2).tolist() == [0, 1, 1, 1]          # 3 in (2, 4]
    assert fresh_mask(periods, 6, 2).tolist() == [0, 1, 1, 1]          # 6
    assert fresh_mask(periods, 8, 2).tolist() == [0, 1, 1, 0]
    assert fresh_mask(periods, 10, 2).tolist() == [1, 1, 1, 1]         # 9 and 10
    # a channel faster than the controller is fresh at every sample; perfect sensors too
    assert all(fresh_mask([1, 1, 1, 1], k, 5).tolist() == [1, 1, 1, 1] for k in range(0, 50, 5))


def test_the_stepper_gives_the_mask_of_its_sensors(sea):
    sc, stepper = sea
    stepper.reset()
    masks = []
    for _ in range(20):
        masks.append(stepper.fresh.tolist())
        stepper.advance(0.0)
    masks = np.array(masks)
    assert masks[0].tolist() == [1, 1, 1, 1]
    # w and z at 10 Hz, theta at 50 Hz, q at 100 Hz, the controller at 100 Hz
    assert masks[:, 0].tolist() == masks[:, 3].tolist() == [1.0 if n % 10 == 0 else 0.0
                                                             for n in range(20)]
    assert masks[:, 2].tolist() == [1.0 if n % 2 == 0 else 0.0 for n in range(20)]
    assert np.all(masks[:, 1] == 1.0)
    assert stepper.fin_limit == math.radians(15.0)
    stepper.reset()


@pytest.mark.parametrize("name, offset_free", [("kalman", True), ("complementary", False)])
def test_the_reference_is_the_simulator(name, offset_free):
    """The proof's Python side (the stepper's held samples and fresh mask, the Python
    estimator and controller: nav_reference_step) is the simulator's navigation layer, bit for
    bit: the commands and estimates of ``simulate(estimator=)`` with the controller every
    second integration step. With every channel marked fresh at every sample it is not."""
    from afsmc.sim import simulate
    raw = tomllib.loads((files("afsmc") / "scenarios/sea_state_hold.toml").read_text())
    raw.update(dt=0.005, duration=5.0, window=[1.0, 5.0])
    sc = Scenario.from_dict(raw, ".", "sea_state_hold (test copy)")
    ctrl, _ = sc.controller_named("lqr")
    est = make_estimator(sc, name, ctrl.dt)
    res = simulate(sc.plant(), ctrl, sc.initial_state(), 0.0, sc.uncertainty(),
                   disturbance=sc.disturbance(), sensors=sc.sensors(), seeds=[sc.spec.seed],
                   fins=sc.fins(), mission=sc.mission(),
                   options=sc.sim_options(log=True, log_dtype="float64"), estimator=est,
                   offset_free=offset_free)
    ser = res.series(0)
    ratio = round(ctrl.dt / sc.spec.dt)
    assert ratio == 2
    n = int(round(sc.spec.duration / ctrl.dt))

    def fly(mask):
        stepper = PlantStepper.from_scenario(sc, period=ctrl.dt)
        cs, es, u_last = ctrl.init(), est.init(), 0.0
        u_out, z_hat, dz_hat = [], [], []
        for _ in range(n):
            fresh = stepper.fresh if mask is None else mask
            diverged, u, out, _, u_last, es, cs = nav_reference_step(
                est, ctrl, stepper.measured, fresh, stepper.z_ref, stepper.theta_ref, u_last,
                es, cs, offset_free=offset_free, fin_limit=stepper.fin_limit)
            assert not diverged
            u_out.append(u)
            z_hat.append(out[3])
            dz_hat.append(out[4])
            assert stepper.advance(u) == 0
        return np.array(u_out), np.array(z_hat), np.array(dz_hat)

    u, z_hat, dz_hat = fly(None)
    assert np.array_equal(u, ser["u_cmd"][::ratio][:n])
    assert np.array_equal(z_hat, ser["z_hat"][::ratio][:n])
    assert np.array_equal(dz_hat, ser["dZ_hat"][::ratio][:n])
    u_all, z_all, _ = fly(np.ones(4))
    assert not np.array_equal(z_all, z_hat)                   # the mask matters


# -- the proof --------------------------------------------------------------------------------

@needs_cc
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("name, offset_free", NAVIGATIONS)
def test_double_build_matches_every_sample(law, name, offset_free, sea, tmp_path,
                                           record_property):
    """30 s of the sea scenario flown by the C navigation step: the fin command within 1e-12
    rad and the estimate within 1e-12 of its scale at every one of the 3,000 samples, the
    controller's and the estimator's states equal at the end."""
    sc, stepper = sea
    ctrl, _ = sc.controller_named(law)
    est = make_estimator(sc, name, ctrl.dt)
    src = generate_c(ctrl, estimator=est, offset_free=offset_free, fin_limit=fin_limit(sc))
    check = check_c(ctrl, stepper, src, samples=SAMPLES, folder=tmp_path, estimator=est)
    record_property("max_abs_du", check.max_abs_du)
    record_property("max_rel_dout", check.max_rel_dout)
    assert check.status == 0 and check.samples == SAMPLES
    assert check.estimator == name and check.offset_free == offset_free
    assert check.max_abs_du <= 1e-12
    assert check.max_rel_dout <= 1e-12 and check.max_abs_dout <= 1e-12 * 1e3
    assert check.max_abs_dstate <= 1e-12 and check.max_abs_dest_state <= 1e-12
    assert "on " + name in check.summary() and "estimate: max |out_C" in check.summary()


@needs_cc
def test_the_gate_and_the_refusal_rule(sea, tmp_path):
    """A gate of 1 (a third of the good samples refused): the refusals, and the rule that
    takes a channel's sample after three refusals in a row, run in the C as in Python."""
    sc, stepper = sea
    ctrl, _ = sc.controller_named("lqr")
    est = make_estimator(sc, "kalman", ctrl.dt, gate=1.0)
    src = generate_c(ctrl, estimator=est, offset_free=True, fin_limit=fin_limit(sc))
    check = check_c(ctrl, stepper, src, samples=1500, folder=tmp_path, estimator=est)
    assert check.ok and check.max_abs_du <= 1e-12 and check.max_rel_dout <= 1e-12
    # the Python side of that loop refused samples, and took some after three refusals
    stepper.reset()
    cs, es, u_last = ctrl.init(), est.init(), 0.0
    refused, longest = 0.0, 0.0
    run = kalman_module.S_RUN
    for _ in range(1500):
        _, u, _, info, u_last, es, cs = nav_reference_step(
            est, ctrl, stepper.measured, stepper.fresh, stepper.z_ref, stepper.theta_ref,
            u_last, es, cs, offset_free=True, fin_limit=stepper.fin_limit)
        longest = max(longest, float(np.max(es[run:run + 4])))
        refused += info["rejected"]
        stepper.advance(u)
    assert refused > 100 and longest == kalman_module.MAX_REFUSED_IN_A_ROW
    stepper.reset()


@needs_cc
@pytest.mark.parametrize("name", ("kalman", "complementary"))
def test_the_estimator_alone_on_spikes_and_a_jump(name, sea, tmp_path):
    """PREFIX_estimate against Estimator.step on a synthetic sequence: samples at their own
    rates, pressure spikes (refused by the gate) and a depth jump that stays (taken after
    three refusals); bit for bit at every step."""
    sc, _ = sea
    ctrl, _ = sc.controller_named("lqr")
    est = make_estimator(sc, name, ctrl.dt)
    src = generate_c(ctrl, estimator=est, prefix="nav")
    nav = CNavigator(compile_shared(src, tmp_path), "nav", "double", ctrl.state_size,
                     est.state_size)
    rng = np.random.default_rng(3)
    state = est.init()
    y = np.zeros(4)
    refused = 0.0
    for k in range(800):
        fresh = np.array([k % 10 == 0, True, k % 2 == 0, k % 10 == 0], dtype=float)
        truth = np.array([0.01 * math.sin(0.01 * k), 0.0, 0.02, 8.0 + 0.001 * k
                          + (3.0 if k >= 500 else 0.0)])
        sample = truth + rng.normal(0.0, [0.01, 0.005, 0.0035, 0.02])
        if k in (200, 201, 350):
            sample[3] += 2.0                                     # pressure spikes
        y = np.where(fresh != 0, sample, y)
        u = 0.05 * math.sin(0.02 * k)
        out_p, state_p, info_p = est.step(y, fresh, u, state)
        st, out_c, info_c, state_c = nav.estimate(y, fresh, u, state)
        assert st == 0
        assert np.array_equal(out_c, out_p, equal_nan=True), k
        assert np.array_equal(np.array(info_c), np.array(list(info_p.values())),
                              equal_nan=True), k
        assert np.array_equal(state_c, state_p), k
        refused += info_p["rejected"]
        state = state_p
    if name == "kalman":
        assert refused >= 6          # the three spikes and three samples after the jump
    # a NaN sample is the caller's to hold: refused, nothing changed
    before = nav.est_x
    assert nav.estimate([math.nan, 0, 0, 8.0], np.ones(4), 0.0)[0] == 1
    assert nav.estimate([0, 0, 0, 8.0], np.ones(4), math.inf)[0] == 1
    assert np.array_equal(nav.est_x, before)


@needs_cc
@pytest.mark.parametrize("what", ("Ad", "gate", "tau"))
def test_a_wrong_estimator_fails_the_proof(what, sea, tmp_path):
    """C generated from a filter one parameter off (a matrix entry by 1e-6 of itself, the
    gate, the complementary filter's crossover) is caught: the estimate, then the command,
    differ by far more than the bound."""
    sc, stepper = sea
    ctrl, _ = sc.controller_named("lqr")
    if what == "tau":
        est = make_estimator(sc, "complementary", ctrl.dt)
        wrong = make_estimator(sc, "complementary", ctrl.dt, tau=2.0 * (1 + 1e-6))
    else:
        est = make_estimator(sc, "kalman", ctrl.dt, gate=4.0)
        wrong = copy.copy(est)
        if what == "Ad":
            Ad = est.params.Ad.copy()
            Ad[0, 1] *= 1 + 1e-6
            wrong._params = est.params._replace(Ad=Ad)
        else:
            wrong._params = est.params._replace(gate=4.5)
    src = generate_c(ctrl, estimator=wrong, fin_limit=fin_limit(sc))
    check = check_c(ctrl, stepper, src, samples=1500, folder=tmp_path, estimator=est)
    assert check.max_rel_dout > 1e-9
    assert check.max_abs_du > 1e-12


@needs_cc
@pytest.mark.parametrize("name", ("kalman", "complementary"))
def test_float_build_deviation_is_reported(name, sea, tmp_path, capsys):
    sc, stepper = sea
    ctrl, _ = sc.controller_named("lqr")
    est = make_estimator(sc, name, ctrl.dt)
    src = generate_c(ctrl, precision="float", estimator=est, fin_limit=fin_limit(sc))
    check = check_c(ctrl, stepper, src, samples=SAMPLES, folder=tmp_path, estimator=est)
    with capsys.disabled():
        print(f"\n  {check.summary()}")
    assert check.ok and 0 < check.max_rel_dout < 1e-2     # float arithmetic really ran
    assert 0 < check.max_abs_du <= 1e-3


# -- the code ---------------------------------------------------------------------------------

@needs_cc
@pytest.mark.parametrize("name, offset_free", NAVIGATIONS)
@pytest.mark.parametrize("precision", ("double", "float"))
def test_code_shape_and_strict_build(name, offset_free, precision, sea, tmp_path):
    """<math.h> only, no allocation, no mutable global; the estimator calls no libm function
    but sqrt, sin and cos; the header carries the estimator's layout; it builds with the
    proof's flags (a warning is an error)."""
    sc, _ = sea
    ctrl, _ = sc.controller_named("pid")
    est = make_estimator(sc, name, ctrl.dt)
    src = generate_c(ctrl, prefix="auv", precision=precision, estimator=est,
                     offset_free=offset_free, fin_limit=fin_limit(sc))
    code, header = src.source, src.header
    bare = re.sub(r"/\*.*?\*/", "", code, flags=re.S)
    assert re.findall(r"#include\s*[<\"]([^>\"]+)", code) == ["math.h", "auv.h"]
    for word in ("malloc", "calloc", "realloc", "free(", "printf",
                 "double" if precision == "float" else "float "):
        assert word not in bare
    assert precision == "double" or not re.search(r"\d\.\d*(?![\d.eEf])", bare)
    mutable = [line for line in bare.splitlines()
               if re.match(r"static (?!const |inline )", line) and "(" not in line]
    assert mutable == []
    nav = bare[bare.index("#define SIN"):]
    calls = set(re.findall(r"\b([a-z_][a-z0-9_]*)\s*\(", nav))
    libm = {"exp", "expf", "log", "logf", "pow", "powf", "tan", "tanf", "atan2", "atan2f",
            "asin", "acos", "fabs", "fabsf", "floor", "ceil", "fmod", "exp2", "cbrt"}
    assert not calls & libm
    assert set(re.findall(r"#define (SIN|COS) (\w+)", nav)) == (
        {("SIN", "sin"), ("COS", "cos")} if precision == "double" else
        {("SIN", "sinf"), ("COS", "cosf")})
    assert f"#define AUV_EST_STATE_SIZE {est.state_size}" in header
    assert "#define AUV_EST_OUT_SIZE 22" in header and "#define AUV_OUT_DZ 4" in header
    assert f"#define AUV_OFFSET_FREE {int(offset_free)}" in header
    assert ("TRIM_TARGET" in bare) == offset_free
    assert "AUV_estimate(" not in header and "int auv_step_nav(" in header
    readme = src.files["README.md"]
    assert "## The estimator" in readme and "auv_step_nav(" in readme
    assert f"`{name}`" in readme
    lib = compile_shared(src, tmp_path)
    assert lib.stat().st_size > 0 and all(f in C_FLAGS for f in ("-Werror", "-Wextra"))


@needs_cc
@pytest.mark.parametrize("prefix", ("nav", "est", "kf", "trim", "fin", "fin_limit"))
def test_prefixes_like_the_internal_names_build(prefix, sea, tmp_path):
    """The header's macros (PREFIX_FIN_LIMIT, PREFIX_EST_..., ...) never meet the code's own
    constants and macros (FIN_LIMIT_RAD, EST_DT, KF_P, TRIM_TARGET, ...)."""
    sc, _ = sea
    ctrl, _ = sc.controller_named("pid")
    for name in ("kalman", "complementary"):
        est = make_estimator(sc, name, ctrl.dt)
        src = generate_c(ctrl, prefix=prefix, estimator=est, offset_free=name == "kalman",
                         fin_limit=fin_limit(sc))
        assert compile_shared(src, tmp_path).stat().st_size > 0


def test_the_constants_are_the_filters_to_the_last_bit(sea):
    sc, _ = sea
    ctrl, _ = sc.controller_named("lqr")
    est = make_estimator(sc, "kalman", ctrl.dt)
    code = generate_c(ctrl, estimator=est, offset_free=True).source
    for name, value in (("EST_AD", est.params.Ad), ("EST_QD", est.params.Qd),
                        ("TRIM_TARGET", est.trim_target)):
        block = re.search(rf"static const real {name}\[[^=]*= \{{(.*?)\}};", code, re.S)
        numbers = [float(v.strip("()")) for v in re.findall(r"\(?-?[\d.]+(?:e[+-]?\d+)?\)?",
                                                            block.group(1))]
        assert np.array_equal(np.array(numbers), np.asarray(value).ravel()), name


def test_refusals(sea):
    sc, stepper = sea
    ctrl, _ = sc.controller_named("lqr")
    kf = make_estimator(sc, "kalman", ctrl.dt)
    cf = make_estimator(sc, "complementary", ctrl.dt)
    with pytest.raises(InputError) as err:
        generate_c(ctrl, estimator=make_estimator(sc, "kalman", 2 * ctrl.dt))
    assert err.value.key == "estimator.dt"
    with pytest.raises(InputError) as err:
        generate_c(ctrl, estimator=cf, offset_free=True)
    assert err.value.key == "offset_free"
    with pytest.raises(InputError) as err:
        generate_c(ctrl, offset_free=True)
    assert err.value.key == "offset_free"
    with pytest.raises(InputError) as err:
        generate_c(ctrl, estimator=object())
    assert err.value.key == "estimator"
    for bad in (0.0, -1.0, math.nan, True):
        with pytest.raises(InputError) as err:
            generate_c(ctrl, estimator=kf, fin_limit=bad)
        assert err.value.key == "fin_limit"
    # the proof needs the estimator the code was generated with, and the stepper's fins
    with pytest.raises(InputError, match="estimator") as err:
        check_c(ctrl, stepper, generate_c(ctrl, estimator=kf, fin_limit=fin_limit(sc)),
                samples=1)
    assert err.value.key == "src"
    with pytest.raises(InputError) as err:
        check_c(ctrl, stepper, generate_c(ctrl), samples=1, estimator=kf)
    assert err.value.key == "src"
    with pytest.raises(InputError, match="fin limit") as err:
        check_c(ctrl, stepper, generate_c(ctrl, estimator=kf), samples=1, estimator=kf)
    assert err.value.key == "src"


# -- the command line -------------------------------------------------------------------------

@needs_cc
def test_cli_export_with_estimator_and_check(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export", "c", "sea_state_hold", "--controller", "lqr", "--estimator",
                 "kalman", "--offset-free", "--check", "--prefix", "auv",
                 "--out", str(out)]) == 0
    assert {"auv.h", "auv.c", "README.md", "check.json"} <= {p.name for p in out.iterdir()}
    check = json.loads((out / "check.json").read_text())
    assert check["estimator"] == "kalman" and check["offset_free"] is True
    assert check["samples"] == 6000 and check["passed"]
    assert check["max_abs_du"] <= 1e-12 and check["max_rel_dout"] <= 1e-12
    assert check["tolerance_estimate_rel"] == 1e-12
    readme = (out / "README.md").read_text()
    assert "## The estimator" in readme and "held measurements and mask" in readme
    text = capsys.readouterr().out
    assert "on the kalman estimator, state of 89, offset-free" in text
    assert "estimate: max |out_C - out_Python| = 0" in text


def test_cli_estimator_refusals(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export", "c", "sea_state_hold", "--offset-free", "--out", str(out)]) == 2
    assert "--offset-free" in capsys.readouterr().err
    assert main(["export", "c", "sea_state_hold", "--estimator", "complementary",
                 "--offset-free", "--out", str(out)]) == 2
    assert "--offset-free" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(SystemExit) as err:                     # argparse's choices
        main(["export", "c", "sea_state_hold", "--estimator", "ekf", "--out", str(out)])
    assert err.value.code == 2 and not out.exists()
    assert main(["export", "c", "sea_state_hold", "--estimator", "complementary",
                 "--out", str(out)]) == 0
    assert "depth_controller_step_nav(" in (out / "depth_controller.h").read_text()
