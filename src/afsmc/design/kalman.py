"""A depth-plane Kalman filter with disturbance states: its design (discretisation, steady
state, trim target), for a compiled filter to run.

**Model.** On the linear model x' = A x + B u of eq. (4) (x = [w, q, theta, z], u the stern
plane, :func:`afsmc.models.linear_model`), a constant external heave force Z0 (N) and pitch
moment M0 (N m) (``Disturbance.heave_force``, ``.pitch_moment``) enter as generalised forces,
through the inverse of the mass matrix T = blkdiag(R, I) of eq. (3): the linear plant adds
R^-1 [Z0, M0] to [w', q'] (:func:`afsmc.sim.plant.linear_derivative`), the nonlinear one adds
Z_ext, M_ext to the heave force and pitch moment it multiplies by the inverse of its mass
matrix (:func:`afsmc.models.nonlinear.nonlinear_rhs`; the same matrix when x_G = 0). So

    x' = A x + B u + E d,   E = T^-1[:, :2] (4x2),   d = [dZ, dM]                  (KF-1)

The filter augments the state with d, modelled as a random walk, s = [w, q, theta, z, dZ, dM]:

    s' = Ac s + Bc u + n,   Ac = [[A, E], [0, 0]],   Bc = [B, 0, 0],
    E[n(t) n(t')^T] = Qc delta(t - t'),
    Qc = diag(a_w^2, a_q^2, 0, 0, f_Z^2, f_M^2)                                     (KF-2)

with a_w, a_q (``heave_accel``, ``pitch_accel``) white accelerations on w' and q' *directly*
(the noise input matrix G is the identity: they are not passed through T^-1, so a_w and a_q
are in the units of w' and q', and a_w^2 t, a_q^2 t are the variances of the velocity random
walks they make) and f_Z, f_M (``heave_force_walk``, ``pitch_moment_walk``) the random walks
of the offsets (the variance of dZ grows by f_Z^2 per second). A constant vertical current,
which enters z' only (eq. (2)), is not a state of this filter.

**Discretisation** at the filter period dt, exactly, with a zero-order hold on u:

    expm([[Ac, Bc], [0, 0]] dt) = [[Ad, Bd], [0, 1]]                                (KF-3)

and the process noise by Van Loan's method (C. F. Van Loan, "Computing integrals involving
the matrix exponential", IEEE Trans. Autom. Control 23(3) (1978) 395-404):

    expm([[-Ac, Qc], [0, Ac^T]] dt) = [[F11, F12], [0, F22]],
    Ad = F22^T,   Qd = F22^T F12 = int_0^dt expm(Ac t) Qc expm(Ac t)^T dt           (KF-4)

**Measurements**, all four states (DVL heave velocity, gyro, AHRS pitch, pressure depth):

    y = H s + v,   H = [I4, 0],   R = diag(sigma_w^2, sigma_q^2, sigma_theta^2, sigma_z^2)
                                                                                     (KF-5)

**Steady state.** The a-priori covariance P- is the stabilising solution of the discrete
algebraic Riccati equation (scipy.linalg.solve_discrete_are on the dual system)

    P- = Ad (P- - P- H^T (H P- H^T + R)^-1 H P-) Ad^T + Qd                         (KF-6)

with the gain and a-posteriori covariance

    K = P- H^T (H P- H^T + R)^-1 (6x4),   P+ = (I - K H) P-                         (KF-7)

and the estimator poles eig((I - K H) Ad) (the a-posteriori error e+_{k+1} = (I - K H) Ad e+_k
without noise), all inside the unit circle. :func:`steady_gain_by_iteration` reaches (KF-6) by
iterating the recursion itself, with the sequential scalar updates a compiled filter runs
(:func:`sequential_update`: for a diagonal R, the same update as the joint one).

**Offset-free trim target.** For a constant disturbance d, level flight at the reference depth
(q = 0, z' = w - U theta = 0, the last row of eq. (4)) with w' = q' = 0:

    rows w', q' of  A [U theta, 0, theta, z] + B u + E d = 0,
    solved for (theta, u):  [w_ss, theta_ss, u_ss]^T = G_trim d   (G_trim 3x2)      (KF-8)

a controller that regulates about (w_ss, 0, theta_ss, z_ref; u_ss) with the estimated d holds
the depth without an offset.

**Default noise** (:class:`KalmanNoise`): z 0.02 m (the depth noise of ArduSub's SITL for the
BlueROV2's MS5837-30BA, ArduPilot PR 9165), w 0.026 m/s (the DVL of the HoloOcean example
configuration, at 20 Hz; taken per sample at the filter's rate), q and theta assumptions (a
MEMS attitude and heading reference, not from a source). The process densities are tuning
choices, set so that a +10 N heave-force offset on REMUS (``chen2019``, 1.5 m/s, 10 Hz) is
estimated to within 5 % in 4.5 s (tested: under 10 s), the estimate's steady-state standard
deviation 0.67 N. They are in newtons, so they suit vehicles of REMUS's size: on the 5 t NPS
AUV II (``npsauv2``) the same walks make the slowest estimator pole 0.99996 (a time constant
of about 40 min). With these attitude figures the DVL adds little: z' = w - U theta gives w
from depth and pitch (the offsets are observable without it; the standard deviation of dZ
0.69 N without it).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from ..errors import DesignError, InputError
from ..models import ORIGIN, LinearModel, OperatingPoint

#: Names of the augmented state s of (KF-2), and of the measured channels of (KF-5).
STATE_NAMES = ("w", "q", "theta", "z", "dZ", "dM")
CHANNEL_NAMES = ("w", "q", "theta", "z")
N_STATE, N_CHANNEL = 6, 4
#: The rows of H of (KF-5) without the DVL (w): q, theta, z.
ROWS_WITHOUT_DVL = (1, 2, 3)
#: The trim target's 2x2 system of (KF-8) is refused as singular above this condition number.
MAX_TRIM_CONDITION = 1e12
#: An estimator pole is taken as inside the unit circle when |pole| < 1 - POLE_MARGIN: one
#: closer is on it to rounding (a mode no noise drives: the gain on it is 0, e.g. the offsets
#: without their random walks), with a time constant of more than 1e9 periods.
POLE_MARGIN = 1e-9
#: :func:`steady_gain_by_iteration`'s default limit of Riccati steps.
MAX_RICCATI_ITERATIONS = 100_000


def _require(key: str, value, *, zero: bool) -> float:
    """``value`` as a float, or InputError naming ``noise.<key>``."""
    ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
          and math.isfinite(value) and (value >= 0 if zero else value > 0))
    if not ok:
        expected = "a finite number >= 0" if zero else (
            "a finite number > 0 (a measurement standard deviation: the filter needs R > 0; "
            "0 would be a perfect sensor)")
        raise InputError("<argument>", f"noise.{key}", expected, repr(value))
    return float(value)


@dataclass(frozen=True)
class KalmanNoise:
    """The noise of the filter's model (KF-2) and measurements (KF-5).

    Process noise densities (>= 0, finite): sqrt of the intensity q of white noise n with
    E[n(t) n(t')] = q delta(t - t'). Measurement standard deviations (> 0, finite): per
    sample, at the filter's period.

    Parameters
    ----------
    heave_accel : float
        a_w, white acceleration on w', m/s^2/sqrt(Hz) (= m/s/sqrt(s)). Default 0.01: a tuning
        choice (the heave velocity the linear model cannot explain).
    pitch_accel : float
        a_q, white angular acceleration on q', rad/s^2/sqrt(Hz). Default 0.01: a tuning
        choice.
    heave_force_walk : float
        f_Z, random walk of the heave-force offset dZ, N/sqrt(s). Default 0.5: a tuning choice,
        fast enough that a +10 N offset on REMUS (``chen2019``, 1.5 m/s, 10 Hz) is estimated
        to 5 % in 4.5 s, with a steady-state standard deviation of the estimate of 0.67 N.
    pitch_moment_walk : float
        f_M, random walk of the pitch-moment offset dM, N m/sqrt(s). Default 0.2: a tuning
        choice (a 2 N m offset to 5 % in 3 s there, standard deviation 0.21 N m).
    w_std : float
        sigma_w, DVL heave velocity, m/s. Default 0.026 (HoloOcean example DVL configuration,
        at 20 Hz).
    q_std : float
        sigma_q, pitch rate, rad/s. Default 0.005 (about 0.29 deg/s): an assumption (a MEMS
        gyro), not from a source.
    theta_std : float
        sigma_theta, pitch, rad. Default 0.003 (about 0.17 deg): an assumption (a MEMS AHRS),
        not from a source.
    z_std : float
        sigma_z, pressure depth, m. Default 0.02 (ArduSub SITL, BlueROV2 MS5837-30BA,
        ArduPilot PR 9165).

    Raises
    ------
    InputError
        On creation, naming ``noise.<key>``: a density that is negative, not finite or not a
        number; a standard deviation that is not > 0 (0 included: R must be > 0).
    """

    heave_accel: float = 0.01
    pitch_accel: float = 0.01
    heave_force_walk: float = 0.5
    pitch_moment_walk: float = 0.2
    w_std: float = 0.026
    q_std: float = 0.005
    theta_std: float = 0.003
    z_std: float = 0.02

    #: The process noise densities (>= 0) and the measurement standard deviations (> 0).
    PROCESS_KEYS = ("heave_accel", "pitch_accel", "heave_force_walk", "pitch_moment_walk")
    MEASUREMENT_KEYS = ("w_std", "q_std", "theta_std", "z_std")

    def __post_init__(self):
        for key in self.PROCESS_KEYS:
            object.__setattr__(self, key, _require(key, getattr(self, key), zero=True))
        for key in self.MEASUREMENT_KEYS:
            object.__setattr__(self, key, _require(key, getattr(self, key), zero=False))

    @property
    def Qc(self) -> np.ndarray:
        """The continuous process noise intensity (6, 6) of (KF-2):
        diag(a_w^2, a_q^2, 0, 0, f_Z^2, f_M^2)."""
        return np.diag([self.heave_accel**2, self.pitch_accel**2, 0.0, 0.0,
                        self.heave_force_walk**2, self.pitch_moment_walk**2])

    @property
    def R(self) -> np.ndarray:
        """The measurement variances (4,) of (KF-5): [sigma_w^2, sigma_q^2, sigma_theta^2,
        sigma_z^2]."""
        return np.array([self.w_std, self.q_std, self.theta_std, self.z_std]) ** 2


@dataclass(frozen=True)
class KalmanDesign:
    """Result of :func:`kalman_design` (state s = [w, q, theta, z, dZ, dM], SI units).

    Attributes
    ----------
    Ac : ndarray (6, 6)
        The continuous augmented model of (KF-2).
    Bc : ndarray (6,)
        Its input vector [B, 0, 0].
    E : ndarray (4, 2)
        T^-1[:, :2]: the forces [dZ, dM] into [w', q', theta', z'] (KF-1).
    Qc : ndarray (6, 6)
        The continuous process noise intensity of (KF-2).
    Ad : ndarray (6, 6)
        The discrete transition matrix of (KF-3).
    Bd : ndarray (6,)
        The discrete input vector (zero-order hold) of (KF-3).
    Qd : ndarray (6, 6)
        The discrete process noise covariance of (KF-4) (Van Loan).
    H : ndarray (4, 6)
        [I4, 0] of (KF-5).
    R : ndarray (4,)
        The measurement variances of (KF-5).
    dt : float
        The filter period (s).
    noise : KalmanNoise
        The settings the design is made from.
    P_prior : ndarray (6, 6)
        The steady-state a-priori covariance, the solution of (KF-6).
    P_post : ndarray (6, 6)
        The steady-state a-posteriori covariance (I - K H) P- of (KF-7).
    K_ss : ndarray (6, 4)
        The steady-state gain of (KF-7).
    poles : ndarray (6,)
        The estimator poles eig((I - K H) Ad), sorted by modulus (all inside the unit circle).
    dare_residual : float
        max |Ad (P- - P- H^T S^-1 H P-) Ad^T + Qd - P-| of (KF-6), S = H P- H^T + R.
    observability_rank : int
        The rank of the observability matrix of (Ad, H) (6: observable).
    observability_rank_without_dvl : int
        The same without the DVL (the rows q, theta, z of H).
    observable_without_dvl : bool
        Whether that rank is 6.
    G_trim : ndarray (3, 2)
        [w_ss, theta_ss, u_ss] = G_trim [dZ, dM] of (KF-8).
    U : float
        The model's forward speed (m/s).
    operating_point : OperatingPoint
        The model's (the filter estimates deviations from it).
    """

    Ac: np.ndarray
    Bc: np.ndarray
    E: np.ndarray
    Qc: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Qd: np.ndarray
    H: np.ndarray
    R: np.ndarray
    dt: float
    noise: KalmanNoise
    P_prior: np.ndarray
    P_post: np.ndarray
    K_ss: np.ndarray
    poles: np.ndarray
    dare_residual: float
    observability_rank: int
    observability_rank_without_dvl: int
    observable_without_dvl: bool
    G_trim: np.ndarray
    U: float
    operating_point: OperatingPoint = ORIGIN

    @property
    def spectral_radius(self) -> float:
        """max |poles|: the slowest estimator mode's contraction per step (< 1)."""
        return float(np.abs(self.poles).max())

    def time_constants(self) -> np.ndarray:
        """-dt / ln |pole| of each estimator pole (s), in the order of :attr:`poles`.

        Returns
        -------
        ndarray (6,)
            The continuous-time equivalent time constants (0 for a pole at 0).
        """
        mod = np.abs(self.poles)
        with np.errstate(divide="ignore"):
            return np.where(mod > 0, -self.dt / np.log(np.where(mod > 0, mod, 1.0)), 0.0)


def augmented_model(model: LinearModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ac, Bc, E) of (KF-1)-(KF-2) for the linear model ``model``.

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4) (A 4x4, B (4,), T the mass matrix of eq. (3)).

    Returns
    -------
    Ac : ndarray (6, 6)
        [[A, E], [0, 0]].
    Bc : ndarray (6,)
        [B, 0, 0].
    E : ndarray (4, 2)
        T^-1[:, :2].

    Raises
    ------
    InputError
        For a model that is not a LinearModel, or whose matrices are not finite.
    """
    if not isinstance(model, LinearModel):
        raise InputError("<argument>", "model", "a LinearModel (afsmc.models.linear_model)",
                         type(model).__name__)
    A, B, T = (np.asarray(m, dtype=float) for m in (model.A, model.B, model.T))
    if A.shape != (4, 4) or B.shape != (4,) or T.shape != (4, 4) or not (
            np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(T))):
        raise InputError("<argument>", "model", "finite A (4x4), B (4,) and T (4x4)",
                         f"shapes {A.shape}, {B.shape}, {T.shape}")
    E = np.linalg.solve(T, np.eye(4)[:, :2])
    Ac = np.zeros((N_STATE, N_STATE))
    Ac[:4, :4] = A
    Ac[:4, 4:] = E
    Bc = np.concatenate([B, np.zeros(2)])
    return Ac, Bc, E


def discretise(Ac, Bc, Qc, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ad, Bd, Qd): the exact zero-order-hold discretisation (KF-3) and Van Loan's process
    noise covariance (KF-4).

    Parameters
    ----------
    Ac : array_like (n, n)
        The continuous state matrix.
    Bc : array_like (n,)
        The continuous input vector (the input held constant over a period).
    Qc : array_like (n, n)
        The continuous noise intensity (symmetric, positive semi-definite).
    dt : float
        The period, s (> 0).

    Returns
    -------
    Ad : ndarray (n, n)
        expm(Ac dt).
    Bd : ndarray (n,)
        int_0^dt expm(Ac t) dt Bc.
    Qd : ndarray (n, n)
        int_0^dt expm(Ac t) Qc expm(Ac t)^T dt, symmetrised.
    """
    Ac, Qc = np.asarray(Ac, dtype=float), np.asarray(Qc, dtype=float)
    Bc = np.asarray(Bc, dtype=float).ravel()
    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    F = expm(M * dt)
    Ad, Bd = F[:n, :n].copy(), F[:n, n].copy()
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n] = -Ac
    V[:n, n:] = Qc
    V[n:, n:] = Ac.T
    G = expm(V * dt)
    F22T = G[n:, n:].T
    Qd = F22T @ G[:n, n:]
    return Ad, Bd, 0.5 * (Qd + Qd.T)


def observability_rank(Ad, H) -> int:
    """The rank of the observability matrix [H; H Ad; ...; H Ad^(n-1)] of (Ad, H), its
    columns scaled to unit norm first (so that the rank does not depend on the states'
    units).

    Parameters
    ----------
    Ad : array_like (n, n)
        The transition matrix.
    H : array_like (m, n)
        The measurement matrix.

    Returns
    -------
    int
        The numerical rank (numpy.linalg.matrix_rank), n when (Ad, H) is observable.
    """
    Ad, H = np.asarray(Ad, dtype=float), np.atleast_2d(np.asarray(H, dtype=float))
    n = Ad.shape[0]
    blocks, Hk = [], H
    for _ in range(n):
        blocks.append(Hk)
        Hk = Hk @ Ad
    O = np.vstack(blocks)
    norms = np.linalg.norm(O, axis=0)
    O = O / np.where(norms > 0, norms, 1.0)
    return int(np.linalg.matrix_rank(O))


def trim_target(model: LinearModel, E=None) -> np.ndarray:
    """G_trim of (KF-8): the level-flight equilibrium [w_ss, theta_ss, u_ss] = G_trim d under
    a constant disturbance d = [dZ, dM] (N, N m), at q = 0 and w = U theta.

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4).
    E : array_like (4, 2), optional
        T^-1[:, :2] (computed from ``model.T`` when not given).

    Returns
    -------
    ndarray (3, 2)
        G_trim: rows w_ss (m/s per N, per N m), theta_ss (rad per ...), u_ss (rad per ...).

    Raises
    ------
    DesignError
        When the 2x2 system of rows w', q' in (theta, u) is singular (condition number above
        :data:`MAX_TRIM_CONDITION`): the fin cannot hold level flight against every d.
    """
    A, B, U = np.asarray(model.A, dtype=float), np.asarray(model.B, dtype=float), model.U
    if E is None:
        E = np.linalg.solve(np.asarray(model.T, dtype=float), np.eye(4)[:, :2])
    E = np.asarray(E, dtype=float)
    # x = [U theta, 0, theta, z]: the columns of theta and u in rows w', q' (z's column is 0
    # in eq. (4); a depth deviation 0 is the reference depth in any case)
    M = np.column_stack([U * A[:2, 0] + A[:2, 2], B[:2]])
    cond = np.linalg.cond(M)
    if not np.isfinite(cond) or cond > MAX_TRIM_CONDITION:
        raise DesignError(f"kalman_design: the trim target's system in (theta, u) is singular "
                          f"(condition number {cond:.3g}): the fin cannot hold level flight "
                          "against a constant heave force and pitch moment")
    S = np.linalg.solve(M, -E[:2, :])           # rows theta, u
    return np.vstack([U * S[0], S[0], S[1]])


def _dare_residual(Ad, H, Qd, R, P) -> float:
    S = H @ P @ H.T + np.diag(R)
    P_next = Ad @ (P - P @ H.T @ np.linalg.solve(S, H @ P)) @ Ad.T + Qd
    return float(np.abs(P_next - P).max())


def kalman_design(model: LinearModel, dt: float, noise: KalmanNoise = KalmanNoise()
                  ) -> KalmanDesign:
    """The depth-plane Kalman filter with disturbance states of the module docstring.

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4) at the flight's speed (:func:`afsmc.models.linear_model`);
        its operating point is kept.
    dt : float
        The filter period, s (finite, > 0).
    noise : KalmanNoise
        The process and measurement noise (default: :class:`KalmanNoise`'s).

    Returns
    -------
    KalmanDesign
        The discrete model (KF-3)-(KF-5), the steady state (KF-6)-(KF-7), its poles and
        residual, the observability ranks and the trim target (KF-8).

    Raises
    ------
    InputError
        For a model that is not a LinearModel, a period that is not a finite number > 0, or
        ``noise`` that is not a KalmanNoise.
    DesignError
        When (KF-6) has no stabilising solution, an estimator pole is not inside the unit
        circle (by :data:`POLE_MARGIN`), or the trim target's system is singular.
    """
    Ac, Bc, E = augmented_model(model)
    if not (isinstance(dt, numbers.Real) and not isinstance(dt, bool) and math.isfinite(dt)
            and dt > 0):
        raise InputError("<argument>", "dt", "a finite filter period > 0 s", repr(dt))
    dt = float(dt)
    if not isinstance(noise, KalmanNoise):
        raise InputError("<argument>", "noise", "a KalmanNoise (afsmc.design.KalmanNoise)",
                         type(noise).__name__)
    Qc, R = noise.Qc, noise.R
    Ad, Bd, Qd = discretise(Ac, Bc, Qc, dt)
    H = np.hstack([np.eye(N_CHANNEL), np.zeros((N_CHANNEL, 2))])
    try:
        P = solve_discrete_are(Ad.T, H.T, Qd, np.diag(R))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"kalman_design: the Riccati equation (KF-6) has no stabilising "
                          f"solution ({exc}); is every unstable or integrating mode driven by "
                          "process noise?") from None
    P = 0.5 * (P + P.T)
    S = H @ P @ H.T + np.diag(R)
    K = np.linalg.solve(S, H @ P).T                 # P H^T S^-1 (S, P symmetric)
    I_KH = np.eye(N_STATE) - K @ H
    P_post = I_KH @ P
    P_post = 0.5 * (P_post + P_post.T)
    poles = np.linalg.eigvals(I_KH @ Ad)
    poles = poles[np.lexsort((poles.imag, poles.real, np.abs(poles)))]
    if not np.all(np.abs(poles) < 1.0 - POLE_MARGIN):
        raise DesignError(f"kalman_design: estimator poles not inside the unit circle "
                          f"(|poles| {np.abs(poles).tolist()}, margin {POLE_MARGIN:g}); is "
                          "every state driven by process noise (the offsets by their random "
                          "walks)?")
    rank = observability_rank(Ad, H)
    rank_no_dvl = observability_rank(Ad, H[list(ROWS_WITHOUT_DVL)])
    G_trim = trim_target(model, E)
    arrays = (Ac, Bc, E, Qc, Ad, Bd, Qd, H, R, P, P_post, K, poles, G_trim)
    for arr in arrays:
        arr.setflags(write=False)
    return KalmanDesign(Ac, Bc, E, Qc, Ad, Bd, Qd, H, R, dt, noise, P, P_post, K, poles,
                        _dare_residual(Ad, H, Qd, R, P), rank, rank_no_dvl,
                        rank_no_dvl == N_STATE, G_trim, float(model.U),
                        model.operating_point)


def sequential_update(x, P, y, mask, H, R) -> tuple[np.ndarray, np.ndarray, float, int]:
    """The measurement update of a Kalman filter, one scalar channel at a time (channels
    0, 1, ... where ``mask`` is true, in order), each in Joseph form; the reference for a
    compiled filter. For a diagonal R it is the joint update (tested).

    For channel i, with h = H[i] and r = R[i]: nu = y_i - h x, s = h P h^T + r,
    k = P h^T / s, x <- x + k nu, P <- (I - k h) P (I - k h)^T + r k k^T.

    Parameters
    ----------
    x : array_like (n,)
        The a-priori state estimate.
    P : array_like (n, n)
        Its covariance.
    y : array_like (m,)
        The measurements (entries where ``mask`` is false are not read).
    mask : array_like of bool (m,)
        Which channels have a measurement this step.
    H : array_like (m, n)
        The measurement matrix.
    R : array_like (m,)
        The measurement variances (> 0).

    Returns
    -------
    x : ndarray (n,)
        The a-posteriori estimate.
    P : ndarray (n, n)
        Its covariance.
    nis : float
        The normalised innovation squared, sum of nu^2 / s over the channels used (for a
        diagonal R, the joint nu^T S^-1 nu).
    dof : int
        The number of channels used (its degrees of freedom).
    """
    x = np.array(x, dtype=float)
    P = np.array(P, dtype=float)
    H = np.atleast_2d(np.asarray(H, dtype=float))
    y, R = np.asarray(y, dtype=float), np.asarray(R, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    n = x.shape[0]
    eye = np.eye(n)
    nis, dof = 0.0, 0
    for i in range(H.shape[0]):
        if not mask[i]:
            continue
        h, r = H[i], float(R[i])
        Ph = P @ h
        s = float(h @ Ph) + r
        nu = float(y[i] - h @ x)
        k = Ph / s
        x = x + k * nu
        J = eye - np.outer(k, h)
        P = J @ P @ J.T + r * np.outer(k, k)
        nis += nu * nu / s
        dof += 1
    return x, P, nis, dof


def steady_gain_by_iteration(design: KalmanDesign, tol: float = 1e-13,
                             max_iter: int = MAX_RICCATI_ITERATIONS,
                             sequential: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The steady state of (KF-6)-(KF-7) by iterating the filter's covariance recursion from
    P0 = Qd: P+ = the measurement update of P-, P- <- Ad P+ Ad^T + Qd, until the change is
    below ``tol`` relative to the variances (max |dP_ij| / sqrt(P_ii P_jj)).

    Parameters
    ----------
    design : KalmanDesign
        The design whose Ad, H, Qd, R are iterated.
    tol : float
        The relative change at which the iteration stops (> 0).
    max_iter : int
        The most steps taken (>= 1).
    sequential : bool
        Update with :func:`sequential_update` (as the compiled filter does, channel by
        channel); False: the joint form P - P H^T (H P H^T + R)^-1 H P.

    Returns
    -------
    P_prior : ndarray (6, 6)
        The converged a-priori covariance.
    K : ndarray (6, 4)
        The joint gain P- H^T (H P- H^T + R)^-1 from it.

    Raises
    ------
    InputError
        For a ``tol`` that is not a finite number > 0 or a ``max_iter`` that is not an
        integer >= 1.
    DesignError
        When the recursion has not converged in ``max_iter`` steps.
    """
    if not (isinstance(tol, numbers.Real) and not isinstance(tol, bool) and math.isfinite(tol)
            and tol > 0):
        raise InputError("<argument>", "tol", "a finite number > 0", repr(tol))
    if not (isinstance(max_iter, numbers.Integral) and not isinstance(max_iter, bool)
            and max_iter >= 1):
        raise InputError("<argument>", "max_iter", "an integer >= 1", repr(max_iter))
    Ad, H, Qd, R = design.Ad, design.H, design.Qd, design.R
    Rm = np.diag(R)
    mask = np.ones(H.shape[0], dtype=bool)
    zeros_x, zeros_y = np.zeros(Ad.shape[0]), np.zeros(H.shape[0])
    P = np.array(Qd, dtype=float)
    change = math.inf
    for _ in range(int(max_iter)):
        if sequential:
            P_post = sequential_update(zeros_x, P, zeros_y, mask, H, R)[1]
        else:
            P_post = P - P @ H.T @ np.linalg.solve(H @ P @ H.T + Rm, H @ P)
        P_new = Ad @ P_post @ Ad.T + Qd
        P_new = 0.5 * (P_new + P_new.T)
        d = np.sqrt(np.abs(np.diag(P_new)))
        change = float((np.abs(P_new - P) / np.outer(d, d)).max())
        P = P_new
        if change <= tol:
            break
    else:
        raise DesignError(f"steady_gain_by_iteration: the Riccati recursion did not converge "
                          f"in {max_iter} steps (last relative change {change:.3g} > {tol:.3g})")
    K = np.linalg.solve(H @ P @ H.T + Rm, H @ P).T
    return P, K
