"""Regular form of eqs. (6)-(8): an orthogonal M with M B = [0 0 0 B2]^T.

x_hat = M x = [x1_hat, x2_hat] (eq. (6)); M A M^T = [[A11, A12], [A21, A22]] (eq. (7)).
M is not unique (order and sign of the basis of x1_hat); docs/paper-reading.md (R5) explains
which M goes with the paper's C1 and why.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError


@dataclass(frozen=True)
class RegularForm:
    """Result of :func:`regular_form`.

    Attributes
    ----------
    M : ndarray (n, n)          orthogonal transform of eq. (6)
    A11, A12, A21, A22 : ndarray   blocks of M A M^T (eq. (7)); A12 is (n-m, m), A21 (m, n-m)
    B2 : ndarray (m, m)         lower block of M B
    orthogonality_residual : float   ||M M^T - I||_max
    input_residual : float      ||(M B)[:n-m]||_max, zero for a true regular form
    method : str
    """

    M: np.ndarray
    A11: np.ndarray
    A12: np.ndarray
    A21: np.ndarray
    A22: np.ndarray
    B2: np.ndarray
    orthogonality_residual: float
    input_residual: float
    method: str

    @property
    def n1(self) -> int:
        """Dimension of x1_hat."""
        return self.A11.shape[0]


def qr_transform(B: np.ndarray) -> np.ndarray:
    """M from the complete (Householder) QR decomposition of B, rows reordered so the range
    of B comes last and the sign chosen so that det(B2) > 0.

    Parameters
    ----------
    B : ndarray (n,) or (n, m)
        The input matrix.

    Returns
    -------
    ndarray (n, n)
        The orthogonal M: the orthogonal complement of the range of B, then its range.
    """
    B = np.atleast_2d(np.asarray(B, dtype=float).T).T  # (n, m)
    n, m = B.shape
    Q, R = np.linalg.qr(B, mode="complete")
    rng = Q[:, :m] * np.sign(np.diag(R[:m, :m]) + (np.diag(R[:m, :m]) == 0))
    return np.vstack([Q[:, m:].T, rng.T])


def paper_transform(B: np.ndarray) -> np.ndarray:
    """The M that goes with the paper's C1 = [1.02, -1, -1.46] (reading R5).

    For B = [b_w, b_q, 0, 0] with b = (b_w, b_q)/|(b_w, b_q)|:
    x1_hat = [b_q w - b_w q, theta, -z] and x2_hat = b_w w + b_q q, so B2 = |(b_w, b_q)| > 0.
    With integral action (B = [b_w, b_q, 0, 0, 0], state [w, q, theta, z, zeta]) the depth
    integral joins x1_hat with the sign of z: x1_hat = [b_q w - b_w q, theta, -z, -zeta].

    Parameters
    ----------
    B : ndarray (4,) or (5,)
        [b_w, b_q, 0, 0] (with integral action [b_w, b_q, 0, 0, 0]), (b_w, b_q) != 0.

    Returns
    -------
    ndarray (4, 4) or (5, 5)
        The orthogonal M of eq. (6).

    Raises
    ------
    DesignError
        If ``B`` is not of that shape.
    """
    B = np.asarray(B, dtype=float).reshape(-1)
    if B.shape not in ((4,), (5,)) or np.any(B[2:] != 0.0) or not np.any(B[:2]):
        raise DesignError("paper_transform needs B = [b_w, b_q, 0, 0] (or [b_w, b_q, 0, 0, 0] "
                          f"with integral action) with (b_w, b_q) != 0, found {B}")
    n = B.shape[0]
    bw, bq = B[:2] / np.linalg.norm(B[:2])
    M = np.zeros((n, n))
    M[0, :2] = bq, -bw
    M[1, 2] = 1.0
    for r in range(2, n - 1):        # -z (and -zeta)
        M[r, r + 1] = -1.0
    M[n - 1, :2] = bw, bq
    return M


def regular_form(A: np.ndarray, B: np.ndarray, M: np.ndarray | str = "qr") -> RegularForm:
    """Transform (A, B) into the regular form of eqs. (6)-(7).

    Parameters
    ----------
    A : (n, n) array
    B : (n,) or (n, m) array
    M : "qr", "paper" or an (n, n) orthogonal array
        "qr": :func:`qr_transform`; "paper": :func:`paper_transform`.

    Returns
    -------
    RegularForm, with the orthogonality and input residuals as diagnostics.

    Raises
    ------
    DesignError
        if M is not orthogonal or M B has non-zero upper rows (residual above 1e-9).
    """
    A = np.asarray(A, dtype=float)
    B2d = np.atleast_2d(np.asarray(B, dtype=float).T).T
    n, m = B2d.shape
    if isinstance(M, str):
        builders = {"qr": qr_transform, "paper": paper_transform}
        if M not in builders:
            raise DesignError(f"regular_form: M must be 'qr', 'paper' or an array, found {M!r}")
        method, Mx = M, builders[M](B2d if M == "qr" else B2d[:, 0])
    else:
        method, Mx = "given", np.asarray(M, dtype=float)
    if Mx.shape != (n, n):
        raise DesignError(f"regular_form: M must be {n}x{n}, found shape {Mx.shape}")
    ortho = float(np.abs(Mx @ Mx.T - np.eye(n)).max())
    MB = Mx @ B2d
    inres = float(np.abs(MB[: n - m]).max())
    scale = max(1.0, float(np.abs(B2d).max()))
    if ortho > 1e-9 or inres > 1e-9 * scale:
        raise DesignError(f"regular_form: M is not an orthogonal regular-form transform "
                          f"(||M M^T - I|| = {ortho:.2e}, ||(M B)_1|| = {inres:.2e})")
    Ah = Mx @ A @ Mx.T
    k = n - m
    blocks = [Ah[:k, :k], Ah[:k, k:], Ah[k:, :k], Ah[k:, k:], MB[k:]]
    for arr in (Mx, *blocks):
        arr.setflags(write=False)
    return RegularForm(Mx, *blocks, orthogonality_residual=ortho, input_residual=inres,
                       method=method)
