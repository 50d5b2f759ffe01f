"""Output folders are complete or untouched; JSON/CSV parse strictly; the CLI's statuses,
help, closed pipes and Ctrl-C (hardening issue, items 1, 2, 9, 11)."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from afsmc import outputs
from afsmc.cli import EXIT_DIVERGED, EXIT_INTERNAL, EXIT_OK, EXIT_USER, build_parser, main
from afsmc.scenario import Scenario

CLI = [sys.executable, "-m", "afsmc.cli"]


def _strict_json(path):
    def refuse(token):
        raise ValueError(f"{path}: non-standard JSON token {token}")
    return json.loads(path.read_text(), parse_constant=refuse)


def _no_partials(folder):
    return not [p for p in folder.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_simulate_outputs_replace_only_their_own_kind(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "paper_case1_smc_nominal", "--out", str(out)]) == EXIT_OK
    first = _strict_json(out / "metrics.json")
    assert first["status"] == "ok" and (out / outputs.MARKER).exists()
    # a previous output of the same command is replaced
    assert main(["simulate", "paper_case1_smc_uncertain", "--out", str(out)]) == EXIT_OK
    assert _strict_json(out / "metrics.json")["scenario"] == "paper_case1_smc_uncertain"
    # ... but not by another command unless --overwrite
    assert main(["export", "fis", "paper_case2_afsmc_uncertain", "--out", str(out)]) == EXIT_USER
    assert "--overwrite" in capsys.readouterr().err
    assert main(["export", "fis", "paper_case2_afsmc_uncertain", "--out", str(out),
                 "--overwrite"]) == EXIT_OK
    assert (out / "main.fis").exists() and not (out / "metrics.json").exists()
    # ... and never a folder that afsmc did not write, whatever --overwrite says
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    for extra in ([], ["--overwrite"]):
        assert main(["simulate", "paper_case1_smc_nominal", "--out", str(mine),
                     *extra]) == EXIT_USER
        assert (mine / "notes.txt").read_text() == "keep me"
        err = capsys.readouterr().err
        assert "did not write" in err and "never replaced" in err
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert main(["simulate", "paper_case1_smc_nominal", "--out", str(a_file)]) == EXIT_USER
    assert _no_partials(tmp_path)


@pytest.mark.parametrize("where", ["home", "parent of home"])
def test_overwrite_never_replaces_the_home_folder(tmp_path, monkeypatch, capsys, where):
    """``--out ~ --overwrite`` (hardening 2): refused before anything is touched, even when
    the folder holds an afsmc marker (a home folder made for the test)."""
    home = tmp_path / "users" / "me"
    home.mkdir(parents=True)
    (home / "thesis.tex").write_text("precious")
    (home / outputs.MARKER).write_text('{"command": "simulate"}')
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(tmp_path)
    target = {"home": home, "parent of home": home.parent}[where]
    assert main(["simulate", "paper_case1_smc_nominal", "--out", str(target),
                 "--overwrite"]) == EXIT_USER
    assert (home / "thesis.tex").read_text() == "precious"
    assert "home folder" in capsys.readouterr().err


def test_a_root_is_never_a_target():
    """The check alone (it deletes nothing): a CLI run at / as root must never be tried."""
    for overwrite in (False, True):
        with pytest.raises(outputs.InputError, match="root"):
            outputs.check_target(Path("/"), "simulate", overwrite=overwrite)


def test_a_failure_while_writing_leaves_the_previous_output_intact(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert main(["simulate", "paper_case1_smc_nominal", "--out", str(out)]) == EXIT_OK
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken_plot(*args, **kwargs):
        raise RuntimeError("plotting failed")

    monkeypatch.setattr("afsmc.analysis.run_report.plot_responses", broken_plot)
    assert main(["simulate", "paper_case1_smc_uncertain", "--out", str(out)]) == EXIT_INTERNAL
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _no_partials(tmp_path)


def test_output_folder_permissions_and_links(tmp_path, monkeypatch):
    out = tmp_path / "run"
    with outputs.output_folder(out, "test") as tmp:
        (tmp / "a.txt").write_text("1")
    umask = os.umask(0)
    os.umask(umask)
    assert (out.stat().st_mode & 0o777) == 0o777 & ~umask          # not mkdtemp's 0700
    # --out through a symlink to the current folder is the current folder: refused
    real = tmp_path / "real"
    (real / "proj").mkdir(parents=True)
    (tmp_path / "link").symlink_to(real)
    monkeypatch.chdir(real / "proj")
    for target in (tmp_path / "link" / "proj", tmp_path / "link"):
        with pytest.raises(outputs.InputError, match="current"):
            outputs.check_target(target, "test", overwrite=True)
    with pytest.raises(outputs.InputError, match="symbolic link"):       # a link elsewhere
        outputs.check_target(_linked_dir(tmp_path), "test", overwrite=True)


def _linked_dir(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "f").write_text("x")
    link = tmp_path / "out_link"
    link.symlink_to(target)
    return link


def test_an_interrupted_swap_restores_the_previous_output(tmp_path, monkeypatch):
    out = tmp_path / "run"
    with outputs.output_folder(out, "test") as tmp:
        (tmp / "v.txt").write_text("old")
    real_replace = os.replace
    calls = []

    def flaky(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:                   # the rename of the new folder into place
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", flaky)
    with pytest.raises(KeyboardInterrupt):
        with outputs.output_folder(out, "test") as tmp:
            (tmp / "v.txt").write_text("new")
    monkeypatch.setattr(outputs.os, "replace", real_replace)
    assert (out / "v.txt").read_text() == "old" and _no_partials(tmp_path)


def test_bad_scenario_is_refused_before_out_is_touched(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n")
    out = tmp_path / "run"
    assert main(["simulate", str(bad), "--out", str(out)]) == EXIT_USER
    assert not out.exists() and _no_partials(tmp_path)


def test_diverged_run_exits_1_and_writes_valid_files(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "nonlinear_step_paper_gains", "--out", str(out)]) == EXIT_DIVERGED
    info = _strict_json(out / "metrics.json")
    assert info["status"] == "diverged_pitch" and info["t_diverged"] > 0
    assert info["metrics"]["E_z"] is None and "E_z" in info["undefined"]
    with (out / "timeseries.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert all(cell not in ("inf", "-inf", "nan") for row in rows[1:] for cell in row)
    assert float(rows[-1][0]) < info["t_diverged"]


def test_numbers_in_files():
    assert outputs.format_number(1e300) == "1e+300"
    assert outputs.format_number(-0.0) == "0" and outputs.format_number(float("inf")) == ""
    assert outputs.dumps_json({"a": float("-inf"), "b": [float("nan"), 1.5]}) == \
        json.dumps({"a": None, "b": [None, 1.5]}, indent=2)


def test_every_command_has_a_description():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == {"paper", "design", "simulate", "compare", "envelope", "bench",
                                "scenarios", "campaign", "tune", "report", "export", "params"}
    for name, p in sub.choices.items():
        assert p.description and len(p.description) > 40, name
    campaign = next(a for a in sub.choices["campaign"]._actions
                    if a.dest == "campaign_command")
    assert set(campaign.choices) == {"run", "status", "summary", "case", "list"}
    for name, p in campaign.choices.items():
        assert p.description and len(p.description) > 25, name
    export = next(a for a in sub.choices["export"]._actions if a.dest == "export_command")
    assert set(export.choices) == {"c", "fis"}
    for name, p in export.choices.items():
        assert p.description and len(p.description) > 25, name
    top = parser.format_help()
    for name in sub.choices:
        assert name in top


@pytest.mark.parametrize("command", ["design", "scenarios"])
def test_closed_pipe_is_not_a_traceback(command):
    """Buffered stdout (PYTHONUNBUFFERED unset): the closed pipe shows at the final flush."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    proc = subprocess.run(" ".join(CLI) + f" {command} | true; echo \"rc=${{PIPESTATUS[0]}}\"",
                          shell=True, executable="/bin/bash", capture_output=True, text=True,
                          env=env)
    assert "rc=0" in proc.stdout, proc
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_ctrl_c_stops_a_long_run_and_writes_nothing(tmp_path):
    text = (Scenario.load("paper_case1_smc_nominal").folder /
            "paper_case1_smc_nominal.toml").read_text()
    long = (text.replace("duration = 50.0", "duration = 200000.0")
            .replace("window = [15.0, 50.0]", "log_every = 10000"))
    scen = tmp_path / "long.toml"
    scen.write_text(long)
    # Ctrl-C as in a terminal: SIGINT at its default disposition in the child. A suite started
    # as a background job (``.ci/run &``) inherits SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler; a user's shell never runs afsmc that way.
    proc = subprocess.Popen(CLI + ["simulate", str(scen), "--out", str(tmp_path / "run")],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while not any(".partial-" in p.name for p in tmp_path.iterdir()):   # the run has started
        assert proc.poll() is None and time.time() < deadline, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(0.5)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=30)
    elapsed = time.time() - t0
    err = proc.stderr.read()
    assert rc == 130 and "interrupted" in err and "Traceback" not in err
    assert elapsed < 5.0                  # the full run would take minutes; measured: < 1 s
    assert not (tmp_path / "run").exists() and _no_partials(tmp_path)


@pytest.mark.parametrize("args", [["simulate"], ["nosuch"], ["simulate", "nosuch"],
                                  ["design", "nosuch.toml"], ["bench", "--scenarios", "0"]])
def test_cli_mistakes_are_messages(args, tmp_path):
    proc = subprocess.run(CLI + args, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip()
