"""Numbers with physical ranges for the scenario schema (documented in docs/scenarios.md), and
the strict base every settings table of a file derives from."""
from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field


class Strict(BaseModel):
    """A table of a settings file: unknown keys refused, frozen once read (the one
    declaration of that rule for scenario, campaign and tuning files)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def bounded(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
            hi_open: bool = False, inf: bool = False):
    """A strict float in [lo, hi] (open ends as asked), as a pydantic field type.

    Parameters
    ----------
    lo, hi : float or None
        The bounds (None: unbounded on that side).
    lo_open, hi_open : bool
        Exclude the bound itself.
    inf : bool
        Allow +inf too, meaning "no limit". NaN never passes.

    Returns
    -------
    typing.Annotated
        ``float`` with the constraints.
    """
    bounds = {("gt" if lo_open else "ge"): lo} if lo is not None else {}
    if inf:
        def upper(v: float) -> float:
            if hi is not None and not (v == math.inf or (v < hi if hi_open else v <= hi)):
                raise ValueError(f"a number {'<' if hi_open else '<='} {hi:g}, or inf")
            return v
        return Annotated[float, Field(strict=True, **bounds), AfterValidator(upper)]
    if hi is not None:
        bounds["lt" if hi_open else "le"] = hi
    return Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]


#: The ranges (documented in docs/scenarios.md). Magnitudes: forces in N, moments in N m.
MAX_SPEED, MIN_SPEED = 20.0, 0.05          # m/s
MAX_HS, MIN_TP, MAX_TP = 30.0, 0.5, 40.0   # m, s
MAX_DEPTH = 1e4                            # m (the simulator's divergence bound)
MAX_TIME = 1e8                             # s (about three years)
MIN_DT, MAX_DT = 1e-6, 1.0                 # s
MAX_GAIN = 1e6
MAX_LOAD = 1e6                             # N, N m
MAX_OMEGA = 1e3                            # rad/s
MAX_SEED = 2**63 - 1

Depth = bounded(-MAX_DEPTH, MAX_DEPTH)
Time = bounded(0.0, MAX_TIME)
Gain = bounded(0.0, MAX_GAIN, lo_open=True)
NonNegGain = bounded(0.0, MAX_GAIN)
NegativeGain = bounded(-MAX_GAIN, 0.0, hi_open=True)
Load = bounded(-MAX_LOAD, MAX_LOAD)
Omega = bounded(0.0, MAX_OMEGA)
Name = Annotated[str, Field(strict=True, min_length=1, max_length=200)]
Text = Annotated[str, Field(strict=True, max_length=4000)]
