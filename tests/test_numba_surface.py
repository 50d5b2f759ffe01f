"""numba's internals behind one module (afsmc.jit): a degraded mode fails the suite.

A numba release that moves an internal the package relies on (afsmc.jit.INTERNALS) leaves it
running without its disk cache, with reference counting in the kernel (about 4x slower) or
without vectorised lanes, with one line on stderr. That line is easy to miss in a green
suite, so this test makes the suite red instead. CI runs this file once more on the newest
numba release (.ci/run).
"""
import numpy as np
import pytest

from afsmc import jit


def test_no_degraded_mode_after_a_lockstep_batch():
    from afsmc.scenario import Scenario
    from afsmc.sim import simulate
    from afsmc.sim.lockstep import run_lanes
    sc = Scenario.load("paper_case2_afsmc_uncertain")
    x0 = np.tile(sc.initial_state(), (8, 1))
    res = simulate(sc.plant(), sc.controller(), x0, 0.0, sc.uncertainty(), t_end=0.5,
                   window=(0.0, None), log=False, workers=1)
    assert all(res.ok)
    assert jit.degraded() == {}, jit.degraded()
    assert jit.missing_internals() == {}
    assert jit.CACHE_DIR is not None
    assert jit.is_vectorised(run_lanes) and jit.nrt_option_supported()


def test_a_missing_internal_is_a_degraded_mode(monkeypatch):
    from numba.core import codegen
    monkeypatch.delattr(codegen.CPUCodegen, "_pass_builder")
    assert "SLP switch" in jit.missing_internals()
    assert jit.degraded()["vectorised lanes"].endswith("_pass_builder")
    assert not jit.slp_option_supported()


def test_a_recorded_degradation_is_reported_and_said(monkeypatch, capsys):
    monkeypatch.setattr(jit, "_degraded", {})
    jit.degrade("disk cache", "test: no cache for this test")
    assert jit.degraded() == {"disk cache": "test: no cache for this test"}
    assert "afsmc: test: no cache for this test" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown feature"):
        jit.degrade("speed", "no such feature")


def test_every_internal_costs_a_named_feature():
    assert set(jit.DEGRADED_FEATURE_OF) == set(jit.INTERNALS)
    assert set(jit.DEGRADED_FEATURE_OF.values()) <= set(jit.DEGRADED_FEATURES)
