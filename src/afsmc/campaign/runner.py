"""``afsmc campaign run``: plan, open (or resume) the folder, run the missing chunks, summarise."""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .executors import LocalExecutor
from .plan import CampaignPlan
from .store import CampaignStore, open_store


@dataclass(frozen=True)
class CampaignOutcome:
    """What a run did: chunks computed now, chunks done before (resumed), total, the
    folder and the files of the summary.

    Attributes
    ----------
    computed : int
        Chunks computed by this run.
    resumed : int
        Chunks found done in the folder (a resumed run).
    total : int
        The campaign's chunks.
    folder : Path
        The campaign folder.
    summary_files : tuple of Path
        The summary's files (none when the summary was not written).
    """

    computed: int
    resumed: int
    total: int
    folder: Path
    summary_files: tuple[Path, ...]


def run_campaign(plan: CampaignPlan, out, *, executor=None, overwrite: bool = False,
                 progress: bool = True, summary: bool = True,
                 after_chunk: Callable[[int], None] | None = None) -> CampaignOutcome:
    """Run every missing chunk of ``plan`` into the folder ``out`` (created, or resumed when
    it holds this campaign) with ``executor`` (default :class:`LocalExecutor`), then write
    the summary (unless not ``summary``). ``after_chunk(c)`` is called after chunk c's file is in place (for
    tests). Ctrl-C (KeyboardInterrupt) leaves every finished chunk in place.

    Parameters
    ----------
    plan : CampaignPlan
        The campaign (:func:`afsmc.campaign.make_plan`, :func:`afsmc.campaign.load_plan`).
    out : str or Path
        The campaign folder: new, or this campaign's to resume it.
    executor : LocalExecutor or DaskExecutor, optional
        Where the chunks run; default a :class:`LocalExecutor` on every core.
    overwrite : bool
        Replace the folder and all it holds (moved aside, and discarded once the first new
        chunk is written; restored if the run stops before that).
    progress : bool
        Show a progress bar on stderr.
    summary : bool
        Write the summary at the end.
    after_chunk : callable, optional
        Called with each chunk's index once its file is in place.

    Returns
    -------
    CampaignOutcome
        The chunks computed and resumed, the total, the folder and the summary's files.

    Raises
    ------
    InputError
        For a folder that holds another campaign's output or anything else (without
        ``overwrite``).
    """
    from tqdm import tqdm

    from .summary import write_summary
    executor = executor or LocalExecutor()
    start = getattr(executor, "start", None)
    if start is not None:
        start()                   # a Dask scheduler is reached before the folder is touched
    try:
        store, _ = open_store(Path(out), plan, overwrite)
    except BaseException:
        _stop(executor)
        raise
    for line in store.notices:
        print(f"afsmc: {line}", file=sys.stderr)
    written = False
    try:
        done_before = store.survey().done
        todo = [c for c in range(plan.n_chunks) if c not in done_before]
        bar = tqdm(total=plan.n_cases, initial=store.cases_done(done_before), unit="case",
                   file=sys.stderr, disable=not progress, desc=plan.spec.name,
                   dynamic_ncols=True)
        computed = 0
        try:
            for c, table in executor.run(plan, todo):
                store.write_chunk(c, table)
                if not written:
                    written = True
                    store.discard_previous()     # --overwrite: the old folder goes now
                computed += 1
                bar.update(len(plan.chunk_cases(c)))
                if after_chunk is not None:
                    after_chunk(c)
        finally:
            bar.close()
        store.discard_previous()
        files = write_summary(store, progress=progress) if summary else []
    except BaseException:
        if not written:
            store.restore_previous()             # nothing new: --out as it was
        raise
    finally:
        store.release()
        _stop(executor)
    return CampaignOutcome(computed, len(done_before), plan.n_chunks, store.folder,
                           tuple(files))


def _stop(executor) -> None:
    stop = getattr(executor, "close", None)
    if stop is not None:
        stop()


def status_line(store: CampaignStore) -> str:
    """One line: cases and chunks done, the campaign's controllers and seed, finished or
    not; every chunk file is read, and a damaged one or another campaign's is named."""
    m = store.manifest
    survey = store.survey()
    done = survey.done
    line = (f"{m['campaign']}: {store.cases_done(done):,} of {m['n_cases']:,} cases done "
            f"({len(done)} of {m['n_chunks']} chunks of {m['chunk_size']}); controllers "
            f"{', '.join(m['controllers'])}; seed {m['seed']}; ")
    if survey.bad:
        return line + (f"unfinished: {len(survey.bad)} chunk file(s) not counted: "
                       + "; ".join(survey.bad_lines(store.folder))
                       + "; run the same 'afsmc campaign run' again to compute them again")
    return line + ("finished" if len(done) == m["n_chunks"] else "unfinished: run the same "
                   "'afsmc campaign run' again to resume")
