"""What a logged run keeps: chosen columns, float32, decimation; the Parquet time series of
``afsmc simulate``."""
from __future__ import annotations

import numpy as np
import pytest

from afsmc.errors import InputError
from afsmc.sim import simulate
from afsmc.sim.closed_loop import L_NAV, LOG_COLUMNS


def _run(scenario, **kw):
    return simulate(scenario.design_model(), scenario.controller(),
                    scenario.initial_state(), 0.0, scenario.uncertainty(), t_end=5.0,
                    **kw)


@pytest.fixture(scope="module")
def full(scenario):
    return _run(scenario)


def test_default_log_keeps_every_column(full):
    # every column but the navigation layer's, which a run without navigation does not keep
    assert full.log.shape[2] == L_NAV and full.log.dtype == np.float64
    assert set(full.series(0)) == set(LOG_COLUMNS[:11]) | set(full.info_names)


def test_chosen_columns_are_the_same_numbers_in_less_memory(scenario, full):
    few = _run(scenario, log_columns=["z", "s", "u_fin"])
    assert list(few.series(0)) == ["t", "z", "s", "u_fin"]
    assert few.log.nbytes * L_NAV == full.log.nbytes * 4
    for name, values in few.series(0).items():
        assert np.array_equal(values, full.series(0)[name]), name
    for key in full.metrics:                      # the metrics do not depend on the log
        assert np.array_equal(few.metrics[key], full.metrics[key], equal_nan=True), key


def test_float32_log_is_the_float64_log_rounded_and_the_metrics_do_not_move(scenario, full):
    f32 = _run(scenario, log_dtype="float32", log_every=10)
    assert f32.log.dtype == np.float32
    ser, ref = f32.series(0), full.series(0)
    for name in ser:
        assert np.array_equal(ser[name], ref[name][::10].astype(np.float32)), name
    for key in full.metrics:
        assert np.array_equal(f32.metrics[key], full.metrics[key], equal_nan=True), key


@pytest.mark.parametrize("kw, key, found", [
    ({"log_columns": ["z", "depth"]}, "log_columns", "'depth'"),
    ({"log_columns": ["z", "z"]}, "log_columns", "['z', 'z']"),
    ({"log_columns": "z"}, "log_columns", "'z'"),
    ({"log_columns": 3}, "log_columns", "3"),
    ({"log_columns": ["z", 1.0]}, "log_columns", "1.0"),
    ({"log_dtype": "float16"}, "log_dtype", "'float16'"),
    ({"log_dtype": ["float32"]}, "log_dtype", "['float32']"),
])
def test_bad_log_options_are_refused_by_name(scenario, kw, key, found):
    with pytest.raises(InputError) as err:
        _run(scenario, **kw)
    assert err.value.key == key and found in str(err.value)


def test_simulate_writes_a_parquet_time_series_equal_to_the_run(tmp_path, scenario):
    """A scenario file with log_dtype = "float32", flown by ``afsmc simulate --timeseries
    parquet``: the table has the CSV's columns in float32 and equals the run's log."""
    import pyarrow.parquet as pq

    from afsmc.analysis.run_report import TIMESERIES_COLUMNS
    from afsmc.cli import main
    from afsmc.scenario import Scenario
    from afsmc.scenario.shipped import scenario_path
    text = scenario_path(scenario.source).read_text()
    text = text.replace("duration = 50.0", "duration = 5.0\nlog_dtype = \"float32\"")
    text = text.replace("window = [15.0, 50.0]", "window = [1.0, 5.0]")
    assert 'log_dtype = "float32"' in text and "window = [1.0, 5.0]" in text
    path = tmp_path / "short.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--timeseries", "parquet",
                 "--out", str(tmp_path / "run")]) == 0
    assert not (tmp_path / "run" / "timeseries.csv").exists()
    table = pq.read_table(tmp_path / "run" / "timeseries.parquet")
    sc = Scenario.load(str(path))
    result = sc.run(warn=False)
    ser = result.series(0)
    assert table.column_names == list(TIMESERIES_COLUMNS + result.info_names)
    for name in table.column_names:
        column = table.column(name).to_numpy()
        assert column.dtype == np.float32 and np.array_equal(column, ser[name]), name


def _short_file(tmp_path, scenario, extra: str):
    from afsmc.scenario.shipped import scenario_path
    text = scenario_path(scenario.source).read_text()
    text = text.replace("duration = 50.0", "duration = 5.0\n" + extra)
    text = text.replace("window = [15.0, 50.0]", "window = [1.0, 5.0]")
    assert extra in text and "window = [1.0, 5.0]" in text
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_log_columns_in_a_scenario_file_keep_those_and_what_the_figures_read(tmp_path,
                                                                              scenario):
    """``log_columns = ["z_meas"]`` on the paper's AFSMC case: the run keeps z_meas, the
    columns the figures, metrics and checks read (s among them) and nothing else; `afsmc
    simulate` writes them, equal to a full run's, and still draws its figure; "internals"
    adds the controller's own columns."""
    import csv

    from afsmc.cli import main
    from afsmc.scenario import Scenario
    path = _short_file(tmp_path, scenario, 'log_columns = ["z_meas"]')
    sc = Scenario.load(str(path))
    few, every = sc.run(warn=False), simulate(
        sc.plant(), sc.controller(), sc.initial_state(), 0.0, sc.uncertainty(),
        **sc.run_options())
    kept = ["t", "z", "z_ref", "theta", "u_cmd", "u_fin", "s", "z_meas"]
    assert list(few.series(0)) == kept and few.log.shape[2] == len(kept)
    for name in kept:
        assert np.array_equal(few.series(0)[name], every.series(0)[name]), name
    assert main(["simulate", str(path), "--out", str(tmp_path / "run")]) == 0
    with (tmp_path / "run" / "timeseries.csv").open() as fh:
        header = next(csv.reader(fh))
    assert header == ["t", "z", "z_ref", "theta", "u_cmd", "u_fin", "z_meas", "s"]
    assert (tmp_path / "run" / "response.png").stat().st_size > 10_000
    sc = Scenario.load(str(_short_file(tmp_path, scenario, 'log_columns = ["internals"]')))
    assert sc.log_columns(sc.controller()) == ["t", "z", "z_ref", "theta", "u_cmd", "u_fin",
                                               "s", "u_eq", "u_cr", "s_dot"]


@pytest.mark.parametrize("line, found", [
    ('log_columns = ["z", "depth"]', "depth"),
    ('log_columns = "z"', "'z'"),
    ('log_columns = ["s"]', "'s'"),          # an internal goes by "internals"
])
def test_bad_log_columns_in_a_file_are_refused_by_name(tmp_path, scenario, line, found):
    from afsmc.scenario import Scenario
    with pytest.raises(InputError) as err:
        Scenario.load(str(_short_file(tmp_path, scenario, line)))
    assert "log_columns" in err.value.key and found in str(err.value)
    assert "short.toml" in err.value.source
