"""Golden results (do-mpc's way): the shipped scenarios, every controller on one of them and
lockstep batches give the numbers in ``tests/data/golden/results.json``, to the bit, and the
logged runs of the shipped scenarios the same logs (``tests/golden.py`` says how they are made
and when the file may be regenerated)."""
import json
import math

import pytest

import golden

EXPECTED = json.loads(golden.GOLDEN.read_text())


@pytest.fixture(scope="module")
def actual():
    return golden.compute()


def _close(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):        # inf, -inf, nan: exactly
        return a == b
    return math.isclose(a, b, rel_tol=golden.RTOL, abs_tol=golden.ATOL)


@pytest.mark.parametrize("name", sorted(EXPECTED["logs"]))
def test_golden_logs(actual, name):
    assert actual["logs"][name] == EXPECTED["logs"][name]


@pytest.mark.parametrize("group,name", [(g, n) for g in sorted(EXPECTED) if g != "logs"
                                        for n in sorted(EXPECTED[g])])
def test_golden(actual, group, name):
    want, got = EXPECTED[group][name], actual[group][name]
    assert got["status"] == want["status"]
    assert all(map(_close, got["t_diverged"], want["t_diverged"]))
    assert sorted(got["metrics"]) == sorted(want["metrics"])
    moved = {k: (w, g) for k, v in want["metrics"].items()
             for w, g in zip(v, got["metrics"][k]) if not _close(g, w)}
    assert not moved, f"{group}/{name}: metrics moved (golden, now): {moved}"


def test_golden_covers_every_shipped_scenario():
    from afsmc.scenario import shipped_scenarios
    assert sorted(EXPECTED["scenarios"]) == sorted(shipped_scenarios())


def test_a_moved_number_is_caught():
    """The comparison itself: exact, so one ulp is a change."""
    v = 0.1234
    assert _close(v, 0.1234) and _close("inf", "inf")
    assert not _close(v, math.nextafter(v, 1.0))
    assert not _close("inf", 1e308)
