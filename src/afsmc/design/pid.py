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

The signs of b (the parameter set's M_uu_ds) carry into the gains, so a positive fin angle
always acts the way the parameter set says.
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
    w_theta, zeta, ki_ratio : float
        The inner loop's design values (PID-3): w_n (rad/s), damping ratio, Ki / (w_n Kp).
    T_f : float
        Derivative (pitch-rate) filter time constant, s (0: none).
    w_ref : float
        Reference filter frequency, rad/s (0: none).
    a_q, a_theta, b : float
        The pitch channel q' = a_q q + a_theta theta + b delta (from the linear model).
    method : str
        ``"pitch_channel"`` (PID-3) or ``"heave_pitch"`` (PID-4).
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


def pid_design(model: LinearModel, *, Kp_z: float, T_z: float, theta_max: float,
               w_theta: float, zeta: float, ki_ratio: float = 0.1, T_f: float = 0.0,
               w_ref: float = 0.0, method: str = "heave_pitch") -> PIDDesign:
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
        Inner-loop natural frequency w_n, rad/s (> 0).
    zeta : float
        Inner-loop damping ratio (> 0).
    ki_ratio : float
        Integral pole at ki_ratio w_n (>= 0; 0: no inner integral).
    T_f : float
        Pitch-rate filter time constant, s (>= 0; 0: none).
    w_ref : float
        Reference filter frequency, rad/s (>= 0; 0: none).
    method : str
        ``"heave_pitch"`` (PID-4) or ``"pitch_channel"`` (PID-3).

    Returns
    -------
    PIDDesign
        The gains, the design values and the inner loop's poles on the heave-pitch model.

    Raises
    ------
    DesignError
        For gains that are not finite and positive, an unknown method, a pitch channel with
        no fin authority, or heave-pitch poles that cannot be placed.
    """
    for key, value, inf_ok, zero_ok in (("Kp_z", Kp_z, False, False), ("T_z", T_z, True, False),
                                        ("theta_max", theta_max, False, False),
                                        ("w_theta", w_theta, False, False),
                                        ("zeta", zeta, False, False),
                                        ("ki_ratio", ki_ratio, False, True),
                                        ("T_f", T_f, False, True), ("w_ref", w_ref, False, True)):
        require_number("pid_design", key, value, zero=zero_ok, inf=inf_ok)
    if theta_max > math.pi / 2:
        raise DesignError(f"pid_design: theta_max must be at most pi/2 rad, found {theta_max}")
    if method not in PID_METHODS:
        raise DesignError(f"pid_design: method must be one of {PID_METHODS}, found {method!r}")
    A, B = np.asarray(model.A), np.asarray(model.B)
    a_q, a_theta, b = float(A[1, 1]), float(A[1, 2]), float(B[1])
    if not (math.isfinite(b) and abs(b) > 1e-12):
        raise DesignError(f"pid_design: the fin has no pitch authority (B[q] = {b})")
    if method == "pitch_channel":
        Kp = (w_theta**2 + a_theta) / b
        Kd = (2.0 * zeta * w_theta + a_q) / b
        Ki = ki_ratio * w_theta * Kp
    else:
        Kp, Kd, Ki = _place_heave_pitch(A, B, w_theta, zeta, ki_ratio)
    poles = np.sort_complex(np.linalg.eigvals(_inner_loop(A, B, Kp, Kd, Ki, ki_ratio > 0)))
    poles.setflags(write=False)
    return PIDDesign(float(Kp_z), float(T_z), float(theta_max), float(Kp), float(Kd), float(Ki),
                     float(w_theta), float(zeta), float(ki_ratio), float(T_f), float(w_ref),
                     a_q, a_theta, b, method, poles, bool(np.all(poles.real < 0)),
                     model.operating_point)


PID_METHODS = ("pitch_channel", "heave_pitch")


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


#: Named gain sets (angles in degrees in the ``*_deg`` keys). ``fossen_remus100``: the values
#: Fossen publishes for REMUS 100 (handbook ch. 16 and MSS ``SIMremus100``; ../baselines.md):
#: Kp_z = 0.1, T_z = 100 s, theta_max = 30 deg, inner loop w_n = 0.8 rad/s, zeta = 0.8,
#: Ki = Kp w_n / 10 by his rule (PID-3), reference filter 0.05 rad/s. ``tuned``: the best IAE
#: of a grid over (Kp_z, T_z, w_theta) with (PID-4) on nonlinear_step_remedies
#: (tools/tune_pid_preset.py; docs/controllers.md). Fitted to that scenario, not general.
PID_PRESETS: dict[str, dict] = {
    "fossen_remus100": {"Kp_z": 0.1, "T_z": 100.0, "theta_max_deg": 30.0, "w_theta": 0.8,
                        "zeta": 0.8, "ki_ratio": 0.1, "T_f": 0.0, "w_ref": 0.05,
                        "method": "pitch_channel"},
    "tuned": {"Kp_z": 0.4, "T_z": 5.0, "theta_max_deg": 30.0, "w_theta": 1.6,
              "zeta": 0.8, "ki_ratio": 0.1, "T_f": 0.0, "w_ref": 0.0, "method": "heave_pitch"},
}
