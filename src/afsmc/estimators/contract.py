"""The estimator contract: every state estimator is one compiled step of one shape, and a noun.

A vehicle does not measure its state: it samples a pressure depth, an attitude reference
(pitch, pitch rate) and, when its DVL has bottom lock, the heave velocity
(:mod:`afsmc.sim.navigation`). An estimator turns those samples into the state a law reads.
Its compiled step (a numba function, registered for its parameter type with
:func:`register_estimator`)::

    estimator_step(ep, y, fresh, u, dt, state, out, info)

ep      the estimator's parameters: a NamedTuple of floats and arrays, one class per estimator
y       the held measurements [w, q, theta, z] (4,), SI units and radians
fresh   (4,): 1.0 for a channel with a new, valid sample since the last step, else 0.0 (its
        y entry is the last valid sample, held; a channel never sampled holds 0)
u       the fin angle commanded over the last period (rad, within the fins' limit)
dt      the estimator's period (s): the step is called once per controller period, just
        before the law
state   the estimator's state vector (``state_size`` floats), updated in place
out     ``EST_OUT`` floats written by the step (``OUT_NAMES``): the estimate of [w, q, theta,
        z], of the heave-force and pitch-moment offsets [dZ (N), dM (N m)] (0 for an
        estimator without them), then the covariance of the [w, q, theta, z] estimate, 4x4
        row by row (NaN for an estimator that has none)
info    ``EST_INFO_SIZE`` floats: the step's logged internals (``EST_INFO_NAMES``): the
        normalised innovation squared (NIS) of the samples it took, their number (its degrees
        of freedom), the trace of the whole covariance and the number of samples it refused
        (an innovation beyond the gate)

The simulator's kernel calls :func:`estimator_step`, which numba resolves at compile time
from the *type* of ``ep`` (as :func:`afsmc.control.contract.law_step` does for the laws): the
kernel is specialised per estimator and a new estimator never edits it. The Python noun (an
:class:`Estimator`) gives the same step to a user's own loop: ``state = est.init()``,
``out, state, info = est.step(y, fresh, u, state)``.
"""
from __future__ import annotations

import abc
from typing import Callable, ClassVar, NamedTuple

import numpy as np
from numba.extending import overload

from ..errors import InputError

#: The estimate vector ``out``: the state a law reads, the load offsets, the covariance.
OUT_NAMES = ("w", "q", "theta", "z", "dZ", "dM") + tuple(
    f"P_{a}_{b}" for a in ("w", "q", "theta", "z") for b in ("w", "q", "theta", "z"))
EST_OUT = len(OUT_NAMES)
#: Where the [w, q, theta, z] covariance starts in ``out``.
OUT_P = 6
#: The logged internals of every estimator step.
EST_INFO_NAMES = ("nis", "nis_dof", "trace_P", "rejected")
EST_INFO_SIZE = len(EST_INFO_NAMES)

_ESTIMATORS: dict[type, Callable] = {}


def register_estimator(params_type: type):
    """Register the compiled step of the estimator whose parameters are ``params_type`` (a
    NamedTuple class used by no other estimator). Use as a decorator above ``@njit``.

    Parameters
    ----------
    params_type : type
        The estimator's parameter class, a NamedTuple: :func:`estimator_step` is resolved
        from the type of its ``ep``.

    Returns
    -------
    callable
        The decorator: it registers the compiled step it is given, of the signature
        ``step(ep, y, fresh, u, dt, state, out, info)`` (module docstring), and returns it
        unchanged.

    Raises
    ------
    TypeError
        If ``params_type`` is not a NamedTuple class.
    ValueError
        From the decorator, if ``params_type`` already has another step.
    """
    if not (isinstance(params_type, type) and issubclass(params_type, tuple)
            and hasattr(params_type, "_fields")):
        raise TypeError(f"register_estimator needs a NamedTuple class, not {params_type!r}")

    def decorate(step):
        if params_type in _ESTIMATORS and _ESTIMATORS[params_type] is not step:
            raise ValueError(f"{params_type.__name__} already has an estimator "
                             f"({_ESTIMATORS[params_type]!r})")
        _ESTIMATORS[params_type] = step
        return step
    return decorate


def registered_estimator(params) -> Callable:
    """The compiled step registered for the type of ``params`` (TypeError if none)."""
    try:
        return _ESTIMATORS[type(params)]
    except KeyError:
        raise TypeError(f"no estimator is registered for {type(params).__name__}") from None


def estimator_step(ep, y, fresh, u, dt, state, out, info):
    """One step of the estimator registered for ``type(ep)`` (see the module docstring).

    In compiled code numba replaces this call by the registered step at compile time; in
    Python (and under NUMBA_DISABLE_JIT) it looks the step up and calls it.

    Parameters
    ----------
    ep : NamedTuple
        The estimator's parameters (of a class registered with :func:`register_estimator`).
    y : ndarray (4,)
        The held measurements [w, q, theta, z] (m/s, rad/s, rad, m).
    fresh : ndarray (4,)
        1.0 where the channel has a new, valid sample since the last step.
    u : float
        The fin angle commanded over the last period (rad).
    dt : float
        The estimator's period (s).
    state : ndarray (state_size,)
        The estimator's state, updated in place.
    out : ndarray (EST_OUT,)
        Written with the estimate (``OUT_NAMES``).
    info : ndarray (EST_INFO_SIZE,)
        Written with the step's internals (``EST_INFO_NAMES``).

    Raises
    ------
    TypeError
        In Python, when no estimator is registered for ``type(ep)``.
    """
    registered_estimator(ep)(ep, y, fresh, u, dt, state, out, info)


@overload(estimator_step, inline="always")
def _estimator_step_typed(ep, y, fresh, u, dt, state, out, info):
    cls = getattr(ep, "instance_class", None)
    if cls not in _ESTIMATORS:
        return None
    impl = _ESTIMATORS[cls]

    def call(ep, y, fresh, u, dt, state, out, info):
        impl(ep, y, fresh, u, dt, state, out, info)
    return call


class EstimateStep(NamedTuple):
    """What :meth:`Estimator.step` returns."""

    out: np.ndarray      # (EST_OUT,) the estimate (OUT_NAMES)
    state: np.ndarray    # the new state
    info: dict           # EST_INFO_NAMES -> value


class Estimator(abc.ABC):
    """A state estimator: a compiled step and its parameters, with explicit state.

    Subclasses set ``name`` (the scenario file's ``estimator.type``) and
    ``disturbance_states`` (True when ``out`` carries estimated load offsets), and provide
    ``dt``, ``params`` (the step's NamedTuple) and ``state_size``. ``init`` and ``step`` are
    the same for every estimator.
    """

    name: ClassVar[str]
    disturbance_states: ClassVar[bool] = False
    #: Whether ``out`` carries a covariance (NEES, NIS and the consistency checks apply).
    has_covariance: ClassVar[bool] = True

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """The estimator's period (s): the controller's."""

    @property
    @abc.abstractmethod
    def params(self) -> NamedTuple:
        """The step's parameters for compiled code (a registered NamedTuple)."""

    @property
    @abc.abstractmethod
    def state_size(self) -> int:
        """Length of the state vector."""

    @property
    def step_function(self) -> Callable:
        """The compiled step (module docstring)."""
        return registered_estimator(self.params)

    def init(self) -> np.ndarray:
        """The initial state: zeros, which every estimator reads as "not started" (it starts
        from its first samples).

        Returns
        -------
        ndarray (state_size,)
        """
        return np.zeros(self.state_size)

    def step(self, y, fresh, u: float, state: np.ndarray) -> EstimateStep:
        """One step from the held measurements ``y`` = [w, q, theta, z], the mask of new
        samples ``fresh`` and the fin angle ``u`` of the last period; ``state`` is not
        modified.

        Parameters
        ----------
        y : array_like (4,)
            The held measurements (m/s, rad/s, rad, m).
        fresh : array_like (4,)
            True (1) where the channel has a new, valid sample since the last step.
        u : float
            The fin angle commanded over the last period (rad).
        state : ndarray (state_size,)
            From :meth:`init` or the previous step.

        Returns
        -------
        EstimateStep
            ``out`` (the estimate, ``OUT_NAMES``), the new ``state`` and ``info``
            (``EST_INFO_NAMES`` -> value).

        Raises
        ------
        InputError
            For inputs of the wrong shape or non-finite values.
        """
        yv = np.array(y, dtype=float).reshape(-1)
        fv = np.array(fresh, dtype=float).reshape(-1)
        st = np.array(state, dtype=float).reshape(-1)
        if yv.shape != (4,) or fv.shape != (4,) or not np.all(np.isfinite(yv)):
            raise InputError("<argument>", "y, fresh", "4 finite measurements and a mask of 4",
                             f"shapes {yv.shape}, {fv.shape}")
        if st.shape != (self.state_size,) or not np.all(np.isfinite(st)):
            raise InputError("<argument>", "state", f"{self.state_size} finite numbers "
                             "(from init() or the previous step)", f"shape {st.shape}")
        if not np.isfinite(u):
            raise InputError("<argument>", "u", "a finite fin angle (rad)", repr(u))
        out = np.zeros(EST_OUT)
        info = np.zeros(EST_INFO_SIZE)
        estimator_step(self.params, yv, (fv != 0).astype(float), float(u), float(self.dt),
                       st, out, info)
        return EstimateStep(out, st, dict(zip(EST_INFO_NAMES, info.tolist())))

    def describe(self) -> dict:
        """The estimator's name and settings, as a plain dict (for reports and provenance).

        Returns
        -------
        dict
        """
        return {"type": self.name, "dt": self.dt}
