"""Controller nouns with explicit state, for use in a user's own loop.

>>> ctrl = AFSMC.paper()                   # doctest: +SKIP
>>> state = ctrl.init()
>>> u, state, info = ctrl.step(x, z_ref, state)
"""
from __future__ import annotations

import enum
import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..design import SMCDesign
from ..fuzzy import FuzzySystem
from ..fuzzy.paper_units import aux_unit, main_unit
from ..errors import InputError
from . import laws


class ControllerKind(enum.IntEnum):
    SMC = laws.KIND_SMC
    AFSMC = laws.KIND_AFSMC


@dataclass(frozen=True)
class StepInfo:
    """Internals of one control update."""

    s: float
    u_eq: float
    u_cr: float
    s_dot: float


@dataclass(frozen=True)
class _SlidingController:
    design: SMCDesign
    dt: float
    kind: ControllerKind
    main: FuzzySystem
    aux: FuzzySystem
    gains: laws.AfsmcGains

    def __post_init__(self):
        if not (isinstance(self.dt, numbers.Real) and not isinstance(self.dt, bool)
                and np.isfinite(self.dt) and self.dt > 0):
            raise InputError("<argument>", "dt", "a controller sample time > 0 s", repr(self.dt))
        g = self.gains
        for name in ("k1", "k2", "k3", "a1", "a2", "tau_sdot", "u_limit"):
            value = getattr(g, name)
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and value > 0
                    and (math.isfinite(value) or name == "u_limit")):
                raise InputError("<argument>", f"gains.{name}",
                                 "a number > 0" + (" (inf: off)" if name == "u_limit"
                                                   else ", finite"), repr(value))
        object.__setattr__(self, "_sa", laws.sliding_arrays(self.design))
        object.__setattr__(self, "_ap",
                           laws.AfsmcArrays(self.main.arrays, self.aux.arrays, self.gains))

    @property
    def arrays(self) -> tuple[laws.SlidingArrays, laws.AfsmcArrays]:
        """Array form for the compiled simulator."""
        return self._sa, self._ap  # type: ignore[attr-defined]

    def init(self) -> np.ndarray:
        """Initial controller state (u_cr = 0, s_dot filter not started)."""
        return np.zeros(laws.STATE_SIZE)

    def step(self, x, z_ref: float, state: np.ndarray, theta_ref: float = 0.0):
        """One control update from the measured state x = [w, q, theta, z] (SI, radians) and
        the references (``theta_ref`` goes with a depth rate: -asin(dz_ref/dt / U)).

        Returns ``(u, new_state, info)``; ``state`` is not modified.

        Raises
        ------
        InputError
            if ``x`` is not 4 (or 5: [w, q, theta, z, x_n]) numbers, ``state`` is not a vector
            of ``STATE_SIZE`` numbers from :meth:`init` / an earlier step, or any input is not
            finite. A non-finite sample (a sensor dropout) is refused, never absorbed: the
            controller state stays as it was, so the caller can hold the last command, skip the
            sample and carry on with the same ``state``.
        """
        e = _finite_vector(x, (4, 5), "x", "measured [w, q, theta, z]")[:4].copy()
        new = _finite_vector(state, (laws.STATE_SIZE,), "state",
                             "the controller state from init() or a previous step()").copy()
        for key, value in (("z_ref", z_ref), ("theta_ref", theta_ref)):
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise InputError("<argument>", key, "a finite number", repr(value))
        e[2] -= theta_ref
        e[3] -= z_ref
        info = np.empty(laws.INFO_SIZE)
        scratch = np.empty(laws.control_scratch_size(self._ap))  # type: ignore[attr-defined]
        u = laws.control_step(int(self.kind), *self.arrays, e, self.dt, new, info, scratch)
        return u, new, StepInfo(*map(float, info))


def _finite_vector(value, lengths: tuple[int, ...], key: str, what: str) -> np.ndarray:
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


class SMC(_SlidingController):
    """The robust SMC of eqs. (11)-(14), (30). ``u_limit`` (rad): the anti-windup limit of the
    depth integral of a design with integral action (inf: off)."""

    def __init__(self, design: SMCDesign, dt: float = 1e-3, u_limit: float = math.inf):
        super().__init__(design, dt, ControllerKind.SMC, main_unit(), aux_unit(),
                         laws.AfsmcGains(u_limit=u_limit))


class AFSMC(_SlidingController):
    """The adaptive fuzzy SMC of eqs. (29), (31): u = u_cr + u_eq, u_cr integrated from the
    main fuzzy unit scaled by the auxiliary one."""

    def __init__(self, design: SMCDesign, dt: float = 1e-3, gains: laws.AfsmcGains | None = None,
                 main: FuzzySystem | None = None, aux: FuzzySystem | None = None):
        super().__init__(design, dt, ControllerKind.AFSMC, main or main_unit(),
                         aux or aux_unit(), gains or laws.AfsmcGains())
