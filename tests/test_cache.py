"""The compiled-kernel cache cannot run stale or broken code (hardening issue, item 7).

Each subprocess compiles only the small fuzzy evaluation (a few seconds), into a cache folder
of its own."""
import os
import shutil
import subprocess
import sys

from afsmc import jit

SNIPPET = ("from afsmc.fuzzy.paper_units import main_unit; from afsmc import jit; "
           "print(repr(main_unit()(0.1, 0.2)), jit.CACHE_DIR)")


def _run(env_extra, cwd, prelude=""):
    env = {k: v for k, v in os.environ.items() if k not in ("AFSMC_CACHE_DIR", "NUMBA_CACHE_DIR")}
    env.update(env_extra)
    proc = subprocess.run([sys.executable, "-c", prelude + SNIPPET], capture_output=True,
                          text=True, env=env, cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    value, folder = proc.stdout.split()
    return float(value), folder, proc.stderr


def test_cache_folder_is_keyed_on_every_source_file(tmp_path, monkeypatch):
    copy = tmp_path / "afsmc"
    shutil.copytree(jit.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(jit, "PACKAGE_DIR", copy)
    key = jit.source_key()
    assert key == jit.source_key()
    helper = copy / "fuzzy" / "membership.py"          # inlined into every kernel
    helper.write_text(helper.read_text() + "\n# an edit\n")
    assert jit.source_key() != key


def test_cache_is_reused_and_a_corrupt_one_is_recompiled(tmp_path):
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache")}
    y, folder, err = _run(env, tmp_path)
    assert folder.startswith(str(tmp_path / "cache"))
    assert [line for line in err.splitlines() if line.startswith("afsmc:")] == [
        jit.CompileNotice.LINE]
    files = [p for p in (tmp_path / "cache").rglob("*") if p.suffix in (".nbi", ".nbc")]
    assert files
    for p in files:
        p.write_bytes(b"not a pickle")
    y2, _, err2 = _run(env, tmp_path)
    assert y2 == y and "discarded an unreadable compiled-kernel cache entry" in err2
    y3, _, err3 = _run(env, tmp_path)                # healed: a cache hit, no notice at all
    assert y3 == y and "afsmc:" not in err3


def test_no_writable_cache_location_still_runs(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    nowhere = str(blocker / "sub")                   # below a regular file: never writable
    env = {"AFSMC_CACHE_DIR": nowhere, "XDG_CACHE_HOME": nowhere, "HOME": nowhere}
    # the system temporary folder is the last resort; as root every folder is writable, so
    # the test points it below the file too
    prelude = f"import tempfile; tempfile.gettempdir = lambda: {nowhere!r}; "
    y, folder, err = _run(env, tmp_path, prelude)
    assert folder == "None" and "no writable cache folder" in err
    assert y == _run({"AFSMC_CACHE_DIR": str(tmp_path / "c")}, tmp_path)[0]


def test_bounds_checking_gets_its_own_cache_folder(tmp_path):
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache")}
    code = "from afsmc import jit; print(jit.CACHE_DIR)"
    folders = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env=dict(os.environ, **env, NUMBA_BOUNDSCHECK=b),
                              check=True).stdout.strip() for b in ("0", "1")]
    assert folders[0] != folders[1]


def test_pruning_touches_only_stale_cache_folders(tmp_path, monkeypatch):
    import time
    root = tmp_path / "root"
    mine = root / "my_thesis"                                 # the user's: never touched
    stale = root / ("0" * 20)                                 # an old build's cache
    fresh = root / ("1" * 20)
    for folder in (mine, stale, fresh):
        (folder / "sim").mkdir(parents=True)
        (folder / "sim" / "k.nbi").write_bytes(b"")
    old = time.time() - 40 * 24 * 3600
    for folder in (mine, stale):
        os.utime(folder, (old, old))
    jit._prune(root, keep=root / "current")
    assert mine.exists() and fresh.exists() and not stale.exists()


def _fuzzy_files(cache_root):
    """The data file (``.1.nbc``) and index of the fuzzy engine's evaluation (its Python
    entry) and of ``table_layout``: two functions that SNIPPET loads from the cache."""
    folder = next(cache_root.glob("*/fuzzy"))
    evaluate = next(folder.glob("engine.evaluate-*-py.py*.1.nbc"))
    layout = next(folder.glob("engine.table_layout-*.py*.1.nbc"))
    return folder, evaluate, layout


def _recovers(env, tmp_path, y, err):
    """A run on the damaged cache gave the right value and said what it discarded; the next
    one is a clean cache hit."""
    assert "discarded a compiled-kernel cache entry that is not the one its index names" in err
    y3, _, err3 = _run(env, tmp_path)
    assert y3 == y and "afsmc:" not in err3, err3


def test_data_files_swapped_between_two_functions_are_recompiled(tmp_path):
    # issue 41, item 1: numba loaded the other function's machine code and the process died
    # of a segmentation fault, in every later run
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache")}
    y, _, _ = _run(env, tmp_path)
    _, evaluate, layout = _fuzzy_files(tmp_path / "cache")
    a, b = evaluate.read_bytes(), layout.read_bytes()
    evaluate.write_bytes(b)
    layout.write_bytes(a)
    y2, _, err2 = _run(env, tmp_path)
    assert y2 == y
    assert f"the entry of {layout.name.split('.1.nbc')[0]}" in err2
    _recovers(env, tmp_path, y, err2)


def test_an_index_entry_naming_another_functions_file_is_recompiled(tmp_path):
    import pickle
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache")}
    y, _, _ = _run(env, tmp_path)
    folder, evaluate, layout = _fuzzy_files(tmp_path / "cache")
    index = evaluate.with_name(evaluate.name.replace(".1.nbc", ".nbi"))
    with open(index, "rb") as f:
        version = pickle.load(f)
        stamp, overloads = pickle.loads(f.read())
    assert overloads and set(overloads.values()) == {evaluate.name}
    index.write_bytes(pickle.dumps(version) + pickle.dumps(
        (stamp, {key: layout.name for key in overloads})))
    y2, _, err2 = _run(env, tmp_path)
    assert y2 == y
    _recovers(env, tmp_path, y, err2)


def test_a_data_file_altered_in_its_machine_code_is_recompiled(tmp_path):
    # still a valid pickle (the change is inside the compiled payload's bytes), so only the
    # entry's digest tells
    env = {"AFSMC_CACHE_DIR": str(tmp_path / "cache")}
    y, _, _ = _run(env, tmp_path)
    _, evaluate, _ = _fuzzy_files(tmp_path / "cache")
    data = bytearray(evaluate.read_bytes())
    data[len(data) // 2] ^= 0xFF
    evaluate.write_bytes(bytes(data))
    y2, _, err2 = _run(env, tmp_path)
    assert y2 == y and "do not match their digest" in err2
    _recovers(env, tmp_path, y, err2)
