"""Linearised vertical-plane model of eqs. (3)-(4): x' = A x + B u, x = [w, q, theta, z].

Readings R1 (A' entry (1,2) is (Z_uq + m) U) and R3 (B' = [Z_uu_ds U^2, M_uu_ds U^2]) and the
assumed forward speed (R4) are in docs/paper-reading.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from ..errors import InputError
from ..params import VehicleParams

#: Forward speed assumed when none is given, m/s (REMUS 100 cruise; reading R4).
DEFAULT_SPEED = 1.5

STATE_NAMES = ("w", "q", "theta", "z")


class OperatingPoint(NamedTuple):
    """The equilibrium a linear model is taken about (q = 0, any depth): heave velocity
    ``w`` (m/s), pitch ``theta`` (rad) and stern-plane angle ``fin`` (rad). Eq. (3) is taken
    about the origin; :func:`afsmc.design.linearize` about a trim. A controller designed on
    the model sees the deviations w - w0, theta - theta0 and adds ``fin`` as feed-forward.

    Attributes
    ----------
    w : float
        Heave velocity w0 at the equilibrium, m/s.
    theta : float
        Pitch theta0 at the equilibrium, rad.
    fin : float
        Stern-plane angle at the equilibrium, rad (the controllers' feed-forward).
    """

    w: float = 0.0
    theta: float = 0.0
    fin: float = 0.0


#: The origin of eq. (3): level flight of a neutrally buoyant vehicle, fins at zero.
ORIGIN = OperatingPoint()


@dataclass(frozen=True)
class LinearModel:
    """The nominal linear model of eq. (4) and the matrices it is built from (eq. (3)).

    Attributes
    ----------
    A, B : ndarray
        A = T^-1 A' (4x4) and B = T^-1 B' (4,), state [w, q, theta, z], input delta_s (rad).
    T, A_prime, B_prime : ndarray
        The matrices of eq. (3).
    U : float
        Forward speed (m/s).
    params : VehicleParams
    operating_point : OperatingPoint
        The equilibrium the model is taken about (eq. (3): the origin).
    DEPTH_BELOW_SURFACE : bool
        False: a model about an operating point reads z as a deviation from an operating
        depth (the paper's steps 2 m -> 0 m), with no sea surface unless a run asks for one
        (``afsmc.sim.SimOptions.surface``).
    """

    DEPTH_BELOW_SURFACE: ClassVar[bool] = False
    A: np.ndarray
    B: np.ndarray
    T: np.ndarray
    A_prime: np.ndarray
    B_prime: np.ndarray
    U: float
    params: VehicleParams
    operating_point: OperatingPoint = ORIGIN


def linear_model(params: VehicleParams, U: float = DEFAULT_SPEED) -> LinearModel:
    """Build A = T^-1 A' and B = T^-1 B' of eq. (3) at forward speed ``U``.

    T = blkdiag(R, I) with R = [[m - Z_wdot, -Z_qdot], [-M_wdot, I_yy - M_qdot]],

    A' = [[Z_uw U + Z_w, (Z_uq + m) U, 0, 0],
          [M_uw U,       M_uq U + M_q,  0, 0],
          [0,            1,             0, 0],
          [1,            0,            -U, 0]],     B' = [Z_uu_ds U^2, M_uu_ds U^2, 0, 0]^T.

    The last row is the linearised kinematics z' = w cos(theta) - U sin(theta) of eq. (2).
    Z_w and M_q, the speed-independent linear damping (0 in the paper's and Prestero's sets,
    so that their A' is eq. (3)'s bit for bit), are added for models that have them
    (Fossen's REMUS 100).

    Parameters
    ----------
    params : VehicleParams
        The vehicle's coefficients (SI units).
    U : float
        Forward speed, m/s (finite, > 0; default :data:`DEFAULT_SPEED`, reading R4).

    Returns
    -------
    LinearModel
        A, B and the matrices T, A', B' they come from (read-only arrays), about the origin.
    """
    if not (isinstance(U, (int, float)) and math.isfinite(U) and U > 0):
        raise InputError("<argument>", "U", "a finite forward speed > 0 m/s", repr(U))
    p = params
    T = np.eye(4)
    T[:2, :2] = p.R
    A_prime = np.array([
        [p.Z_uw * U + p.Z_w, (p.Z_uq + p.mass) * U, 0.0, 0.0],
        [p.M_uw * U, p.M_uq * U + p.M_q, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [1.0, 0.0, -U, 0.0],
    ])
    B_prime = np.array([p.Z_uu_ds * U**2, p.M_uu_ds * U**2, 0.0, 0.0])
    A = np.linalg.solve(T, A_prime)
    B = np.linalg.solve(T, B_prime)
    for arr in (A, B, T, A_prime, B_prime):
        arr.setflags(write=False)
    return LinearModel(A=A, B=B, T=T, A_prime=A_prime, B_prime=B_prime, U=float(U), params=p)
