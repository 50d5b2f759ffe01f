"""``afsmc compare``: one scenario, several controllers, the same noise; its files."""
import csv
import json

import numpy as np
import pytest

from afsmc.analysis.compare import build_controllers, run_comparison
from afsmc.cli import main
from afsmc.scenario import Scenario

SHORT = """schema_version = 1
name = "short_noisy_step"
duration = 8.0
seed = 11

[plant]
model = "nonlinear"
parameters = "prestero2001"
initial = { z = 6.0 }

[controller]
type = "afsmc"
transform = "qr"
integral_action = true
poles = [-0.5, -0.6, -0.7, -0.8]
period = 0.01
anti_windup = true

[controller.afsmc]
k3 = 0.5

[controllers.pid]
preset = "tuned"

[fins]
max_deg = 15.0
rate_deg_s = 30.0

[sensors]
z = { noise_std = 0.02 }
theta = { noise_std = 0.003 }

[mission]
type = "steps"
times = [0.0, 4.0]
depths = [5.0, 5.5]
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("cmp") / "short.toml"
    f.write_text(SHORT)
    return f


def test_every_controller_sees_the_same_noise(scenario_file):
    sc = Scenario.load(scenario_file)
    rows = run_comparison(sc, build_controllers(sc, ["afsmc", "pid", "lqi"]))
    noise = [r.result.series(0)["z_meas"] - r.result.series(0)["z"] for r in rows]
    assert np.abs(noise[0]).max() > 0.01                          # there is noise
    for other in noise[1:]:                    # common random numbers ((z + n) - z: rounding)
        assert np.abs(other - noise[0]).max() < 1e-12
    assert [r.gains_from for r in rows] == ["[controller]", "[controllers.pid] on preset tuned",
                                            "preset"]
    for r in rows:
        assert len(r.metrics["settling_time"]) == 2               # two mission steps
        assert (r.metrics["E_s"] is None) == (r.name != "afsmc")  # only the AFSMC has an s


def test_compare_writes_its_files(scenario_file, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", str(scenario_file), "--controllers", "afsmc,pid,lqi",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "pid" in text and "[controllers.pid]" in text
    names = {p.name for p in out.iterdir()}
    assert {"comparison.csv", "comparison.json", "comparison.md", "overlay.png",
            "metrics.png"} <= names
    with (out / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == ["afsmc", "pid", "lqi"]
    assert rows[1]["E_s"] == "" and float(rows[0]["E_s"]) >= 0     # n/a: empty cell
    record = json.loads((out / "comparison.json").read_text(),
                        parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert record["seed"] == 11 and len(record["controllers"]) == 3
    assert record["controllers"][1]["gains"]["type"] == "pid"
    assert "E_s" in record["controllers"][1]["notes"]
    md = (out / "comparison.md").read_text()
    assert md.count("\n| ") == 4                                  # header + 3 rows


@pytest.mark.parametrize("arg, message", [("afsmc,nope", "names from"),
                                          ("afsmc,afsmc", "each controller once"),
                                          (",", "comma-separated")])
def test_bad_controller_lists_are_refused_before_anything_is_written(scenario_file, tmp_path,
                                                                     capsys, arg, message):
    out = tmp_path / "never"
    assert main(["compare", str(scenario_file), "--controllers", arg, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_compare_over_seeds_pools_with_intervals_and_pairs(scenario_file, tmp_path, capsys):
    """--seeds N: per-seed rows (seed k re-runs alone with the file's seed set to it), the
    median over the seeds with an interval, paired comparisons over the seeds."""
    import csv as _csv
    out = tmp_path / "seeds"
    assert main(["compare", str(scenario_file), "--controllers", "afsmc,pid", "--seeds", "11",
                 "--out", str(out)]) == 0
    assert "seeds 11..21" in capsys.readouterr().out
    rows = list(_csv.DictReader(open(out / "comparison.csv")))
    assert [int(r["seed"]) for r in rows] == [s for s in range(11, 22) for _ in range(2)]
    sc = Scenario.load(scenario_file)
    raw = sc.spec.model_dump(exclude_none=True)
    raw["seed"] = 17
    alone = Scenario.from_dict(raw, scenario_file.parent, "s17")
    ctrl = alone.controller_named("pid")[0]
    iae = alone.run(controller=ctrl, warn=False).scenario_metrics(0)["IAE"]
    row = next(r for r in rows if r["seed"] == "17" and r["controller"] == "pid")
    from afsmc.outputs import format_number
    assert row["IAE"] == format_number(iae)          # the same number, as the CSV writes it
    pooled = {(r["controller"], r["metric"]): r for r in _csv.DictReader(open(out /
                                                                             "pooled.csv"))}
    iaes = sorted(float(r["IAE"]) for r in rows if r["controller"] == "pid")
    med = pooled[("pid", "IAE")]
    assert float(med["value"]) == pytest.approx(float(np.median(iaes)), rel=1e-12)
    assert float(med["ci_low"]) <= float(med["value"]) <= float(med["ci_high"])
    paired = list(_csv.DictReader(open(out / "paired.csv")))
    assert {r["metric"] for r in paired} >= {"IAE", "rms_depth_error", "failed"}
    md = (out / "comparison.md").read_text()
    assert "over 11 seeds" in md and "## Paired comparisons" in md


def test_compare_refuses_a_bad_number_of_seeds(scenario_file, tmp_path, capsys):
    for bad in ("0", "1001"):
        assert main(["compare", str(scenario_file), "--seeds", bad, "--out",
                     str(tmp_path / bad)]) == 2
        assert "--seeds" in capsys.readouterr().err and not (tmp_path / bad).exists()


def test_compare_refuses_seeds_on_a_scenario_the_seed_does_not_change(tmp_path, capsys):
    """Without sensor noise or waves every seed flies the same run: N copies would pass for
    N independent replicates (tests 'significant' on identical data)."""
    assert main(["compare", "nonlinear_step_remedies", "--seeds", "5", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--seeds" in err and "every seed flies the same run" in err
    assert not (tmp_path / "o").exists()
