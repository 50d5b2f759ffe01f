"""How fast :class:`afsmc.gym.DepthEnv` steps (for ``afsmc bench`` and docs/gym.md)."""
from __future__ import annotations

import time

import numpy as np

#: Steps taken before the clock starts (compilation, caches).
WARMUP_STEPS = 1000


def _time_steps(env, actions: np.ndarray) -> tuple[float, float, int]:
    """(CPU s, wall s, resets) of ``len(actions)`` bare ``env.step`` calls, resetting at the
    end of each episode (the resets are timed too)."""
    resets = 0
    step, reset = env.step, env.reset
    c0, w0 = time.process_time(), time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
            resets += 1
    return time.process_time() - c0, time.perf_counter() - w0, resets


def measure_env_speed(steps: int = 200_000, scenario=None, modes=("fin", "residual"),
                      controller: str | None = None, seed: int = 0) -> dict:
    """Environment steps per CPU-second of :class:`~afsmc.gym.DepthEnv` on ``scenario``
    (default: the environment's), one entry per action mode of ``modes``.

    Each mode: a fresh environment, ``reset(seed=seed)``, ``WARMUP_STEPS`` untimed steps,
    then ``steps`` bare ``step`` calls (no wrappers) with actions drawn uniformly from the
    action space beforehand, resetting whenever an episode ends (timed too). Time is the
    process's CPU time (``time.process_time``), so other work on the machine does not read
    as a slow environment.

    Parameters
    ----------
    steps : int
        Timed steps per mode.
    scenario : str, path or Scenario, optional
        The scenario (:class:`~afsmc.gym.DepthEnv`'s ``scenario``); default the
        environment's.
    modes : sequence of str
        The action modes to time (``"fin"``, ``"residual"``).
    controller : str, optional
        Residual mode's controller type; default the scenario's ``[controller]``.
    seed : int
        Seed of the resets and of the actions.

    Returns
    -------
    dict
        ``{"scenario": name, "steps": steps, MODE: {"steps_per_s", "cpu_s", "wall_s",
        "us_per_step", "resets"}, ...}``
    """
    from .env import DepthEnv
    out: dict = {"steps": int(steps)}
    for mode in modes:
        env = DepthEnv(scenario, action=mode,
                       controller=controller if mode == "residual" else None)
        out["scenario"] = env.scenario.spec.name
        rng = np.random.default_rng(seed)
        lim = float(env.action_space.high[0])
        actions = rng.uniform(-lim, lim, (int(steps), 1)).astype(np.float32)
        env.reset(seed=seed)
        _time_steps(env, actions[:WARMUP_STEPS])
        env.reset(seed=seed)
        cpu, wall, resets = _time_steps(env, actions)
        out[mode] = {"steps_per_s": steps / cpu if cpu > 0 else float("inf"), "cpu_s": cpu,
                     "wall_s": wall, "us_per_step": 1e6 * cpu / steps, "resets": resets}
        env.close()
    return out
