"""A complementary filter: the model-free baseline of the depth-plane estimators.

It knows the kinematics of eq. (2) only, z' = w cos(theta) - U sin(theta): the pressure depth
and the attitude give the depth rate, and from it the heave velocity. The observer

    z^' = w^ cos(theta_m) - U sin(theta_m) + l1 (z_m - z^),
    w^' = l2 (z_m - z^) / cos(theta_m),                                       (CF-1)

with both poles at -1/tau (l1 = 2 / tau, l2 = 1 / tau^2), is integrated by Euler over each
period; a DVL sample, when there is one, pulls w^ by the share ``dvl_gain``
(w^ <- w^ + dvl_gain (w_m - w^)). Pitch and pitch rate are the attitude reference's samples,
passed through. The crossover is the filter's one setting: below 1/tau the depth rate comes
from the pressure sensor, above from the kinematics (Higgins, "A comparison of complementary
and Kalman filtering", IEEE Trans. AES 11(3), 1975). It has no covariance (``out``'s is
NaN) and no load offsets.
"""
from __future__ import annotations

import math
from typing import NamedTuple


from ..errors import InputError
from ..jit import njit
from .contract import OUT_P, Estimator, register_estimator

STATE_SIZE = 3          # started flag, z^, w^


class ComplementaryParams(NamedTuple):
    """The compiled filter's parameters (:class:`ComplementaryFilter`)."""

    U: float            # forward speed (m/s)
    l1: float           # 2 / tau (1/s)
    l2: float           # 1 / tau^2 (1/s^2)
    dvl_gain: float     # share of a DVL sample's innovation taken (0..1)


@register_estimator(ComplementaryParams)
@njit(forceinline=True)
def complementary_step(ep, y, fresh, u, dt, state, out, info):
    """One period of (CF-1) (module docstring); writes ``out`` and ``info``."""
    dof = 0.0
    if state[0] == 0.0:
        state[1] = y[3]
        state[2] = y[0] if fresh[0] != 0.0 else 0.0
        state[0] = 1.0
    else:
        c = math.cos(y[2])
        z_hat = state[1] + dt * (state[2] * c - ep.U * math.sin(y[2]))
        w_hat = state[2]
        if fresh[3] != 0.0:
            e = y[3] - z_hat
            z_hat += dt * ep.l1 * e
            w_hat += dt * ep.l2 * e / max(c, 0.1)
            dof += 1.0
        if fresh[0] != 0.0:
            w_hat += ep.dvl_gain * (y[0] - w_hat)
            dof += 1.0
        state[1] = z_hat
        state[2] = w_hat
    out[0] = state[2]
    out[1] = y[1]
    out[2] = y[2]
    out[3] = state[1]
    out[4] = 0.0
    out[5] = 0.0
    for r in range(16):
        out[OUT_P + r] = math.nan
    info[0] = math.nan
    info[1] = dof
    info[2] = math.nan
    info[3] = 0.0


class ComplementaryFilter(Estimator):
    """The complementary filter of (CF-1) (module docstring).

    Parameters
    ----------
    U : float
        Forward speed (m/s), > 0.
    dt : float
        The filter's period (s): the controller's.
    tau : float, optional
        The crossover time constant (s), > 0 (default 2 s).
    dvl_gain : float, optional
        The share of a DVL innovation taken per sample, in [0, 1] (default 0.2).

    Raises
    ------
    InputError
        For settings out of range.
    """

    name = "complementary"
    has_covariance = False

    def __init__(self, U: float, dt: float, tau: float = 2.0, dvl_gain: float = 0.2):
        for key, v in (("U", U), ("dt", dt), ("tau", tau)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not (math.isfinite(v) and v > 0):
                raise InputError("<argument>", key, "a finite number > 0", repr(v))
        if isinstance(dvl_gain, bool) or not isinstance(dvl_gain, (int, float)) or \
                not 0.0 <= dvl_gain <= 1.0:
            raise InputError("<argument>", "dvl_gain", "a number in [0, 1]", repr(dvl_gain))
        if not tau > 2.0 * dt:
            raise InputError("<argument>", "tau", f"more than two periods (2 dt = {2 * dt} s): "
                             "the Euler step of (CF-1) is then stable", repr(tau))
        self._dt, self.tau, self.dvl_gain = float(dt), float(tau), float(dvl_gain)
        self._params = ComplementaryParams(float(U), 2.0 / tau, 1.0 / tau ** 2,
                                           float(dvl_gain))

    @property
    def dt(self) -> float:
        """The filter's period (s)."""
        return self._dt

    @property
    def params(self) -> ComplementaryParams:
        """The compiled step's parameters."""
        return self._params

    @property
    def state_size(self) -> int:
        """Length of the state vector (flag, z^, w^)."""
        return STATE_SIZE

    def describe(self) -> dict:
        """The filter's type, period and settings.

        Returns
        -------
        dict
        """
        return {"type": self.name, "dt": self.dt, "tau": self.tau, "dvl_gain": self.dvl_gain,
                "U": self._params.U}


__all__ = ["ComplementaryFilter", "ComplementaryParams"]
