"""Sliding surface of eq. (9): s = C1 x1_hat + C2 x2_hat, C2 = I.

On s = 0, x1_hat' = (A11 - A12 C1) x1_hat (from eq. (8) with x2_hat = -C1 x1_hat), so the
sliding-mode poles are eig(A11 - A12 C1); the paper's "|lambda I + (A11 - A12 C1)| = 0" is
read as placing those poles (docs/paper-reading.md, R6).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from .regular_form import RegularForm


@dataclass(frozen=True)
class SlidingSurface:
    """Result of :func:`sliding_surface`.

    Attributes
    ----------
    C1 : ndarray (m, n-m)
    poles : ndarray (complex)   achieved sliding-mode poles eig(A11 - A12 C1)
    requested : ndarray or None  the poles asked for (pole placement), else None
    placement_error : float      max distance between requested and achieved poles (0 if given C1)
    """

    C1: np.ndarray
    poles: np.ndarray
    requested: np.ndarray | None
    placement_error: float


def ackermann_gain(A: np.ndarray, ctrb: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """The single-input gain K (1, k) with eig(A - b K) = ``poles`` (Ackermann's formula):
    K = e_k^T ctrb^-1 phi(A), ctrb = [b, A b, ..., A^(k-1) b], phi the polynomial whose roots
    are the poles (real coefficients: complex poles come in conjugate pairs)."""
    k = A.shape[0]
    coeffs = np.poly(poles).real                      # phi(s) = s^k + c1 s^(k-1) + ... + ck
    phi = np.zeros_like(A)
    for c in coeffs:                                  # Horner: phi(A)
        phi = phi @ A + c * np.eye(k)
    row = np.linalg.solve(ctrb.T, np.eye(k)[-1])      # e_k^T ctrb^-1
    return (row @ phi).reshape(1, k)


def sliding_surface(rf: RegularForm, C1=None, poles=None) -> SlidingSurface:
    """Sliding surface of eq. (9) from a given ``C1`` or by placing ``poles``.

    Exactly one of ``C1`` and ``poles`` must be given. The surface is refused
    (:class:`DesignError`) unless every sliding-mode pole has a negative real part.

    Parameters
    ----------
    rf : RegularForm
        The regular form of eqs. (6)-(7) (A11, A12, B2).
    C1 : array_like (m, n - m), optional
        The surface's C1 (the paper's: [1.02, -1, -1.46]).
    poles : array_like (n - m,), optional
        Sliding-mode poles to place (open left half-plane; distinct with a single input):
        Ackermann's formula for one input, ``scipy.signal.place_poles`` for more.

    Returns
    -------
    SlidingSurface
        C1, the achieved poles eig(A11 - A12 C1), the requested ones and the placement error.

    Raises
    ------
    DesignError
        If not exactly one of C1 and poles is given, C1 has the wrong size or non-finite
        values, the poles cannot be placed, or a sliding-mode pole is not stable.
    """
    if (C1 is None) == (poles is None):
        raise DesignError("sliding_surface: give exactly one of C1 and poles")
    m, k = rf.B2.shape[0], rf.n1
    requested = None
    if poles is not None:
        requested = np.sort_complex(np.asarray(poles, dtype=complex).reshape(-1))
        if requested.shape != (k,):
            raise DesignError(f"sliding_surface: need {k} poles, found {requested.shape[0]}")
        _refuse_unstable(requested, "requested")
        if m == 1 and len(np.unique(requested)) < k:
            raise DesignError(f"sliding_surface: poles {requested.tolist()} repeat a value; with "
                              "a single input each pole can be placed once")
        ctrb = np.hstack([np.linalg.matrix_power(rf.A11, i) @ rf.A12 for i in range(k)])
        if np.linalg.matrix_rank(ctrb) < k:
            raise DesignError("sliding_surface: (A11, A12) is not controllable, "
                              "the sliding-mode poles cannot be placed")
        if m == 1:
            C1 = ackermann_gain(rf.A11, ctrb, requested)
        else:
            from scipy.signal import place_poles      # 1-2 s to import: only where needed
            C1 = place_poles(rf.A11, rf.A12, requested).gain_matrix
    C1 = np.asarray(C1, dtype=float)
    if C1.size != m * k or not np.all(np.isfinite(C1)):
        raise DesignError(f"sliding_surface: C1 must be {m * k} finite numbers for this regular "
                          f"form, found {C1.ravel().tolist()}")
    C1 = C1.reshape(m, k)
    achieved = np.sort_complex(np.linalg.eigvals(rf.A11 - rf.A12 @ C1))
    _refuse_unstable(achieved, f"achieved (C1 = {C1.ravel().tolist()})")
    err = 0.0 if requested is None else float(np.abs(achieved - requested).max())
    C1.setflags(write=False)
    return SlidingSurface(C1=C1, poles=achieved, requested=requested, placement_error=err)


def _refuse_unstable(poles: np.ndarray, which: str) -> None:
    if not np.all(poles.real < 0):                     # also refuses NaN
        raise DesignError(f"sliding_surface: {which} sliding-mode poles "
                          f"{np.round(poles, 4).tolist()} are not all in the open left "
                          "half-plane; the sliding mode would not converge")
