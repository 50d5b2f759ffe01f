"""The comparison metrics (docs/metrics.md) on signals whose answer is known in closed form."""
import math

import numpy as np
import pytest

from afsmc.analysis.metrics import (Step, chattering_index, mission_steps, step_response)
from afsmc.scenario.schema import ConstantMission, RampMission, StepsMission


def test_chattering_index_of_pure_and_mixed_tones():
    dt = 0.01
    t = np.arange(0, 100, dt)                     # whole periods of both tones
    slow, fast = np.sin(2 * math.pi * 0.2 * t), np.sin(2 * math.pi * 5.0 * t)
    assert chattering_index(slow, dt) < 1e-20
    assert chattering_index(fast, dt) == pytest.approx(1.0, abs=1e-12)
    # power adds: amplitudes 1 and 0.5 -> fraction 0.25 / 1.25 above 1 Hz
    assert chattering_index(slow + 0.5 * fast, dt) == pytest.approx(0.2, rel=1e-9)
    assert chattering_index(np.full_like(t, 0.1), dt) == 0.0      # constant: no power at all
    assert chattering_index(fast, 0.6) is None                    # Nyquist 0.83 Hz < 1 Hz


def test_settling_time_of_a_first_order_step():
    """z = z1 + (z0 - z1) exp(-t / tau): inside 2 % from tau ln 50 on, no overshoot."""
    tau, dt = 3.0, 1e-3
    t = np.arange(0, 60, dt)
    z = 2.0 * np.exp(-t / tau)                    # from 2 m to 0 m
    settling, overshoot = step_response(t, z, Step(0.0, 60.0, 2.0, 0.0))
    assert settling == pytest.approx(tau * math.log(50), abs=2 * dt)
    assert overshoot == 0.0


def test_overshoot_of_a_second_order_step():
    """Underdamped unit step: overshoot exp(-pi zeta / sqrt(1 - zeta^2))."""
    zeta, wn, dt = 0.3, 1.0, 1e-3
    t = np.arange(0, 80, dt)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                      * np.sin(wd * t))
    z = 5.0 + 10.0 * y                            # 5 m -> 15 m
    settling, overshoot = step_response(t, z, Step(0.0, 80.0, 5.0, 15.0))
    assert overshoot == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)),
                                      rel=1e-4)
    assert 4.0 / (zeta * wn) * 0.7 < settling < 4.0 / (zeta * wn) * 1.3


def test_a_step_that_never_settles_is_none_not_inf():
    t = np.arange(0, 10, 0.01)
    settling, overshoot = step_response(t, np.ones_like(t), Step(0.0, 10.0, 1.0, 0.0))
    assert settling is None and overshoot == 0.0


def test_mission_steps_per_mission_type():
    steps = mission_steps(StepsMission(type="steps", times=[0.0, 20.0, 50.0],
                                       depths=[5.0, 10.0, 2.0]), 0.0, 80.0)
    assert steps == [Step(0.0, 20.0, 0.0, 5.0), Step(20.0, 50.0, 5.0, 10.0),
                     Step(50.0, 80.0, 10.0, 2.0)]
    assert mission_steps(ConstantMission(type="constant", depth=0.0), 2.0, 50.0) == \
        [Step(0.0, 50.0, 2.0, 0.0)]
    assert mission_steps(RampMission(type="ramp", z0=0, z1=5, t0=1, t1=9), 0.0, 20.0) is None
