"""afsmc's plant and controllers as python-control systems (python-control >= 0.10).

:func:`to_statespace` gives the nominal linear model of Chen et al. (2019), eq. (4):
x' = A x + B delta_s with A = T^-1 A', B = T^-1 B' of eq. (3) (:mod:`afsmc.models.linear`),
as a continuous-time ``control.StateSpace``. :func:`to_iosystem` gives any afsmc
:class:`~afsmc.control.Controller` as a discrete-time ``control.NonlinearIOSystem`` whose
update and output functions run the controller's compiled law.

==================  ==================================  ==========================================
signal              python-control name                 unit
==================  ==================================  ==========================================
plant states        ``w``, ``q``, ``theta``, ``z``      m/s, rad/s, rad, m (positive down)
plant input         ``delta`` (FIN_INPUT)               rad, the stern-plane angle delta_s
plant outputs       ``w``, ``q``, ``theta``, ``z``      the state itself (C = I, D = 0)
controller inputs   ``w``, ``q``, ``theta``, ``z``,     the measured state, the depth reference
                    ``z_ref``, ``theta_ref``            (m), the pitch reference (rad) that goes
                                                        with its rate
controller output   ``u_cmd`` (CONTROLLER_OUTPUT)       rad, the fin command before the fins
controller states   ``controller.state_names``          the law's state vector
==================  ==================================  ==========================================

**Timebase.** The plant is continuous (dt = 0) and the controller discrete (dt = its period);
python-control refuses to interconnect the two. Discretise the plant at the controller period
with a zero-order hold, ``control.c2d(plant, ctrl.dt, "zoh", name="auv")`` (give ``name``:
python-control otherwise renames it "auv$sampled"). This is exact for afsmc's own loop, which
holds the fin command between controller samples (:mod:`afsmc.sim.closed_loop`), up to the
error of its fixed-step RK4.

**Feedthrough.** The command of sample k depends on the measurement of sample k, as in afsmc's
loop: u(k) = h(x_c(k), y(k)), x_c(k+1) = f(x_c(k), y(k)). The output function therefore runs the
same step as the update function (on a copy of the state, which it discards): it has direct
feedthrough and no side effects. python-control resolves it by iterating the interconnection's
outputs (it calls the output function a few times a sample); that converges because the plant
has none (D = 0). A loop whose every element has feedthrough (a plant with D != 0) is an
algebraic loop, which python-control refuses ("algebraic loop detected"); a static actuator
between controller and plant is fine.

**A non-finite input** (a NaN measurement, a sensor dropout) is refused as
:meth:`Controller.step` refuses it: an :class:`~afsmc.errors.InputError` naming the input and
the time, which ends ``control.input_output_response``. (Inside an interconnection,
python-control maps the external inputs to the subsystems' with a matrix product, so a NaN in
one external input reaches every subsystem input: the message then lists them all.) An afsmc
controller never absorbs a dropout into its state; hold the last good measurement before the
controller if the loop must fly on.

**Operating point.** A StateSpace is in the coordinates of its LinearModel: deviations from
``model.operating_point`` (the origin for eq. (4), a trim for :func:`afsmc.design.linearize`).
Controllers work on absolute measurements and add their operating point's fin angle to the
command; ``to_iosystem(..., deviations=True)`` gives the same controller in deviations, to close
the loop around the linearisation about a trim.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..control.contract import INFO_SIZE, Controller
from ..design import Trim, linearize, trim
from ..errors import InputError, short_repr
from ..models import LinearModel, NonlinearModel
from ..models.linear import STATE_NAMES

#: The plant's input: the stern-plane angle delta_s (rad).
FIN_INPUT = "delta"
#: The controller system's output: the fin command (rad), before the fins' saturation, rate
#: limit and lag (afsmc's log column ``u_cmd``).
CONTROLLER_OUTPUT = "u_cmd"
#: The controller system's inputs: the measured [w, q, theta, z] and the two references.
CONTROLLER_INPUTS = STATE_NAMES + ("z_ref", "theta_ref")
#: The oldest python-control with ``nlsys`` and interconnection by signal names.
MIN_CONTROL_VERSION = (0, 10)
#: How to get python-control with afsmc.
INSTALL_HINT = "pip install 'afsmc[control]'"


class OptionalDependencyError(ImportError):
    """An optional library an afsmc interface needs is missing (or too old).

    Parameters
    ----------
    library : str
        The library's name, e.g. ``"python-control"``.
    needed : str
        The version needed, e.g. ``">= 0.10"``.
    found : str
        What was found: ``"not installed"`` or the version.
    """

    def __init__(self, library: str, needed: str, found: str):
        self.library, self.needed, self.found = library, needed, found
        super().__init__(f"this afsmc interface needs {library} {needed} (found: {found}); "
                         f"install it with: {INSTALL_HINT}")


def _version(text: str) -> tuple[int, ...]:
    """The leading numeric release of a version string ("0.10.2.dev3" -> (0, 10, 2))."""
    match = re.match(r"\d+(?:\.\d+)*", text)
    return tuple(int(p) for p in match.group(0).split(".")) if match else (0,)


def require_control():
    """The ``control`` module (python-control >= 0.10).

    Returns
    -------
    module
        ``control``, imported.

    Raises
    ------
    OptionalDependencyError (an ImportError)
        when python-control is not installed or older than 0.10; the message names
        ``pip install 'afsmc[control]'``.
    """
    needed = ">= " + ".".join(map(str, MIN_CONTROL_VERSION))
    try:
        import control
    except ImportError as exc:
        raise OptionalDependencyError("python-control", needed, "not installed") from exc
    found = str(getattr(control, "__version__", "0"))
    if _version(found) < MIN_CONTROL_VERSION:
        raise OptionalDependencyError("python-control", needed, f"version {found}")
    return control


def _system_name(name, key: str) -> str:
    """A python-control system name: a non-empty string without '.' (which separates the
    system from the signal in ``"sys.signal"``)."""
    if not (isinstance(name, str) and name.strip() and "." not in name):
        raise InputError("<argument>", key, "a system name: a non-empty string without '.'",
                         short_repr(name))
    return name


def _linear(model, operating_point) -> LinearModel:
    """The LinearModel ``to_statespace`` converts (see its docstring)."""
    if isinstance(model, LinearModel):
        if operating_point is not None:
            raise InputError("<argument>", "operating_point", "None for a LinearModel (it "
                             "is taken about model.operating_point already)",
                             short_repr(operating_point))
        return model
    if not isinstance(model, NonlinearModel):
        raise InputError("<argument>", "model", "a LinearModel (afsmc.models.linear_model, "
                         "afsmc.design.linearize) or a NonlinearModel", type(model).__name__)
    if operating_point is None:
        return linearize(model.params, trim(model.params, model.U))
    if not isinstance(operating_point, Trim):
        raise InputError("<argument>", "operating_point", "a Trim of the model "
                         "(afsmc.design.trim(params, U, ...)) or None (level-flight trim)",
                         type(operating_point).__name__)
    if not math.isclose(operating_point.U, model.U, rel_tol=1e-12):
        raise InputError("<argument>", "operating_point", f"a trim at the model's speed "
                         f"U = {model.U:g} m/s", f"a trim at {operating_point.U:g} m/s")
    try:
        return linearize(model.params, operating_point)
    except InputError as exc:                    # a trim of other parameters: name our key
        raise InputError("<argument>", "operating_point", exc.expected, exc.found) from None


def to_statespace(model, *, operating_point=None, name: str = "auv"):
    """The vehicle's linear heave-pitch-depth model as a continuous-time ``control.StateSpace``.

    x' = A x + B delta, y = x: eq. (4) of Chen et al. (2019), A = T^-1 A' and B = T^-1 B' of
    eq. (3) (:func:`afsmc.models.linear_model`), or the Jacobian of the nonlinear model about
    a trim (:func:`afsmc.design.linearize`). The paper's uncertainty of eq. (5) (Delta A(t),
    N n(t)) is time-varying and not part of it: this is the nominal model.

    Parameters
    ----------
    model : LinearModel or NonlinearModel
        A LinearModel is converted as it is (its ``operating_point``: the origin for eq. (4)).
        A NonlinearModel is first linearised about ``operating_point``.
    operating_point : Trim or None
        For a NonlinearModel only: the trim (:func:`afsmc.design.trim`, at the model's speed)
        to linearise about; None: its level-flight trim at ``model.U`` without loads. Must be
        None for a LinearModel.
    name : str
        The system's name in python-control (signals are ``"auv.z"``, ``"auv.delta"``).

    Returns
    -------
    control.StateSpace
        dt = 0; states and outputs ``w``, ``q``, ``theta``, ``z`` (m/s, rad/s, rad, m positive
        down; C = I, D = 0); input ``delta`` (the stern-plane angle delta_s, rad). The signals
        are deviations from the model's operating point (w0, 0, theta0, depth 0; fin0): zero
        offsets for eq. (4).

    Raises
    ------
    OptionalDependencyError (an ImportError)
        without python-control >= 0.10.
    InputError
        naming ``model``, ``operating_point`` or ``name`` when it is of the wrong kind, or a
        trim of other parameters or another speed; a NonlinearModel without a level-flight trim
        raises :class:`afsmc.design.NoTrimError`.
    """
    ct = require_control()
    name = _system_name(name, "name")
    lin = _linear(model, operating_point)
    labels = list(STATE_NAMES)
    return ct.ss(np.array(lin.A, dtype=float), np.array(lin.B, dtype=float).reshape(4, 1),
                 np.eye(4), np.zeros((4, 1)), states=labels, inputs=[FIN_INPUT],
                 outputs=labels, name=name)


def controller_state_names(controller: Controller) -> list[str]:
    """Names of the controller's state vector: its ``state_names`` when it gives one
    distinct name per entry, else python-control's ``x[k]`` (a controller whose
    ``STATE_NAMES`` has the wrong length raises TypeError from ``state_names``: a bug in
    its class, not a naming choice).

    Parameters
    ----------
    controller : Controller
        The controller.

    Returns
    -------
    list of str
        One name per entry of its state vector.
    """
    n = controller.state_size
    names = getattr(controller, "state_names", None)
    if (isinstance(names, (tuple, list)) and len(names) == n and len(set(names)) == n
            and all(isinstance(s, str) and s for s in names)):
        return list(names)
    return [f"x[{k}]" for k in range(n)]


class _Offsets(NamedTuple):
    """Added to the measurement (w0, 0, theta0, 0) and taken off the command (fin0)."""

    measurement: np.ndarray
    fin: float


@dataclass(frozen=True)
class SampledLaw:
    """One controller sample as python-control calls it: the compiled law of a Controller on
    the io system's (state, input) vectors.

    The call is the one :meth:`Controller.step` makes (``controller.law`` on copies of the
    measurement and state, zeroed ``info`` and ``scratch``; the same numbers, bit for bit,
    tested), with lighter checks (the vectors' lengths and finiteness) and no StepInfo: a
    fraction of step's per-call cost, and python-control calls it several times a sample.
    """

    law: Callable
    params: tuple
    dt: float
    scratch_size: int
    system: str
    state_labels: tuple[str, ...]
    offsets: _Offsets | None = None

    @classmethod
    def of(cls, controller: Controller, system: str, deviations: bool) -> "SampledLaw":
        op = controller.operating_point
        offsets = _Offsets(np.array([op.w, 0.0, op.theta, 0.0]), op.fin) if deviations else None
        return cls(controller.law, controller.params, float(controller.dt),
                   int(controller.scratch_size), system,
                   tuple(controller_state_names(controller)), offsets)

    def sample(self, t, x, u) -> tuple[float, np.ndarray]:
        """(fin command, new state) of one sample at time t from the controller state x and
        the input u = [w, q, theta, z, z_ref, theta_ref]."""
        state = np.array(x, dtype=float)
        inputs = np.asarray(u, dtype=float)
        if inputs.shape != (len(CONTROLLER_INPUTS),) or state.shape != (len(self.state_labels),):
            raise self._wrong_shape(inputs, state)
        if not (np.isfinite(inputs).all() and np.isfinite(state).all()):
            raise self._refusal(t, state, inputs)
        y = inputs[:4].copy()
        if self.offsets is not None:
            y += self.offsets.measurement
        cmd = self.law(self.params, y, float(inputs[4]), float(inputs[5]), self.dt, state,
                       np.zeros(INFO_SIZE), np.zeros(self.scratch_size))
        cmd = float(cmd)
        return (cmd - self.offsets.fin if self.offsets is not None else cmd), state

    def update(self, t, x, u, params=None) -> np.ndarray:
        """python-control's update function: the controller state after the sample."""
        return self.sample(t, x, u)[1]

    def output(self, t, x, u, params=None) -> np.ndarray:
        """python-control's output function: the sample's fin command (the state unchanged)."""
        return np.array([self.sample(t, x, u)[0]])

    def _wrong_shape(self, inputs, state) -> InputError:
        """The InputError of an input or state vector of the wrong length."""
        if inputs.shape != (len(CONTROLLER_INPUTS),):
            return InputError(f"<io system '{self.system}'>", "u", "the inputs "
                              f"[{', '.join(CONTROLLER_INPUTS)}]", f"shape {inputs.shape}")
        return InputError(f"<io system '{self.system}'>", "x", f"the controller state "
                          f"[{', '.join(self.state_labels)}]", f"shape {state.shape}")

    def _refusal(self, t, state, inputs) -> InputError:
        """The InputError of non-finite inputs or state entries: the key names the first, the
        message all of them (inside an interconnection python-control maps the external inputs
        with a matrix product, so one NaN reaches every subsystem input: 0 * nan = nan)."""
        bad = [(label, float(v)) for label, v in zip(CONTROLLER_INPUTS, inputs)
               if not math.isfinite(v)]
        bad += [(f"state {self.state_labels[k]}", float(state[k]))
                for k in np.flatnonzero(~np.isfinite(state))]
        key, value = bad[0]
        also = f" (non-finite: {', '.join(label for label, _ in bad)})" if len(bad) > 1 else ""
        return InputError(f"<io system '{self.system}'>", key, "a finite value (an afsmc "
                          "controller refuses a non-finite sample, as Controller.step does: "
                          "hold the last good measurement before it)",
                          f"{value!r} at t = {float(t):g} s{also}")


def to_iosystem(controller: Controller, *, name: str | None = None, deviations: bool = False):
    """An afsmc controller as a discrete-time ``control.NonlinearIOSystem`` (dt = its period).

    Each sample runs the controller's compiled law (:mod:`afsmc.control.contract`): the
    update function returns the law's new state, the output function the same step's fin
    command without keeping the state. The command depends on the current input (direct
    feedthrough, as in afsmc's loop; module docstring).

    Parameters
    ----------
    controller : afsmc.control.Controller
        Any of the eight (SMC eqs. (11)-(14), (30); AFSMC eqs. (29), (31); BoundaryLayerSMC;
        SuperTwistingSMC; PID; LQR; LQI; ADRC) or a user's own.
    name : str or None
        The system's name in python-control; None: ``controller.name`` ("afsmc", "lqi", ...).
    deviations : bool
        False (default): inputs and output in afsmc's absolute coordinates, the controller as
        afsmc flies it. True: measurement and command as deviations from the controller's
        operating point (w0, 0, theta0, 0; fin0), the coordinates of
        ``to_statespace(linearize(params, trim))`` (identical for a controller designed about
        the origin).

    Returns
    -------
    control.NonlinearIOSystem
        dt = ``controller.dt``; inputs ``w``, ``q``, ``theta``, ``z`` (the measured state, SI,
        rad), ``z_ref`` (m) and ``theta_ref`` (rad); output ``u_cmd`` (rad, before the fins);
        states ``controller.state_names`` (else ``x[k]``), whose initial value is
        ``controller.init()``. A non-finite input or state raises an InputError naming it and
        the time (module docstring).

    Raises
    ------
    OptionalDependencyError (an ImportError)
        without python-control >= 0.10.
    InputError
        naming ``controller``, ``name`` or ``deviations`` when it is of the wrong kind.
    """
    ct = require_control()
    if not isinstance(controller, Controller):
        raise InputError("<argument>", "controller", "an afsmc.control.Controller (AFSMC, "
                         "SMC, PID, LQI, ...; scenario.controller())", type(controller).__name__)
    name = _system_name(controller.name if name is None else name, "name")
    if not isinstance(deviations, bool):
        raise InputError("<argument>", "deviations", "True or False", short_repr(deviations))
    law = SampledLaw.of(controller, name, deviations)
    return ct.nlsys(law.update, law.output, inputs=list(CONTROLLER_INPUTS),
                    outputs=[CONTROLLER_OUTPUT], states=list(law.state_labels),
                    dt=law.dt, name=name)
