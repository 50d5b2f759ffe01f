"""Robust SMC design, eqs. (10)-(15): K, H, L, P and the gains of the law (30).

Eq. (10) is read with the corrected L = A21 - A22 C1 + C1 H (docs/paper-reading.md, R7).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from ..errors import DesignError
from .regular_form import RegularForm
from .surface import SlidingSurface


@dataclass(frozen=True)
class SMCDesign:
    """Everything the SMC and AFSMC laws need, with diagnostics.

    Attributes
    ----------
    M, C1, B2 : ndarray       transform, surface and input block (from the design chain)
    K : ndarray (m, m)        K = A22 + C1 A12                           (eq. (10))
    H : ndarray (k, k)        H = A11 - A12 C1                           (eq. (10))
    L : ndarray (m, k)        L = A21 - A22 C1 + C1 H                    (eq. (10), corrected)
    K_star : ndarray (m, m)   desired reaching dynamics s' = K* s         (eq. (13))
    Q : ndarray (m, m)
    P : ndarray (m, m)        solution of K*^T P + P K* - P B2 B2^T P + Q = 0 (eq. (15))
    riccati_residual : float  max |K*^T P + P K* - P B2 B2^T P + Q|
    rho, sigma, r_D2 : float  gains of the continuous robust law (eq. (14))
    sliding_poles : ndarray   eig(A11 - A12 C1)
    """

    M: np.ndarray
    C1: np.ndarray
    B2: np.ndarray
    K: np.ndarray
    H: np.ndarray
    L: np.ndarray
    K_star: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    riccati_residual: float
    rho: float
    sigma: float
    r_D2: float
    sliding_poles: np.ndarray


def solve_riccati(K_star, B2, Q) -> tuple[np.ndarray, float]:
    """Solve eq. (15), K*^T P + P K* - P B2 B2^T P + Q = 0, in general matrix form.

    Returns the stabilising P and the residual max|lhs|. Raises DesignError if no stabilising
    solution exists (e.g. K* not Hurwitz with B2 = 0, or Q not positive semi-definite).

    Parameters
    ----------
    K_star : float or array_like (m, m)
        K* of eq. (13), the desired reaching dynamics s' = K* s.
    B2 : float or array_like (m, m)
        The lower input block of the regular form.
    Q : float or array_like (m, m)
        The Riccati weight.

    Returns
    -------
    P : ndarray (m, m)
        The stabilising solution (read-only).
    residual : float
        max |K*^T P + P K* - P B2 B2^T P + Q|.

    Raises
    ------
    DesignError
        If eq. (15) has no stabilising solution.
    """
    Ks, B2, Q = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (K_star, B2, Q))
    m = Ks.shape[0]
    try:
        P = solve_continuous_are(Ks, B2, Q, np.eye(B2.shape[1]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"Riccati equation (15) has no stabilising solution: {exc}") from None
    lhs = Ks.T @ P + P @ Ks - P @ B2 @ B2.T @ P + Q
    P.setflags(write=False)
    return P.reshape(m, m), float(np.abs(lhs).max())


def smc_design(rf: RegularForm, surface: SlidingSurface, K_star=-1.0, Q=2.3, rho=1.0,
               sigma=1.5, r_D2=0.8) -> SMCDesign:
    """K, H, L (eq. (10)), P (eq. (15)) and the gains of eq. (14).

    Parameters
    ----------
    rf : RegularForm
        The regular form of eqs. (6)-(7).
    surface : SlidingSurface
        The sliding surface of eq. (9) (its C1 and sliding-mode poles).
    K_star : float or array_like (m, m)
        Desired reaching dynamics s' = K* s, must be Hurwitz (paper: -1).
    Q : float or array_like (m, m)
        Riccati weight of eq. (15), positive definite (paper: 2.3).
    rho : float
        Robust gain of eq. (14), >= 0; the paper gives only rho >= k1|x1| + k2 (reading R8
        explains the default 1.0).
    sigma : float
        Boundary-layer constant of eq. (14), > 0 (paper: 1.5).
    r_D2 : float
        gamma_D2 of Assumption 1, > 0 (paper: 0.8).

    Returns
    -------
    SMCDesign
        K, H, L, K*, Q, P, the gains and the diagnostics (Riccati residual, sliding poles).

    Raises
    ------
    DesignError
        For a K* that is not Hurwitz, a Q that is not positive definite, gains out of range,
        a singular B2, or an eq. (15) without a stabilising solution.
    """
    C1 = surface.C1
    m = rf.B2.shape[0]
    Ks = np.atleast_2d(np.asarray(K_star, dtype=float)).reshape(m, m)
    Qm = np.atleast_2d(np.asarray(Q, dtype=float)).reshape(m, m)
    if not (np.all(np.isfinite(Ks)) and np.all(np.linalg.eigvals(Ks).real < 0)):
        raise DesignError(f"smc_design: K* = {Ks.tolist()} must be Hurwitz (eq. (12))")
    if not (np.all(np.isfinite(Qm)) and np.all(np.linalg.eigvalsh((Qm + Qm.T) / 2) > 0)):
        raise DesignError(f"smc_design: Q = {Qm.tolist()} must be positive definite (eq. (15))")
    if not (0 <= rho < np.inf and 0 < sigma < np.inf and 0 < r_D2 < np.inf):
        raise DesignError(f"smc_design: need finite rho >= 0, sigma > 0, r_D2 > 0; found "
                          f"rho={rho}, sigma={sigma}, r_D2={r_D2}")
    if abs(np.linalg.det(rf.B2)) < 1e-12:
        raise DesignError("smc_design: B2 is singular, the equivalent control (12) is undefined")
    K = rf.A22 + C1 @ rf.A12
    H = rf.A11 - rf.A12 @ C1
    L = rf.A21 - rf.A22 @ C1 + C1 @ H
    P, residual = solve_riccati(Ks, rf.B2, Qm)
    for arr in (K, H, L, Ks, Qm):
        arr.setflags(write=False)
    return SMCDesign(M=rf.M, C1=C1, B2=rf.B2, K=K, H=H, L=L, K_star=Ks, Q=Qm, P=P,
                     riccati_residual=residual, rho=float(rho), sigma=float(sigma),
                     r_D2=float(r_D2), sliding_poles=surface.poles)
