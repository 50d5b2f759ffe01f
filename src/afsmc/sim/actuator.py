"""Stern-plane actuator: saturation, rate limit and first-order servo lag.

Per integration step of length dt, with the command c held:
  c_sat   = clip(c, -max, max)
  target  = c_sat + (delta - c_sat) exp(-dt / tau)      (exact first-order lag; tau = 0: c_sat)
  delta  <- clip(delta + clip(target - delta, -rate dt, rate dt), -max, max)
The fin angle is held over the RK4 step. Angles in radians inside; degrees only in ``*_deg``.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import InputError
from ..jit import njit


class FinArrays(NamedTuple):
    max_angle: float   # rad
    max_rate: float    # rad/s
    tau: float         # s


@dataclass(frozen=True)
class Fins:
    """Stern-plane limits. Defaults: ideal (no limit, no lag), as in the paper.

    The command is saturated, lagged and rate limited as the module docstring writes it.

    Parameters
    ----------
    max_deg : float
        Largest |fin angle| (deg), > 0; inf: no saturation.
    rate_deg_s : float
        Largest |fin rate| (deg/s), > 0; inf: no rate limit.
    tau : float
        Time constant of the first-order servo lag (s), finite, >= 0; 0: no lag.

    Raises
    ------
    InputError
        On creation, for a value that is not a number in its range.
    """

    max_deg: float = math.inf
    rate_deg_s: float = math.inf
    tau: float = 0.0

    def __post_init__(self):
        real = all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                   for v in (self.max_deg, self.rate_deg_s, self.tau))
        if not (real and self.max_deg > 0 and self.rate_deg_s > 0
                and math.isfinite(self.tau) and self.tau >= 0):
            raise InputError("<argument>", "fins", "max_deg > 0, rate_deg_s > 0 (inf: no "
                             "limit), finite tau >= 0 s",
                             f"{self.max_deg!r}, {self.rate_deg_s!r}, {self.tau!r}")

    @property
    def arrays(self) -> FinArrays:
        """The limits as the compiled kernel reads them (:func:`fin_update`): a ``FinArrays``
        of max_angle (rad), max_rate (rad/s) and tau (s)."""
        return FinArrays(math.radians(self.max_deg), math.radians(self.rate_deg_s),
                         float(self.tau))

    @property
    def ideal(self) -> bool:
        """True when the fins follow the command exactly: no angle limit, no rate limit and
        no lag (the defaults, the paper's fins)."""
        return math.isinf(self.max_deg) and math.isinf(self.rate_deg_s) and self.tau == 0.0


@njit(forceinline=True)
def fin_update(delta, command, dt, fin):
    """The fin angle after one step (see module docstring)."""
    c = min(max(command, -fin.max_angle), fin.max_angle)
    target = c
    if fin.tau > 0.0:
        target = c + (delta - c) * math.exp(-dt / fin.tau)
    step = min(max(target - delta, -fin.max_rate * dt), fin.max_rate * dt)
    return min(max(delta + step, -fin.max_angle), fin.max_angle)
