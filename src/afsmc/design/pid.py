"""The successive-loop PID depth autopilot (Fossen, *Handbook of Marine Craft Hydrodynamics
and Motion Control*, 2nd ed., Wiley 2021, ch. 16; his MSS ``SIMremus100`` example).

Outer loop, depth to pitch command (NED: z down, theta nose up; deeper needs nose down):

    theta_d = sat( Kp_z [ (z - z_d) + (1 / T_z) int (z - z_d) dt ],  theta_max )      (PID-1)

Inner loop, pitch to stern plane, derivative on the measured pitch rate:

    delta = -Kp_theta (theta - theta_d) - Kd_theta q_f - Ki_theta int (theta - theta_d) dt  (PID-2)

with q_f the pitch rate through a first-order filter of time constant T_f (0: none) and z_d the
reference through a first-order low-pass filter of frequency w_ref (0: none).

Inner-loop gains, two methods (``method``):

* ``"pitch_channel"``: Fossen's PID pole-placement rule for a mass-damper-spring
  (Kp = m w_n^2 - k, Kd = 2 zeta w_n m - d, Ki = (w_n / 10) Kp) on the pitch channel of the
  linear model of eq. (4), q' = a_q q + a_theta theta + b delta, divided through by m55 and by
  the fin's pitch authority b; the heave coupling a_w w is neglected:

      Kp_theta = (w_n^2 + a_theta) / b,   Kd_theta = (2 zeta w_n + a_q) / b,
      Ki_theta = ki_ratio w_n Kp_theta                                               (PID-3)

* ``"heave_pitch"``: the same targets placed exactly on the coupled heave-pitch dynamics
  [w, q, theta, int (theta - theta_d)] of eq. (4): the closed-loop characteristic polynomial
  is affine in (Kp, Kd, Ki) (a rank-one feedback), so the four equations

      det(sI - A_cl) = (s^2 + 2 zeta w_n s + w_n^2)(s + ki_ratio w_n)(s + p4)          (PID-4)

  are linear in (Kp, Kd, Ki, p4): the dominant pair and the integral pole are placed, the
  fourth pole p4 falls where it must (reported). Without the integral (ki_ratio = 0), the
  pair is placed and the third pole reported.

On REMUS-class vehicles the neglected Munk moment (M_uw > 0) matters: (PID-3) at
w_n = 0.8 rad/s leaves the heave-pitch loop of chen2019 unstable at 1.5 m/s (poles
0.24 +- 0.56j), which (PID-4) avoids (docs/controllers.md). Both methods report the poles on the
heave-pitch model (``inner_poles``) and whether they are stable.

* ``"given"``: the pitch gains are stated, not designed (a published autopilot's), as
  magnitudes in the convention of Fossen's REMUS 100 autopilot (a positive fin angle pitches
  the nose down): delta = Kp (theta - theta_d) + Kd q + Ki int (theta - theta_d) + K_w w.
  They are carried into the form (PID-2) with the sign of the fin's pitch authority b, and the
  pitch channel's natural frequency and damping they give are reported as ``w_theta`` and
  ``zeta`` (b Kp = w_n^2 + a_theta, b Kd = 2 zeta w_n + a_q).

Any method may add heave-velocity feedback, -K_w (w - w_0) in (PID-2) (Fossen's REMUS 100
autopilot in PythonVehicleSimulator has K_w = 5 rad per m/s); the designs place their poles
on the heave-pitch dynamics with that loop closed.

The signs of b (the parameter set's M_uu_ds) carry into the gains, so a positive fin angle
always acts the way the parameter set says. A gain of (PID-3) of the other sign (b K < 0)
does not oppose its error: the vehicle's own pitch stiffness a_theta (its metacentric
restoring, z_G W, about a trim) or damping a_q is larger than the target asks for, the rule
answers by cancelling it, and Ki = ki_ratio w_n Kp makes the pitch integral positive feedback
on the coupled plant. ``"pitch_channel"`` refuses such gains, naming the gain and the remedy (a
higher w_n, or ``"heave_pitch"``). (PID-4) places the poles on the coupled model, where a gain
of either sign is what those poles need; whether the loop is stable is ``inner_stable``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..models import ORIGIN, LinearModel, OperatingPoint
from .checks import require_number


@dataclass(frozen=True)
class PIDDesign:
    """Result of :func:`pid_design` (SI units, radians).

    Attributes
    ----------
    Kp_z : float
        Outer-loop (PID-1) gain, rad/m.
    T_z : float
        Outer-loop integral time, s (inf: no integral).
    theta_max : float
        Pitch command limit, rad.
    Kp_theta, Kd_theta, Ki_theta : float
        Inner-loop (PID-2) gains, fin rad per pitch rad (Kd_theta in s, Ki_theta in 1/s).
    K_w : float
        Heave-velocity feedback of (PID-2), fin rad per m/s, with the sign of the fin (0:
        none).
    w_theta, zeta, ki_ratio : float
        The inner loop's design values (PID-3): w_n (rad/s), damping ratio, Ki / (w_n Kp);
        for ``"given"`` gains, those the pitch channel has with them (w_theta NaN when the
        gains leave it without stiffness).
    T_f : float
        Derivative (pitch-rate) filter time constant, s (0: none).
    w_ref : float
        Reference filter frequency, rad/s (0: none).
    a_q, a_theta, b : float
        The pitch channel q' = a_q q + a_theta theta + b delta (from the linear model).
    method : str
        ``"pitch_channel"`` (PID-3), ``"heave_pitch"`` (PID-4) or ``"given"``.
    inner_poles : ndarray
        Poles of the inner loop on the heave-pitch dynamics [w, q, theta(, int)] of
        eq. (4), sorted.
    inner_stable : bool
        All of them in the open left half-plane.
    operating_point : OperatingPoint
        The model's (its controller's default).
    """

    Kp_z: float
    T_z: float
    theta_max: float
    Kp_theta: float
    Kd_theta: float
    Ki_theta: float
    w_theta: float
    zeta: float
    ki_ratio: float
    T_f: float
    w_ref: float
    a_q: float
    a_theta: float
    b: float
    method: str
    inner_poles: np.ndarray
    inner_stable: bool
    operating_point: OperatingPoint = ORIGIN
    K_w: float = 0.0


def pid_design(model: LinearModel, *, Kp_z: float, T_z: float, theta_max: float,
               w_theta: float | None = None, zeta: float | None = None,
               ki_ratio: float = 0.1, T_f: float = 0.0, w_ref: float = 0.0,
               method: str = "heave_pitch", K_w: float = 0.0,
               gains: tuple[float, float, float] | None = None) -> PIDDesign:
    """Gains of (PID-1)-(PID-4) for ``model`` (see the module docstring).

    ``T_z = inf`` turns the outer integral off, ``ki_ratio = 0`` the inner one.

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4) (the pitch channel and, for ``"heave_pitch"``, the
        heave-pitch block); its operating point is kept.
    Kp_z : float
        Outer-loop gain of (PID-1), rad/m (finite, > 0).
    T_z : float
        Outer-loop integral time, s (> 0; inf: no integral).
    theta_max : float
        Pitch command limit, rad (> 0, at most pi/2).
    w_theta : float
        Inner-loop natural frequency w_n, rad/s (> 0); not with ``"given"``.
    zeta : float
        Inner-loop damping ratio (> 0); not with ``"given"``.
    ki_ratio : float
        Integral pole at ki_ratio w_n (>= 0; 0: no inner integral); not used by
        ``"given"``.
    T_f : float
        Pitch-rate filter time constant, s (>= 0; 0: none).
    w_ref : float
        Reference filter frequency, rad/s (>= 0; 0: none).
    method : str
        ``"heave_pitch"`` (PID-4), ``"pitch_channel"`` (PID-3) or ``"given"``.
    K_w : float
        Heave-velocity feedback, fin rad per m/s (>= 0, in Fossen's convention: a magnitude,
        carried in with the sign of the fin; module docstring).
    gains : tuple of float, optional
        ``"given"`` only, and required there: (Kp, Kd, Ki) of the pitch loop, each >= 0, in
        Fossen's convention (module docstring).

    Returns
    -------
    PIDDesign
        The gains, the design values and the inner loop's poles on the heave-pitch model.

    Raises
    ------
    DesignError
        For gains that are not finite and positive, an unknown method, a pitch channel with
        no fin authority, heave-pitch poles that cannot be placed, or a designed pitch gain
        of the sign that does not oppose its error (module docstring).
    """
    if method not in PID_METHODS:
        raise DesignError(f"pid_design: method must be one of {PID_METHODS}, found {method!r}")
    given = method == "given"
    if given:
        if gains is None or w_theta is not None or zeta is not None:
            raise DesignError("pid_design: method 'given' takes the pitch gains (Kp, Kd, Ki) "
                              "as gains=..., and no w_theta or zeta; found "
                              f"gains={gains!r}, w_theta={w_theta!r}, zeta={zeta!r}")
        if not (isinstance(gains, (tuple, list)) and len(gains) == 3):
            raise DesignError(f"pid_design: gains must be (Kp, Kd, Ki), found {gains!r}")
        for key, value in zip(("Kp", "Kd", "Ki"), gains):
            require_number("pid_design", f"gains {key}", value, zero=True)
    elif gains is not None:
        raise DesignError(f"pid_design: gains are given only with method 'given', not "
                          f"{method!r}")
    checked = [("Kp_z", Kp_z, False, False), ("T_z", T_z, True, False),
               ("theta_max", theta_max, False, False), ("T_f", T_f, False, True),
               ("w_ref", w_ref, False, True), ("K_w", K_w, False, True)]
    if not given:
        checked += [("w_theta", w_theta, False, False), ("zeta", zeta, False, False),
                    ("ki_ratio", ki_ratio, False, True)]
    for key, value, inf_ok, zero_ok in checked:
        require_number("pid_design", key, value, zero=zero_ok, inf=inf_ok)
    if theta_max > math.pi / 2:
        raise DesignError(f"pid_design: theta_max must be at most pi/2 rad, found {theta_max}")
    A, B = np.asarray(model.A), np.asarray(model.B)
    a_q, a_theta, b = float(A[1, 1]), float(A[1, 2]), float(B[1])
    if not (math.isfinite(b) and abs(b) > 1e-12):
        raise DesignError(f"pid_design: the fin has no pitch authority (B[q] = {b})")
    sign = math.copysign(1.0, b)
    k_w = sign * float(K_w)
    A_w = _with_heave_feedback(A, B, k_w)
    if given:
        Kp, Kd, Ki = (sign * float(g) for g in gains)
        stiff = b * Kp - a_theta
        w_theta = math.sqrt(stiff) if stiff > 0 else math.nan
        zeta = (b * Kd - a_q) / (2.0 * w_theta) if stiff > 0 else math.nan
        ki_ratio = Ki / (w_theta * Kp) if stiff > 0 and Kp != 0 else math.nan
    elif method == "pitch_channel":
        Kp = (w_theta**2 + a_theta) / b
        Kd = (2.0 * zeta * w_theta + a_q) / b
        Ki = ki_ratio * w_theta * Kp
    else:
        Kp, Kd, Ki = _place_heave_pitch(A_w, B, w_theta, zeta, ki_ratio)
    if method == "pitch_channel":
        _refuse_gains_that_do_not_oppose(method, b, a_q, a_theta, w_theta, zeta,
                                         {"Kp_theta": Kp, "Kd_theta": Kd, "Ki_theta": Ki})
    integral = Ki != 0.0
    poles = np.sort_complex(np.linalg.eigvals(_inner_loop(A_w, B, Kp, Kd, Ki, integral)))
    poles.setflags(write=False)
    return PIDDesign(float(Kp_z), float(T_z), float(theta_max), float(Kp), float(Kd), float(Ki),
                     float(w_theta), float(zeta), float(ki_ratio), float(T_f), float(w_ref),
                     a_q, a_theta, b, method, poles, bool(np.all(poles.real < 0)),
                     model.operating_point, k_w)


def _with_heave_feedback(A, B, k_w: float) -> np.ndarray:
    """A with the heave-velocity loop delta = -k_w w closed (k_w 0: A itself)."""
    if k_w == 0.0:
        return A
    out = np.array(A, dtype=float)
    out[:, 0] -= B * k_w
    return out


def _refuse_gains_that_do_not_oppose(method: str, b: float, a_q: float, a_theta: float,
                                     w_theta: float, zeta: float, gains: dict) -> None:
    """DesignError when a designed pitch gain has the sign that does not oppose its error
    (b K < 0, module docstring), naming it, why, and what would design a loop that does."""
    for name, value in gains.items():
        if b * value >= 0.0:
            continue
        if name in ("Kp_theta", "Ki_theta"):
            why = (f"the pitch stiffness of the model, -a_theta = {-a_theta:.4g} 1/s^2 (its "
                   f"restoring moment about the design point), exceeds w_theta^2 = "
                   f"{w_theta ** 2:.4g}: the rule Kp = (w_n^2 + a_theta) / b cancels it, and "
                   "Ki = ki_ratio w_n Kp turns the pitch integral into positive feedback; "
                   f"use w_theta > {math.sqrt(max(-a_theta, 0.0)):.4g} rad/s or method = "
                   "\"heave_pitch\"")
        else:
            why = (f"the pitch damping of the model, -a_q = {-a_q:.4g} 1/s, exceeds "
                   f"2 zeta w_theta = {2 * zeta * w_theta:.4g}; use a higher w_theta or zeta, "
                   "or method = \"heave_pitch\"")
        raise DesignError(f"pid_design ({method}): {name} = {value:.4g} has the sign that "
                          f"does not oppose its error (fin authority b = {b:.4g}): {why}")


PID_METHODS = ("pitch_channel", "heave_pitch", "given")


def _heave_pitch(A, B, integral: bool) -> tuple[np.ndarray, np.ndarray]:
    """[w, q, theta(, int (theta - theta_d))] of eq. (4) and its fin column (z does not feed
    back: its column of A is zero)."""
    n = 4 if integral else 3
    A4 = np.zeros((n, n))
    A4[:3, :3] = A[:3, :3]
    if integral:
        A4[3, 2] = 1.0
    B4 = np.zeros(n)
    B4[:3] = B[:3]
    return A4, B4


def _feedback(n: int, Kp: float, Kd: float, Ki: float) -> np.ndarray:
    """delta = -k x on [w, q, theta(, int)]: k = [0, Kd, Kp(, Ki)]."""
    return np.array([0.0, Kd, Kp, Ki][:n])


def _inner_loop(A, B, Kp, Kd, Ki, integral: bool) -> np.ndarray:
    A4, B4 = _heave_pitch(A, B, integral)
    return A4 - np.outer(B4, _feedback(len(B4), Kp, Kd, Ki))


def _place_heave_pitch(A, B, w, zeta, ki_ratio) -> tuple[float, float, float]:
    """Solve (PID-4) for (Kp, Kd, Ki) (module docstring)."""
    integral = ki_ratio > 0
    A4, B4 = _heave_pitch(A, B, integral)
    n = len(B4)
    a = np.poly(A4)
    unit = {"Kp": (1.0, 0.0, 0.0), "Kd": (0.0, 1.0, 0.0), "Ki": (0.0, 0.0, 1.0)}
    names = ["Kp", "Kd"] + (["Ki"] if integral else [])
    cols = [np.poly(A4 - np.outer(B4, _feedback(n, *unit[k]))) - a for k in names]
    E = np.array([1.0, 2.0 * zeta * w, w * w])
    if integral:
        E = np.convolve(E, [1.0, ki_ratio * w])
    # desired = E(s) (s + p): coefficients E[1:] + p E[:-1] ... ; unknowns gains and p
    M = np.column_stack([c[1:] for c in cols] + [-E])
    rhs = np.r_[E[1:], 0.0] - a[1:]
    try:
        sol = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        raise DesignError("pid_design: the heave-pitch poles cannot be placed with a pitch "
                          "PID on this model") from None
    Kp, Kd = float(sol[0]), float(sol[1])
    Ki = float(sol[2]) if integral else 0.0
    return Kp, Kd, Ki


#: Named gain sets (angles in degrees in the ``*_deg`` keys).
#:
#: ``fossen_remus100``: Fossen's own REMUS 100 depth autopilot as PythonVehicleSimulator ships
#: it (``remus100.depthHeadingAutopilot``, commit c717e07; tests/data/parity/
#: remus100_fossen_parameters.md, s. 9): Kp_z = 0.1 rad/m, T_z = 100 s, a depth-command
#: filter of 0.02 rad/s, and the stated pitch gains Kp 5, Kd 2 s, Ki 0.3 1/s with heave-velocity
#: feedback K_w 5 rad per m/s (method ``"given"``). theta_max = 30 deg is afsmc's limit (his
#: law has none). It reproduces his closed-loop trace (tests/test_sixdof_kernel.py).
#:
#: ``fossen_rule``: his pole-placement rule instead of stated gains (handbook ch. 16; the MSS
#: MATLAB ``SIMremus100`` sets the pitch gains from M55 w_n^2 and 2 zeta w_n M55): w_n = 0.8
#: rad/s, zeta = 0.8, Ki = Kp w_n / 10 (PID-3), reference filter 0.05 rad/s. Until 2026-12 this
#: set was called ``fossen_remus100``; its pitch gains on prestero2001 are about 12 times
#: smaller than his autopilot's, and it has no heave-velocity feedback.
#:
#: ``tuned``: the best IAE of a grid over (Kp_z, T_z, w_theta) with (PID-4) on
#: nonlinear_step_remedies (tools/tune_pid_preset.py; docs/controllers.md). Fitted to that
#: scenario, not general.
PID_PRESETS: dict[str, dict] = {
    "fossen_remus100": {"Kp_z": 0.1, "T_z": 100.0, "theta_max_deg": 30.0, "Kp_theta": 5.0,
                        "Kd_theta": 2.0, "Ki_theta": 0.3, "K_w": 5.0, "T_f": 0.0,
                        "w_ref": 0.02, "method": "given"},
    "fossen_rule": {"Kp_z": 0.1, "T_z": 100.0, "theta_max_deg": 30.0, "w_theta": 0.8,
                    "zeta": 0.8, "ki_ratio": 0.1, "T_f": 0.0, "w_ref": 0.05,
                    "method": "pitch_channel"},
    "tuned": {"Kp_z": 0.4, "T_z": 5.0, "theta_max_deg": 30.0, "w_theta": 1.6,
              "zeta": 0.8, "ki_ratio": 0.1, "T_f": 0.0, "w_ref": 0.0, "method": "heave_pitch"},
}
#: The keys of the stated pitch gains of method "given" (Fossen's convention, magnitudes).
GIVEN_GAINS = ("Kp_theta", "Kd_theta", "Ki_theta")
#: The keys that only the designed methods take.
DESIGNED_KEYS = ("w_theta", "zeta", "ki_ratio")
