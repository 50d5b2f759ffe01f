"""Python entry point of the batch simulator: :func:`simulate` -> :class:`SimResult`."""
from __future__ import annotations

import enum
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..control.controllers import _SlidingController
from ..errors import InputError
from ..models import LinearModel, Uncertainty, no_uncertainty
from . import closed_loop as cl
from .online_metrics import METRIC_NAMES
from .plant import plant_batch


class RunStatus(str, enum.Enum):
    """How a scenario ended."""

    OK = "ok"
    DIVERGED_NONFINITE = "diverged (non-finite state or control)"
    DIVERGED_BOUND = "diverged (state beyond the divergence bound)"


_STATUS = {cl.STATUS_OK: RunStatus.OK, cl.STATUS_NONFINITE: RunStatus.DIVERGED_NONFINITE,
           cl.STATUS_BOUND: RunStatus.DIVERGED_BOUND}


@dataclass(frozen=True)
class SimResult:
    """Outcome of a batch run.

    Attributes
    ----------
    status : tuple of RunStatus, one per scenario
    t_diverged : ndarray   time of divergence (s); ``inf`` for runs that ended OK
    metrics : dict[str, ndarray]   see :mod:`afsmc.sim.online_metrics`
    log : ndarray or None  (n, samples, len(LOG_COLUMNS)); rows past ``n_logged`` are unused
    n_logged : ndarray     logged samples per scenario (fewer if it diverged)
    window : (t0, t1)      window of E_z, E_u, E_s
    """

    status: tuple[RunStatus, ...]
    t_diverged: np.ndarray
    metrics: dict[str, np.ndarray]
    log: np.ndarray | None
    n_logged: np.ndarray
    window: tuple[float, float]

    @property
    def ok(self) -> np.ndarray:
        return np.array([s is RunStatus.OK for s in self.status])

    def message(self, i: int = 0) -> str:
        st = self.status[i]
        return st.value if st is RunStatus.OK else f"{st.value} at t = {self.t_diverged[i]:.4f} s"

    def series(self, i: int = 0) -> dict[str, np.ndarray]:
        """Logged columns of scenario i, up to divergence if it diverged."""
        if self.log is None:
            raise ValueError("this run was simulated with log=False")
        rows = self.log[i, : self.n_logged[i]]
        return {name: rows[:, k] for k, name in enumerate(cl.LOG_COLUMNS)}

    def scenario_metrics(self, i: int = 0) -> dict[str, float]:
        return {k: float(v[i]) for k, v in self.metrics.items()}


def _run_threaded(n: int, workers: int | None, args: tuple) -> None:
    """Run the compiled kernel over contiguous slices of the batch, one thread each (the kernel
    releases the GIL). Results do not depend on the number of workers."""
    workers = max(1, min(n, workers or os.cpu_count() or 1))
    edges = np.linspace(0, n, workers + 1).astype(int)
    if workers == 1:
        cl.run_batch(0, n, *args)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for f in [pool.submit(cl.run_batch, int(a), int(b), *args)
                  for a, b in zip(edges[:-1], edges[1:])]:
            f.result()


def _batch(x, n, shape, key):
    arr = np.asarray(x, dtype=float)
    if arr.shape == shape:
        arr = np.broadcast_to(arr, (n, *shape))
    if arr.shape != (n, *shape) or not np.all(np.isfinite(arr)):
        raise InputError("<argument>", key, f"finite values of shape {shape} or {(n, *shape)}",
                         f"shape {arr.shape}")
    return np.ascontiguousarray(arr)


def simulate(model: LinearModel, controller: _SlidingController, x0, z_ref=0.0,
             uncertainty: Uncertainty | Sequence[Uncertainty] | None = None, t_end: float = 50.0,
             dt: float = 1e-3, log: bool = True, log_every: int = 1,
             window: tuple[float, float | None] = (0.0, None), bound: float = 1e4,
             workers: int | None = None) -> SimResult:
    """Simulate one or many closed-loop scenarios of eq. (5) under ``controller``.

    Parameters
    ----------
    x0 : (4,) or (n, 4)   initial states [w, q, theta, z]
    z_ref : float or (n,)  depth reference (m)
    uncertainty : one Uncertainty for all, a sequence of n, or None (nominal, eq. (4))
    t_end, dt : float      duration and RK4 step (s); the controller's dt must be a whole
                           multiple of dt (zero-order hold in between)
    log, log_every : store every ``log_every``-th sample (False: metrics only, O(n) memory)
    window : (t0, t1)      window of E_z, E_u, E_s (t1 None: t_end)
    bound : float          a state component beyond this magnitude is a divergence
    workers : int or None  threads (cores) for the batch; None: all cores
    """
    x0a = np.asarray(x0, dtype=float)
    n = 1 if x0a.ndim == 1 else x0a.shape[0]
    x0b = _batch(x0a, n, (4,), "x0")
    zr = _batch(np.asarray(z_ref, dtype=float), n, (), "z_ref")
    if uncertainty is None:
        uncertainty = no_uncertainty()
    uncs = [uncertainty] * n if isinstance(uncertainty, Uncertainty) else list(uncertainty)
    if len(uncs) != n:
        raise InputError("<argument>", "uncertainty", f"one Uncertainty or {n}", str(len(uncs)))
    for key, val in (("t_end", t_end), ("dt", dt), ("bound", bound)):
        if not (math.isfinite(val) and val > 0):
            raise InputError("<argument>", key, "a finite number > 0", repr(val))
    ratio = round(controller.dt / dt)
    if ratio < 1 or abs(ratio * dt - controller.dt) > 1e-9 * controller.dt:
        raise InputError("<argument>", "dt", f"a divisor of the controller period "
                         f"{controller.dt} s", repr(dt))
    if not (isinstance(log_every, int) and log_every >= 1):
        raise InputError("<argument>", "log_every", "an integer >= 1", repr(log_every))
    n_steps = int(round(t_end / dt))
    t0, t1 = float(window[0]), float(t_end if window[1] is None else window[1])
    n_rows = n_steps // log_every + 1 if log else 0
    logs = np.full((n, n_rows, len(cl.LOG_COLUMNS)), np.nan)
    metrics = np.empty((n, len(METRIC_NAMES)))
    status = np.empty(n, dtype=np.int64)
    t_div = np.empty(n)
    n_logged = np.empty(n, dtype=np.int64)
    sa, ap = controller.arrays
    args = (plant_batch(model, uncs), int(controller.kind), sa, ap, x0b, zr, n_steps, float(dt),
            int(ratio), int(log_every), t0, t1, float(bound), logs, metrics, status, t_div,
            n_logged)
    _run_threaded(n, workers, args)
    st = tuple(_STATUS[int(s)] for s in status)
    t_div = np.where(status == cl.STATUS_OK, np.inf, t_div)
    return SimResult(st, t_div, {k: metrics[:, j] for j, k in enumerate(METRIC_NAMES)},
                     logs if log else None, n_logged, (t0, t1))
