"""The program's process: Ctrl-C at any moment, the memory check, progress and warnings on
stderr (hardening issue 41, items 2-4; item 1, the cache, is in tests/test_cache.py)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

import afsmc
from afsmc import _lazy

SRC = str(Path(afsmc.__file__).resolve().parents[1])

#: A sitecustomize for the child: when the interpreter starts executing afsmc/__init__.py
#: (the package's first statement), a thread sends the process SIGINT after
#: AFSMC_TEST_SIGINT_AFTER seconds; a command that ends first waits for it at exit (atexit),
#: so it is interrupted on its way out. Before that first statement a SIGINT is the interpreter's
#: own (its start-up, ``site``, runpy, the launcher's ``import re``), which no package code
#: can reach; the delays count from there.
SITECUSTOMIZE = '''
import os, sys
_after = os.environ.get("AFSMC_TEST_SIGINT_AFTER")
if _after is not None:
    _armed = []

    def _fire(done):
        import signal, time
        time.sleep(float(_after))
        os.kill(os.getpid(), signal.SIGINT)
        done.release()

    def _wait(done):
        import time
        done.acquire()
        time.sleep(0.5)                # Python code, where the signal's handler runs

    def _hook(event, args):
        if (event == "exec" and not _armed and getattr(args[0], "co_filename", "").endswith(
                os.path.join("afsmc", "__init__.py"))):
            import _thread, atexit
            done = _thread.allocate_lock()
            done.acquire()
            _armed.append(done)
            _thread.start_new_thread(_fire, (done,))     # returns at once (no start-up wait)
            atexit.register(_wait, done)                 # a quick command waits for it
    sys.addaudithook(_hook)
'''

#: pip's console-script launcher for ``afsmc = "afsmc.cli:console_main"``, as pip writes it.
LAUNCHER = '''import re
import sys
from afsmc.cli import console_main
if __name__ == '__main__':
    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])
    sys.exit(console_main())
'''


@pytest.fixture
def interrupt_env(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    launcher = tmp_path / "bin" / "afsmc"
    launcher.parent.mkdir()
    launcher.write_text(LAUNCHER)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), SRC]), MPLBACKEND="Agg")
    env.pop("AFSMC_TRACEBACK", None)
    return env, launcher


def _interrupted(cmd, env, after, cwd):
    proc = subprocess.run(cmd, env=dict(env, AFSMC_TEST_SIGINT_AFTER=str(after)), cwd=cwd,
                          capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stderr


@pytest.mark.parametrize("entry", ["console script", "python -m afsmc", "python -m afsmc.cli"])
def test_ctrl_c_at_any_moment_exits_130_without_a_traceback(entry, interrupt_env, tmp_path):
    # issue 41, item 2: a Ctrl-C in the first 0.07 s (imports, before main's handler) printed
    # a traceback and did not exit 130
    env, launcher = interrupt_env
    head = {"console script": [sys.executable, str(launcher)],
            "python -m afsmc": [sys.executable, "-m", "afsmc"],
            "python -m afsmc.cli": [sys.executable, "-m", "afsmc.cli"]}[entry]
    runs = [(head + ["scenarios"], after) for after in
            (0, 0.001, 0.003, 0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2)]
    runs += [(head + ["design"], after) for after in (0.3, 0.6)]     # in SciPy's import
    failed = []
    for cmd, after in runs:
        rc, err = _interrupted(cmd, env, after, tmp_path)
        if rc != 130 or "Traceback" in err or "afsmc: interrupted" not in err:
            failed.append(f"{cmd[-1]} interrupted after {after} s: exit {rc}, stderr {err!r}")
    assert not failed, "\n".join(failed)


def test_ctrl_c_during_a_command_still_cleans_up_and_exits_130(interrupt_env, tmp_path):
    env, launcher = interrupt_env
    out = tmp_path / "run"
    rc, err = _interrupted([sys.executable, str(launcher), "simulate",
                            "paper_case2_afsmc_uncertain", "--out", str(out)], env, 1.5,
                           tmp_path)
    assert rc == 130 and "Traceback" not in err, err
    assert not out.exists() or (out / "manifest.json").exists()      # absent or complete
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], \
        "a temporary output folder was left behind"


def test_a_library_import_leaves_ctrl_c_alone(tmp_path):
    code = ("import signal, afsmc, afsmc.cli; "
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)")
    for cmd in ([sys.executable, "-c", code],):
        proc = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=SRC), cwd=tmp_path,
                              capture_output=True, text=True, check=True)
        assert proc.stdout.strip() == "True", proc.stderr


@pytest.mark.parametrize("argv0, orig_argv, program", [
    ("/venv/bin/afsmc", ["/venv/bin/python", "/venv/bin/afsmc", "run"], True),
    ("/venv/Scripts/afsmc-script.py", ["python", "afsmc-script.py"], True),
    ("-m", ["python", "-m", "afsmc", "design"], True),
    ("-m", ["python", "-X", "importtime", "-W", "error", "-m", "afsmc.cli"], True),
    ("-m", ["python", "-Im", "afsmc"], True),
    ("-m", ["python", "-mafsmc.cli", "scenarios"], True),
    ("-m", ["python", "-m", "afsmc.jit"], False),
    ("-m", ["python", "-m", "afsmc_other"], False),
    ("-c", ["python", "-c", "import afsmc"], False),
    ("/venv/bin/pytest", ["python", "/venv/bin/pytest"], False),
    ("/home/me/notafsmc", ["python", "/home/me/notafsmc"], False),
])
def test_the_program_is_told_from_a_library_user(monkeypatch, argv0, orig_argv, program):
    monkeypatch.setattr(sys, "argv", [argv0])
    monkeypatch.setattr(sys, "orig_argv", orig_argv)
    assert _lazy.is_program() is program


# ---------------------------------------------------------------- item 4: progress, notices

def _shown_lines(raw: str) -> list[str]:
    """The lines a reader sees: split at newlines, each as the text after its last carriage
    return (what a terminal leaves of a line a bar rewrote)."""
    return [line.rsplit("\r", 1)[-1] for line in raw.split("\n")]


def test_a_notice_while_a_progress_bar_is_open_is_a_line_of_its_own(tmp_path, monkeypatch):
    # issue 41, item 4: "...| 0/20 [00:00<?, ?case/s]afsmc: compiling the simulation code"
    import types

    from tqdm import tqdm

    from afsmc import jit
    monkeypatch.setattr(jit.CompileNotice, "_describe",
                        staticmethod(lambda dispatcher: "afsmc.some.kernel"))
    event = types.SimpleNamespace(data={"dispatcher": None})
    log = tmp_path / "stderr.txt"
    with open(log, "w") as out:                               # a log file: not a terminal
        bar = tqdm(total=20, desc="campaign", file=out)
        bar.update(3)
        jit.write_line("afsmc: a notice", out)
        compiling = jit.CompileNotice(stream=out)
        compiling.on_start(event)                             # a compilation starts
        compiling.on_end(event)
        bar.update(3)
        bar.close()
    raw = log.read_text()
    for text in ("afsmc: a notice", jit.CompileNotice.LINE):
        assert f"\n{text}\n" in raw, raw                     # a line of its own
    with open(log, "w") as out:                               # no bar: a plain line
        jit.write_line("afsmc: alone", out)
    assert log.read_text() == "afsmc: alone\n"


def test_a_notice_on_a_terminal_moves_the_bar_below_it(monkeypatch):
    import io

    from tqdm import tqdm

    from afsmc import jit

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    out = Terminal()
    bar = tqdm(total=10, desc="campaign", file=out)
    bar.update(2)
    jit.write_line("afsmc: a notice", out)
    bar.close()
    lines = _shown_lines(out.getvalue())
    assert "afsmc: a notice" in lines, out.getvalue()
    assert lines.index("afsmc: a notice") < max(i for i, line in enumerate(lines)
                                                if line.startswith("campaign"))


def test_bench_names_each_stage_on_stderr(monkeypatch, capsys):
    # issue 41, item 4: afsmc bench was silent for minutes
    import numpy as np

    from afsmc.bench import run
    calls = []

    def fake(result):
        def measure(*args, **kwargs):
            calls.append(args)
            return result
        return measure
    z = np.zeros(3)
    for name, result in (("single", (1.0, z)), ("reference", (2.0, z)), ("skfuzzy", None),
                         ("batch", (3.0, 7)), ("per_controller", {}), ("campaign", {}),
                         ("tune_trial", {}), ("batch_cpu", {}), ("gym_env", None),
                         ("sixdof", {}), ("first_run", {"first_run_cpu_s": 1.0})):
        monkeypatch.setattr(run, name, fake(result))
    r = run.run_all(scenarios=12)
    err = capsys.readouterr().err
    for what in ("(a) one compiled run", "(b) the NumPy reference loop", "(c) scikit-fuzzy",
                 "(d) a batch of 12 on 1 core", "(e) every controller", "(f) the campaign",
                 "(g) one tuning trial", "(i) batch CPU", "(j) the gym environment",
                 "(k) the 6-DOF batch", "(h) afsmc paper"):
        assert f"afsmc bench: {what}" in err, err
    assert "12/12 stages" in err
    assert r["batch_scenario_steps_per_s"] == 3.0 and r["first_run_cpu_s"] == 1.0
    assert r["speedup_vs_reference"] == 0.5 and r["batch_scenarios_ok"] == 7
    run.run_all(scenarios=12, progress=False)
    assert capsys.readouterr().err == ""


def _short_scenario(tmp_path, name: str) -> Path:
    from afsmc.scenario.shipped import scenario_path
    text = scenario_path("paper_case2_afsmc_uncertain").read_text()
    for old, new in (('name = "paper_case2_afsmc_uncertain"', f'name = "{name}"'),
                     ("duration = 50.0", "duration = 2.0"), ("window = [15.0, 50.0]",
                                                             "window = [0.0, 2.0]")):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"{name.strip('_') or 'scenario'}.toml"
    path.write_text(text)
    return path


def test_the_figures_warn_about_nothing_and_keep_every_label(tmp_path, monkeypatch):
    # issue 41, item 4: a run labelled "_probe" (a scenario's name) was dropped from the
    # legend and matplotlib warned "No artists with labels found to put in legend"
    import warnings

    from afsmc.analysis import plots
    from afsmc.fuzzy.paper_units import main_unit
    from afsmc.scenario import Scenario
    res = Scenario.load(_short_scenario(tmp_path, "_probe")).run(warn=False)
    legends = []
    save = plots._save

    def keep_legends(fig, path, margins=None):
        legends.append([[t.get_text() for t in ax.get_legend().get_texts()]
                        for ax in fig.axes if ax.get_legend() is not None])
        return save(fig, path, margins)
    monkeypatch.setattr(plots, "_save", keep_legends)
    metrics = {"IAE": 1.0, "rms_fin": None}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plots.plot_responses([("_probe", res)], tmp_path / "r.png", "t")
        plots.plot_overlay([("_a", res), ("b", res)], tmp_path / "o.png", "t")
        plots.plot_overlay([], tmp_path / "empty.png", "t")
        plots.plot_metric_bars([("_a", metrics), ("b", {"IAE": None, "rms_fin": None})],
                               tmp_path / "m.png", "t")
        plots.plot_membership(main_unit(), tmp_path / "mf.png", "t", ("s", "s_dot", "u"))
    assert [str(w.message) for w in caught] == []
    assert legends[0] == [["_probe", "reference"], ["_probe"]]
    assert legends[1] == [["_a", "b", "reference"]]
    assert legends[2] == []                                   # no runs: no legend at all
    assert legends[3] == [["_a", "b"]]
    assert all(legend for legend in legends[4])


def test_commands_that_plot_write_no_warning_on_stderr(tmp_path):
    env = dict(os.environ, PYTHONPATH=SRC, MPLBACKEND="Agg")
    env.pop("AFSMC_TRACEBACK", None)
    scenario = _short_scenario(tmp_path, "_probe")
    campaign = tmp_path / "tiny.toml"
    campaign.write_text(f'''schema_version = 1
name = "tiny"
scenario = "{scenario}"
controllers = ["smc", "afsmc"]
cases = 2
seed = 1
design = "latin_hypercube"
chunk_size = 2

[factors.uncertainty.coefficient_pct]
Z_wdot = {{ distribution = "uniform", low = -20.0, high = 20.0 }}
''')
    runs = {"simulate": ["simulate", str(scenario), "--out", "run"],
            "compare": ["compare", str(scenario), "--controllers", "afsmc,smc", "--out", "cmp"],
            "campaign run": ["campaign", "run", str(campaign), "--out", "camp"],
            "report": ["report", "camp"]}
    errs = {}
    for what, args in runs.items():
        proc = subprocess.run([sys.executable, "-m", "afsmc", *args], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (what, proc.stderr)
        errs[what] = proc.stderr
        assert "Warning" not in proc.stderr and "warning" not in proc.stderr.replace(
            "afsmc: warning", ""), (what, proc.stderr)
    # issue 41, item 4: afsmc report said nothing while it flew the cases again
    shown = _shown_lines(errs["report"])
    assert any(line.startswith("afsmc report: flying the worst and median cases again")
               and "2/2" in line for line in shown), errs["report"]


# ---------------------------------------------------------------- item 3: ulimit -v

def _long_scenario(tmp_path, duration: float) -> Path:
    from afsmc.scenario.shipped import scenario_path
    text = scenario_path("paper_case2_afsmc_uncertain").read_text()
    text = text.replace("duration = 50.0", f"duration = {duration}").replace(
        "window = [15.0, 50.0]", f"window = [15.0, {duration}]")
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def test_the_memory_check_counts_what_an_address_space_limit_leaves(monkeypatch):
    from afsmc.errors import InputError
    import importlib
    sim = importlib.import_module("afsmc.sim.simulate")   # the module, not the function
    monkeypatch.setattr(sim, "_address_space_limit", lambda: 3 * 2**30)
    monkeypatch.setattr(sim, "_address_space_used", lambda: int(0.55 * 2**30))
    avail = sim.available_memory()
    assert 0 < avail < 0.8 * (3 - 0.55 - 0.25) * 2**30      # reserves and share applied
    with pytest.raises(InputError) as refused:              # the 1.2 GiB log that crashed
        sim.check_log_memory(1, 10_700_000, 1, "long.toml", "duration / log_every")
    text = str(refused.value)
    assert "long.toml" in text and "address-space limit (ulimit -v) of 3.00 GiB" in text
    monkeypatch.setattr(sim, "_address_space_used", lambda: 3 * 2**30)
    assert sim.available_memory() == 0                      # nothing left: 0, not negative
    monkeypatch.setattr(sim, "_address_space_limit", lambda: None)
    assert sim.available_memory() > 0 and sim.memory_limit_note() == ""


def test_a_run_too_long_for_ulimit_v_is_refused_before_it_starts(tmp_path):
    # issue 41, item 3: under a 6 GB limit a run flew 643 s before "out of memory"; here,
    # under 3 GiB, a 1.2 GiB log passed the check, flew 4 min 50 s, then failed
    import resource
    limit = 3 * 2**30
    scenario = _long_scenario(tmp_path, 10700.0)             # 10.7 M samples: 1.2 GiB of log

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    env = dict(os.environ, PYTHONPATH=SRC, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "afsmc", "simulate", str(scenario), "--out",
                           str(tmp_path / "run")], env=env, cwd=tmp_path, preexec_fn=cap,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "long.toml" in proc.stderr and "1.20 GiB" in proc.stderr
    assert "address-space limit (ulimit -v) of 3.00 GiB" in proc.stderr
    assert not (tmp_path / "run").exists()
