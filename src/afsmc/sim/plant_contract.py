"""The plant contract: the kernel flies any plant registered here, resolved by the batch's type.

A plant batch is a NamedTuple of arrays, one class per plant (:class:`afsmc.sim.plant.PlantBatch`
for the vertical-plane plants, :class:`afsmc.sim.sixdof_plant.SixDofBatch` for the 6-DOF one).
Its compiled functions, registered for that class with :func:`register_plant`, are::

    n = n_state()                                 the length of the plant's own state px
    start(p, i, x0, px, x)                        scenario i's initial state x0 into px, and
                                                  its depth-plane view into x
    advance(t, px, u, dt, p, i, k1, k2, k3, k4, xs, cache)
                                                  px <- px(t + dt), stern plane u (rad) held
    project(px, x)                                px's depth-plane view into x
    diverged(px, x, limits)                       STATUS_OK or how px has diverged
    speed(p, i)                                   the forward speed U (m/s) of scenario i

The *depth-plane view* ``x`` = [w, q, theta, z, x_n] (m/s, rad/s, rad, m, m) is what the rest
of the kernel reads: the sensors, the reference, the metrics, the boundaries and the log. A
vertical-plane plant's state *is* that view (``n_state`` 0 says so: px is x, and ``project``
does nothing); a plant with more states (surge, sway, roll, yaw, actuators, an inner
autopilot) keeps them in px and writes the view after each step.

The kernel calls :func:`plant_start`, :func:`plant_advance`, ... which numba resolves at
compile time from the type of the batch to the registered functions: the kernel is
specialised per plant, and a new plant never edits it (as :mod:`afsmc.control.contract` does
for the laws).
"""
from __future__ import annotations

from typing import Callable, NamedTuple

from numba.extending import overload

#: The longest plant state the kernel's workspace holds (``n_state`` of any plant).
MAX_PLANT_STATE = 32


class PlantFunctions(NamedTuple):
    """The compiled functions of a plant (module docstring), all ``forceinline``.

    Parameters
    ----------
    n_state : int
        The length of the plant's own state (0: its state is the depth-plane view).
    start, advance, project, diverged, speed : callable
        The compiled functions of the module docstring.
    """

    n_state: int
    start: Callable
    advance: Callable
    project: Callable
    diverged: Callable
    speed: Callable


_PLANTS: dict[type, PlantFunctions] = {}


def register_plant(batch_type: type, functions: PlantFunctions) -> None:
    """Register the compiled functions of the plant whose batches are ``batch_type``.

    Parameters
    ----------
    batch_type : type
        The plant's batch class, a NamedTuple used by no other plant.
    functions : PlantFunctions
        Its functions (module docstring).

    Raises
    ------
    TypeError
        If ``batch_type`` is not a NamedTuple class or ``functions`` not a PlantFunctions.
    ValueError
        If ``batch_type`` already has other functions, or ``n_state`` is not in
        [0, MAX_PLANT_STATE].
    """
    if not (isinstance(batch_type, type) and issubclass(batch_type, tuple)
            and hasattr(batch_type, "_fields")):
        raise TypeError(f"register_plant needs a NamedTuple class, not {batch_type!r}")
    if not isinstance(functions, PlantFunctions):
        raise TypeError("register_plant needs a PlantFunctions")
    if not 0 <= functions.n_state <= MAX_PLANT_STATE:
        raise ValueError(f"{batch_type.__name__}: n_state {functions.n_state} is not in "
                         f"[0, {MAX_PLANT_STATE}]")
    if batch_type in _PLANTS and _PLANTS[batch_type] != functions:
        raise ValueError(f"{batch_type.__name__} already has plant functions")
    _PLANTS[batch_type] = functions


def registered_plant(plant) -> PlantFunctions:
    """The functions registered for the type of the batch ``plant``.

    Parameters
    ----------
    plant : NamedTuple
        A plant batch.

    Returns
    -------
    PlantFunctions

    Raises
    ------
    TypeError
        When no plant is registered for its type.
    """
    try:
        return _PLANTS[type(plant)]
    except KeyError:
        raise TypeError(f"no plant is registered for {type(plant).__name__}") from None


def plant_state_length(plant) -> int:
    """The length of the plant's own state px (0: its state is the depth-plane view).

    Parameters
    ----------
    plant : NamedTuple
        A plant batch.

    Returns
    -------
    int
    """
    return registered_plant(plant).n_state


def plant_start(plant, i, x0, px, x):
    """Scenario i's initial state ``x0`` into ``px``, its depth-plane view into ``x``."""
    registered_plant(plant).start(plant, i, x0, px, x)


def plant_advance(t, px, u, dt, plant, i, k1, k2, k3, k4, xs, cache):
    """One integration step of scenario i from t to t + dt with the stern plane u held."""
    registered_plant(plant).advance(t, px, u, dt, plant, i, k1, k2, k3, k4, xs, cache)


def plant_project(plant, px, x):
    """The depth-plane view of the plant state px into x."""
    registered_plant(plant).project(px, x)


def plant_diverged(plant, px, x, limits):
    """STATUS_OK, or how the plant state px (depth-plane view x) has diverged."""
    return registered_plant(plant).diverged(px, x, limits)


def plant_speed(plant, i):
    """The forward speed U (m/s) of scenario i."""
    return registered_plant(plant).speed(plant, i)


def _functions_of(plant) -> PlantFunctions | None:
    cls = getattr(plant, "instance_class", None)
    return _PLANTS.get(cls)


@overload(plant_state_length, inline="always")
def _plant_state_length_typed(plant):
    f = _functions_of(plant)
    if f is None:
        return None
    n = f.n_state

    def length(plant):
        return n
    return length


@overload(plant_start, inline="always")
def _plant_start_typed(plant, i, x0, px, x):
    f = _functions_of(plant)
    if f is None:
        return None
    impl = f.start

    def call(plant, i, x0, px, x):
        impl(plant, i, x0, px, x)
    return call


@overload(plant_advance, inline="always")
def _plant_advance_typed(t, px, u, dt, plant, i, k1, k2, k3, k4, xs, cache):
    f = _functions_of(plant)
    if f is None:
        return None
    impl = f.advance

    def call(t, px, u, dt, plant, i, k1, k2, k3, k4, xs, cache):
        impl(t, px, u, dt, plant, i, k1, k2, k3, k4, xs, cache)
    return call


@overload(plant_project, inline="always")
def _plant_project_typed(plant, px, x):
    f = _functions_of(plant)
    if f is None:
        return None
    impl = f.project

    def call(plant, px, x):
        impl(px, x)
    return call


@overload(plant_diverged, inline="always")
def _plant_diverged_typed(plant, px, x, limits):
    f = _functions_of(plant)
    if f is None:
        return None
    impl = f.diverged

    def call(plant, px, x, limits):
        return impl(px, x, limits)
    return call


@overload(plant_speed, inline="always")
def _plant_speed_typed(plant, i):
    f = _functions_of(plant)
    if f is None:
        return None
    impl = f.speed

    def call(plant, i):
        return impl(plant, i)
    return call
