"""Rules that no other test pinned (house issue, item 6): each test fails if its rule moves.

- the chattering index's cut-off is 1 Hz (docs/metrics.md);
- the pitch reference clips |v_ref / U| at 0.9;
- the tuning report's paired interval is a two-sided 95 % one (the campaign summary's
  ``paired_interval``, one bootstrap for both);
- an unsettled step is null in the campaign table, not inf (tests/test_campaign.py, beside
  the campaign it needs).
"""
import math

import numpy as np
import pytest
from scipy import stats

from afsmc.analysis.metrics import CHATTER_HZ, chattering_index
from afsmc.campaign.summary import CONFIDENCE, paired_interval
from afsmc.sim.closed_loop import pitch_reference
from afsmc.tune.report import paired_difference


def _sine(f_hz, dt=0.01, T=60.0):
    t = np.arange(0.0, T, dt)
    return np.sin(2 * math.pi * f_hz * t)


def test_the_chattering_cutoff_is_one_hertz():
    assert CHATTER_HZ == 1.0
    # a fin moving at 1.5 Hz chatters, one at 0.5 Hz does not: a 2 Hz cut-off (or 0.4 Hz)
    # would call them otherwise
    assert chattering_index(_sine(1.5), 0.01) == pytest.approx(1.0, abs=1e-6)
    assert chattering_index(_sine(0.5), 0.01) == pytest.approx(0.0, abs=1e-6)
    mix = 0.5 * _sine(0.5) + _sine(1.5)                  # power 0.25 : 1
    assert chattering_index(mix, 0.01) == pytest.approx(1.0 / 1.25, rel=1e-6)


@pytest.mark.parametrize("U", [0.5, 1.5, 2.0])
def test_the_pitch_reference_clips_the_climb_slope_at_nine_tenths(U):
    assert pitch_reference(2.0 * U, U) == -math.asin(0.9)        # dive faster than U
    assert pitch_reference(-2.0 * U, U) == math.asin(0.9)
    assert pitch_reference(0.9 * U, U) == pytest.approx(-math.asin(0.9), abs=1e-15)
    assert pitch_reference(0.5 * U, U) == pytest.approx(-math.asin(0.5), abs=1e-15)
    assert pitch_reference(0.0, U) == 0.0


def test_the_paired_interval_is_two_sided_ninety_five_percent():
    """On paired differences drawn from a normal law the percentile interval of the mean has
    a half-width of z_0.975 sd / sqrt(n) = 1.96 sd / sqrt(n); a 90 % one (the 5 / 95 %
    quantiles) would be 1.645 sd / sqrt(n), 16 % narrower."""
    assert CONFIDENCE == 0.95
    rng = np.random.default_rng(7)
    n = 400
    b = rng.normal(0.0, 1.0, n)
    a = b + rng.normal(0.3, 1.0, n)                        # paired: a - b ~ N(0.3, 1)
    d, lo, hi = paired_interval(a, b, np.mean, np.random.default_rng(1), resamples=4000)
    sd = np.std(a - b, ddof=1)
    assert d == pytest.approx(np.mean(a - b), rel=1e-12)
    half = 0.5 * (hi - lo)
    assert half / (stats.norm.ppf(0.975) * sd / math.sqrt(n)) == pytest.approx(1.0, abs=0.07)
    # the tuning report's paired difference is this interval, with its risk measure
    d2, lo2, hi2 = paired_difference(a, b, "mean", 0.9, seed=3)
    assert d2 == pytest.approx(d, rel=1e-12)
    assert (hi2 - lo2) / (hi - lo) == pytest.approx(1.0, abs=0.1)


def test_the_paired_interval_keeps_the_pairs():
    """With a common component far larger than the difference, only a paired resampling
    gives an interval that excludes 0."""
    rng = np.random.default_rng(11)
    common = rng.normal(0.0, 100.0, 200)
    a, b = common + 1.0 + rng.normal(0, 0.1, 200), common
    _, lo, hi = paired_interval(a, b, np.mean, np.random.default_rng(2))
    assert 0.9 < lo < 1.0 < hi < 1.1


def test_paired_interval_refuses_unpaired_arrays():
    with pytest.raises(ValueError, match="one length"):
        paired_interval(np.ones(3), np.ones(4), np.mean, np.random.default_rng(0))
