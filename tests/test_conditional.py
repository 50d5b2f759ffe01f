"""Where each controller wins (afsmc.campaign.conditional): binned medians, paired winners.

The tables are synthetic campaign tables whose truth is known by construction: controller A is
better than B below Hs = 1.5 m and worse above it, by k |Hs - 1.5|, on top of a case effect
common to both controllers (common random numbers) and a noise of each run.
"""
import warnings

import numpy as np
import pandas as pd
import pytest

from afsmc.campaign.conditional import (NONE_SEPARATED, conditional_2d, conditional_table,
                                        factor_bins, ranked_by_difference, write_conditional)
from afsmc.errors import InputError

HS = "disturbance.waves.Hs"
N = 400


def _table(values: dict, factors: dict, failed=None) -> pd.DataFrame:
    """A campaign table: ``values`` controller -> (N,) metric (NaN: cut short), ``factors``
    name -> (N,) value per case."""
    rows = []
    for c in range(len(next(iter(factors.values())))):
        for name, v in values.items():
            f = bool(failed[name][c]) if failed else not np.isfinite(v[c])
            rows.append(dict(case=c, controller=name, failed=f,
                             status="tracking_lost" if f else "ok",
                             **{k: x[c] for k, x in factors.items()}, IAE=v[c]))
    return pd.DataFrame(rows)


def _crossing(k=1.0, noise=0.3, seed=1):
    """A better below Hs = 1.5 by k (1.5 - Hs), B better above by k (Hs - 1.5). Hs on a
    stratified grid over [0, 3]: the five quantile bins are [0, 0.6), ..., [2.4, 3], the
    middle one centred on the crossing."""
    rng = np.random.default_rng(seed)
    hs = rng.permutation((np.arange(N) + 0.5) / N * 3.0)
    tp = rng.uniform(5.0, 10.0, N)                    # irrelevant factor
    u = rng.gamma(4.0, 0.5, N)                        # the case's own difficulty, shared
    b = 2.0 + u + rng.normal(0.0, noise, N)
    a = 2.0 + u + k * (hs - 1.5) + rng.normal(0.0, noise, N)
    return _table({"A": a, "B": b}, {HS: hs, "Tp": tp}), hs


def _bins(table, factor):
    return table[table["factor"] == factor].drop_duplicates("bin").sort_values("bin")


def test_winner_below_and_above_the_crossing():
    df, _ = _crossing()
    t = conditional_table(df, ["A", "B"], [HS], bins=5, seed=3)
    b = _bins(t, HS)
    # edges at the quantiles of the cases' values (between two grid points, 0.0075 apart)
    assert list(b["low"]) == pytest.approx([0.00375, 0.6, 1.2, 1.8, 2.4], abs=0.004)
    assert list(b["n_cases"]) == [80] * 5
    w = list(b["winner"])
    assert w[0] == w[1] == "A" and w[3] == w[4] == "B"
    # the margins are the truth's: k |Hs - 1.5| averaged over the outer bins is 1.2,
    # over the next ones 0.6 (differences of medians, so within sampling error)
    m = b["margin"].to_numpy()
    assert abs(m[0] - 1.2) < 0.25 and abs(m[4] - 1.2) < 0.25
    assert abs(m[1] - 0.6) < 0.25 and abs(m[3] - 0.6) < 0.25
    assert (b["margin_low"].to_numpy()[[0, 1, 3, 4]] > 0).all()
    assert list(b["rival"])[:2] == ["B", "B"] and list(b["rival"])[3:] == ["A", "A"]
    # the medians per controller follow the construction: A's rises with Hs, B's does not
    a_med = t[(t["factor"] == HS) & (t["controller"] == "A")].sort_values("bin")["median"]
    assert np.all(np.diff(a_med.to_numpy()) > 0)
    assert (t["median_low"] <= t["median"]).all() and (t["median"] <= t["median_high"]).all()


def test_none_separated_where_the_controllers_are_the_same():
    # no difference at all within 0.3 of the crossing (the middle bin), A = B there run for
    # run: the paired difference is 0 in every resample, so that bin cannot be separated
    rng = np.random.default_rng(2)
    hs = rng.permutation((np.arange(N) + 0.5) / N * 3.0)
    b = 2.0 + rng.gamma(4.0, 0.5, N)
    shift = np.sign(hs - 1.5) * np.maximum(np.abs(hs - 1.5) - 0.3, 0.0)
    a = b + shift
    t = conditional_table(_table({"A": a, "B": b}, {HS: hs}), ["A", "B"], [HS], seed=0)
    w = list(_bins(t, HS)["winner"])
    assert w == ["A", "A", NONE_SEPARATED, "B", "B"]
    mid = _bins(t, HS).iloc[2]
    assert mid["margin"] == 0.0 and mid["margin_low"] == 0.0 == mid["margin_high"]


def test_pairing_separates_what_marginal_intervals_cannot():
    # B = A + 0.05 on every case, cases spread over 1..10: the medians' marginal intervals
    # overlap widely, the paired difference is exactly 0.05
    rng = np.random.default_rng(4)
    a = rng.uniform(1.0, 10.0, N)
    df = _table({"A": a, "B": a + 0.05}, {"x": rng.uniform(size=N)})
    t = conditional_table(df, ["A", "B"], ["x"], bins=2, seed=0)
    for _, r in _bins(t, "x").iterrows():
        ra = t[(t["bin"] == r["bin"]) & (t["controller"] == "A")].iloc[0]
        rb = t[(t["bin"] == r["bin"]) & (t["controller"] == "B")].iloc[0]
        assert ra["median_high"] > rb["median_low"]          # the marginals overlap
        assert r["winner"] == "A"
        assert r["margin"] == pytest.approx(0.05)
        assert r["margin_low"] == pytest.approx(0.05)


def test_the_winner_is_judged_on_the_paired_differences_not_on_the_medians():
    """B is better than A on most cases by a little and far worse on a few: the median of
    B's values is above A's, but B wins case by case (median of B - A < 0): the winner must
    be B, the margin the median paired difference (a marginal test of the medians would
    name A, or no one)."""
    rng = np.random.default_rng(8)
    a = rng.uniform(1.0, 10.0, N)
    b = a - 0.1                                 # better on 70 % of the cases ...
    worse = rng.uniform(size=N) < 0.3
    b[worse] = a[worse] + 5.0                   # ... far worse on the others
    assert np.median(b) > np.median(a)          # the medians favour A
    df = _table({"A": a, "B": b}, {"x": rng.uniform(size=N)})
    t = conditional_table(df, ["A", "B"], ["x"], bins=2, seed=0)
    for _, r in _bins(t, "x").iterrows():
        assert r["winner"] == "B"
        assert r["margin"] == pytest.approx(0.1, abs=1e-9)  # median of A - B, B's advantage


def test_identical_controllers_no_winner_anywhere():
    # by construction: both controllers give the same value on every case (only the case
    # differs), so every paired difference is 0 in every resample
    rng = np.random.default_rng(5)
    v = rng.lognormal(1.0, 0.8, N)
    df = _table({"A": v, "B": v.copy(), "C": v.copy()},
                {"x": rng.uniform(size=N), "y": rng.normal(size=N)})
    t = conditional_table(df, ["A", "B", "C"], ["x", "y"], seed=0)
    assert (t["winner"] == NONE_SEPARATED).all()
    t2 = conditional_2d(df, ["A", "B", "C"], "x", "y", seed=0)
    assert (t2["winner"] == NONE_SEPARATED).all()


def test_pure_noise_false_winners_are_rare():
    # three controllers that differ by independent noise only (no factor matters). Each bin's
    # claim "the leader beats both others" is at 95 %, so each bin is a false winner with
    # probability at most about 5 %: over 15 bins about 0.75 are expected and 4 or more has
    # probability about 0.5 % (binomial 15, 0.05). The seed is fixed, so the count is
    # deterministic; the bound is what holds for any seed with high probability.
    rng = np.random.default_rng(6)
    u = rng.gamma(4.0, 0.5, N)
    vals = {c: u + rng.normal(0.0, 0.3, N) for c in "ABC"}
    df = _table(vals, {f: rng.uniform(size=N) for f in ("x", "y", "z")})
    t = conditional_table(df, list("ABC"), ["x", "y", "z"], seed=0)
    b = t.drop_duplicates(["factor", "bin"])
    assert len(b) == 15
    assert (b["winner"] != NONE_SEPARATED).sum() <= 3


def test_higher_is_better_direction():
    rng = np.random.default_rng(7)
    u = rng.uniform(1.0, 3.0, N)
    a = u + 0.5 + rng.normal(0.0, 0.05, N)            # A's values are larger
    df = _table({"A": a, "B": u}, {"x": rng.uniform(size=N)})
    df["min_depth"] = df["IAE"]
    low = conditional_table(df, ["A", "B"], ["x"], metric="IAE", bins=3)
    high = conditional_table(df, ["A", "B"], ["x"], metric="min_depth", bins=3)
    assert set(low["winner"]) == {"B"} and set(high["winner"]) == {"A"}
    assert (high["margin"] > 0).all() and (high["margin_low"] > 0).all()
    # the medians are reported as they are, not negated
    pd.testing.assert_series_equal(low["median"], high["median"])


def test_choice_factor_uses_its_values():
    rng = np.random.default_rng(8)
    comp = rng.choice([1, 3, 8], N)
    a = rng.uniform(1.0, 2.0, N)
    df = _table({"A": a, "B": a + 0.1 * comp}, {"disturbance.waves.components": comp})
    t = conditional_table(df, ["A", "B"], ["disturbance.waves.components"], bins=5)
    b = _bins(t, "disturbance.waves.components")
    assert b["discrete"].all()
    assert list(b["low"]) == [1.0, 3.0, 8.0] and list(b["high"]) == [1.0, 3.0, 8.0]
    counts = pd.Series(comp).value_counts().sort_index()
    assert list(b["n_cases"]) == list(counts)
    assert (b["winner"] == "A").all()


def test_factor_bins_quantiles_and_ties():
    x = np.arange(100.0)
    index, edges, discrete = factor_bins(x, 4)
    assert not discrete and len(edges) == 4 and np.bincount(index).tolist() == [25] * 4
    assert edges[0][0] == 0.0 and edges[-1][1] == 99.0
    # a factor mostly at one value: tied quantiles merge
    y = np.r_[np.zeros(80), np.linspace(1.0, 2.0, 20)]
    index, edges, _ = factor_bins(y, 5)
    assert len(edges) < 5 and index.min() == 0 and index.max() == len(edges) - 1
    index, _, _ = factor_bins(np.array([1.0, np.nan, 2.0]), 2)
    assert index[1] == -1


def test_failures_and_cut_short_runs():
    rng = np.random.default_rng(9)
    a = rng.uniform(1.0, 2.0, N)
    b = a + 0.5
    a[:40] = np.nan                                   # cut short: no metric, failed
    df = _table({"A": a, "B": b}, {"x": np.arange(N, dtype=float)})
    t = conditional_table(df, ["A", "B"], ["x"], bins=4)
    r0 = t[(t["bin"] == 0) & (t["controller"] == "A")].iloc[0]
    assert r0["n"] == 100 and r0["n_flown"] == 60 and r0["failure_rate"] == 0.4
    assert 0.0 < r0["failure_low"] < 0.4 < r0["failure_high"] < 1.0
    assert r0["n_paired"] == 60 and r0["winner"] == "A"
    rb = t[(t["bin"] == 0) & (t["controller"] == "B")].iloc[0]
    assert rb["failure_rate"] == 0.0 and rb["failure_low"] == 0.0


def test_deterministic_and_independent_of_row_order():
    df, _ = _crossing(seed=11)
    t1 = conditional_table(df, ["A", "B"], [HS, "Tp"], seed=5)
    t2 = conditional_table(df.sample(frac=1.0, random_state=3), ["A", "B"], [HS, "Tp"],
                           seed=5)
    pd.testing.assert_frame_equal(t1, t2)
    # a factor's numbers do not depend on the other factors asked for
    t3 = conditional_table(df, ["A", "B"], ["Tp"], seed=5)
    pd.testing.assert_frame_equal(t1[t1["factor"] == "Tp"].reset_index(drop=True), t3)
    s1 = conditional_2d(df, ["A", "B"], HS, "Tp", seed=5)
    s2 = conditional_2d(df.iloc[::-1], ["A", "B"], HS, "Tp", seed=5)
    pd.testing.assert_frame_equal(s1, s2)


def test_2d_winner_cells():
    df, _ = _crossing(seed=12)
    t = conditional_2d(df, ["A", "B"], HS, "Tp", bins=4)
    cells = t.drop_duplicates(["bin", "bin_y"])
    assert len(cells) == 16 and cells["n_cases"].sum() == N
    assert (cells[cells["bin"] == 0]["winner"] == "A").all()
    assert (cells[cells["bin"] == 3]["winner"] == "B").all()
    assert [f for f, _ in ranked_by_difference(df, ["A", "B"], ["Tp", HS])] == [HS, "Tp"]


@pytest.mark.filterwarnings("error")
def test_write_conditional_round_trip(tmp_path):
    df, _ = _crossing(seed=13)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        section, files = write_conditional(df, ["A", "B"], [HS, "Tp"], tmp_path, seed=2,
                                           title="synthetic")
    assert [p.name for p in files] == ["conditional.parquet", "conditional.png",
                                       "winner_map.png"]
    assert all(p.stat().st_size > 0 for p in files)
    assert not list(tmp_path.glob(".*tmp*"))
    data = pd.read_parquet(files[0])
    one = data[data["kind"] == "1d"].reset_index(drop=True)
    t = conditional_table(df, ["A", "B"], [HS, "Tp"], seed=2)
    pd.testing.assert_frame_equal(one[t.columns], t, check_dtype=False)
    two = data[data["kind"] == "2d"]
    assert set(two["factor"]) == {HS} and set(two["factor_y"]) == {"Tp"}
    assert one["factor_y"].isna().all()
    assert section.startswith("## Where each controller wins")
    assert f"### `{HS}`" in section and f"### `{HS}` x `Tp`" in section
    first = next(line for line in section.splitlines() if line.startswith("| [0.00375,"))
    assert "| 80 | **A** | A - B: " in first


@pytest.mark.filterwarnings("error")
def test_figures_without_any_winner_or_run(tmp_path):
    # nothing flew under B, every bin "none separated": still no warning, no empty legend
    rng = np.random.default_rng(14)
    df = _table({"A": rng.uniform(size=N), "B": np.full(N, np.nan)},
                {"x": rng.uniform(size=N), "y": rng.uniform(size=N)})
    section, files = write_conditional(df, ["A", "B"], ["x", "y"], tmp_path, seed=0,
                                       pairs=[("x", "y")])
    assert len(files) == 3 and "none separated" in section
    assert "too few to compare" in section and "fewer than 10 paired cases" in section
    assert "**" not in section                         # no winner anywhere


def test_unknown_names_are_refused():
    df, _ = _crossing()
    with pytest.raises(InputError, match="'nope'"):
        conditional_table(df, ["A", "B"], ["nope"])
    with pytest.raises(InputError, match="'XYZ'"):
        conditional_table(df, ["A", "B"], [HS], metric="XYZ")
    with pytest.raises(InputError, match="'pidd'"):
        conditional_table(df, ["A", "pidd"], [HS])
    with pytest.raises(InputError, match="two different factors"):
        conditional_2d(df, ["A", "B"], HS, HS)
    with pytest.raises(InputError, match="bins"):
        conditional_table(df, ["A", "B"], [HS], bins=0)
