"""The control laws of eqs. (11)-(14), (29)-(31) as compiled functions on arrays.

Single input (the depth plane has one stern-plane angle): s, K, K*, B2, P are scalars here;
the design functions keep the general matrix form. The controller sees the error state
e = x - x_ref with x_ref = [0, 0, 0, z_ref] (an equilibrium of eq. (4) for any z_ref).

Controller state (a float64 vector of length ``STATE_SIZE``):
``[u_cr, s_prev, s_dot_filtered, started, integral of depth error]``. The last entry is used
by designs with integral action (:func:`afsmc.design.augment_with_integral`): their sliding
variable sees e = [w, q, theta - theta_r, z - z_r, int (z - z_r) dt].
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from ..jit import njit

from ..design import SMCDesign
from ..fuzzy.engine import FisArrays, evaluate, scratch_size

KIND_SMC, KIND_AFSMC = 0, 1
STATE_SIZE = 5
U_CR, S_PREV, S_DOT, STARTED, INT_Z = 0, 1, 2, 3, 4
INFO_SIZE = 4
INFO_S, INFO_U_EQ, INFO_U_CR, INFO_S_DOT = 0, 1, 2, 3


class SlidingArrays(NamedTuple):
    """Scalar/array form of an :class:`SMCDesign` for compiled code."""

    M: np.ndarray      # (n, n), n = 4, or 5 with integral action
    C1: np.ndarray     # (n - 1,)
    L: np.ndarray      # (n - 1,)
    K: float
    K_star: float
    B2: float
    P: float
    rho: float
    sigma: float
    r_D2: float


class AfsmcGains(NamedTuple):
    """Scalings of the two fuzzy units (paper: k1 = 1.5, k2 = 1, k3 = 30, a1 = 1, a2 = 2), the
    time constant of the s_dot filter (reading R11) and the anti-windup limit (rad): when finite,
    u_cr stops integrating while |u_cr + u_eq| >= u_limit and the rate pushes further out
    (conditional integration). inf: off, as in the paper."""

    k1: float = 1.5
    k2: float = 1.0
    k3: float = 30.0
    a1: float = 1.0
    a2: float = 2.0
    tau_sdot: float = 0.02
    u_limit: float = math.inf


class AfsmcArrays(NamedTuple):
    main: FisArrays
    aux: FisArrays
    gains: AfsmcGains


def sliding_arrays(d: SMCDesign) -> SlidingArrays:
    """Pack a single-input design for compiled code."""
    if d.B2.shape != (1, 1) or d.M.shape[0] not in (4, 5):
        raise ValueError("compiled laws are single-input with 4 states (5 with integral "
                         f"action); found B2 {d.B2.shape}, M {d.M.shape}")
    return SlidingArrays(np.ascontiguousarray(d.M), np.ascontiguousarray(d.C1[0]),
                         np.ascontiguousarray(d.L[0]), float(d.K[0, 0]), float(d.K_star[0, 0]),
                         float(d.B2[0, 0]), float(d.P[0, 0]), d.rho, d.sigma, d.r_D2)


@njit(inline="always")
def sliding_variable(sa, e, zeta, x1):
    """x_hat = M [e, zeta] (eq. (6); zeta only with integral action, n = 5) into x1 (the first
    n - 1 components); returns s = C1 x1_hat + x2_hat (eq. (9), C2 = 1)."""
    n = sa.M.shape[0]
    s = 0.0
    x2 = 0.0
    for r in range(n):
        acc = 0.0
        for c in range(4):
            acc += sa.M[r, c] * e[c]
        if n == 5:
            acc += sa.M[r, 4] * zeta
        if r < n - 1:
            x1[r] = acc
            s += sa.C1[r] * acc
        else:
            x2 = acc
    return s + x2


@njit(inline="always")
def equivalent_control(sa, x1, s):
    """u_eq = -B2^-1 [L x1_hat + (K - K*) s]   (eq. (12))."""
    acc = (sa.K - sa.K_star) * s
    for r in range(sa.L.shape[0]):
        acc += sa.L[r] * x1[r]
    return -acc / sa.B2


@njit(inline="always")
def robust_control(sa, s):
    """u_cr = -r_D2^-1 (1 + rho / (|B2^T P s| + sigma)) B2^T P s   (eq. (14))."""
    v = sa.B2 * sa.P * s
    return -(1.0 + sa.rho / (abs(v) + sa.sigma)) * v / sa.r_D2


@njit(inline="always")
def filtered_s_dot(s, dt, tau, state):
    """s_dot from the measured s: backward difference through a first-order low-pass filter
    of time constant tau (discretised by backward Euler; reading R11). Updates state."""
    if state[STARTED] == 0.0:
        state[S_PREV] = s
        state[S_DOT] = 0.0
        state[STARTED] = 1.0
        return 0.0
    raw = (s - state[S_PREV]) / dt
    state[S_DOT] += dt / (tau + dt) * (raw - state[S_DOT])
    state[S_PREV] = s
    return state[S_DOT]


def control_scratch_size(ap) -> int:
    """Length of the scratch vector :func:`control_step` needs."""
    return 4 + max(scratch_size(ap.main), scratch_size(ap.aux))


@njit(inline="always")
def fuzzy_rate(ap, B2, s, s_dot, scratch):
    """u_cr' = sign(B2) k3 a3 W1^T Phi1(k1 s, k2 s_dot), a3 = W2^T Phi2(a1 s, a2 s_dot)
    (eq. (29) with the reading R10 of how k3 and a3 combine). sign(B2) makes the law
    independent of the sign the transform gives B2."""
    g = ap.gains
    y = evaluate(ap.main, g.k1 * s, g.k2 * s_dot, scratch)
    a3 = evaluate(ap.aux, g.a1 * s, g.a2 * s_dot, scratch)
    return math.copysign(1.0, B2) * g.k3 * a3 * y


@njit(inline="always")
def control_step(kind, sa, ap, e, dt, state, info, scratch):
    """One control update: returns u = u_cr + u_eq (eq. (11)); SMC: eq. (30), AFSMC: eq. (31).

    ``state`` (length STATE_SIZE) is updated in place; ``scratch`` is a work vector of length
    ``control_scratch_size(ap)`` (nothing is allocated); ``info`` receives s, u_eq, u_cr and
    s_dot (the filtered s_dot is computed for both laws so that it can be logged; only the
    AFSMC uses it). For the AFSMC, u uses u_cr(k) and u_cr(k+1) = u_cr(k) + dt u_cr'(k)
    (forward Euler of the integral in eq. (29)), held while saturated (``AfsmcGains.u_limit``);
    with integral action the depth integral is held likewise.
    """
    x1 = scratch[:4]
    s = sliding_variable(sa, e, state[INT_Z], x1)
    u_eq = equivalent_control(sa, x1, s)
    s_dot = filtered_s_dot(s, dt, ap.gains.tau_sdot, state)
    if kind == KIND_SMC:
        u_cr = robust_control(sa, s)
    else:
        u_cr = state[U_CR]
        rate = fuzzy_rate(ap, sa.B2, s, s_dot, scratch[4:])
        u = u_cr + u_eq
        if abs(u) >= ap.gains.u_limit and rate * u > 0.0:
            rate = 0.0                                   # anti-windup: hold the integral
        state[U_CR] = u_cr + dt * rate
    if sa.M.shape[0] == 5:
        u = u_cr + u_eq
        if not (abs(u) >= ap.gains.u_limit):             # anti-windup for the depth integral
            state[INT_Z] += dt * e[3]
    info[INFO_S] = s
    info[INFO_U_EQ] = u_eq
    info[INFO_U_CR] = u_cr
    info[INFO_S_DOT] = s_dot
    return u_cr + u_eq
