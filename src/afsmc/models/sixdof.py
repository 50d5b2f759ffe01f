"""Coupled 6-DOF plant of Fossen's REMUS 100 (PythonVehicleSimulator, PVS, commit c717e07, MIT,
T. I. Fossen; Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed.,
s.8.4.2), written from ``tests/data/parity/remus100_fossen_parameters.md`` (sections 1-8 there,
cited "s.N" below), no PVS code.

State x (15,) = [x, y, z, phi, theta, psi, u, v, w, p, q, r, delta_r, delta_s, n]: NED position
(m, z the depth, down positive), zyx Euler angles (rad), body velocities about the CO (the
spheroid's centre; m/s, rad/s), the actual rudder and stern-plane angles (rad) and the
propeller speed (rpm). With eta = x[0:6], nu = x[6:12] (no current: nu_r = nu):

  eta'  = J_Theta(eta) nu + [0, 0, v_c, 0, 0, 0],   J_Theta = diag(R_zyx, T_Theta)        (s.1)
  M nu' = tau + tau_liftdrag + tau_crossflow + [0, 0, Z_ext, 0, M_ext, 0]
          - C_RB(nu) nu - C_A(nu) nu - D(nu) nu - g(eta)                                 (s.1)

* M = M_RB + M_A (s.3, :attr:`afsmc.params.SixDofParams.M`), inverted once.
* C_RB, C_A: the velocity-independent parametrisation [[0, -S(M11 nu1 + M12 nu2)],
  [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]] of each mass matrix (s.4); in C_A the
  entries (5,1), (1,5), (5,3), (3,5), (6,1), (1,6), (6,2), (2,6) are zero, so that with
  A = diag(M_A), C_A nu = [0, -A33 w p, A22 v p, (A33 - A22) v w + (A66 - A55) q r,
  (A44 - A66) p r, (A55 - A44) p q].
* D = diag(D11 e^(-k U_r), D22 e^(-k U_r), D33, D44, D55, D66) (s.5), U_r = |nu_1|.
* tau_liftdrag: the hull as a wing of span D and area S, alpha = atan2(w, u), CL = CL_alpha
  alpha, CD = CD0 + CL^2 / (pi e_O AR), F = rho U_r^2 S C / 2,
  [-F_D cos(alpha) + F_L sin(alpha), 0, -F_D sin(alpha) - F_L cos(alpha), 0, 0, 0] (s.5).
* tau_crossflow: 21 strips x_k = -L/2 + k L/20, Y_h = -rho D C_d,2D / 2 sum |v + x_k r|
  (v + x_k r) L/20, N_h the same with the factor x_k (s.5); no heave/pitch counterpart.
* g(eta): the restoring forces of a submerged body (s.6), W = m g, B = W.
* tau = [(1 - t_d) T + X_r + X_s, Y_r, Z_s, Q / 10, -x_s Z_s, x_r Y_r] (s.7): fins
  Y_r = -rho U_rh^2 A_r CL_dr delta_r / 2, X_r = -rho U_rh^2 A_r CL_dr delta_r^2 / 2,
  U_rh^2 = u^2 + v^2, Z_s, X_s the same with U_rv^2 = u^2 + w^2, A_s, CL_ds, delta_s;
  propeller n_s = n / 60, V_a = (1 - w_w) |nu_1|, J = V_a / (n_s D_p), K_T, K_Q linear in J
  (from K_T0 at J = 0 to K_Tmax at J_max): T = rho D_p^4 (K_T0 |n_s| n_s + (K_Tmax - K_T0) /
  J_max (V_a / D_p) |n_s|), Q likewise with D_p^5 and K_Q; for n_s <= 0 only the K_T0, K_Q0
  terms.
* Actuators (s.8): the hull sees the actual values clipped to the limits (+-delta_max,
  +-n_max); each is a first-order lag from its clipped value toward its command (the command
  itself is not limited), delta' = (delta_c - sat(delta)) / T_delta, n' = (n_c - sat(n)) / T_n,
  and the rate is 0 at a limit when it points outward. This is PVS's "clip, then a forward-Euler
  step of the lag" as the step goes to 0: the actual value reaches the limit at the lag's rate
  and stays there. :func:`sixdof_rk4_step` also clips the actuator states before each step, as
  PVS's ``dynamics()`` does.

Z_ext, M_ext (an external heave force, N, and pitch moment, N m, added to tau) and v_c (a
vertical current, m/s, down positive, added to z') are the hooks for afsmc's disturbances and
waves. Not modelled: horizontal current (nu_r = nu, the propeller's U is |nu_1|), the quadratic
rotational damping, heave/pitch cross-flow drag (as PVS).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from ..errors import InputError
from ..jit import njit
from ..params.sixdof import SixDofParams
from .linear import DEFAULT_SPEED

(X_N, Y_E, Z_D, PHI, THETA, PSI, U, V, W, P, Q, R, DELTA_R, DELTA_S, N_RPM) = range(15)
#: Length of the 6-DOF state.
N_STATE6 = 15
_I_U = U          # the index of u (sixdof_trim's argument U is the speed)
#: Number of cross-flow strips (stations x_k = -L/2 + k L/20, k = 0..20; s.5).
N_STATIONS = 21

# Layout of the packed coefficient vector (offsets from o); blocks of 36 are row-major 6 x 6.
C_MINV = 0                       # M^-1 (36)
C_MRB = 36                       # M_RB (36), symmetric
(C_A11, C_A22, C_A33, C_A44, C_A55, C_A66,          # diag(M_A)
 C_D11, C_D22, C_D33, C_D44, C_D55, C_D66,          # linear damping, before the speed factor
 C_DECAY, C_W, C_B, C_XG, C_YG, C_ZG, C_XB, C_YB, C_ZB,
 C_HALF_RHO_S, C_CLA, C_CD0, C_PI_E_AR,              # hull lift and drag
 C_XFLOW, C_HALF_L, C_DX,                            # cross-flow: rho D C_d,2D dx / 2, L/2, dx
 C_FIN_R, C_FIN_S, C_XR, C_XS,                       # rho A CL / 2 of rudder, stern plane
 C_RHO_DP4, C_RHO_DP5, C_DP, C_TD, C_WAKE,
 C_KT0, C_KQ0, C_KT_SLOPE, C_KQ_SLOPE, C_QSCALE,     # slopes (K_max - K_0) / J_max
 C_TDELTA, C_TN, C_DMAX, C_NMAX, C_S2, N_COEF6) = range(72, 72 + 48)


def sixdof_coefficients(params: SixDofParams) -> np.ndarray:
    """The packed coefficient vector that :func:`sixdof_rhs` reads (layout: the ``C_*``
    constants of this module), with M^-1 and the other constants computed once.

    Parameters
    ----------
    params : SixDofParams
        The vehicle's primitive parameters (derived quantities: its properties).

    Returns
    -------
    ndarray
        Shape (N_COEF6,), float64.
    """
    p = params
    c = np.zeros(N_COEF6)
    c[C_MINV:C_MINV + 36] = np.linalg.inv(p.M).ravel()
    M_RB = p.M_RB
    c[C_MRB:C_MRB + 36] = (0.5 * (M_RB + M_RB.T)).ravel()
    c[C_A11:C_A66 + 1] = np.diag(p.M_A)
    c[C_D11:C_D66 + 1] = p.D_linear
    dx = p.length / (N_STATIONS - 1)
    c[C_DECAY], c[C_W], c[C_B] = p.speed_decay, p.weight, p.buoyancy
    c[C_XG], c[C_YG], c[C_ZG] = p.x_g, p.y_g, p.z_g
    c[C_XB], c[C_YB], c[C_ZB] = p.x_b, p.y_b, p.z_b
    c[C_HALF_RHO_S], c[C_CLA], c[C_CD0] = 0.5 * p.rho * p.S, p.CL_alpha, p.CD0
    c[C_PI_E_AR] = math.pi * p.e_O * p.AR
    c[C_XFLOW] = 0.5 * p.rho * p.diameter * p.Cd_2D * dx
    c[C_HALF_L], c[C_DX] = p.length / 2, dx
    stations = -p.length / 2 + dx * np.arange(N_STATIONS)
    c[C_S2] = float(np.sum(stations ** 2))          # sum x_k^2 of the strip stations
    c[C_FIN_R] = 0.5 * p.rho * 2 * p.S_fin * p.CL_delta_r
    c[C_FIN_S] = 0.5 * p.rho * 2 * p.S_fin * p.CL_delta_s
    c[C_XR], c[C_XS] = p.x_r, p.x_s
    c[C_RHO_DP4], c[C_RHO_DP5] = p.rho * p.D_p ** 4, p.rho * p.D_p ** 5
    c[C_DP], c[C_TD], c[C_WAKE] = p.D_p, p.t_d, p.wake_factor
    c[C_KT0], c[C_KQ0] = p.K_T0, p.K_Q0
    c[C_KT_SLOPE] = (p.K_Tmax - p.K_T0) / p.J_max
    c[C_KQ_SLOPE] = (p.K_Qmax - p.K_Q0) / p.J_max
    c[C_QSCALE] = p.roll_torque_scale
    c[C_TDELTA], c[C_TN], c[C_DMAX], c[C_NMAX] = p.T_delta, p.T_n, p.delta_max, p.n_max
    return c


@njit(forceinline=True)
def _lag(actual, cmd, limit, tau):
    """Rate of a first-order lag from the clipped ``actual`` toward ``cmd``, 0 at a limit when
    it points outward; returns (clipped value, rate)."""
    a = min(max(actual, -limit), limit)
    rate = (cmd - a) / tau
    if (a >= limit and rate > 0.0) or (a <= -limit and rate < 0.0):
        rate = 0.0
    return a, rate


@njit(forceinline=True)
def cross_flow_sums(v, r, c, o):
    """(sum_k |a_k| a_k, sum_k x_k |a_k| a_k) over the 21 strips, a_k = v + x_k r (s.5).
    When a_k has one sign on every strip (|v| >= |r| L/2) they are, exactly,
    sign (21 v^2 + S2 r^2) and sign 2 S2 v r: the stations are symmetric (sum x_k = 0,
    sum x_k^3 = 0) and S2 = sum x_k^2; else the strips are summed one by one.

    Parameters
    ----------
    v : float
        Sway velocity (m/s).
    r : float
        Yaw rate (rad/s).
    c : ndarray
        Coefficients (:func:`sixdof_coefficients`) from offset ``o``.
    o : int
        Offset of the coefficients in ``c``.

    Returns
    -------
    tuple of float
        The two sums (m^2/s^2, m^3/s^2).
    """
    half_l = c[o + C_HALF_L]
    if abs(v) >= abs(r) * half_l:
        sgn = 1.0 if v >= 0.0 else -1.0
        return (sgn * (N_STATIONS * v * v + c[o + C_S2] * r * r),
                sgn * 2.0 * c[o + C_S2] * v * r)
    ysum = 0.0
    nsum = 0.0
    for i in range(N_STATIONS):
        xk = -half_l + i * c[o + C_DX]
        vr = v + xk * r
        s = abs(vr) * vr
        ysum += s
        nsum += xk * s
    return ysum, nsum


@njit(forceinline=True)
def sixdof_rhs(x, cmd_r, cmd_s, cmd_n, c, o, z_ext, m_ext, v_c, dx):
    """Right-hand side of the 6-DOF plant of the module docstring; writes dx (15,) and
    returns nothing. Scalar code: it allocates nothing (it may be inlined into a kernel
    compiled without reference counting).

    Parameters
    ----------
    x : ndarray
        The state (15,), order of the module docstring (index constants ``X_N`` ... ``N_RPM``).
    cmd_r, cmd_s : float
        Rudder and stern-plane commands (rad), not limited.
    cmd_n : float
        Propeller speed command (rpm), not limited.
    c : ndarray
        Coefficients, from :func:`sixdof_coefficients`, starting at ``o``.
    o : int
        Offset of the coefficients in ``c``.
    z_ext, m_ext : float
        External heave force (N) and pitch moment (N m), added to tau.
    v_c : float
        Vertical current (m/s, down positive), added to z'.
    dx : ndarray
        Output (15,): the state's time derivative.
    """
    phi, th, psi = x[PHI], x[THETA], x[PSI]
    sixdof_rhs_trig(x, cmd_r, cmd_s, cmd_n, c, o, z_ext, m_ext, v_c, math.sin(phi),
                    math.cos(phi), math.sin(th), math.cos(th), math.sin(psi), math.cos(psi),
                    dx)


@njit(forceinline=True)
def sixdof_rhs_trig(x, cmd_r, cmd_s, cmd_n, c, o, z_ext, m_ext, v_c, sph, cph, sth, cth, sps,
                    cps, dx):
    """:func:`sixdof_rhs` given the sines and cosines of the state's Euler angles (sph =
    sin(phi), cph = cos(phi), sth, cth of theta, sps, cps of psi): an integrator that carries
    them from one stage to the next (:mod:`afsmc.sim.sixdof_plant`) saves six calls to the
    math library per evaluation. Writes dx (15,), returns nothing.

    Parameters
    ----------
    x, cmd_r, cmd_s, cmd_n, c, o, z_ext, m_ext, v_c, dx
        As :func:`sixdof_rhs`.
    sph, cph, sth, cth, sps, cps : float
        sin and cos of phi, theta and psi (x[PHI], x[THETA], x[PSI]).
    """
    u, v, w, p, q, r = x[U], x[V], x[W], x[P], x[Q], x[R]
    dmax = c[o + C_DMAX]
    d_r, dx[DELTA_R] = _lag(x[DELTA_R], cmd_r, dmax, c[o + C_TDELTA])
    d_s, dx[DELTA_S] = _lag(x[DELTA_S], cmd_s, dmax, c[o + C_TDELTA])
    n, dx[N_RPM] = _lag(x[N_RPM], cmd_n, c[o + C_NMAX], c[o + C_TN])

    U2 = u * u + v * v + w * w
    Ur = math.sqrt(U2)

    # C_RB(nu) nu (s.4): a = M11 nu1 + M12 nu2, b = M21 nu1 + M22 nu2
    k = o + C_MRB
    a1 = (c[k] * u + c[k + 1] * v + c[k + 2] * w + c[k + 3] * p + c[k + 4] * q
          + c[k + 5] * r)
    a2 = (c[k + 6] * u + c[k + 7] * v + c[k + 8] * w + c[k + 9] * p + c[k + 10] * q
          + c[k + 11] * r)
    a3 = (c[k + 12] * u + c[k + 13] * v + c[k + 14] * w + c[k + 15] * p + c[k + 16] * q
          + c[k + 17] * r)
    b1 = (c[k + 18] * u + c[k + 19] * v + c[k + 20] * w + c[k + 21] * p + c[k + 22] * q
          + c[k + 23] * r)
    b2 = (c[k + 24] * u + c[k + 25] * v + c[k + 26] * w + c[k + 27] * p + c[k + 28] * q
          + c[k + 29] * r)
    b3 = (c[k + 30] * u + c[k + 31] * v + c[k + 32] * w + c[k + 33] * p + c[k + 34] * q
          + c[k + 35] * r)
    # -a x nu2, then -a x nu1 - b x nu2
    crb0 = -(a2 * r - a3 * q)
    crb1 = -(a3 * p - a1 * r)
    crb2 = -(a1 * q - a2 * p)
    crb3 = -(a2 * w - a3 * v) - (b2 * r - b3 * q)
    crb4 = -(a3 * u - a1 * w) - (b3 * p - b1 * r)
    crb5 = -(a1 * v - a2 * u) - (b1 * q - b2 * p)

    # C_A(nu) nu with the eight entries zeroed (s.4)
    A22, A33 = c[o + C_A22], c[o + C_A33]         # surge row of C_A nu: 0
    A44, A55, A66 = c[o + C_A44], c[o + C_A55], c[o + C_A66]
    ca1 = -A33 * w * p
    ca2 = A22 * v * p
    ca3 = (A33 - A22) * v * w + (A66 - A55) * q * r
    ca4 = (A44 - A66) * p * r
    ca5 = (A55 - A44) * p * q

    # linear damping (s.5)
    fade = math.exp(-c[o + C_DECAY] * Ur)
    d0 = c[o + C_D11] * fade * u
    d1 = c[o + C_D22] * fade * v
    d2 = c[o + C_D33] * w
    d3 = c[o + C_D44] * p
    d4 = c[o + C_D55] * q
    d5 = c[o + C_D66] * r

    # hull lift and drag (s.5)
    alpha = math.atan2(w, u)
    CL = c[o + C_CLA] * alpha
    CD = c[o + C_CD0] + CL * CL / c[o + C_PI_E_AR]
    qS = c[o + C_HALF_RHO_S] * U2
    F_D, F_L = qS * CD, qS * CL
    # sin and cos of alpha = atan2(w, u) without two more calls: w / |(u, w)|, u / |(u, w)|
    uw = math.sqrt(u * u + w * w)
    if uw > 0.0:
        inv_uw = 1.0 / uw
        sa, ca = w * inv_uw, u * inv_uw
    else:
        sa, ca = 0.0, 1.0                                # atan2(0, 0) = 0
    X_ld = -F_D * ca + F_L * sa
    Z_ld = -F_D * sa - F_L * ca

    # cross-flow drag, 21 strips (s.5)
    ysum, nsum = cross_flow_sums(v, r, c, o)
    Y_h = -c[o + C_XFLOW] * ysum
    N_h = -c[o + C_XFLOW] * nsum

    # restoring forces (s.6)
    Wt, Bt = c[o + C_W], c[o + C_B]
    xgW = c[o + C_XG] * Wt - c[o + C_XB] * Bt
    ygW = c[o + C_YG] * Wt - c[o + C_YB] * Bt
    zgW = c[o + C_ZG] * Wt - c[o + C_ZB] * Bt
    g0 = (Wt - Bt) * sth
    g1 = -(Wt - Bt) * cth * sph
    g2 = -(Wt - Bt) * cth * cph
    g3 = -ygW * cth * cph + zgW * cth * sph
    g4 = zgW * sth + xgW * cth * cph
    g5 = -xgW * cth * sph - ygW * sth

    # fins and propeller (s.7)
    Urh2 = u * u + v * v
    Urv2 = u * u + w * w
    Y_r = -c[o + C_FIN_R] * Urh2 * d_r
    X_r = -c[o + C_FIN_R] * Urh2 * d_r * d_r
    Z_s = -c[o + C_FIN_S] * Urv2 * d_s
    X_s = -c[o + C_FIN_S] * Urv2 * d_s * d_s
    n_s = n * (1.0 / 60.0)                              # rev/s
    Va = c[o + C_WAKE] * Ur
    if n_s > 0.0:
        lin = Va / c[o + C_DP] * abs(n_s)
        thrust = c[o + C_RHO_DP4] * (c[o + C_KT0] * abs(n_s) * n_s + c[o + C_KT_SLOPE] * lin)
        torque = c[o + C_RHO_DP5] * (c[o + C_KQ0] * abs(n_s) * n_s + c[o + C_KQ_SLOPE] * lin)
    else:
        thrust = c[o + C_RHO_DP4] * c[o + C_KT0] * abs(n_s) * n_s
        torque = c[o + C_RHO_DP5] * c[o + C_KQ0] * abs(n_s) * n_s

    f0 = (1.0 - c[o + C_TD]) * thrust + X_r + X_s + X_ld - crb0 - d0 - g0
    f1 = Y_r + Y_h - crb1 - ca1 - d1 - g1
    f2 = Z_s + Z_ld + z_ext - crb2 - ca2 - d2 - g2
    f3 = c[o + C_QSCALE] * torque - crb3 - ca3 - d3 - g3
    f4 = -c[o + C_XS] * Z_s + m_ext - crb4 - ca4 - d4 - g4
    f5 = c[o + C_XR] * Y_r + N_h - crb5 - ca5 - d5 - g5
    for i in range(6):
        j = o + C_MINV + 6 * i
        dx[U + i] = (c[j] * f0 + c[j + 1] * f1 + c[j + 2] * f2 + c[j + 3] * f3
                     + c[j + 4] * f4 + c[j + 5] * f5)

    # kinematics (s.1): R_zyx nu1, T_Theta nu2
    dx[X_N] = (cps * cth * u + (cps * sth * sph - sps * cph) * v
               + (sps * sph + cps * cph * sth) * w)
    dx[Y_E] = (sps * cth * u + (cps * cph + sph * sth * sps) * v
               + (sth * sps * cph - cps * sph) * w)
    dx[Z_D] = -sth * u + cth * sph * v + cth * cph * w + v_c
    inv_cth = 1.0 / cth
    dx[PHI] = p + (sph * q + cph * r) * sth * inv_cth
    dx[THETA] = cph * q - sph * r
    dx[PSI] = (sph * q + cph * r) * inv_cth


@njit(forceinline=True)
def clip_actuators(x, c, o):
    """Clip the actuator states of x (rudder and stern-plane angle, propeller speed) to their
    limits, in place, as PVS's ``dynamics()`` does before each step (s.8).

    Parameters
    ----------
    x : ndarray
        The state (at least 15 entries), its actuator entries changed in place.
    c : ndarray
        Coefficients (:func:`sixdof_coefficients`) from offset ``o``.
    o : int
        Offset of the coefficients in ``c``.
    """
    dmax, nmax = c[o + C_DMAX], c[o + C_NMAX]
    x[DELTA_R] = min(max(x[DELTA_R], -dmax), dmax)
    x[DELTA_S] = min(max(x[DELTA_S], -dmax), dmax)
    x[N_RPM] = min(max(x[N_RPM], -nmax), nmax)


@njit
def sixdof_rk4_step(x, cmd_r, cmd_s, cmd_n, h, c, o, k1, k2, k3, k4, xs):
    """One classical RK4 step of :func:`sixdof_rhs` in place, the commands held over the
    step (zero-order hold), no external loads or current; the actuator states are first
    clipped to their limits (as PVS's ``dynamics()`` does before each step).

    Parameters
    ----------
    x : ndarray
        The state (15,), advanced in place.
    cmd_r, cmd_s, cmd_n : float
        Rudder, stern-plane (rad) and propeller (rpm) commands.
    h : float
        Step (s).
    c : ndarray
        Coefficients (:func:`sixdof_coefficients`) from offset ``o``.
    o : int
        Offset of the coefficients in ``c``.
    k1, k2, k3, k4, xs : ndarray
        Scratch, (15,) each.
    """
    clip_actuators(x, c, o)
    sixdof_rhs(x, cmd_r, cmd_s, cmd_n, c, o, 0.0, 0.0, 0.0, k1)
    for i in range(N_STATE6):
        xs[i] = x[i] + 0.5 * h * k1[i]
    sixdof_rhs(xs, cmd_r, cmd_s, cmd_n, c, o, 0.0, 0.0, 0.0, k2)
    for i in range(N_STATE6):
        xs[i] = x[i] + 0.5 * h * k2[i]
    sixdof_rhs(xs, cmd_r, cmd_s, cmd_n, c, o, 0.0, 0.0, 0.0, k3)
    for i in range(N_STATE6):
        xs[i] = x[i] + h * k3[i]
    sixdof_rhs(xs, cmd_r, cmd_s, cmd_n, c, o, 0.0, 0.0, 0.0, k4)
    for i in range(N_STATE6):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@dataclass(frozen=True)
class SixDofModel:
    """The 6-DOF plant of this module for a parameter set.

    Parameters
    ----------
    params : SixDofParams
        The vehicle's primitive parameters (:func:`afsmc.params.load_sixdof_params`).
    U : float
        The forward speed (m/s, finite, > 0) the propeller holds in level flight (its trim,
        :func:`sixdof_trim`) when the plant is flown (:func:`afsmc.sim.simulate`), and the
        speed the depth laws are designed for (default DEFAULT_SPEED, 1.5 m/s).
    rpm : float, optional
        The propeller command (rpm) instead of the trim's at U.

    Attributes
    ----------
    coefficients : ndarray
        The packed coefficient vector of :func:`sixdof_coefficients` (computed on creation).

    Notes
    -----
    ``DEPTH_BELOW_SURFACE`` (True): z is the depth below the sea surface, as for
    :class:`afsmc.models.NonlinearModel`.
    """

    DEPTH_BELOW_SURFACE: ClassVar[bool] = True
    params: SixDofParams
    U: float = DEFAULT_SPEED
    rpm: float | None = None
    coefficients: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.params, SixDofParams):
            raise InputError("<argument>", "params", "a SixDofParams",
                             type(self.params).__name__)
        if not (isinstance(self.U, (int, float)) and math.isfinite(self.U) and self.U > 0):
            raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(self.U))
        if self.rpm is not None and not (isinstance(self.rpm, (int, float))
                                         and math.isfinite(self.rpm)):
            raise InputError("<argument>", "rpm", "a finite propeller speed (rpm) or None",
                             repr(self.rpm))
        object.__setattr__(self, "coefficients", sixdof_coefficients(self.params))

    def rhs(self, x, cmd_r: float, cmd_s: float, cmd_n: float, z_ext: float = 0.0,
            m_ext: float = 0.0, v_c: float = 0.0) -> np.ndarray:
        """The state's time derivative (a new array; the compiled :func:`sixdof_rhs` writes
        into one).

        Parameters
        ----------
        x : array_like
            The state (15,).
        cmd_r, cmd_s, cmd_n : float
            Rudder, stern-plane (rad) and propeller (rpm) commands.
        z_ext, m_ext : float
            External heave force (N) and pitch moment (N m).
        v_c : float
            Vertical current (m/s, down positive).

        Returns
        -------
        ndarray
            dx/dt, shape (15,).
        """
        dx = np.zeros(N_STATE6)
        sixdof_rhs(np.asarray(x, dtype=float), float(cmd_r), float(cmd_s), float(cmd_n),
                   self.coefficients, 0, float(z_ext), float(m_ext), float(v_c), dx)
        return dx


class SixDofTrim(NamedTuple):
    """Level-flight trim of the 6-DOF plant (:func:`sixdof_trim`).

    Attributes
    ----------
    U : float
        Surge speed (m/s).
    n_rpm : float
        Propeller speed (rpm).
    phi : float
        Roll angle (rad) that balances the propeller's roll torque.
    state : ndarray
        The full trim state (15,), at x = y = 0, z = 0, psi = 0.
    residual : float
        max |nu'| at the trim (m/s^2, rad/s^2).
    """

    U: float
    n_rpm: float
    phi: float
    state: np.ndarray
    residual: float


def sixdof_trim(params: SixDofParams, U: float, tol: float = 1e-14,
                max_iter: int = 50) -> SixDofTrim:
    """Level-flight trim at surge speed U with the fins at 0: v = w = p = q = r = 0,
    theta = 0, solved for the propeller speed n and the roll phi by Newton's method on the
    surge and roll accelerations of :func:`sixdof_rhs` (the surge balance (1 - t_d) T = drag
    does not depend on phi; the roll balance is Q / 10 = (z_g W - z_b B) sin(phi)).

    Parameters
    ----------
    params : SixDofParams
        The vehicle.
    U : float
        Surge speed (m/s), finite, > 0.
    tol : float
        Stop when max |nu'| is below this (m/s^2, rad/s^2).
    max_iter : int
        Most Newton steps.

    Returns
    -------
    SixDofTrim
        The trim and its residual max |nu'|.
    """
    if not (isinstance(U, (int, float)) and math.isfinite(U) and U > 0):
        raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(U))
    c = sixdof_coefficients(params)
    x = np.zeros(N_STATE6)
    x[_I_U] = float(U)
    dx = np.zeros(N_STATE6)

    def f(n, phi):
        x[N_RPM], x[PHI] = n, phi
        sixdof_rhs(x, 0.0, 0.0, n, c, 0, 0.0, 0.0, 0.0, dx)
        return np.array([dx[_I_U], dx[P]]), float(np.max(np.abs(dx[_I_U:R + 1])))

    # start: the surge balance (1 - t_d) T(n) = rho S CD0 U^2 / 2 + D11 e^(-k U) U, a quadratic
    # in n_s > 0; the roll from Q / 10 = (z_g W - z_b B) sin(phi)
    drag = 0.5 * params.rho * params.S * params.CD0 * U * U + (
        params.D_linear[0] * math.exp(-params.speed_decay * U) * U)
    qa = (1 - params.t_d) * params.rho * params.D_p ** 4 * params.K_T0
    qb = ((1 - params.t_d) * params.rho * params.D_p ** 4 * (params.K_Tmax - params.K_T0)
          / params.J_max * params.wake_factor * U / params.D_p)
    n = 60.0 * (-qb + math.sqrt(qb * qb + 4 * qa * drag)) / (2 * qa)
    if not n < params.n_max:
        raise InputError("<argument>", "U", f"a speed the propeller holds below n_max = "
                         f"{params.n_max:g} rpm", f"{U!r} m/s (needs {n:.6g} rpm)")
    torque = params.rho * params.D_p ** 5 * (
        params.K_Q0 * (n / 60) ** 2 + (params.K_Qmax - params.K_Q0) / params.J_max
        * params.wake_factor * U / params.D_p * n / 60)
    zgw = params.z_g * params.weight - params.z_b * params.buoyancy
    phi = math.asin(max(-1.0, min(1.0, params.roll_torque_scale * torque / zgw)))
    res_vec, res = f(n, phi)
    for _ in range(max_iter):
        if res < tol:
            break
        J = np.zeros((2, 2))
        for j, (dn, dp) in enumerate(((1e-4 * max(abs(n), 1.0), 0.0), (0.0, 1e-7))):
            fp, _r = f(n + dn, phi + dp)
            J[:, j] = (fp - res_vec) / (dn + dp)
        step = np.linalg.solve(J, -res_vec)
        n, phi = n + step[0], phi + step[1]
        res_vec, res = f(n, phi)
    if not res < 1e-9:
        raise InputError("<argument>", "U", "a speed the propeller can hold in level flight",
                         f"{U!r} m/s (trim residual {res:.3g})")
    x[N_RPM], x[PHI] = n, phi
    return SixDofTrim(float(U), float(n), float(phi), x.copy(), res)

