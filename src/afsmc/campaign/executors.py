"""Where chunks run: in this process on all cores (default), or on a Dask cluster.

Both call the same :func:`afsmc.campaign.chunk.run_chunk`; results are identical whichever
runs them. An executor is an object with ``run(plan, chunks)`` that yields ``(chunk, table)``
as chunks finish, in any order.
"""
from __future__ import annotations

import logging
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Iterator, Sequence

import numpy as np

from .. import __version__
from ..errors import InputError
from .chunk import fly_chunk, prepare_chunk, run_chunk
from .plan import CampaignPlan


class LocalExecutor:
    """Chunks one after another in this process, each on ``workers`` threads (default: all
    cores) through the compiled batch kernel; while a chunk flies, a helper thread prepares
    the next (its scenarios, trims and designs), so the cores do not wait for it. Ctrl-C
    stops the chunk in flight within a few milliseconds (it is discarded) and propagates.

    Parameters
    ----------
    workers : int, optional
        Threads per chunk (>= 1); default the number of cores.
    """

    def __init__(self, workers: int | None = None):
        if workers is not None and not (isinstance(workers, int) and workers >= 1):
            raise InputError("--workers", "", "an integer >= 1", repr(workers))
        self.workers = workers or os.cpu_count() or 1

    def describe(self) -> str:
        """Where the chunks run, for the progress line.

        Returns
        -------
        str
            ``"in-process, N thread(s)"``.
        """
        return f"in-process, {self.workers} thread(s)"

    def run(self, plan: CampaignPlan, chunks: Sequence[int]) -> Iterator[tuple[int, object]]:
        """Fly ``chunks`` of ``plan`` one after another, preparing the next meanwhile.

        Parameters
        ----------
        plan : CampaignPlan
            The campaign.
        chunks : sequence of int
            The chunks to run.

        Yields
        ------
        chunk : int
            A chunk, in the order given.
        table : pyarrow.Table
            Its table (:func:`afsmc.campaign.chunk.fly_chunk`).
        """
        stop = np.zeros(1, dtype=np.int64)
        chunks = list(chunks)
        helper = ThreadPoolExecutor(max_workers=1)
        try:
            ahead = helper.submit(prepare_chunk, plan, chunks[0], stop) if chunks else None
            for j, c in enumerate(chunks):
                prepared = ahead.result()
                ahead = helper.submit(prepare_chunk, plan, chunks[j + 1], stop) \
                    if j + 1 < len(chunks) else None
                yield c, fly_chunk(plan, prepared, self.workers, stop)
        finally:
            # done, Ctrl-C or an error: the next chunk's preparation stops at its next case
            stop[0] = 1
            helper.shutdown(wait=False, cancel_futures=True)


def _dask_chunk(plan: CampaignPlan, chunk: int):
    """What a Dask worker runs: one chunk on one thread (the cluster gives the parallelism),
    and the afsmc version that computed it."""
    return __version__, chunk, run_chunk(plan, chunk, workers=1)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler / --local-cluster", "", "the optional Dask extra "
                         "(pip install 'afsmc[dask]', i.e. dask[distributed])",
                         "dask.distributed is not installed") from None
    return distributed


class DaskExecutor:
    """Chunks as tasks on a Dask distributed cluster: an existing scheduler (``address``,
    e.g. ``tcp://10.0.0.5:8786``) or a local cluster of ``local_workers`` worker processes
    started for the run. The workers need the same afsmc version (checked per chunk); the
    driver writes every file, so the workers need no access to the output folder. A base
    scenario or parameter file given by path must be readable at that path on the
    workers.

    Parameters
    ----------
    address : str, optional
        The address of a running scheduler.
    local_workers : int, optional
        Worker processes of a local cluster (>= 1). Exactly one of the two is given.

    Raises
    ------
    InputError
        For neither or both of the two, a bad number of workers, or without
        ``dask.distributed`` installed.
    """

    def __init__(self, address: str | None = None, local_workers: int | None = None):
        if (address is None) == (local_workers is None):
            raise InputError("--scheduler / --local-cluster", "", "one of the two", "both"
                             if address is not None else "neither")
        if local_workers is not None and not (isinstance(local_workers, int)
                                              and local_workers >= 1):
            raise InputError("--local-cluster", "", "a number of worker processes >= 1",
                             repr(local_workers))
        self.address, self.local_workers = address, local_workers
        self.distributed = _import_distributed()

    def describe(self) -> str:
        """Where the chunks run, for the progress line.

        Returns
        -------
        str
            The scheduler's address or the size of the local cluster.
        """
        return (f"Dask scheduler {self.address}" if self.address
                else f"local Dask cluster of {self.local_workers} worker process(es)")

    def start(self) -> None:
        """Reach the scheduler (or start the local cluster) now, before the campaign folder
        is created or changed: an unreachable ``--scheduler`` is refused and nothing is
        written. :meth:`run` starts it itself when this was not called.

        Raises
        ------
        InputError
            For a scheduler that cannot be reached.
        """
        if getattr(self, "_client_cluster", None) is None:
            with _quiet_dask():
                self._client_cluster = self._connect()

    def close(self) -> None:
        """Close the client (and a local cluster), if started."""
        pair = getattr(self, "_client_cluster", None)
        self._client_cluster = None
        if pair is not None:
            client, cluster = pair
            with _quiet_dask():
                client.close()
                if cluster is not None:
                    cluster.close()

    def _connect(self):
        d = self.distributed
        if self.address is not None:
            try:
                return d.Client(self.address, timeout="20s"), None
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError("--scheduler", "", "the address of a running Dask scheduler",
                                 f"{self.address!r}: {exc}") from None
        cluster = d.LocalCluster(n_workers=self.local_workers, threads_per_worker=1,
                                 processes=True, dashboard_address=None,
                                 silence_logs=QUIET_LEVEL)
        try:
            return d.Client(cluster), cluster
        except BaseException:
            cluster.close()
            raise

    def run(self, plan: CampaignPlan, chunks: Sequence[int]) -> Iterator[tuple[int, object]]:
        """Submit ``chunks`` of ``plan`` to the cluster (one task per chunk, one thread
        each) and yield them as they finish; unfinished tasks are cancelled at the end, and
        the client (and a local cluster) closed, unless :meth:`start` opened it (then
        :meth:`close` does). Dask's own log lines and warnings below errors are not shown
        (a task's error reaches this driver as the task's exception).

        Parameters
        ----------
        plan : CampaignPlan
            The campaign (scattered to every worker).
        chunks : sequence of int
            The chunks to run.

        Yields
        ------
        chunk : int
            A chunk, in the order they finish.
        table : pyarrow.Table
            Its table (:func:`afsmc.campaign.chunk.run_chunk`).

        Raises
        ------
        InputError
            For a scheduler that cannot be reached, or a worker running another afsmc
            version.
        """
        started_here = getattr(self, "_client_cluster", None) is None
        self.start()
        client, _ = self._client_cluster
        futures = []
        try:
            with _quiet_dask():
                remote = client.scatter(plan, broadcast=True)
                futures = [client.submit(_dask_chunk, remote, c, pure=False) for c in chunks]
                for fut in self.distributed.as_completed(futures):
                    version, c, table = fut.result()
                    if version != __version__:
                        raise InputError("--scheduler", "", f"workers running afsmc "
                                         f"{__version__}", f"a worker running afsmc {version}")
                    yield c, table
                    fut.release()
        finally:
            for fut in futures:
                fut.cancel()
            if started_here:
                self.close()


#: The level below which Dask's loggers (scheduler, nannies, the workers of a local
#: cluster, the client) are silent during a run: their warnings ("Event loop was
#: unresponsive", "Port 8787 is already in use", ...) are not the user's concern; errors
#: still show, and a failed task's exception reaches the driver.
QUIET_LEVEL = logging.ERROR


@contextmanager
def _quiet_dask():
    """Dask's loggers at QUIET_LEVEL and its Python warnings ignored, in this process, for
    the block (restored after)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "dask", "tornado")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(QUIET_LEVEL, lg.getEffectiveLevel()))
    try:
        with warnings.catch_warnings():
            for module in (r"distributed(\..*)?$", r"dask(\..*)?$", r"tornado(\..*)?$"):
                warnings.filterwarnings("ignore", module=module)
            yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
