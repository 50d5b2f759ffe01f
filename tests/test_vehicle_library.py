"""The vehicle library: every shipped set loads and states a source for every coefficient,
transcribed values match their sources, the prime-system rule, Fossen's open-loop eigenvalues
and the level-trim fin sign, the [sources] table's rules, and docs/vehicles.md up to date."""
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from afsmc.analysis.vehicles import VEHICLES, open_loop, vehicles_markdown
from afsmc.cli import main
from afsmc.design.trim import linearize, trim
from afsmc.errors import InputError
from afsmc.models import linear_model
from afsmc.params import VehicleParams, available_parameter_sets, load_vehicle_params
from afsmc.params.prime import prime_factor, prime_to_si
from afsmc.params.vehicle import CHANGED_BY_USER, COEFFICIENTS, NOT_STATED, Sources

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = available_parameter_sets()


def test_the_library_is_shipped():
    assert {"chen2019", "prestero2001", "prestero2001_sea", "remus100_fossen", "npsauv2",
            "dsrv"} <= set(SHIPPED)
    assert set(VEHICLES) <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_coefficient_states_its_source(name):
    p = load_vehicle_params(name)
    assert set(p.sources) == set(COEFFICIENTS)
    missing = [k for k, v in p.sources.items() if v == NOT_STATED or not v.strip()]
    assert not missing, f"{name}: no source for {missing}"
    assert p.notes.strip()


def test_prestero_values_and_the_sea_trial_set():
    p, sea = load_vehicle_params("prestero2001"), load_vehicle_params("prestero2001_sea")
    assert (p.Z_ww, p.M_qq, p.Z_uu_ds, p.M_uu_ds) == (-131.0, -188.0, -9.64, -6.15)
    assert (p.Z_w, p.M_q) == (0.0, 0.0)
    # Table 8.2: of its factors only M_q|q| (x12.5 of the theory -9.40) is vertical-plane
    assert sea.M_qq == pytest.approx(12.5 * -9.40)
    differ = [k for k in COEFFICIENTS if getattr(p, k) != getattr(sea, k)]
    assert differ == ["M_qq"]
    assert "Table 8.2" in sea.sources["M_qq"] and "Table C.2" in p.sources["Z_ww"]
    for text in ("-1310", "-9.40", "-117.5", "21.4", "Table C.10"):
        assert text in p.notes


def test_fossen_values():
    f = load_vehicle_params("remus100_fossen")
    assert (f.mass, f.z_G, f.weight, f.buoyancy) == (31.029385, 0.02, 304.39827, 304.39827)
    assert (f.Z_uu_ds, f.M_uu_ds, f.Z_w, f.M_q) == (-4.77603, -3.820824, -3.023351, -10.78727)
    assert (f.M_uw, f.Z_ww, f.M_qq, f.Z_qq, f.M_ww) == (0.0, 0.0, 0.0, 0.0, 0.0)
    # the spheroid: m = 4/3 pi rho a b^2, hull lift and drag -1/2 rho S (CL_alpha + CD_0)
    rho, L, D = 1026.0, 1.6, 0.19
    assert f.mass == pytest.approx(4 / 3 * math.pi * rho * (L / 2) * (D / 2) ** 2, rel=1e-7)
    S, AR = 0.7 * L * D, D * D / (0.7 * L * D)
    CLa = math.pi * AR / (1 + math.sqrt(1 + (AR / 2) ** 2))
    CD0 = 0.42 * math.pi * (D / 2) ** 2 / S
    assert f.Z_uw == pytest.approx(-0.5 * rho * S * (CLa + CD0), rel=1e-7)


def test_prime_system_by_hand():
    # NPS AUV II: Z'_w = -0.30, rho 1025, L 5.3: -0.30 * 0.5 * 1025 * 28.09 = -4318.8375
    assert prime_to_si("Z_uw", -0.30, 1025.0, 5.3) == pytest.approx(-4318.8375, rel=1e-12)
    n = load_vehicle_params("npsauv2")
    assert n.Z_uw == pytest.approx(-4318.8375, rel=1e-9)
    for name, prime in (("Z_wdot", -0.24), ("Z_qdot", -0.0068), ("M_qdot", -0.017),
                        ("Z_uq", -0.14), ("M_uw", 0.10), ("M_uq", -0.068),
                        ("Z_uu_ds", -0.073), ("M_uu_ds", -0.041)):
        assert getattr(n, name) == pytest.approx(prime_to_si(name, prime, 1025.0, 5.3),
                                                 rel=1e-7), name
    assert (n.weight, n.buoyancy, n.I_yy, n.z_G) == (53400.0, 53400.0, 13587.0, 0.061)
    d = load_vehicle_params("dsrv")
    assert d.mass == pytest.approx(0.036391 * prime_factor("mass", 1025.0, 5.0), rel=1e-7)
    assert d.Z_uu_ds > 0 > d.M_uu_ds          # MSS's signs, kept (the notes say why)
    assert d.z_G * d.weight == pytest.approx(0.156276 * 0.5 * 1025.0 * 5.0 ** 3, rel=1e-6)
    with pytest.raises(InputError):
        prime_factor("Z_ww", 1025.0, 5.0)


def _eigs(A):
    e = np.linalg.eigvals(A)
    return e[np.lexsort((e.imag, e.real))]


def test_fossen_open_loop_eigenvalues_at_1_5():
    f = load_vehicle_params("remus100_fossen")
    e = _eigs(linearize(f, trim(f, 1.5)).A)
    pair = e[np.abs(e.imag) > 1e-9]
    assert pair.real == pytest.approx([-0.7224] * 2, abs=5e-4)
    assert sorted(pair.imag) == pytest.approx([-0.5418, 0.5418], abs=5e-4)
    # eq. (4) (no restoring moment) is stable too, but has no oscillation
    e4 = _eigs(linear_model(f, 1.5).A)
    assert np.all(e4.real <= 1e-12) and np.all(np.abs(e4.imag) < 1e-12)


def test_prestero_open_loop_is_unstable_at_its_trim():
    p = load_vehicle_params("prestero2001")
    e = _eigs(linearize(p, trim(p, 1.5)).A)
    pair = e[np.abs(e.imag) > 1e-9]
    assert pair.real == pytest.approx([0.3848] * 2, abs=5e-4)
    assert sorted(pair.imag) == pytest.approx([-0.3773, 0.3773], abs=5e-4)


def test_level_trim_fin_sign_with_7_newtons_of_buoyancy():
    f = load_vehicle_params("remus100_fossen")
    assert trim(f, 1.5).fin == 0.0
    fb = f.replace(buoyancy=f.weight + 7.0)
    assert math.degrees(trim(fb, 1.5).fin) == pytest.approx(3.70, abs=0.01)
    p = load_vehicle_params("prestero2001")          # ships 7 N buoyant (306 - 299 N)
    assert math.degrees(trim(p, 1.5).fin) == pytest.approx(-9.13, abs=0.01)
    o = open_loop(f, 1.5)
    assert o.fin7_deg == pytest.approx(3.70, abs=0.01)


def test_sources_rules(tmp_path):
    text = (ROOT / "src/afsmc/params/data/chen2019.toml").read_text()
    bare = text.split("\n[sources]")[0]
    path = tmp_path / "bare.toml"
    path.write_text(bare)
    p = load_vehicle_params(path)
    assert set(p.sources.values()) == {NOT_STATED} and p.notes == ""
    path.write_text(bare + '\n[sources]\nZ_wwx = "typo"\n')
    with pytest.raises(InputError) as info:
        load_vehicle_params(path)
    assert info.value.key == "sources.Z_wwx" and "bare.toml" in str(info.value)
    path.write_text(bare + '\n[sources]\nZ_ww = 3\n')
    with pytest.raises(InputError) as info:
        load_vehicle_params(path)
    assert info.value.key == "sources.Z_ww"


def test_optional_damping_default_and_sign(tmp_path):
    text = (ROOT / "src/afsmc/params/data/chen2019.toml").read_text()
    path = tmp_path / "v.toml"
    path.write_text(text.replace("M_uq = -2.0 ", "M_uq = -2.0\nZ_w = -3.0\nM_q = -1.5 ", 1))
    p = load_vehicle_params(path)
    assert (p.Z_w, p.M_q) == (-3.0, -1.5)
    path.write_text(text.replace("M_uq = -2.0 ", "M_uq = -2.0\nZ_w = 1.0 ", 1))
    with pytest.raises(InputError) as info:
        load_vehicle_params(path)
    assert info.value.key == "linear_damping.Z_w"


def test_speed_independent_damping_enters_the_models():
    c = load_vehicle_params("chen2019")
    d = c.replace(Z_w=-3.0, M_q=-2.0)
    a0, a1 = linear_model(c, 1.5), linear_model(d, 1.5)
    assert a1.A_prime[0, 0] - a0.A_prime[0, 0] == pytest.approx(-3.0)
    assert a1.A_prime[1, 1] - a0.A_prime[1, 1] == pytest.approx(-2.0)
    d0 = d.replace(buoyancy=d.weight)
    lin = linearize(d0, trim(d0, 1.5))
    eq4 = linear_model(d0, 1.5)
    assert lin.A == pytest.approx(eq4.A, abs=1e-12)        # W = B, z_G = 0: the same model


def test_sources_are_read_only_and_replace_marks_changes():
    p = load_vehicle_params("prestero2001")
    with pytest.raises(TypeError):
        p.sources["Z_ww"] = "x"                    # noqa
    hash(p)
    q = p.replace(Z_ww=-1310.0, M_ww=p.M_ww)
    assert q.sources["Z_ww"] == CHANGED_BY_USER
    assert q.sources["M_ww"] == p.sources["M_ww"]           # same value: unchanged source
    assert q.sources["M_qq"] == p.sources["M_qq"]
    direct = VehicleParams(**{k: getattr(p, k) for k in COEFFICIENTS}, name="x", source="y",
                           sources={"Z_ww": "here"})
    assert isinstance(direct.sources, Sources) and direct.sources["Z_ww"] == "here"
    assert direct.sources["mass"] == NOT_STATED
    with pytest.raises(InputError):
        VehicleParams(**{k: getattr(p, k) for k in COEFFICIENTS}, name="x", source="y",
                      sources={"nope": "here"})


def test_vehicles_doc_is_up_to_date():
    doc = ROOT / "docs" / "vehicles.md"
    assert doc.read_text(encoding="utf-8") == vehicles_markdown(), (
        "docs/vehicles.md is out of date: run python tools/vehicles_doc.py")


def test_cli_params_list_and_show(capsys):
    assert main(["params", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(SHIPPED) and out[0].startswith("chen2019")
    assert main(["params", "show", "npsauv2"]) == 0
    out = capsys.readouterr().out
    assert "linear_damping.Z_uw" in out and "-4318.8375" in out and "kg/m" in out
    assert main(["params", "show", "remus100_fossen", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {r["name"]: r for r in doc["coefficients"]}
    assert set(rows) == set(COEFFICIENTS) and rows["M_q"]["value"] == -10.78727
    assert rows["M_q"]["unit"] == "kg m^2/(s rad)" and "D55" in rows["M_q"]["source"]


def test_cli_params_bad_input_is_a_message(tmp_path, capsys):
    assert main(["params", "show", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert "missing.toml" in err and "Traceback" not in err
    text = (ROOT / "src/afsmc/params/data/chen2019.toml").read_text()
    bad = tmp_path / "v.toml"
    bad.write_text(text.replace("[sources]", "[sources]\nmassx = \"typo\""))
    assert main(["params", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "sources.massx" in err and "v.toml" in err


@pytest.mark.parametrize("name", ["chen2019", "prestero2001"])
def test_sets_without_the_new_damping_keep_their_matrices_bit_for_bit(name):
    p = load_vehicle_params(name)
    U = 1.5
    old = np.array([[p.Z_uw * U, (p.Z_uq + p.mass) * U, 0.0, 0.0],
                    [p.M_uw * U, p.M_uq * U, 0.0, 0.0],
                    [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, -U, 0.0]])     # eq. (3) as before
    m = linear_model(p, U)
    assert np.array_equal(m.A_prime, old)
    T = np.eye(4)
    T[:2, :2] = p.R
    assert np.array_equal(m.A, np.linalg.solve(T, old))
