"""Controller nouns with explicit state, for use in a user's own loop.

>>> ctrl = AFSMC.paper()                   # doctest: +SKIP
>>> state = ctrl.init()
>>> u, state, info = ctrl.step(x, z_ref, state)
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..design import SMCDesign
from ..fuzzy import FuzzySystem
from ..fuzzy.paper_units import aux_unit, main_unit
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
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"controller sample time dt must be > 0 s, found {self.dt!r}")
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
        """
        e = np.asarray(x, dtype=float)[:4].copy()
        e[2] -= theta_ref
        e[3] -= z_ref
        new = np.array(state, dtype=float, copy=True)
        info = np.empty(laws.INFO_SIZE)
        scratch = np.empty(laws.control_scratch_size(self._ap))  # type: ignore[attr-defined]
        u = laws.control_step(int(self.kind), *self.arrays, e, self.dt, new, info, scratch)
        return u, new, StepInfo(*map(float, info))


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
