"""The data handler: a campaign's output folder, its manifest, one Parquet file per chunk.

Layout of ``DIR``::

    manifest.json            what was run: afsmc and library versions, the campaign, its
                             base scenario document, the fingerprint, seed, cases, chunks
    chunks/chunk-000000.parquet ...   one file per finished chunk (rows: case x controller)
    summary.csv, summary.md, ecdf.png, failure_map.png    written when every chunk is done

A chunk file is written under a temporary name and renamed: it is either complete or absent,
so a run killed at any moment (Ctrl-C, SIGKILL) loses at most the chunks in flight, and the
same command run again computes only the missing ones. A folder holding another campaign (a
different fingerprint, chunk size or afsmc version) is refused unless ``--overwrite``.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..errors import InputError
from ..outputs import (MARKER, atomic_write_bytes, check_target, command_line, dumps_json,
                       library_versions, write_json)
from .plan import CampaignPlan

COMMAND = "campaign run"
MANIFEST = "manifest.json"
CHUNKS = "chunks"
FORMAT = 1
#: What a chunk's rows mean (columns, statuses, metric definitions); raised whenever that
#: changes, so that a folder begun by other code is not resumed into a mixed table.
RESULTS_VERSION = 2
#: Libraries whose version can change a chunk's numbers (designs, distributions, kernel).
NUMERIC_LIBRARIES = ("numpy", "scipy", "numba")


def chunk_name(chunk: int) -> str:
    return f"chunk-{chunk:06d}.parquet"


def manifest_for(plan: CampaignPlan) -> dict:
    s = plan.spec
    return {"format": FORMAT, "results_version": RESULTS_VERSION, "afsmc": __version__,
            "fingerprint": plan.fingerprint(),
            "campaign": s.name, "source": plan.source, "base_scenario": plan.base_source,
            "seed": s.seed, "design": s.design, "n_cases": plan.n_cases,
            "chunk_size": plan.chunk_size, "n_chunks": plan.n_chunks,
            "controllers": list(s.controllers), "factors": list(s.factor_names),
            "spec": s.model_dump(mode="json", exclude={"tuning"}), "scenario": plan.base_raw,
            "libraries": library_versions(), "command_line": command_line(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def read_manifest(folder: Path) -> dict:
    """The manifest of a campaign folder, or an InputError saying why there is none."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError("unknown format")
        return data
    except (OSError, ValueError) as exc:
        raise InputError(str(folder), "", "a campaign output folder (with manifest.json, "
                         "written by afsmc campaign run)",
                         f"{path}: {getattr(exc, 'strerror', None) or exc}") from None


@dataclass(frozen=True)
class CampaignStore:
    """An open campaign folder. ``previous``: the folder ``--overwrite`` replaced, kept aside
    until the first new chunk is written (and put back if the run fails before that);
    ``lock``: the open lock file of a run writing into the folder."""

    folder: Path
    manifest: dict
    previous: Path | None = None
    lock: object = None

    def discard_previous(self) -> None:
        if self.previous is not None and self.previous.exists():
            shutil.rmtree(self.previous.parent, ignore_errors=True)

    def restore_previous(self) -> None:
        """Put the replaced folder back (the run failed before writing a chunk)."""
        if self.previous is not None and self.previous.exists():
            shutil.rmtree(self.folder, ignore_errors=True)
            os.replace(self.previous, self.folder)
            shutil.rmtree(self.previous.parent, ignore_errors=True)

    def release(self) -> None:
        if self.lock is not None:
            self.lock.close()

    @property
    def chunk_folder(self) -> Path:
        return self.folder / CHUNKS

    def done(self) -> set[int]:
        """Chunks whose file is complete."""
        out = set()
        for p in self.chunk_folder.glob("chunk-*.parquet"):
            try:
                c = int(p.name[6:12])
            except ValueError:
                continue
            if 0 <= c < self.manifest["n_chunks"] and p.name == chunk_name(c):
                out.add(c)
        return out

    def cases_done(self) -> int:
        n, size = self.manifest["n_cases"], self.manifest["chunk_size"]
        return sum(min(size, n - c * size) for c in self.done())

    def write_chunk(self, chunk: int, table) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        path = self.chunk_folder / chunk_name(chunk)
        atomic_write_bytes(path, sink.getvalue().to_pybytes())
        return path

    def write_text(self, name: str, text: str) -> Path:
        path = self.folder / name
        atomic_write_bytes(path, text.encode())
        return path


def _differs(old: dict, new: dict) -> str | None:
    """What makes the folder's campaign another one, or None."""
    if old.get("afsmc") != new["afsmc"] or old.get("results_version") != RESULTS_VERSION:
        return (f"it was written by afsmc {old.get('afsmc')} (results version "
                f"{old.get('results_version')}), this is {new['afsmc']} (results version "
                f"{RESULTS_VERSION})")
    for lib in NUMERIC_LIBRARIES:
        was, now = old.get("libraries", {}).get(lib), new["libraries"][lib]
        if was != now:
            return f"it was computed with {lib} {was}, this is {lib} {now}"
    if old.get("fingerprint") != new["fingerprint"]:
        return ("its campaign file, base scenario or parameter set differs (fingerprint "
                f"{str(old.get('fingerprint'))[:12]}..., now {new['fingerprint'][:12]}...)")
    if old.get("chunk_size") != new["chunk_size"]:
        return (f"it was run in chunks of {old.get('chunk_size')} cases, this run asks for "
                f"{new['chunk_size']} (give --chunk-size {old.get('chunk_size')} to resume)")
    return None


def open_store(out: Path, plan: CampaignPlan, overwrite: bool = False) -> tuple[CampaignStore,
                                                                              bool]:
    """Create, resume or (``overwrite``: always) replace the campaign folder ``out``, and
    lock it; returns the store and whether it resumed. A replaced folder is moved aside, not
    deleted (:attr:`CampaignStore.previous`). Refuses another campaign's folder, or any other non-empty
    folder, with a message (InputError)."""
    new = manifest_for(plan)
    target = check_target(Path(out), COMMAND, overwrite)
    if (target / MANIFEST).exists() and not overwrite:
        try:
            old = read_manifest(target)
        except InputError:
            old = {}
        why = _differs(old, new)
        if why is None:
            store = CampaignStore(target, old, lock=lock_folder(target, out))
            _remove_temporaries(store)
            return store, True
        raise InputError(f"--out {out}", "", "a new folder, or the output of this same "
                         "campaign to resume it (or --overwrite to replace it and all it "
                         "holds)", f"another campaign's output: {why}")
    previous = None
    if overwrite and target.exists() and any(target.iterdir()):
        lock_folder(target, out).close()                   # not while another run writes into it
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        previous = aside / target.name
        os.replace(target, previous)
    (target / CHUNKS).mkdir(parents=True, exist_ok=True)
    write_json(target / MARKER, {"command": COMMAND, "afsmc": __version__,
                                 "written": new["created"]})
    atomic_write_bytes(target / MANIFEST, (dumps_json(new) + "\n").encode())
    return CampaignStore(target, new, previous, lock_folder(target, out)), False


LOCK = ".lock"


def lock_folder(folder: Path, out, command: str = COMMAND) -> object:
    """An exclusive lock on the output folder (released when the file is closed), or an
    InputError when another run holds it. Without fcntl (Windows) no lock is taken."""
    try:
        import fcntl
    except ImportError:
        return None
    fh = open(folder / LOCK, "a")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise InputError(f"--out {out}", "", "a folder no other run is writing into",
                         f"another 'afsmc {command}' holds its lock") from None
    return fh


def _remove_temporaries(store: CampaignStore) -> None:
    for p in list(store.chunk_folder.glob(".*.tmp-*")) + list(store.folder.glob(".*.tmp-*")):
        p.unlink(missing_ok=True)


def open_existing(folder: Path) -> CampaignStore:
    """A campaign folder for reading (status, summary, load).

    Parameters
    ----------
    folder : str or Path
        The campaign folder.

    Returns
    -------
    CampaignStore
        The folder and its manifest (not locked).

    Raises
    ------
    InputError
        For a folder without a readable campaign manifest.
    """
    folder = Path(folder)
    return CampaignStore(folder, read_manifest(folder))


def load(folder, *, as_: str = "pandas", allow_partial: bool = False):
    """The results of a campaign folder, one row per case and controller, ordered by case
    then controller: a pandas DataFrame (``as_="pandas"``) or a pyarrow Table
    (``as_="arrow"``). An unfinished campaign is refused unless ``allow_partial``.

    Parameters
    ----------
    folder : str or Path
        The campaign folder.
    as_ : str
        ``"pandas"`` or ``"arrow"``.
    allow_partial : bool
        Read the finished chunks of an unfinished campaign.

    Returns
    -------
    pandas.DataFrame or pyarrow.Table
        The finished chunks' rows.

    Raises
    ------
    InputError
        For an unknown ``as_``, an unfinished campaign (without ``allow_partial``) or one
        with no finished chunk.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq
    if as_ not in ("pandas", "arrow"):
        raise InputError("<argument>", "as_", "\"pandas\" or \"arrow\"", repr(as_))
    store = open_existing(folder)
    done = sorted(store.done())
    total = store.manifest["n_chunks"]
    if len(done) < total and not allow_partial:
        raise InputError(str(folder), "", "a finished campaign (in Python, load(DIR, "
                         "allow_partial=True) reads the finished chunks)",
                         f"{len(done)} of {total} chunks done; run the same 'afsmc campaign "
                         "run' again to finish it")
    if not done:
        raise InputError(str(folder), "", "a campaign with at least one finished chunk",
                         "none finished yet")
    table = pa.concat_tables([pq.read_table(store.chunk_folder / chunk_name(c))
                              for c in done])
    return table if as_ == "arrow" else table.to_pandas()
