"""A campaign folder's integrity (issue 41): every chunk carries its campaign's fingerprint
and is read back on resume, status and summary; a damaged chunk or another campaign's is
named and computed again; a killed --overwrite, an unreachable scheduler and a full disk
leave the truth on disk and say it; hand-edited files of a folder are refused by the report
with the file and the key."""
import errno
import json
import logging
import shutil
import socket
import subprocess
import sys

import pandas as pd
import pyarrow.parquet as pq
import pytest

from afsmc.campaign import load, load_plan, open_existing, run_campaign
from afsmc.campaign.store import (ASIDE, CHUNK_CAMPAIGN_KEY, CampaignStore, campaign_id,
                                  open_store)
from afsmc.cli import main
from afsmc.errors import InputError

# Four cheap cases of the linear plant, one per chunk (each chunk its own file).
CAMPAIGN = """
schema_version = 1
name = "integrity"
scenario = "paper_case2_afsmc_uncertain"
controllers = ["smc"]
cases = 4
seed = {seed}
chunk_size = 1

[factors."uncertainty.coefficient_pct.M_uq"]
distribution = "uniform"
low = -10.0
high = 10.0
"""


def _file(tmp_path, seed=1, name=None):
    path = tmp_path / (name or f"c{seed}.toml")
    path.write_text(CAMPAIGN.format(seed=seed))
    return path


def _cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _chunk(folder, c):
    return folder / "chunks" / f"chunk-{c:06d}.parquet"


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    """Two finished campaigns that differ by their seed only: (file, folder, table) each."""
    tmp = tmp_path_factory.mktemp("integrity")
    out = {}
    for seed in (1, 2):
        path = _file(tmp, seed)
        run_campaign(load_plan(path), tmp / f"out{seed}", progress=False)
        out[seed] = (path, tmp / f"out{seed}", load(tmp / f"out{seed}"))
    return out


def _copy(campaigns, seed, tmp_path):
    path, folder, table = campaigns[seed]
    shutil.copytree(folder, tmp_path / "out")
    return path, tmp_path / "out", table


# -- item 1: the fingerprint of every chunk ---------------------------------------------------
def test_every_chunk_carries_its_campaigns_fingerprint(campaigns):
    path, folder, _ = campaigns[1]
    store = open_existing(folder)
    ids = {pq.read_schema(_chunk(folder, c)).metadata[CHUNK_CAMPAIGN_KEY].decode()
           for c in range(4)}
    assert ids == {store.campaign_id}
    assert store.campaign_id != open_existing(campaigns[2][1]).campaign_id
    # the id follows the manifest: another chunk size, or another metric column, is another id
    m = dict(store.manifest)
    assert campaign_id({**m, "chunk_size": 2}) != store.campaign_id
    assert campaign_id({**m, "factors": []}) != store.campaign_id
    # the table read back has no chunk metadata in it
    assert load(folder, as_="arrow").schema.metadata is None


def test_a_folder_without_manifest_refuses_another_campaigns_chunks(tmp_path, campaigns,
                                                                    capsys):
    _, out, ref = _copy(campaigns, 1, tmp_path)
    (out / "manifest.json").unlink()
    before = {c: _chunk(out, c).read_bytes() for c in range(4)}
    rc, _, err = _cli(capsys, "campaign", "run", campaigns[2][0], "--out", out, "--quiet")
    assert rc == 2
    assert "another campaign" in err and "refusing to mix" in err
    assert "--overwrite" in err and "another --out" in err and "chunk-000000.parquet" in err
    assert {c: _chunk(out, c).read_bytes() for c in range(4)} == before
    assert not (out / "manifest.json").exists()
    # its own campaign finds them its own: resumed, nothing computed again, the same table
    rc, stdout, err = _cli(capsys, "campaign", "run", campaigns[1][0], "--out", out,
                           "--quiet")
    assert rc == 0, err
    assert "manifest.json was missing: 4 chunk file(s) of this campaign" in err
    assert "4 chunk(s) were done, 0 computed now" in stdout
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)


def test_a_chunk_of_another_campaign_is_named_and_computed_again(tmp_path, campaigns, capsys):
    path, out, ref = _copy(campaigns, 1, tmp_path)
    shutil.copyfile(_chunk(campaigns[2][1], 1), _chunk(out, 1))   # same chunk, seed 2
    rc, stdout, _ = _cli(capsys, "campaign", "status", out)
    assert rc == 0
    assert "3 of 4 chunks" in stdout and "finished" not in stdout.replace("unfinished", "")
    assert "chunk-000001.parquet: a chunk of another campaign" in stdout
    rc, _, err = _cli(capsys, "campaign", "summary", out)
    assert rc == 2 and "chunk-000001.parquet" in err and "another campaign" in err
    with pytest.raises(InputError, match="chunk-000001.parquet"):
        load(out)
    assert len(load(out, allow_partial=True)) == 3
    rc, stdout, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 0, err
    assert "chunk-000001.parquet: a chunk of another campaign" in err
    assert "computed again" in err and "3 chunk(s) were done, 1 computed now" in stdout
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)


def _truncate(p):
    p.write_bytes(p.read_bytes()[:len(p.read_bytes()) // 2])


def _random(p):
    import numpy as np
    p.write_bytes(np.random.default_rng(7).bytes(p.stat().st_size))


def _empty(p):
    p.write_bytes(b"")


def _flip(p):
    """One byte of the IAE column's data flipped: the last byte of its column chunk, which
    lies inside its (last) data page, so that the page's checksum catches it (a byte of a
    statistics or padding region would not be; a fixed offset of the file moves with its
    layout)."""
    import pyarrow.parquet as pq
    meta = pq.ParquetFile(p).metadata.row_group(0)
    col = next(meta.column(j) for j in range(meta.num_columns)
               if meta.column(j).path_in_schema == "IAE")
    data = bytearray(p.read_bytes())
    start = col.dictionary_page_offset if col.has_dictionary_page else col.data_page_offset
    data[start + col.total_compressed_size - 1] ^= 0xFF
    p.write_bytes(bytes(data))


# -- item 2 and 3: damaged chunks ---------------------------------------------------------------
@pytest.mark.parametrize("damage", [_truncate, _random, _empty, _flip])
def test_a_damaged_chunk_is_named_by_status_and_summary_and_computed_again(
        tmp_path, campaigns, capsys, damage):
    path, out, ref = _copy(campaigns, 1, tmp_path)
    damage(_chunk(out, 2))
    rc, stdout, _ = _cli(capsys, "campaign", "status", out)
    assert rc == 0
    assert "3 of 4 chunks" in stdout and "chunk-000002.parquet: damaged" in stdout
    assert "; finished" not in stdout
    rc, _, err = _cli(capsys, "campaign", "summary", out)
    assert rc == 2
    assert "chunk-000002.parquet" in err and "damaged" in err and "internal" not in err
    rc, stdout, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 0, err
    assert "chunk-000002.parquet: damaged" in err and "computed again" in err
    assert "3 chunk(s) were done, 1 computed now" in stdout
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)
    rc, stdout, _ = _cli(capsys, "campaign", "status", out)
    assert stdout.rstrip().endswith("; finished")


def test_a_chunk_renamed_to_another_number_is_not_taken_for_it(tmp_path, campaigns, capsys):
    path, out, ref = _copy(campaigns, 1, tmp_path)
    shutil.copyfile(_chunk(out, 0), _chunk(out, 3))
    rc, stdout, _ = _cli(capsys, "campaign", "status", out)
    assert "chunk-000003.parquet: chunk 0 of this campaign, not chunk 3" in stdout
    assert _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")[0] == 0
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)


# -- item 3: a killed --overwrite, an unreachable scheduler, a full disk ----------------------
def _killed_overwrite(out, plan):
    """The folder as a SIGKILL leaves it after --overwrite moved the old campaign aside and
    before its first chunk: the new manifest, no chunk, the old folder beside it."""
    store, _ = open_store(out, plan, overwrite=True)
    store.release()                        # the process died: its lock is gone, nothing else
    assert store.previous is not None and store.previous.exists()
    return store.previous


def test_after_a_killed_overwrite_the_same_command_works_again(tmp_path, campaigns, capsys):
    _, out, _ = _copy(campaigns, 1, tmp_path)
    new_path, _, new_ref = campaigns[2]
    previous = _killed_overwrite(out, load_plan(new_path))
    assert open_existing(out).manifest["seed"] == 2 and not open_existing(out).done()
    rc, _, err = _cli(capsys, "campaign", "run", new_path, "--out", out, "--quiet",
                      "--overwrite")
    assert rc == 0, err
    assert "put back the campaign" in err and str(previous) in err
    pd.testing.assert_frame_equal(load(out), new_ref, check_exact=True)
    assert not list(tmp_path.glob(f".out{ASIDE}*"))


def test_after_a_killed_overwrite_the_old_campaign_is_put_back(tmp_path, campaigns, capsys):
    path, out, ref = _copy(campaigns, 1, tmp_path)
    _killed_overwrite(out, load_plan(campaigns[2][0]))
    # the kill came even earlier: the new folder holds only its empty chunks folder
    shutil.rmtree(out)
    (out / "chunks").mkdir(parents=True)
    rc, stdout, err = _cli(capsys, "campaign", "status", out)
    assert rc == 2                                      # no manifest: not a campaign yet
    rc, stdout, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 0, err
    assert "put back the campaign" in err and "4 chunk(s) were done, 0 computed now" in stdout
    pd.testing.assert_frame_equal(load(out), ref, check_exact=True)
    assert not list(tmp_path.glob(f".out{ASIDE}*"))


def test_a_killed_overwrite_whose_new_campaign_began_deletes_the_old_one(tmp_path, campaigns,
                                                                          capsys):
    _, out, _ = _copy(campaigns, 1, tmp_path)
    new_path, new_folder, new_ref = campaigns[2]
    previous = _killed_overwrite(out, load_plan(new_path))
    shutil.copyfile(_chunk(new_folder, 0), _chunk(out, 0))   # killed after its first chunk
    rc, _, err = _cli(capsys, "campaign", "run", new_path, "--out", out, "--quiet")
    assert rc == 0, err
    assert f"deleted {previous}" in err
    assert not previous.exists()
    pd.testing.assert_frame_equal(load(out), new_ref, check_exact=True)


@pytest.mark.parametrize("existing", [False, True])
def test_an_unreachable_scheduler_leaves_nothing_behind(tmp_path, capsys, existing):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    if existing:
        out.mkdir()
    rc, _, err = _cli(capsys, "campaign", "run", _file(tmp_path), "--out", out, "--quiet",
                      "--scheduler", "foo://nowhere")
    assert rc == 2 and "--scheduler" in err and "foo://nowhere" in err
    assert out.exists() == existing and (not existing or not any(out.iterdir()))


def test_a_failure_before_the_first_chunk_leaves_no_folder(tmp_path, monkeypatch, capsys):
    def full(self, chunk, table):
        raise OSError(errno.ENOSPC, "No space left on device", str(self.folder / "x"))

    monkeypatch.setattr(CampaignStore, "write_chunk", full)
    out = tmp_path / "out"
    rc, _, err = _cli(capsys, "campaign", "run", _file(tmp_path), "--out", out, "--quiet")
    assert rc == 2 and "No space left on device" in err and "nothing was written" in err
    assert not out.exists()


@pytest.mark.parametrize("code, then", [(errno.ENOSPC, "free some space, then the same "
                                                       "command resumes"),
                                        (errno.EIO, "; then the same command resumes")])
def test_an_io_error_in_a_chunk_says_which_chunks_are_on_disk(tmp_path, campaigns,
                                                             monkeypatch, capsys, code, then):
    real = CampaignStore.write_chunk

    def failing(self, chunk, table):
        if chunk == 2:
            raise OSError(code, errno.errorcode[code], str(self.folder / "chunks" / "x"))
        return real(self, chunk, table)

    monkeypatch.setattr(CampaignStore, "write_chunk", failing)
    path = _file(tmp_path)
    out = tmp_path / "out"
    rc, _, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 2
    assert "chunks 0-1 of 4 are on disk" in err and then in err, err
    assert "nothing was written" not in err
    assert sorted(open_existing(out).done()) == [0, 1]
    monkeypatch.setattr(CampaignStore, "write_chunk", real)
    rc, stdout, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 0 and "2 chunk(s) were done, 2 computed now" in stdout
    pd.testing.assert_frame_equal(load(out), campaigns[1][2], check_exact=True)


def test_a_full_disk_while_writing_the_summary_says_the_chunks_are_on_disk(
        tmp_path, campaigns, monkeypatch, capsys):
    real = CampaignStore.write_text

    def full(self, name, text):
        if name == "summary.md":
            raise OSError(errno.ENOSPC, "No space left on device", str(self.folder / name))
        return real(self, name, text)

    monkeypatch.setattr(CampaignStore, "write_text", full)
    path = _file(tmp_path)
    out = tmp_path / "out"
    rc, _, err = _cli(capsys, "campaign", "run", path, "--out", out, "--quiet")
    assert rc == 2
    assert "all 4 chunks are on disk" in err and "nothing was written" not in err
    assert "the summary was written in part (summary.csv; not summary.md, ecdf.png, " \
           "failure_map.png)" in err
    assert "writes the summary" in err
    rc, _, err = _cli(capsys, "campaign", "summary", out)
    assert rc == 2 and "the summary was written in part" in err
    monkeypatch.setattr(CampaignStore, "write_text", real)
    assert _cli(capsys, "campaign", "summary", out)[0] == 0
    assert (out / "summary.md").is_file() and (out / "failure_map.png").is_file()
    pd.testing.assert_frame_equal(load(out), campaigns[1][2], check_exact=True)


# -- item 4: Dask's own warnings ------------------------------------------------------------
def test_dask_logs_below_errors_are_quiet_and_errors_are_not():
    pytest.importorskip("distributed")
    from afsmc.campaign.executors import _quiet_dask
    seen = []

    class Catch(logging.Handler):
        def emit(self, record):
            seen.append(record.getMessage())

    handler = Catch()
    logger = logging.getLogger("distributed.core")
    logger.addHandler(handler)
    try:
        with _quiet_dask():
            logger.warning("Event loop was unresponsive in Worker for 3.00s")
            logger.error("a real error")
        logger.warning("after the run")
    finally:
        logger.removeHandler(handler)
    assert seen == ["a real error", "after the run"]


def test_a_local_dask_cluster_writes_no_dask_warnings_to_stderr(tmp_path, campaigns):
    pytest.importorskip("distributed")
    busy = socket.socket()                 # the dashboard's port taken: Dask warns about it
    try:
        busy.bind(("127.0.0.1", 8787))
        busy.listen()
    except OSError:
        pass                               # taken already: the same warning
    try:
        r = subprocess.run([sys.executable, "-m", "afsmc.cli", "campaign", "run",
                            str(_file(tmp_path)), "--out", str(tmp_path / "out"), "--quiet",
                            "--local-cluster", "1"], capture_output=True, text=True,
                           timeout=600)
    finally:
        busy.close()
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "compiling" not in ln]
    assert lines == [], r.stderr
    pd.testing.assert_frame_equal(load(tmp_path / "out"), campaigns[1][2], check_exact=True)


# -- item 2: the report on hand-edited files -------------------------------------------------
def _edit_csv(drop_col=None, cell=None, drop_statistic=None, text=None):
    def edit(path):
        if text is not None:
            path.write_text(text)
            return
        rows = path.read_text().splitlines()
        head = rows[0].split(",")
        body = [r.split(",") for r in rows[1:]]
        if drop_statistic:
            body = [r for r in body if r[1] != drop_statistic]
        if cell:
            col, value = cell
            body[0][head.index(col)] = value
        if drop_col:
            i = head.index(drop_col)
            head = head[:i] + head[i + 1:]
            body = [r[:i] + r[i + 1:] for r in body]
        path.write_text("\n".join(",".join(r) for r in [head, *body]) + "\n")
    return edit


@pytest.mark.parametrize("edit, key, found", [
    (_edit_csv(cell=("value", "zero")), "value", "'zero' on line 2"),
    (_edit_csv(cell=("n", "2.5")), "n", "'2.5' on line 2"),
    (_edit_csv(cell=("ci_high", "inf")), "ci_high", "'inf' on line 2"),
    (_edit_csv(drop_col="ci_low"), "ci_low", "a header without it"),
    (_edit_csv(drop_statistic="failure_rate"), "", "no such row"),
    (_edit_csv(text='{"not": "csv"}\n'), "controller", "a header without it"),
])
def test_report_refuses_a_hand_edited_campaign_summary(tmp_path, campaigns, capsys, edit,
                                                       key, found):
    _, out, _ = _copy(campaigns, 1, tmp_path)
    edit(out / "summary.csv")
    rc, _, err = _cli(capsys, "report", out, "--no-resimulate")
    assert rc == 2, err
    assert "summary.csv" in err and found in err and "internal" not in err
    assert not key or f"key '{key}'" in err
    assert not (out / "report.html").exists()


@pytest.mark.parametrize("change, key", [
    (lambda m: m.update(n_cases="four"), "n_cases"),
    (lambda m: m.pop("controllers"), "controllers"),
    (lambda m: m.update(controllers=[1]), "controllers.0"),
    (lambda m: m["spec"].update(factors=3), "spec.factors"),
])
def test_report_refuses_a_hand_edited_campaign_manifest(tmp_path, campaigns, capsys, change,
                                                        key):
    _, out, _ = _copy(campaigns, 1, tmp_path)
    m = json.loads((out / "manifest.json").read_text())
    change(m)
    (out / "manifest.json").write_text(json.dumps(m))
    rc, _, err = _cli(capsys, "report", out, "--no-resimulate")
    assert rc == 2 and "manifest.json" in err and f"key '{key}'" in err, err


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "run"
    assert main(["simulate", "paper_case1_smc_uncertain", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("edit, key, found", [
    (lambda d: d["metrics"].update(IAE="abc"), "metrics.IAE", "'abc'"),
    (lambda d: d["metrics"].update(IAE=[1.0, "x"]), "metrics.IAE", "'x'"),
    (lambda d: d.pop("metrics"), "metrics", "no such key"),
    (lambda d: d.update(window=[15.0]), "window", "a list of at least 2 items"),
    (lambda d: d.update(window=["a", 50.0]), "window.0", 'str "a"'),
    (lambda d: d.update(status=None), "status", "null"),
    (None, "", "JSONDecodeError"),
])
def test_report_refuses_a_hand_edited_metrics_json(tmp_path, simulated, capsys, edit, key,
                                                   found):
    out = tmp_path / "run"
    shutil.copytree(simulated, out)
    path = out / "metrics.json"
    if edit is None:
        path.write_text(path.read_text()[:40])
    else:
        doc = json.loads(path.read_text())
        edit(doc)
        path.write_text(json.dumps(doc))
    (out / "report.html").unlink(missing_ok=True)
    rc, _, err = _cli(capsys, "report", out)
    assert rc == 2, err
    assert "metrics.json" in err and found in err and "internal" not in err
    assert not key or f"key '{key}'" in err
    assert not (out / "report.html").exists()
