"""Disturbances from the sea: forces, moments, a vertical current and near-surface waves.

Wave model (documented in docs/models.md): a Pierson-Moskowitz spectrum
S(omega) = 5/16 Hs^2 omega_p^4 omega^-5 exp(-5/4 (omega_p/omega)^4), omega_p = 2 pi / Tp,
discretised into K components between 0.5 omega_p and 3 omega_p, amplitude
a_i = sqrt(2 S(omega_i) d_omega), random phase (from the scenario's
seed, afsmc.sim.plant.wave_generator), deep-water
wave number k_i = omega_i^2 / g, head seas (waves travel towards -x_n). The vertical orbital
acceleration at depth z and horizontal position xi is
a_z = -sum_i a_i omega_i^2 exp(-k_i z) cos(k_i xi + omega_i t + phi_i)
and the heave force on a hull half is the Froude-Krylov plus added-mass force (rho V/2 - Z_wdot/2) a_z,
taken at the centroids of the two halves xi = x_n +- L/4. Heave force: the sum; pitch moment:
-(L/4)(F_bow - F_stern). This captures the exp(-k z) decay with depth and the encounter
frequency (through x_n(t)); it is a first-order strip model, not a radiation/diffraction code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ..errors import InputError
from ..jit import njit
from .series import MAX_INCREMENT, RESYNC, cos_sin_small, exp_small

G = 9.81


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class WaveField:
    """Spectral description of the sea: significant height Hs (m), peak period Tp (s),
    K components.

    Attributes
    ----------
    Hs : float
        Significant wave height, m (>= 0; 0: no waves).
    Tp : float
        Peak period, s (> 0).
    components : int
        K, the number of spectral components (1 to 10000).
    """

    Hs: float = 0.0
    Tp: float = 8.0
    components: int = 30

    def __post_init__(self):
        if not (_finite(self.Hs) and self.Hs >= 0 and _finite(self.Tp) and self.Tp > 0
                and isinstance(self.components, int) and 1 <= self.components <= 10_000):
            raise InputError("<argument>", "waves", "Hs >= 0 m, Tp > 0 s (finite), "
                             "1 <= components <= 10000",
                             f"Hs={self.Hs!r}, Tp={self.Tp!r}, components={self.components!r}")

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
        """(amplitude, omega, k, phase) arrays of length K; phases drawn from ``rng``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The source of the random phases.

        Returns
        -------
        amplitude, omega, k, phase : ndarray
            Amplitudes a_i (m), frequencies omega_i (rad/s), deep-water wave numbers
            k_i = omega_i^2 / g (rad/m) and phases (rad) of the K components; empty arrays
            when Hs = 0.
        """
        return pierson_moskowitz_components(self.Hs, self.Tp, self.components, rng)


def pierson_moskowitz_components(Hs: float, Tp: float, K: int, rng: np.random.Generator):
    """Discretise the Pierson-Moskowitz spectrum (see module docstring)."""
    if K == 0 or Hs == 0.0:
        z = np.zeros(0)
        return z, z, z, z
    wp = 2 * math.pi / Tp
    edges = np.linspace(0.5 * wp, 3.0 * wp, K + 1)
    omega = 0.5 * (edges[1:] + edges[:-1])
    dw = np.diff(edges)
    S = 5.0 / 16.0 * Hs**2 * wp**4 * omega**-5 * np.exp(-1.25 * (wp / omega) ** 4)
    amp = np.sqrt(2.0 * S * dw)
    phase = rng.uniform(0.0, 2 * math.pi, K)
    return amp, omega, omega**2 / G, phase


@njit
def wave_loads(t, x_n, z, waves, i, half_mass, L):
    """Heave force and pitch moment of the waves at (t, x_n, z) (see module docstring).
    ``waves[:, i]`` holds the amplitude, omega, k and phase of scenario i's components."""
    f_bow = 0.0
    f_stern = 0.0
    for c in range(waves.shape[2]):
        a, w, k, ph = waves[0, i, c], waves[1, i, c], waves[2, i, c], waves[3, i, c]
        decay = a * w * w * math.exp(-k * max(z, 0.0))
        f_bow -= decay * math.cos(k * (x_n + 0.25 * L) + w * t + ph)
        f_stern -= decay * math.cos(k * (x_n - 0.25 * L) + w * t + ph)
    return half_mass * (f_bow + f_stern), -0.25 * L * half_mass * (f_bow - f_stern)


# The wave cache of one thread (:func:`wave_cache`): per component, rows of cos and sin of the
# phase theta_i = k_i x_n + omega_i t + phi_i at the last evaluation, the decayed amplitude
# a_i omega_i^2 exp(-k_i z), and cos, sin of k_i L/4; the last row holds the point of that
# evaluation and the bounds of the increments.
(WC_COS, WC_SIN, WC_DECAY, WC_COS_Q, WC_SIN_Q, WC_POINT) = range(6)
WAVE_CACHE_ROWS = 6
(WP_T, WP_X, WP_Z, WP_COUNT, WP_K_MAX, WP_OMEGA_MAX) = range(6)


def wave_cache(components: int) -> np.ndarray:
    """An empty wave cache (its first evaluation is direct) for up to ``components`` waves."""
    return np.zeros((WAVE_CACHE_ROWS, max(components, WP_OMEGA_MAX + 1)))


@njit(forceinline=False, _nrt=False)
def wave_loads_cached(t, x_n, z, waves, i, half_mass, L, cache):
    """:func:`wave_loads` by way of a cache of carried values (:mod:`afsmc.models.series`;
    ``cache``: :func:`wave_cache`, ``cache[WC_POINT, WP_COUNT] = 0`` at the start of a run).
    The same sum, rewritten with the product formulas
    cos(theta +- d) = cos(theta) cos(d) -+ sin(theta) sin(d), d = k L/4, into

      F_bow + F_stern = -2 sum_i a_i omega_i^2 exp(-k_i z) cos(theta_i) cos(d_i),
      F_bow - F_stern =  2 sum_i a_i omega_i^2 exp(-k_i z) sin(theta_i) sin(d_i),

    with cos, sin of theta_i and exp(-k_i z) carried from the last evaluation: the new phase
    is the old one rotated by k_i dx + omega_i dt and the decay multiplied by exp(-k_i dz),
    by the series of :mod:`afsmc.models.series` for changes up to MAX_INCREMENT (between RK4
    stages they are about 1e-2). Larger changes, and every RESYNC-th evaluation, evaluate
    cos, sin and exp directly. Agrees with :func:`wave_loads` to about 1e-13 of the largest
    wave force, and is nearer an extended-precision evaluation than it (tested). The loop over
    the components has no call and no branch, so it runs in vector registers. Not forced
    inline into the kernel: a call costs a few ns of its 200, and inlining it cost each
    kernel 1.5 CPU-s more to compile (BENCHMARKS.md, "Speed 2"); compiled without reference
    counting, like the kernel's parts."""
    n = waves.shape[2]
    zc = max(z, 0.0)
    point = cache[WC_POINT]
    dt, dx, dz = t - point[WP_T], x_n - point[WP_X], zc - point[WP_Z]
    cs, sn, decay = cache[WC_COS], cache[WC_SIN], cache[WC_DECAY]
    cq, sq = cache[WC_COS_Q], cache[WC_SIN_Q]
    amp, omega, k, phase = waves[0, i], waves[1, i], waves[2, i], waves[3, i]
    if (0.0 < point[WP_COUNT] < RESYNC
            and point[WP_K_MAX] * abs(dx) + point[WP_OMEGA_MAX] * abs(dt) <= MAX_INCREMENT
            and point[WP_K_MAX] * abs(dz) <= MAX_INCREMENT):
        for c in range(n):
            ca, sa = cos_sin_small(k[c] * dx + omega[c] * dt)
            c0 = cs[c]
            cs[c] = c0 * ca - sn[c] * sa
            sn[c] = sn[c] * ca + c0 * sa
            decay[c] *= exp_small(-k[c] * dz)
        point[WP_COUNT] += 1.0
    else:
        k_max = 0.0
        omega_max = 0.0
        for c in range(n):
            theta = k[c] * x_n + omega[c] * t + phase[c]
            cs[c] = math.cos(theta)
            sn[c] = math.sin(theta)
            decay[c] = amp[c] * omega[c] * omega[c] * math.exp(-k[c] * zc)
            cq[c] = math.cos(0.25 * L * k[c])
            sq[c] = math.sin(0.25 * L * k[c])
            k_max = max(k_max, abs(k[c]))
            omega_max = max(omega_max, abs(omega[c]))
        point[WP_K_MAX], point[WP_OMEGA_MAX], point[WP_COUNT] = k_max, omega_max, 1.0
    point[WP_T], point[WP_X], point[WP_Z] = t, x_n, zc
    f_sum = 0.0
    f_diff = 0.0
    for c in range(n):
        f_sum -= 2.0 * decay[c] * cs[c] * cq[c]
        f_diff += 2.0 * decay[c] * sn[c] * sq[c]
    return half_mass * f_sum, -0.25 * L * half_mass * f_diff


@dataclass(frozen=True)
class Disturbance:
    """External loads: constant and sinusoidal heave force (N) and pitch moment (N m), a vertical
    current (m/s, down positive) and waves. Hull length L (m) for the wave moment.

    Attributes
    ----------
    heave_force, heave_force_amp, heave_force_omega : float
        The heave force Z0 + Z_amp sin(omega_Z t): Z0 and Z_amp in N, omega_Z in rad/s.
    pitch_moment, pitch_moment_amp, pitch_moment_omega : float
        The pitch moment M0 + M_amp sin(omega_M t): M0 and M_amp in N m, omega_M in rad/s.
    vertical_current : float
        Vertical current v_c, m/s (down positive).
    waves : WaveField
        The sea (default: none, Hs = 0).
    hull_length : float
        L, m (> 0): the wave loads are taken at the centroids of the hull halves, x_n +- L/4.
    """

    heave_force: float = 0.0
    heave_force_amp: float = 0.0
    heave_force_omega: float = 0.0
    pitch_moment: float = 0.0
    pitch_moment_amp: float = 0.0
    pitch_moment_omega: float = 0.0
    vertical_current: float = 0.0
    waves: WaveField = WaveField()
    hull_length: float = 1.6

    def __post_init__(self):
        for key in ("heave_force", "heave_force_amp", "heave_force_omega", "pitch_moment",
                    "pitch_moment_amp", "pitch_moment_omega", "vertical_current",
                    "hull_length"):
            if not _finite(getattr(self, key)):
                raise InputError("<argument>", f"disturbance.{key}", "a finite number",
                                 repr(getattr(self, key)))
        if not self.hull_length > 0:
            raise InputError("<argument>", "disturbance.hull_length", "a length > 0 m",
                             repr(self.hull_length))
        if not isinstance(self.waves, WaveField):
            raise InputError("<argument>", "disturbance.waves", "a WaveField",
                             type(self.waves).__name__)

