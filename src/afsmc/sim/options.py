"""How a batch is flown: :class:`SimOptions`, one frozen, validated settings object.

:func:`afsmc.sim.simulate` and :class:`afsmc.scenario.Scenario` share it (do-mpc's settings
objects, instead of a dozen keywords repeated in every caller): a scenario file's
``duration``, ``dt``, ``log_every``, ``window``, ``max_pitch_deg`` and ``[tracking]`` become
one ``SimOptions`` (:meth:`afsmc.scenario.Scenario.sim_options`), and a caller changes one
field with :meth:`SimOptions.replace`. Every rule and default of these settings is declared
here and nowhere else; what depends on the controller (its period a whole number of steps,
the log's columns among its internals) is checked by :func:`afsmc.sim.simulate`.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, is_finite_number, short_repr

#: Most integration steps one call may take (about a month of CPU time per scenario).
MAX_STEPS = 1e13
#: The number types a log may be kept in (``SimOptions.log_dtype``, the scenario file's
#: ``log_dtype``): float32 halves the memory and keeps about 7 significant digits.
LOG_DTYPES = {"float64": np.float64, "float32": np.float32}
#: The radius of the REMUS 100's hull (m): half its 19 cm diameter (Fossen, MSS
#: ``remus100.m`` and PythonVehicleSimulator ``remus100.py``, header: "the cylinder diameter
#: is 19 cm"). The default of ``SimOptions.hull_radius``: the depth above which the hull
#: breaks the surface.
REMUS100_HULL_RADIUS = 0.095
#: What a run does when its hull leaves the water or strikes the seabed
#: (``SimOptions.on_contact``): end there, or fly on to the end and count it.
ON_CONTACT = ("stop", "fly_on")
#: The largest hull radius a run accepts (m): a mistake beyond it, not a vehicle.
MAX_HULL_RADIUS = 10.0


def check_positive(values: dict, may_be_inf: tuple[str, ...] = (),
                   source: str = "<argument>") -> None:
    """Refuse a value that is not a number > 0.

    Parameters
    ----------
    values : dict
        Key -> value; each must be a real number > 0 (not a bool), finite unless its key is
        in ``may_be_inf``.
    may_be_inf : tuple of str
        Keys that may be ``inf``.
    source : str
        The file or argument the values come from, for the message.

    Raises
    ------
    InputError
        Naming ``source`` and the key of the first value refused.
    """
    for key, val in values.items():
        if not (isinstance(val, numbers.Real) and not isinstance(val, bool) and val > 0
                and (is_finite_number(val) or (key in may_be_inf and val == math.inf))):
            raise InputError(source, key, "a number > 0" + (" (inf allowed)" if key in may_be_inf
                                                           else ", finite"), short_repr(val))


def _is_count(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


@dataclass(frozen=True)
class SimOptions:
    """The settings of a batch run that every scenario of it shares, validated on creation.

    Parameters
    ----------
    t_end : float
        Duration (s), a whole number (>= 1) of integration steps ``dt`` (at most
        ``MAX_STEPS``).
    dt : float
        RK4 step (s), > 0; the controller's period must be a whole number of them.
    log : bool
        Keep the log (False: metrics only, O(n) memory).
    log_every : int
        Store every ``log_every``-th sample (>= 1).
    log_columns : tuple of str or None
        The columns to keep ("t" always; names of ``afsmc.sim.closed_loop.LOG_COLUMNS`` and
        the controller's ``info_names``); None: every column. A list is stored as a tuple.
    log_dtype : str
        "float64" or "float32" (half the memory, about 7 significant digits).
    window : (t0, t1)
        Window of E_z, E_u, E_s (eq. (32)), 0 <= t0 < t1 <= t_end; t1 None: t_end.
    bound : float
        A state component (w, q, theta, z) beyond this magnitude is a divergence (> 0).
    max_pitch_deg : float
        |theta| beyond this is a divergence (loss of control); inf: no limit.
    tracking_error, tracking_time : float
        A run whose |z_ref - z| stays beyond ``tracking_error`` (m) for longer than
        ``tracking_time`` (s) without coming ``tracking_error`` nearer flies on but ends as
        "tracking lost" (``afsmc.sim.closed_loop.RunLimits``); tracking_error inf: never.
    surface : bool or None
        Whether z is the depth below the sea surface (True), so that a hull above the water is
        a contact, or a deviation from an operating depth with no surface in reach (False: the
        paper's cases, whose depths 2 m -> 0 m are relative). None: the plant's own reading
        (its ``DEPTH_BELOW_SURFACE``: True for the nonlinear plant of the sea, False for the
        linear model of eq. (5), taken about an operating point; :meth:`for_plant`). The
        wave model reads z as a depth below the surface either way.
    hull_radius : float
        The hull's radius (m, >= 0): its top breaks the surface when the depth of its centre
        is less than this, its bottom strikes the seabed when the centre is nearer than this.
        Default: the REMUS 100's (``REMUS100_HULL_RADIUS``, 0.095 m).
    seabed_depth : float
        The water's depth (m, > hull_radius), the seabed flat beneath; inf: no seabed but the
        mission's (a seabed-following mission's profile is a seabed too).
    on_contact : str
        "stop": a run whose hull leaves the water or strikes the seabed ends at that sample
        with status "broke the surface" / "struck the seabed"; "fly_on": it flies on to the
        end and then ends with that status at its first contact. Either way the metrics
        min_depth, surface_time and min_clearance count it.
    workers : int or None
        Threads (cores) for the batch, >= 1; None: all cores. The numbers do not depend on it.

    Raises
    ------
    InputError
        On creation (and on :meth:`replace`), naming the field and what it must be.

    Examples
    --------
    >>> from afsmc.sim import SimOptions
    >>> opts = SimOptions(t_end=10.0, dt=1e-3, log=False)
    >>> opts.n_steps
    10000
    >>> opts.replace(t_end=2.0).n_steps
    2000
    """

    t_end: float = 50.0
    dt: float = 1e-3
    log: bool = True
    log_every: int = 1
    log_columns: tuple[str, ...] | None = None
    log_dtype: str = "float64"
    window: tuple[float, float | None] = (0.0, None)
    bound: float = 1e4
    max_pitch_deg: float = math.inf
    tracking_error: float = math.inf
    tracking_time: float = 30.0
    surface: bool | None = None
    hull_radius: float = REMUS100_HULL_RADIUS
    seabed_depth: float = math.inf
    on_contact: str = "stop"
    workers: int | None = None

    def __post_init__(self):
        check_positive({"t_end": self.t_end, "dt": self.dt, "bound": self.bound,
                        "max_pitch_deg": self.max_pitch_deg,
                        "tracking_error": self.tracking_error,
                        "tracking_time": self.tracking_time},
                       may_be_inf=("max_pitch_deg", "tracking_error"))
        steps = self.t_end / self.dt
        if not steps <= MAX_STEPS:
            raise InputError("<argument>", "t_end", f"at most {MAX_STEPS:.0e} steps of "
                             f"dt = {self.dt} s", repr(self.t_end))
        if steps < 1 or abs(steps - round(steps)) > 1e-9 * steps:
            raise InputError("<argument>", "t_end", f"a whole number (>= 1) of steps dt = "
                             f"{self.dt} s", repr(self.t_end))
        if not (isinstance(self.log, (bool, np.bool_)) or (_is_count(self.log)
                                                            and self.log in (0, 1))):
            raise InputError("<argument>", "log", "True or False (or 1, 0)", repr(self.log))
        object.__setattr__(self, "log", bool(self.log))
        if not (self.surface is None or isinstance(self.surface, (bool, np.bool_))):
            raise InputError("<argument>", "surface", "True, False or None (the plant's own)",
                             repr(self.surface))
        if self.surface is not None:
            object.__setattr__(self, "surface", bool(self.surface))
        r = self.hull_radius
        if not (is_finite_number(r) and 0 <= r <= MAX_HULL_RADIUS):
            raise InputError("<argument>", "hull_radius", f"a number in [0, {MAX_HULL_RADIUS}]"
                             " (m)", repr(r))
        check_positive({"seabed_depth": self.seabed_depth}, may_be_inf=("seabed_depth",))
        if not self.seabed_depth > 2.0 * r:
            raise InputError("<argument>", "seabed_depth", f"more than the hull's diameter "
                             f"{2.0 * r} m (hull_radius {r} m)", repr(self.seabed_depth))
        if not (isinstance(self.on_contact, str) and self.on_contact in ON_CONTACT):
            raise InputError("<argument>", "on_contact", " or ".join(map(repr, ON_CONTACT)),
                             repr(self.on_contact))
        if not (_is_count(self.log_every) and self.log_every >= 1):
            raise InputError("<argument>", "log_every", "an integer >= 1",
                             repr(self.log_every))
        if not (isinstance(self.log_dtype, str) and self.log_dtype in LOG_DTYPES):
            raise InputError("<argument>", "log_dtype", " or ".join(LOG_DTYPES),
                             repr(self.log_dtype))
        cols = self.log_columns
        if cols is not None:
            if not isinstance(cols, (list, tuple)) or not all(isinstance(c, str) for c in cols):
                raise InputError("<argument>", "log_columns", "a list of column names",
                                 repr(cols))
            object.__setattr__(self, "log_columns", tuple(cols))
        try:
            t0 = float(self.window[0])
            t1 = float(self.t_end if self.window[1] is None else self.window[1])
        except (TypeError, ValueError, IndexError, KeyError):
            t0 = t1 = math.nan
        if not (0.0 <= t0 < t1 <= self.t_end + 1e-9 * self.t_end):
            raise InputError("<argument>", "window", f"(t0, t1) with 0 <= t0 < t1 <= t_end = "
                             f"{self.t_end}", repr(self.window))
        object.__setattr__(self, "window", (self.window[0], self.window[1]))
        if self.workers is not None and not (_is_count(self.workers) and self.workers >= 1):
            raise InputError("<argument>", "workers", "an integer >= 1 or None",
                             repr(self.workers))

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        """The names of the settings, in declaration order.

        Returns
        -------
        tuple of str
        """
        return tuple(f.name for f in dataclasses.fields(cls))

    def replace(self, **changes) -> "SimOptions":
        """A copy with ``changes`` (field name -> value), validated again.

        Parameters
        ----------
        **changes
            New values of fields of :class:`SimOptions`.

        Returns
        -------
        SimOptions

        Raises
        ------
        InputError
            For a name that is not a field, or a value the field refuses.
        """
        unknown = sorted(set(changes) - set(self.fields()))
        if unknown:
            raise InputError("<argument>", unknown[0], "a setting of afsmc.sim.SimOptions ("
                             + ", ".join(self.fields()) + ")", "an unknown keyword")
        return dataclasses.replace(self, **changes) if changes else self

    @property
    def n_steps(self) -> int:
        """Integration steps of a run: t_end / dt, a whole number."""
        return int(round(self.t_end / self.dt))

    @property
    def window_bounds(self) -> tuple[float, float]:
        """The window (t0, t1) of E_z, E_u, E_s as two floats (t1 None: t_end)."""
        t1 = self.t_end if self.window[1] is None else self.window[1]
        return float(self.window[0]), float(t1)

    def for_plant(self, model) -> "SimOptions":
        """These options with ``surface`` None replaced by the plant's own reading.

        Parameters
        ----------
        model : LinearModel or NonlinearModel (or its class)
            Read for its ``DEPTH_BELOW_SURFACE``.

        Returns
        -------
        SimOptions
            ``self`` when ``surface`` is set, else a copy with ``surface`` set.
        """
        if self.surface is not None:
            return self
        return self.replace(surface=bool(getattr(model, "DEPTH_BELOW_SURFACE")))

    @property
    def surface_z(self) -> float:
        """The depth above which the hull is out of the water (m): ``hull_radius``, or -inf
        without a surface (``surface`` None: see :meth:`for_plant`, which a run applies
        first; read alone it counts as no surface)."""
        return float(self.hull_radius) if self.surface else -math.inf

    @property
    def seabed_z(self) -> float:
        """The depth beyond which the hull is in the flat seabed (m): ``seabed_depth`` less
        ``hull_radius`` (inf: no seabed)."""
        return float(self.seabed_depth) - float(self.hull_radius)

    @property
    def dtype(self):
        """The numpy type of the log (:data:`LOG_DTYPES`)."""
        return LOG_DTYPES[self.log_dtype]
