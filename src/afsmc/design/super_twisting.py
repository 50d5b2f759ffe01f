"""Gains of the super-twisting algorithm (Levant 1993) and their sufficient condition.

On the sliding variable of eq. (9), s' = phi(t) + v_st, with the super-twisting input
v_st = -k1 |s|^(1/2) sign(s) + v, v' = -k2 sign(s). When |phi'(t)| <= L, s = s' = 0 is reached
in finite time if (Levant, Int. J. Control 58 (1993) 1247-1263, with Gamma_m = Gamma_M = 1):

    k2 > L   and   k1^2 >= 4 L (k2 + L) / (k2 - L)                                  (ST-1)

The often quoted choice k1 = 1.5 sqrt(L), k2 = 1.1 L (Levant, Automatica 34 (1998) 379-384)
works well in practice but does not satisfy (ST-1); it is accepted only when asked for
(``require_condition=False``). Here phi is the matched disturbance as seen by s: a disturbance
equivalent to a fin angle d(t) gives phi = B2 d, so L = |B2| L_fin with |d'| <= L_fin (rad/s).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from ..errors import DesignError
from .checks import require_number


@dataclass(frozen=True)
class SuperTwistingGains:
    """Result of :func:`super_twisting_gains`.

    Attributes
    ----------
    k1, k2 : float        the gains (in the units of s: k1 s^(1/2)/s, k2 1/s^2)
    L : float             bound on |phi'| in units of s per s^2 (= |B2| L_fin)
    L_fin : float         the same bound as the rate of the equivalent fin angle (rad/s)
    condition_st1 : bool  whether (ST-1) holds
    k1_min : float        the smallest k1 (ST-1) allows for this k2 (inf if k2 <= L)
    """

    k1: float
    k2: float
    L: float
    L_fin: float
    condition_st1: bool
    k1_min: float


def super_twisting_gains(B2: float, L_fin: float, k1: float | None = None,
                         k2: float | None = None, require_condition: bool = True
                         ) -> SuperTwistingGains:
    """Gains for the disturbance-rate bound ``L_fin`` (rad/s of equivalent fin angle).

    Defaults: k2 = 4 L and k1 = 1.05 x the smallest value (ST-1) allows. Raises DesignError
    when (ST-1) fails and ``require_condition`` is set, naming the smallest k1.

    Parameters
    ----------
    B2 : float
        The input gain of s' (the regular form's B2; finite, not 0).
    L_fin : float
        Bound on the rate of the matched disturbance as an equivalent fin angle, rad/s
        (finite, > 0): L = |B2| L_fin.
    k1 : float, optional
        The gain of |s|^(1/2) sign(s) (> 0); default 1.05 x the smallest (ST-1) allows.
    k2 : float, optional
        The gain of v' = -k2 sign(s) (> 0); default 4 L.
    require_condition : bool
        Refuse gains that do not satisfy (ST-1).

    Returns
    -------
    SuperTwistingGains
        k1, k2, L, L_fin, whether (ST-1) holds and the smallest k1 it allows.

    Raises
    ------
    DesignError
        For a B2 or bound that is not finite, gains that are not positive, k2 <= L without a
        k1, or gains that fail (ST-1) when ``require_condition`` is set.
    """
    if not (isinstance(B2, numbers.Real) and not isinstance(B2, bool) and math.isfinite(B2)
            and B2 != 0.0):
        raise DesignError(f"super_twisting_gains: B2 must be finite and not 0, found {B2!r}")
    L = abs(B2) * require_number("super_twisting_gains", "L_fin", L_fin)
    for key, value in (("k1", k1), ("k2", k2)):
        if value is not None:
            require_number("super_twisting_gains", key, value)
    k2 = 4.0 * L if k2 is None else float(k2)
    k1_min = math.sqrt(4.0 * L * (k2 + L) / (k2 - L)) if k2 > L else math.inf
    if k1 is None and not k2 > L:
        raise DesignError(f"super_twisting_gains: k2 = {k2:.6g} does not exceed L = {L:.6g} "
                          "(|B2| L_fin), so no k1 satisfies Levant's condition; raise k2, or "
                          "give k1 (and require_condition = false) to fly it unproven")
    k1 = 1.05 * k1_min if k1 is None else float(k1)
    ok = k2 > L and k1 >= k1_min
    if require_condition and not ok:
        raise DesignError(f"super_twisting_gains: k1 = {k1:.6g}, k2 = {k2:.6g} do not satisfy "
                          f"Levant's condition k2 > L = {L:.6g}, k1 >= {k1_min:.6g} (L = |B2| "
                          f"L_fin = {abs(B2):.6g} x {L_fin:.6g}); raise the gains, or set "
                          "require_condition = false to fly them unproven")
    return SuperTwistingGains(k1, k2, L, float(L_fin), ok, k1_min)
