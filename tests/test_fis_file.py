"""MATLAB .fis exchange (afsmc.fuzzy.fis_file, docs/fis.md): exact round trips, hand-written
fixtures against simpful (built from the paper's numbers, not from afsmc), refusals that name
the file and the key, and files written and read through paths."""
import re
from pathlib import Path

import numpy as np
import pytest
import simpful as sf

from afsmc.errors import InputError
from afsmc.fuzzy import (AndMethod, Defuzzifier, FisNames, FuzzySystem, TermSet, fis_names,
                         from_fis, paper_unit_files, read_fis, to_fis, write_fis)
from afsmc.fuzzy.paper_units import (MAIN_INPUT_BREAKPOINTS, MAIN_OUTPUT_TRIANGLES, SEVEN,
                                     TABLE1, aux_unit, main_unit)

DATA = Path(__file__).parent / "data"
SUGENO_FIXTURE = DATA / "paper_main_unit.fis"
MAMDANI_FIXTURE = DATA / "paper_main_unit_mamdani.fis"
DOCS = Path(__file__).resolve().parents[1] / "docs" / "fis.md"

UNITS = {
    "main": main_unit(),
    "aux": aux_unit(),
    "main_min_wc": main_unit(AndMethod.MIN),
    "main_min_centroid": main_unit(AndMethod.MIN, Defuzzifier.CENTROID),
    "aux_prod_centroid": aux_unit(AndMethod.PRODUCT, Defuzzifier.CENTROID),
}
#: FisArrays fields the weighted centre never reads (engine._weighted_centre): the output
#: trapezoids; a sugeno file keeps only their centres.
UNUSED_BY_WEIGHTED_CENTRE = ("out_mf",)


def _axis(*terms: TermSet, n=41):
    """Inputs along one axis: a sweep from 1 beyond the universe on each side, every
    breakpoint exactly, and the doubles either side of each breakpoint."""
    lo = min(t.universe[0] for t in terms)
    hi = max(t.universe[1] for t in terms)
    points = np.unique(np.concatenate([t.mf.ravel() for t in terms]))
    near = np.concatenate([np.nextafter(points, -np.inf), np.nextafter(points, np.inf)])
    return np.unique(np.concatenate([np.linspace(lo - 1, hi + 1, n), points, near]))


def _grid(fis: FuzzySystem, n=41):
    x1, x2 = np.meshgrid(_axis(fis.input1, n=n), _axis(fis.input2, n=n), indexing="ij")
    return x1.ravel(), x2.ravel()


def _assert_arrays_equal(a, b, skip=()):
    for field in a._fields:
        if field in skip:
            continue
        x, y = getattr(a, field), getattr(b, field)
        assert np.array_equal(x, y), field
        assert np.asarray(x).dtype == np.asarray(y).dtype, field


# ------------------------------------------------------------------------------ round trips

@pytest.mark.parametrize("key", list(UNITS))
def test_round_trip_evaluates_bit_identically(key):
    unit = UNITS[key]
    back = from_fis(to_fis(unit))
    x1, x2 = _grid(unit, n=41 if unit.defuzzifier == Defuzzifier.WEIGHTED_CENTRE else 21)
    assert np.array_equal(unit(x1, x2), back(x1, x2))
    assert back.rules == unit.rules
    assert (back.and_method, back.defuzzifier) == (unit.and_method, unit.defuzzifier)
    for a, b in zip(x1[::97], x2[::97]):                     # the scalar path too
        assert back(a, b) == unit(a, b)


@pytest.mark.parametrize("key", list(UNITS))
def test_round_trip_arrays_equal(key):
    unit = UNITS[key]
    text = to_fis(unit)
    skip = UNUSED_BY_WEIGHTED_CENTRE if unit.defuzzifier == Defuzzifier.WEIGHTED_CENTRE else ()
    mid = 0.5 * sum(unit.output.universe)
    back = from_fis(text)
    # the import takes MATLAB's no-rule value, the midpoint of the output Range: 0 for the
    # main unit (= its fallback), 2/3 for the auxiliary unit (whose fallback 0 no finite
    # input reaches: the export allowed it for that reason)
    assert back.arrays.fallback == mid
    _assert_arrays_equal(unit.arrays, back.arrays, skip + ("fallback",))
    same = from_fis(text, fallback=unit.fallback, centroid_points=unit.centroid_points)
    _assert_arrays_equal(unit.arrays, same.arrays, skip)
    if skip:
        assert np.array_equal(back.output.centres, unit.output.centres)


@pytest.mark.parametrize("key", list(UNITS))
def test_text_round_trip(key):
    text = to_fis(UNITS[key])
    assert to_fis(from_fis(text)) == text
    named = to_fis(UNITS[key], name="unit x", input_names=("e", "de/dt"), output_name="u")
    names = fis_names(named)
    assert names == FisNames("unit x", ("e", "de/dt"), "u")
    assert to_fis(from_fis(named), **vars(names)) == named


def test_floats_read_back_bit_exactly():
    awkward = [-1e300, -1 / 3, -0.1 - 0.2, -5e-324, -0.0, 2.0 ** -1022, 1 / 3, np.pi, 1e300]
    terms = TermSet(("A", "B", "C"), [awkward[0:4], awkward[3:7], awkward[5:9]],
                    (awkward[0], awkward[-1]))
    out = TermSet(("Y", "Z"), [[0.1, 0.1 + 0.2, 0.7, 0.9], [np.e, np.e, np.e, 4.0]],
                  (0.1, 4.0))
    fis = FuzzySystem(terms, terms, out, [["Y", "Z", None], [None, "Y", "Z"], ["Z", None, "Y"]],
                      defuzzifier=Defuzzifier.CENTROID, fallback=(0.1 + 4.0) / 2)
    back = from_fis(to_fis(fis))
    for a, b in ((fis.input1.mf, back.input1.mf), (fis.output.mf, back.output.mf),
                 (np.array(fis.input1.universe), np.array(back.input1.universe))):
        assert np.array_equal(a.view(np.int64), b.view(np.int64))      # -0.0 stays -0.0
    assert "0.30000000000000004" in to_fis(fis) and "5e-324" in to_fis(fis)


def test_terms_written_as_matlab_expects():
    text = to_fis(UNITS["main"])
    assert "MF1='NB':'trapmf',[-2 -2 -0.5 -0.33]" in text        # left shoulder, a == b
    assert "MF2='NM':'trimf',[-0.5 -0.33 -0.08]" in text          # triangle [a b d]
    assert "MF7='PB':'trapmf',[0.33 0.5 2 2]" in text             # right shoulder, c == d
    assert "MF3='NS':'constant',[-1.33]" in text and "Range=[-2.4 2.4]" in text
    assert "Type='sugeno'" in text and "AndMethod='prod'" in text and "'wtaver'" in text
    assert text.count(" (1) : 1\n") == 49 and "NumRules=49" in text
    assert "1 1, 7 (1) : 1\n" in text and "4 4, 4 (1) : 1\n" in text and "7 7, 1" in text
    mam = to_fis(UNITS["main_min_centroid"])
    assert "Type='mamdani'" in mam and "AndMethod='min'" in mam
    assert "ImpMethod='min'" in mam and "AggMethod='max'" in mam and "'centroid'" in mam
    assert "MF1='NB':'trimf',[-2.4 -2 -1.67]" in mam.split("[Output1]")[1]
    plateau = TermSet(("P",), [[0, 1, 2, 3]], (0, 3))
    one = FuzzySystem(plateau, plateau, plateau, [["P"]], defuzzifier=Defuzzifier.CENTROID,
                      fallback=1.5)
    assert "MF1='P':'trapmf',[0 1 2 3]" in to_fis(one)


def test_sugeno_constants_become_centres_exactly():
    fis = read_fis(SUGENO_FIXTURE)
    constants = [-2, -1.67, -1.33, 0, 1.33, 1.67, 2]
    assert fis.output.centres.tolist() == constants
    assert np.array_equal(fis.output.mf, np.repeat(np.array(constants)[:, None], 4, axis=1))
    assert fis.output.universe == (-2.4, 2.4)


def test_empty_cells_write_no_rule_and_read_back_as_none():
    terms = TermSet.from_breakpoints(("N", "Z", "P"), (-1, -0.5, 0, 0.5, 1))
    out = TermSet.from_triangles(("L", "H"), ((-1, 0, 1), (0, 1, 2)), universe=(-1, 3))
    table = [["L", None, "H"], ["", "H", None], [None, None, "L"]]
    fis = FuzzySystem(terms, terms, out, table, fallback=1.0)     # midpoint of (-1, 3)
    text = to_fis(fis)
    assert "NumRules=4" in text and len(text.split("[Rules]\n")[1].splitlines()) == 4
    back = from_fis(text)
    assert back.rules == (("L", None, "H"), (None, "H", None), (None, None, "L"))
    assert back(-1, 0) == 1.0 == fis(-1, 0)        # only the empty cell (N, Z) fires


def test_rule_orientation_and_missing_cells():
    """``i j, k``: term i of input 1 (rows of Table 1), term j of input 2 (columns)."""
    text = """% hand-written; full-line comments are skipped
[System]
Name='t'
Type='sugeno'
NumInputs=2
NumOutputs=1
NumRules=2
AndMethod='prod'
OrMethod='probor'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='wtaver'

[Input1]
Name='a'
Range=[0 1]
NumMFs=2
MF1='lo':'trapmf',[0 0 0 1]
MF2='hi':'trapmf',[0 1 1 1]

[Input2]
Name='b'
Range=[0 2]
NumMFs=3
MF1='x':'trimf',[0 0 1]
MF2='y':'trimf',[0 1 2]
MF3='z':'trimf',[1 2 2]

[Output1]
Name='c'
Range=[0 10]
NumMFs=2
MF1='one':'constant',[1]
MF2='seven':'constant',[7]

[Rules]
1 3, 2 (1) : 1
2 1, 1 (1) : 1
"""
    fis = from_fis(text)
    assert fis.rules == ((None, None, "seven"), ("one", None, None))
    assert fis(0.0, 2.0) == 7.0 and fis(1.0, 0.0) == 1.0
    assert fis(0.0, 0.0) == 5.0 == fis.fallback     # no rule: the midpoint, as MATLAB
    assert fis_names(text) == FisNames("t", ("a", "b"), "c")


def test_windows_line_ends_and_indentation_read_the_same(tmp_path):
    path = tmp_path / "crlf.fis"
    text = SUGENO_FIXTURE.read_text()
    path.write_bytes("\r\n".join("  " + line for line in text.splitlines()).encode())
    _assert_arrays_equal(read_fis(path).arrays, read_fis(SUGENO_FIXTURE).arrays)


# ------------------------------------------------------------------- fixtures and simpful

def _simpful_main(mamdani: bool) -> sf.FuzzySystem:
    """The main unit built in simpful straight from the paper's numbers (Table 1,
    MAIN_INPUT_BREAKPOINTS with shoulders NB, PB (reading R9), MAIN_OUTPUT_TRIANGLES)."""
    fs = sf.FuzzySystem(operators=None if mamdani else ["AND_PRODUCT"], show_banner=False,
                        verbose=False)               # simpful's default AND is the minimum
    p = MAIN_INPUT_BREAKPOINTS
    sets = []
    for j, name in enumerate(SEVEN):
        if j == 0:
            points = [[p[0], 1.0], [p[1], 1.0], [p[2], 0.0]]
        elif j == len(SEVEN) - 1:
            points = [[p[j], 0.0], [p[j + 1], 1.0], [p[j + 2], 1.0]]
        else:
            points = [[p[j], 0.0], [p[j + 1], 1.0], [p[j + 2], 0.0]]
        sets.append(sf.FuzzySet(points=points, term=name))
    for var in ("x1", "x2"):
        fs.add_linguistic_variable(var, sf.LinguisticVariable(
            sets, universe_of_discourse=[p[0], p[-1]]))
    if mamdani:
        out = [sf.FuzzySet(points=[[a, 0.0], [b, 1.0], [c, 0.0]], term=n)
               for n, (a, b, c) in zip(SEVEN, MAIN_OUTPUT_TRIANGLES)]
        fs.add_linguistic_variable("y", sf.LinguisticVariable(out,
                                                              universe_of_discourse=[-2.4, 2.4]))
    else:
        for name, (_, peak, _) in zip(SEVEN, MAIN_OUTPUT_TRIANGLES):
            fs.set_crisp_output_value(name, peak)
    fs.add_rules([f"IF (x1 IS {a}) AND (x2 IS {b}) THEN (y IS {TABLE1[i][j]})"
                  for i, a in enumerate(SEVEN) for j, b in enumerate(SEVEN)])
    return fs


def _simpful_eval(fs, a, b, mamdani):
    fs.set_variable("x1", a)
    fs.set_variable("x2", b)
    if mamdani:       # simpful samples linspace(lo, hi, subdivisions): afsmc's grid
        return fs.Mamdani_inference(["y"], subdivisions=1001, ignore_warnings=True)["y"]
    return fs.Sugeno_inference(["y"], ignore_warnings=True)["y"]


def test_sugeno_fixture_matches_simpful_and_the_paper_unit(rng):
    fis = read_fis(SUGENO_FIXTURE)
    twin = _simpful_main(mamdani=False)
    axis = np.concatenate([_axis(fis.input1, n=9), rng.uniform(-2.5, 2.5, 6)])
    x1, x2 = (v.ravel() for v in np.meshgrid(axis, axis))
    ours = fis(x1, x2)
    worst = max(abs(y - _simpful_eval(twin, a, b, False)) for a, b, y in zip(x1, x2, ours))
    assert worst < 1e-12
    assert len(x1) > 1000
    # the hand-written file is the paper's unit, to the bit (out_mf: the constants' terms)
    paper = main_unit()
    _assert_arrays_equal(paper.arrays, fis.arrays, UNUSED_BY_WEIGHTED_CENTRE)
    d1, d2 = _grid(paper)
    assert np.array_equal(fis(d1, d2), paper(d1, d2))


def test_mamdani_fixture_matches_simpful_and_the_paper_unit(rng):
    """simpful's Mamdani centroid samples the output universe at linspace(lo, hi, N), as
    afsmc does, so it is comparable to 1e-12 (about 0.2 s per simpful evaluation: few
    points)."""
    fis = read_fis(MAMDANI_FIXTURE)
    twin = _simpful_main(mamdani=True)
    points = [(-2.3, 2.2), (-0.33, 0.08), (0.0, 0.0), (-2.0, -2.0), (0.5, -0.5), (0.1, 0.2),
              *rng.uniform(-2.2, 2.2, (10, 2))]
    worst = max(abs(fis(a, b) - _simpful_eval(twin, a, b, True)) for a, b in points)
    assert worst < 1e-12
    paper = main_unit(AndMethod.MIN, Defuzzifier.CENTROID)
    _assert_arrays_equal(paper.arrays, fis.arrays)
    d1, d2 = _grid(paper, n=15)
    assert np.array_equal(fis(d1, d2), paper(d1, d2))


def test_exporter_writes_what_was_written_by_hand():
    """The hand-written fixtures are the exporter's expected output for the paper's unit
    (given their names); the mamdani one lists its rules column by column, so there only the
    set of rule lines is compared."""
    names = dict(input_names=("k1s", "k2sdot"), output_name="ucr_dot_over_k3")
    assert to_fis(main_unit(), "chen2019_main", **names) == SUGENO_FIXTURE.read_text()
    ours = to_fis(main_unit(AndMethod.MIN, Defuzzifier.CENTROID), "chen2019_main_mamdani",
                  **names).split("[Rules]\n")
    hand = MAMDANI_FIXTURE.read_text().split("[Rules]\n")
    assert ours[0] == hand[0]
    assert ours[1] != hand[1] and sorted(ours[1].splitlines()) == sorted(hand[1].splitlines())


# -------------------------------------------------------------------------------- refusals

RULE_1 = "1 1, 7 (1) : 1"
#: (id, fixture, old, new, key ('{line}': the line of the file holding `new`), words in the
#: message's expected / found part)
REFUSALS = [
    ("inputs", SUGENO_FIXTURE, "NumInputs=2", "NumInputs=3", "[System] NumInputs", "2"),
    ("input3", SUGENO_FIXTURE, "[Output1]", "[Input3]\nName='z'\n\n[Output1]", "[Input3]",
     "exactly 2 inputs"),
    ("outputs", SUGENO_FIXTURE, "NumOutputs=1", "NumOutputs=2", "[System] NumOutputs", "1"),
    ("gaussmf", SUGENO_FIXTURE, "MF4='ZE':'trimf',[-0.08 0 0.08]", "MF4='ZE':'gaussmf',[0.05 0]",
     "[Input1] MF4", "gaussmf"),
    ("linear", SUGENO_FIXTURE, "MF1='NB':'constant',[-2]", "MF1='NB':'linear',[1 1 0]",
     "[Output1] MF1", "linear"),
    ("sugeno-trimf", SUGENO_FIXTURE, "MF1='NB':'constant',[-2]", "MF1='NB':'trimf',[-3 -2 -1]",
     "[Output1] MF1", "constant"),
    ("mamdani-constant", MAMDANI_FIXTURE, "MF1='NB':'trimf',[-2.4 -2 -1.67]",
     "MF1='NB':'constant',[-2]", "[Output1] MF1", "trapmf"),
    ("weight", SUGENO_FIXTURE, RULE_1, "1 1, 7 (0.5) : 1", "[Rules] line {line}", "weight 1"),
    ("or", SUGENO_FIXTURE, RULE_1, "1 1, 7 (1) : 2", "[Rules] line {line}", "OR"),
    ("not", SUGENO_FIXTURE, RULE_1, "-1 1, 7 (1) : 1", "[Rules] line {line}", "NOT"),
    ("dont-care", SUGENO_FIXTURE, RULE_1, "0 1, 7 (1) : 1", "[Rules] line {line}",
     "don't care"),
    ("no-output", SUGENO_FIXTURE, RULE_1, "1 1, 0 (1) : 1", "[Rules] line {line}", "output"),
    ("index", SUGENO_FIXTURE, RULE_1, "8 1, 7 (1) : 1", "[Rules] line {line}", "1..7"),
    ("twice", SUGENO_FIXTURE, "7 7, 1 (1) : 1", "7 7, 1 (1) : 1\n7 7, 2 (1) : 1",
     "[Rules] line 100", "second rule"),
    ("rule-syntax", SUGENO_FIXTURE, RULE_1, "1 1 7 1 1", "[Rules] line {line}", "1 1 7 1 1"),
    ("or-method", SUGENO_FIXTURE, "OrMethod='probor'", "OrMethod='mymax'",
     "[System] OrMethod", "mymax"),
    ("imp-mamdani", MAMDANI_FIXTURE, "ImpMethod='min'", "ImpMethod='prod'",
     "[System] ImpMethod", "prod"),
    ("agg-mamdani", MAMDANI_FIXTURE, "AggMethod='max'", "AggMethod='sum'",
     "[System] AggMethod", "sum"),
    ("agg-sugeno", SUGENO_FIXTURE, "AggMethod='sum'", "AggMethod='max'",
     "[System] AggMethod", "max"),
    ("wtsum", SUGENO_FIXTURE, "DefuzzMethod='wtaver'", "DefuzzMethod='wtsum'",
     "[System] DefuzzMethod", "wtsum"),
    ("bisector", MAMDANI_FIXTURE, "DefuzzMethod='centroid'", "DefuzzMethod='bisector'",
     "[System] DefuzzMethod", "bisector"),
    ("type", SUGENO_FIXTURE, "Type='sugeno'", "Type='tsukamoto'", "[System] Type",
     "tsukamoto"),
    ("and", SUGENO_FIXTURE, "AndMethod='prod'", "AndMethod='probor'", "[System] AndMethod",
     "probor"),
    ("version", SUGENO_FIXTURE, "Version=2.0", "Version=3.0", "[System] Version", "3.0"),
    ("range-order", SUGENO_FIXTURE, "Range=[-2 2]", "Range=[2 -2]", "[Input1] Range", "lo < hi"),
    ("range-empty", SUGENO_FIXTURE, "Range=[-2 2]", "Range=[1 1]", "[Input1] Range", "lo < hi"),
    ("range-count", SUGENO_FIXTURE, "Range=[-2.4 2.4]", "Range=[-2.4]", "[Output1] Range",
     "two numbers"),
    ("mf-syntax", SUGENO_FIXTURE, "MF2='NM':'trimf'", "MF2='NM'-'trimf'", "[Input1] MF2",
     "'name':'type'"),
    ("mf-order", SUGENO_FIXTURE, "[-0.5 -0.33 -0.08]", "[-0.33 -0.5 -0.08]", "[Input1] MF2",
     "non-decreasing"),
    ("mf-count", SUGENO_FIXTURE, "MF1='NB':'trapmf',[-2 -2 -0.5 -0.33]",
     "MF1='NB':'trapmf',[-2 -0.5 -0.33]", "[Input1] MF1", "4 parameters"),
    ("mf-inf", SUGENO_FIXTURE, "[-2 -2 -0.5 -0.33]", "[-1e999 -2 -0.5 -0.33]", "[Input1] MF1",
     "finite"),
    ("mf-word", SUGENO_FIXTURE, "[-2 -2 -0.5 -0.33]", "[-Inf -2 -0.5 -0.33]", "[Input1] MF1",
     "numbers"),
    ("num-mfs", SUGENO_FIXTURE, "NumMFs=7", "NumMFs=8", "[Input1] MF8", "none"),
    ("num-mfs-less", SUGENO_FIXTURE, "NumMFs=7", "NumMFs=6", "[Input1] MF7", "NumMFs=6"),
    ("duplicate-mf", SUGENO_FIXTURE, "MF2='NM'", "MF2='NB'", "[Input1] MF1..MF7", "distinct"),
    ("num-rules", SUGENO_FIXTURE, "NumRules=49", "NumRules=48", "[System] NumRules", "49"),
    ("system-line", SUGENO_FIXTURE, "NumRules=49", "NumRules 49", "[System] line {line}",
     "Key=value"),
    ("system-key", SUGENO_FIXTURE, "Version=2.0", "Version=2.0\nColour='red'",
     "[System] Colour", "one of the keys"),
    ("duplicate-key", SUGENO_FIXTURE, "Version=2.0", "Version=2.0\nType='sugeno'",
     "[System] Type", "once"),
    ("no-rules", SUGENO_FIXTURE, "[Rules]", "[Rulez]", "line {line}", "[Rulez]"),
    ("no-section", SUGENO_FIXTURE, "[System]\n", "", "line 1", "[System] section first"),
    ("empty-name", SUGENO_FIXTURE, "Name='k1s'", "Name=''", "[Input1] Name", "non-empty"),
    ("same-names", SUGENO_FIXTURE, "Name='k2sdot'", "Name='k1s'", "[Input2] Name", "distinct"),
    ("sugeno-huge", SUGENO_FIXTURE, "MF1='NB':'constant',[-2]", "MF1='NB':'constant',[-1e308]",
     "[Output1] MF1", "8.9e307"),
    ("mamdani-huge", MAMDANI_FIXTURE, "MF1='NB':'trimf',[-2.4 -2 -1.67]",
     "MF1='NB':'trimf',[-1.7e308 -1.5e308 -1.67]", "[Output1]", "plateau midpoint"),
]


@pytest.mark.parametrize("case", REFUSALS, ids=[c[0] for c in REFUSALS])
def test_refusals_name_the_file_and_the_key(case, tmp_path):
    _, fixture, old, new, key, words = case
    text = fixture.read_text()
    assert old in text
    bad = text.replace(old, new, 1)
    marker = new.splitlines()[0] if new else bad.splitlines()[0]
    line = bad[:bad.index(marker)].count("\n") + 1
    key = key.format(line=line)
    path = tmp_path / "bad.fis"
    path.write_text(bad)
    with pytest.raises(InputError) as info:
        read_fis(path)
    err = info.value
    assert err.source == str(path) and err.key == key
    assert str(path) in str(err) and f"'{key}'" in str(err)
    assert words in f"{err.expected} | {err.found}"


def test_refusal_from_a_string_names_its_source():
    with pytest.raises(InputError, match=r"^my-unit: key '\[System\] Type'"):
        from_fis(SUGENO_FIXTURE.read_text().replace("sugeno", "tsk"), "my-unit")
    with pytest.raises(InputError, match=r"expected a \[Rules\] section, found none"):
        from_fis(SUGENO_FIXTURE.read_text().split("[Rules]")[0])


def _sparse(fallback: float, centroid: bool = False, points: int = 1001) -> FuzzySystem:
    terms = TermSet.from_triangles(("A", "B"), ((0, 1, 2), (3, 4, 5)), universe=(0, 5))
    out = TermSet.from_triangles(("Y",), ((0, 1, 2),))
    return FuzzySystem(terms, terms, out, (("Y", "Y"), ("Y", "Y")), fallback=fallback,
                       defuzzifier=Defuzzifier.CENTROID if centroid else
                       Defuzzifier.WEIGHTED_CENTRE, centroid_points=points)


def test_export_refuses_a_fallback_matlab_would_not_return():
    # the inputs have a gap (2, 3) where no rule fires: MATLAB returns the midpoint 1 there
    with pytest.raises(InputError) as info:
        to_fis(_sparse(-7.0))
    assert info.value.key == "fallback" and "midpoint" in info.value.expected
    assert info.value.found == "-7.0"
    ok = from_fis(to_fis(_sparse(1.0)))                   # the midpoint of (0, 2): allowed
    assert ok(2.5, 2.5) == 1.0 == _sparse(1.0)(2.5, 2.5)
    # a partition with one empty cell can reach the fallback too
    table = [list(r) for r in TABLE1]
    table[3][3] = None
    with pytest.raises(InputError, match="fallback"):
        to_fis(FuzzySystem(*(main_unit().input1,) * 2, main_unit().output, table, fallback=1.0))


def test_export_centroid_needs_every_output_term_sampled():
    """A centroid whose fired output term lies between two samples has no area: afsmc returns
    its fallback, MATLAB the midpoint; so that fallback is refused, even on partitions."""
    part = TermSet.from_breakpoints(("N", "P"), (0, 0, 1, 1))
    narrow = TermSet.from_triangles(("Y",), ((0.1, 0.2, 0.3),), universe=(0, 1))
    fis = FuzzySystem(part, part, narrow, [["Y", "Y"], ["Y", "Y"]],
                      defuzzifier=Defuzzifier.CENTROID, fallback=0.0, centroid_points=3)
    assert fis(0.5, 0.5) == 0.0                       # rules fire, yet no area on 3 samples
    with pytest.raises(InputError, match="fallback"):
        to_fis(fis)
    wide = FuzzySystem(part, part, narrow, [["Y", "Y"], ["Y", "Y"]],
                       defuzzifier=Defuzzifier.CENTROID, fallback=0.0, centroid_points=11)
    assert "centroid" in to_fis(wide)


@pytest.mark.parametrize("names, key", [
    (dict(input_names=("it's", "b")), "input_names[0]"),
    (dict(output_name=""), "output_name"),
    (dict(name="a\nb"), "name"),
    (dict(input_names=("a",)), "input_names"),
    (dict(input_names=("a", "b"), output_name="a"), "input_names, output_name"),
])
def test_export_refuses_names_matlab_cannot_read(names, key):
    with pytest.raises(InputError) as info:
        to_fis(UNITS["main"], **names)
    assert info.value.key == key and info.value.source == "<argument>"


def test_export_refuses_term_names_with_quotes():
    unit = UNITS["main"]
    terms = TermSet(("N'", "P"), unit.input1.mf[:2], unit.input1.universe)
    with pytest.raises(InputError) as info:
        to_fis(FuzzySystem(terms, unit.input2, unit.output, [TABLE1[0], TABLE1[1]]))
    assert info.value.key == "input1.names[0]"
    with pytest.raises(InputError) as info:
        to_fis("not a system")
    assert info.value.key == "system"


# ----------------------------------------------------------------------------------- paths

def test_write_then_read_through_paths(tmp_path):
    path = write_fis(UNITS["aux"], tmp_path / "aux.fis", name="aux", output_name="a3")
    assert path == tmp_path / "aux.fis" and path.read_text().startswith("[System]\nName='aux'")
    back = read_fis(path)
    x1, x2 = _grid(UNITS["aux"])
    assert np.array_equal(back(x1, x2), UNITS["aux"](x1, x2))
    assert read_fis(str(path)).rules == UNITS["aux"].rules
    mam = read_fis(write_fis(UNITS["main_min_centroid"], tmp_path / "m.fis"), centroid_points=101)
    assert len(mam.arrays.grid) == 101


def test_path_errors_name_the_path(tmp_path):
    missing = tmp_path / "none.fis"
    with pytest.raises(InputError) as info:
        read_fis(missing)
    assert info.value.source == str(missing) and "readable" in info.value.expected
    with pytest.raises(InputError) as info:
        write_fis(UNITS["main"], tmp_path / "no" / "such" / "x.fis")
    assert info.value.source == str(tmp_path / "no" / "such" / "x.fis")


def test_paper_unit_files():
    files = paper_unit_files()
    assert sorted(files) == ["aux.fis", "main.fis"]
    for name, unit in (("main.fis", UNITS["main"]), ("aux.fis", UNITS["aux"])):
        back = from_fis(files[name], name)
        x1, x2 = _grid(unit)
        assert np.array_equal(back(x1, x2), unit(x1, x2))
    assert fis_names(files["main.fis"]) == FisNames("afsmc_main", ("k1_s", "k2_sdot"),
                                                    "ucr_dot_over_k3")
    assert fis_names(files["aux.fis"]) == FisNames("afsmc_aux", ("a1_s", "a2_sdot"), "a3")
    mamdani = paper_unit_files(main=UNITS["main_min_centroid"])["main.fis"]
    assert "Type='mamdani'" in mamdani


# ------------------------------------------------------------------------------------ docs

DOC_BLOCKS = re.findall(r"```python\n(.*?)```", DOCS.read_text(), flags=re.S)


def test_docs_page_has_an_example():
    assert DOC_BLOCKS


@pytest.mark.parametrize("code", DOC_BLOCKS, ids=[f"block{i}" for i in range(len(DOC_BLOCKS))])
def test_docs_example_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(DOCS), "exec"), {})


@pytest.mark.parametrize("count, key, found", [
    ("999999999", "[Input1] MF8", "none"),   # 9 digits: the first MF line it lacks
    ("1000000000", "[Input1] NumMFs", "1000000000"),   # 1 KB of file asked for 1.8 GB
    ("1" * 5000, "[Input1] NumMFs", "1111"),           # int() of 5,000 digits raised
])
def test_a_huge_count_is_refused_before_anything_of_its_size_is_built(tmp_path, count, key,
                                                                      found):
    """Hardening 2: refused before anything of the count's size is built."""
    text = SUGENO_FIXTURE.read_text().replace("NumMFs=7", f"NumMFs={count}", 1)
    path = tmp_path / "huge.fis"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_fis(path)
    assert info.value.key == key and found in info.value.found


def test_a_huge_rule_index_is_refused_naming_the_rule(tmp_path):
    text = SUGENO_FIXTURE.read_text()
    rules = text.index("[Rules]")
    first = text.index("\n", rules) + 1
    line_end = text.index("\n", first)
    bad = "9" * 5000 + text[first:line_end][text[first:line_end].index(" "):]
    path = tmp_path / "huge_index.fis"
    path.write_text(text[:first] + bad + text[line_end:])
    with pytest.raises(InputError) as info:
        read_fis(path)
    assert "Rules" in info.value.key and "index" in info.value.expected
