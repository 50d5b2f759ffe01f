"""The flat workspace of a run (afsmc.sim.closed_loop.WORK_VECTORS) and the views compiled code
takes of it (afsmc.sim.views.view): each vector where the layout puts it, inside the
workspace, none overlapping another; a compiled view is the slice, shares its memory and is
reference-counted like one."""
from __future__ import annotations

import numpy as np
import pytest

from afsmc.scenario import Scenario
from afsmc.scenario.controller_specs import CONTROLLER_TYPES
from afsmc.jit import njit
from afsmc.sim import closed_loop as cl
from afsmc.sim.views import view


@njit
def _views_of(work, offset, length):
    """Many views made and dropped in a function with numba's reference counting on (a view
    counted wrongly frees ``work`` or leaks), the last one returned."""
    out = view(work, offset, length)
    for _ in range(1000):
        out = view(work, offset, length)
    return out


@njit(_nrt=False)          # as the kernels that call run_views (a part: compiled without it)
def _mark_views(work, n_state):
    """Write each vector's place in closed_loop.Views' fields + 1 into it, through
    run_views; return their lengths."""
    x, meas, scratch, state, info, acc, rstate, sample, nav = cl.run_views(work, n_state)
    nav[:] = 9.0
    x[:] = 1.0
    meas[:] = 2.0
    scratch[:] = 3.0
    state[:] = 4.0
    info[:] = 5.0
    acc[:] = 6.0
    rstate[:] = 7.0
    sample[:] = 8.0
    return (x.shape[0], meas.shape[0], scratch.shape[0], state.shape[0], info.shape[0],
            acc.shape[0], rstate.shape[0], sample.shape[0], nav.shape[0])


@pytest.mark.parametrize("offset,length", [(0, 5), (3, 4), (10, 0), (7, 3)])
def test_a_compiled_view_is_the_slice_and_shares_its_memory(offset, length):
    work = np.arange(10.0)
    v = _views_of(work, offset, length)
    assert v.shape == (length,) and v.flags.c_contiguous
    np.testing.assert_array_equal(v, work[offset:offset + length])
    if length:
        v[0] = -1.0                                   # a view, not a copy
        assert work[offset] == -1.0
    del work
    assert v.shape == (length,) and np.all(np.isfinite(v))     # still holds its data alive


@pytest.mark.parametrize("name", CONTROLLER_TYPES)
def test_the_workspace_holds_every_vector_where_the_layout_says(name):
    ctrl = Scenario.load("paper_case2_afsmc_uncertain").controller_named(name)[0]
    work = cl.workspace(ctrl)
    n_state = ctrl.state_size
    offsets = dict(zip([n for n, _ in cl.WORK_VECTORS], (cl.O_X, cl.O_MEAS, cl.O_INFO,
                                                        cl.O_ACC, cl.O_REF, cl.O_SAMPLE,
                                                        cl.O_K1, cl.O_K2, cl.O_K3, cl.O_K4,
                                                        cl.O_XS, cl.O_PX, cl.O_NAV)))
    starts = np.cumsum([0] + [n for _, n in cl.WORK_VECTORS])
    assert list(offsets.values()) == starts[:-1].tolist() and cl.O_STATE == starts[-1]
    assert work.shape == (cl.O_STATE + n_state + ctrl.scratch_size,)
    lengths = _mark_views(work, n_state)
    sizes = dict(cl.WORK_VECTORS)
    assert lengths == (sizes["x"], sizes["meas"], ctrl.scratch_size, n_state,
                       sizes["info"], sizes["acc"], sizes["rstate"], sizes["sample"],
                       sizes["nav"])
    for code, name_ in enumerate(("x", "meas", None, None, "info", "acc", "rstate", "sample",
                                  "nav"), start=1):
        if name_ is not None:
            o = offsets[name_]
            assert np.all(work[o:o + sizes[name_]] == code), name_
    assert np.all(work[cl.O_STATE:cl.O_STATE + n_state] == 4.0)
    assert np.all(work[cl.O_STATE + n_state:] == 3.0)
    # the RK4 vectors (the scalar kernel's) were not touched by any of the run's views
    assert np.all(work[cl.O_K1:cl.O_NAV] == 0.0)
