"""Sampled, noisy, biased sensors for heave velocity, pitch rate, pitch and depth.

Channel c of scenario i is sampled every ``period_steps[c]`` integration steps and held in
between: y = x_c + bias_c + sigma_c n, n ~ N(0, 1). The normal draws come from a counter-based
generator keyed by (scenario seed, channel, sample index): the same seed gives the same noise
whatever the batch size, order or number of threads. The seeds are the scenarios' own
(``simulate(..., seeds=...)``), or drawn from the caller's ``numpy.random.Generator``.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import uint64

from ..errors import InputError
from ..jit import njit

CHANNELS = ("w", "q", "theta", "z")


class SensorArrays(NamedTuple):
    """The sensors of n scenarios, row i for scenario i (:func:`sensor_batch`)."""

    sigma: np.ndarray          # (n, 4)
    bias: np.ndarray           # (n, 4)
    period_steps: np.ndarray   # (n, 4) int64
    perfect: bool              # every scenario: no noise, no bias, every step: y = x


@dataclass(frozen=True)
class Sensor:
    """One channel: noise standard deviation, bias (SI units, radians) and sample rate (Hz;
    0 = every integration step).

    The measurement is y = x_c + bias + noise_std n, n ~ N(0, 1), sampled and held (module
    docstring).

    Parameters
    ----------
    noise_std : float
        Standard deviation sigma of the white Gaussian noise, in the channel's unit (m/s,
        rad/s, rad or m), finite, >= 0.
    bias : float
        Constant offset added to every sample, in the channel's unit, finite.
    rate_hz : float
        Sample rate (Hz), finite, >= 0; 0: every integration step. The period is rounded to
        a whole number of integration steps (at least one).
    resolution : float
        The quantum of the sample (the unit's smallest step, e.g. 0.002 m for a MS5837-30BA
        pressure sensor), >= 0; 0: none. The sample is rounded to a whole number of quanta.
    bias_walk : float
        The bias's random walk, in the channel's unit per sqrt(s) (a gyro's rate random
        walk), >= 0: at each sample the bias moves by bias_walk sqrt(T) n, T the sample
        period.
    spike_prob : float
        The probability that a sample is a spike (an outlier), in [0, 1].
    spike_std : float
        The standard deviation of a spike's size (the channel's unit), >= 0.

    Raises
    ------
    InputError
        On creation, for a value that is not a finite number in its range.

    Notes
    -----
    The last four are navigation features (:mod:`afsmc.sim.navigation`): a sensor that uses
    any of them is flown by the navigation layer, which draws them from streams of their own
    (the noise of the first three keys is the same draw either way).
    """

    noise_std: float = 0.0
    bias: float = 0.0
    rate_hz: float = 0.0
    resolution: float = 0.0
    bias_walk: float = 0.0
    spike_prob: float = 0.0
    spike_std: float = 0.0

    def __post_init__(self):
        values = (self.noise_std, self.bias, self.rate_hz)
        if not (all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                    and math.isfinite(v) for v in values)
                and self.noise_std >= 0 and self.rate_hz >= 0):
            raise InputError("<argument>", "sensor", "finite noise_std >= 0, bias, rate_hz >= 0",
                             f"{self.noise_std!r}, {self.bias!r}, {self.rate_hz!r}")
        for key in ("resolution", "bias_walk", "spike_prob", "spike_std"):
            v = getattr(self, key)
            if not (isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
                    and v >= 0 and (key != "spike_prob" or v <= 1)):
                raise InputError("<argument>", f"sensor.{key}", "a finite number >= 0" +
                                 (" and <= 1" if key == "spike_prob" else ""), repr(v))

    @property
    def navigation(self) -> bool:
        """Whether the sensor uses a navigation feature (resolution, bias walk, spike
        probability or size: the same rule as the scenario schema's)."""
        return bool(self.resolution or self.bias_walk or self.spike_prob or self.spike_std)


@dataclass(frozen=True)
class Sensors:
    """The four channels the controllers see. Default: perfect, every step (as in the paper).

    Parameters
    ----------
    w : Sensor
        Heave velocity (m/s).
    q : Sensor
        Pitch rate (rad/s).
    theta : Sensor
        Pitch (rad).
    z : Sensor
        Depth (m, positive down): the pressure sensor.
    dvl : bool
        Whether the vehicle has a DVL, the sensor of w (False: w is never sampled, and a law
        needs an estimator).
    dvl_max_altitude : float
        The DVL's bottom-lock range (m above the seabed, > 0; inf: always locked): above it
        w is not sampled.
    dvl_dropout : float
        The probability that a DVL sample is lost, in [0, 1].
    wave_pressure : bool
        The pressure sensor also reads the waves' dynamic pressure head at the vehicle (linear
        wave theory: eta e^(-k z) per component, the plant's own waves).

    Raises
    ------
    InputError
        On creation, for a value of the wrong type or out of its range.

    Notes
    -----
    The last four (when not at their defaults) and a channel's navigation features are
    flown by the navigation layer (:mod:`afsmc.sim.navigation`).
    """

    w: Sensor = field(default_factory=Sensor)
    q: Sensor = field(default_factory=Sensor)
    theta: Sensor = field(default_factory=Sensor)
    z: Sensor = field(default_factory=Sensor)
    dvl: bool = True
    dvl_max_altitude: float = math.inf
    dvl_dropout: float = 0.0
    wave_pressure: bool = False

    def __post_init__(self):
        for key in ("w", "q", "theta", "z"):
            if not isinstance(getattr(self, key), Sensor):
                raise InputError("<argument>", f"sensors.{key}", "a Sensor",
                                 type(getattr(self, key)).__name__)
        for key in ("dvl", "wave_pressure"):
            if not isinstance(getattr(self, key), bool):
                raise InputError("<argument>", f"sensors.{key}", "true or false",
                                 repr(getattr(self, key)))
        alt = self.dvl_max_altitude
        if not (isinstance(alt, numbers.Real) and not isinstance(alt, bool)
                and not math.isnan(alt) and alt > 0):
            raise InputError("<argument>", "sensors.dvl_max_altitude", "a range > 0 m (inf: "
                             "always locked)", repr(alt))
        p = self.dvl_dropout
        if not (isinstance(p, numbers.Real) and not isinstance(p, bool) and 0 <= p <= 1):
            raise InputError("<argument>", "sensors.dvl_dropout", "a probability in [0, 1]",
                             repr(p))

    @property
    def navigation(self) -> bool:
        """Whether these sensors need the navigation layer (module docstring of
        :mod:`afsmc.sim.navigation`): a navigation feature of a channel, no DVL, a finite
        bottom-lock range, DVL dropouts or the waves' pressure."""
        return (any(getattr(self, c).navigation for c in CHANNELS) or not self.dvl
                or math.isfinite(self.dvl_max_altitude) or self.dvl_dropout > 0
                or self.wave_pressure)

    def arrays(self, dt: float) -> SensorArrays:
        """These sensors as a batch of one scenario.

        Parameters
        ----------
        dt : float
            The integration step (s): sets each channel's period in steps.

        Returns
        -------
        SensorArrays
            sigma, bias and period_steps of shape (1, 4) (channels w, q, theta, z), and
            whether the sensors are perfect (:func:`sensor_batch`).
        """
        return sensor_batch([self], dt)


def sensor_batch(sensors, dt: float) -> SensorArrays:
    """The sensors of n scenarios (a sequence of :class:`Sensors`) at integration step dt."""
    chans = [[s.w, s.q, s.theta, s.z] for s in sensors]
    n = len(chans)
    period = np.array([[_period_steps(c.rate_hz, dt) for c in row] for row in chans],
                      dtype=np.int64).reshape(n, 4)
    sigma = np.array([[c.noise_std for c in row] for row in chans], dtype=float).reshape(n, 4)
    bias = np.array([[c.bias for c in row] for row in chans], dtype=float).reshape(n, 4)
    perfect = not np.any(sigma) and not np.any(bias) and bool(np.all(period == 1))
    return SensorArrays(sigma, bias, period, perfect)


def _period_steps(rate_hz: float, dt: float) -> int:
    """Integration steps per sample (1: every step). A rate slower than one sample in 2**62
    steps is one sample at t = 0, held."""
    if rate_hz <= 0:
        return 1
    steps = 1.0 / (rate_hz * dt)
    return int(round(steps)) if 1.0 <= steps < 2.0**62 else (1 if steps < 1.0 else 2**62)


@njit(forceinline=True)
def _mix(z):
    """splitmix64 finaliser (uint64 -> uint64)."""
    z = (z ^ (z >> uint64(30))) * uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> uint64(27))) * uint64(0x94D049BB133111EB)
    return z ^ (z >> uint64(31))


@njit(forceinline=True)
def standard_normal(seed, channel, index):
    """N(0, 1) draw number ``index`` of stream (seed, channel), by Box-Muller."""
    key = _mix(uint64(seed) ^ _mix(uint64(channel) * uint64(0x9E3779B97F4A7C15)
                                   + uint64(index)))
    k2 = _mix(key + uint64(0x632BE59BD9B4E019))
    u1 = ((key >> uint64(11)) + uint64(1)) * (1.0 / 9007199254740993.0)  # (0, 1]
    u2 = (k2 >> uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(forceinline=True)
def uniform(seed, channel, index):
    """U(0, 1) draw number ``index`` of stream (seed, channel), in [0, 1)."""
    key = _mix(uint64(seed) ^ _mix(uint64(channel) * uint64(0x9E3779B97F4A7C15)
                                   + uint64(index)))
    return (key >> uint64(11)) * (1.0 / 9007199254740992.0)


@njit(forceinline=True)
def measure(x, k, seed, sensors, i, meas):
    """Update the held measurements ``meas`` (4,) of scenario i at integration step k."""
    if sensors.perfect:
        for c in range(4):
            meas[c] = x[c]
        return
    for c in range(4):
        period = sensors.period_steps[i, c]
        if k % period == 0:
            noise = 0.0
            sigma = sensors.sigma[i, c]
            if sigma > 0.0:
                noise = sigma * standard_normal(seed, c, k // period)
            meas[c] = x[c] + sensors.bias[i, c] + noise
