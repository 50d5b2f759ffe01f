"""Eqs. (26)-(28): the fuzzy engine against simpful, hand-derived values and properties."""
import math

import numpy as np
import pytest
import simpful as sf
from hypothesis import given, settings
from hypothesis import strategies as st

from afsmc.fuzzy import AndMethod, Defuzzifier, FuzzySystem, TermSet, trapezoid
from afsmc.errors import InputError
from afsmc.fuzzy import engine
from afsmc.fuzzy.paper_units import TABLE1, TABLE2, TABLE2_PRINTED_ROWS, aux_unit, main_unit

MAIN, AUX = main_unit(), aux_unit()


def _simpful_twin(fis: FuzzySystem) -> sf.FuzzySystem:
    """The same system built in simpful (weighted-average Sugeno, product AND)."""
    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)

    def variable(terms, name):
        sets = []
        for term, (a, b, c, d) in zip(terms.names, terms.mf):
            pts = [[a, 0.0] if a < b else [a, 1.0], [b, 1.0], [c, 1.0], [d, 0.0] if c < d else [d, 1.0]]
            uniq = [p for k, p in enumerate(pts) if k == 0 or p[0] != pts[k - 1][0]]
            sets.append(sf.FuzzySet(points=uniq, term=term))
        fs.add_linguistic_variable(name, sf.LinguisticVariable(sets, universe_of_discourse=list(terms.universe)))

    variable(fis.input1, "x1")
    variable(fis.input2, "x2")
    for name, centre in zip(fis.output.names, fis.output.centres):
        fs.set_crisp_output_value(name, float(centre))
    rules = [f"IF (x1 IS {a}) AND (x2 IS {b}) THEN (y IS {fis.rules[i][j]})"
             for i, a in enumerate(fis.input1.names) for j, b in enumerate(fis.input2.names)]
    fs.add_rules(rules)
    return fs


@pytest.mark.parametrize("fis", [MAIN, AUX], ids=["main", "aux"])
def test_weighted_centre_matches_simpful(fis, rng):
    twin = _simpful_twin(fis)
    (lo1, hi1), (lo2, hi2) = fis.input1.universe, fis.input2.universe
    x1, x2 = rng.uniform(lo1, hi1, 300), rng.uniform(lo2, hi2, 300)
    ours = fis(x1, x2)
    for a, b, y in zip(x1, x2, ours):
        twin.set_variable("x1", a)
        twin.set_variable("x2", b)
        assert abs(y - twin.Sugeno_inference(["y"])["y"]) < 1e-12


def test_eq26_membership_shape():
    t = TermSet.from_breakpoints(("N", "Z", "P"), (-2, -1, 0, 1, 2))
    # shoulders: N = 1 on [-2, -1]; P = 1 on [1, 2]; triangles in between
    assert t.degrees(-2).tolist() == [1, 0, 0] and t.degrees(-1.5).tolist() == [1, 0, 0]
    assert t.degrees(-0.25) == pytest.approx([0.25, 0.75, 0])
    assert t.degrees(0.0).tolist() == [0, 1, 0] and t.degrees(1.7).tolist() == [0, 0, 1]
    # clipping: outside the universe behaves as its edge
    assert t.degrees(-50).tolist() == [1, 0, 0] and t.degrees(9).tolist() == [0, 0, 1]
    assert trapezoid(0.5, 0, 1, 1, 2) == 0.5 and trapezoid(3, 0, 1, 1, 2) == 0.0


@pytest.mark.parametrize("fis", [MAIN, AUX], ids=["main", "aux"])
def test_paper_term_sets_are_partitions_of_unity(fis, rng):
    """Why the normalised weighted centre equals eq. (27) as printed: sum phi_j = 1."""
    for x in rng.uniform(-6, 6, (200, 2)):
        assert fis.strengths(*x).sum() == pytest.approx(1.0, abs=1e-12)


def test_hand_derived_main_unit_values():
    # k1 s = 0.1 (PS 0.92, PM 0.08), k2 s_dot = 0.2 (PS 0.52, PM 0.48): Table 1 rows PS, PM
    # give NM (PS,PS), NB (PS,PM), NB (PM,PS), NB (PM,PM)
    w = {("PS", "PS"): 0.92 * 0.52, ("PS", "PM"): 0.92 * 0.48, ("PM", "PS"): 0.08 * 0.52,
         ("PM", "PM"): 0.08 * 0.48}
    expected = (w[("PS", "PS")] * -1.67 + (1 - w[("PS", "PS")]) * -2.0)
    assert MAIN(0.1, 0.2) == pytest.approx(expected, abs=1e-12)
    fired = MAIN.explain(0.1, 0.2)
    assert [(r.input1, r.input2, r.output) for r in fired][0] == ("PS", "PS", "NM")
    assert sum(r.strength for r in fired) == pytest.approx(1.0)
    assert MAIN(0.0, 0.0) == 0.0 and MAIN(-2, -2) == 2.0 and MAIN(5, 5) == -2.0


@pytest.mark.parametrize("defuzz", list(Defuzzifier))
def test_compiled_equals_plain_python(rng, defuzz):
    arrays = main_unit(defuzzifier=defuzz).arrays
    scratch = np.empty(engine.scratch_size(arrays))
    plain = {name: getattr(engine, name).py_func for name in ("_weighted_centre", "_centroid")}
    for x in rng.uniform(-2.5, 2.5, (50, 2)):
        x1, x2 = np.clip(x, -2, 2)
        py = (plain["_weighted_centre"](arrays, x1, x2, scratch)
              if defuzz == Defuzzifier.WEIGHTED_CENTRE
              else plain["_centroid"](arrays, x1, x2, scratch))
        assert engine.evaluate(arrays, *x, scratch) == pytest.approx(py, abs=1e-15)


def test_no_rule_fires_gives_fallback():
    terms = TermSet.from_triangles(("A", "B"), ((0, 1, 2), (3, 4, 5)), universe=(0, 5))
    out = TermSet.from_triangles(("Y",), ((0, 1, 2),))
    fis = FuzzySystem(terms, terms, out, (("Y", None), (None, "Y")), fallback=-7.0)
    assert fis(2.5, 2.5) == -7.0            # in the gap between A and B
    assert fis(1.0, 4.0) == -7.0            # fires only cells without a rule
    assert fis(1.0, 1.0) == pytest.approx(1.0)
    assert fis(np.nan, 1.0) == -7.0 and MAIN(np.inf, 0.0) == 0.0


def test_min_and_centroid_hand_value():
    fis = main_unit(AndMethod.MIN, Defuzzifier.CENTROID)
    # on ZE x ZE only ZE fires (strength 1): the centroid of ZE(-0.01, 0, 0.01) is 0
    assert abs(fis(0.0, 0.0)) < 1e-12
    # at (-2, -2) only PB fires with strength 1: centroid of the PB triangle (1.67, 2, 2.4)
    assert fis(-2.0, -2.0) == pytest.approx((1.67 + 2 + 2.4) / 3, abs=2e-3)


def test_tables_and_completion():
    assert len(TABLE1) == 7 and all(len(r) == 7 for r in TABLE1)
    flip = {"NB": "PB", "NM": "PM", "NS": "PS", "ZE": "ZE", "PS": "NS", "PM": "NM", "PB": "NB"}
    assert all(TABLE1[i][j] == flip[TABLE1[6 - i][6 - j]] for i in range(7) for j in range(7))
    # printed rows of Table 2 unchanged; completed rows symmetric in (s, s_dot) -> (-s, -s_dot)
    assert TABLE2[:TABLE2_PRINTED_ROWS] == (("PB",) * 3, ("PB",) * 3, ("PB", "PB", "PM"))
    assert all(TABLE2[i][j] == TABLE2[6 - i][2 - j] for i in range(7) for j in range(3))
    assert AUX(0, 0) < AUX(0.25, 0) < AUX(5, 0) == 1.0   # small on the surface, large far


def test_bad_rule_table():
    with pytest.raises(ValueError, match="rules"):
        FuzzySystem(MAIN.input1, MAIN.input2, MAIN.output, TABLE1[:3])
    with pytest.raises(ValueError, match="output terms"):
        FuzzySystem(MAIN.input1, MAIN.input2, MAIN.output, [["XX"] * 7] * 7)


finite = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_output_within_centre_range(x1, x2):
    for fis in (MAIN, AUX):
        y = fis(x1, x2)
        assert fis.output.centres.min() - 1e-12 <= y <= fis.output.centres.max() + 1e-12


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_odd_symmetry_of_table1(x1, x2):
    assert MAIN(-x1, -x2) == pytest.approx(-MAIN(x1, x2), abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(finite, finite, st.floats(-1, 1), st.floats(-1, 1))
def test_continuity(x1, x2, d1, d2):
    """Lipschitz: the steepest slope of a product of piecewise-linear partitions is bounded by
    (output span) x (largest membership slope) per input."""
    h = 1e-6
    slope = (4.0) * (1 / 0.08)                       # span of centres x 1 / narrowest term
    y0, y1 = MAIN(x1, x2), MAIN(x1 + h * d1, x2 + h * d2)
    assert abs(y1 - y0) <= 2 * slope * h * (abs(d1) + abs(d2)) + 1e-12


def _points(terms: TermSet, rng, n: int = 400) -> np.ndarray:
    """Every breakpoint, its floating-point neighbours, points outside the universe and
    random points: where a wrong edge test or a reordered sum would show."""
    bp = np.unique(terms.mf)
    near = np.concatenate([np.nextafter(bp, -np.inf), bp, np.nextafter(bp, np.inf)])
    lo, hi = terms.universe
    return np.concatenate([near, [lo - 1.0, hi + 1.0, -np.inf, np.inf, np.nan],
                           rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), n)])


RANDOM_PARTITION = FuzzySystem(
    TermSet.from_breakpoints(("A", "B", "C", "D"), (-3.0, -3.0, -1.2, 0.1, 0.5, 3.0)),
    TermSet.from_breakpoints(("N", "Z", "P"), (-1.0, -0.7, 0.0, 0.2, 1.0)),
    TermSet.from_triangles(("L", "M", "H"), ((-1.0, -0.5, 0.0), (-0.5, 0.0, 0.5),
                                             (0.0, 0.5, 1.0))),
    (("L", "M", None), ("H", "L", "M"), ("M", None, "H"), ("L", "H", "L")))


def test_a_term_whose_centre_overflows_is_refused():
    """The weighted centre multiplies by the terms' centres 0.5 (b + c): a term so far out
    that it overflows to inf would turn 0 * inf into nan where its rule does not fire."""
    with pytest.raises(InputError, match="plateau midpoint"):
        TermSet.from_triangles(("L", "H"), ((-1.0, -0.5, 0.0), (1.0e308, 1.5e308, 1.7e308)))


@pytest.mark.parametrize("and_method", [AndMethod.PRODUCT, AndMethod.MIN], ids=["prod", "min"])
@pytest.mark.parametrize("name", ["main", "aux", "random"])
def test_the_partition_path_is_the_general_loop_to_the_last_bit(name, and_method, rng):
    """Two ordered partitions take :func:`engine._partition_centre` (the four cells around
    the input written out); the general loop over the active terms must give the same bits
    at every breakpoint, beside it, outside the universe and between, for both AND methods
    and a rule table with holes (cells without a rule)."""
    base = {"main": MAIN, "aux": AUX, "random": RANDOM_PARTITION}[name]
    fis = FuzzySystem(base.input1, base.input2, base.output, base.rules, and_method)
    fast = fis.arrays
    assert fast.partition1 and fast.partition2
    general = fast._replace(partition1=False, partition2=False)
    p1, p2 = _points(fis.input1, rng), _points(fis.input2, rng)
    x1, x2 = (np.ascontiguousarray(g.ravel()) for g in np.meshgrid(p1, p2, indexing="ij"))
    out = {}
    for key, arrays in (("fast", fast), ("general", general)):
        out[key] = np.empty(x1.size)
        engine.evaluate_batch(arrays, x1, x2, out[key], np.empty(engine.scratch_size(arrays)))
    assert np.all(np.isfinite(out["fast"]))
    differ = np.flatnonzero(out["fast"].view(np.int64) != out["general"].view(np.int64))
    assert differ.size == 0, (x1[differ[:3]], x2[differ[:3]], out["fast"][differ[:3]],
                              out["general"][differ[:3]])


@pytest.mark.parametrize("name", ["main", "aux", "random"])
def test_the_partition_table_holds_each_term_and_cell_where_its_layout_says(name):
    """The flat table the partition path reads (engine.partition_table), read back through
    its layout (engine.table_layout): each term's falling edge (c, d, d - c; the last term's
    d is +inf, the end of the segment scan) and each cell's
    rule flag and output centre, taken from the system's own term sets and rule table; the
    extra row and column are empty."""
    fis = {"main": MAIN, "aux": AUX, "random": RANDOM_PARTITION}[name]
    a = fis.arrays
    n1, n2 = len(fis.input1.names), len(fis.input2.names)
    rows2, on, centre, size = (int(v) for v in engine.table_layout.py_func(
        np.uint64(n1), np.uint64(n2)))
    assert a.table.shape == (size,) and not a.table.flags.writeable
    for start, terms in ((0, fis.input1), (rows2, fis.input2)):
        for j in range(len(terms.names)):
            c, d = terms.mf[j, 2], terms.mf[j, 3]
            row = start + int(engine.SEG_SIZE) * j
            assert a.table[row + int(engine.SEG_C)] == c
            last = j == len(terms.names) - 1          # the scan's sentinel
            assert a.table[row + int(engine.SEG_D)] == (math.inf if last else d)
            assert a.table[row + int(engine.SEG_WIDTH)] == d - c
    out = {name: k for k, name in enumerate(fis.output.names)}
    for i in range(n1 + 1):
        for j in range(n2 + 1):
            term = fis.rules[i][j] if i < n1 and j < n2 else None
            cell = i * (n2 + 1) + j
            assert a.table[on + cell] == (0.0 if not term else 1.0)
            assert a.table[centre + cell] == (0.0 if not term
                                              else fis.output.centres[out[term]])
