"""The uncertain model of eq. (5): x' = (A + Delta A(t)) x + (B + Delta B) u + N n(t).

Delta A(t) = dA_const + dA_sin sin(omega_a t) and n(t) = n_const + n_amp sin(omega_n t). The
paper's values (section "Simulation results") are :func:`paper_uncertainty`: its Delta A has
the single time-varying entry 0.1 sin(t) at (4, 1), Delta B = 0, N = [-0.0722, -0.722, 0, 0],
n(t) = 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError


def _frozen(a, shape, key) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.shape != shape:
        raise InputError("<argument>", key, f"an array of shape {shape}", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("<argument>", key, "finite values", "a non-finite value")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Uncertainty:
    """Parametric uncertainty and disturbance of eq. (5). Immutable; arrays are read-only.

    Attributes
    ----------
    dA_const, dA_sin : ndarray (4, 4)
        Delta A(t) = dA_const + dA_sin sin(omega_a t), state [w, q, theta, z] (finite).
    omega_a : float
        Frequency of Delta A's sinusoid, rad/s.
    dB : ndarray (4,)
        Delta B, the input uncertainty.
    N : ndarray (4,)
        The disturbance's input vector.
    n_const, n_amp, omega_n : float
        The disturbance signal n(t) = n_const + n_amp sin(omega_n t) (omega_n in rad/s).
    name : str
        A label (``"paper"``, ``"nominal"``, ``"custom"``).
    """

    dA_const: np.ndarray = field(default_factory=lambda: np.zeros((4, 4)))
    dA_sin: np.ndarray = field(default_factory=lambda: np.zeros((4, 4)))
    omega_a: float = 1.0
    dB: np.ndarray = field(default_factory=lambda: np.zeros(4))
    N: np.ndarray = field(default_factory=lambda: np.zeros(4))
    n_const: float = 0.0
    n_amp: float = 0.0
    omega_n: float = 0.0
    name: str = "custom"

    def __post_init__(self):
        object.__setattr__(self, "dA_const", _frozen(self.dA_const, (4, 4), "dA_const"))
        object.__setattr__(self, "dA_sin", _frozen(self.dA_sin, (4, 4), "dA_sin"))
        object.__setattr__(self, "dB", _frozen(self.dB, (4,), "dB"))
        object.__setattr__(self, "N", _frozen(self.N, (4,), "N"))
        for key in ("omega_a", "n_const", "n_amp", "omega_n"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise InputError("<argument>", key, "a finite number", repr(value))

    def delta_A(self, t: float) -> np.ndarray:
        """Delta A(t) of eq. (5).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        ndarray (4, 4)
            dA_const + dA_sin sin(omega_a t).
        """
        return self.dA_const + self.dA_sin * math.sin(self.omega_a * t)

    def n(self, t: float) -> float:
        """The disturbance signal n(t) of eq. (5).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        float
            n_const + n_amp sin(omega_n t).
        """
        return self.n_const + self.n_amp * math.sin(self.omega_n * t)


def no_uncertainty() -> Uncertainty:
    """The nominal model, eq. (4).

    Returns
    -------
    Uncertainty
        All zero, named ``"nominal"``.
    """
    return Uncertainty(name="nominal")


def paper_uncertainty() -> Uncertainty:
    """Delta A(t), Delta B, N, n(t) as printed in "Simulation results" (the "paper" default).

    Returns
    -------
    Uncertainty
        Delta A = 0.1, 0.01, 0.769 at (1, 4), (2, 4), (3, 4) plus 0.1 sin(t) at (4, 1),
        Delta B = 0, N = [-0.0722, -0.722, 0, 0], n(t) = 2; named ``"paper"``.
    """
    dA = np.zeros((4, 4))
    dA[0, 3], dA[1, 3], dA[2, 3] = 0.1, 0.01, 0.769
    dA_sin = np.zeros((4, 4))
    dA_sin[3, 0] = 0.1
    return Uncertainty(dA_const=dA, dA_sin=dA_sin, omega_a=1.0, dB=np.zeros(4),
                       N=np.array([-0.0722, -0.722, 0.0, 0.0]), n_const=2.0, name="paper")
