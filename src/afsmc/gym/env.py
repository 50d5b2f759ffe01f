"""``DepthEnv``: depth control of the package's vehicle as a Gymnasium environment."""
from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces

from ..errors import InputError, short_repr
from ..scenario.ranges import MAX_SEED
from ..sim.closed_loop import STATUS_OK, workspace
from ..sim.plant import N_STATE
from ..sim.simulate import status_of
from ..sim.stepper import (LS_DELTA, LS_K, LS_STATUS, LS_T_END, LS_X, PlantStepper,
                          stepper_kwargs)
from . import kernel as kn
from .domain import campaign_plan, case_scenario, draw_case

#: The scenario flown when none is given (and no campaign names one).
DEFAULT_SCENARIO = "sea_state_hold"
#: The fin-mode action bound (deg) when the scenario's fins are unlimited (``fins.max_deg``
#: inf, as in the paper's scenarios): the REMUS stern planes' +-15 deg.
DEFAULT_FIN_LIMIT_DEG = 15.0
#: The residual-mode action bound as a fraction of the fin-mode one.
RESIDUAL_FRACTION = 0.25
ACTION_MODES = ("fin", "residual")


class RewardWeights(NamedTuple):
    """The reward's weights (the equation: :class:`DepthEnv`). SI units, radians.

    Attributes
    ----------
    depth : float
        On (z - z_ref)^2, 1/m^2.
    pitch : float
        On (theta - theta_ref)^2, 1/rad^2.
    fin : float
        On delta^2, 1/rad^2.
    fin_rate : float
        On ((delta - delta_prev) / T)^2, s^2/rad^2.
    action : float
        On a^2 (the clipped action), 1/rad^2.
    divergence : float
        Per step left in the episode, on a divergence.
    """

    depth: float = 1.0          # 1/m^2, on (z - z_ref)^2
    pitch: float = 0.0          # 1/rad^2, on (theta - theta_ref)^2
    fin: float = 0.1            # 1/rad^2, on delta^2
    fin_rate: float = 0.01      # s^2/rad^2, on ((delta - delta_prev) / T)^2
    action: float = 0.0         # 1/rad^2, on a^2 (the clipped action)
    divergence: float = 10.0    # per step left in the episode, on a divergence


def _check_weights(weights) -> RewardWeights:
    """``weights`` (None, a dict or a :class:`RewardWeights`) as finite numbers >= 0."""
    if weights is None:
        return RewardWeights()
    if isinstance(weights, RewardWeights):
        items = weights._asdict()
    elif isinstance(weights, dict):
        items = dict(weights)
    else:
        raise InputError("<argument>", "reward_weights", "a dict or RewardWeights of "
                         + ", ".join(RewardWeights._fields), type(weights).__name__)
    for name, value in items.items():
        if name not in RewardWeights._fields:
            raise InputError("<argument>", f"reward_weights.{name}", "a weight among "
                             + ", ".join(RewardWeights._fields), repr(name))
        if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                and math.isfinite(value) and value >= 0):
            raise InputError("<argument>", f"reward_weights.{name}", "a finite number >= 0",
                             short_repr(value))
    return RewardWeights(**{k: float(v) for k, v in items.items()})


def _check_choice(value, key: str, allowed) -> str:
    if not (isinstance(value, str) and value in allowed):
        raise InputError("<argument>", key, " or ".join(f'"{a}"' for a in allowed),
                         short_repr(value))
    return value


def _positive(value, key: str, what: str) -> float:
    if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0):
        raise InputError("<argument>", key, what, short_repr(value))
    return float(value)


def _load_scenario(scenario):
    """A :class:`afsmc.scenario.Scenario` from a name, a path or itself."""
    from ..scenario import Scenario
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise InputError("<argument>", "scenario", "a shipped scenario name, a scenario file "
                         "or an afsmc.scenario.Scenario", type(scenario).__name__)
    try:
        return Scenario.load(scenario)
    except InputError as exc:
        if exc.key != "<file>" or exc.source != str(scenario):
            raise
        raise InputError("<argument>", "scenario", exc.expected,
                         f"{str(scenario)!r}: {exc.found}") from None


def _action_value(action) -> float:
    """The one number of an action (an array of shape (1,) on the fast path)."""
    if type(action) is np.ndarray and action.shape == (1,):
        return float(action[0])
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.dtype.kind in "iuf":   # not None, text or objects (None was
        arr = arr.astype(float).reshape(-1)           # taken as a NaN action: hardening 2)
    else:
        arr = None
    if arr is None or arr.size != 1:
        raise InputError("<argument>", "action", "one number (rad), e.g. an array of shape "
                         "(1,)", short_repr(action))
    return float(arr[0])


def _not_reset(*args):
    """The step of an environment that has not been reset."""
    raise gymnasium.error.ResetNeeded("call reset() before step()")


class DepthEnv(gymnasium.Env):
    r"""Depth keeping of the package's vehicle (plant, fins, sensors, waves, mission of a
    scenario) as a Gymnasium environment: one step is one controller period.

    Parameters
    ----------
    scenario : str, path or Scenario, optional
        A shipped scenario name, a scenario file or a :class:`afsmc.scenario.Scenario`
        (default ``"sea_state_hold"``; with ``campaign``: the campaign's base scenario, and
        ``scenario`` must not be given).
    action : {"fin", "residual"}
        ``"fin"``: the action is the fin command (rad). ``"residual"``: the action is added to
        the command of ``controller``, flown in the same compiled step.
    controller : str, optional
        Residual mode: the controller type whose command the action corrects (a name of
        ``afsmc.scenario`` controller types, its gains as :meth:`Scenario.controller_named`
        gives them); default: the scenario's ``[controller]``. Not allowed in fin mode.
    campaign : str or path, optional
        A campaign file (or a shipped campaign's name, e.g. ``"sea_state"``): every reset
        draws a new case from its factors' distributions (domain randomisation,
        :mod:`afsmc.gym.domain`) and flies it.
    max_episode_seconds : float, optional
        Truncation time (s); default: the scenario's ``duration``. An episode has
        N = floor(max_episode_seconds / T) steps, T the controller period.
    action_limit : float, optional
        The action bound (rad). Default: fin mode, the fins' ``max_deg`` (or
        ``DEFAULT_FIN_LIMIT_DEG`` = 15 deg when the fins are unlimited); residual mode,
        ``RESIDUAL_FRACTION`` = 0.25 of that. Actions beyond it are clipped.
    reward_weights : dict or RewardWeights, optional
        Weights of the reward (below); names not given keep their defaults.
    fixed_seed : bool
        True: every episode flies the scenario's own ``seed`` (the sensor noise and wave
        phases of :meth:`Scenario.run`); the reset's seed then draws only a campaign's factor
        values. False (default): each reset draws the scenario seed too.
    render_mode : None
        Nothing is rendered.

    Notes
    -----
    **Step.** Sample n (time t_n = n T) is taken; the agent sees the observation o_n and
    returns a_n; the fin command u_n = clip(a_n, +-a_max) (fin mode) or
    u_n = u_ctrl,n + clip(a_n, +-a_max) (residual mode, u_ctrl,n the controller's command
    for sample n) is held for one period T through the fins (saturation, rate limit, lag),
    the plant is integrated (RK4, the scenario's dt) and sample n + 1 is taken.

    **Observation** (float32, shape (7,) or (8,) in residual mode; a Box of every finite
    float32), SI units and radians, names in :attr:`observation_names`:
    [w, q, theta, z] measured (as the scenario's sensors hold them: noise, bias, sample
    rate; w m/s, q rad/s, theta rad, z m positive down), z_ref (m) and theta_ref (rad, the
    pitch that flies the reference's depth rate), the fin angle delta (rad) after the last
    period, and in residual mode u_ctrl (rad), the controller's command for the coming
    period. After a divergence, NaN entries are written as 0 and infinite ones as the
    largest float32.

    **Action**: Box(-a_max, a_max, (1,), float32), rad.

    **Reward** of the step from sample n to n + 1, with the true state at n + 1::

        r_n = -( w_depth (z - z_ref)^2 + w_pitch (theta - theta_ref)^2 + w_fin delta^2
                 + w_fin_rate ((delta - delta_prev) / T)^2 + w_action a^2 )

    z_ref, theta_ref: the references of sample n + 1; delta, delta_prev: the fin angle at
    the end and the start of the period; a: the clipped action (the fin command in fin
    mode, the residual in residual mode). Defaults (:class:`RewardWeights`): w_depth 1,
    w_pitch 0, w_fin 0.1, w_fin_rate 0.01, w_action 0. When the loop diverges (a state
    beyond the bound, |theta| beyond the scenario's ``max_pitch_deg``, a non-finite state,
    command or action) the episode terminates with

        r_n = -w_divergence (N - n)

    (N - n: the steps left, this one included; default w_divergence 10), so that diverging
    never pays better than flying on at a cost below w_divergence a step. The episode is
    truncated after N steps.

    **info**: ``t`` (s), ``state`` (the true [w, q, theta, z, x_n]), ``status`` (a
    :class:`afsmc.sim.RunStatus`, "ok" while flying), ``fin`` (rad), ``u_cmd`` (the command
    flown over the last period, rad), residual mode ``u_controller``; after a divergence
    ``t_end`` (s); at a reset ``scenario_seed`` and ``factors`` (a campaign's drawn values
    by dotted key).

    **Seeding.** ``reset(seed=s)`` seeds :attr:`np_random`, which draws in this order the
    campaign's factor values (if any) and the scenario seed (unless ``fixed_seed``): the
    same seed and actions give the same episode, bit for bit.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario=None, action: str = "fin", controller: str | None = None,
                 campaign=None, max_episode_seconds: float | None = None,
                 action_limit: float | None = None, reward_weights=None,
                 fixed_seed: bool = False, render_mode: str | None = None):
        self._mode = _check_choice(action, "action", ACTION_MODES)
        self._residual = self._mode == "residual"
        if render_mode is not None:
            raise InputError("<argument>", "render_mode", "None (DepthEnv does not render)",
                             short_repr(render_mode))
        if not isinstance(fixed_seed, bool):
            raise InputError("<argument>", "fixed_seed", "True or False", short_repr(fixed_seed))
        self._fixed_seed = fixed_seed
        self._controller_name = self._check_controller_name(controller)
        self._plan = None if campaign is None else campaign_plan(campaign)
        base = self._base = self._base_scenario(scenario)
        nav = base.spec.navigation_keys()
        if nav:
            raise InputError(base.source, nav[0], "no navigation keys (DepthEnv observes the "
                             "held samples of today's sensors: no estimator, faults or "
                             "navigation sensor features; afsmc.sim.simulate flies them)",
                             ", ".join(nav))
        weights = self.reward_weights = _check_weights(reward_weights)
        self._weights = np.array([getattr(weights, name) for name in kn.REWARD_TERMS])
        self._w_div = weights.divergence
        self._controller = self._build_controller(base)
        self._seconds = (float(base.spec.duration) if max_episode_seconds is None else
                         _positive(max_episode_seconds, "max_episode_seconds",
                                   "a duration > 0 s"))
        limit = self._default_limit(base) if action_limit is None else \
            _positive(action_limit, "action_limit", "an angle > 0 rad")
        self._limit = float(np.float32(limit))
        self._make_spaces()
        self._extra = np.zeros(kn.N_EXTRA)
        self._inputs = None if self._plan is not None else stepper_kwargs(base)
        self._waves = self._stepper = None
        self._scenario, self._factors = base, {}
        self._n, self._n_max = 0, self._episode_steps(self._period_of(base, self._controller))
        self._step, self._args = _not_reset, ()

    # -- construction ----------------------------------------------------------------
    def _base_scenario(self, scenario):
        """The scenario given, the default one, or the campaign's base scenario."""
        if self._plan is None:
            return _load_scenario(DEFAULT_SCENARIO if scenario is None else scenario)
        if scenario is not None:
            raise InputError("<argument>", "scenario", "no scenario with a campaign (the "
                             "campaign file names its base scenario)", short_repr(scenario))
        from ..scenario import Scenario
        plan = self._plan
        return Scenario.from_dict(plan.base_raw, Path(plan.base_source).parent,
                                  plan.base_source)

    def _make_spaces(self) -> None:
        """The observation and action spaces (class docstring) and the observation buffer."""
        names = kn.OBS_RESIDUAL if self._residual else kn.OBS_FIN
        self.observation_names: tuple[str, ...] = names
        self.observation_space = spaces.Box(-kn.F32_MAX, kn.F32_MAX, (len(names),),
                                            np.float32)
        self.action_space = spaces.Box(-self._limit, self._limit, (1,), np.float32)
        self._obs = np.zeros(len(names), dtype=np.float32)

    def _check_controller_name(self, controller) -> str | None:
        from ..scenario.controller_specs import CONTROLLER_TYPES
        if controller is None:
            return None
        if not self._residual:
            raise InputError("<argument>", "controller", 'no controller with action = "fin" '
                             '(the action is the fin command; use action = "residual")',
                             short_repr(controller))
        return _check_choice(controller, "controller", CONTROLLER_TYPES)

    def _build_controller(self, scenario):
        """The residual mode's controller for ``scenario`` (None in fin mode)."""
        if not self._residual:
            return None
        if self._controller_name is None:
            return scenario.controller()
        return scenario.controller_named(self._controller_name)[0]

    @staticmethod
    def _period_of(scenario, controller) -> float:
        """The controller period T: the residual controller's, else ``[controller]``'s."""
        if controller is not None:
            return controller.dt
        return float(scenario.spec.controller.period)

    def _episode_steps(self, period: float) -> int:
        n = int(math.floor(self._seconds / period * (1 + 1e-12)))
        if n < 1:
            raise InputError("<argument>", "max_episode_seconds", f"at least one controller "
                             f"period ({period} s)", repr(self._seconds))
        return n

    def _default_limit(self, scenario) -> float:
        max_deg = scenario.spec.fins.max_deg
        limit = math.radians(max_deg if math.isfinite(max_deg) else DEFAULT_FIN_LIMIT_DEG)
        return limit * RESIDUAL_FRACTION if self._residual else limit

    # -- episodes --------------------------------------------------------------------
    def _draw_scenario(self):
        """(scenario, factors, scenario seed) of the next episode, drawn from
        :attr:`np_random` in this order: a campaign's factor values, the seed (unless
        ``fixed_seed``). The scenario is the one the episode flies, its seed included."""
        factors, document = ({}, None) if self._plan is None else \
            draw_case(self._plan, self.np_random)
        seed = int(self._base.spec.seed) if self._fixed_seed else \
            int(self.np_random.integers(0, MAX_SEED, endpoint=True))
        if document is not None:
            document["seed"] = seed
            return case_scenario(self._plan, document, factors), factors, seed
        base = self._base
        if seed == base.spec.seed:
            return base, factors, seed
        return type(base)(base.spec.model_copy(update={"seed": seed}), base.folder,
                          base.source), factors, seed

    def _new_stepper(self, scenario, period: float, seed: int) -> tuple:
        """The loop parts of the episode: a new stepper, or (a scenario without waves whose
        stepper exists) the same one with the new seed (sensor noise is keyed by the seed at
        every sample; only the waves' phases are drawn when the plant is packed)."""
        if self._plan is not None:
            inputs = stepper_kwargs(scenario)
        else:
            inputs = self._inputs
            if self._waves is None:
                self._waves = inputs["disturbance"].waves.Hs > 0
            if self._stepper is not None and not self._waves:
                ls, work, cache, arrays, x0 = self._stepper.loop_parts()
                return ls, work, cache, arrays._replace(seed=np.uint64(seed)), x0
        self._stepper = PlantStepper(period=period, seed=seed, **inputs)
        return self._stepper.loop_parts()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (see the class docstring, "Seeding"); returns (observation,
        info).

        Parameters
        ----------
        seed : int, optional
            Seeds :attr:`np_random` (a campaign's factor values, then the scenario seed).
        options : dict, optional
            None or ``{}``: the environment takes no reset options.

        Returns
        -------
        observation : ndarray
            The first observation (float32, class docstring).
        info : dict
            The step info (class docstring) with ``scenario_seed`` and ``factors``.
        """
        super().reset(seed=seed)
        if options:
            raise InputError("<argument>", "options", "no reset options (None or {})",
                             short_repr(options))
        scenario, self._factors, scenario_seed = self._draw_scenario()
        if self._plan is not None:
            self._controller = self._build_controller(scenario)
        period = self._period_of(scenario, self._controller)
        self._n_max = self._episode_steps(period)
        ls, work, cache, arrays, x0 = self._new_stepper(scenario, period, scenario_seed)
        self._scenario, self._ls, self._dt = scenario, ls, arrays.dt
        self._step, self._args = self._start_loop(ls, work, cache, arrays, x0)
        self._n = 0
        info = self._info(int(ls[LS_STATUS]))
        info["scenario_seed"] = scenario_seed
        info["factors"] = dict(self._factors)
        return self._obs.copy(), info

    def _start_loop(self, ls, work, cache, arrays, x0) -> tuple:
        """Reset the loop (and the residual controller) through their compiled resets;
        (compiled step, its arguments but the action) of the episode."""
        self._extra[:] = 0.0
        if self._residual:
            ctrl = self._controller
            cwork = workspace(ctrl)
            state0 = np.ascontiguousarray(ctrl.init(), dtype=float)
            kn.residual_reset(ls, work, cache, arrays, ctrl.params, cwork, state0, x0,
                              self._obs, self._extra)
            args = (ls, work, cache, arrays, ctrl.params, cwork, int(state0.shape[0]),
                    self._weights, self._obs, self._extra, self._limit)
            fn = kn.residual_step
        else:
            kn.fin_reset(ls, work, cache, arrays, x0, self._obs, self._extra)
            args = (ls, work, cache, arrays, self._weights, self._obs, self._extra,
                    self._limit)
            fn = kn.fin_step
        return kn.entry_point(fn, args + (0.0,)), args

    def step(self, action):
        """Fly one controller period; returns (observation, reward, terminated, truncated,
        info) (see the class docstring).

        Parameters
        ----------
        action : float or array_like
            One number, rad (an array of shape (1,)): the fin command, or the residual added
            to the controller's command; clipped to the action limit.

        Returns
        -------
        observation : ndarray
            The observation at the next sample (float32).
        reward : float
            The step's reward, or -w_divergence (N - n) on a divergence.
        terminated : bool
            The loop diverged.
        truncated : bool
            The episode's N steps are flown.
        info : dict
            The step info (class docstring).
        """
        cost = self._step(*self._args, _action_value(action))
        status = int(self._ls[LS_STATUS])
        self._n += 1
        if status == STATUS_OK:
            reward, terminated, truncated = -cost, False, self._n >= self._n_max
        else:
            reward = -self._w_div * max(self._n_max - self._n + 1, 1)
            terminated, truncated = True, False
        return self._obs.copy(), reward, terminated, truncated, self._info(status)

    def _info(self, status: int) -> dict:
        """The step's info (class docstring)."""
        ls = self._ls
        info = {"t": float(ls[LS_K]) * self._dt, "state": ls[LS_X:LS_X + N_STATE].copy(),
                "status": status_of(status),
                "fin": float(ls[LS_DELTA]), "u_cmd": float(self._extra[kn.X_U_CMD])}
        if self._residual:
            info["u_controller"] = float(self._extra[kn.X_U_CTRL])
        if status != STATUS_OK:
            info["t_end"] = float(ls[LS_T_END])
        return info

    # -- what the episode flies ------------------------------------------------------
    @property
    def scenario(self):
        """The scenario of the current episode (a campaign's drawn case)."""
        return self._scenario

    @property
    def controller(self):
        """The residual mode's controller of the current episode (None in fin mode)."""
        return self._controller

    @property
    def factors(self) -> dict:
        """The campaign's factor values of the current episode, by dotted key ({} without a
        campaign)."""
        return dict(self._factors)

    @property
    def period(self) -> float:
        """The controller period T (s): one step."""
        return self._period_of(self._scenario, self._controller)

    @property
    def max_episode_steps(self) -> int:
        """N: the steps of an episode that does not diverge."""
        return self._n_max

    @property
    def action_mode(self) -> str:
        """``"fin"`` or ``"residual"``: what the action is."""
        return self._mode
