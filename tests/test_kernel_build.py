"""How the batch kernel is built: one machine-code function with no calls in its hot loop and
no reference counting, compiled once per controller type; the ``_nrt`` option's fallback; the
compile notice."""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import time

import numba
import numpy as np
import pytest
from numba.core import event

from afsmc import jit
from afsmc.sim import closed_loop

pytestmark = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="inspects compiled code")

#: Symbols of reference counting and allocation in numba's runtime.
NRT_SYMBOL = re.compile(rb"NRT_\w+")


def _machine_code(dispatcher, sig) -> bytes:
    """The assembly numba builds for ``sig``, with its symbol names (a function compiled in
    this process; numba keeps none for one loaded from its disk cache)."""
    return dispatcher.overloads[sig].library.get_asm_str().encode()


def _functions(obj: bytes) -> set[str]:
    """Names of the afsmc functions the object code defines or calls (numba's mangling
    _ZN5afsmc<len><part>...B<n>; the environment globals _ZN08NumbaEnv... and the CPython
    wrapper _ZN7cpython... do not match)."""
    names = set()
    for m in re.finditer(rb"_ZN5afsmc((?:\d+[A-Za-z_]\w*?)+?)B\d", obj):
        parts, rest = [], m.group(1)
        while rest:
            n = re.match(rb"\d+", rest).group()
            parts.append(rest[len(n):len(n) + int(n)].decode())
            rest = rest[len(n) + int(n):]
        names.add(parts[-1])
    return names


@pytest.fixture(scope="module")
def afsmc_kernel(scenario):
    """The AFSMC's batch kernel, built again in this process from the same code and options
    as the cached one (numba keeps no machine code of a cached build to inspect)."""
    short = scenario.spec.model_copy(update={"duration": 0.01, "window": None})
    from afsmc.scenario import Scenario
    Scenario(short, scenario.folder, scenario.source).run(log=False)
    sigs = list(closed_loop.run_batch.overloads)
    assert sigs, "the run compiled (or loaded) no kernel"
    fresh = numba.njit(**closed_loop.KERNEL_OPTIONS)(closed_loop.run_batch.py_func)
    for sig in sigs:
        fresh.compile(sig)
    return fresh, sigs


def test_the_kernel_has_no_reference_counting(afsmc_kernel):
    kernel, sigs = afsmc_kernel
    for sig in sigs:
        found = set(NRT_SYMBOL.findall(_machine_code(kernel, sig)))
        assert not found, f"reference counting in the kernel: {sorted(found)}"


#: The parts not forced inline (LLVM inlines them or not depending on what was compiled
#: before): the fuzzy units' general path and the Mamdani centroid (the paper's units take
#: neither: afsmc.fuzzy.engine.evaluate) and the carried wave sum
#: (about 200 ns of work a call; inlined, it cost each kernel 1.5 CPU-s of compiling).
OUT_OF_LINE = {"_general", "_centroid", "wave_loads_cached"}


def test_every_part_but_the_out_of_line_ones_is_inlined_into_the_kernel(afsmc_kernel):
    """The object code defines the kernel itself and no other afsmc function but, perhaps,
    those of OUT_OF_LINE: plant, RK4, sensors, fins, law, fuzzy units and metrics are all
    inlined."""
    kernel, sigs = afsmc_kernel
    for sig in sigs:
        functions = _functions(_machine_code(kernel, sig))
        assert "run_batch" in functions and functions <= {"run_batch"} | OUT_OF_LINE


#: Packed double-precision arithmetic on 256-bit registers (AVX2) or 512-bit ones (AVX-512,
#: where LLVM packs two 4-lane tuples into one register): what the SLP vectoriser makes of the
#: lanes (AT&T syntax: vmulpd %ymm1, %ymm2, %ymm3).
PACKED_WIDE = re.compile(rb"\bv(?:add|sub|mul)pd\s+[^\n]*%[yz]mm")


@pytest.fixture(scope="module")
def lockstep_kernels(model):
    """The lockstep kernel of the AFSMC, built again in this process from its code and
    options: once marked for the SLP vectoriser (as the package's), once not."""
    from afsmc.analysis.paper_setup import paper_scenario
    from afsmc.bench.run import batch_inputs
    from afsmc.sim import lockstep, simulate
    from afsmc.sim.simulate import MIN_LOCKSTEP
    x0, uncs = batch_inputs(MIN_LOCKSTEP)
    simulate(model, paper_scenario().controller(), x0, 0.0, uncs, t_end=0.01, log=False)
    sigs = list(lockstep.run_lanes.overloads)
    assert sigs and jit.is_vectorised(lockstep.run_lanes)
    saved = numba.core.config.SLP_VECTORIZE
    built = {}
    for vectorised in (True, False):
        fresh = numba.njit(**closed_loop.KERNEL_OPTIONS)(lockstep.run_lanes.py_func)
        if vectorised:
            jit.mark_vectorised(fresh)
        fresh.compile(sigs[0])
        assert numba.core.config.SLP_VECTORIZE == saved        # switched back after compiling
        built[vectorised] = _machine_code(fresh, sigs[0])
    return built


def _has_avx2() -> bool:
    import llvmlite.binding as ll
    return "+avx2" in ll.get_host_cpu_features().flatten()


@pytest.mark.skipif(not jit.slp_option_supported() or not _has_avx2(),
                    reason="needs a numba that switches SLP per compilation, and AVX2")
def test_the_lockstep_kernel_is_vectorised_and_has_no_reference_counting(lockstep_kernels):
    """Compiled with the SLP vectoriser, the lanes become packed arithmetic: 231 AVX2
    instructions on a Zen 3 (ymm registers), 199 on a Zen 4 (184 of them AVX-512, zmm);
    without it, the same code has 20, from the loop vectoriser: the switch is what
    vectorises. No reference counting, and every part inlined."""
    packed = {k: len(PACKED_WIDE.findall(code)) for k, code in lockstep_kernels.items()}
    assert packed[True] > 50 and packed[True] > 3 * packed[False]
    assert not NRT_SYMBOL.findall(lockstep_kernels[True])
    functions = _functions(lockstep_kernels[True])
    assert "run_lanes" in functions and functions <= {"run_lanes"} | OUT_OF_LINE


def test_a_batch_without_waves_compiles_no_wave_sum(tmp_path, model):
    """The paper's batch has no wave components: its ``waves`` is None, and numba types the
    wave sum away. In a fresh process on an empty cache, compiling the RK4 step for such a
    batch builds no ``wave_loads_cached``; compiling it for a batch in waves then does (the
    check can fail)."""
    from afsmc.models import paper_uncertainty
    from afsmc.sim import linear_batch
    assert linear_batch(model, [paper_uncertainty()]).waves is None
    code = ("import numba, numpy as np\n"
            "from afsmc.models import Disturbance, WaveField, no_uncertainty\n"
            "from afsmc.models.environment import wave_loads_cached\n"
            "from afsmc.params import load_vehicle_params\n"
            "from afsmc.sim.plant import PlantKind, plant_batch, plant_cache, rk4_advance\n"
            "@numba.njit\n"
            "def step(pb, x, ks, cache):\n"
            "    rk4_advance(0.0, x, 0.01, 0.01, pb, 0, ks[0], ks[1], ks[2], ks[3], ks[4], cache)\n"
            "p = load_vehicle_params('prestero2001')\n"
            "for d in (Disturbance(), Disturbance(waves=WaveField(Hs=1.0, Tp=6.0, components=5))):\n"
            "    pb = plant_batch(PlantKind.LINEAR, [p], 1.5, [no_uncertainty()], [d], seeds=[1])\n"
            "    step(pb, np.array([0.0, 0.0, 0.0, 5.0, 0.0]), np.zeros((5, 5)), plant_cache(pb))\n"
            "    print(pb.waves is None, len(wave_loads_cached.signatures))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_env(tmp_path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "0", "False", "1"]


def _env(tmp_path):
    """This environment with an empty afsmc cache of its own."""
    env = {k: v for k, v in os.environ.items() if k not in ("AFSMC_CACHE_DIR", "NUMBA_CACHE_DIR")}
    env["AFSMC_CACHE_DIR"] = str(tmp_path / "cache")
    return env


def test_the_scanner_sees_reference_counting_and_calls_where_they_are():
    """The two checks above could fail: a function that keeps an array alive across a call
    it does not inline shows both NRT symbols and the callee."""
    @numba.njit(forceinline=False)
    def callee(a):
        return a[0] + 1.0

    @numba.njit
    def caller(n):
        a = np.ones(n)
        return callee(a) + a.sum()

    caller(3)
    obj = _machine_code(caller, caller.signatures[0])
    assert NRT_SYMBOL.search(obj)


def test_kernel_options_come_through_the_checked_path(monkeypatch):
    """With a numba that does not know ``_nrt``, the option is dropped with a notice naming
    the slowdown, and the rest is kept."""
    assert jit.nrt_option_supported()                     # the numba the suite runs on
    assert jit.checked_options(closed_loop.KERNEL_OPTIONS) == closed_loop.KERNEL_OPTIONS
    monkeypatch.setattr(jit, "nrt_option_supported", lambda: False)
    messages = []
    monkeypatch.setattr(jit, "notice", messages.append)
    assert jit.checked_options(closed_loop.KERNEL_OPTIONS) == {"nogil": True}
    assert len(messages) == 1 and "_nrt=False" in messages[0] and jit.NRT_SLOWDOWN in messages[0]


def test_forceinline_parts_are_compiled_without_reference_counting():
    @jit.njit(forceinline=True)
    def part(x):
        return x + 1.0
    assert part.targetoptions["_nrt"] is False and part.targetoptions["forceinline"] is True


def test_a_kernel_part_is_built_without_wrappers_for_compiled_callers_and_with_them_for_python():
    """Compiled code calls the part build (no Python or C wrapper: the kernel, where LLVM
    inlines the part, never uses them); a call from Python builds and runs the Python entry,
    the same code with the wrapper; both give the same numbers."""
    @jit.njit(forceinline=True)
    def part(x):
        return 2.0 * x + 0.5

    @numba.njit
    def caller(x):
        return part(x) - 0.5

    assert caller(1.25) == 2.5
    assert part.part.signatures and part._entry is None      # no Python build was needed
    assert part.part.targetoptions["no_cpython_wrapper"] is True
    assert part(1.25) == 3.0
    assert "no_cpython_wrapper" not in part.python_entry.targetoptions
    assert part.python_entry.targetoptions["_nrt"] is False
    assert part.__name__ == "part" and part.py_func.__name__ == "part"


def test_a_package_kernel_part_pickles_by_name():
    import pickle
    from afsmc.control.smc import smc_step
    from afsmc.sim.plant import rk4_step
    for part in (smc_step, rk4_step):
        assert isinstance(part, jit.KernelPart)
        assert pickle.loads(pickle.dumps(part)) is part


def test_a_part_and_its_python_entry_have_cache_files_of_their_own(tmp_path):
    """numba's cache index does not tell a build with the Python wrapper from one without: the
    two builds of a kernel part must not share a file, or a process that finds the
    wrapper-less build on disk would run it for a Python call and crash. A first process
    builds ``_add_scaled`` from compiled code (the part build, cached); a second calls it
    from Python with the same argument types (the Python entry: compiled, not loaded), and a
    third does again (loaded from the entry's own file, no compile)."""
    part_first = ("import numba; from afsmc.sim.plant import _add_scaled\n"
                  "f = numba.njit(lambda x, a, k: _add_scaled(x, a, k))\n"
                  "print(repr(f((1.0, 2.0, 3.0, 4.0, 5.0), 0.5, (2.0, 2.0, 2.0, 2.0, 2.0))))\n")
    python_call = ("from afsmc.sim.plant import _add_scaled\n"
                   "print(repr(_add_scaled((1.0, 2.0, 3.0, 4.0, 5.0), 0.5, "
                   "(2.0, 2.0, 2.0, 2.0, 2.0))))\n")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=_env(tmp_path), cwd=tmp_path)
            for code in (part_first, python_call, python_call)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    assert {r.stdout.strip() for r in runs} == {"(2.0, 3.0, 4.0, 5.0, 6.0)"}
    assert "compiling" in runs[1].stderr and "compiling" not in runs[2].stderr


class _Tty(io.StringIO):
    def isatty(self):
        return True


def _fakes(*names):
    """Dispatcher-like objects whose py_func has the (module, qualname) of ``names``."""
    class Fake:
        def __init__(self, module, qualname):
            def f():
                pass
            f.__module__, f.__qualname__ = module, qualname
            self.py_func = f
    return [Fake(*n) for n in names]


def _event(fake, status):
    return event.Event("numba:compile", status, {"dispatcher": fake})


def _fire(notice, *names):
    """``numba:compile`` start events for ``names`` (the outermost first), then their ends."""
    fakes = _fakes(*names)
    for f in fakes:
        notice.on_start(_event(f, event.EventStatus.START))
    for f in reversed(fakes):
        notice.on_end(_event(f, event.EventStatus.END))


def test_compile_notice_is_one_line_per_process_off_a_terminal():
    out = io.StringIO()
    notice = jit.CompileNotice(stream=out)
    _fire(notice, ("afsmc.sim.closed_loop", "run_batch"), ("afsmc.sim.plant", "rk4_step"))
    assert out.getvalue().splitlines() == [jit.CompileNotice.LINE]
    _fire(notice, ("afsmc.control.smc", "smc_step"))              # said already
    _fire(notice, ("mypackage.laws", "my_step"))                  # not afsmc's
    assert out.getvalue().splitlines() == [jit.CompileNotice.LINE]
    quiet = io.StringIO()
    _fire(jit.CompileNotice(stream=quiet), ("mypackage.laws", "my_step"))
    assert quiet.getvalue() == ""


def test_compile_notice_on_a_terminal_counts_seconds_then_says_the_time_it_took():
    out = _Tty()
    notice = jit.CompileNotice(stream=out, tick_s=0.02)
    fake = _fakes(("afsmc.sim.closed_loop", "run_batch"))[0]
    notice.on_start(_event(fake, event.EventStatus.START))
    deadline = time.monotonic() + 5.0
    while "compiling the simulation kernel" not in out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.01)
    notice.on_end(_event(fake, event.EventStatus.END))
    while "compiled the" not in out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.01)
    text = out.getvalue()
    assert re.search(r"\rafsmc: compiling the simulation kernel \(once after install or "
                     r"upgrade\)\.\.\. \d+ s", text)
    assert re.search(r"\rafsmc: compiled the simulation kernel in \d+ s", text)
    short = _Tty()                              # a compile shorter than a tick: nothing shown
    _fire(jit.CompileNotice(stream=short, tick_s=5.0), ("afsmc.fuzzy.engine", "evaluate"))
    assert short.getvalue() == ""
