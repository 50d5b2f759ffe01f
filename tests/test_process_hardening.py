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
