"""The ``afsmc`` command: the paper job writes its artefacts; user mistakes give a message."""
import csv
import json
import subprocess
import sys
from importlib import resources

from afsmc.cli import main

TABLE_KEYS = {"case", "controller", "model", "E_z", "E_u", "E_s"}


def test_paper_writes_everything(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    for name in ("fig3.png", "fig4.png", "fig5.png", "fig6.png", "main_unit_surface.png",
                 "table3.csv", "table3.json", "design.json", "checks.json", "manifest.json",
                 "report.html"):
        assert (tmp_path / name).stat().st_size > 0, name
        assert name in printed
    rows = json.loads((tmp_path / "table3.json").read_text())
    assert [(r["case"], r["controller"], r["model"]) for r in rows] == [
        ("1", "smc", "nominal"), ("1", "smc", "uncertain"), ("2", "afsmc", "uncertain")]
    assert all(TABLE_KEYS <= set(r) for r in rows)
    assert rows[1]["paper_E_z"] == 0.0201 and rows[2]["paper_E_z"] == 7.9704e-06
    assert rows[2]["ratio_smc_over_afsmc_E_z"] > 100
    with (tmp_path / "table3.csv").open() as fh:
        assert TABLE_KEYS <= set(next(csv.DictReader(fh)))
    design = json.loads((tmp_path / "design.json").read_text())
    for key in ("U", "parameter_set", "A", "B", "M", "A11", "A12", "A21", "A22", "B2", "C1",
                "K", "L", "P", "sliding_poles"):
        assert key in design, key
    assert len(design["A"]) == 4 and len(design["sliding_poles"]) == 3
    assert all(len(p) == 2 and p[0] < 0 for p in design["sliding_poles"])


def test_bad_parameter_file_is_a_message_not_a_traceback(tmp_path):
    bad = tmp_path / "vehicle.toml"
    shipped = (resources.files("afsmc.params") / "data" / "chen2019.toml").read_text()
    bad.write_text(shipped.replace("mass = 30.48", "mass = -1"))
    scen = (resources.files("afsmc") / "scenarios" / "paper_case1_smc_nominal.toml").read_text()
    (tmp_path / "s.toml").write_text(scen.replace('"chen2019"', '"vehicle.toml"'))
    proc = subprocess.run([sys.executable, "-m", "afsmc.cli", "design", str(tmp_path / "s.toml")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "vehicle.toml" in proc.stderr and "rigid_body.mass" in proc.stderr
    assert "expected" in proc.stderr and "found" in proc.stderr
