"""Paired comparisons (afsmc.campaign.paired): Holm on a textbook family, a small table worked
by hand, a known shift that is separated and pure noise that is not, the direction of
min_depth, McNemar on a hand-made table, determinism and order, strict CSV, bad arguments."""
from __future__ import annotations

import csv
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from afsmc.campaign.columns import METRIC_NAMES
from afsmc.campaign.paired import (MIN_PAIRS, best_by_metric, holm, mcnemar_exact,
                                   paired_markdown, paired_rows, verdict, write_paired_csv)
from afsmc.errors import InputError


def _table(values: dict, failed: dict | None = None, metric: str = "IAE") -> pd.DataFrame:
    """A campaign table: controller -> one value per case (NaN: did not fly to the end)."""
    recs = []
    for c, xs in values.items():
        for i, x in enumerate(xs):
            f = bool(failed[c][i]) if failed else False
            recs.append({"case": i, "controller": c, "failed": f, metric: x})
    return pd.DataFrame(recs)


def _row(rows, metric, a, b):
    (r,) = [r for r in rows if r["metric"] == metric and r["a"] == a and r["b"] == b]
    return r


# -- Holm --------------------------------------------------------------------------------
def test_holm_on_a_textbook_family():
    # sorted 0.005, 0.01, 0.03, 0.04 -> 4 x 0.005, 3 x 0.01, 2 x 0.03, max(0.06, 1 x 0.04)
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02],
                               rtol=1e-12)
    # NaN is not tested: out of the family (m = 2), and stays NaN
    got = holm([0.01, math.nan, 0.04])
    assert math.isnan(got[1])
    np.testing.assert_allclose(got[[0, 2]], [0.02, 0.04], rtol=1e-12)
    assert holm([0.6, 0.7])[1] == 1.0                    # capped at 1
    assert np.isnan(holm([math.nan])).all() and len(holm([])) == 0


# -- a table worked by hand --------------------------------------------------------------
D = np.array([-0.5, -0.4, -0.3, -0.2, -0.1, 0.0, 0.0, 0.15, -0.25, -0.35, -0.45, -0.55])


def test_a_small_table_worked_by_hand():
    """12 cases both flew (a 13th A did not), A - B = D: 9 wins of A, 2 ties, 1 loss; median
    of D = (-0.3 - 0.25) / 2; on the 10 untied cases the ranks of |d| are 1..10 and the only
    positive d (0.15) has rank 2, so W+ = 2 and the exact two-sided p = 2 P(W+ <= 2) =
    2 x 3 / 2^10 (the subsets {}, {1}, {2})."""
    b = 1.0 + 0.1 * np.arange(13)
    a = np.concatenate([b[:12] + D, [math.nan]])
    rows = paired_rows(_table({"A": a, "B": b}), ["A", "B"], metrics=["IAE"], seed=5)
    r = _row(rows, "IAE", "A", "B")
    assert (r["n"], r["wins"], r["ties"], r["losses"]) == (12, 9, 2, 1)
    assert r["difference"] == pytest.approx(-0.275, abs=1e-12)
    assert r["mean_difference"] == pytest.approx(D.mean(), abs=1e-12)
    assert r["p"] == pytest.approx(6 / 1024, rel=1e-9)
    assert r["p"] == pytest.approx(stats.wilcoxon(D[D != 0]).pvalue, rel=1e-9)
    assert r["p_holm"] == r["p"]                          # a family of one
    assert r["test"] == "wilcoxon" and r["better"] == "lower"
    assert r["ci_low"] <= r["difference"] <= r["ci_high"] < 0.0
    assert D.min() <= r["ci_low"] and r["ci_high"] <= D.max()


def test_steady_state_error_is_compared_by_magnitude():
    b = np.full(12, 0.2)
    a = np.array([-0.1] * 11 + [0.3])                  # |a| < |b| on 11 cases, a < b on all
    r = _row(paired_rows(_table({"A": a, "B": b}, metric="steady_state_error"), ["A", "B"],
                         metrics=["steady_state_error"]), "steady_state_error", "A", "B")
    assert (r["wins"], r["losses"]) == (11, 1)
    assert r["difference"] == pytest.approx(-0.1)


def test_higher_is_better_for_min_depth():
    """The same differences as the hand table, for min_depth: there A is higher on 9 cases,
    which are now its losses (less depth margin) - and the verdict flips with the sign."""
    b = 5.0 + np.arange(12.0)
    rows = paired_rows(_table({"A": b + D, "B": b}, metric="min_depth"), ["A", "B"],
                       metrics=["min_depth"])
    r = _row(rows, "min_depth", "A", "B")
    assert r["better"] == "higher"
    assert (r["wins"], r["ties"], r["losses"]) == (1, 2, 9)
    shift = paired_rows(_table({"A": b - 1.0 + 1e-3 * np.sin(np.arange(12.0)), "B": b},
                               metric="min_depth"), ["A", "B"], metrics=["min_depth"])
    assert best_by_metric(shift, ["A", "B"])["min_depth"] == "B"   # B stays deeper: better


def test_too_few_pairs_are_not_tested():
    b = np.arange(1.0, 10.0)
    rows = paired_rows(_table({"A": b - 1.0, "B": b}), ["A", "B"], metrics=["IAE"])
    r = _row(rows, "IAE", "A", "B")
    assert r["n"] == MIN_PAIRS - 1 and r["test"] == ""
    assert math.isnan(r["p"]) and math.isnan(r["p_holm"]) and math.isnan(r["ci_low"])
    assert best_by_metric(rows, ["A", "B"])["IAE"] is None   # 9 wins of 9: still not tested
    # all ties: no test either, however many cases
    r = _row(paired_rows(_table({"A": np.ones(50), "B": np.ones(50)}), ["A", "B"],
                         metrics=["IAE"]), "IAE", "A", "B")
    assert r["ties"] == 50 and math.isnan(r["p"])


# -- a known shift, and noise ------------------------------------------------------------
def _shifted(shift: float, n: int = 200, seed: int = 0, names=("A", "B")):
    """IAE of each case: a common case effect (lognormal) + the controller's shift + its own
    noise; the first name gets -shift."""
    rng = np.random.default_rng(seed)
    case = rng.lognormal(0.0, 0.5, n)
    vals = {c: case + (-shift if i == 0 else 0.0) + rng.normal(0.0, 0.2, n)
            for i, c in enumerate(names)}
    return _table(vals)


def test_a_known_shift_is_separated_and_named_best():
    rows = paired_rows(_shifted(0.3), ["A", "B"], metrics=["IAE"], seed=1)
    r = _row(rows, "IAE", "A", "B")
    assert r["ci_low"] < -0.3 < r["ci_high"] < 0.0        # the interval covers the shift
    assert r["p_holm"] < 1e-6 and verdict(r) == "A"
    best = best_by_metric(rows, ["A", "B"])
    assert best["IAE"] == "A" and best["failed"] is None  # nobody failed: no test
    md = paired_markdown(rows, best)
    assert md.startswith("## Paired comparisons") and "| IAE | A |" in md
    assert "Holm" in md and "every pair of controllers" in md


def test_noise_alone_is_not_separated():
    """Three controllers that differ by noise only, on 30 tables: a best is marked in no more
    tables than the family-wise level allows (5 % of 30; at most 4 is P > 0.98 for an
    honest 5 % test), and on the first table none is."""
    names = ["A", "B", "C"]
    marked = 0
    for k in range(30):
        rows = paired_rows(_shifted(0.0, seed=100 + k, names=names), names, metrics=["IAE"],
                           seed=k, resamples=400)
        best = best_by_metric(rows, names)
        if k == 0:
            assert best["IAE"] is None
            assert "none: no controller is separated" in paired_markdown(rows, best)
        marked += best["IAE"] is not None
    assert marked <= 4


# -- failures ----------------------------------------------------------------------------
def test_mcnemar_on_a_hand_made_table():
    """30 cases: only A failed on 2, only B on 9, both on 1. Exact McNemar: 2 P(X <= 2),
    X ~ Bin(11, 1/2) = 2 (1 + 11 + 55) / 2^11. C fails exactly where A does: A - C has no
    discordant case (not tested), so the family holds 2 tests: Holm doubles each."""
    fa = np.zeros(30, bool)
    fb = np.zeros(30, bool)
    fa[[0, 1, 2]] = True                                   # case 2: both
    fb[[2] + list(range(3, 12))] = True
    values = {c: np.ones(30) for c in "ABC"}
    df = _table(values, failed={"A": fa, "B": fb, "C": fa.copy()})
    rows = paired_rows(df, ["A", "B", "C"], metrics=["IAE"])
    r = _row(rows, "failed", "A", "B")
    p = 2 * (1 + 11 + 55) / 2 ** 11
    assert mcnemar_exact(2, 9) == pytest.approx(p, rel=1e-12)
    assert (r["losses"], r["wins"], r["both_failed"], r["ties"]) == (2, 9, 1, 19)
    assert r["p"] == pytest.approx(p, rel=1e-12) and r["test"] == "mcnemar_exact"
    assert r["p_holm"] == pytest.approx(2 * p, rel=1e-12)
    assert r["difference"] == pytest.approx((3 - 10) / 30)
    ac = _row(rows, "failed", "A", "C")
    assert math.isnan(ac["p"]) and ac["test"] == "" and ac["wins"] == ac["losses"] == 0
    assert _row(rows, "failed", "B", "C")["p_holm"] == pytest.approx(2 * p, rel=1e-12)
    assert best_by_metric(rows, ["A", "B", "C"])["failed"] is None   # 0.13: not separated


def test_many_more_failures_are_separated():
    n = 200
    fa = np.zeros(n, bool)
    fb = np.zeros(n, bool)
    fb[:40] = True
    fa[[0, 50]] = True
    rows = paired_rows(_table({"A": np.ones(n), "B": np.ones(n)},
                              failed={"A": fa, "B": fb}), ["A", "B"], metrics=["IAE"])
    r = _row(rows, "failed", "A", "B")
    assert (r["losses"], r["wins"]) == (1, 39)
    assert best_by_metric(rows, ["A", "B"])["failed"] == "A"


# -- determinism, order, reference -------------------------------------------------------
def _three():
    rng = np.random.default_rng(7)
    n = 60
    case = rng.lognormal(0.0, 0.5, n)
    recs = []
    for c, s in (("A", -0.2), ("B", 0.0), ("C", 0.05)):
        iae = case + s + rng.normal(0.0, 0.2, n)
        ise = iae ** 2
        iae[rng.integers(0, n, 3)] = np.nan
        fail = rng.random(n) < 0.2
        for i in range(n):
            recs.append({"case": i, "controller": c, "failed": bool(fail[i]), "IAE": iae[i],
                         "ISE": ise[i], "min_depth": -iae[i]})
    return pd.DataFrame(recs)


def _key(rows):
    out = {}
    for r in rows:
        out[(r["metric"], r["a"], r["b"])] = r
    return out


def test_rows_are_deterministic_and_independent_of_order():
    df = _three()
    one = paired_rows(df, ["A", "B", "C"], seed=3)
    assert one == paired_rows(df, ["A", "B", "C"], seed=3)
    assert [r["metric"] for r in one[::3]] == [m for m in METRIC_NAMES
                                                if m in ("IAE", "ISE", "min_depth")] + \
        ["failed"]
    shuffled = _key(paired_rows(df.sample(frac=1.0, random_state=1), ["C", "A", "B"],
                                seed=3))
    for (m, a, b), r in _key(one).items():
        s = shuffled.get((m, a, b)) or shuffled[(m, b, a)]
        if (s["a"], s["b"]) == (a, b):
            assert s == r
        else:                                   # the other orientation: exactly negated
            assert (s["difference"], s["ci_low"], s["ci_high"]) == \
                (-r["difference"], -r["ci_high"], -r["ci_low"])
            assert (s["wins"], s["losses"], s["p"], s["p_holm"]) == \
                (r["losses"], r["wins"], r["p"], r["p_holm"])
    # one metric alone: the same row as among the others (its own random stream)
    alone = _key(paired_rows(df, ["A", "B", "C"], metrics=["ISE"], seed=3))
    assert alone[("ISE", "A", "B")] == _key(one)[("ISE", "A", "B")]
    other = _key(paired_rows(df, ["A", "B", "C"], metrics=["ISE"], seed=4))
    assert other[("ISE", "A", "B")]["ci_low"] != alone[("ISE", "A", "B")]["ci_low"]


def test_against_a_reference():
    df = _three()
    rows = paired_rows(df, ["A", "B", "C"], metrics=["IAE"], reference="B")
    assert [(r["a"], r["b"]) for r in rows if r["metric"] == "IAE"] == [("A", "B"),
                                                                         ("C", "B")]
    ps = [r["p"] for r in rows if r["metric"] == "IAE"]
    np.testing.assert_allclose([r["p_holm"] for r in rows if r["metric"] == "IAE"],
                               holm(ps))
    assert all(r["reference"] == "B" for r in rows)
    # A and C are never compared: no controller can be separated from every other
    assert best_by_metric(rows, ["A", "B", "C"])["IAE"] is None
    assert "each controller against B" in paired_markdown(rows, best_by_metric(rows, "ABC"))


# -- CSV and Markdown --------------------------------------------------------------------
def test_paired_csv_is_strict(tmp_path):
    df = _three()
    b = np.arange(1.0, 10.0)
    small = paired_rows(_table({"A": b - 1.0, "B": b}), ["A", "B"], metrics=["IAE"])
    rows = paired_rows(df, ["A", "B", "C"], seed=3) + small
    path = write_paired_csv(rows, tmp_path / "paired.csv")
    text = path.read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    got = list(csv.DictReader(open(path)))
    assert len(got) == len(rows)
    numeric = ("n", "difference", "ci_low", "ci_high", "mean_difference", "wins", "ties",
               "losses", "both_failed", "p", "p_holm")
    for r, g in zip(rows, got):
        for k in numeric:
            if g[k] == "":
                assert r[k] is None or math.isnan(r[k]), k
            else:
                assert math.isfinite(float(g[k])) and float(g[k]) == pytest.approx(r[k],
                                                                                  rel=1e-11)
    assert got[-1]["p"] == "" and got[-1]["test"] == ""


# -- bad arguments -----------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, text", [
    ({"controllers": ["A", "Z"]}, "'Z'"),
    ({"controllers": ["A"]}, "at least two"),
    ({"controllers": ["A", "B"], "metrics": ["IEA"]}, "'IEA'"),
    ({"controllers": ["A", "B"], "metrics": ["ISE_w"]}, "'ISE_w'"),   # not in this table
    ({"controllers": ["A", "B"], "reference": "C"}, "'C'"),
])
def test_bad_arguments_are_named(kwargs, text):
    df = _table({"A": np.ones(12), "B": np.ones(12)})
    with pytest.raises(InputError, match=text):
        paired_rows(df, **kwargs)


def test_a_case_twice_and_bad_best_arguments_are_refused():
    df = _table({"A": np.ones(12), "B": np.ones(12)})
    with pytest.raises(InputError, match="case 0 twice under A"):
        paired_rows(pd.concat([df, df.iloc[:1]]), ["A", "B"])
    rows = paired_rows(df, ["A", "B"], metrics=["IAE"])
    with pytest.raises(InputError, match="'Q'"):
        best_by_metric(rows, ["A", "Q"])
    with pytest.raises(InputError, match="alpha"):
        best_by_metric(rows, ["A", "B"], alpha=1.5)
