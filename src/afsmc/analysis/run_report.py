"""Files of one scenario run: timeseries.csv, metrics.json, response.png."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..scenario import Scenario
from ..sim import SimResult
from .plots import plot_responses

TIMESERIES_COLUMNS = ("t", "z", "z_ref", "theta", "q", "w", "s", "u_cmd", "u_fin", "x",
                      "theta_ref", "u_eq", "u_cr", "s_dot", "z_meas")


def write_run(scenario: Scenario, result: SimResult, out: Path) -> list[Path]:
    """timeseries.csv, metrics.json and response.png for scenario 0 of ``result``."""
    out.mkdir(parents=True, exist_ok=True)
    ser = result.series(0)
    ts = out / "timeseries.csv"
    with ts.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TIMESERIES_COLUMNS)
        cols = np.column_stack([ser[c] for c in TIMESERIES_COLUMNS])
        w.writerows(np.round(cols, 12).tolist())
    metrics = {k: (v if math.isfinite(v) else None) for k, v in result.scenario_metrics(0).items()}
    info = {"scenario": scenario.spec.name, "status": result.status[0].name.lower(),
            "message": result.message(0),
            "t_diverged": (float(result.t_diverged[0]) if math.isfinite(result.t_diverged[0])
                           else None),
            "window": list(result.window), "metrics": metrics,
            "units": "E_z m^2, E_u rad^2, E_s (units of s)^2, times s, overshoot %, u rad"}
    mj = out / "metrics.json"
    mj.write_text(json.dumps(info, indent=2))
    fig = plot_responses([(scenario.spec.name, result)], out / "response.png",
                         scenario.spec.description or scenario.spec.name)
    return [ts, mj, fig]
