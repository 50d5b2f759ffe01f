"""Files of one scenario run: timeseries.csv (or .parquet), metrics.json, checks.json,
manifest.json, response.png."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..options import TIMESERIES_FORMATS
from ..outputs import format_number, write_json
from ..scenario import Scenario
from ..sim import SimResult
from ..sim.navigation import NAV_LOG_COLUMNS
from ..sim.simulate import load_offsets
from .evidence import checks_document, scenario_checks
from .plots import plot_navigation, plot_responses
from .provenance import run_manifest

CSV_CHUNK = 100_000
#: The plant's and the reference's columns; the controller's internals follow, by name.
TIMESERIES_COLUMNS = ("t", "z", "z_ref", "theta", "q", "w", "u_cmd", "u_fin", "x", "theta_ref",
                      "z_meas")


def write_timeseries_csv(path: Path, ser: dict, columns: tuple[str, ...]) -> Path:
    """The columns of ``ser`` as CSV, shortest round-trip numbers, written in chunks (a long
    log is never all Python floats at once).

    Parameters
    ----------
    path : Path
        The file to write.
    ser : dict
        Column name -> array (:meth:`afsmc.sim.SimResult.series`).
    columns : tuple of str
        The columns to write, in order.

    Returns
    -------
    Path
        ``path``.
    """
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        n = len(ser["t"])
        for lo in range(0, n, CSV_CHUNK):
            cols = np.column_stack([ser[c][lo:lo + CSV_CHUNK] for c in columns])
            w.writerows([format_number(v) for v in row] for row in cols.tolist())
    return path


def write_timeseries_parquet(path: Path, ser: dict, columns: tuple[str, ...]) -> Path:
    """The columns of ``ser`` as one Parquet table, in the log's number type (float64, or
    float32 for a scenario with ``log_dtype = "float32"``): about a third of the CSV's size
    for a long run, and read back bit for bit (pyarrow, pandas, polars, DuckDB).

    Parameters
    ----------
    path : Path
        The file to write.
    ser : dict
        Column name -> array (:meth:`afsmc.sim.SimResult.series`).
    columns : tuple of str
        The columns to write, in order.

    Returns
    -------
    Path
        ``path``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq
    pq.write_table(pa.table({c: ser[c] for c in columns}), path)
    return path


def write_run(scenario: Scenario, result: SimResult, out: Path,
              warnings: list[str] | None = None, timeseries: str = "csv") -> list[Path]:
    """timeseries.csv (or timeseries.parquet: ``timeseries`` of TIMESERIES_FORMATS),
    metrics.json (with the feasibility ``warnings``, default: the scenario's), checks.json
    (the design's checks, :mod:`afsmc.analysis.evidence`), manifest.json
    (:mod:`afsmc.analysis.provenance`), response.png and, for a run on an estimator,
    navigation.png (:func:`afsmc.analysis.plots.plot_navigation`) for scenario 0 of
    ``result``.

    Parameters
    ----------
    scenario : Scenario
        The scenario flown.
    result : SimResult
        Its run (scenario 0 is written).
    out : Path
        The output folder (created if missing).
    warnings : list of str, optional
        The feasibility warnings for metrics.json; default the scenario's.
    timeseries : str
        ``"csv"`` or ``"parquet"`` (``TIMESERIES_FORMATS``).

    Returns
    -------
    list of Path
        The time series, metrics.json, checks.json, manifest.json, response.png (and
        navigation.png).

    Raises
    ------
    ValueError
        For a ``timeseries`` format not in ``TIMESERIES_FORMATS``.
    """
    if timeseries not in TIMESERIES_FORMATS:
        raise ValueError(f"timeseries: expected one of {TIMESERIES_FORMATS}, found "
                         f"{timeseries!r}")
    out.mkdir(parents=True, exist_ok=True)
    ser = result.series(0)
    columns = tuple(c for c in TIMESERIES_COLUMNS + tuple(result.info_names) + NAV_LOG_COLUMNS
                    if c in ser)
    ts = (write_timeseries_csv(out / "timeseries.csv", ser, columns) if timeseries == "csv"
          else write_timeseries_parquet(out / "timeseries.parquet", ser, columns))
    metrics = result.scenario_metrics(0)
    info = {"scenario": scenario.spec.name, "status": result.status[0].name.lower(),
            "message": result.message(0),
            "t_diverged": float(result.t_diverged[0]),
            "window": list(result.window), "metrics": metrics,
            "warnings": scenario.feasibility_warnings() if warnings is None else warnings,
            "undefined": sorted(k for k, v in metrics.items() if not math.isfinite(v)),
            "units": "E_z m^2, E_u rad^2, E_s (units of s)^2, times s, overshoot %, u rad, "
                     "min_depth and min_clearance m",
            "notes": "null: not defined for this run (t_diverged: the run did not diverge, "
                     "lose tracking or touch the surface or the seabed; "
                     "settling_time: never inside the 2 % band; E_*: empty window; "
                     "min_clearance: no seabed)"}
    if scenario.spec.estimator.type != "none":
        info["estimator"] = scenario.estimator_settings()
        info["notes"] += ("; navigation metrics (docs/metrics.md): est_*, nees_mean and "
                          "trim_settle_time null without an estimate, a covariance or a "
                          "settled offset estimate")
    mj = write_json(out / "metrics.json", info)
    checks = write_json(out / "checks.json", checks_document([scenario_checks(
        scenario, [(scenario.spec.name, scenario.controller(), result)])]))
    manifest = write_json(out / "manifest.json",
                          run_manifest("simulate", [(scenario.spec.name, scenario)]))
    fig = plot_responses([(scenario.spec.name, result)], out / "response.png",
                         scenario.spec.description or scenario.spec.name)
    written = [ts, mj, checks, manifest, fig]
    if "z_hat" in ser:                       # an estimator: its internals against the truth
        truth = load_offsets(scenario.plant(), scenario.vehicle(), scenario.disturbance())[0]
        written.append(plot_navigation(result, out / "navigation.png",
                                       f"{scenario.spec.name}: the estimate "
                                       f"({scenario.spec.estimator.type}) against the truth",
                                       truth))
    return written
