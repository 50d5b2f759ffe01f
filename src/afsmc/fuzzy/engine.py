"""Compiled two-input fuzzy inference (eqs. (27)-(28)) on plain arrays.

The functions here are the only implementation of the inference; :class:`FuzzySystem` and the
controllers call them, compiled by numba, and the tests call their ``py_func`` to check that
the compiled and the plain-Python evaluation agree.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from ..jit import njit

from .membership import trapezoid

AND_PRODUCT, AND_MIN = 0, 1
DEFUZZ_WEIGHTED_CENTRE, DEFUZZ_CENTROID = 0, 1


class FisArrays(NamedTuple):
    """Array form of a two-input fuzzy system, as the compiled code sees it."""

    in1: np.ndarray        # (n1, 4) trapezoids
    in2: np.ndarray        # (n2, 4)
    lo1: float
    hi1: float
    lo2: float
    hi2: float
    rules: np.ndarray      # (n1, n2) int64: output term index, -1 = no rule
    out_mf: np.ndarray     # (no, 4)
    out_centre: np.ndarray  # (no,)
    and_method: int        # AND_PRODUCT or AND_MIN
    defuzzifier: int       # DEFUZZ_WEIGHTED_CENTRE or DEFUZZ_CENTROID
    grid: np.ndarray       # output universe samples for the centroid
    fallback: float        # output when no rule fires
    partition1: bool       # input 1 is an ordered partition (see is_partition)
    partition2: bool
    table: np.ndarray      # the partition path's flat table (partition_table)


def is_partition(mf: np.ndarray, lo: float, hi: float) -> bool:
    """True when consecutive terms hand over exactly: the falling edge of term j is the rising
    edge of term j + 1 (c_j = a_j+1, d_j = b_j+1), the first term starts flat at the universe's
    lower end and the last ends flat at its upper end. Then at most two adjacent terms are
    non-zero at any input and their degrees sum to 1 (the breakpoint term sets of eq. (26))."""
    mf = np.asarray(mf, dtype=float)
    return bool(mf[0, 0] == mf[0, 1] == lo and mf[-1, 2] == mf[-1, 3] == hi
                and np.all(mf[:-1, 2] == mf[1:, 0]) and np.all(mf[:-1, 3] == mf[1:, 1])
                and np.all(mf[:-1, 2] < mf[:-1, 3]))


#: Row k of a term in :func:`partition_table`: its falling edge's start c, end d, and d - c.
SEG_C, SEG_D, SEG_WIDTH, SEG_SIZE = (np.uint64(k) for k in range(4))
_ONE = np.uint64(1)


@njit(forceinline=True)
def table_layout(n1, n2):
    """Where the parts of :func:`partition_table` start, for n1 and n2 terms (uint64): (input
    2's term rows, the cells' on/off flags, the cells' centres, the table's length). Input 1's
    rows start at 0; a cell table is (n1 + 1) x (n2 + 1), by rows of input 1."""
    rows2 = SEG_SIZE * n1
    on = rows2 + SEG_SIZE * n2
    centre = on + (n1 + _ONE) * (n2 + _ONE)
    return rows2, on, centre, centre + (n1 + _ONE) * (n2 + _ONE)


def partition_table(mf1: np.ndarray, mf2: np.ndarray, rules: np.ndarray,
                    centres: np.ndarray) -> np.ndarray:
    """The flat, read-only table the partition path reads (:func:`table_layout`).

    * Per term j of each input: its falling edge's start c_j and end d_j and their difference
      d_j - c_j (SEG_*). On an ordered partition (:func:`is_partition`) the edge is where term
      j + 1 rises (a_j+1 = c_j, b_j+1 = d_j), so d_j - c_j is also the rising edge's width,
      computed once here: the subtraction the trapezoid does. The last term's d is stored
      as +inf: the end of :func:`_partition_segment`'s scan (its d - c is the true one).
    * Per cell (i, j), i <= n1, j <= n2: 1.0 and the rule's output centre where the table
      has a rule; 0.0 and 0.0 where it has none and in the extra row and column (the cells
      beyond the table that the four around an input on the last term reach).

    One array, indexed from 0 with unsigned offsets: numba fixes up every signed index for
    Python's negative indexing (with the system's arrays in registers, about a fifth of the
    partition path's instructions: BENCHMARKS.md, "Sixth pass")."""
    n1, n2 = rules.shape
    layout = getattr(table_layout, "py_func", table_layout)     # plain Python: no compile
    rows2, on, centre, size = (int(v) for v in layout(np.uint64(n1), np.uint64(n2)))
    out = np.zeros(size)
    for start, mf in ((0, mf1), (rows2, mf2)):
        mf = np.asarray(mf, dtype=float)
        rows = np.stack([mf[:, 2], mf[:, 3], mf[:, 3] - mf[:, 2]], axis=1)
        rows[-1, 1] = np.inf          # the scan's sentinel (d - c keeps the true d)
        out[start:start + rows.size] = rows.ravel()
    fired = rules >= 0
    cells = np.zeros((n1 + 1, n2 + 1))
    cells[:n1, :n2][fired] = 1.0
    out[on:centre] = cells.ravel()
    cells[:n1, :n2][fired] = np.asarray(centres, dtype=float)[rules[fired]]
    out[centre:] = cells.ravel()
    out.setflags(write=False)
    return out


@njit(forceinline=True)
def _and(fis, a, b):
    """Rule strength from the two antecedent degrees: product (eq. (27)) or minimum."""
    return a * b if fis.and_method == AND_PRODUCT else min(a, b)


@njit(forceinline=True)
def _degree(mf, j, x):
    return trapezoid(x, mf[j, 0], mf[j, 1], mf[j, 2], mf[j, 3])


@njit
def firing_strengths(fis, x1, x2, w):
    """Rule firing strengths into ``w`` (n1, n2) for inputs clipped to the universes.

    phi_j(x) = mu_A1j(x1) mu_A2j(x2) (eq. (27)) with the product AND, or the minimum.
    Returns the sum of strengths.
    """
    x1 = min(max(x1, fis.lo1), fis.hi1)
    x2 = min(max(x2, fis.lo2), fis.hi2)
    total = 0.0
    for i in range(fis.in1.shape[0]):
        m1 = _degree(fis.in1, i, x1)
        for j in range(fis.in2.shape[0]):
            w[i, j] = 0.0
            if m1 > 0.0 and fis.rules[i, j] >= 0:
                w[i, j] = _and(fis, m1, _degree(fis.in2, j, x2))
                total += w[i, j]
    return total


@njit(forceinline=True)
def _partition_segment(table, start, x):
    """(j, row) on an ordered partition (:func:`is_partition`), x in its universe; its term
    rows in ``table`` from ``start`` (:func:`partition_table`; start, j and row uint64): j,
    the first term that can be non-zero at x (the first whose falling edge ends beyond x:
    x < d_j, or the last term), and the offset of its row. x is on that falling
    edge, where term j + 1 rises, when x > c_j, else on the plateau of j: the last term ends
    flat at the universe's upper end (c = d = hi), so x is never on its falling edge, and
    its d is stored as +inf (:func:`partition_table`): the scan stops there without a test of
    j against n (x is finite: a bound check per term cost the kernel about 28 instructions
    a step, BENCHMARKS.md, "Seventh pass")."""
    j = np.uint64(0)
    while x >= table[start + SEG_SIZE * j + SEG_D]:   # the last term's d is +inf (a sentinel)
        j += _ONE
    return j, start + SEG_SIZE * j


@njit(forceinline=True)
def _active(table, start, n, partition, x):
    """(first term, count) of the n terms of an input that can be non-zero at x (in its
    universe; its term rows in ``table`` from ``start``): for a partition, the one or two
    adjacent terms around x (:func:`_partition_segment`); otherwise all terms."""
    if not partition:
        return 0, n
    j, row = _partition_segment(table, start, x)
    return np.int64(j), 2 if x > table[row + SEG_C] else 1


@njit(forceinline=True)
def _partition_pair(table, start, x):
    """(j, mu_j(x), mu_j+1(x)) on an ordered partition, x in its universe; its term
    rows in ``table`` from ``start`` (:func:`partition_table`; j and the offsets uint64). j
    is the segment of :func:`_partition_segment`; the degrees of term j and of its successor
    are the trapezoid's own formulas (eq. (26)): on the falling edge of j (c_j < x < d_j),
    (d_j - x) / (d_j - c_j) and the rising edge of j + 1, (x - a_j+1) / (b_j+1 - a_j+1),
    which on a partition is (x - c_j) / (d_j - c_j), the same numbers; on the plateau of j,
    1 and 0. Branch-free but for the scan: both degrees are computed and the right ones
    selected; their two divisions share one divisor."""
    j, row = _partition_segment(table, start, x)
    c, d, width = table[row + SEG_C], table[row + SEG_D], table[row + SEG_WIDTH]
    two = x > c
    return j, (d - x) / width if two else 1.0, (x - c) / width if two else 0.0


@njit(forceinline=True)
def _rule_term(fis, on, centre, m1, m2):
    """(phi, phi w) of a cell whose on/off flag and centre are at ``on`` and ``centre`` in
    ``fis.table``, with antecedent degrees m1, m2: (+0, +0) when the cell is beyond the rule
    table or has no rule, (+0, +-0) when it does not fire (the centres w are finite:
    :class:`afsmc.fuzzy.TermSet` checks)."""
    w = _and(fis, m1, m2) * fis.table[on]
    return w, w * fis.table[centre]


@njit(forceinline=True)
def _partition_centre(fis, x1, x2):
    """:func:`_weighted_centre` when both inputs are ordered partitions: the (at most) four
    rules around (x1, x2) (inputs clipped to the universes), written out. The same sums in
    the same order (cells (i, j), (i, j+1), (i+1, j), (i+1, j+1)); a cell that does not fire
    adds +0 to the strengths and +-0 to the weighted sum, which changes no bit of either (the
    strengths' sum is non-negative and starts at +0; the weighted sum starts at +0, so it is
    never -0). So it is the general loop's value to the last bit (tested), at a fraction of
    its cost: no branch on the degrees, none to mispredict."""
    n1, n2 = np.uint64(fis.in1.shape[0]), np.uint64(fis.in2.shape[0])
    rows2, on, centre, _ = table_layout(n1, n2)
    i, p0, p1 = _partition_pair(fis.table, np.uint64(0), x1)
    j, q0, q1 = _partition_pair(fis.table, rows2, x2)
    c00 = i * (n2 + _ONE) + j                   # cell (i, j); (i + 1, j) is a row further
    c10 = c00 + n2 + _ONE
    w00, a00 = _rule_term(fis, on + c00, centre + c00, p0, q0)
    w01, a01 = _rule_term(fis, on + c00 + _ONE, centre + c00 + _ONE, p0, q1)
    w10, a10 = _rule_term(fis, on + c10, centre + c10, p1, q0)
    w11, a11 = _rule_term(fis, on + c10 + _ONE, centre + c10 + _ONE, p1, q1)
    total = 0.0 + w00 + w01 + w10 + w11
    acc = 0.0 + a00 + a01 + a10 + a11
    if total <= 0.0:
        return fis.fallback
    return acc / total


@njit(forceinline=True)
def _weighted_centre(fis, x1, x2, m2):
    """y = sum_j phi_j w_j / sum_j phi_j (eqs. (27)-(28), normalised basis), without building
    the strength table: only terms with a non-zero degree are visited (two partitions take
    :func:`_partition_centre` instead: :func:`evaluate`). ``m2`` (scratch) receives the
    degrees of input 2."""
    n1, n2 = fis.in1.shape[0], fis.in2.shape[0]
    rows2 = table_layout(np.uint64(n1), np.uint64(n2))[0]
    j0, nj = _active(fis.table, rows2, n2, fis.partition2, x2)
    for j in range(j0, j0 + nj):
        m2[j] = _degree(fis.in2, j, x2)
    i0, ni = _active(fis.table, np.uint64(0), n1, fis.partition1, x1)
    acc = 0.0
    total = 0.0
    for i in range(i0, i0 + ni):
        m1 = _degree(fis.in1, i, x1)
        if m1 == 0.0:
            continue
        for j in range(j0, j0 + nj):
            k = fis.rules[i, j]
            if k < 0 or m2[j] == 0.0:
                continue
            w = _and(fis, m1, m2[j])
            total += w
            acc += w * fis.out_centre[k]
    if total <= 0.0:
        return fis.fallback
    return acc / total


def scratch_size(fis) -> int:
    """Length of the scratch vector :func:`evaluate` needs for ``fis``."""
    return fis.out_mf.shape[0] + fis.in2.shape[0]


@njit(forceinline=False, _nrt=False)
def _centroid(fis, x1, x2, level):
    """Mamdani: min implication, max aggregation, centroid over the sampled output universe.
    ``level`` (scratch, one entry per output term) receives each term's activation.
    Not forced inline into the kernel (the paper's units never take this path)."""
    no = fis.out_mf.shape[0]
    for k in range(no):
        level[k] = 0.0
    total = 0.0
    for i in range(fis.in1.shape[0]):
        m1 = _degree(fis.in1, i, x1)
        if m1 == 0.0:
            continue
        for j in range(fis.in2.shape[0]):
            k = fis.rules[i, j]
            if k < 0:
                continue
            w = _and(fis, m1, _degree(fis.in2, j, x2))
            total += w
            if w > level[k]:
                level[k] = w
    if total <= 0.0:
        return fis.fallback
    num = 0.0
    den = 0.0
    for g in range(fis.grid.shape[0]):
        y = fis.grid[g]
        mu = 0.0
        for k in range(no):
            if level[k] > 0.0:
                d = min(level[k], _degree(fis.out_mf, k, y))
                if d > mu:
                    mu = d
        num += y * mu
        den += mu
    if den <= 0.0:
        return fis.fallback
    return num / den


@njit(forceinline=False, _nrt=False)
def _general(fis, x1, x2, scratch):
    """:func:`evaluate` for every system but two ordered partitions with the weighted centre:
    the general weighted centre (:func:`_weighted_centre`) or the Mamdani centroid. Not
    inlined into the kernel: the paper's units never take it."""
    if fis.defuzzifier == DEFUZZ_WEIGHTED_CENTRE:
        return _weighted_centre(fis, x1, x2, scratch)
    return _centroid(fis, x1, x2, scratch)


@njit(forceinline=True)
def evaluate(fis, x1, x2, scratch):
    """Crisp output of the fuzzy system at (x1, x2). Never NaN: a non-finite input or an input
    where no rule fires gives ``fis.fallback``. ``scratch``: a vector of at least
    ``scratch_size(fis)`` entries (the degrees of input 2, or the centroid's term levels);
    nothing is allocated. Two ordered partitions with the weighted centre (the paper's units)
    take :func:`_partition_centre`, inlined; other systems a call (:func:`_general`)."""
    if not (np.isfinite(x1) and np.isfinite(x2)):
        return fis.fallback
    x1 = min(max(x1, fis.lo1), fis.hi1)
    x2 = min(max(x2, fis.lo2), fis.hi2)
    if fis.partition1 and fis.partition2 and fis.defuzzifier == DEFUZZ_WEIGHTED_CENTRE:
        return _partition_centre(fis, x1, x2)
    return _general(fis, x1, x2, scratch)


@njit(nogil=True)
def evaluate_batch(fis, x1, x2, out, scratch):
    """:func:`evaluate` over arrays; ``scratch`` as for :func:`evaluate`."""
    for k in range(x1.shape[0]):
        out[k] = evaluate(fis, x1[k], x2[k], scratch)
