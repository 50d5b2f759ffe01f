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

import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, replace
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
RESULTS_VERSION = 6              # 3: surface and seabed statuses; 4: issue 34 metrics;
#                                  5: the vehicle column, string factors; 6: the estimator
#                                  column, the navigation metrics, estimator_diverged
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


#: Keys of a chunk file's Parquet schema metadata: the campaign it belongs to (see
#: :func:`campaign_id`) and its chunk number.
CHUNK_CAMPAIGN_KEY = b"afsmc.campaign"
CHUNK_INDEX_KEY = b"afsmc.chunk"
#: Prefix of the folder beside ``--out`` that ``--overwrite`` moves the old campaign into.
ASIDE = ".replaced-"


def campaign_id(manifest: dict) -> str:
    """The fingerprint every chunk of a campaign carries: sha256 of what its rows depend on,
    read from the campaign's manifest (the campaign fingerprint of the spec, base scenario and
    parameter set; cases, chunk size, controllers, factors; afsmc, results version and the
    numeric libraries) and of the columns a chunk holds (:data:`METRIC_NAMES`), so that a
    chunk of another campaign, or of other code, is never taken for one of this campaign."""
    from .columns import METRIC_NAMES, NAV_METRIC_NAMES
    libraries = manifest.get("libraries") or {}
    payload = {k: manifest.get(k) for k in ("fingerprint", "results_version", "afsmc",
                                            "n_cases", "chunk_size", "controllers",
                                            "factors")}
    payload["libraries"] = {lib: libraries.get(lib) for lib in NUMERIC_LIBRARIES}
    payload["metrics"] = list(METRIC_NAMES + NAV_METRIC_NAMES)
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=repr).encode()
                          ).hexdigest()


@dataclass(frozen=True)
class ChunkSurvey:
    """The chunk files of a folder, each checked: ``done`` the chunks that are complete and
    of this campaign, ``bad`` the others by number (what is wrong with each), ``tables`` the
    tables of ``done`` (when asked for)."""

    done: frozenset
    bad: dict
    tables: dict

    def bad_lines(self, folder: Path) -> list[str]:
        return [f"{folder / CHUNKS / chunk_name(c)}: {why}" for c, why in sorted(
            self.bad.items())]


@dataclass(frozen=True)
class CampaignStore:
    """An open campaign folder. ``previous``: the folder ``--overwrite`` replaced, kept aside
    until the first new chunk is written (and put back if the run fails before that);
    ``lock``: the open lock file of a run writing into the folder; ``created``: ``"new"``
    (the folder was made for this run) or ``"empty"`` (it was empty): if the run fails before
    its first chunk, it is removed again (emptied); ``notices``: what opening it did that the
    user should know."""

    folder: Path
    manifest: dict
    previous: Path | None = None
    lock: object = None
    created: str = ""
    notices: tuple = ()

    def discard_previous(self) -> None:
        if self.previous is not None and self.previous.exists():
            shutil.rmtree(self.previous.parent, ignore_errors=True)

    def restore_previous(self) -> None:
        """Put the replaced folder back (the run failed before writing a chunk), or remove
        the folder this run created (``created``)."""
        if self.previous is not None and self.previous.exists():
            shutil.rmtree(self.folder, ignore_errors=True)
            os.replace(self.previous, self.folder)
            shutil.rmtree(self.previous.parent, ignore_errors=True)
        elif self.created and self.folder.is_dir():
            shutil.rmtree(self.folder, ignore_errors=True)
            if self.created == "empty":
                self.folder.mkdir(exist_ok=True)

    def release(self) -> None:
        if self.lock is not None:
            self.lock.close()

    @property
    def chunk_folder(self) -> Path:
        return self.folder / CHUNKS

    @property
    def campaign_id(self) -> str:
        return campaign_id(self.manifest)

    def chunk_files(self) -> dict[int, Path]:
        """The chunk files present, by chunk number (names of this campaign's chunks only)."""
        out = {}
        for p in self.chunk_folder.glob("chunk-*.parquet"):
            try:
                c = int(p.name[6:12])
            except ValueError:
                continue
            if 0 <= c < self.manifest["n_chunks"] and p.name == chunk_name(c):
                out[c] = p
        return out

    def expected_rows(self, chunk: int) -> int:
        n, size = self.manifest["n_cases"], self.manifest["chunk_size"]
        return min(size, n - chunk * size) * len(self.manifest["controllers"])

    def read_chunk(self, chunk: int):
        """Chunk ``chunk``'s table (its metadata removed) and None, or None and what is wrong
        with the file: unreadable (truncated, emptied, not Parquet), another campaign's (its
        fingerprint differs), another chunk's, or not the rows this chunk must hold."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        path = self.chunk_folder / chunk_name(chunk)
        try:
            table = pq.read_table(path, page_checksum_verification=True)
        except (OSError, ValueError, pa.ArrowException) as exc:
            return None, _unreadable(path, exc)
        meta = table.schema.metadata or {}
        owner = meta.get(CHUNK_CAMPAIGN_KEY, b"").decode(errors="replace")
        if not owner:
            return None, ("carries no campaign fingerprint (not written by this afsmc's "
                          "'campaign run')")
        if owner != self.campaign_id:
            return None, (f"a chunk of another campaign (fingerprint {owner[:12]}..., this "
                          f"folder's campaign {self.campaign_id[:12]}...)")
        index = meta.get(CHUNK_INDEX_KEY, b"").decode(errors="replace")
        if index != str(chunk):
            return None, f"chunk {index or '?'} of this campaign, not chunk {chunk}"
        rows = self.expected_rows(chunk)
        if table.num_rows != rows:
            return None, f"damaged: {table.num_rows} rows, expected {rows}"
        return table.replace_schema_metadata(None), None

    def survey(self, keep: bool = False) -> ChunkSurvey:
        """Every chunk file checked (:meth:`read_chunk`); ``keep``: with their tables."""
        done, bad, tables = set(), {}, {}
        for c in sorted(self.chunk_files()):
            table, why = self.read_chunk(c)
            if why is None:
                done.add(c)
                if keep:
                    tables[c] = table
            else:
                bad[c] = why
        return ChunkSurvey(frozenset(done), bad, tables)

    def done(self) -> set[int]:
        """Chunks whose file is complete and of this campaign."""
        return set(self.survey().done)

    def cases_done(self, done=None) -> int:
        n, size = self.manifest["n_cases"], self.manifest["chunk_size"]
        return sum(min(size, n - c * size) for c in (self.done() if done is None else done))

    def write_chunk(self, chunk: int, table) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = table.replace_schema_metadata({CHUNK_CAMPAIGN_KEY: self.campaign_id.encode(),
                                               CHUNK_INDEX_KEY: str(chunk).encode()})
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd", write_page_checksum=True)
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
    deleted (:attr:`CampaignStore.previous`); one that a killed ``--overwrite`` left aside is
    put back first (:func:`_recover_replaced`). Refuses another campaign's folder, a folder
    without manifest whose chunks are another campaign's, or any other non-empty folder, with
    a message (InputError). Chunk files that are damaged or another campaign's are named in
    :attr:`CampaignStore.notices` (and computed again by the run)."""
    new = manifest_for(plan)
    notices = _recover_replaced(Path(out))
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
            notices += [f"{line}: computed again" for line in
                        store.survey().bad_lines(Path(out))]
            return replace(store, notices=tuple(notices)), True
        raise InputError(f"--out {out}", "", "a new folder, or the output of this same "
                         "campaign to resume it (or --overwrite to replace it and all it "
                         "holds)", f"another campaign's output: {why}")
    created = "new" if not target.exists() else "" if any(target.iterdir()) else "empty"
    resumed = False
    if not created and not overwrite:             # a campaign folder without its manifest
        survey = CampaignStore(target, new).survey()
        foreign = {c: why for c, why in survey.bad.items() if why.startswith(FOREIGN)}
        if foreign:
            c = min(foreign)
            raise InputError(f"--out {out}", "", "a new folder, or the output of this same "
                             "campaign to resume it", f"no {MANIFEST} and "
                             f"{len(foreign)} chunk file(s) of another campaign "
                             f"({Path(out) / CHUNKS / chunk_name(c)}: {foreign[c]}): refusing "
                             "to mix two campaigns in one folder; --overwrite replaces the "
                             "folder and all it holds, or choose another --out")
        resumed = bool(survey.done)
        if survey.done:
            notices.append(f"{Path(out) / MANIFEST} was missing: {len(survey.done)} chunk "
                           "file(s) of this campaign found, resuming (manifest written "
                           "again)")
        notices += [f"{line}: computed again" for line in survey.bad_lines(Path(out))]
    previous = None
    if overwrite and not created:
        held = lock_folder(target, out)           # not while another run writes into it
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}{ASIDE}", dir=target.parent))
        previous = aside / target.name
        try:
            os.replace(target, previous)          # the lock moves with it, still held
        except BaseException:
            shutil.rmtree(aside, ignore_errors=True)
            if held is not None:
                held.close()
            raise
        created = "new"
    else:
        held = None
    try:
        (target / CHUNKS).mkdir(parents=True, exist_ok=True)
        write_json(target / MARKER, {"command": COMMAND, "afsmc": __version__,
                                     "written": new["created"]})
        atomic_write_bytes(target / MANIFEST, (dumps_json(new) + "\n").encode())
        store = CampaignStore(target, new, previous, lock_folder(target, out), created,
                              tuple(notices))
    except BaseException:
        CampaignStore(target, new, previous, None, created).restore_previous()
        raise
    finally:
        if held is not None:
            held.close()
    return store, resumed


def _unreadable(path: Path, exc: BaseException) -> str:
    """Why a chunk file cannot be read, in a few words (pyarrow's message without the path)."""
    try:
        size = path.stat().st_size
    except OSError:
        size = None
    if size == 0:
        return "damaged: an empty file, not a Parquet table"
    if isinstance(exc, OSError) and exc.strerror:
        return f"damaged: not readable ({exc.strerror})"
    msg = " ".join(str(exc).replace(f"'{path}'", "").replace(f"'{path.resolve()}'", "")
                   .split())
    msg = msg.removeprefix("Could not open Parquet input source : ").split(". ")[0][:120]
    return f"damaged: not a complete Parquet table ({size:,} bytes; {msg})"


#: How :meth:`CampaignStore.read_chunk` begins the reason of a chunk that belongs to another
#: campaign (or cannot be told to belong to this one), as against a damaged one.
FOREIGN = ("a chunk of another campaign", "carries no campaign fingerprint")
#: The files a campaign folder holds before its first chunk.
_BOOKKEEPING = {MANIFEST, MARKER, ".lock", CHUNKS}


def _only_bookkeeping(folder: Path) -> bool:
    """Whether ``folder`` holds nothing but a campaign's own files and no chunk."""
    for p in folder.iterdir():
        if p.name.startswith(".") and ".tmp-" in p.name:
            continue
        if p.name not in _BOOKKEEPING:
            return False
        if p.name == CHUNKS and (not p.is_dir() or any(
                not q.name.startswith(".") for q in p.iterdir())):
            return False
    return True


def _recover_replaced(out: Path) -> list[str]:
    """Put back a campaign that ``--overwrite`` moved aside (``.NAME.replaced-*/NAME``) and a
    killed run (SIGKILL) left there: when ``out`` holds no chunk of the new campaign, the old
    folder is moved back into place; when the new campaign had begun, the old one is deleted
    (as the run would have); otherwise it is left where it is and said so. A folder another
    run holds the lock of is not touched. Returns what was done, for the user."""
    target = Path(os.path.abspath(out))
    notices = []
    try:
        asides = sorted(target.parent.glob(f".{target.name}{ASIDE}*"))
    except OSError:
        return notices
    for aside in asides:
        previous = aside / target.name
        if aside.is_symlink() or not (previous / MANIFEST).is_file():
            continue
        locks = []
        try:
            for folder in (previous, target):
                if folder.is_dir() and not folder.is_symlink():
                    locks.append(lock_folder(folder, out))
        except InputError:                        # a run is replacing it right now
            for fh in locks:
                if fh is not None:
                    fh.close()
            continue
        try:
            if not target.exists() or (target.is_dir() and _only_bookkeeping(target)):
                if target.exists():
                    shutil.rmtree(target)
                os.replace(previous, target)
                shutil.rmtree(aside, ignore_errors=True)
                notices.append(f"put back the campaign that an interrupted 'campaign run "
                               f"--overwrite' had moved aside to {previous}")
            elif _has_own_chunk(target):
                shutil.rmtree(aside, ignore_errors=True)
                notices.append(f"deleted {previous}: the campaign an interrupted "
                               "'--overwrite' replaced (the new campaign had begun)")
            else:
                notices.append(f"{previous} holds the campaign an interrupted "
                               f"'--overwrite' moved aside; {out} holds other files, so it "
                               "was left there: move it back yourself if you need it")
        except OSError as exc:
            notices.append(f"{previous} holds the campaign an interrupted '--overwrite' moved "
                           f"aside; putting it back failed ({exc.strerror or exc})")
        finally:
            for fh in locks:
                if fh is not None:
                    fh.close()
    return notices


def _has_own_chunk(folder: Path) -> bool:
    try:
        return bool(CampaignStore(folder, read_manifest(folder)).done())
    except (InputError, KeyError, TypeError):
        return False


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
        The finished chunks' rows (with ``allow_partial``, a damaged chunk file or one of
        another campaign is left out as unfinished).

    Raises
    ------
    InputError
        For an unknown ``as_``, a damaged chunk file or one of another campaign, an
        unfinished campaign (without ``allow_partial``), or one with no finished chunk.
    """
    import pyarrow as pa
    if as_ not in ("pandas", "arrow"):
        raise InputError("<argument>", "as_", "\"pandas\" or \"arrow\"", repr(as_))
    store = open_existing(folder)
    survey = store.survey(keep=True)
    done = sorted(survey.done)
    total = store.manifest["n_chunks"]
    if survey.bad and not allow_partial:
        again = "; run the same 'afsmc campaign run' again to compute it again"
        if len(survey.bad) == 1:
            (c, why), = survey.bad.items()
            raise InputError(str(Path(folder) / CHUNKS / chunk_name(c)), "", "a chunk file "
                             "of this campaign, complete and readable", why + again)
        raise InputError(str(Path(folder) / CHUNKS), "", "chunk files of this campaign, "
                         "complete and readable", "; ".join(survey.bad_lines(Path(folder)))
                         + again.replace("it again", "them again"))
    if len(done) < total and not allow_partial:
        raise InputError(str(folder), "", "a finished campaign (in Python, load(DIR, "
                         "allow_partial=True) reads the finished chunks)",
                         f"{len(done)} of {total} chunks done; run the same 'afsmc campaign "
                         "run' again to finish it")
    if not done:
        raise InputError(str(folder), "", "a campaign with at least one finished chunk",
                         "none finished yet")
    table = pa.concat_tables([survey.tables[c] for c in done])
    return table if as_ == "arrow" else table.to_pandas()
