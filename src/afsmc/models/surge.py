"""The vertical plane with a surge state: the nonlinear plant of :mod:`afsmc.models.nonlinear`
with the surge speed u a state, driven by the propeller (Fossen 2021, sec. 8.4.2; Prestero
2001, sec. 3).

State x = [w, q, theta, z, x_n, u]: the five states of the vertical-plane plant, then the surge
speed through the water u (m/s). The heave and pitch equations are those of
:mod:`afsmc.models.nonlinear` with U replaced by u; the surge equation, and the rigid-body
coupling of u' into pitch (Fossen 2011 eq. (7.8)-(7.9) in the vertical plane, v = p = r = 0:
the rigid body gives m [u' + w q - x_G q^2 + z_G q'] in surge and m z_G u' in pitch), are::

  (m - X_udot) u' + m z_G q' = (1 - t_d) T(n, u) + X_u|u| u|u| + X_u exp(-X_u_fade |u|) u
        + X_uu_dsds u^2 ds^2 - (W - B) sin(theta) - m w q + m x_G q^2 + X_wq w q + X_qq q^2
  (m - Z_wdot) w' - (m x_G + Z_qdot) q' = f_w(u)                   (nonlinear.py, U -> u)
  m z_G u' - (m x_G + M_wdot) w' + (I_yy - M_qdot) q' = f_q(u)       (nonlinear.py, U -> u)
  theta' = q,  z' = -u sin(theta) + w cos(theta) + v_c,  x_n' = u cos(theta) + w sin(theta)

- X_wq w q + X_qq q^2 are the added-mass (Kirchhoff) surge terms: X_wq = Z_wdot, X_qq = Z_qdot
  for a body whose added-mass matrix is that of the heave-pitch equations (Prestero 2001,
  Appendix C; Fossen 2011 eq. (6.43)); Fossen's PythonVehicleSimulator zeroes them (its C_A
  entries (1,5), (5,1), (3,5), (5,3)), so ``remus100_fossen`` has 0.
- X_u|u| u|u| is the axial drag (Prestero's X_u|u|; Fossen's -1/2 rho S CD_0 U_r u, the same to
  O(w^2/u^2)); X_u exp(-X_u_fade |u|) u Fossen's faded linear surge damping (his fade is on
  U_r); X_uu_dsds u^2 ds^2 the stern plane's drag (Fossen's X_s).
- Left out: the hull's lift and induced drag in surge (O(w^2): Fossen's -F_D cos(alpha) +
  F_L sin(alpha) beyond CD_0), the pitch moment of the thrust (the propeller is on the axis).
- The thrust: with a propeller model (``T_nn`` > 0) Fossen's K_T linear in J,
  T = T_nn n|n| + T_nu u |n| for n > 0 and T_nn n|n| for n <= 0 (n in rev/s;
  T_nn = rho D^4 K_T0, T_nu = rho D^3 (K_Tmax - K_T0) / J_max (1 - w_wake)); without one
  (Prestero's thesis takes the propeller as a constant thrust X_prop) a *thrust command*: a
  constant T (N), by default the one that balances the drag in level flight at the design
  speed (:func:`afsmc.design.surge_trim`).

With u held (``hold`` 1: u' = 0 and the heave-pitch equations solved alone, as the
vertical-plane plant does) this is :func:`afsmc.models.nonlinear.nonlinear_rhs` at U = u (the
same operations: tested to 1e-12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError, is_finite_number
from ..jit import njit
from ..params import VehicleParams
from .linear import DEFAULT_SPEED
from .nonlinear import (C_B, C_IYY, C_M, C_MDS, C_MQ, C_MQD, C_MQQ, C_MUQ, C_MUW, C_MWD,
                        C_MWW, C_W, C_XB, C_XG, C_ZB, C_ZDS, C_ZG, C_ZQD, C_ZQQ, C_ZUQ, C_ZUW,
                        C_ZW, C_ZWD, C_ZWW, N_COEF, coefficient_vector)

#: The surge coefficients, in the order of the row after the vertical-plane coefficients.
SURGE_FIELDS = ("X_udot", "X_uu", "X_u", "X_u_fade", "X_wq", "X_qq", "X_uu_dsds", "T_nn",
                "T_nu", "t_d")
#: Layout of a surge-plant row: the vertical-plane coefficient vector (N_COEF, its U the
#: design speed), the surge coefficients, the propeller command (rpm), the thrust command (N,
#: read when T_nn is 0), hold (1: u held), the inverse of the 3x3 mass matrix on [u, w, q]
#: (row-major), the constant heave force (N), pitch moment (N m) and vertical current (m/s).
(S_XUD, S_XUU, S_XU, S_XUF, S_XWQ, S_XQQ, S_XDD, S_TNN, S_TNU, S_TD) = range(N_COEF,
                                                                           N_COEF + 10)
S_RPM, S_THRUST, S_HOLD = N_COEF + 10, N_COEF + 11, N_COEF + 12
S_MINV = N_COEF + 13
S_Z, S_M, S_VC = S_MINV + 9, S_MINV + 10, S_MINV + 11
SURGE_ROW_SIZE = S_VC + 1
#: The plant's state length and the index of u.
N_SURGE_STATE, U_STATE = 6, 5


def surge_mass_matrix(params: VehicleParams) -> np.ndarray:
    """The inertia of the surge plant on [u, w, q] (module docstring).

    Parameters
    ----------
    params : VehicleParams

    Returns
    -------
    ndarray (3, 3)
        [[m - X_udot, 0, m z_G], [0, m - Z_wdot, -(m x_G + Z_qdot)],
        [m z_G, -(m x_G + M_wdot), I_yy - M_qdot]].
    """
    p, m = params, params.mass
    return np.array([[m - p.X_udot, 0.0, m * p.z_G],
                     [0.0, m - p.Z_wdot, -(m * p.x_G + p.Z_qdot)],
                     [m * p.z_G, -(m * p.x_G + p.M_wdot), p.I_yy - p.M_qdot]])


def check_surge_data(params: VehicleParams, source: str = "<argument>") -> None:
    """Refuse a set the surge plant cannot fly.

    Parameters
    ----------
    params : VehicleParams
    source : str
        The file named in the message.

    Raises
    ------
    InputError
        Naming ``surge.X_uu`` when the set has no axial drag (no surge data), or the mass
        matrix when it is not positive definite.
    """
    if not isinstance(params, VehicleParams):
        raise InputError(source, "params", "a VehicleParams", type(params).__name__)
    if params.X_uu == 0.0:
        raise InputError(source, "surge.X_uu", f"the axial drag X_u|u| < 0 of a set with surge "
                         f"data (remus100_fossen, prestero2001, ...) for plant.model = "
                         f"\"surge\": '{params.name}' has no [surge] table",
                         "0.0 (missing)")
    eig = np.linalg.eigvalsh(surge_mass_matrix(params))
    if not eig[0] > 0:
        raise InputError(source, "surge.X_udot", "a positive definite surge mass matrix "
                         "[[m - X_udot, 0, m z_G], ...]", f"eigenvalues {eig.tolist()}")


def surge_row(params: VehicleParams, U: float, rpm: float, thrust: float, hold: bool = False,
              loads=(0.0, 0.0), current: float = 0.0) -> np.ndarray:
    """The row the compiled surge plant reads (layout ``S_*``).

    Parameters
    ----------
    params : VehicleParams
        A set with surge data (:func:`check_surge_data`).
    U : float
        The design speed (m/s), stored as the vertical-plane vector's U.
    rpm : float
        The propeller command (rpm; read when the set has a propeller model, T_nn > 0).
    thrust : float
        The thrust command (N; read when it has none).
    hold : bool
        Hold u (u' = 0: the vertical-plane plant at the state's u).
    loads : (float, float)
        Constant heave force (N) and pitch moment (N m).
    current : float
        Vertical current (m/s, down positive).

    Returns
    -------
    ndarray (SURGE_ROW_SIZE,)
    """
    row = np.zeros(SURGE_ROW_SIZE)
    row[:N_COEF] = coefficient_vector(params, U)
    row[S_XUD:S_TD + 1] = [getattr(params, f) for f in SURGE_FIELDS]
    row[S_RPM], row[S_THRUST], row[S_HOLD] = float(rpm), float(thrust), float(bool(hold))
    row[S_MINV:S_MINV + 9] = np.linalg.inv(surge_mass_matrix(params)).ravel()
    row[S_Z], row[S_M], row[S_VC] = float(loads[0]), float(loads[1]), float(current)
    return row


@njit(forceinline=True)
def propeller_thrust(row, u):
    """The thrust T (N) at surge speed u (m/s) of the row's propeller command (module
    docstring): Fossen's linear-in-J propeller at ``row[S_RPM]`` when T_nn > 0, else the
    thrust command ``row[S_THRUST]``."""
    tnn = row[S_TNN]
    if tnn == 0.0:
        return row[S_THRUST]
    ns = row[S_RPM] / 60.0
    if ns > 0.0:
        return tnn * ns * abs(ns) + row[S_TNU] * u * abs(ns)
    return tnn * ns * abs(ns)


@njit
def surge_rhs(x, ds, row, z_ext, m_ext, v_c, dx):
    """Right-hand side of the surge plant (module docstring) at x (6,) with the stern plane
    ds (rad), the loads z_ext (N), m_ext (N m) and the vertical current v_c (m/s); writes dx (6,)
    and returns nothing (see :func:`afsmc.models.nonlinear.nonlinear_rhs`). The heave and
    pitch forces are written as that function writes them, with U the state u."""
    c, o = row, 0
    w, q, th, u = x[0], x[1], x[2], x[5]
    U = u
    m = c[o + C_M]
    zg, xg = c[o + C_ZG], c[o + C_XG]
    st, ct = math.sin(th), math.cos(th)
    fw = (m * U * q + m * zg * q * q + (c[o + C_ZUW] * U + c[o + C_ZW]) * w + c[o + C_ZUQ] * U * q
          + c[o + C_ZWW] * w * abs(w) + c[o + C_ZQQ] * q * abs(q) + c[o + C_ZDS] * U * U * ds
          + (c[o + C_W] - c[o + C_B]) * ct + z_ext)
    fq = (-m * zg * w * q - m * xg * U * q + c[o + C_MUW] * U * w
          + (c[o + C_MUQ] * U + c[o + C_MQ]) * q
          + c[o + C_MWW] * w * abs(w) + c[o + C_MQQ] * q * abs(q) + c[o + C_MDS] * U * U * ds
          - (zg * c[o + C_W] - c[o + C_ZB] * c[o + C_B]) * st
          - (xg * c[o + C_W] - c[o + C_XB] * c[o + C_B]) * ct + m_ext)
    if row[S_HOLD] != 0.0:
        r11 = m - c[o + C_ZWD]
        r12 = -(m * xg + c[o + C_ZQD])
        r21 = -(m * xg + c[o + C_MWD])
        r22 = c[o + C_IYY] - c[o + C_MQD]
        det = r11 * r22 - r12 * r21
        dx[0] = (r22 * fw - r12 * fq) / det
        dx[1] = (-r21 * fw + r11 * fq) / det
        dx[5] = 0.0
    else:
        fu = ((1.0 - row[S_TD]) * propeller_thrust(row, u) + row[S_XUU] * u * abs(u)
              + row[S_XU] * math.exp(-row[S_XUF] * abs(u)) * u + row[S_XDD] * u * u * ds * ds
              - (c[o + C_W] - c[o + C_B]) * st - m * w * q + m * xg * q * q
              + row[S_XWQ] * w * q + row[S_XQQ] * q * q)
        mi = S_MINV
        dx[5] = row[mi] * fu + row[mi + 1] * fw + row[mi + 2] * fq
        dx[0] = row[mi + 3] * fu + row[mi + 4] * fw + row[mi + 5] * fq
        dx[1] = row[mi + 6] * fu + row[mi + 7] * fw + row[mi + 8] * fq
    dx[2] = q
    dx[3] = -U * st + w * ct + v_c
    dx[4] = U * ct + w * st


@dataclass(frozen=True)
class SurgeModel:
    """The surge plant of this module for a parameter set with surge data.

    Parameters
    ----------
    params : VehicleParams
        A set with surge data (``[surge]`` table; :func:`check_surge_data`).
    U : float
        The design speed (m/s, finite, > 0): the propeller command's default is the one that
        holds it in level flight (:func:`afsmc.design.surge_trim`), and the depth laws are
        designed at the level-flight speed of the command (default DEFAULT_SPEED).
    rpm : float, optional
        The propeller command (rpm), for a set with a propeller model (T_nn > 0).
    thrust : float, optional
        The thrust command (N), for a set without one.

    Raises
    ------
    InputError
        For a set without surge data (naming ``surge.X_uu``), a speed that is not > 0, an
        rpm for a set without a propeller model or a thrust for one with it, a command that
        is not finite.

    Notes
    -----
    ``DEPTH_BELOW_SURFACE`` (True), as :class:`afsmc.models.NonlinearModel`.
    """

    DEPTH_BELOW_SURFACE: ClassVar[bool] = True
    params: VehicleParams
    U: float = DEFAULT_SPEED
    rpm: float | None = None
    thrust: float | None = None

    def __post_init__(self):
        check_surge_data(self.params)
        if not (isinstance(self.U, (int, float)) and math.isfinite(self.U) and self.U > 0):
            raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(self.U))
        prop = self.params.T_nn > 0
        for key, value, allowed in (("rpm", self.rpm, prop), ("thrust", self.thrust, not prop)):
            if value is None:
                continue
            if not allowed:
                what = ("a set with a propeller model (T_nn > 0)" if key == "rpm" else
                        "a set without a propeller model (T_nn = 0; with one, give rpm)")
                raise InputError("<argument>", key, f"None: a {key} command is for {what}",
                                 repr(value))
            if not is_finite_number(value):
                raise InputError("<argument>", key, f"a finite {key} command or None",
                                 repr(value))

    @property
    def has_propeller(self) -> bool:
        """Whether the set has a propeller model (T_nn > 0): commanded in rpm, else in N."""
        return self.params.T_nn > 0
