"""The one check of a scalar design input: a real number (not a bool), not NaN, finite unless
asked, > 0 (or >= 0). Raises DesignError naming the function and the key."""
from __future__ import annotations

import math
import numbers

from ..errors import DesignError


def require_number(where: str, key: str, value, *, zero: bool = False,
                   inf: bool = False) -> float:
    """``value`` as a float, or DesignError "``where``: ``key`` must be a number, finite and
    > 0, found ..." (``>= 0`` with ``zero``; inf accepted with ``inf``)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and \
        not math.isnan(value) and (inf or math.isfinite(value)) and \
        (value >= 0 if zero else value > 0)
    if not ok:
        raise DesignError(f"{where}: {key} must be a number, {'' if inf else 'finite and '}"
                          f"{'>= 0' if zero else '> 0'}{' (inf allowed)' if inf else ''}, "
                          f"found {value!r}")
    return float(value)
