"""The 6-DOF REMUS 100 of Fossen's PythonVehicleSimulator (afsmc.models.sixdof,
afsmc.params.sixdof, afsmc.control.heading) against the facts and traces of
tests/data/parity/ (README there): derived numbers to the printed digits, the level trim,
parity of the five traces (NRMSE), the heading autopilot in the loop, bad files refused, the
compiled right-hand side equal to plain Python."""
import json
import math
from pathlib import Path

import numba
import numpy as np
import pytest

import afsmc.params
from afsmc.control.heading import (HeadingAutopilot, HeadingParams, heading_init, heading_step,
                                   ssa)
from afsmc.errors import InputError
from afsmc.models.sixdof import (DELTA_R, DELTA_S, N_RPM, N_STATE6, PHI, PSI, R, SixDofModel,
                                 sixdof_coefficients, sixdof_rhs, sixdof_rk4_step, sixdof_trim)
from afsmc.params.sixdof import SIXDOF_COEFFICIENTS, _SCHEMA, SixDofParams, load_sixdof_params

DATA = Path(__file__).parent / "data" / "parity"
CASES = json.loads((DATA / "cases.json").read_text())
PARAMS = load_sixdof_params("remus100_fossen")
COEF = sixdof_coefficients(PARAMS)
COLUMNS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r", "delta_r",
           "delta_s", "n_rpm")
H = 0.005
#: Channels each trace drives (NRMSE <= 1 %); the others with a non-zero range: <= 10 %.
DRIVEN = {"openloop_stern_step": ("z", "theta", "w", "q"),
          "openloop_rudder_step": ("psi", "r", "v", "phi"),
          "openloop_rpm_step": ("u",),
          "closedloop_depth_autopilot": ("z", "theta"),
          "closedloop_heading_turn": ("psi", "r", "v", "phi")}
#: The achieved figures, printed at the end of each parity test (run with -s to see them).
ACHIEVED: dict[str, dict[str, float]] = {}


def _load(name):
    return np.loadtxt(DATA / f"{name}.csv.gz", delimiter=",", skiprows=1)


def _nrmse(a, b):
    rng = float(b.max() - b.min())
    return float(np.sqrt(np.mean((a - b) ** 2)) / rng) if rng > 0 else None


def _printed(value, text):
    """``value`` equals the printed number ``text`` to its last digit (half a unit)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    assert abs(value - float(text)) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9), (value, text)


# --- derived numbers (remus100_fossen_parameters.md, s.2-s.7) ------------------------------

def test_derived_numbers_match_the_printed_tables():
    p = PARAMS
    for value, text in [
            (p.a, "0.8"), (p.b, "0.095"), (p.S, "0.2128"), (p.mass, "31.02938"),
            (p.I_x, "0.1120161"), (p.I_y, "4.027769"), (p.I_z, "4.027769"),
            (p.weight, "304.3983"), (p.buoyancy, "304.3983"), (p.z_g * p.weight, "6.087965"),
            (p.e, "0.9929242"), (p.alpha0, "0.05264848"), (p.beta0, "0.9736758"),
            (p.k1, "0.02703594"), (p.k2, "0.9487019"), (p.k_prime, "0.8506471"),
            (p.omega_roll, "6.206727"), (p.omega_pitch, "0.9029854"),
            (p.AR, "0.1696429"), (p.CL_alpha, "0.2659968"), (p.CD0, "0.05595962"),
            (p.Cd_2D, "1.197729"), (p.Z_uuds, "-4.77603"), (p.M_uuds, "-3.820824"),
            (p.Y_uudr, "-3.41145"), (p.N_uudr, "2.72916"), (p.J_max, "0.6632"),
            (-0.5 * p.rho * p.S * p.CD0, "-6.10891"),
            (-0.5 * p.rho * p.S * (p.CL_alpha + p.CD0), "-35.1468")]:
        _printed(value, text)
    M_RB, M_A, M = p.M_RB, p.M_A, p.M
    for (i, j), text in {(0, 0): "31.02938", (1, 1): "31.02938", (2, 2): "31.02938",
                         (3, 3): "0.1244278", (4, 4): "4.040181", (5, 5): "4.027769",
                         (0, 4): "0.6205877", (4, 0): "0.6205877", (1, 3): "-0.6205877",
                         (3, 1): "-0.6205877"}.items():
        _printed(M_RB[i, j], text)
    assert np.count_nonzero(M_RB) == 10
    for value, text in zip(np.diag(M_A), ("0.8389086", "29.43764", "29.43764", "0.03360482",
                                          "3.426210", "3.426210")):
        _printed(value, text)
    for value, text in zip(np.diag(M), ("31.86829", "60.46702", "60.46702", "0.1580327",
                                        "7.466391", "7.453979")):
        _printed(value, text)
    _printed(M[0, 4], "0.6205877")
    _printed(M[1, 3], "-0.6205877")
    for value, text in zip(p.D_linear, ("1.593415", "3.023351", "3.023351", "0.5885194",
                                        "10.78727", "7.453979")):
        _printed(value, text)
    _printed(p.D_linear[0] * math.exp(-3 * 1.5), "0.01770")
    # cross-flow: pure sway and pure yaw coefficients, 21 strips of weight L/20
    xk = -p.length / 2 + np.arange(21) * p.length / 20
    K = -0.5 * p.rho * p.diameter * p.Cd_2D
    _printed(K * 21 * p.length / 20, "-196.128")
    _printed(K * np.sum(np.abs(xk) ** 3) * p.length / 20, "-28.9298")


# --- trim -----------------------------------------------------------------------------------

@pytest.mark.parametrize("U, n_rpm, phi", [(1.5, 896.2432764490, 0.00614528700596),
                                           (2.0, 1194.4615403352, 0.010909115)])
def test_level_trim(U, n_rpm, phi):
    trim = sixdof_trim(PARAMS, U)
    assert abs(trim.n_rpm - n_rpm) < 1e-10
    assert abs(trim.phi - phi) < (5e-15 if U == 1.5 else 5e-10)
    assert trim.residual < 1e-12
    dx = np.zeros(N_STATE6)
    sixdof_rhs(trim.state, 0.0, 0.0, trim.n_rpm, COEF, 0, 0.0, 0.0, 0.0, dx)
    assert np.max(np.abs(dx[6:])) < 1e-12
    assert dx[0] == pytest.approx(U, abs=1e-12)


def test_trim_matches_cases_json():
    for key, U in (("u_1.5", 1.5), ("u_2.0", 2.0)):
        ref = CASES["trim"][key]
        trim = sixdof_trim(PARAMS, U)
        assert trim.n_rpm == pytest.approx(ref["n_rpm"], rel=1e-13)
        assert trim.phi == pytest.approx(ref["phi_rad"], rel=1e-11)
    # remus100_fossen_parameters.md s.10: 1492.9676 rpm at 2.5 m/s
    assert abs(sixdof_trim(PARAMS, 2.5).n_rpm - 1492.9676) < 5e-5


def test_trim_refuses_a_speed_beyond_the_propeller():
    with pytest.raises(InputError, match="n_max"):
        sixdof_trim(PARAMS, 3.0)
    with pytest.raises(InputError):
        sixdof_trim(PARAMS, -1.0)


# --- parity ---------------------------------------------------------------------------------

@numba.njit(cache=False)
def _replay(x0, cmds, steps_per_cmd, n_cmd_col, nsteps, every, c, out):
    """RK4 at H from x0, command row k // steps_per_cmd held; a row of ``out`` every
    ``every`` steps."""
    x = x0.copy()
    k1, k2, k3, k4, xs = (np.zeros(15), np.zeros(15), np.zeros(15), np.zeros(15),
                          np.zeros(15))
    out[0, :] = x
    for k in range(nsteps):
        j = k // steps_per_cmd
        sixdof_rk4_step(x, cmds[j, 0], cmds[j, 1], cmds[j, n_cmd_col], 0.005, c, 0,
                        k1, k2, k3, k4, xs)
        if (k + 1) % every == 0:
            out[(k + 1) // every, :] = x


@numba.njit(cache=False)
def _fly_heading(x0, psi_ref, ds_cmd, n_cmd, hp, c, out, log):
    """The heading autopilot every 0.02 s (4 plant steps) on the plant, the stern plane's
    commands replayed; log: [delta_r_cmd, psi_d, r_d] used in each call."""
    x = x0.copy()
    st = np.zeros(4)
    k1, k2, k3, k4, xs = (np.zeros(15), np.zeros(15), np.zeros(15), np.zeros(15),
                          np.zeros(15))
    out[0, :] = x
    for j in range(ds_cmd.shape[0] - 1):
        log[j, 1] = st[0]
        log[j, 2] = st[1]
        dr = heading_step(hp, x[5], x[11], psi_ref[j], 0.02, st)
        log[j, 0] = dr
        for i in range(4):
            sixdof_rk4_step(x, dr, ds_cmd[j], n_cmd, 0.005, c, 0, k1, k2, k3, k4, xs)
            k = 4 * j + i + 1
            if k % 10 == 0:
                out[k // 10, :] = x


@pytest.mark.parametrize("case", list(DRIVEN))
def test_parity_with_the_reference_traces(case):
    trace = _load(case)
    info = CASES["cases"][case]
    if "autopilot_log" in info:
        ap = _load(info["autopilot_log"][:-4])
        cmds = np.column_stack([ap[:, 1], ap[:, 2], np.full(len(ap), trace[0, 18])])
        per = 4
        assert np.allclose(ap[::5, 1:3], trace[::2, 16:18], atol=1e-11)   # shared instants
    else:
        cmds = np.ascontiguousarray(trace[:, 16:19])
        per = 10
    out = np.zeros((len(trace), N_STATE6))
    _replay(trace[0, 1:16].copy(), cmds, per, 2, (len(trace) - 1) * 10, 10, COEF, out)
    figures = {}
    for i, name in enumerate(COLUMNS):
        e = _nrmse(out[:, i], trace[:, 1 + i])
        if e is not None:
            figures[name] = e
    ACHIEVED[case] = figures
    print(f"\n{case}: " + ", ".join(f"{k} {v:.1e}" for k, v in figures.items()))
    for name, e in figures.items():
        limit = 0.01 if name in DRIVEN[case] else 0.10
        assert e <= limit, (case, name, e)
    assert all(name in figures for name in DRIVEN[case])


def test_heading_autopilot_in_the_loop():
    trace = _load("closedloop_heading_turn")
    ap = _load("closedloop_heading_turn_autopilot")
    out = np.zeros((len(trace), N_STATE6))
    log = np.zeros((len(ap), 3))
    _fly_heading(trace[0, 1:16].copy(), np.ascontiguousarray(ap[:, 6]),
                 np.ascontiguousarray(ap[:, 2]), trace[0, 18], HeadingParams(), COEF, out, log)
    m = len(ap) - 1
    figures = {"psi": _nrmse(out[:, PSI], trace[:, 1 + PSI]),
               "r": _nrmse(out[:, R], trace[:, 1 + R]),
               "delta_r": _nrmse(out[:, DELTA_R], trace[:, 1 + DELTA_R]),
               "delta_r_cmd": _nrmse(log[:m, 0], ap[:m, 1]),
               "psi_d": _nrmse(log[:m, 1], ap[:m, 7]),
               "r_d": _nrmse(log[:m, 2], ap[:m, 8])}
    print("\nheading autopilot in the loop: "
          + ", ".join(f"{k} {v:.1e}" for k, v in figures.items()))
    assert all(e <= 0.01 for e in figures.values()), figures


def test_heading_noun_and_ssa():
    ap = HeadingAutopilot()
    s0 = ap.init()
    delta, s1 = ap.step(s0, 0.0, 0.0, math.pi / 2, 0.02)
    assert np.all(s0 == 0) and delta == 0.0
    assert s1[2] == pytest.approx(0.02 * 0.1 ** 3 * math.pi / 2)    # a_d += h j_d
    st = heading_init()
    assert heading_step(HeadingParams(), 0.0, 0.0, math.pi / 2, 0.02, st) == 0.0
    assert np.array_equal(st, s1)
    assert ssa(math.pi) == pytest.approx(-math.pi) and ssa(3 * math.pi / 2) == pytest.approx(
        -math.pi / 2) and ssa(-0.3) == pytest.approx(-0.3)
    # the reference yaw rate is clamped at r_max
    st = np.array([0.0, 0.0, 1.0, 0.0])
    heading_step(HeadingParams(), 0.0, 0.0, 0.0, 1.0, st)
    assert st[1] == pytest.approx(math.radians(5.0))
    with pytest.raises(InputError, match="K_nomoto"):
        HeadingAutopilot(HeadingParams(K_nomoto=float("nan")))


# --- parameter files --------------------------------------------------------------------------

def _file(tmp_path, table=None, key=None, value=None, extra=""):
    text = (Path(afsmc.params.__file__).parent / "data" / "sixdof"
            / "remus100_fossen.toml").read_text()
    if table is not None:
        lines, inside = [], None
        for line in text.splitlines():
            if line.startswith("["):
                inside = line.strip("[]")
            if inside == table and line.split("=")[0].strip() == key:
                line = f"{key} = {value}"
            lines.append(line)
        text = "\n".join(lines)
    path = tmp_path / "bad.toml"
    path.write_text(text + extra)
    return path


@pytest.mark.parametrize("table, key, value", [("hull", "length", "-1.6"),
                                               ("environment", "rho", "nan"),
                                               ("propeller", "D_p", "inf"),
                                               ("propeller", "t_d", "1.0"),
                                               ("damping", "T_yaw", "0.0"),
                                               ("hull", "z_g", "-0.01")])
def test_bad_parameter_file_names_the_key(tmp_path, table, key, value):
    with pytest.raises(InputError) as info:
        load_sixdof_params(_file(tmp_path, table, key, value))
    assert info.value.key == f"{table}.{key}" and "bad.toml" in info.value.source
    assert info.value.found in (value, repr(float(value)))


def test_unknown_and_missing_keys_are_refused(tmp_path):
    with pytest.raises(InputError) as info:
        load_sixdof_params(_file(tmp_path, extra="\n[fins2]\nx = 1.0\n"))
    assert info.value.key == "fins2"
    text = _file(tmp_path).read_text().replace("[fins]\n", "[fins]\nCL_delta_x = 0.5\n")
    (tmp_path / "u.toml").write_text(text)
    with pytest.raises(InputError) as info:
        load_sixdof_params(tmp_path / "u.toml")
    assert info.value.key == "fins.CL_delta_x"
    text = _file(tmp_path).read_text().replace('\nn_max = "PVS', '\nn_maxx = "PVS')
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(InputError) as info:
        load_sixdof_params(tmp_path / "s.toml")
    assert info.value.key == "sources.n_maxx"
    text = _file(tmp_path).read_text().replace("\nK_T0 = 0.4566", "\n")
    (tmp_path / "m.toml").write_text(text)
    with pytest.raises(InputError) as info:
        load_sixdof_params(tmp_path / "m.toml")
    assert info.value.key == "propeller.K_T0" and "missing" in info.value.found
    with pytest.raises(InputError) as info:
        load_sixdof_params("no_such_set")
    assert info.value.key == "<file>"


def test_every_coefficient_has_a_source_and_replace_validates():
    assert set(PARAMS.sources) == set(SIXDOF_COEFFICIENTS)
    assert set(SIXDOF_COEFFICIENTS) == {k for ks in _SCHEMA.values() for k in ks}
    assert all("parameters.md" in s for s in PARAMS.sources.values())
    with pytest.raises(InputError) as info:
        PARAMS.replace(rho=-1.0)
    assert info.value.key == "environment.rho" and info.value.source == "<argument>"
    assert PARAMS.replace(rho=1000.0).mass < PARAMS.mass
    assert isinstance(hash(PARAMS), int) and PARAMS == load_sixdof_params("remus100_fossen")
    with pytest.raises(InputError):
        SixDofModel("remus100_fossen")


# --- the compiled right-hand side -----------------------------------------------------------

def test_compiled_rhs_equals_plain_python():
    rng = np.random.default_rng(6)
    model = SixDofModel(PARAMS)
    assert SixDofModel.DEPTH_BELOW_SURFACE is True
    for n_sign in (1.0, -1.0):
        x = rng.normal(size=N_STATE6) * np.array([5, 5, 5, 0.3, 0.3, 2, 0.3, 0.2, 0.2, 0.2,
                                                  0.2, 0.2, 0.1, 0.1, 100])
        x[6] += 1.5
        x[N_RPM] += n_sign * 900.0
        x[DELTA_S] = 0.4                     # beyond the limit: clipped on the hull
        args = (0.05, 0.5, n_sign * 1000.0, COEF, 0, 3.0, -2.0, 0.1)
        a, b = np.zeros(N_STATE6), np.zeros(N_STATE6)
        sixdof_rhs(x, *args, a)
        sixdof_rhs.py_func(x, *args, b)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
        assert np.allclose(model.rhs(x, *args[:3], *args[5:]), a, rtol=0, atol=0)
        assert a[DELTA_S] == 0.0              # at the limit, pushed outward: held


def test_rhs_allocates_nothing():
    """Fresh builds (numba keeps no machine code of a build loaded from its disk cache): the
    right-hand side and the RK4 step compile without reference counting, as the kernel will
    build them, their machine code allocates nothing, and they compute what the package's
    builds do."""
    from afsmc.jit import nrt_option_supported
    options = {"_nrt": False} if nrt_option_supported() else {}
    x = sixdof_trim(PARAMS, 1.5).state.copy()
    x[[6, 7, 11, DELTA_R]] += (0.1, 0.05, 0.02, 0.03)
    for fn, args in ((sixdof_rhs, (x, 0.05, 0.02, 900.0, COEF, 0, 1.0, -1.0, 0.1,
                                   np.zeros(N_STATE6))),
                     (sixdof_rk4_step, (x.copy(), 0.05, 0.02, 900.0, H, COEF, 0,
                                        *[np.zeros(N_STATE6) for _ in range(5)]))):
        fresh = numba.njit(cache=False, **options)(fn.py_func)
        fresh(*args)
        ir = "".join(fresh.inspect_llvm().values())
        assert "NRT_MemInfo_alloc" not in ir and "NRT_Allocate" not in ir, fn
        out = args[-1] if fn is sixdof_rhs else args[0]
        ref_args = [a.copy() if isinstance(a, np.ndarray) and a is not COEF else a
                    for a in args]
        ref_args[-1 if fn is sixdof_rhs else 0] = (np.zeros(N_STATE6) if fn is sixdof_rhs
                                                   else x.copy())
        fn(*ref_args)
        assert np.array_equal(out, ref_args[-1 if fn is sixdof_rhs else 0])


def test_actuators_stop_at_their_limits():
    x = sixdof_trim(PARAMS, 1.5).state.copy()
    k = [np.zeros(N_STATE6) for _ in range(5)]
    for _ in range(200):
        sixdof_rk4_step(x, 1.0, -1.0, 5000.0, H, COEF, 0, *k)
    assert abs(x[DELTA_R]) <= PARAMS.delta_max * (1 + 1e-12) + 1e-12
    assert x[DELTA_R] == pytest.approx(PARAMS.delta_max)
    assert x[DELTA_S] == pytest.approx(-PARAMS.delta_max)
    assert x[N_RPM] == pytest.approx(PARAMS.n_max)
    assert isinstance(PARAMS, SixDofParams) and x[PHI] != 0.0



def test_cross_flow_closed_form_equals_the_strip_sum():
    """Where v + x_k r has one sign on every strip, the 21 strips are summed in closed form
    (sum x_k = sum x_k^3 = 0 on the symmetric stations); the sums must equal the strips summed
    one by one, on both sides of |v| = |r| L/2 and at its edge."""
    from afsmc.models import sixdof as S6
    p = load_sixdof_params("remus100_fossen")
    c = S6.sixdof_coefficients(p)
    half = p.length / 2
    xk = -half + (p.length / 20) * np.arange(21)
    rng = np.random.default_rng(3)
    cases = [(0.1, 0.04), (-0.1, 0.04), (0.01, -0.3), (0.0, 0.0), (0.08, 0.1), (0.0, 0.2),
             (half * 0.05, 0.05), (-half * 0.05, 0.05)]
    cases += [tuple(rng.normal(0, 0.1, 2)) for _ in range(40)]
    for v, r in cases:
        a = v + xk * r
        want = (np.sum(np.abs(a) * a), np.sum(xk * np.abs(a) * a))
        for f in (S6.cross_flow_sums, S6.cross_flow_sums.py_func):
            got = f(v, r, c, 0)
            assert got == pytest.approx(want, rel=1e-12, abs=1e-15), (v, r)
