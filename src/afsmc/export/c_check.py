"""Compile generated C, load it, and fly it against the package's plant.

:func:`check_c` is the proof behind ``afsmc export c``: the generated controller, compiled by
the system C compiler with ``-std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off`` and loaded
through ctypes, flies the scenario's closed loop (plant, fins, sensors, waves, mission:
:class:`afsmc.sim.stepper.PlantStepper`); at every sample the compiled Python controller is
stepped on the *same* measurements and references, and the two fin commands are compared. So
the comparison measures the C code alone, not the growth of a difference through the loop.
"""
from __future__ import annotations

import ctypes
import math
import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..control.contract import INFO_SIZE
from ..errors import InputError
from .c_code import CSource

#: The flags of the proof (and of the generated README's build line).
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off")
_COMPILERS = ("cc", "gcc", "clang")


class NoCompiler(RuntimeError):
    """No C compiler was found (set CC, or install one: apt-get install gcc)."""


class CompileError(RuntimeError):
    """The C compiler did not build the generated code (its message attached)."""


def find_compiler() -> list[str] | None:
    """The C compiler's command: ``$CC`` if set (split like a shell word list, e.g.
    ``ccache gcc``; None if its program is not found), else the first of cc, gcc, clang on
    the PATH; None when there is none.

    Returns
    -------
    list of str or None
        The program's absolute path and its further words, or None.
    """
    cc = os.environ.get("CC")
    if cc:
        try:
            words = shlex.split(cc)
        except ValueError:
            return None
        path = shutil.which(words[0]) if words else None
        return [os.path.abspath(path), *words[1:]] if path else None
    for name in _COMPILERS:
        path = shutil.which(name)
        if path:
            return [path]
    return None


def _no_compiler() -> NoCompiler:
    cc = os.environ.get("CC")
    if not cc:
        return NoCompiler("no C compiler found (looked for cc, gcc, clang on the PATH; or set "
                          "CC)")
    try:
        words = shlex.split(cc)
    except ValueError as exc:
        return NoCompiler(f"CC={cc!r} is not a command line ({exc})")
    return NoCompiler(f"CC={cc!r}: {words[0]!r} is not a program on the PATH" if words else
                      f"CC={cc!r} is empty")


def compile_shared(src: CSource, folder, compiler: list[str] | None = None) -> Path:
    """Write ``src`` into ``folder`` and compile it into a shared library there (the proof's
    flags plus -shared -fPIC); returns its path, a name of its own for each build (a library
    loaded once stays loaded under its path). Raises NoCompiler, or CompileError with the
    compiler's message (a warning is an error).

    Parameters
    ----------
    src : CSource
        The generated code (:func:`afsmc.export.generate_c`).
    folder : str or Path
        An existing folder: the sources and the library are written there.
    compiler : list of str, optional
        The compiler's command; default :func:`find_compiler`.

    Returns
    -------
    Path
        The shared library, ``lib<prefix>-<unique>.so`` in ``folder``.

    Raises
    ------
    NoCompiler
        When no compiler is given or found.
    CompileError
        When the compiler fails, warns or writes no library.
    """
    compiler = compiler or find_compiler()
    if compiler is None:
        raise _no_compiler()
    folder = Path(folder)
    src.write(folder)
    fd, name = tempfile.mkstemp(prefix=f"lib{src.prefix}-", suffix=".so", dir=folder)
    os.close(fd)
    lib = Path(name)
    cmd = [*compiler, *C_FLAGS, "-shared", "-fPIC", "-o", str(lib), f"{src.prefix}.c", "-lm"]
    try:
        done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
        error = None
    except OSError as exc:
        done, error = None, f"{' '.join(cmd)}: {exc.strerror or exc}"
    if error is None and (done.returncode != 0 or lib.stat().st_size == 0):
        said = (done.stderr or done.stdout).strip()[:2000] or "(no message)"
        error = (f"{' '.join(cmd)} " + (f"failed (exit status {done.returncode})"
                 if done.returncode else "wrote no library") + f":\n{said}")
    if error is not None:
        lib.unlink(missing_ok=True)
        raise CompileError(error)
    return lib


class CController:
    """A compiled generated controller, called through ctypes: ``init()``, ``step(y, z_ref,
    theta_ref) -> (status, u, info)``. The state lives in the C struct (``state``).

    Parameters
    ----------
    lib_path : str or Path
        The shared library (:func:`compile_shared`).
    prefix : str
        The C names' prefix (``PREFIX_init``, ``PREFIX_step_info``).
    precision : str
        ``"double"`` or ``"float"``, as the code was generated.
    state_size : int
        The controller's state length.
    """

    def __init__(self, lib_path, prefix: str, precision: str, state_size: int):
        real = ctypes.c_double if precision == "double" else ctypes.c_float
        self._lib = ctypes.CDLL(str(lib_path))
        self.State = type("State", (ctypes.Structure,), {"_fields_": [("x", real * state_size)]})
        self.Meas = type("Meas", (ctypes.Structure,),
                         {"_fields_": [(n, real) for n in ("w", "q", "theta", "z")]})
        self.Refs = type("Refs", (ctypes.Structure,),
                         {"_fields_": [("z_ref", real), ("theta_ref", real)]})
        self._init = getattr(self._lib, f"{prefix}_init")
        self._init.argtypes = [ctypes.POINTER(self.State)]
        self._init.restype = None
        self._step = getattr(self._lib, f"{prefix}_step_info")
        self._step.argtypes = [ctypes.POINTER(self.State), ctypes.POINTER(self.Meas),
                               ctypes.POINTER(self.Refs), ctypes.POINTER(real),
                               ctypes.POINTER(real * INFO_SIZE)]
        self._step.restype = ctypes.c_int
        self.state = self.State()
        self._y, self._ref, self._u = self.Meas(), self.Refs(), real()
        self._info = (real * INFO_SIZE)()
        self.init()

    def init(self) -> None:
        """Reset the C state (``PREFIX_init``)."""
        self._init(ctypes.byref(self.state))

    def step(self, y, z_ref: float, theta_ref: float):
        """One control update of the C code (``PREFIX_step_info``).

        Parameters
        ----------
        y : sequence of float
            The measurements [w, q, theta, z] (m/s, rad/s, rad, m; further entries ignored).
        z_ref : float
            Depth reference, m.
        theta_ref : float
            Pitch reference that goes with the reference's depth rate, rad.

        Returns
        -------
        status : int
            0 (``PREFIX_OK``), or ``PREFIX_NONFINITE_INPUT`` when an input is not finite.
        u : float
            The fin command, rad.
        info : list of float
            The logged internals (``INFO_SIZE`` entries).
        """
        self._y.w, self._y.q, self._y.theta, self._y.z = (float(v) for v in y[:4])
        self._ref.z_ref, self._ref.theta_ref = float(z_ref), float(theta_ref)
        status = self._step(ctypes.byref(self.state), ctypes.byref(self._y),
                            ctypes.byref(self._ref), ctypes.byref(self._u),
                            ctypes.byref(self._info))
        return status, self._u.value, list(self._info)

    @property
    def x(self) -> np.ndarray:
        """A copy of the C state vector, as floats."""
        return np.array(self.state.x[:], dtype=float)


@dataclass(frozen=True)
class CCheck:
    """What :func:`check_c` measured.

    Attributes
    ----------
    controller : str
        The controller's type.
    precision : str
        ``"double"`` or ``"float"``.
    samples : int
        Samples compared.
    max_abs_du : float
        Largest |u_C - u_Python| over the samples, rad.
    max_rel_du : float
        The same relative to the largest |u_Python|.
    max_abs_dstate : float
        Largest state difference at the end.
    status : int
        The loop's status (0: flew every sample asked for).
    status_name : str
        The :class:`afsmc.sim.RunStatus` of it (``"ok"``, ``"diverged (...)"``).
    t_flown : float
        Seconds flown (samples x period; after a divergence, its time).
    compiler : str
        The compiler's command.
    """

    controller: str
    precision: str
    samples: int
    max_abs_du: float        # largest |u_C - u_Python| over the samples (rad)
    max_rel_du: float        # the same relative to the largest |u_Python|
    max_abs_dstate: float    # largest state difference at the end
    status: int              # the loop's status (0: flew every sample asked for)
    status_name: str         # afsmc.sim.RunStatus of it ("ok", "diverged (...)")
    t_flown: float           # seconds flown (samples x period; after a divergence, its time)
    compiler: str

    @property
    def ok(self) -> bool:
        """Whether the loop flew every sample asked for (``status`` 0)."""
        return self.status == 0

    def summary(self) -> str:
        """The check in one line.

        Returns
        -------
        str
            The build, the largest fin command difference (absolute and relative), the
            samples and seconds flown, the state difference at the end and, when the loop
            ended early, why.
        """
        flown = "" if self.ok else f"; the loop {self.status_name} at t = {self.t_flown:.3f} s"
        return (f"{self.precision} build of {self.controller}: max |u_C - u_Python| = "
                f"{self.max_abs_du:.3g} rad ({self.max_rel_du:.3g} of max |u|) over "
                f"{self.samples} samples ({self.t_flown:g} s); state at the end within "
                f"{self.max_abs_dstate:.3g}{flown}")

    def record(self) -> dict:
        """The check as plain numbers (check.json).

        Returns
        -------
        dict
            Every attribute by name.
        """
        return asdict(self)


def check_c(controller, stepper, src: CSource, *, samples: int | None = None,
            folder=None, compiler: list[str] | None = None) -> CCheck:
    """Compile ``src`` (generated for ``controller``) and fly it on ``stepper`` (a
    :class:`~afsmc.sim.stepper.PlantStepper` for the controller's period, reset here) for
    ``samples`` controller periods (default: 50 s), comparing at every sample with
    ``controller`` stepped on the same measurements (module docstring). The loop is flown by
    the C command; a loop that diverges ends the check early (``status``, ``t_flown``). The
    build happens in a private folder (inside ``folder`` if given), removed afterwards.

    Parameters
    ----------
    controller : Controller
        The compiled Python controller the code was generated for.
    stepper : PlantStepper
        The closed loop's plant (:class:`afsmc.sim.stepper.PlantStepper`) at the
        controller's period.
    src : CSource
        The generated code (:func:`afsmc.export.generate_c`).
    samples : int, optional
        Controller periods to fly; default 50 s of them.
    folder : str or Path, optional
        Where the private build folder is made; default the system's temporary folder.
    compiler : list of str, optional
        The compiler's command; default :func:`find_compiler`.

    Returns
    -------
    CCheck
        The largest differences of fin command and state, and how far the loop flew.

    Raises
    ------
    InputError
        For code generated for another controller, or a stepper of another period.
    NoCompiler
        When no compiler is found.
    CompileError
        When the code does not compile or the library does not load.
    """
    if src.controller != controller.name:
        raise InputError("<argument>", "src", f"code generated for {controller.name}",
                         f"code of {src.controller}")
    if abs(stepper.period - controller.dt) > 1e-9 * controller.dt:
        raise InputError("<argument>", "stepper", f"a PlantStepper for the controller's period "
                         f"{controller.dt} s (PlantStepper.from_scenario(sc, period=ctrl.dt))",
                         f"period {stepper.period} s")
    compiler = compiler or find_compiler()
    if compiler is None:
        raise _no_compiler()
    samples = int(round(50.0 / controller.dt)) if samples is None else int(samples)
    with tempfile.TemporaryDirectory(prefix="afsmc-c-", dir=folder) as tmp:
        lib = compile_shared(src, tmp, compiler)
        try:
            c = CController(lib, src.prefix, src.precision, controller.state_size)
        except (OSError, AttributeError) as exc:
            raise CompileError(f"the library {lib.name} was built but does not load: "
                               f"{exc}") from None
        return _fly(controller, stepper, c, src.precision, samples, compiler)


def _fly(controller, stepper, c: CController, precision: str, samples: int,
         compiler: list[str]) -> CCheck:
    from ..sim.simulate import status_of
    stepper.reset()
    state = controller.init()
    max_du = scale = 0.0                   # running maxima: memory does not grow with the run
    status = 0
    n = 0
    for n in range(samples):
        y, z_ref, th_ref = stepper.measured, stepper.z_ref, stepper.theta_ref
        u_p, state, _ = controller.step(y, z_ref, state, th_ref)
        st, u_c, _ = c.step(y, z_ref, th_ref)
        if st != 0:
            raise RuntimeError(f"the generated step refused finite inputs at sample {n}")
        max_du, scale = max(max_du, abs(u_c - u_p)), max(scale, abs(u_p))
        status = stepper.advance(u_c)
        if status != 0:
            n += 1
            break
    else:
        n = samples
    d_state = float(np.max(np.abs(c.x - state))) if state.size else 0.0
    return CCheck(controller.name, precision, n, max_du,
                  max_du / scale if scale > 0 else math.nan, d_state, int(status),
                  status_of(int(status)).value,
                  stepper.t_end if status else n * controller.dt,
                  " ".join([os.path.basename(compiler[0]), *compiler[1:]]))
