"""How a run ends: the kernel's status codes, and the divergence test of the depth-plane state.

The codes are those of :class:`afsmc.sim.RunStatus` (``simulate.status_of``). They sit below
the kernel and the plants, so that a plant's divergence test
(:mod:`afsmc.sim.plant_contract`) can return them.
"""
from __future__ import annotations

import math

from ..jit import njit

(STATUS_OK, STATUS_NONFINITE, STATUS_BOUND, STATUS_PITCH, STATUS_INTERRUPTED,
 STATUS_TRACKING_LOST, STATUS_SURFACE, STATUS_SEABED, STATUS_ESTIMATOR) = range(9)


@njit(forceinline=True)
def divergence(x, limits):
    """STATUS_OK, or how the depth-plane state x has diverged
    (:class:`afsmc.sim.closed_loop.RunLimits`): a non-finite
    component, a component of [w, q, theta, z] beyond ``bound``, |theta| beyond
    ``max_pitch``."""
    status = STATUS_OK
    for r in range(x.shape[0]):
        if not math.isfinite(x[r]):
            status = STATUS_NONFINITE
        elif r < 4 and abs(x[r]) > limits.bound:
            status = STATUS_BOUND
    if status == STATUS_OK and abs(x[2]) > limits.max_pitch:
        status = STATUS_PITCH
    return status
