"""Sines, cosines and exponentials carried from one evaluation to the next.

Within an RK4 step the plant is evaluated four times at nearby points: a wave's phase
k x_n + omega t changes by about 1e-2 between them, its depth exponent k z by less. cos and sin
at a new angle follow from those at the last one by a rotation through the (small) change a,

  cos(x + a) = cos(x) cos(a) - sin(x) sin(a),   sin(x + a) = sin(x) cos(a) + cos(x) sin(a),

and exp(y + b) = exp(y) exp(b), with cos(a), sin(a), exp(b) from their Taylor series, which for
|a|, |b| <= MAX_INCREMENT are exact to double precision (the remainders are below 1e-19). This
costs a few multiplications instead of a call to the math library, and vectorises over wave
components. The rounding of the rotations would accumulate, so every RESYNC-th evaluation, the
first one and any after a larger change are evaluated directly. The change is formed from the
differences of the arguments (dt, dx, dz: exact for nearby values), so the carried angle does
not drift either. Used for the waves (:func:`afsmc.models.environment.wave_loads_cached`),
where the calls were most of the cost of a step. Not for the pitch: carried this way it
measured no faster than the math library (BENCHMARKS.md). The sinusoids of time turn through
the same angle every half step, so they need no series (:func:`afsmc.sim.plant.carried_sines`).
"""
from __future__ import annotations

from ..jit import njit

#: A carried value is evaluated directly at least every this many evaluations (16 RK4 steps).
RESYNC = 64
#: The largest change of angle (rad) or exponent that a rotation takes; beyond it the value is
#: evaluated directly.
MAX_INCREMENT = 0.05


@njit(forceinline=True)
def cos_sin_small(a):
    """cos(a), sin(a) for |a| <= MAX_INCREMENT by their Taylor series to a^8 and a^9
    (remainders below 1e-19 there)."""
    a2 = a * a
    c = 1.0 + a2 * (-1.0 / 2.0 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40320.0))))
    s = a * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0
                                                                 + a2 * (1.0 / 362880.0)))))
    return c, s


@njit(forceinline=True)
def exp_small(b):
    """exp(b) for |b| <= MAX_INCREMENT by its Taylor series to b^9 (remainder below 1e-19
    there)."""
    return 1.0 + b * (1.0 + b * (1.0 / 2.0 + b * (1.0 / 6.0 + b * (1.0 / 24.0 + b * (
        1.0 / 120.0 + b * (1.0 / 720.0 + b * (1.0 / 5040.0 + b * (1.0 / 40320.0 + b * (
            1.0 / 362880.0)))))))))
