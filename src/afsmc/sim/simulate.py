"""Python entry point of the batch simulator: :func:`simulate` -> :class:`SimResult`."""
from __future__ import annotations

import enum
import math
import os
import threading
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..control.contract import INFO_SIZE, Controller
from ..errors import InputError
from ..models import (ORIGIN, Disturbance, LinearModel, NonlinearModel, SixDofModel,
                      SurgeModel, Uncertainty, linear_model, no_uncertainty)
from ..params import VehicleParams
from . import closed_loop as cl
from . import lockstep
from .actuator import Fins
from .missions import MISSION_SEABED, Mission, profile
from .online_metrics import METRIC_NAMES
from .lanes import LANES, lanes_apply
from .plant import N_STATE, PlantKind, plant_batch, plant_cache
from .options import SimOptions
from .sensors import Sensors, sensor_batch
from .navigation import NAV_LOG_COLUMNS, NAV_METRIC_NAMES, Fault, NavArrays, nav_batch
from ..estimators.contract import Estimator
from .sixdof_plant import HeadingPlan, initial_state, sixdof_batch
from . import surge_plant


class RunStatus(str, enum.Enum):
    """How a scenario ended."""

    OK = "ok"
    DIVERGED_NONFINITE = "diverged (non-finite state or control)"
    DIVERGED_BOUND = "diverged (state beyond the divergence bound)"
    DIVERGED_PITCH = "diverged (pitch beyond the attitude limit: control lost)"
    INTERRUPTED = "interrupted"
    TRACKING_LOST = "tracking lost (depth error beyond the tolerance for too long)"
    BROKE_SURFACE = "broke the surface (hull out of the water)"
    STRUCK_SEABED = "struck the seabed"
    ESTIMATOR_DIVERGED = "estimator diverged (non-finite estimate or covariance)"


#: The statuses of a contact with the sea surface or the seabed.
CONTACT_STATUSES = (RunStatus.BROKE_SURFACE, RunStatus.STRUCK_SEABED)

_STATUS = {cl.STATUS_OK: RunStatus.OK, cl.STATUS_NONFINITE: RunStatus.DIVERGED_NONFINITE,
           cl.STATUS_BOUND: RunStatus.DIVERGED_BOUND, cl.STATUS_PITCH: RunStatus.DIVERGED_PITCH,
           cl.STATUS_INTERRUPTED: RunStatus.INTERRUPTED,
           cl.STATUS_TRACKING_LOST: RunStatus.TRACKING_LOST,
           cl.STATUS_SURFACE: RunStatus.BROKE_SURFACE, cl.STATUS_SEABED: RunStatus.STRUCK_SEABED,
           cl.STATUS_ESTIMATOR: RunStatus.ESTIMATOR_DIVERGED}


def status_of(code: int) -> RunStatus:
    """The :class:`RunStatus` of a kernel status code (``closed_loop.STATUS_*``)."""
    return _STATUS[int(code)]


#: Share of the available memory a log may take before :func:`simulate` refuses to start.
LOG_MEMORY_SHARE = 0.5


@dataclass(frozen=True)
class SimResult:
    """Outcome of a batch run.

    Attributes
    ----------
    status : tuple of RunStatus, one per scenario
    t_diverged : ndarray   time of divergence, or of the loss of tracking (s); ``inf`` for runs
                           that ended OK
    metrics : dict[str, ndarray]   see :mod:`afsmc.sim.online_metrics`
    log : ndarray or None  (n, samples, columns), float64 or float32; rows past ``n_logged``
                           are unused; column k is ``log_names[k]`` (default: every column of
                           ``cl.LOG_COLUMNS``, in that order)
    n_logged : ndarray     logged samples per scenario (fewer if it diverged)
    window : (t0, t1)      window of E_z, E_u, E_s
    controller : str       the controller's name (``Controller.name``)
    info_names : tuple of str   names of the controller's logged internals (``series`` keys)
    sliding_variable : bool     the first internal is a sliding variable s (E_s applies)
    log_names : tuple of str   names of the log's columns (the controller's internals by
                           their names; unused internal slots "info<k>")
    kernel_cpu_s : float   CPU seconds the compiled kernel's threads spent (thread CPU time,
                           summed over the threads; a compilation in this call included): what
                           the batch cost, whatever else shares the cores
    surface_z : float      the depth above which the hull was out of the water
                           (``SimOptions.surface_z``; -inf: no surface)
    on_contact : str       what a contact with the surface or the seabed did
                           (``SimOptions.on_contact``): "stop" ended the run there, "fly_on"
                           flew on to the end (:attr:`flew_to_end`)
    """

    status: tuple[RunStatus, ...]
    t_diverged: np.ndarray
    metrics: dict[str, np.ndarray]
    log: np.ndarray | None
    n_logged: np.ndarray
    window: tuple[float, float]
    controller: str = ""
    info_names: tuple[str, ...] = ()
    sliding_variable: bool = True
    kernel_cpu_s: float = math.nan
    log_names: tuple[str, ...] = ()
    on_contact: str = "stop"
    surface_z: float = -math.inf

    @property
    def ok(self) -> np.ndarray:
        """Per scenario, whether it ended OK (:attr:`RunStatus.OK`): a bool array (n,)."""
        return np.array([s is RunStatus.OK for s in self.status])

    @property
    def flew_to_end(self) -> np.ndarray:
        """Per scenario, whether it flew the whole duration, so that its metrics cover the
        whole run: it ended OK, lost tracking (which flies on), or touched the surface or
        the seabed with ``on_contact`` "fly_on". A bool array (n,)."""
        flies_on = ((RunStatus.OK, RunStatus.TRACKING_LOST)
                    + (CONTACT_STATUSES if self.on_contact == "fly_on" else ()))
        return np.array([s in flies_on for s in self.status])

    def message(self, i: int = 0) -> str:
        """How scenario ``i`` ended, in words.

        Parameters
        ----------
        i : int
            The scenario of the batch.

        Returns
        -------
        str
            The status's text ("ok"), or for a run that did not end OK the text and when,
            e.g. "diverged (non-finite state or control) at t = 12.3450 s"; a contact flown
            on (``on_contact`` "fly_on") says so.
        """
        st = self.status[i]
        if st is RunStatus.OK:
            return st.value
        text = f"{st.value} at t = {self.t_diverged[i]:.4f} s"
        if st in CONTACT_STATUSES and self.flew_to_end[i]:
            text += ", flown on to the end (on_contact = fly_on)"
        return text

    def series(self, i: int = 0) -> dict[str, np.ndarray]:
        """Logged columns of scenario i, up to divergence if it diverged: the plant's and the
        reference's (``cl.LOG_COLUMNS``) and the controller's internals by their names.

        Parameters
        ----------
        i : int
            The scenario of the batch.

        Returns
        -------
        dict of str to ndarray
            Column name -> its ``n_logged[i]`` samples (views of the log), for the columns
            kept (``log_names``; unused internal slots left out).

        Raises
        ------
        ValueError
            If the run was simulated without a log (``log=False``).
        """
        if self.log is None:
            raise ValueError("this run was simulated with log=False")
        rows = self.log[i, : self.n_logged[i]]
        names = self.log_names or resolve_log_columns(None, self.info_names)[1]
        unused = {f"info{k}" for k in range(len(self.info_names), INFO_SIZE)}
        return {name: rows[:, k] for k, name in enumerate(names) if name not in unused}

    def scenario_metrics(self, i: int = 0) -> dict[str, float]:
        """The online metrics of scenario ``i`` (:mod:`afsmc.sim.online_metrics`).

        Parameters
        ----------
        i : int
            The scenario of the batch.

        Returns
        -------
        dict of str to float
            Metric name -> its value for scenario ``i`` (the ``metrics`` arrays' entry i).
        """
        return {k: float(v[i]) for k, v in self.metrics.items()}


#: A batch of at least this many scenarios whose plant the lanes cover
#: (:func:`afsmc.sim.lanes.lanes_apply`) runs in lockstep (:mod:`afsmc.sim.lockstep`); a
#: smaller one (a single run) on the scalar kernel, which a lockstep block's idle lanes would
#: only slow down.
MIN_LOCKSTEP = 2 * LANES


def batch_kernel(controller: Controller, plant, n: int, navigation: bool = False,
                 estimator: Estimator | None = None):
    """(kernel, per-thread scratch factory, slice alignment) for a batch of n scenarios of
    ``plant`` (a :class:`afsmc.sim.plant.PlantBatch`) under ``controller``: the lockstep
    kernel when its lanes cover the plant and the batch has at least MIN_LOCKSTEP
    scenarios, else the scalar one (always for a run with navigation,
    :mod:`afsmc.sim.navigation`). Both give every scenario the same numbers, bit for bit
    (tested)."""
    if n >= MIN_LOCKSTEP and lanes_apply(plant) and not navigation:
        return (cl.kernel_for(controller, lockstep.run_lanes),
                lambda: lockstep.lanes_workspace(cl.workspace(controller)), LANES)
    return (cl.kernel_for(controller, estimator=estimator),
            lambda: (cl.workspace(controller), plant_cache(plant)), 1)


def _slice_edges(n: int, workers: int, align: int) -> np.ndarray:
    """Edges of ``workers`` contiguous slices of n scenarios, at multiples of ``align``
    (but the last), as even as that allows."""
    blocks = -(-n // align)
    edges = np.linspace(0, blocks, workers + 1).astype(int) * align
    edges[-1] = n
    return np.minimum(edges, n)


def _run_threaded(n: int, workers: int | None, kernel, scratch, args: tuple,
                  stop: np.ndarray | None = None, align: int = 1) -> float:
    """Run the compiled kernel over contiguous slices of the batch (their edges multiples of
    ``align``), one daemon thread each (the kernel releases the GIL), each with its own
    ``scratch()`` (the kernel's last arguments). Results do not depend on the number of
    workers. The calling thread only waits, so Ctrl-C reaches it at once: it raises the
    kernel's stop flag, the threads end within a few thousand steps, and KeyboardInterrupt
    propagates. Returns the threads' CPU seconds (summed)."""
    workers = max(1, min(-(-n // align), workers or os.cpu_count() or 1))
    edges = _slice_edges(n, workers, align)
    stop = np.zeros(1, dtype=np.int64) if stop is None else stop
    errors: list[BaseException] = []
    cpu: list[float] = []

    def work(lo: int, hi: int) -> None:
        c0 = time.thread_time()
        try:
            kernel(lo, hi, *args, stop, *scratch())
        except BaseException as exc:    # noqa: BLE001 - re-raised in the calling thread
            errors.append(exc)
        cpu.append(time.thread_time() - c0)

    threads = [threading.Thread(target=work, args=(int(a), int(b)), daemon=True)
               for a, b in zip(edges[:-1], edges[1:])]
    try:
        for t in threads:
            t.start()
        for t in threads:
            while t.is_alive():
                t.join(0.05)
    except KeyboardInterrupt:
        stop[0] = 1
        for t in threads:
            if t.is_alive():
                t.join(1.0)
        raise
    if errors:
        raise errors[0]
    return float(sum(cpu))


#: Under an address-space limit: what the process still maps after the check besides its
#: data (compiled code, matplotlib and pyarrow loaded later), and per core (a thread's glibc
#: malloc arena, 64 MiB of address space, and its 8 MiB stack).
_AS_RESERVE, _AS_RESERVE_PER_CORE = 256 * 2**20, 72 * 2**20
#: The share of the address-space headroom left to data: a logged run's address space grew
#: 2.3 times its log (its resident memory 2.05 times; measured on paper Case 2, 1,000 and
#: 3,000 s logged, CSV), more than the 2x a log may count on (LOG_MEMORY_SHARE).
_AS_DATA_SHARE = 0.8


def _address_space_limit() -> int | None:
    """The soft RLIMIT_AS (``ulimit -v``, ``prlimit --as``) in bytes; None: unlimited."""
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (ImportError, OSError, ValueError, AttributeError):
        return None
    return None if soft == resource.RLIM_INFINITY or soft < 0 else int(soft)


def _address_space_used() -> int | None:
    """This process's address space now (VmSize), in bytes; None where unknown."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def _address_space_headroom(soft: int) -> int:
    """Bytes of data that fit under the address-space limit ``soft`` (see _AS_RESERVE)."""
    used = _address_space_used()
    if used is None:
        used = 2**30                             # a Python with numpy and numba loaded
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    free = soft - used - _AS_RESERVE - _AS_RESERVE_PER_CORE * cores
    return max(0, int(_AS_DATA_SHARE * free))


def memory_limit_note() -> str:
    """The address-space limit, as a refusal names it ("" when there is none).

    Returns
    -------
    str
        E.g. ``" under the address-space limit (ulimit -v) of 6.00 GiB"``.
    """
    soft = _address_space_limit()
    return "" if soft is None else \
        f" under the address-space limit (ulimit -v) of {soft / 2**30:.2f} GiB"


def available_memory() -> int:
    """Bytes of memory available to a new allocation: MemAvailable on Linux (else the free
    physical pages), and no more than the process's address-space limit (RLIMIT_AS,
    ``ulimit -v``) leaves for data.

    Under that limit what counts is address space, not resident memory: the headroom is the
    limit less the process's address space now (VmSize), less what it still maps besides
    its data (:data:`_AS_RESERVE`, and per core a malloc arena and a stack), of which
    :data:`_AS_DATA_SHARE`. Before (hardening issue 41, item 3), the whole headroom counted:
    under ``prlimit --as=3GiB`` a run whose 1.2 GiB log passed the check flew for 4 min 50 s
    and then ran out of memory writing its files (its address space peaked at about
    0.65 GiB + 2.3 times the log).

    Returns
    -------
    int
        Bytes (0 when the limit leaves nothing).
    """
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = 4 * 2**30
    soft = _address_space_limit()
    if soft is not None:
        avail = min(avail, _address_space_headroom(soft))
    return avail


def resolve_log_columns(columns: Sequence[str] | None, info_names: Sequence[str],
                        source: str = "<argument>", key: str = "log_columns",
                        navigation: bool = False) -> tuple[tuple[int, ...], tuple[str, ...]]:
    """(indices into ``cl.LOG_COLUMNS``, names) of the columns a log keeps: all of them when
    ``columns`` is None (the navigation columns only for a run with ``navigation``); else
    "t" and the named ones, in that order. Names: the plant's and the reference's
    (``cl.LOG_COLUMNS`` up to the internals), the controller's ``info_names`` and, with
    ``navigation``, ``NAV_LOG_COLUMNS``. Raises InputError (``source``, ``key``) for an
    unknown or repeated name."""
    base = cl.LOG_COLUMNS[:cl.L_INFO]
    nav = NAV_LOG_COLUMNS if navigation else ()
    if columns is None:
        names = base + tuple(info_names) + tuple(f"info{k}" for k in
                                                 range(len(info_names), INFO_SIZE)) + nav
        return tuple(range(cl.L_NAV + len(nav))), names
    known = {name: k for k, name in enumerate(base)}
    known.update({name: cl.L_INFO + k for k, name in enumerate(info_names)})
    known.update({name: cl.L_NAV + k for k, name in enumerate(nav)})
    if not isinstance(columns, (list, tuple)) or not all(isinstance(c, str) for c in columns):
        raise InputError(source, key, "a list of column names", repr(columns))
    picked = ["t"] + [c for c in columns if c != "t"]
    for c in picked:
        if c not in known:
            raise InputError(source, key, f"names from {', '.join(known)}", repr(c))
    if len(set(picked)) != len(picked):
        raise InputError(source, key, "each name once", repr(list(columns)))
    return tuple(known[c] for c in picked), tuple(picked)


def log_bytes(n: int, n_steps: int, log_every: int, columns: int = len(cl.LOG_COLUMNS),
              itemsize: int = 8) -> int:
    """Memory of a log of n scenarios over n_steps steps, every log_every-th sample, of
    ``columns`` numbers of ``itemsize`` bytes."""
    return n * (n_steps // log_every + 1) * columns * itemsize


def check_log_memory(n: int, n_steps: int, log_every: int, source: str = "<argument>",
                     key: str = "log", remedy: str = "use log=False (metrics only) or a "
                     "larger log_every (keep every k-th sample)",
                     columns: int = len(cl.LOG_COLUMNS), itemsize: int = 8) -> None:
    """Refuse (InputError) a log larger than LOG_MEMORY_SHARE of the available memory."""
    need, avail = log_bytes(n, n_steps, log_every, columns, itemsize), available_memory()
    if need > LOG_MEMORY_SHARE * avail:
        rows = n_steps // log_every + 1
        raise InputError(source, key, f"a log that fits in memory (at most "
                         f"{LOG_MEMORY_SHARE * avail / 2**30:.2f} GiB of the "
                         f"{avail / 2**30:.2f} GiB available{memory_limit_note()})",
                         f"{n} scenario(s) x {rows:,} samples x {columns} columns of "
                         f"{itemsize} bytes = {need / 2**30:,.2f} GiB; {remedy}")


def scenario_seeds(seeds, rng, n: int, needed: bool) -> np.ndarray:
    """(n,) uint64 seeds: given, drawn from ``rng``, or zeros when nothing is random."""
    if seeds is not None:
        arr = np.asarray(seeds)
        if arr.shape != (n,) or arr.dtype.kind not in "iu" or np.any(arr < 0) or \
                np.any(arr > np.iinfo(np.uint64).max):
            raise InputError("<argument>", "seeds", f"{n} integers in [0, 2**64)",
                             f"{arr.dtype} array of shape {arr.shape}")
        return arr.astype(np.uint64)
    if rng is not None:
        return rng.integers(0, 2**63 - 1, n, dtype=np.int64).astype(np.uint64)
    if needed:
        raise InputError("<argument>", "seeds / rng", "per-scenario seeds or a seeded "
                         "numpy.random.Generator (sensor noise or waves are random)", "neither")
    return np.zeros(n, dtype=np.uint64)


def _batch(x, n, shape, key):
    arr = np.asarray(x, dtype=float)
    if arr.shape == shape:
        arr = np.broadcast_to(arr, (n, *shape))
    if arr.shape != (n, *shape) or not np.all(np.isfinite(arr)):
        raise InputError("<argument>", key, f"finite values of shape {shape} or {(n, *shape)}",
                         f"shape {arr.shape}")
    return np.array(arr, dtype=float, order="C", copy=True)   # writable: one compiled type


def _per_scenario(value, n, default, cls, key):
    if value is None:
        value = default
    items = [value] * n if isinstance(value, cls) else list(value)
    if len(items) != n or not all(isinstance(v, cls) for v in items):
        raise InputError("<argument>", key, f"one {cls.__name__} or a sequence of {n}",
                         f"{len(items)} items")
    return items


def steps_per_period(period: float, dt: float) -> int:
    """The integration steps of one controller period: ``period / dt``, which must be a whole
    number >= 1 (else an InputError on ``dt``)."""
    ratio = round(period / dt)
    if ratio < 1 or abs(ratio * dt - period) > 1e-9 * period:
        raise InputError("<argument>", "dt", f"a divisor of the controller period "
                         f"{period} s", repr(dt))
    return ratio


def scenario_inputs(model, x0, z_ref, uncertainty, disturbance, params, sensors):
    """The per-scenario inputs of :func:`simulate`, checked and broadcast to n scenarios:
    (x0 (n, N_STATE), z_ref (n,), disturbances, parameters, uncertainties, sensors)."""
    x0a = np.asarray(x0, dtype=float)
    n = 1 if x0a.ndim == 1 else x0a.shape[0]
    if x0a.shape[-1] == 4:
        x0a = np.concatenate([x0a, np.zeros((*x0a.shape[:-1], 1))], axis=-1)
    x0b = _batch(x0a, n, (N_STATE,), "x0")
    zr = _batch(np.asarray(z_ref, dtype=float), n, (), "z_ref")
    uncs = _per_scenario(uncertainty, n, no_uncertainty(), Uncertainty, "uncertainty")
    dists = _per_scenario(disturbance, n, Disturbance(), Disturbance, "disturbance")
    if isinstance(model, SixDofModel):
        if params is not None:
            raise InputError("<argument>", "params", "None with a SixDofModel (its "
                             "parameters are the model's own)", type(params).__name__)
        prm = [model.params] * n
    else:
        prm = _per_scenario(params, n, model.params, VehicleParams, "params")
    sens_list = _per_scenario(sensors, n, Sensors(), Sensors, "sensors")
    return x0b, zr, dists, prm, uncs, sens_list


def has_linear_uncertainty(u: Uncertainty) -> bool:
    """Whether ``u`` changes eq. (5) at all (Delta A, Delta B or N n(t) not zero).

    Parameters
    ----------
    u : Uncertainty

    Returns
    -------
    bool
    """
    return bool(np.any(u.dA_const) or np.any(u.dA_sin) or np.any(u.dB)
                or (np.any(u.N) and (u.n_const != 0.0 or u.n_amp != 0.0)))


def pack_plant(model, prm, uncs, dists, sens_list, seeds, rng, dt, x0, heading=None):
    """(plant batch, sensor arrays, seeds, initial plant states) of n scenarios, as the
    kernel reads them. The linear plant is eq. (4)/(5) built from each scenario's parameters:
    a LinearModel with other A, B (one linearised about a trim, in deviations from it) is
    refused, not flown as something else. A SixDofModel's batch and initial states are those
    of :mod:`afsmc.sim.sixdof_plant` (``heading``: its plan; default a constant heading 0);
    A SurgeModel's are those of :mod:`afsmc.sim.surge_plant` (x0 and the speed u); the
    vertical-plane plants' states are the depth-plane ``x0`` itself."""
    if isinstance(model, LinearModel):
        own = linear_model(model.params, model.U)
        if model.operating_point != ORIGIN or not (np.array_equal(model.A, own.A)
                                                   and np.array_equal(model.B, own.B)):
            raise InputError("<argument>", "model", "a LinearModel of eq. (4) "
                             "(afsmc.models.linear_model(params, U)): the simulator builds "
                             "the linear plant from model.params", "a LinearModel about "
                             f"{model.operating_point} or with other A, B (a linearisation "
                             "about a trim: fly the NonlinearModel, which it approximates)")
    sens = sensor_batch(sens_list, dt)
    noisy = bool(np.any(sens.sigma > 0)) or any(d.waves.Hs > 0 for d in dists)
    seed_arr = scenario_seeds(seeds, rng, len(prm), noisy)
    if isinstance(model, (SixDofModel, SurgeModel)) and any(has_linear_uncertainty(u)
                                                             for u in uncs):
        raise InputError("<argument>", "uncertainty", "none with a "
                         f"{type(model).__name__} (Delta A, Delta B and N n(t) of eq. (5) "
                         "are the linear plant's)", "a non-zero Uncertainty")
    if isinstance(model, SixDofModel):
        plan = heading or HeadingPlan()
        ratio = round(plan.period / dt)
        if ratio < 1 or abs(ratio * dt - plan.period) > 1e-9 * plan.period:
            raise InputError("<argument>", "heading.period", f"a whole multiple of dt "
                             f"({dt} s): the heading autopilot is called at a step",
                             repr(plan.period))
        return (sixdof_batch(model, model.U, plan, dists, model.rpm), sens, seed_arr,
                initial_state(model, model.U, x0, plan, model.rpm))
    if heading is not None:
        raise InputError("<argument>", "heading", "None (a heading plan is flown by the "
                         "6-DOF plant only)", repr(heading))
    if isinstance(model, SurgeModel):
        batch = surge_plant.surge_batch(model, prm, dists)
        return batch, sens, seed_arr, surge_plant.initial_state(model, x0, batch)
    kind = PlantKind.LINEAR if isinstance(model, LinearModel) else PlantKind.NONLINEAR
    return plant_batch(kind, prm, model.U, uncs, dists, seed_arr), sens, seed_arr, x0


def simulate(model: LinearModel | NonlinearModel | SixDofModel | SurgeModel, controller: Controller, x0,
             z_ref=0.0, uncertainty: Uncertainty | Sequence[Uncertainty] | None = None, *,
             disturbance: Disturbance | Sequence[Disturbance] | None = None,
             params: Sequence[VehicleParams] | None = None, fins: Fins | None = None,
             sensors: Sensors | Sequence[Sensors] | None = None,
             mission: Mission | None = None,
             rng: np.random.Generator | None = None, seeds: Sequence[int] | None = None,
             options: SimOptions | None = None, stop: np.ndarray | None = None,
             heading: HeadingPlan | None = None, estimator: Estimator | None = None,
             faults: Sequence[Fault] | Sequence[Sequence[Fault]] | None = None,
             offset_free: bool = False, **settings) -> SimResult:
    """Simulate one or many closed-loop scenarios under ``controller``.

    Parameters
    ----------
    model : LinearModel, NonlinearModel, SixDofModel or SurgeModel
        The plant: eq. (5) (built from ``params``), the nonlinear vertical plane, the
        coupled 6-DOF vehicle with its heading autopilot (:mod:`afsmc.sim.sixdof_plant`), or
        the vertical plane with a surge state and a propeller (:mod:`afsmc.sim.surge_plant`).
    controller : Controller
        Any law of the contract (:mod:`afsmc.control.contract`).
    x0 : array_like
        (4,), (5,), (n, 4) or (n, 5): initial [w, q, theta, z(, x_n)] (6-DOF: the rest of
        the state from the level trim at the model's speed, :func:`afsmc.sim.sixdof_plant.
        initial_state`; surge: u the command's level-flight speed).
    z_ref : float or array_like
        (n,) depth offset added to ``mission`` (default mission: constant 0).
    uncertainty : Uncertainty or sequence of Uncertainty, optional
        Delta A, Delta B, N n(t) of eq. (5) (linear plant), one or n.
    disturbance : Disturbance or sequence of Disturbance, optional
        Loads, vertical current, waves, one or n.
    params : sequence of VehicleParams, optional
        n per-scenario coefficient sets (parametric uncertainty); default: the model's.
    fins : Fins, optional
        The actuator (default: ideal).
    sensors : Sensors or sequence of Sensors, optional
        One or n (default: perfect).
    mission : Mission, optional
        The reference (default: constant 0).
    rng : numpy.random.Generator, optional
        An alternative to ``seeds``: draws the n scenario seeds. One of the two is required
        for sensor noise and waves.
    seeds : sequence of int, optional
        n integers, one per scenario: every random draw of scenario i (sensor noise, wave
        phases) comes from seeds[i] alone, so a scenario re-run alone with its seed gives the
        same numbers whatever the batch, its order or the number of workers.
    options : SimOptions, optional
        Duration, step, log, window, limits, workers (:class:`afsmc.sim.SimOptions`);
        default: ``SimOptions()``.
    stop : ndarray, optional
        An int64 array of shape (1,) that another thread may set to 1 to end the runs within
        a few thousand steps (their status: interrupted); default: a private flag (Ctrl-C in
        the calling thread sets it).
    heading : HeadingPlan, optional
        The 6-DOF plant's heading reference and autopilot (default: hold heading 0); None
        for the other plants.
    estimator : Estimator, optional
        The law flies on its estimate (:mod:`afsmc.estimators`; its period the
        controller's); default: on the held samples.
    faults : sequence of Fault, or n sequences of Fault, optional
        The sensor and fin faults of every scenario, or of each (:class:`afsmc.sim.Fault`).
    offset_free : bool, optional
        The law flies the estimate less the estimated trim, and the trim's fin is added to
        its command (an estimator with load offsets needed).
    **settings
        Fields of :class:`SimOptions` (``t_end=10.0``, ``log=False``, ...), applied on top of
        ``options`` (:meth:`SimOptions.replace`).

    Returns
    -------
    SimResult
        Statuses, times of divergence, online metrics and the log. A run with navigation
        (an estimator, faults, or sensors with :attr:`Sensors.navigation`) also has the
        metrics ``NAV_METRIC_NAMES`` and logs ``NAV_LOG_COLUMNS``.

    Raises
    ------
    InputError
        for inputs of the wrong shape or non-finite values, an unknown setting, and for a log
        that would not fit in memory (the message gives the size and the way out:
        ``log=False``, ``log_every``).
    KeyboardInterrupt
        on Ctrl-C, within a few milliseconds of simulated work per thread.
    """
    if not isinstance(controller, Controller):
        raise InputError("<argument>", "controller", "an afsmc.control.Controller (SMC, AFSMC, "
                         "PID, LQR, ...)", type(controller).__name__)
    if len(controller.info_names) > INFO_SIZE:
        raise InputError("<argument>", "controller.info_names", f"at most {INFO_SIZE} names",
                         repr(controller.info_names))
    if not isinstance(model, (LinearModel, NonlinearModel, SixDofModel, SurgeModel)):
        raise InputError("<argument>", "model", "a LinearModel, NonlinearModel, "
                         "SixDofModel or SurgeModel", type(model).__name__)
    if options is not None and not isinstance(options, SimOptions):
        raise InputError("<argument>", "options", "an afsmc.sim.SimOptions",
                         type(options).__name__)
    opts = (options or SimOptions()).replace(**settings).for_plant(model)
    x0b, zr, dists, prm, uncs, sens_list = scenario_inputs(
        model, x0, z_ref, uncertainty, disturbance, params, sensors)
    n = x0b.shape[0]
    fins = fins or Fins()
    mission = mission or Mission.constant(0.0)
    ratio = steps_per_period(controller.dt, opts.dt)
    n_steps = opts.n_steps
    navigating = needs_navigation(sens_list, estimator, faults, offset_free)
    stored, names = resolve_log_columns(opts.log_columns, controller.info_names,
                                        navigation=navigating)
    if opts.log:
        check_log_memory(n, n_steps, opts.log_every, columns=len(stored),
                         itemsize=np.dtype(opts.dtype).itemsize)
    plant, sens, seed_arr, x0_plant = pack_plant(model, prm, uncs, dists, sens_list, seeds,
                                                 rng, opts.dt, x0b, heading)
    nav = navigation_arrays(model, controller, prm, dists, sens_list, estimator, faults,
                            offset_free, n, opts.dt, plant, seeds, rng)
    if nav is not None:
        sens = nav
        if seeds is None and rng is None and _nav_random(sens_list):
            scenario_seeds(None, None, n, True)
    check_start_in_water(x0b, opts, mission)
    t0, t1 = opts.window_bounds
    n_rows = n_steps // opts.log_every + 1 if opts.log else 0
    logs = np.full((n, n_rows, len(stored)), np.nan, dtype=opts.dtype)
    metric_names = METRIC_NAMES + (NAV_METRIC_NAMES if navigating else ())
    metrics = np.empty((n, len(metric_names)))
    status = np.empty(n, dtype=np.int64)
    t_div = np.empty(n)
    n_logged = np.empty(n, dtype=np.int64)
    state0 = np.ascontiguousarray(controller.init(), dtype=float)
    if state0.shape != (controller.state_size,):
        raise InputError("<argument>", "controller.init()", f"{controller.state_size} numbers",
                         f"shape {state0.shape}")
    args = (plant, controller.params, state0, fins.arrays, sens, seed_arr, mission.arrays(), zr,
            x0_plant, n_steps, float(opts.dt), int(ratio), float(controller.dt),
            int(opts.log_every), cl.log_map(stored), t0, t1, run_limits(opts), logs, metrics,
            status, t_div, n_logged)
    if stop is not None and not (isinstance(stop, np.ndarray) and stop.shape == (1,)
                                 and stop.dtype == np.int64):
        raise InputError("<argument>", "stop", "an int64 numpy array of shape (1,)",
                         repr(stop))
    kernel, scratch, align = batch_kernel(controller, plant, n, navigating, estimator)
    kernel_cpu = _run_threaded(n, opts.workers, kernel, scratch, args, stop, align)
    st = tuple(_STATUS[int(s)] for s in status)
    t_div = np.where(status == cl.STATUS_OK, np.inf, t_div)
    metric_arrays = {k: metrics[:, j] for j, k in enumerate(metric_names)}
    if not controller.sliding_variable:
        metric_arrays["E_s"] = np.full(n, np.nan)          # no sliding variable: not applicable
    return SimResult(st, t_div, metric_arrays, logs if opts.log else None, n_logged, (t0, t1),
                     controller.name, tuple(controller.info_names),
                     bool(controller.sliding_variable), kernel_cpu, names, opts.on_contact,
                     opts.surface_z)


def needs_navigation(sensors, estimator, faults, offset_free) -> bool:
    """Whether a run needs the navigation layer (:mod:`afsmc.sim.navigation`): an estimator,
    faults, offset-free flight, or sensors with :attr:`Sensors.navigation`."""
    items = [sensors] if isinstance(sensors, Sensors) else list(sensors or ())
    return bool(estimator is not None or faults or offset_free
                or any(isinstance(s, Sensors) and s.navigation for s in items))


def _nav_random(sensors) -> bool:
    return any(getattr(s, c).bias_walk or getattr(s, c).spike_prob for s in sensors
               for c in ("w", "q", "theta", "z")) or any(s.dvl_dropout for s in sensors)


def _fault_lists(faults, n: int) -> list[tuple[Fault, ...]]:
    if faults is None:
        return [()] * n
    items = list(faults)
    if all(isinstance(f, Fault) for f in items):
        return [tuple(items)] * n
    if len(items) != n or not all(isinstance(fs, (list, tuple))
                                  and all(isinstance(f, Fault) for f in fs) for fs in items):
        raise InputError("<argument>", "faults", f"a sequence of Fault, or {n} sequences of "
                         "Fault (one per scenario)", repr(faults)[:80])
    return [tuple(fs) for fs in items]


def load_offsets(model, params: VehicleParams, d: Disturbance) -> tuple[float, float]:
    """The constant heave force (N) and pitch moment (N m) a depth-plane estimator's model
    lacks in level flight: the disturbance's constant loads, plus on the plants of the sea
    (not eq. (4)) the net weight W - B and the moment -(x_G W - x_B B) (the restoring terms
    of :func:`afsmc.models.nonlinear.nonlinear_rhs` at theta = 0; the 6-DOF set's own for a
    SixDofModel). What the estimation
    metric ``trim_settle_time`` compares the estimate with."""
    dz, dm = float(d.heave_force), float(d.pitch_moment)
    if isinstance(model, SixDofModel):
        p = model.params
        dz += p.weight - p.buoyancy
        dm -= p.x_g * p.weight - p.x_b * p.buoyancy
    elif not isinstance(model, LinearModel):
        p = params
        dz += p.weight - p.buoyancy
        dm -= p.x_G * p.weight - p.x_B * p.buoyancy
    return dz, dm


def navigation_arrays(model, controller, prm, dists, sens_list, estimator, faults, offset_free,
                      n, dt, plant, seeds, rng):
    """The kernel's :class:`afsmc.sim.navigation.NavArrays` for a run that needs navigation
    (:func:`needs_navigation`), else None."""
    if not needs_navigation(sens_list, estimator, faults, offset_free):
        return None
    if estimator is not None:
        if not isinstance(estimator, Estimator):
            raise InputError("<argument>", "estimator", "an afsmc.estimators.Estimator "
                             "(KalmanFilter, ComplementaryFilter, ...)",
                             type(estimator).__name__)
        if abs(estimator.dt - controller.dt) > 1e-12 * controller.dt:
            raise InputError("<argument>", "estimator.dt", f"the controller's period "
                             f"{controller.dt} s (it runs just before the law)",
                             repr(estimator.dt))
    waves = getattr(plant, "waves", None)
    truth = np.array([load_offsets(model, p, d) for p, d in zip(prm, dists)]).reshape(n, 2)
    return nav_batch(sens_list, _fault_lists(faults, n), dt, estimator, offset_free, waves,
                     truth)


def run_limits(opts: SimOptions) -> cl.RunLimits:
    """The kernel's :class:`afsmc.sim.closed_loop.RunLimits` of ``opts``.

    Parameters
    ----------
    opts : SimOptions

    Returns
    -------
    RunLimits
        bound, max_pitch (rad), track_error, track_time, the surface's and the seabed's
        depths of contact (:attr:`SimOptions.surface_z`, :attr:`SimOptions.seabed_z`), the
        hull's radius as floats; whether a contact ends the run.
    """
    return cl.RunLimits(float(opts.bound), math.radians(opts.max_pitch_deg),
                        float(opts.tracking_error), float(opts.tracking_time),
                        opts.surface_z, opts.seabed_z, float(opts.hull_radius),
                        opts.on_contact == "stop")


def check_start_in_water(x0, opts: SimOptions, mission: Mission) -> None:
    """Refuse initial depths at which a run that stops on contact would end at once: the hull
    out of the water or in the seabed (:class:`SimOptions`; a seabed-following mission's
    seabed included).

    Parameters
    ----------
    x0 : ndarray
        (n, 5) initial states [w, q, theta, z, x_n].
    opts : SimOptions
    mission : Mission

    Raises
    ------
    InputError
        Naming the scenario, its depth and the limit, and the way out.
    """
    if opts.on_contact != "stop":
        return
    z, x_n = x0[:, 3], x0[:, 4]
    bed = np.full(len(z), opts.seabed_z)
    if mission.kind == MISSION_SEABED:
        xs, zs = (np.asarray(v, dtype=float) for v in (mission.xs, mission.zs))
        ground = np.array([profile(xs, zs, float(v))[0] for v in x_n])
        bed = np.minimum(bed, ground - opts.hull_radius)
    for i in range(len(z)):
        if z[i] < opts.surface_z:
            raise InputError("<argument>", "x0" if len(z) == 1 else f"x0[{i}]",
                             f"an initial depth of at least the hull's radius {opts.hull_radius}"
                             " m (the hull out of the water ends the run at once; surface="
                             "False: depths relative to an operating depth, on_contact="
                             "'fly_on': count it and fly on)", f"z = {float(z[i])!r} m")
        if z[i] > bed[i]:
            raise InputError("<argument>", "x0" if len(z) == 1 else f"x0[{i}]",
                             f"an initial depth at least the hull's radius {opts.hull_radius} m"
                             f" above the seabed ({float(bed[i] + opts.hull_radius)!r} m there)",
                             f"z = {float(z[i])!r} m")
