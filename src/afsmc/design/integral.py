"""Integral action on depth: augment the model with zeta' = z - z_ref.

Not in the paper. The paper's sliding surface removes matched disturbances only; a constant
unmatched one (net buoyancy, a pitch moment) leaves a depth offset on s = 0, because the
reduced dynamics x1_hat' = (A11 - A12 C1) x1_hat + d1 settle at x1_hat != 0. With zeta in the
state, a stationary closed loop needs zeta' = 0, i.e. z = z_ref. The regular form, the surface
and the SMC design are then applied unchanged to (A_aug, B_aug) (5 states, 4 sliding poles).
"""
from __future__ import annotations

import numpy as np


def augment_with_integral(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A_aug, B_aug) for the state [w, q, theta, z, zeta], zeta' = z (error coordinates).

    Parameters
    ----------
    A : ndarray (n, n)
        The state matrix, state [w, q, theta, z, ...] (z the fourth state).
    B : ndarray (n,)
        The input vector.

    Returns
    -------
    A_aug : ndarray (n + 1, n + 1)
        ``A`` with the row zeta' = z appended (and a zero column for zeta).
    B_aug : ndarray (n + 1,)
        ``B`` with a zero appended.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    n = A.shape[0]
    A_aug = np.zeros((n + 1, n + 1))
    A_aug[:n, :n] = A
    A_aug[n, 3] = 1.0
    return A_aug, np.r_[B, 0.0]
