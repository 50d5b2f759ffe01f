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

G = 9.81


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class WaveField:
    """Spectral description of the sea: significant height Hs (m), peak period Tp (s),
    K components."""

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
        """(amplitude, omega, k, phase) arrays of length K; phases drawn from ``rng``."""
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


@dataclass(frozen=True)
class Disturbance:
    """External loads: constant and sinusoidal heave force (N) and pitch moment (N m), a vertical
    current (m/s, down positive) and waves. Hull length L (m) for the wave moment."""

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

