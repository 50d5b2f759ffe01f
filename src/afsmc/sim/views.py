"""Vectors at fixed places of a flat workspace, as arrays whose start, length and stride
compiled code knows.

A run's vectors (its plant state, measurements, controller state, metric accumulators...)
live in one flat workspace (:func:`afsmc.sim.closed_loop.workspace`) at offsets fixed by a
layout (``closed_loop.WORK_VECTORS``). numba's slice ``work[a:a + n]`` clips a and a + n
against the workspace's run-time length and takes the data pointer from its run-time stride,
so every vector of a run is a pointer and a length of its own that compiled code has to
keep or recompute. :func:`view` makes the same vector from the workspace's start, the offset
and the length alone: where the caller's offset and length are constants, each vector is the
workspace's pointer plus a constant, and one register reaches all of them (BENCHMARKS.md,
"Eighth pass": the lockstep kernel then picks a lane's vectors without a per-lane tuple).

:func:`view` does not check that ``offset + length`` lies within ``work``: the workspace is
sized from the same layout (tested). Like numba's own slices, a view counts a reference to
the workspace only where it is compiled with reference counting: one made in a kernel part
(compiled without it: :func:`afsmc.jit.njit`) must not be returned to code compiled with
it. Run without the JIT (``NUMBA_DISABLE_JIT``), it is the plain slice.
"""
from __future__ import annotations

import numba

from ..jit import degrade, njit

try:                         # numba internals (afsmc.jit.INTERNALS, "array building")
    from numba import types
    from numba.core.imputils import impl_ret_borrowed
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array, populate_array
except ImportError as exc:   # pragma: no cover - a numba that moved them
    intrinsic = None
    degrade("fixed-offset views", f"numba {numba.__version__} moved the array-building helpers "
            f"of afsmc.sim.views ({exc}); the kernel takes plain slices (slower)")


def _view_python(work, offset, length):
    """``work[offset:offset + length]``, the compiled :func:`view`'s value."""
    return work[offset:offset + length]


def _view_compiled(typingctx, work, offset, length):
    """The 1-D C-contiguous array of ``length`` elements of ``work`` (1-D, C-contiguous) from
    element ``offset``: a view sharing ``work``'s data (and its reference, counted as numba's
    own slices count theirs)."""
    if not (isinstance(work, types.Array) and work.ndim == 1 and work.layout == "C"
            and isinstance(offset, types.Integer) and isinstance(length, types.Integer)):
        return None
    out_type = types.Array(work.dtype, 1, "C")
    sig = out_type(work, types.intp, types.intp)

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, value=args[0])
        out = make_array(out_type)(context, builder)
        itemsize = context.get_constant(types.intp,
                                        context.get_abi_sizeof(context.get_data_type(
                                            work.dtype)))
        populate_array(out, data=builder.gep(src.data, [args[1]]), shape=[args[2]],
                       strides=[itemsize], itemsize=itemsize, meminfo=src.meminfo,
                       parent=src.parent)
        return impl_ret_borrowed(context, builder, out_type, out._getvalue())
    return sig, codegen


#: ``view(work, offset, length)``: ``work[offset:offset + length]`` of a flat workspace, made
#: from its start (module docstring); the plain slice without the JIT, or in the degraded
#: mode of a numba without the helpers (compiled as numba's own slice).
if numba.config.DISABLE_JIT:
    view = _view_python
elif intrinsic is None:                                 # pragma: no cover
    view = njit(forceinline=True)(_view_python)
else:
    _view_compiled = intrinsic(_view_compiled)
    view = _view_compiled

__all__ = ["view"]
