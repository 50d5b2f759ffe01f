"""Linear-quadratic state feedback for the depth plane: LQR, and LQI with the depth integral.

On the linear model x' = A x + B u of eq. (4) (x = [w, q, theta, z]) at the scenario's speed,
the state feedback u = -K x minimises J = int (x^T Q x + R u^2) dt; K = R^-1 B^T P with P the
stabilising solution of the continuous algebraic Riccati equation

    A^T P + P A - P B R^-1 B^T P + Q = 0                                   (LQ-1)

(scipy.linalg.solve_continuous_are). LQI augments the state with zeta = int (z - z_ref) dt
(:func:`afsmc.design.augment_with_integral`), so that a constant disturbance leaves no depth
offset. Moreira & Guedes Soares, IEEE J. Oceanic Eng. 33 (2008) 69-88, compare LQ, H2 and
H-infinity diving control in waves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from ..errors import DesignError
from ..models import ORIGIN, LinearModel, OperatingPoint
from .checks import require_number
from .integral import augment_with_integral


@dataclass(frozen=True)
class LQRDesign:
    """Result of :func:`lqr_design`.

    Attributes
    ----------
    K : ndarray (n,)         u = -K [w, q, theta - theta_ref, z - z_ref(, zeta)]
    P : ndarray (n, n)       solution of (LQ-1)
    A, B : ndarray           the (augmented) design model
    Q : ndarray (n, n)       the state weight
    R : float                the fin weight (rad^-2)
    poles : ndarray          closed-loop poles eig(A - B K), sorted
    riccati_residual : float max |A^T P + P A - P B R^-1 B^T P + Q|
    integral_action : bool
    operating_point : OperatingPoint   the model's (its controller's default)
    """

    K: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: float
    poles: np.ndarray
    riccati_residual: float
    integral_action: bool
    operating_point: OperatingPoint = ORIGIN


def lqr_design(model: LinearModel, Q, R: float, integral_action: bool = False) -> LQRDesign:
    """LQR (LQI with ``integral_action``) on ``model``.

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4); its operating point is kept.
    Q : array_like
        n diagonal weights or an (n, n) symmetric positive semi-definite matrix, n = 4
        ([w, q, theta, z]) or 5 with integral action (the last weighs zeta = int (z - z_ref)).
    R : float
        The weight of the fin angle, rad^-2 (> 0).
    integral_action : bool
        Augment the state with zeta (:func:`augment_with_integral`): LQI.

    Returns
    -------
    LQRDesign
        The gain K = R^-1 B^T P, P of (LQ-1), the closed-loop poles and the residual.

    Raises
    ------
    DesignError
        for weights of the wrong size or sign, or when (LQ-1) has no stabilising solution.
    """
    A, B = np.asarray(model.A, dtype=float), np.asarray(model.B, dtype=float).reshape(-1, 1)
    if integral_action:
        A, B = augment_with_integral(A, B.ravel())
        B = np.asarray(B, dtype=float).reshape(-1, 1)
    n = A.shape[0]
    try:
        Qm = np.asarray(Q, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"lqr_design: Q must be {n} weights or an {n}x{n} matrix of numbers, "
                          f"found {type(Q).__name__}") from None
    if Qm.ndim == 1:
        Qm = np.diag(Qm)
    if Qm.shape != (n, n) or not np.all(np.isfinite(Qm)):
        raise DesignError(f"lqr_design: Q must be {n} weights or {n}x{n} finite values, found "
                          f"shape {Qm.shape}")
    scale = max(1.0, float(np.abs(Qm).max()))
    if not np.allclose(Qm, Qm.T) or np.linalg.eigvalsh(Qm).min() < -1e-12 * scale:
        raise DesignError("lqr_design: Q must be symmetric positive semi-definite")
    require_number("lqr_design", "R", R)
    try:
        P = solve_continuous_are(A, B, Qm, np.array([[float(R)]]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"lqr_design: the Riccati equation has no stabilising solution "
                          f"({exc}); is every unstable or integrating mode weighted in Q?") from None
    K = (B.T @ P / float(R)).ravel()
    residual = float(np.abs(A.T @ P + P @ A - P @ B @ B.T @ P / float(R) + Qm).max())
    poles = np.sort_complex(np.linalg.eigvals(A - B @ K[None, :]))
    if not np.all(poles.real < 0):
        raise DesignError(f"lqr_design: closed loop not stable (poles {poles.tolist()})")
    for arr in (K, P, A, B, Qm):
        arr.setflags(write=False)
    return LQRDesign(K, P, A, B, Qm, float(R), poles, residual, bool(integral_action),
                     model.operating_point)


#: Bryson's rule (Bryson & Ho 1975): Q_ii = 1 / (largest acceptable x_i)^2, R = 1 / (largest
#: acceptable fin angle)^2. The defaults of the lqr and lqi scenario keys: w 0.5 m/s,
#: q 10 deg/s, theta 15 deg, z 1 m, zeta 5 m s; fin 15 deg.
BRYSON_MAXIMA = (0.5, math.radians(10.0), math.radians(15.0), 1.0, 5.0)
BRYSON_FIN_MAX = math.radians(15.0)


def bryson_weights(integral_action: bool, maxima=BRYSON_MAXIMA,
                   fin_max: float = BRYSON_FIN_MAX) -> tuple[list[float], float]:
    """(Q diagonal, R) by Bryson's rule for the 4 (5 with integral action) states."""
    n = 5 if integral_action else 4
    return [1.0 / m**2 for m in maxima[:n]], 1.0 / fin_max**2
