"""The uncertain linear plant of eq. (5) as a stateless compiled function, and RK4.

A batch of plants shares the nominal (A, B); each scenario i has its own uncertainty.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from ..models import LinearModel, Uncertainty


class PlantBatch(NamedTuple):
    """Eq. (5) for n scenarios: x' = (A + dA_const + dA_sin sin(omega_a t)) x
    + (B + dB) u + N (n_const + n_amp sin(omega_n t))."""

    A: np.ndarray         # (4, 4)
    B: np.ndarray         # (4,)
    dA_const: np.ndarray  # (n, 4, 4)
    dA_sin: np.ndarray    # (n, 4, 4)
    omega_a: np.ndarray   # (n,)
    dB: np.ndarray        # (n, 4)
    N: np.ndarray         # (n, 4)
    n_const: np.ndarray   # (n,)
    n_amp: np.ndarray     # (n,)
    omega_n: np.ndarray   # (n,)


def plant_batch(model: LinearModel, uncertainties: Sequence[Uncertainty]) -> PlantBatch:
    """Stack one uncertainty per scenario over a shared nominal model."""
    u = list(uncertainties)
    return PlantBatch(
        np.ascontiguousarray(model.A), np.ascontiguousarray(model.B),
        np.array([x.dA_const for x in u]), np.array([x.dA_sin for x in u]),
        np.array([x.omega_a for x in u], dtype=float), np.array([x.dB for x in u]),
        np.array([x.N for x in u]), np.array([x.n_const for x in u], dtype=float),
        np.array([x.n_amp for x in u], dtype=float), np.array([x.omega_n for x in u], dtype=float))


@njit(cache=True)
def linear_plant_rhs(t, x, u, p, i, dx):
    """x' of eq. (5) for scenario i of batch p, written into dx. Stateless."""
    sa = math.sin(p.omega_a[i] * t)
    d = p.n_const[i] + p.n_amp[i] * math.sin(p.omega_n[i] * t)
    for r in range(4):
        acc = (p.B[r] + p.dB[i, r]) * u + p.N[i, r] * d
        for c in range(4):
            acc += (p.A[r, c] + p.dA_const[i, r, c] + p.dA_sin[i, r, c] * sa) * x[c]
        dx[r] = acc
    return dx


@njit(cache=True)
def rk4_step(t, x, u, dt, p, i, work):
    """Classical fourth-order Runge-Kutta step with u held (zero-order hold): x <- x(t+dt),
    in place; returns x. ``work`` is a (5, 4) scratch array."""
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    linear_plant_rhs(t, x, u, p, i, k1)
    for r in range(4):
        xs[r] = x[r] + 0.5 * dt * k1[r]
    linear_plant_rhs(t + 0.5 * dt, xs, u, p, i, k2)
    for r in range(4):
        xs[r] = x[r] + 0.5 * dt * k2[r]
    linear_plant_rhs(t + 0.5 * dt, xs, u, p, i, k3)
    for r in range(4):
        xs[r] = x[r] + dt * k3[r]
    linear_plant_rhs(t + dt, xs, u, p, i, k4)
    for r in range(4):
        x[r] += dt / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])
    return x
