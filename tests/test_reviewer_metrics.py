"""The metrics a reviewer asks for (issue 34, item 5): peak depth error, least and greatest
depth, pitch RMS, in the kernel's online metrics, `compare` and campaigns; a zero-size step
is "no step"; a windowed metric names its window; `simulate` prints null as n/a. Expected
values are recomputed from the run's own log (every sample logged)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from afsmc.analysis.compare import build_controllers, run_comparison, write_comparison
from afsmc.cli import main
from afsmc.scenario import Scenario


@pytest.fixture(scope="module")
def hold():
    sc = Scenario.load("sea_state_hold")
    return sc, sc.run()


def test_online_peak_error_and_depth_range_are_the_logs(hold):
    sc, res = hold
    ser, m = res.series(0), res.scenario_metrics(0)
    # 8 -> 10 m behind a rate-limited reference: the error stays well below the step
    assert 0.2 < m["peak_depth_error"] == np.max(np.abs(ser["z_ref"] - ser["z"])) < 2.0
    assert m["max_depth"] == ser["z"].max() > 9.9 and m["min_depth"] == ser["z"].min()


def test_pitch_rms_is_the_rms_of_the_logged_pitch(hold):
    from afsmc.sim.online_metrics import pitch_rms
    sc, res = hold
    ser, m = res.series(0), res.scenario_metrics(0)
    dt = sc.spec.dt
    assert pitch_rms(m, sc.spec.duration) == pytest.approx(
        math.sqrt(np.sum(ser["theta"][1:] ** 2) * dt / sc.spec.duration), rel=1e-12)
    assert pitch_rms(m, sc.spec.duration) == pytest.approx(
        math.sqrt(np.mean(ser["theta"] ** 2)), rel=0.02)    # the sample RMS, within 2 %


def test_compare_names_the_window_and_says_no_step(tmp_path):
    sc = Scenario.load("seabed_following")                 # no depth steps: seabed mission
    raw = sc.spec.model_dump(exclude_none=True)
    raw.update(duration=20.0, mission={"type": "steps", "times": [0.0, 10.0],
                                       "depths": [17.0, 18.0]}, window=[5.0, 20.0])
    from importlib.resources import files
    s2 = Scenario.from_dict(raw, files("afsmc") / "scenarios", "steps")
    rows = run_comparison(s2, build_controllers(s2, ["pid"]))
    write_comparison(s2, rows, tmp_path)
    md = (tmp_path / "comparison.md").read_text()
    assert "Over the window [5, 20] s: rms_depth_error" in md
    assert "no step" in md                     # the first step, 17 m -> 17 m, has no size
    row = rows[0].metrics
    assert row["peak_depth_error"] > 0.9 and row["max_depth"] > 17.9 and row["pitch_rms"] > 0


def test_simulate_prints_null_as_n_a(tmp_path, capsys):
    assert main(["simulate", "seabed_following", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "settling_time = n/a (no step)" in out and "overshoot_pct = n/a (no step)" in out
    assert "inf" not in out.split("wrote:")[0]


def test_surface_clearance_is_the_least_depth_less_the_hull_radius_or_not_applicable(hold):
    from afsmc.analysis.metrics import run_metrics
    from afsmc.sim.options import REMUS100_HULL_RADIUS
    sc, res = hold
    m, notes = run_metrics(res, 0)
    assert m["surface_clearance"] == m["min_depth"] - REMUS100_HULL_RADIUS > 7.0
    paper = Scenario.load("paper_case2_afsmc_uncertain")          # surface = false
    m2, notes2 = run_metrics(paper.run(), 0)
    assert m2["surface_clearance"] is None and "no surface" in notes2["surface_clearance"]
