"""Fossen's heading autopilot: integral sliding-mode control on a Nomoto model with a
third-order reference model (Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed., Eq. (16.479); as in PythonVehicleSimulator's ``depthHeadingAutopilot``,
commit c717e07, MIT, T. I. Fossen; written from ``tests/data/parity/remus100_fossen_parameters.md``
s.9, no PVS code).

A separate axis from the depth laws: it does not follow :mod:`afsmc.control.contract`. One call
with step h, the reference-model states psi_d, r_d, a_d and the integral as they stand before
the call:

  e_psi = psi - psi_d,   e_r = r - r_d
  sigma = e_r + 2 lambda ssa(e_psi) + lambda^2 int ssa(e_psi)
  rdot_r = a_d - 2 lambda e_r - lambda^2 ssa(e_psi),   r_r = r_d - 2 lambda ssa(e_psi)
           - lambda^2 int ssa(e_psi)
  delta_r,c = (T rdot_r + r_r - K_d sigma - K_sigma sat(sigma / phi_b)) / K
  then  int ssa(e_psi) += h ssa(e_psi)
  and the reference model (forward Euler, psi_ref in rad):
    j_d = omega_d^3 (psi_ref - psi_d) - (2 zeta_d + 1) omega_d^2 r_d - (2 zeta_d + 1) omega_d a_d
    psi_d += h r_d;  r_d += h a_d;  a_d += h j_d;  r_d clamped to [-r_max, r_max]

ssa maps an angle to [-pi, pi); sat clamps to [-1, 1]. The command is not limited (the fin's
actuator is). State (4,) = [psi_d, r_d, a_d, int ssa(e_psi)], zero at the start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import InputError, is_finite_number
from ..jit import njit

HEADING_STATE_NAMES = ("psi_d", "r_d", "a_d", "int_e_psi")
PSI_D, R_D, A_D, INT_E_PSI = range(len(HEADING_STATE_NAMES))
#: Length of the heading autopilot's state.
N_HEADING_STATE = 4


class HeadingParams(NamedTuple):
    """Gains of the heading autopilot; the defaults are PVS's REMUS 100 values
    (``tests/data/parity/remus100_fossen_parameters.md`` s.9; Fossen 2021, Eq. (16.479)).

    Parameters
    ----------
    T_nomoto : float
        Nomoto time constant T (s), 1 (= T_yaw).
    K_nomoto : float
        Nomoto gain K (1/s), 0.25 ("r_max / delta_max" = 5/20).
    lam : float
        Sliding-surface parameter lambda (1/s), 0.1.
    phi_b : float
        Boundary-layer thickness (rad/s), 0.1.
    K_d : float
        Sliding-surface feedback gain, 0.5.
    K_sigma : float
        Switching gain (rad/s), 0.05.
    omega_d : float
        Reference-model natural frequency (rad/s), 0.1.
    zeta_d : float
        Reference-model damping ratio, 1.
    r_max : float
        Reference yaw-rate limit (rad/s), 5 deg/s.
    """

    T_nomoto: float = 1.0
    K_nomoto: float = 0.25
    lam: float = 0.1
    phi_b: float = 0.1
    K_d: float = 0.5
    K_sigma: float = 0.05
    omega_d: float = 0.1
    zeta_d: float = 1.0
    r_max: float = math.radians(5.0)


def heading_init() -> np.ndarray:
    """The autopilot's state at the start: all zero.

    Returns
    -------
    ndarray
        [psi_d, r_d, a_d, int ssa(e_psi)], shape (4,).
    """
    return np.zeros(N_HEADING_STATE)


@njit(forceinline=True)
def ssa(angle):
    """The smallest signed angle: ``angle`` mapped to [-pi, pi).

    Parameters
    ----------
    angle : float
        An angle (rad).

    Returns
    -------
    float
        The same direction in [-pi, pi).
    """
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


@njit(forceinline=True)
def heading_step(p, psi, r, psi_ref, h, state):
    """One call of the heading autopilot (module docstring): the rudder command from the
    states before the call, then the integral and the reference model advanced in place.

    Parameters
    ----------
    p : HeadingParams
        The gains.
    psi : float
        Measured heading (rad, not wrapped).
    r : float
        Measured yaw rate (rad/s).
    psi_ref : float
        Heading reference (rad).
    h : float
        Sample time (s).
    state : ndarray
        [psi_d, r_d, a_d, int ssa(e_psi)] (4,), advanced in place.

    Returns
    -------
    float
        The rudder command delta_r,c (rad), not limited.
    """
    psi_d, r_d, a_d, z = state[PSI_D], state[R_D], state[A_D], state[INT_E_PSI]
    lam = p.lam
    e_psi = ssa(psi - psi_d)
    e_r = r - r_d
    sigma = e_r + 2.0 * lam * e_psi + lam * lam * z
    rdot_r = a_d - 2.0 * lam * e_r - lam * lam * e_psi
    r_r = r_d - 2.0 * lam * e_psi - lam * lam * z
    s = min(max(sigma / p.phi_b, -1.0), 1.0)
    delta = (p.T_nomoto * rdot_r + r_r - p.K_d * sigma - p.K_sigma * s) / p.K_nomoto
    state[INT_E_PSI] = z + h * e_psi
    w = p.omega_d
    j_d = (w * w * w * (psi_ref - psi_d) - (2.0 * p.zeta_d + 1.0) * w * w * r_d
           - (2.0 * p.zeta_d + 1.0) * w * a_d)
    state[PSI_D] = psi_d + h * r_d
    r_new = r_d + h * a_d
    state[R_D] = min(max(r_new, -p.r_max), p.r_max)
    state[A_D] = a_d + h * j_d
    return delta


@dataclass(frozen=True)
class HeadingAutopilot:
    """Fossen's heading autopilot (module docstring) as a noun with explicit state.

    Parameters
    ----------
    params : HeadingParams
        The gains (default: PVS's REMUS 100 values).
    """

    params: HeadingParams = HeadingParams()

    def __post_init__(self):
        if not isinstance(self.params, HeadingParams):
            raise InputError("<argument>", "params", "a HeadingParams",
                             type(self.params).__name__)
        for name, value in zip(HeadingParams._fields, self.params):
            ok = is_finite_number(value) and (value > 0 or name in ("K_d", "K_sigma")
                                              and value >= 0)
            if not ok:
                raise InputError("<argument>", f"params.{name}", "a finite number > 0 "
                                 "(K_d, K_sigma: >= 0)", repr(value))
        object.__setattr__(self, "params", HeadingParams(*(float(v) for v in self.params)))

    def init(self) -> np.ndarray:
        """The state at the start (:func:`heading_init`).

        Returns
        -------
        ndarray
            Shape (4,), zero.
        """
        return heading_init()

    def step(self, state, psi: float, r: float, psi_ref: float,
             h: float) -> tuple[float, np.ndarray]:
        """One call of the autopilot; the given state is not changed.

        Parameters
        ----------
        state : ndarray
            The state (4,) before the call.
        psi, r : float
            Measured heading (rad) and yaw rate (rad/s).
        psi_ref : float
            Heading reference (rad).
        h : float
            Sample time (s), > 0.

        Returns
        -------
        tuple
            (delta_r_cmd in rad, the state after the call).
        """
        new = np.array(state, dtype=float, copy=True)
        if new.shape != (N_HEADING_STATE,):
            raise InputError("<argument>", "state", f"an array of shape ({N_HEADING_STATE},)",
                             repr(new.shape))
        if not (is_finite_number(h) and h > 0):
            raise InputError("<argument>", "h", "a finite sample time > 0 s", repr(h))
        delta = heading_step(self.params, float(psi), float(r), float(psi_ref), float(h), new)
        return float(delta), new
