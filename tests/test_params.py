"""Parameter files: shipped sets load; bad files are refused naming file, key, expected, found."""
import math

import pytest

from afsmc.errors import InputError
from afsmc.params import available_parameter_sets, load_vehicle_params
from afsmc.params.vehicle import _SCHEMA

GOOD = load_vehicle_params("chen2019")


def test_shipped_sets():
    assert {"chen2019", "prestero2001"} <= set(available_parameter_sets())
    p = load_vehicle_params("prestero2001")
    # Prestero (2001) values quoted in the foundation issue
    assert (p.Z_uu_ds, p.M_uu_ds, p.z_G, p.weight, p.buoyancy, p.I_yy) == (
        -9.64, -6.15, 0.0196, 299.0, 306.0, 3.45)
    assert (p.Z_ww, p.M_ww, p.Z_qq) == (-131.0, 3.18, -0.632)
    c = load_vehicle_params("chen2019")
    assert (c.Z_uu_ds, c.M_uu_ds, c.M_qdot, c.mass) == (-6.15, -6.15, -4.88, 30.48)


def _write(tmp_path, mutate):
    lines = ["schema_version = 1", 'name = "t"', 'source = "test"']
    for table, keys in _SCHEMA.items():
        lines.append(f"[{table}]")
        for key in keys:
            value = getattr(GOOD, key)
            new = mutate(table, key, value)
            if new is not None:
                lines.append(f"{key} = {new}")
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines))
    return path


def _refused(path):
    with pytest.raises(InputError) as info:
        load_vehicle_params(path)
    return info.value


def test_good_file_round_trip(tmp_path):
    p = load_vehicle_params(_write(tmp_path, lambda t, k, v: repr(v)))
    assert p.Z_uw == GOOD.Z_uw and p.name == "t"


def test_missing_key(tmp_path):
    err = _refused(_write(tmp_path, lambda t, k, v: None if k == "I_yy" else repr(v)))
    assert err.key == "rigid_body.I_yy" and "missing" in err.found
    assert "bad.toml" in str(err) and "expected" in str(err)


def test_non_finite_value(tmp_path):
    err = _refused(_write(tmp_path, lambda t, k, v: "nan" if k == "Z_uw" else repr(v)))
    assert err.key == "linear_damping.Z_uw" and err.found == "nan"


def test_unphysical_value(tmp_path):
    err = _refused(_write(tmp_path, lambda t, k, v: "-30.0" if k == "mass" else repr(v)))
    assert err.key == "rigid_body.mass" and "> 0" in err.expected and err.found == "-30.0"
    err = _refused(_write(tmp_path, lambda t, k, v: "35.5" if k == "Z_wdot" else repr(v)))
    assert err.key == "added_mass.Z_wdot" and "<= 0" in err.expected


def test_wrong_type(tmp_path):
    err = _refused(_write(tmp_path, lambda t, k, v: '"heavy"' if k == "weight" else repr(v)))
    assert err.key == "rigid_body.weight" and err.found == "'heavy'"


def test_singular_R(tmp_path):
    # det R = (m - Z_wdot)(I_yy - M_qdot) - Z_qdot M_wdot = 0 when M_wdot = (m - Z_wdot)(I_yy - M_qdot)/Z_qdot
    m_wdot = (GOOD.mass - GOOD.Z_wdot) * (GOOD.I_yy - GOOD.M_qdot) / GOOD.Z_qdot
    err = _refused(_write(tmp_path, lambda t, k, v: repr(m_wdot) if k == "M_wdot" else repr(v)))
    assert "R" in err.key and "singular" in err.found


def test_unknown_key_and_bad_toml_and_missing_file(tmp_path):
    path = _write(tmp_path, lambda t, k, v: repr(v))
    path.write_text(path.read_text() + "\nZ_extra = 1.0\n")
    err = _refused(path)
    assert err.key == "fins.Z_extra" and "unknown" in err.found
    path.write_text("mass = = 3")
    assert "TOML" in _refused(path).expected
    err = _refused(tmp_path / "nope.toml")
    assert "nope.toml" in str(err) and "no such" in err.found


def test_replace_validates():
    assert GOOD.replace(mass=31.0, weight=31.0 * 9.81).mass == 31.0
    with pytest.raises(InputError):
        GOOD.replace(I_yy=math.inf)
    with pytest.raises(InputError, match="rigid_body.weight"):      # W = m g
        GOOD.replace(mass=31.0)
    with pytest.raises(InputError, match="Z_uu_ds"):                 # no fin authority
        GOOD.replace(Z_uu_ds=0.0, M_uu_ds=0.0)
    with pytest.raises(InputError, match="magnitude"):
        GOOD.replace(M_qq=-1e300)
    with pytest.raises(InputError, match="name"):
        GOOD.replace(name=5)
