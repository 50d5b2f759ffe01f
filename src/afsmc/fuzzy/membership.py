"""Membership functions of eq. (26) and term sets defined by breakpoints.

Every term is stored as a trapezoid (a, b, c, d), a <= b <= c <= d: 0 outside [a, d], rising on
[a, b], 1 on [b, c], falling on [c, d]. A triangle has b = c. The shoulders of eq. (26) (the
first and last terms, equal to 1 from the edge of the universe up to their peak) are
trapezoids with a = b (left) or c = d (right).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..jit import njit

from ..errors import InputError


@njit(forceinline=True)
def trapezoid(x, a, b, c, d):
    """Trapezoidal membership (eq. (26)); the triangle is the case b == c. Never divides by 0.

    Parameters
    ----------
    x : float
        The input.
    a, b, c, d : float
        The trapezoid, a <= b <= c <= d: 0 outside [a, d], rising on [a, b], 1 on [b, c],
        falling on [c, d].

    Returns
    -------
    float
        The membership degree, in [0, 1].
    """
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    return (d - x) / (d - c)


@njit
def memberships(x, mf, out):
    """Degrees of x in each term of ``mf`` (n, 4) written into ``out`` (n,)."""
    for j in range(mf.shape[0]):
        out[j] = trapezoid(x, mf[j, 0], mf[j, 1], mf[j, 2], mf[j, 3])


def plateau_midpoints(mf: np.ndarray) -> np.ndarray:
    """0.5 (b + c) of each trapezoid (a, b, c, d) of ``mf`` (n, 4): the centres of eq. (27);
    inf where b + c overflows (which :class:`TermSet` refuses)."""
    with np.errstate(over="ignore"):
        return 0.5 * (mf[:, 1] + mf[:, 2])


@dataclass(frozen=True)
class TermSet:
    """Named linguistic terms over a bounded universe.

    Attributes
    ----------
    names : tuple of str
        The terms' names (distinct), in the order of ``mf``.
    mf : ndarray (n, 4)
        The terms' trapezoids (a, b, c, d), a <= b <= c <= d, finite (read-only).
    universe : tuple of float
        (lo, hi), lo < hi: inputs are clipped into it before evaluation (docs/fuzzy.md).
    """

    names: tuple[str, ...]
    mf: np.ndarray
    universe: tuple[float, float]

    def __post_init__(self):
        mf = np.array(self.mf, dtype=float)
        if mf.ndim != 2 or mf.shape[1] != 4 or mf.shape[0] != len(self.names) or not len(mf):
            raise InputError("<argument>", "mf", f"an array of shape ({len(self.names)}, 4)",
                             f"shape {mf.shape}")
        if not np.all(np.isfinite(mf)) or np.any(np.diff(mf, axis=1) < 0):
            raise InputError("<argument>", "mf", "finite trapezoids with a <= b <= c <= d",
                             repr(mf.tolist()))
        if not np.all(np.isfinite(plateau_midpoints(mf))):
            raise InputError("<argument>", "mf", "trapezoids whose plateau midpoint "
                             "0.5 (b + c) is finite (|b + c| < 1.8e308)", repr(mf.tolist()))
        if len(set(self.names)) != len(self.names):
            raise InputError("<argument>", "names", "distinct term names", repr(self.names))
        lo, hi = float(self.universe[0]), float(self.universe[1])
        if not lo < hi:
            raise InputError("<argument>", "universe", "lo < hi", repr(self.universe))
        mf.setflags(write=False)
        object.__setattr__(self, "mf", mf)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "universe", (lo, hi))

    @classmethod
    def from_breakpoints(cls, names, points) -> "TermSet":
        """n terms from n + 2 sorted breakpoints: term j is the triangle over the consecutive
        triple (p_j, p_j+1, p_j+2), the first and last being shoulders (eq. (26), j = 1 and
        j = n), universe [p_0, p_n+1]. This is the reading of the paper's 9-number list
        for 7 terms (docs/paper-reading.md, R9).

        Parameters
        ----------
        names : sequence of str
            The n terms' names.
        points : sequence of float
            The n + 2 breakpoints, sorted.

        Returns
        -------
        TermSet
            The n terms over [p_0, p_n+1].
        """
        p = np.asarray(points, dtype=float)
        n = len(names)
        if p.shape != (n + 2,) or np.any(np.diff(p) < 0):
            raise InputError("<argument>", "points", f"{n + 2} sorted breakpoints for {n} terms",
                             repr(p.tolist()))
        mf = np.array([[p[j], p[j + 1], p[j + 1], p[j + 2]] for j in range(n)])
        mf[0, 1] = p[0]          # left shoulder: 1 on [p0, p1]
        mf[0, 2] = p[1]
        mf[-1, 1] = p[-2]        # right shoulder: 1 on [p_n, p_n+1]
        mf[-1, 2] = p[-1]
        return cls(tuple(names), mf, (p[0], p[-1]))

    @classmethod
    def from_triangles(cls, names, triangles, universe=None) -> "TermSet":
        """Terms from explicit triangles (a, b, c) (e.g. an output term set).

        Parameters
        ----------
        names : sequence of str
            The n terms' names.
        triangles : array_like (n, 3)
            Each term's (a, b, c): 0 at a and c, 1 at b.
        universe : tuple of float, optional
            (lo, hi); default from the smallest a to the largest c.

        Returns
        -------
        TermSet
            The terms, each stored as the trapezoid (a, b, b, c).
        """
        t = np.asarray(triangles, dtype=float)
        if t.ndim != 2 or t.shape[1] != 3:
            raise InputError("<argument>", "triangles", "(n, 3) triangles", f"shape {t.shape}")
        mf = np.column_stack([t[:, 0], t[:, 1], t[:, 1], t[:, 2]])
        uni = universe if universe is not None else (t[:, 0].min(), t[:, 2].max())
        return cls(tuple(names), mf, uni)

    @property
    def centres(self) -> np.ndarray:
        """Centre of each term: the midpoint of its plateau (the peak of a triangle), the
        critical value w_j of eq. (27)."""
        return plateau_midpoints(self.mf)

    def degrees(self, x: float) -> np.ndarray:
        """Membership degrees of a (clipped) scalar x.

        Parameters
        ----------
        x : float
            The input, clipped into the universe.

        Returns
        -------
        ndarray (n,)
            The degree of each term, in the order of :attr:`names`.
        """
        out = np.empty(len(self.names))
        memberships(min(max(float(x), self.universe[0]), self.universe[1]), self.mf, out)
        return out
