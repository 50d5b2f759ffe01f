"""Sines, cosines and exponentials carried from one evaluation to the next.

Within an RK4 step the plant is evaluated four times at nearby points: the stage times differ
by dt/2, the pitch by q dt/2, a wave's phase k x_n + omega t by about 1e-2. cos and sin at a
new angle follow from those at the last one by a rotation through the (small) change a,

  cos(x + a) = cos(x) cos(a) - sin(x) sin(a),   sin(x + a) = sin(x) cos(a) + cos(x) sin(a),

and exp(y + b) = exp(y) exp(b), with cos(a), sin(a), exp(b) from their Taylor series, which for
|a|, |b| <= MAX_INCREMENT are exact to double precision (the remainders are below 1e-19). This
costs a few multiplications instead of a call to the math library, and vectorises over wave
components. The rounding of the rotations would accumulate, so every RESYNC-th evaluation, the
first one and any after a larger change are evaluated directly. The change is formed as the
difference of the two angles' arguments (dt, dx, d theta: exact for nearby values), so the
carried angle does not drift either.
"""
from __future__ import annotations

import math

from ..jit import njit

#: A carried value is evaluated directly at least every this many evaluations (16 RK4 steps).
RESYNC = 64
#: The largest change of angle (rad) or exponent that a rotation takes; beyond it the value is
#: evaluated directly.
MAX_INCREMENT = 0.05
#: The layout of a carried cos/sin (:func:`carried_cos_sin`): the angle, its cos and sin, and
#: the evaluations since the last direct one (0: none yet).
(SLOT_ANGLE, SLOT_COS, SLOT_SIN, SLOT_COUNT) = range(4)
SLOT_SIZE = 4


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


@njit(forceinline=True)
def carried_cos_sin(angle, slots, at):
    """(cos(angle), sin(angle)) by way of the carried slot ``slots[at:at + SLOT_SIZE]``
    (layout SLOT_*; zeros: empty), rotated from the slot's last angle when that is within
    MAX_INCREMENT and fewer than RESYNC rotations ago, else evaluated directly; the slot then
    holds ``angle``. Agrees with math.cos, math.sin to about 1e-15 (tested)."""
    count = slots[at + SLOT_COUNT]
    d = angle - slots[at + SLOT_ANGLE]
    if 0.0 < count < RESYNC and abs(d) <= MAX_INCREMENT:
        ca, sa = cos_sin_small(d)
        c0, s0 = slots[at + SLOT_COS], slots[at + SLOT_SIN]
        c, s = c0 * ca - s0 * sa, s0 * ca + c0 * sa
        count += 1.0
    else:
        c, s = math.cos(angle), math.sin(angle)
        count = 1.0
    slots[at + SLOT_ANGLE], slots[at + SLOT_COS], slots[at + SLOT_SIN] = angle, c, s
    slots[at + SLOT_COUNT] = count
    return c, s
