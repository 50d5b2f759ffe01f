"""The pieces the sliding-mode laws share (eqs. (6), (9), (12), (14), (29)), compiled, on arrays.

Used by :mod:`.smc`, :mod:`.afsmc`, :mod:`.bl_smc` and :mod:`.stsmc`.

Single input (the depth plane has one stern-plane angle): s, K, K*, B2, P are scalars here;
the design functions keep the general matrix form. The controller sees the error state
e = x - x_ref with x_ref = [w0, 0, theta0 + theta_ref, z_ref] and adds the fin angle of the
operating point (w0, theta0, fin0) its design model was taken about: the origin for eq. (4)
(then x_ref is an equilibrium for any z_ref), a trim for :func:`afsmc.design.linearize`.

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
from ..models import ORIGIN, OperatingPoint
from ..fuzzy.engine import FisArrays, evaluate, scratch_size

STATE_NAMES = ("u_cr", "s_prev", "s_dot", "started", "int_z")
STATE_SIZE = len(STATE_NAMES)
U_CR, S_PREV, S_DOT, STARTED, INT_Z = range(STATE_SIZE)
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
    op: OperatingPoint  # the design model's operating point (w0, theta0, fin0)


class AfsmcGains(NamedTuple):
    """Scalings of the two fuzzy units (paper: k1 = 1.5, k2 = 1, k3 = 30, a1 = 1, a2 = 2), the
    time constant of the s_dot filter (reading R11) and the anti-windup limit (rad): when finite,
    u_cr stops integrating while |u| >= u_limit (u = fin0 + u_cr + u_eq) and the rate pushes
    further out (conditional integration). inf: off, as in the paper.

    Attributes
    ----------
    k1, k2 : float
        Input scalings of the main unit: it reads (k1 s, k2 s_dot) (eq. (29)).
    k3 : float
        Output scaling of the main unit: u_cr' = sign(B2) k3 a3 W1^T Phi1 (eq. (29)).
    a1, a2 : float
        Input scalings of the auxiliary unit, which gives a3 from (a1 s, a2 s_dot).
    tau_sdot : float
        Time constant of the s_dot filter, s (reading R11).
    u_limit : float
        Anti-windup limit, rad (inf: off).
    """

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


def sliding_arrays(d: SMCDesign, op: OperatingPoint = ORIGIN) -> SlidingArrays:
    """Pack a single-input design, designed about ``op``, for compiled code."""
    if d.B2.shape != (1, 1) or d.M.shape[0] not in (4, 5):
        raise ValueError("compiled laws are single-input with 4 states (5 with integral "
                         f"action); found B2 {d.B2.shape}, M {d.M.shape}")
    return SlidingArrays(_frozen(d.M), _frozen(d.C1[0]), _frozen(d.L[0]), float(d.K[0, 0]),
                         float(d.K_star[0, 0]), float(d.B2[0, 0]), float(d.P[0, 0]), d.rho,
                         d.sigma, d.r_D2, OperatingPoint(*(float(v) for v in op)))


def _frozen(a) -> np.ndarray:
    """A read-only C-contiguous float copy. Always read-only: numba types a read-only array
    apart from a writable one, so a design whose transform happened to be writable (the QR
    one) would compile a kernel of its own."""
    out = np.array(a, dtype=float, order="C")
    out.setflags(write=False)
    return out


@njit(forceinline=True)
def _transform_row(sa, r, e, zeta):
    """Row r of x_hat = M [e, zeta] (eq. (6)), summed in column order (zeta, the depth
    integral, only with integral action, n = 5)."""
    acc = 0.0 + sa.M[r, 0] * e[0] + sa.M[r, 1] * e[1] + sa.M[r, 2] * e[2] + sa.M[r, 3] * e[3]
    if sa.M.shape[0] == 5:
        acc += sa.M[r, 4] * zeta
    return acc


@njit(forceinline=True)
def sliding_variable(sa, e, zeta):
    """(s, x1_hat): x_hat = M [e, zeta] (eq. (6)) of the error state e (a 4-tuple; zeta only
    with integral action, n = 5) and s = C1 x1_hat + x2_hat (eq. (9), C2 = 1); x1_hat is the
    first n - 1 components of x_hat, as a 4-tuple (0 after them). Values, not arrays: they
    stay in registers."""
    # not literal row numbers (each literal would compile the row again); unsigned, so that
    # numba adds no fix-up for a negative index
    r0, one = np.uint64(0), np.uint64(1)
    a0, a1 = _transform_row(sa, r0, e, zeta), _transform_row(sa, r0 + one, e, zeta)
    a2 = _transform_row(sa, r0 + one + one, e, zeta)
    a3 = _transform_row(sa, r0 + one + one + one, e, zeta)
    s = 0.0 + sa.C1[0] * a0 + sa.C1[1] * a1 + sa.C1[2] * a2
    if sa.M.shape[0] == 5:
        s += sa.C1[3] * a3
        return s + _transform_row(sa, r0 + np.uint64(4), e, zeta), (a0, a1, a2, a3)
    return s + a3, (a0, a1, a2, 0.0)


@njit(forceinline=True)
def equivalent_control(sa, x1, s):
    """u_eq = -B2^-1 [L x1_hat + (K - K*) s]   (eq. (12)); x1_hat a 4-tuple (its first
    ``len(sa.L)`` entries are used)."""
    acc = (sa.K - sa.K_star) * s + sa.L[0] * x1[0] + sa.L[1] * x1[1] + sa.L[2] * x1[2]
    if sa.L.shape[0] == 4:
        acc += sa.L[3] * x1[3]
    return -acc / sa.B2


@njit(forceinline=True)
def robust_control(sa, s):
    """u_cr = -r_D2^-1 (1 + rho / (|B2^T P s| + sigma)) B2^T P s   (eq. (14))."""
    v = sa.B2 * sa.P * s
    return -(1.0 + sa.rho / (abs(v) + sa.sigma)) * v / sa.r_D2


@njit(forceinline=True)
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


def fuzzy_scratch_size(main: FisArrays, aux: FisArrays) -> int:
    """Length of the scratch vector the AFSMC's step needs (its fuzzy units')."""
    return max(scratch_size(main), scratch_size(aux))


@njit(forceinline=True)
def fuzzy_rate(ap, B2, s, s_dot, scratch):
    """u_cr' = sign(B2) k3 a3 W1^T Phi1(k1 s, k2 s_dot), a3 = W2^T Phi2(a1 s, a2 s_dot)
    (eq. (29) with the reading R10 of how k3 and a3 combine). sign(B2) makes the law
    independent of the sign the transform gives B2."""
    g = ap.gains
    y = evaluate(ap.main, g.k1 * s, g.k2 * s_dot, scratch)
    a3 = evaluate(ap.aux, g.a1 * s, g.a2 * s_dot, scratch)
    return math.copysign(1.0, B2) * g.k3 * a3 * y


@njit(forceinline=True)
def sliding_update(sa, y, z_ref, theta_ref, dt, tau, state):
    """The error state e = y - [w0, 0, theta0 + theta_ref, z_ref] (w0, theta0: the operating
    point ``sa.op``), the sliding variable s (eqs. (6), (9)), the equivalent control u_eq
    (eq. (12)) and the filtered s_dot (reading R11; updates ``state``). Returns
    (s, u_eq, s_dot)."""
    e = (y[0] - sa.op.w, y[1], y[2] - sa.op.theta - theta_ref, y[3] - z_ref)
    s, x1 = sliding_variable(sa, e, state[INT_Z])
    u_eq = equivalent_control(sa, x1, s)
    s_dot = filtered_s_dot(s, dt, tau, state)
    return s, u_eq, s_dot


@njit(forceinline=True)
def integrate_depth_error(sa, u, u_limit, dt, e_z, state):
    """With integral action (n = 5): zeta <- zeta + dt (z - z_ref), held while |u| >= u_limit
    (anti-windup by conditional integration)."""
    if sa.M.shape[0] == 5 and not (abs(u) >= u_limit):
        state[INT_Z] += dt * e_z


@njit(forceinline=True)
def log_sliding(info, s, u_eq, u_cr, s_dot):
    """info = [s, u_eq, u_cr, s_dot] (the names in SLIDING_INFO)."""
    info[INFO_S] = s
    info[INFO_U_EQ] = u_eq
    info[INFO_U_CR] = u_cr
    info[INFO_S_DOT] = s_dot


#: The logged internals of every sliding-mode law.
SLIDING_INFO = ("s", "u_eq", "u_cr", "s_dot")
