"""Plants as stateless compiled functions of (t, x, u, params), batched, and RK4.

State x = [w, q, theta, z, x_n] (5,). Two plants:

* ``PLANT_LINEAR``: eq. (5) of Chen et al. on [w, q, theta, z] (x_n' = U), plus external loads
  through R^-1 (eq. (3)) and the vertical current in z';
* ``PLANT_NONLINEAR``: :mod:`afsmc.models.nonlinear`.

A batch holds one row per scenario of every per-scenario quantity (uncertainty, coefficients,
disturbances, wave components).
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from ..models import LinearModel, Uncertainty, linear_model
from ..models.environment import Disturbance, wave_loads
from ..models.nonlinear import C_M, C_MQD, C_MWD, C_U, C_ZQD, C_ZWD, C_IYY, coefficient_vector
from ..models.nonlinear import nonlinear_rhs
from ..params import VehicleParams

PLANT_LINEAR, PLANT_NONLINEAR = 0, 1
N_STATE = 5


class PlantKind(enum.IntEnum):
    LINEAR = PLANT_LINEAR
    NONLINEAR = PLANT_NONLINEAR


class PlantBatch(NamedTuple):
    kind: int
    A: np.ndarray          # (n, 4, 4)  A + dA_const
    dA_sin: np.ndarray     # (n, 4, 4)
    omega_a: np.ndarray    # (n,)
    B: np.ndarray          # (n, 4)     B + dB
    N: np.ndarray          # (n, 4)
    n_const: np.ndarray    # (n,)
    n_amp: np.ndarray      # (n,)
    omega_n: np.ndarray    # (n,)
    coef: np.ndarray       # (n, N_COEF)
    loads: np.ndarray      # (n, 7): Z0, Z_amp, Z_omega, M0, M_amp, M_omega, v_current
    wave_amp: np.ndarray   # (n, K)
    wave_omega: np.ndarray
    wave_k: np.ndarray
    wave_phase: np.ndarray
    wave_half_mass: np.ndarray  # (n,)
    hull_length: np.ndarray     # (n,)


def plant_batch(kind: PlantKind, params: Sequence[VehicleParams], U: float,
                uncertainties: Sequence[Uncertainty], disturbances: Sequence[Disturbance],
                rng: np.random.Generator | None = None) -> PlantBatch:
    """Stack n scenarios. ``params[i]`` may differ per scenario (parametric uncertainty);
    wave phases are drawn from ``rng`` (required when a scenario has waves)."""
    n = len(params)
    models = [linear_model(p, U) for p in params]
    waves = []
    for d in disturbances:
        if d.waves.Hs > 0 and rng is None:
            raise ValueError("waves need a seeded numpy Generator (rng)")
        waves.append(d.waves.sample(rng) if d.waves.Hs > 0 else (np.zeros(0),) * 4)
    K = max((len(w[0]) for w in waves), default=0)
    wave = np.zeros((4, n, K))
    for i, w in enumerate(waves):
        for j in range(4):
            wave[j, i, : len(w[j])] = w[j]
    return PlantBatch(
        int(kind),
        np.array([m.A + u.dA_const for m, u in zip(models, uncertainties)]),
        np.array([u.dA_sin for u in uncertainties]),
        np.array([u.omega_a for u in uncertainties], dtype=float),
        np.array([m.B + u.dB for m, u in zip(models, uncertainties)]),
        np.array([u.N for u in uncertainties]),
        np.array([u.n_const for u in uncertainties], dtype=float),
        np.array([u.n_amp for u in uncertainties], dtype=float),
        np.array([u.omega_n for u in uncertainties], dtype=float),
        np.array([coefficient_vector(p, U) for p in params]),
        np.array([[d.heave_force, d.heave_force_amp, d.heave_force_omega, d.pitch_moment,
                   d.pitch_moment_amp, d.pitch_moment_omega, d.vertical_current]
                  for d in disturbances], dtype=float).reshape(n, 7),
        *wave,
        np.array([0.5 * (p.buoyancy / 9.81 - p.Z_wdot) for p in params]),
        np.array([d.hull_length for d in disturbances], dtype=float))


def linear_batch(model: LinearModel, uncertainties: Sequence[Uncertainty]) -> PlantBatch:
    """Eq. (5) for n scenarios sharing one nominal model, no external loads."""
    n = len(uncertainties)
    return plant_batch(PlantKind.LINEAR, [model.params] * n, model.U, uncertainties,
                       [Disturbance()] * n)


@njit(cache=True)
def external_loads(t, x, p, i):
    """Heave force and pitch moment from p.loads and the waves, and the vertical current."""
    L = p.loads[i]
    z_ext = L[0] + L[1] * math.sin(L[2] * t)
    m_ext = L[3] + L[4] * math.sin(L[5] * t)
    if p.wave_amp.shape[1] > 0:
        zw, mw = wave_loads(t, x[4], x[3], p.wave_amp[i], p.wave_omega[i], p.wave_k[i],
                            p.wave_phase[i], p.wave_half_mass[i], p.hull_length[i])
        z_ext += zw
        m_ext += mw
    return z_ext, m_ext, L[6]


@njit(cache=True)
def linear_plant_rhs(t, x, u, p, i, dx):
    """Eq. (5) for scenario i: x' = (A + dA(t)) x + (B + dB) u + N n(t), plus R^-1 [Z, M]
    of the external loads (eq. (3)), the current in z', and x_n' = U. Writes dx (5,)."""
    sa = math.sin(p.omega_a[i] * t)
    d = p.n_const[i] + p.n_amp[i] * math.sin(p.omega_n[i] * t)
    for r in range(4):
        acc = p.B[i, r] * u + p.N[i, r] * d
        for c in range(4):
            acc += (p.A[i, r, c] + p.dA_sin[i, r, c] * sa) * x[c]
        dx[r] = acc
    z_ext, m_ext, v_c = external_loads(t, x, p, i)
    if z_ext != 0.0 or m_ext != 0.0:
        c = p.coef[i]
        r11, r12 = c[C_M] - c[C_ZWD], -c[C_ZQD]
        r21, r22 = -c[C_MWD], c[C_IYY] - c[C_MQD]
        det = r11 * r22 - r12 * r21
        dx[0] += (r22 * z_ext - r12 * m_ext) / det
        dx[1] += (-r21 * z_ext + r11 * m_ext) / det
    dx[3] += v_c
    dx[4] = p.coef[i, C_U]
    return dx


@njit(cache=True)
def plant_rhs(t, x, u, p, i, dx):
    """x' of scenario i of batch p (linear or nonlinear plant), written into dx. Stateless."""
    if p.kind == PLANT_LINEAR:
        return linear_plant_rhs(t, x, u, p, i, dx)
    z_ext, m_ext, v_c = external_loads(t, x, p, i)
    return nonlinear_rhs(x, u, p.coef[i], z_ext, m_ext, v_c, dx)


@njit(cache=True)
def rk4_step(t, x, u, dt, p, i, work):
    """Classical fourth-order Runge-Kutta step with u held (zero-order hold): x <- x(t+dt),
    in place; returns x. ``work`` is a (5, N_STATE) scratch array."""
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    n = x.shape[0]
    plant_rhs(t, x, u, p, i, k1)
    for r in range(n):
        xs[r] = x[r] + 0.5 * dt * k1[r]
    plant_rhs(t + 0.5 * dt, xs, u, p, i, k2)
    for r in range(n):
        xs[r] = x[r] + 0.5 * dt * k2[r]
    plant_rhs(t + 0.5 * dt, xs, u, p, i, k3)
    for r in range(n):
        xs[r] = x[r] + dt * k3[r]
    plant_rhs(t + dt, xs, u, p, i, k4)
    for r in range(n):
        x[r] += dt / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])
    return x
