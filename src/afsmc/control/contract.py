"""The controller contract: every depth law is one compiled step of one shape, and a noun.

The compiled step of a law (a numba function, registered for its parameter type with
:func:`register_law`)::

    u = step(p, y, z_ref, theta_ref, dt, state, info, scratch)

p          the law's parameters: a NamedTuple of floats and arrays, one class per law
y          the measured state [w, q, theta, z] (4,), SI units and radians
z_ref      depth reference (m, positive down); theta_ref: pitch reference (rad) that goes
           with the reference's depth rate, -asin(z_ref' / U) (0 for a constant depth)
dt         the controller period (s): the step is called once per period
state      the law's state vector (``state_size`` floats), updated in place
info       ``INFO_SIZE`` floats: the law's logged internals (names in ``info_names``)
scratch    a work vector of ``scratch_size`` floats (the law allocates nothing)
u          the fin command (rad), before the fins' saturation, rate limit and lag

The simulator's kernel calls :func:`law_step`, which numba resolves at compile time from the
*type* of ``p`` to the registered step: the kernel is specialised per controller (no integer
dispatch) and a new law never touches it. The Python noun (a :class:`Controller`) gives the
same step to a user's own loop: ``state = ctrl.init()``, ``u, state, info = ctrl.step(...)``.

A law may also register its step in two parts (:func:`register_split`): the *command*, of
the step's signature, which returns u, and a deferred *update* of its state that u does not
depend on (an adaptation law's integral: the AFSMC's u_cr)::

    u = command(p, y, z_ref, theta_ref, dt, state, info, scratch)
    update(p, u, dt, state, scratch)

the step being exactly the command followed by the update. The lockstep kernel
(:mod:`afsmc.sim.lockstep`) runs the commands of a block's scenarios, then their fins, plants
and records, then their updates (:func:`law_command`, :func:`law_update`): independent work
side by side, which the processor overlaps, where one scenario's whole step is a chain too
long for it (BENCHMARKS.md, "Ninth pass"). Every other caller runs the whole step.

Adding a controller: docs/adding-a-controller.md.
"""
from __future__ import annotations

import abc
import math
import numbers
from typing import Callable, ClassVar, NamedTuple

import numpy as np
from numba.extending import overload

from ..errors import InputError
from ..models import ORIGIN, OperatingPoint

#: Logged internals per law (unused slots are 0 and not reported).
INFO_SIZE = 4

_LAWS: dict[type, Callable] = {}


def register_law(params_type: type):
    """Register the compiled ``step`` of the law whose parameters are ``params_type`` (a
    NamedTuple class used by no other law). Use as a decorator above ``@njit``.

    Parameters
    ----------
    params_type : type
        The law's parameter class, a NamedTuple: :func:`law_step` is resolved from the type
        of its ``p``.

    Returns
    -------
    callable
        The decorator: it registers the compiled step it is given, of the signature
        ``step(p, y, z_ref, theta_ref, dt, state, info, scratch) -> u`` (module docstring),
        and returns it unchanged.

    Raises
    ------
    TypeError
        If ``params_type`` is not a NamedTuple class.
    ValueError
        From the decorator, if ``params_type`` already has another step.
    """
    if not (isinstance(params_type, type) and issubclass(params_type, tuple)
            and hasattr(params_type, "_fields")):
        raise TypeError(f"register_law needs a NamedTuple class, not {params_type!r}")

    def decorate(step):
        if params_type in _LAWS and _LAWS[params_type] is not step:
            raise ValueError(f"{params_type.__name__} already has a law "
                             f"({_LAWS[params_type]!r})")
        _LAWS[params_type] = step
        return step
    return decorate


def registered_law(params) -> Callable:
    """The compiled step registered for the type of ``params``."""
    try:
        return _LAWS[type(params)]
    except KeyError:
        raise TypeError(f"no law is registered for {type(params).__name__}") from None


#: (command, update) of the laws registered in two parts, by parameter type.
_SPLITS: dict[type, tuple[Callable, Callable]] = {}


def module_of(fn) -> str:
    """The module a (compiled) function was defined in ('' if it has none): what the
    kernels' disk cache is decided by (:func:`afsmc.sim.closed_loop.kernel_for`)."""
    return getattr(getattr(fn, "py_func", fn), "__module__", "") or ""


def register_split(params_type: type, command: Callable, update: Callable) -> None:
    """Register the step of the law of ``params_type`` (registered with :func:`register_law`)
    in two parts (module docstring): ``command``, of the step's signature, returns u;
    ``update(p, u, dt, state, scratch)`` then finishes the step. Both compiled like the step
    (``afsmc.jit.njit(forceinline=True)``) and defined in the step's module (the kernels are
    cached by the law's module: ``afsmc.sim.closed_loop.kernel_for``); the step must be the
    command followed by the update (``tests/test_contract.py`` checks it for the split of
    every controller type).

    Parameters
    ----------
    params_type : type
        The law's parameter class (a NamedTuple), already registered with
        :func:`register_law`.
    command : callable
        ``command(p, y, z_ref, theta_ref, dt, state, info, scratch) -> u``: the step up to
        the fin command u (rad), of the step's signature.
    update : callable
        ``update(p, u, dt, state, scratch)``: the rest of the step, the deferred update of
        ``state`` (in place) that u does not depend on.

    Raises
    ------
    TypeError
        If ``params_type`` has no law, or ``command`` or ``update`` is not callable.
    ValueError
        If ``command`` or ``update`` is not defined in the module of the law's step, or
        ``params_type`` already has another split.
    """
    if params_type not in _LAWS:
        raise TypeError(f"register_split: {params_type!r} has no law; register_law first")
    if not (callable(command) and callable(update)):
        raise TypeError("register_split: the command and the update must be compiled "
                        "functions (afsmc.jit.njit(forceinline=True))")
    module = module_of(_LAWS[params_type])
    for part in (command, update):
        if module_of(part) != module:
            raise ValueError(f"register_split: {module_of(part) or part!r} is not the module "
                             f"of {params_type.__name__}'s law ({module}): a split is defined "
                             "beside its law")
    if params_type in _SPLITS and _SPLITS[params_type] != (command, update):
        raise ValueError(f"{params_type.__name__} already has a split step")
    _SPLITS[params_type] = (command, update)


def registered_split(params) -> tuple[Callable, Callable] | None:
    """(command, update) registered for the type of ``params``, or None (a TypeError when no
    law is registered for it)."""
    registered_law(params)
    return _SPLITS.get(type(params))


def law_step(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """One update of the law registered for ``type(p)`` (see the module docstring).

    In compiled code, numba replaces this call by the registered step at compile time; in
    Python (and under NUMBA_DISABLE_JIT) it looks the step up and calls it.

    Parameters
    ----------
    p : NamedTuple
        The law's parameters (an instance of a class registered with :func:`register_law`).
    y : ndarray (4,)
        The measured state [w, q, theta, z] (m/s, rad/s, rad, m).
    z_ref : float
        Depth reference (m, positive down).
    theta_ref : float
        Pitch reference that goes with the reference's depth rate, -asin(z_ref' / U) (rad;
        0 for a constant depth).
    dt : float
        The controller period (s): the step is called once per period.
    state : ndarray (state_size,)
        The law's state vector, updated in place.
    info : ndarray (INFO_SIZE,)
        Written with the law's logged internals (names in ``info_names``).
    scratch : ndarray (scratch_size,)
        A work vector (the law allocates nothing).

    Returns
    -------
    float
        The fin command u (rad), before the fins' saturation, rate limit and lag.

    Raises
    ------
    TypeError
        In Python, when no law is registered for ``type(p)``.
    """
    return registered_law(p)(p, y, z_ref, theta_ref, dt, state, info, scratch)


def law_command(p, y, z_ref, theta_ref, dt, state, info, scratch):
    """The first part of the step of the law registered for ``type(p)``: its registered
    command (:func:`register_split`), or the whole step; :func:`law_update` finishes it."""
    split = registered_split(p)
    if split is None:
        return law_step(p, y, z_ref, theta_ref, dt, state, info, scratch)
    return split[0](p, y, z_ref, theta_ref, dt, state, info, scratch)


def law_update(p, u, dt, state, scratch):
    """The rest of the step whose :func:`law_command` returned ``u``: the registered update
    (:func:`register_split`), or nothing."""
    split = registered_split(p)
    if split is not None:
        split[1](p, u, dt, state, scratch)


def law_has_update(p) -> bool:
    """Whether the law registered for ``type(p)`` has a deferred update
    (:func:`register_split`); in compiled code a constant."""
    return registered_split(p) is not None


def _law_of(p):
    """The parameter class of a registered law, from its numba type, or None."""
    cls = getattr(p, "instance_class", None)
    return cls if cls in _LAWS else None


@overload(law_step, inline="always")
def _law_step_typed(p, y, z_ref, theta_ref, dt, state, info, scratch):
    cls = _law_of(p)
    if cls is None:
        return None
    impl = _LAWS[cls]

    def call(p, y, z_ref, theta_ref, dt, state, info, scratch):
        return impl(p, y, z_ref, theta_ref, dt, state, info, scratch)
    return call


@overload(law_command, inline="always")
def _law_command_typed(p, y, z_ref, theta_ref, dt, state, info, scratch):
    cls = _law_of(p)
    if cls is None:
        return None
    impl = _SPLITS[cls][0] if cls in _SPLITS else _LAWS[cls]

    def call(p, y, z_ref, theta_ref, dt, state, info, scratch):
        return impl(p, y, z_ref, theta_ref, dt, state, info, scratch)
    return call


@overload(law_has_update, inline="always")
def _law_has_update_typed(p):
    cls = _law_of(p)
    if cls is None:
        return None
    split = cls in _SPLITS

    def has(p):
        return split
    return has


@overload(law_update, inline="always")
def _law_update_typed(p, u, dt, state, scratch):
    cls = _law_of(p)
    if cls is None:
        return None
    if cls not in _SPLITS:
        def nothing(p, u, dt, state, scratch):
            return None
        return nothing
    impl = _SPLITS[cls][1]

    def call(p, u, dt, state, scratch):
        impl(p, u, dt, state, scratch)
    return call


class StepInfo:
    """The logged internals of one control update, by name (``info.s``, ``info["s"]``).

    Read-only; :meth:`Controller.step` returns one.

    Parameters
    ----------
    names : tuple of str
        The internals' names (the controller's ``info_names``).
    values : iterable of float
        Their values, in the order of ``names`` (stored as floats; extra values beyond
        ``names`` are dropped).
    """

    __slots__ = ("_values",)

    def __init__(self, names: tuple[str, ...], values) -> None:
        object.__setattr__(self, "_values", dict(zip(names, map(float, values))))

    def __getattr__(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __setattr__(self, name, value):
        raise AttributeError("StepInfo is read-only")

    def as_dict(self) -> dict[str, float]:
        """The internals as a new dict.

        Returns
        -------
        dict of str to float
            Name -> value, in the order of the names (a copy: changing it changes nothing
            here).
        """
        return dict(self._values)

    def __repr__(self) -> str:
        return "StepInfo(" + ", ".join(f"{k}={v:.6g}" for k, v in self._values.items()) + ")"


class Controller(abc.ABC):
    """A depth controller: a compiled law and its parameters, with explicit state.

    Subclasses set the class attributes ``name`` (the scenario file's ``controller.type``),
    ``info_names`` (at most ``INFO_SIZE`` names of the logged internals) and
    ``sliding_variable`` (True when ``info[0]`` is a sliding variable s, which E_s of
    eq. (32) measures), and provide ``dt``, ``params`` (the law's NamedTuple), ``state_size``
    and ``scratch_size``. ``init`` and ``step`` are the same for every law.
    """

    name: ClassVar[str]
    info_names: ClassVar[tuple[str, ...]]
    sliding_variable: ClassVar[bool] = False

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """Controller period (s)."""

    @property
    @abc.abstractmethod
    def params(self) -> NamedTuple:
        """The law's parameters for compiled code (a registered NamedTuple)."""

    @property
    @abc.abstractmethod
    def state_size(self) -> int:
        """Length of the state vector."""

    @property
    def scratch_size(self) -> int:
        """Length of the work vector the compiled step needs."""
        return 8

    @property
    def state_names(self) -> tuple[str, ...]:
        """A name for each entry of the state vector (the law's ``STATE_NAMES``; x0, x1, ...
        for a law without them). Generated C and python-control name the slots with them."""
        names = getattr(self, "STATE_NAMES", None)
        if names is None:
            return tuple(f"x{k}" for k in range(self.state_size))
        if len(names) != self.state_size:
            raise TypeError(f"{type(self).__name__}.STATE_NAMES has {len(names)} names for a "
                            f"state of {self.state_size}")
        return tuple(names)

    @property
    def operating_point(self) -> OperatingPoint:
        """The equilibrium the law's design model was taken about: the law sees deviations
        from it and adds its fin angle (ORIGIN unless designed about a trim)."""
        return getattr(self, "_operating_point", ORIGIN)

    @property
    def law(self) -> Callable:
        """The compiled step (see the module docstring)."""
        return registered_law(self.params)

    def init(self) -> np.ndarray:
        """The initial state (zeros unless a law says otherwise: every law starts its
        filters and observers from its first measurement).

        Returns
        -------
        ndarray (state_size,)
            A new state vector, for the first :meth:`step`.
        """
        return np.zeros(self.state_size)

    def step(self, x, z_ref: float, state: np.ndarray, theta_ref: float = 0.0):
        """One control update from the measured state x = [w, q, theta, z] (SI, radians) and
        the references (``theta_ref`` goes with a depth rate: -asin(dz_ref/dt / U)).

        Returns ``(u, new_state, info)``: the fin command (rad, before the fins), the new
        state and a :class:`StepInfo`; ``state`` is not modified.

        Parameters
        ----------
        x : array_like (4,) or (5,)
            The measured state [w, q, theta, z] (m/s, rad/s, rad, m, depth positive down);
            a fifth entry (x_n, the horizontal position) is accepted and ignored.
        z_ref : float
            Depth reference (m, positive down).
        state : ndarray (state_size,)
            The controller state, from :meth:`init` or the previous step.
        theta_ref : float
            Pitch reference (rad), -asin(dz_ref/dt / U) for a reference changing depth at
            dz_ref/dt; 0 for a constant depth.

        Returns
        -------
        u : float
            The fin command (rad), before the fins' saturation, rate limit and lag.
        new_state : ndarray (state_size,)
            The state after the update (a new array), for the next step.
        info : StepInfo
            The law's logged internals (``info_names``) of this update.

        Raises
        ------
        InputError
            if ``x`` is not 4 (or 5: [w, q, theta, z, x_n]) numbers, ``state`` is not a vector
            of ``state_size`` numbers from :meth:`init` / an earlier step, or any input is not
            finite. A non-finite sample (a sensor dropout) is refused, never absorbed: the
            controller state stays as it was, so the caller can hold the last command, skip the
            sample and carry on with the same ``state``.
        """
        y = finite_vector(x, (4, 5), "x", "measured [w, q, theta, z]")[:4].copy()
        new = finite_vector(state, (self.state_size,), "state",
                            "the controller state from init() or a previous step()").copy()
        for key, value in (("z_ref", z_ref), ("theta_ref", theta_ref)):
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise InputError("<argument>", key, "a finite number", repr(value))
        info = np.zeros(INFO_SIZE)
        scratch = np.zeros(self.scratch_size)
        u = law_step(self.params, y, float(z_ref), float(theta_ref), float(self.dt), new, info,
                     scratch)
        return float(u), new, StepInfo(self.info_names, info[:len(self.info_names)])

    def describe(self) -> dict:
        """Name, period and the parameters as plain numbers (for reports).

        Returns
        -------
        dict
            ``type`` (the controller's ``name``), ``period`` (s), the entries of
            :meth:`gains_record`, and, for a law designed about a trim, ``operating_point``
            (``w`` in m/s, ``theta_deg`` and ``fin_deg`` in degrees).
        """
        out = {"type": self.name, "period": self.dt, **self.gains_record()}
        op = self.operating_point
        if op != ORIGIN:
            out["operating_point"] = {"w": op.w, "theta_deg": math.degrees(op.theta),
                                      "fin_deg": math.degrees(op.fin)}
        return out

    def gains_record(self) -> dict:
        """The law's gains as plain numbers (subclasses override with their own names).

        Returns
        -------
        dict
            Gain name -> plain value (a number, a list of them, a string); empty here.
        """
        return {}

    def design_warnings(self) -> list[str]:
        """What the design found wrong but flies anyway (e.g. an inner loop that is unstable
        on the linear model); reports print these beside the results.

        Returns
        -------
        list of str
            One sentence per problem; empty here (and for a design without problems).
        """
        return []


class DesignedController(Controller):
    """Base of the nouns built from a design object (PID, LQR/LQI, ADRC): read-only, with the
    period, the parameter NamedTuple and a state of ``STATE_LENGTH`` floats."""

    STATE_LENGTH: ClassVar[int]

    def _set(self, **attributes) -> None:
        for name, value in attributes.items():
            object.__setattr__(self, name, value)

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is read-only")

    @property
    def dt(self) -> float:
        return self.period

    @property
    def params(self):
        return self._params

    @property
    def state_size(self) -> int:
        return self.STATE_LENGTH


def check_operating_point(op) -> OperatingPoint:
    """An :class:`afsmc.models.OperatingPoint` of finite floats (w, theta, fin)."""
    if not isinstance(op, OperatingPoint) or not all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
            for v in op):
        raise InputError("<argument>", "operating_point", "an afsmc.models.OperatingPoint of "
                         "finite numbers (afsmc.design.trim(...).operating_point)", repr(op))
    return OperatingPoint(*(float(v) for v in op))


def check_period(dt) -> float:
    """A controller period: a finite number > 0 (s)."""
    if not (isinstance(dt, numbers.Real) and not isinstance(dt, bool) and math.isfinite(dt)
            and dt > 0):
        raise InputError("<argument>", "dt", "a controller sample time > 0 s", repr(dt))
    return float(dt)


def check_gain(value, key: str, *, positive: bool = True, allow_inf: bool = False,
               allow_zero: bool = False) -> float:
    """A gain: a real number, finite unless ``allow_inf``, > 0 (>= 0 with ``allow_zero``)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
    if ok and not allow_inf:
        ok = math.isfinite(value)
    if ok and positive:
        ok = value >= 0 if allow_zero else value > 0
    if not ok:
        what = ("a number >= 0" if allow_zero else "a number > 0") if positive else "a number"
        raise InputError("<argument>", key, what + (" (inf: off)" if allow_inf else ", finite"),
                         repr(value))
    return float(value)


def check_params(params: tuple, allow_inf: tuple[str, ...] = ("u_limit",)) -> tuple:
    """Refuse (InputError naming the field) a parameter NamedTuple with a value that is not a
    finite number (inf only in the fields of ``allow_inf``): a hand-built design with a NaN
    would otherwise fly silently."""
    for name, value in zip(params._fields, params):
        values = np.asarray(value, dtype=float).ravel() if not isinstance(value, tuple) else ()
        bad = [v for v in values if math.isnan(v) or (math.isinf(v) and name not in allow_inf)]
        if bad:
            raise InputError("<argument>", name, "finite numbers" +
                             (" (inf: off)" if name in allow_inf else ""), repr(bad[0]))
    return params


def finite_vector(value, lengths: tuple[int, ...], key: str, what: str) -> np.ndarray:
    """``value`` as a finite float vector of one of ``lengths``, else an InputError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError("<argument>", key, f"{what}: a vector of numbers",
                         type(value).__name__) from None
    if arr.ndim != 1 or arr.shape[0] not in lengths:
        raise InputError("<argument>", key, f"{what}: a vector of length "
                         f"{' or '.join(map(str, lengths))}", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("<argument>", key, f"{what}: finite values",
                         f"{arr.tolist()} (a sensor dropout? the state is unchanged)")
    return arr
