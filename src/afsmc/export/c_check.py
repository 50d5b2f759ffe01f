"""Compile generated C, load it, and fly it against the package's plant.

:func:`check_c` is the proof behind ``afsmc export c``: the generated controller, compiled by
the system C compiler with ``-std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off`` and loaded
through ctypes, flies the scenario's closed loop (plant, fins, sensors, waves, mission:
:class:`afsmc.sim.stepper.PlantStepper`); at every sample the compiled Python controller is
stepped on the *same* measurements and references, and the two fin commands are compared. So
the comparison measures the C code alone, not the growth of a difference through the loop.

With an estimator (code generated with ``estimator=``), the C navigation step
(``PREFIX_step_nav``: estimator, law, trim) flies the loop on the stepper's held measurements
and the mask of the channels sampled since the last sample
(:attr:`~afsmc.sim.stepper.PlantStepper.fresh`); at every sample the Python
:meth:`Estimator.step <afsmc.estimators.Estimator.step>` and controller step are run as the
simulator's navigation layer runs them (:func:`nav_reference_step`), on the same
measurements and mask, and both the fin command and the estimate ``out`` are compared.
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
from ..estimators.contract import EST_INFO_SIZE, EST_OUT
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


class CNavigator:
    """A compiled generated controller with its estimator (code generated with
    ``estimator=``), called through ctypes: ``init()``, ``step(y, fresh, z_ref, theta_ref) ->
    (status, u, out, est_info, law_info)`` (``PREFIX_step_nav_info``), and the estimator alone
    (``estimate``). The states live in the C struct (``state``).

    Parameters
    ----------
    lib_path : str or Path
        The shared library (:func:`compile_shared`).
    prefix : str
        The C names' prefix (``PREFIX_nav_init``, ``PREFIX_step_nav_info``).
    precision : str
        ``"double"`` or ``"float"``, as the code was generated.
    state_size : int
        The controller's state length.
    est_state_size : int
        The estimator's state length.
    """

    def __init__(self, lib_path, prefix: str, precision: str, state_size: int,
                 est_state_size: int):
        real = ctypes.c_double if precision == "double" else ctypes.c_float
        self._real = real
        self._lib = ctypes.CDLL(str(lib_path))
        law = type("State", (ctypes.Structure,), {"_fields_": [("x", real * state_size)]})
        est = type("EstState", (ctypes.Structure,),
                   {"_fields_": [("x", real * est_state_size)]})
        self.State = type("NavState", (ctypes.Structure,),
                          {"_fields_": [("law", law), ("est", est), ("u_last", real)]})
        self.Refs = type("Refs", (ctypes.Structure,),
                         {"_fields_": [("z_ref", real), ("theta_ref", real)]})
        self._EstState = est
        vec4, out_t = real * 4, real * EST_OUT
        self._init = getattr(self._lib, f"{prefix}_nav_init")
        self._init.argtypes = [ctypes.POINTER(self.State)]
        self._init.restype = None
        self._step = getattr(self._lib, f"{prefix}_step_nav_info")
        self._step.argtypes = [ctypes.POINTER(self.State), ctypes.POINTER(vec4),
                               ctypes.POINTER(vec4), ctypes.POINTER(self.Refs),
                               ctypes.POINTER(real), ctypes.POINTER(out_t),
                               ctypes.POINTER(real * EST_INFO_SIZE),
                               ctypes.POINTER(real * INFO_SIZE)]
        self._step.restype = ctypes.c_int
        self._estimate = getattr(self._lib, f"{prefix}_estimate_info")
        self._estimate.argtypes = [ctypes.POINTER(est), ctypes.POINTER(vec4),
                                   ctypes.POINTER(vec4), real, ctypes.POINTER(out_t),
                                   ctypes.POINTER(real * EST_INFO_SIZE)]
        self._estimate.restype = ctypes.c_int
        self.state = self.State()
        self._y, self._fresh, self._ref, self._u = vec4(), vec4(), self.Refs(), real()
        self._out, self._est_info = out_t(), (real * EST_INFO_SIZE)()
        self._law_info = (real * INFO_SIZE)()
        self.init()

    def init(self) -> None:
        """Reset the C states and the last command (``PREFIX_nav_init``)."""
        self._init(ctypes.byref(self.state))

    def _inputs(self, y, fresh) -> None:
        for c in range(4):
            self._y[c] = float(y[c])
            self._fresh[c] = float(fresh[c])

    def step(self, y, fresh, z_ref: float, theta_ref: float):
        """One control update on the estimate (``PREFIX_step_nav_info``).

        Parameters
        ----------
        y : sequence of float
            The held measurements [w, q, theta, z] (m/s, rad/s, rad, m).
        fresh : sequence of float
            1.0 where the channel has a new sample since the last step, else 0.0.
        z_ref : float
            Depth reference, m.
        theta_ref : float
            Pitch reference that goes with the reference's depth rate, rad.

        Returns
        -------
        status : int
            0 (``PREFIX_OK``), 1 (``PREFIX_NONFINITE_INPUT``) or 2
            (``PREFIX_ESTIMATOR_DIVERGED``).
        u : float
            The fin command, rad.
        out : ndarray (EST_OUT,)
            The estimate (``afsmc.estimators.OUT_NAMES``).
        est_info : list of float
            The estimator's internals (``EST_INFO_NAMES``).
        law_info : list of float
            The law's internals (``INFO_SIZE`` entries).
        """
        self._inputs(y, fresh)
        self._ref.z_ref, self._ref.theta_ref = float(z_ref), float(theta_ref)
        status = self._step(ctypes.byref(self.state), ctypes.byref(self._y),
                            ctypes.byref(self._fresh), ctypes.byref(self._ref),
                            ctypes.byref(self._u), ctypes.byref(self._out),
                            ctypes.byref(self._est_info), ctypes.byref(self._law_info))
        return (status, self._u.value, np.array(self._out[:], dtype=float),
                list(self._est_info), list(self._law_info))

    def estimate(self, y, fresh, u: float, state=None):
        """One step of the estimator alone (``PREFIX_estimate_info``) on the estimator state
        of :attr:`state` (or on ``state``, an estimator state vector, not modified).

        Parameters
        ----------
        y : sequence of float
            The held measurements [w, q, theta, z].
        fresh : sequence of float
            1.0 where the channel has a new sample.
        u : float
            The fin angle of the last period, rad.
        state : array_like, optional
            An estimator state to step instead of the navigator's own.

        Returns
        -------
        status : int
            0, or 1 for a non-finite y or u.
        out : ndarray (EST_OUT,)
            The estimate.
        info : list of float
            The internals (``EST_INFO_NAMES``).
        new_state : ndarray
            The estimator state after the step.
        """
        self._inputs(y, fresh)
        if state is None:
            est = self.state.est
        else:
            est = self._EstState()
            for r, v in enumerate(np.asarray(state, dtype=float)):
                est.x[r] = float(v)
        status = self._estimate(ctypes.byref(est), ctypes.byref(self._y),
                                ctypes.byref(self._fresh), self._real(float(u)),
                                ctypes.byref(self._out), ctypes.byref(self._est_info))
        return (status, np.array(self._out[:], dtype=float), list(self._est_info),
                np.array(est.x[:], dtype=float))

    @property
    def x(self) -> np.ndarray:
        """A copy of the C controller's state vector, as floats."""
        return np.array(self.state.law.x[:], dtype=float)

    @property
    def est_x(self) -> np.ndarray:
        """A copy of the C estimator's state vector, as floats."""
        return np.array(self.state.est.x[:], dtype=float)

    @property
    def u_last(self) -> float:
        """The last command clipped to the fins' limit (the estimator's next u)."""
        return float(self.state.u_last)


def nav_reference_step(estimator, controller, y, fresh, z_ref: float, theta_ref: float,
                       u_last: float, est_state, ctrl_state, *, offset_free: bool = False,
                       fin_limit: float = math.inf):
    """One sample of a law flown on an estimator, in Python, as the simulator's navigation
    layer does it (:func:`afsmc.sim.navigation.nav_estimate`, ``nav_law_input``,
    ``nav_command``): the estimator's step with the last command ``u_last``, the law on the
    estimate (less the estimated trim with ``offset_free``), the trim's fin added.

    Parameters
    ----------
    estimator : Estimator
        The estimator (its period the controller's).
    controller : Controller
        The law.
    y : array_like (4,)
        The held measurements [w, q, theta, z].
    fresh : array_like (4,)
        1.0 where the channel has a new sample since the last step.
    z_ref : float
        Depth reference, m.
    theta_ref : float
        Pitch reference, rad.
    u_last : float
        The last command clipped to the fins' limit (0 at the start).
    est_state : ndarray
        The estimator's state (from ``estimator.init()`` or the last step).
    ctrl_state : ndarray
        The controller's state.
    offset_free : bool, optional
        Fly the estimate less the estimated trim, add the trim's fin.
    fin_limit : float, optional
        The fins' limit (rad) the next ``u_last`` is clipped to.

    Returns
    -------
    diverged : bool
        True when the estimate (or its covariance's trace) is no longer finite: the kernel's
        STATUS_ESTIMATOR; the law did not run (``u`` is nan, the states after the estimator's
        step).
    u : float
        The fin command (rad).
    out : ndarray (EST_OUT,)
        The estimate.
    info : dict
        The estimator's internals (``EST_INFO_NAMES`` -> value).
    u_last : float
        The command clipped to ``fin_limit`` (kept when ``u`` is not finite).
    est_state : ndarray
        The estimator's new state.
    ctrl_state : ndarray
        The controller's new state.
    """
    out, est_state, info = estimator.step(y, fresh, u_last, est_state)
    trace = info["trace_P"]
    if not np.all(np.isfinite(out[:6])) or (not math.isnan(trace) and not math.isfinite(trace)):
        return True, math.nan, out, info, u_last, est_state, ctrl_state
    u_ss = 0.0
    if offset_free:
        tr = estimator.trim_target
        w_ss = tr[0, 0] * out[4] + tr[0, 1] * out[5]
        th_ss = tr[1, 0] * out[4] + tr[1, 1] * out[5]
        u_ss = tr[2, 0] * out[4] + tr[2, 1] * out[5]
        law_y = np.array([out[0] - w_ss, out[1], out[2] - th_ss, out[3]])
    else:
        law_y = out[:4].copy()
    u, ctrl_state, _ = controller.step(law_y, z_ref, ctrl_state, theta_ref)
    v = float(u + u_ss) if offset_free else float(u)
    if math.isfinite(v):
        u_last = min(max(v, -fin_limit), fin_limit)
    return False, v, out, info, u_last, est_state, ctrl_state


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
    estimator : str or None
        The estimator's type (``"kalman"``, ...); None for the controller alone (then the
        estimator's fields below are None).
    max_abs_dout : float or None
        Largest |out_C - out_Python| of the estimate over the samples and its entries
        (``OUT_NAMES``; NaN against NaN is 0).
    max_rel_dout : float or None
        The largest over the entries of |out_C - out_Python| relative to that entry's scale
        (its largest |out_Python| over the samples; 1 when that is 0).
    max_abs_dest_state : float or None
        Largest estimator state difference at the end.
    offset_free : bool or None
        Whether the navigation step flew the estimate less the estimated trim.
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
    estimator: str | None = None             # the estimator's type (None: none)
    max_abs_dout: float | None = None        # largest |out_C - out_Python| of the estimate
    max_rel_dout: float | None = None        # the same relative to each entry's scale
    max_abs_dest_state: float | None = None  # largest estimator state difference at the end
    offset_free: bool | None = None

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
        what = self.controller if self.estimator is None else \
            f"{self.controller} on {self.estimator}" + (" (offset-free)" if self.offset_free
                                                       else "")
        est = "" if self.estimator is None else \
            (f"; estimate: max |out_C - out_Python| = {self.max_abs_dout:.3g} "
             f"({self.max_rel_dout:.3g} of its scale), estimator state at the end within "
             f"{self.max_abs_dest_state:.3g}")
        return (f"{self.precision} build of {what}: max |u_C - u_Python| = "
                f"{self.max_abs_du:.3g} rad ({self.max_rel_du:.3g} of max |u|) over "
                f"{self.samples} samples ({self.t_flown:g} s); state at the end within "
                f"{self.max_abs_dstate:.3g}{est}{flown}")

    def record(self) -> dict:
        """The check as plain numbers (check.json).

        Returns
        -------
        dict
            Every attribute by name.
        """
        return asdict(self)


def check_c(controller, stepper, src: CSource, *, samples: int | None = None,
            folder=None, compiler: list[str] | None = None, estimator=None) -> CCheck:
    """Compile ``src`` (generated for ``controller``, and ``estimator`` if given) and fly it on
    ``stepper`` (a :class:`~afsmc.sim.stepper.PlantStepper` for the controller's period, reset
    here) for ``samples`` controller periods (default: 50 s), comparing at every sample with
    ``controller`` (and ``estimator``) stepped on the same measurements (module docstring).
    The loop is flown by the C command; a loop that diverges ends the check early
    (``status``, ``t_flown``). The build happens in a private folder (inside ``folder`` if
    given), removed afterwards.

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
    estimator : Estimator, optional
        The Python estimator ``src`` was generated with (``generate_c(estimator=)``): the C
        navigation step is flown and its estimate compared too, with the offset-free setting
        the code was generated with.

    Returns
    -------
    CCheck
        The largest differences of fin command, estimate and states, and how far the loop
        flew.

    Raises
    ------
    InputError
        For code generated for another controller or estimator (or without the one given),
        a stepper of another period, or code generated for another fin limit than the
        stepper's fins.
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
    name = "" if estimator is None else estimator.name
    if src.estimator != name:
        raise InputError("<argument>", "src", "code generated " + (
            f"with the estimator {name} (generate_c(estimator=))" if name else
            "without an estimator (or pass check_c(estimator=) the one it was generated "
            "with)"), f"code with {src.estimator or 'no estimator'}")
    if estimator is not None and src.fin_limit != stepper.fin_limit:
        raise InputError("<argument>", "src", f"code generated for the stepper's fin limit "
                         f"{stepper.fin_limit!r} rad (generate_c(fin_limit=))",
                         f"fin limit {src.fin_limit!r} rad")
    compiler = compiler or find_compiler()
    if compiler is None:
        raise _no_compiler()
    samples = int(round(50.0 / controller.dt)) if samples is None else int(samples)
    with tempfile.TemporaryDirectory(prefix="afsmc-c-", dir=folder) as tmp:
        lib = compile_shared(src, tmp, compiler)
        try:
            if estimator is None:
                c = CController(lib, src.prefix, src.precision, controller.state_size)
            else:
                c = CNavigator(lib, src.prefix, src.precision, controller.state_size,
                               estimator.state_size)
        except (OSError, AttributeError) as exc:
            raise CompileError(f"the library {lib.name} was built but does not load: "
                               f"{exc}") from None
        if estimator is None:
            return _fly(controller, stepper, c, src.precision, samples, compiler)
        return _fly_nav(controller, estimator, stepper, c, src, samples, compiler)


def _out_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| entry by entry, 0 where both are NaN (or equal), inf where one only is NaN."""
    d = np.abs(a - b)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    d[same] = 0.0
    d[np.isnan(d)] = math.inf
    return d


def _fly_nav(controller, estimator, stepper, c: CNavigator, src: CSource, samples: int,
             compiler: list[str]) -> CCheck:
    from ..sim.simulate import status_of
    from ..sim.status import STATUS_ESTIMATOR
    stepper.reset()
    c.init()
    ctrl_state, est_state = controller.init(), estimator.init()
    u_last, limit = 0.0, stepper.fin_limit
    max_du = scale = 0.0                   # running maxima: memory does not grow with the run
    d_out = np.zeros(EST_OUT)
    out_scale = np.zeros(EST_OUT)
    status = 0
    n = 0
    for n in range(samples):
        y, fresh = stepper.measured, stepper.fresh
        z_ref, th_ref = stepper.z_ref, stepper.theta_ref
        diverged, u_p, out_p, _, u_last, est_state, ctrl_state = nav_reference_step(
            estimator, controller, y, fresh, z_ref, th_ref, u_last, est_state, ctrl_state,
            offset_free=src.offset_free, fin_limit=limit)
        st, u_c, out_c, _, _ = c.step(y, fresh, z_ref, th_ref)
        if st == 1:
            raise RuntimeError(f"the generated step refused finite inputs at sample {n}")
        d_out = np.maximum(d_out, _out_diff(out_c, out_p))
        out_scale = np.maximum(out_scale, np.where(np.isnan(out_p), 0.0, np.abs(out_p)))
        if diverged or st == 2:
            if diverged != (st == 2):          # one diverged, the other did not
                max_du = math.inf
            status = STATUS_ESTIMATOR
            n += 1
            break
        max_du, scale = max(max_du, abs(u_c - u_p)), max(scale, abs(u_p))
        status = stepper.advance(u_c)
        if status != 0:
            n += 1
            break
    else:
        n = samples
    d_state = float(np.max(np.abs(c.x - ctrl_state))) if ctrl_state.size else 0.0
    d_est = float(np.max(_out_diff(c.est_x, np.asarray(est_state, dtype=float))))
    rel = d_out / np.where(out_scale > 0, out_scale, 1.0)
    t_flown = n * controller.dt
    if status == STATUS_ESTIMATOR:
        t_flown = (n - 1) * controller.dt
    elif status:
        t_flown = stepper.t_end
    return CCheck(controller.name, src.precision, n, max_du,
                  max_du / scale if scale > 0 else math.nan, d_state, int(status),
                  status_of(int(status)).value, t_flown,
                  " ".join([os.path.basename(compiler[0]), *compiler[1:]]),
                  estimator.name, float(np.max(d_out)), float(np.max(rel)), d_est,
                  bool(src.offset_free))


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
