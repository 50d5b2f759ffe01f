"""afsmc.gym.DepthEnv: the Gymnasium API, seeding, domain randomisation, the zero-residual
loop against the package's simulation, divergence, bad arguments."""
from __future__ import annotations

import math
import subprocess
import sys
import tomllib
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="afsmc.gym needs gymnasium (pip install "
                                "'afsmc[gym]')")

import afsmc.gym as ag                                             # noqa: E402
from afsmc.errors import InputError                               # noqa: E402
from afsmc.scenario import Scenario                               # noqa: E402
from afsmc.scenario.shipped import scenario_path                  # noqa: E402
from afsmc.sim import RunStatus                                   # noqa: E402
from gymnasium.utils.env_checker import check_env                 # noqa: E402

#: The residual tests fly the LQI: its law compiles in a few seconds (the AFSMC's in ~15 s).
CONTROLLER = "lqi"
CAMPAIGN = "sea_state"


def base_document() -> dict:
    path = scenario_path(ag.DEFAULT_SCENARIO)
    return tomllib.loads(path.read_text())


def scenario_with(**changes) -> Scenario:
    """sea_state_hold with top-level keys changed (None: removed)."""
    raw = base_document()
    for key, value in changes.items():
        if value is None:
            raw.pop(key, None)
        else:
            raw[key] = value
    return Scenario.from_dict(raw, scenario_path(ag.DEFAULT_SCENARIO).parent, "<test>")


def rollout(env, actions, seed):
    """Observations, rewards and true states of one episode prefix."""
    obs, info = env.reset(seed=seed)
    observations, rewards, states = [obs], [], [info["state"]]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        states.append(info["state"])
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), np.array(states), info


def random_actions(env, n, seed=0):
    lim = float(env.action_space.high[0])
    return np.random.default_rng(seed).uniform(-lim, lim, (n, 1)).astype(np.float32)


def test_importing_afsmc_does_not_import_gymnasium():
    code = ("import sys, afsmc, afsmc.sim, afsmc.scenario, afsmc.campaign; "
            "assert 'gymnasium' not in sys.modules, 'gymnasium imported'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("kwargs", [{}, {"action": "residual", "controller": CONTROLLER},
                                    {"campaign": CAMPAIGN}],
                         ids=["fin", "residual", "fin-campaign"])
def test_check_env_passes_without_warnings(kwargs):
    env = gymnasium.make(ag.ENV_ID, **kwargs).unwrapped
    assert isinstance(env, ag.DepthEnv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not [str(w.message) for w in caught]
    n_obs = 8 if kwargs.get("action") == "residual" else 7
    assert env.observation_space.shape == (n_obs,) == (len(env.observation_names),)
    assert env.observation_space.dtype == np.float32


def test_registered_id_and_module_form():
    env = gymnasium.make("afsmc.gym:afsmc/Depth-v0", action="residual",
                         controller=CONTROLLER)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and info["status"] is RunStatus.OK
    _, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert math.isfinite(reward) and not terminated and not truncated
    assert set(info) >= {"t", "state", "status", "fin", "u_cmd", "u_controller"}


def test_action_bounds_follow_the_fins():
    fin = ag.DepthEnv()                                       # sea_state_hold: +-15 deg fins
    assert fin.action_space.high[0] == np.float32(math.radians(15.0))
    res = ag.DepthEnv(action="residual", controller=CONTROLLER)
    assert res.action_space.high[0] == np.float32(math.radians(15.0) * ag.RESIDUAL_FRACTION)
    paper = ag.DepthEnv("paper_case2_afsmc_uncertain")         # unlimited fins: the default
    assert paper.action_space.high[0] == np.float32(math.radians(ag.DEFAULT_FIN_LIMIT_DEG))
    assert ag.DepthEnv(action_limit=0.1).action_space.high[0] == np.float32(0.1)


def test_same_seed_same_episode_and_observations_are_not_mutated():
    envs = [ag.DepthEnv(campaign=CAMPAIGN, action="residual", controller=CONTROLLER)
            for _ in range(2)]
    actions = random_actions(envs[0], 300)
    first = [rollout(env, actions, seed=7) for env in envs]
    for a, b in zip(first[0][:3], first[1][:3]):
        assert np.array_equal(a, b)
    # the next episode (no seed: the stream goes on) is the same in both too, and differs
    second = [rollout(env, actions, seed=None) for env in envs]
    for a, b in zip(second[0][:3], second[1][:3]):
        assert np.array_equal(a, b)
    assert not np.array_equal(first[0][0], second[0][0])
    # the observations handed out earlier were not overwritten by later steps
    obs0, _ = envs[0].reset(seed=7)
    kept = obs0.copy()
    envs[0].step(actions[0])
    assert np.array_equal(obs0, kept) and np.array_equal(obs0, first[0][0][0])


def test_different_seeds_draw_different_cases():
    env = ag.DepthEnv(campaign=CAMPAIGN, fixed_seed=True)     # the noise stays; factors move
    actions = np.zeros((200, 1), np.float32)
    runs, factors = [], []
    for seed in (1, 2):
        obs, rewards, states, _ = rollout(env, actions, seed)
        runs.append(states)
        factors.append(env.factors)
        assert env.scenario.spec.seed == ag.DepthEnv().scenario.spec.seed
    assert set(factors[0]) == set(factors[1]) == {
        "disturbance.waves.Hs", "disturbance.waves.Tp", "disturbance.vertical_current",
        "disturbance.heave_force", "sensors.z.noise_std", "uncertainty.coefficient_pct.M_uw",
        "uncertainty.coefficient_pct.M_uq", "uncertainty.coefficient_pct.Z_uu_ds",
        "uncertainty.coefficient_pct.M_uu_ds"}
    for f in factors:
        assert 0.0 <= f["disturbance.waves.Hs"] <= 2.0 and 5.0 <= f["disturbance.waves.Tp"] <= 10.0
        assert -0.15 <= f["disturbance.vertical_current"] <= 0.15
    assert all(factors[0][k] != factors[1][k] for k in factors[0])
    # the drawn values are the ones flown: the episode's scenario carries them
    assert env.scenario.spec.disturbance.waves.Hs == factors[1]["disturbance.waves.Hs"]
    assert not np.array_equal(runs[0], runs[1])
    # without a campaign, the reset's seed draws the sensor noise and wave phases
    plain = ag.DepthEnv()
    (o1, _, _, i1), (o2, _, _, i2) = (rollout(plain, actions[:50], s) for s in (1, 2))
    assert not np.array_equal(o1, o2)


def _flown(env):
    """A zero-residual episode: per step, the true state after it, the fin, the command."""
    obs, info = env.reset(seed=0)
    states, fins, commands = [info["state"]], [], []
    zero = np.zeros(1, np.float32)
    while True:
        obs, reward, terminated, truncated, info = env.step(zero)
        states.append(info["state"])
        fins.append(info["fin"])
        commands.append(info["u_cmd"])
        if terminated or truncated:
            return np.array(states), np.array(fins), np.array(commands), info


@pytest.mark.parametrize("scenario", [None, "dt_0.002"], ids=["sea_state_hold", "ratio_5"])
def test_zero_residual_is_the_package_simulation_bit_for_bit(scenario):
    sc = None if scenario is None else scenario_with(dt=0.002, duration=10.0, window=None)
    # the scenario's own seed, and (ratio 5) a drawn one the episode's scenario carries
    env = ag.DepthEnv(sc, action="residual", controller=CONTROLLER,
                      fixed_seed=scenario is None)
    states, fins, commands, info = _flown(env)
    assert info["status"] is RunStatus.OK and len(fins) == env.max_episode_steps
    assert (env.scenario.spec.seed == ag.DepthEnv().scenario.spec.seed) == (scenario is None)
    run = env.scenario.run(controller=env.controller, warn=False)
    log = run.series(0)
    ratio = int(round(env.period / env.scenario.spec.dt))
    assert ratio == (1 if scenario is None else 5)
    at = ratio * np.arange(len(states))
    logged = np.column_stack([log[c][at] for c in ("w", "q", "theta", "z", "x")])
    assert np.array_equal(states, logged)
    assert np.array_equal(fins, log["u_fin"][at[1:] - 1])       # the fin over each period's end
    assert np.array_equal(commands, log["u_cmd"][at[:-1]])      # the command of each period


def test_divergence_terminates_with_the_penalty_and_a_status():
    sc = scenario_with(max_pitch_deg=3.0)
    env = ag.DepthEnv(sc, reward_weights={"divergence": 2.0})
    env.reset(seed=0)
    full = env.action_space.high.copy()
    for n in range(1, env.max_episode_steps + 1):
        obs, reward, terminated, truncated, info = env.step(full)
        if terminated:
            break
    assert terminated and not truncated and n < env.max_episode_steps
    assert info["status"] is RunStatus.DIVERGED_PITCH
    assert abs(info["state"][2]) > math.radians(3.0) and 0 < info["t_end"] <= n * env.period
    assert reward == -2.0 * (env.max_episode_steps - n + 1)
    assert env.observation_space.contains(obs)
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.array([np.nan], np.float32))
    assert terminated and info["status"] is RunStatus.DIVERGED_NONFINITE
    assert reward == -2.0 * env.max_episode_steps and np.all(np.isfinite(obs))


def test_reward_is_the_documented_equation_and_truncation():
    w = ag.RewardWeights(depth=2.0, pitch=3.0, fin=0.5, fin_rate=0.25, action=4.0)
    env = ag.DepthEnv(reward_weights=w._asdict(), max_episode_seconds=0.05)
    assert env.max_episode_steps == 5
    obs, info = env.reset(seed=3)
    delta_prev, T = info["fin"], env.period
    for n in range(1, 6):
        a = np.array([0.02 * n], np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        x = info["state"]
        z_ref, th_ref = float(obs[4]), float(obs[5])          # float32 in the observation
        delta = info["fin"]
        expect = -(2.0 * (x[3] - z_ref) ** 2 + 3.0 * (x[2] - th_ref) ** 2 + 0.5 * delta ** 2
                   + 0.25 * ((delta - delta_prev) / T) ** 2 + 4.0 * float(a[0]) ** 2)
        assert reward == pytest.approx(expect, rel=1e-5, abs=1e-9)
        assert truncated == (n == 5) and not terminated
        delta_prev = delta


@pytest.mark.parametrize("kwargs, key", [
    ({"action": "rudder"}, "action"),
    ({"action": "residual", "controller": "nope"}, "controller"),
    ({"controller": CONTROLLER}, "controller"),
    ({"campaign": "/no/such/campaign.toml"}, "campaign"),
    ({"scenario": "sea_state_hold", "campaign": CAMPAIGN}, "scenario"),
    ({"scenario": "no_such_scenario"}, "scenario"),
    ({"reward_weights": {"depht": 1.0}}, "reward_weights.depht"),
    ({"reward_weights": {"depth": -1.0}}, "reward_weights.depth"),
    ({"max_episode_seconds": 0.0}, "max_episode_seconds"),
    ({"action_limit": float("nan")}, "action_limit"),
    ({"render_mode": "human"}, "render_mode"),
])
def test_bad_arguments_name_the_key(kwargs, key):
    with pytest.raises(InputError) as err:
        ag.DepthEnv(**kwargs)
    assert err.value.key == key


def test_bad_campaign_file_names_the_file_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('schema_version = 1\nname = "bad"\nscenario = "sea_state_hold"\n'
                    'controllers = ["lqi"]\ncases = 4\nseed = 1\n\n'
                    '[factors."plant.no_such_key"]\ndistribution = "uniform"\n'
                    'low = 0.0\nhigh = 1.0\n')
    with pytest.raises(InputError) as err:
        ag.DepthEnv(campaign=path)
    assert err.value.source == str(path) and err.value.key == "factors.plant.no_such_key"


def test_bad_step_and_reset_arguments():
    env = ag.DepthEnv()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(1, np.float32))
    env.reset(seed=0)
    with pytest.raises(InputError) as err:
        env.step(np.zeros(2))
    assert err.value.key == "action"
    with pytest.raises(InputError) as err:
        env.reset(options={"x0": [0, 0, 0, 1]})
    assert err.value.key == "options"


def test_measure_env_speed_reports_each_mode():
    out = ag.measure_env_speed(steps=2000, modes=("fin", "residual"), controller=CONTROLLER)
    assert out["scenario"] == ag.DEFAULT_SCENARIO and out["steps"] == 2000
    for mode in ("fin", "residual"):
        assert out[mode]["steps_per_s"] > 0 and out[mode]["cpu_s"] > 0


def test_the_docs_examples_run(capsys, monkeypatch):
    """docs/gym.md's Python blocks, in order, in one namespace, from the repository root (the
    campaign path of its second block is relative to it)."""
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    blocks = re.findall(r"```python\n(.*?)```", (root / "docs/gym.md").read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(root)
    namespace: dict = {}
    for code in blocks:
        exec(compile(code, "docs/gym.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "zero residual == Scenario.run(): True" in out
    assert "steps per CPU-second" in out


def test_a_non_numeric_action_is_refused_not_flown_as_nan():
    """Hardening 2: env.step(None) was taken as a NaN action (the run then ended as
    non-finite); None, text and objects are refused, naming the action."""
    import gymnasium
    import afsmc.gym  # noqa: F401
    from afsmc.errors import InputError
    env = gymnasium.make("afsmc/Depth-v0")
    env.reset(seed=0)
    for bad in (None, "0.1", [None], object()):
        with pytest.raises(InputError) as info:
            env.step(bad)
        assert info.value.key == "action"
    obs, reward, terminated, truncated, info = env.step(np.array([0.01]))
    assert np.all(np.isfinite(obs)) and not terminated
