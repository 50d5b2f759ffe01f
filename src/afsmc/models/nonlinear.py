"""Nonlinear vertical-plane REMUS model (Prestero 2001, sec. 3; Fossen 2011, ch. 7 and 8).

State x = [w, q, theta, z, x_n]: heave velocity relative to the water (m/s), pitch rate (rad/s),
pitch (rad), depth (m, positive down), horizontal position (m). Surge speed through the water U
is constant. With x_G = x_B = 0 allowed to be non-zero:

  (m - Z_wdot) w' - (m x_G + Z_qdot) q' = m U q + m z_G q^2 + (Z_uw U + Z_w) w + Z_uq U q
        + Z_ww w|w| + Z_qq q|q| + Z_uu_ds U^2 ds + (W - B) cos(theta) + Z_ext
  -(m x_G + M_wdot) w' + (I_yy - M_qdot) q' = -m z_G w q - m x_G U q + M_uw U w
        + (M_uq U + M_q) q + M_ww w|w| + M_qq q|q| + M_uu_ds U^2 ds - (z_G W - z_B B) sin(theta)
        - (x_G W - x_B B) cos(theta) + M_ext
  theta' = q
  z'     = -U sin(theta) + w cos(theta) + v_c          (v_c: vertical current, m/s, down > 0)
  x_n'   =  U cos(theta) + w sin(theta)

The heave and pitch equations are the rigid-body equations of Fossen (2011) eq. (7.8)-(7.9)
restricted to the vertical plane (v = p = r = 0, u' = 0) with Prestero's hydrodynamic model
(added mass, Munk moment and lift Z_uw, M_uw, Z_uq, M_uq, cross-flow drag Z_w|w|, M_w|w|,
Z_q|q|, M_q|q|, stern-plane lift Z_uu_ds, M_uu_ds) and the hydrostatics of Prestero eq. (3.6).
Z_w (kg/s) and M_q (kg m^2/s) are speed-independent linear damping (Fossen's REMUS 100 and
similar models; 0 in Prestero's and Chen's sets, where the added terms are exact zeros).
Heave velocity is relative to a uniform current (Fossen's relative-velocity formulation): the
current enters the kinematics only. Linearised at w = q = theta = 0 with W = B and z_G = x_G = 0
this is eq. (3) of Chen et al. (tested).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from ..jit import njit

from ..errors import InputError
from ..params import VehicleParams
from .linear import DEFAULT_SPEED

(C_M, C_W, C_B, C_IYY, C_XG, C_ZG, C_XB, C_ZB, C_ZWD, C_ZQD, C_MWD, C_MQD, C_ZUW, C_ZUQ, C_MUW,
 C_MUQ, C_ZWW, C_ZQQ, C_MWW, C_MQQ, C_ZDS, C_MDS, C_ZW, C_MQ, C_U, N_COEF) = range(26)

COEF_FIELDS = ("mass", "weight", "buoyancy", "I_yy", "x_G", "z_G", "x_B", "z_B", "Z_wdot",
               "Z_qdot", "M_wdot", "M_qdot", "Z_uw", "Z_uq", "M_uw", "M_uq", "Z_ww", "Z_qq",
               "M_ww", "M_qq", "Z_uu_ds", "M_uu_ds", "Z_w", "M_q")


def coefficient_vector(params: VehicleParams, U: float) -> np.ndarray:
    """The coefficients (order COEF_FIELDS, then U) as the compiled plant reads them."""
    return np.array([getattr(params, f) for f in COEF_FIELDS] + [float(U)])


@njit
def nonlinear_rhs(x, ds, c, o, z_ext, m_ext, v_c, dx):
    """Right-hand side of the nonlinear model above; writes dx (5,) and returns nothing. The
    coefficients are c[o + C_M], c[o + C_W], ... (order COEF_FIELDS, then U). ds: stern-plane
    angle (rad); z_ext, m_ext: external heave force (N) and pitch moment (N m); v_c: vertical
    current (m/s).

    It must not return an array: the kernel (compiled without reference counting) compiles
    this function for itself, the disk cache then serves that version to every caller, and
    an array it returned would be released twice by a caller that counts references (heap
    corruption, found when the trim solver called the cached function)."""
    w, q, th = x[0], x[1], x[2]
    U = c[o + C_U]
    m = c[o + C_M]
    zg, xg = c[o + C_ZG], c[o + C_XG]
    st, ct = math.sin(th), math.cos(th)
    # Z_w and M_q join the coefficient of w (q): with them 0, (Z_uw U + 0) w is Z_uw U w
    # bit for bit, so the sets without them fly exactly as before
    fw = (m * U * q + m * zg * q * q + (c[o + C_ZUW] * U + c[o + C_ZW]) * w + c[o + C_ZUQ] * U * q
          + c[o + C_ZWW] * w * abs(w) + c[o + C_ZQQ] * q * abs(q) + c[o + C_ZDS] * U * U * ds
          + (c[o + C_W] - c[o + C_B]) * ct + z_ext)
    fq = (-m * zg * w * q - m * xg * U * q + c[o + C_MUW] * U * w
          + (c[o + C_MUQ] * U + c[o + C_MQ]) * q
          + c[o + C_MWW] * w * abs(w) + c[o + C_MQQ] * q * abs(q) + c[o + C_MDS] * U * U * ds
          - (zg * c[o + C_W] - c[o + C_ZB] * c[o + C_B]) * st
          - (xg * c[o + C_W] - c[o + C_XB] * c[o + C_B]) * ct + m_ext)
    r11 = m - c[o + C_ZWD]
    r12 = -(m * xg + c[o + C_ZQD])
    r21 = -(m * xg + c[o + C_MWD])
    r22 = c[o + C_IYY] - c[o + C_MQD]
    det = r11 * r22 - r12 * r21
    dx[0] = (r22 * fw - r12 * fq) / det
    dx[1] = (-r21 * fw + r11 * fq) / det
    dx[2] = q
    dx[3] = -U * st + w * ct + v_c
    dx[4] = U * ct + w * st


@dataclass(frozen=True)
class NonlinearModel:
    """The nonlinear plant of this module for a parameter set at surge speed U (m/s).

    Parameters
    ----------
    params : VehicleParams
        The vehicle's parameters (rigid body, hydrostatics, hydrodynamic coefficients).
    U : float
        Surge speed through the water (m/s), constant, finite and > 0 (default
        DEFAULT_SPEED, 1.5 m/s).

    Raises
    ------
    InputError
        On creation, for a speed that is not a finite number > 0.

    Notes
    -----
    ``DEPTH_BELOW_SURFACE`` (True): the plant of the sea reads z as the depth below the sea
    surface, so that a run has a surface unless it says otherwise
    (``afsmc.sim.SimOptions.surface``).
    """

    DEPTH_BELOW_SURFACE: ClassVar[bool] = True
    params: VehicleParams
    U: float = DEFAULT_SPEED

    def __post_init__(self):
        if not (isinstance(self.U, (int, float)) and math.isfinite(self.U) and self.U > 0):
            raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(self.U))


def nonlinear_jacobian(params: VehicleParams, U: float, x) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobian of the model above with respect to [w, q, theta, z] and the stern plane
    at the state ``x`` ([w, q, theta, z(, x_n)]); the model is affine in the fin angle, and
    constant loads and current do not enter it (waves are excluded). Returns (A (4, 4), B (4,)):

      d[w', q'] = M^-1 d[f_w, f_q],  M the mass matrix of the equations above, with
      df_w/dw = Z_uw U + Z_w + 2 Z_ww |w|,    df_w/dq = m U + 2 m z_G q + Z_uq U + 2 Z_qq |q|,
      df_w/dtheta = -(W - B) sin(theta),      df_w/dds = Z_uu_ds U^2,
      df_q/dw = -m z_G q + M_uw U + 2 M_ww |w|,
      df_q/dq = -m z_G w - m x_G U + M_uq U + M_q + 2 M_qq |q|,
      df_q/dtheta = -(z_G W - z_B B) cos(theta) + (x_G W - x_B B) sin(theta),
      df_q/dds = M_uu_ds U^2,
      d theta' = dq,   d z' = cos(theta) dw - (U cos(theta) + w sin(theta)) dtheta.

    At w = q = theta = 0 with W = B and z_G = x_G = 0 this is A, B of eq. (4) (tested); the
    finite-difference Jacobian of the compiled plant equals it (tested)."""
    p = params
    w, q, th = float(x[0]), float(x[1]), float(x[2])
    m, zg, xg = p.mass, p.z_G, p.x_G
    st, ct = math.sin(th), math.cos(th)
    df = np.array([
        [p.Z_uw * U + p.Z_w + 2 * p.Z_ww * abs(w), m * U + 2 * m * zg * q + p.Z_uq * U
         + 2 * p.Z_qq * abs(q), -(p.weight - p.buoyancy) * st, 0.0],
        [-m * zg * q + p.M_uw * U + 2 * p.M_ww * abs(w), -m * zg * w - m * xg * U + p.M_uq * U
         + p.M_q + 2 * p.M_qq * abs(q), -(zg * p.weight - p.z_B * p.buoyancy) * ct
         + (xg * p.weight - p.x_B * p.buoyancy) * st, 0.0]])
    mass = p.mass_matrix
    A = np.zeros((4, 4))
    A[:2] = np.linalg.solve(mass, df)
    A[2, 1] = 1.0
    A[3, 0], A[3, 2] = ct, -(U * ct + w * st)
    B = np.zeros(4)
    B[:2] = np.linalg.solve(mass, [p.Z_uu_ds * U * U, p.M_uu_ds * U * U])
    return A, B
