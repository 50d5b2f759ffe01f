"""The AFSMC Case 2 closed loop written as a plain per-step NumPy/Python loop.

This is the baseline of ``afsmc bench`` (b): the way a user writes the loop by hand, with
NumPy arrays and Python control flow, from the same design numbers and term sets. It is a
second implementation on purpose - the benchmark compares against it (speed, and the largest
difference in z, which checks both). The library never calls it.
"""
from __future__ import annotations

import math

import numpy as np

from ..control import AFSMC
from ..fuzzy import FuzzySystem
from ..models import LinearModel, Uncertainty


def _degrees(x: float, mf: np.ndarray, lo: float, hi: float) -> np.ndarray:
    x = min(max(x, lo), hi)
    a, b, c, d = mf.T
    up = np.where(x < b, (x - a) / np.where(b > a, b - a, 1.0), 1.0)
    down = np.where(x > c, (d - x) / np.where(d > c, d - c, 1.0), 1.0)
    mu = np.minimum(up, down)
    return np.where((x < a) | (x > d), 0.0, mu)


def _fuzzy(fis: FuzzySystem, x1: float, x2: float) -> float:
    m1 = _degrees(x1, fis.input1.mf, *fis.input1.universe)
    m2 = _degrees(x2, fis.input2.mf, *fis.input2.universe)
    w = np.outer(m1, m2)
    table = fis.arrays.rules
    total = w.sum()
    return float((w * fis.output.centres[table]).sum() / total) if total > 0 else 0.0


def run_reference(model: LinearModel, ctrl: AFSMC, unc: Uncertainty, x0, t_end: float,
                  dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Simulate and return (t, z). Controller period = dt (1 kHz in the benchmark)."""
    d, g = ctrl.design, ctrl.gains
    M, C1, L = d.M, d.C1[0], d.L[0]
    K, Ks, B2 = d.K[0, 0], d.K_star[0, 0], d.B2[0, 0]
    A, B = model.A + unc.dA_const, model.B + unc.dB

    def f(t, x, u):
        return (A + unc.dA_sin * math.sin(unc.omega_a * t)) @ x + B * u + unc.N * (
            unc.n_const + unc.n_amp * math.sin(unc.omega_n * t))

    n = int(round(t_end / dt))
    x = np.array(x0, dtype=float)
    z = np.empty(n + 1)
    u_cr, s_prev, s_dot, started = 0.0, 0.0, 0.0, False
    for k in range(n + 1):
        t = k * dt
        z[k] = x[3]
        xh = M @ x
        s = C1 @ xh[:3] + xh[3]
        u_eq = -(L @ xh[:3] + (K - Ks) * s) / B2
        if started:
            s_dot += dt / (g.tau_sdot + dt) * ((s - s_prev) / dt - s_dot)
        else:
            started, s_dot = True, 0.0
        s_prev = s
        u = u_cr + u_eq
        y = _fuzzy(ctrl.main, g.k1 * s, g.k2 * s_dot)
        a3 = _fuzzy(ctrl.aux, g.a1 * s, g.a2 * s_dot)
        u_cr += dt * math.copysign(1.0, B2) * g.k3 * a3 * y
        if k == n:
            break
        k1 = f(t, x, u)
        k2 = f(t + dt / 2, x + dt / 2 * k1, u)
        k3 = f(t + dt / 2, x + dt / 2 * k2, u)
        k4 = f(t + dt, x + dt * k3, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.arange(n + 1) * dt, z
