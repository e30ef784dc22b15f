"""Gymnasium wrappers that carry variable time steps and MOSEAC's reward to any environment.

``VariableTimeStep(env, t_min, t_max)`` turns an environment with a fixed control period into a
variable-time-step one: the action gains a leading duration, and the wrapped environment's
action is held for as many of its base steps as the duration covers.

``MoseacReward(env, psi=None, ...)`` replaces a variable-time-step environment's reward with
MOSEAC's adaptive one (the paper's Definitions 1 to 5), computed by the Rust crate moseac-sched
itself, the scheduler ``vts train`` runs. The order is fixed:
``MoseacReward(VariableTimeStep(env, t_min, t_max))``; the other order is refused.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["MoseacReward", "VariableTimeStep"]

#: How far from a whole number of base periods ``t_min / dt`` and ``t_max / dt`` may be (relative),
#: so that 0.15 / 0.05 = 2.9999999999999996 still reads as three base steps.
_GRID = 1e-9


def _seconds(name: str, value: Any) -> float:
    """``value`` as a finite number of seconds > 0, or a ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number of seconds > 0, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of seconds > 0, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a finite number of seconds > 0, got {value!r}")
    return x


def _wrappers(env: gym.Env):
    """``env`` and every environment it wraps, outermost first."""
    while True:
        yield env
        if not isinstance(env, gym.Wrapper):
            return
        env = env.env


def _declared_t_min(env: gym.Env) -> float | None:
    """The shortest duration a variable-time-step environment declares: a wrapper's ``t_min``
    (``VariableTimeStep``) or its configuration's (``vts/Kinematics-v0``); None for any other."""
    for e in _wrappers(env):
        if isinstance(e, VariableTimeStep):
            return e.t_min
    config = getattr(env.unwrapped, "config", None)
    if isinstance(config, dict) and "t_min" in config:
        return float(config["t_min"])
    return None


class VariableTimeStep(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Any environment with a fixed control period, as a variable-time-step one.

    The action is ``[duration, *action]``: a duration in ``[t_min, t_max]`` seconds before the
    wrapped environment's own action. A step holds that action for ``k`` base steps of the
    environment's period ``dt`` and returns the sum of their rewards; it stops early when the
    episode terminates or is truncated inside the held steps.

    **Durations on the grid of dt.** The environment can only run whole base steps, so
    ``t_min`` and ``t_max`` must be whole numbers (at least one) of ``dt``: a ``t_min`` below
    ``dt``, or between two multiples of it, is refused, since the wrapper could not run it (and
    MOSEAC's R_tau = t_min / t, computed from a duration that never ran, would be wrong). A
    duration asked for is rounded to the nearest whole number of base steps, ``k =
    round(duration / dt)`` (the quotient is a float, so a duration at an exact half step may
    round either way), which lies in ``[t_min / dt, t_max / dt]``.

    ``info["duration"]`` is the duration the step held the action, ``k * dt``: the one MOSEAC's
    R_tau is computed from, as ``vts/Kinematics-v0`` reports its commanded duration;
    ``info["requested_duration"]`` the duration asked for; ``info["elapsed"]`` the time that
    passed (``k * dt``, less when the episode ended inside the held steps) and
    ``info["base_steps"]`` how many steps ran.

    The period is ``dt`` if given, else the wrapped environment's own ``dt`` (Pendulum and the
    MuJoCo environments have one; MountainCarContinuous, for one, does not); an environment
    without one needs ``dt``. The wrapped action space must be a one-dimensional ``Box`` of
    floats, and the wrapped environment must not already take a duration (a ``VariableTimeStep``,
    ``vts/Kinematics-v0``) nor have MOSEAC's reward (``MoseacReward`` goes outside:
    ``MoseacReward(VariableTimeStep(env, ...))``).
    """

    def __init__(self, env: gym.Env, t_min: float, t_max: float, dt: float | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, t_min=t_min, t_max=t_max, dt=dt)
        gym.Wrapper.__init__(self, env)
        name = env.unwrapped.__class__.__name__
        if any(isinstance(e, MoseacReward) for e in _wrappers(env)):
            raise ValueError(
                "VariableTimeStep goes inside MoseacReward, not around it: wrap the "
                "fixed-period environment in VariableTimeStep first, "
                "MoseacReward(VariableTimeStep(env, t_min, t_max))"
            )
        if _declared_t_min(env) is not None:
            raise ValueError(
                f"VariableTimeStep: {name} already takes a duration (it declares a t_min); wrap "
                "only an environment with a fixed control period"
            )
        self.t_min = _seconds("t_min", t_min)
        self.t_max = _seconds("t_max", t_max)
        if self.t_max < self.t_min:
            raise ValueError(f"t_max must be >= t_min = {self.t_min}, got {t_max!r}")
        base = env.action_space
        if (
            not isinstance(base, spaces.Box)
            or len(base.shape) != 1
            or not np.issubdtype(base.dtype, np.floating)
        ):
            raise ValueError(
                f"the wrapped action space must be a one-dimensional Box of floats, got {base}"
            )
        if dt is None:
            dt = getattr(env.unwrapped, "dt", None)
            if dt is None:
                raise ValueError(
                    f"dt: {name} has no control period `dt`; pass dt=<seconds per base step>"
                )
        self.dt = _seconds("dt", dt)
        self._k_min = self._whole_steps("t_min", self.t_min)
        self._k_max = self._whole_steps("t_max", self.t_max)
        dtype = base.dtype
        self.action_space = spaces.Box(
            low=np.concatenate([[self.t_min], base.low]).astype(dtype),
            high=np.concatenate([[self.t_max], base.high]).astype(dtype),
            dtype=dtype,
        )

    def _whole_steps(self, name: str, seconds: float) -> int:
        """``seconds / dt`` as a whole number >= 1, or a ValueError naming the valid ones."""
        k = round(seconds / self.dt)
        if k >= 1 and abs(seconds / self.dt - k) <= _GRID * max(k, 1):
            return k
        below = max(1, math.floor(seconds / self.dt)) * self.dt
        above = max(1, math.ceil(seconds / self.dt)) * self.dt
        near = f"{below:g}" if below == above else f"{below:g} or {above:g}"
        raise ValueError(
            f"{name} must be a whole number >= 1 of the base period dt = {self.dt:g} s (the "
            f"durations the environment can run), got {seconds!r}; the nearest: {near}"
        )

    def base_steps(self, duration: float) -> int:
        """The base steps a duration covers: ``round(duration / dt)``, kept within
        ``[t_min / dt, t_max / dt]``."""
        return min(max(round(duration / self.dt), self._k_min), self._k_max)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have {self.action_space.shape[0]} values (a duration, then the "
                f"wrapped action), got {action.shape[0]}"
            )
        duration = float(action[0])
        # A float32 action space may round the bounds themselves by an ulp.
        slack = 1e-6 * self.t_max
        if not math.isfinite(duration) or not (
            self.t_min - slack <= duration <= self.t_max + slack
        ):
            raise ValueError(
                f"duration (action[0]) must be in [t_min, t_max] = [{self.t_min}, {self.t_max}] "
                f"seconds, got {duration!r}"
            )
        if not np.all(np.isfinite(action[1:])):
            raise ValueError(
                "the wrapped action (action[1:]) must be finite numbers, got "
                f"{action[1:].tolist()}"
            )
        inner = action[1:].astype(self.env.action_space.dtype)
        k = self.base_steps(duration)
        total: SupportsFloat = 0.0
        steps = 0
        terminated = truncated = False
        info: dict[str, Any] = {}
        obs = None
        while steps < k and not (terminated or truncated):
            obs, reward, terminated, truncated, info = self.env.step(inner)
            total = float(total) + float(reward)
            steps += 1
        info = dict(info)
        info.update(
            duration=k * self.dt,
            requested_duration=duration,
            elapsed=steps * self.dt,
            base_steps=steps,
        )
        return obs, float(total), terminated, truncated, info


def _check_every(value: Any) -> dict[str, int]:
    """``check_every`` as moseac-sched's table: an int is env steps; a dict passes through."""
    if isinstance(value, dict):
        keys = set(value)
        if len(keys) != 1 or not keys <= {"env_steps", "episodes"}:
            raise ValueError(
                "check_every must be an integer >= 1 (environment steps) or one of "
                f"{{'env_steps': n}}, {{'episodes': n}}, got {value!r}"
            )
        (key, n), = value.items()
    else:
        key, n = "env_steps", value
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(
            "check_every must be an integer >= 1 (environment steps) or one of "
            f"{{'env_steps': n}}, {{'episodes': n}} with n >= 1, got {value!r}"
        )
    return {key: int(n)}


def _t_min_of(env: gym.Env) -> float:
    """The shortest duration a variable-time-step environment takes, or a ValueError that says
    to wrap a fixed-period one in ``VariableTimeStep`` first."""
    t_min = _declared_t_min(env)
    if t_min is not None:
        return t_min
    name = env.unwrapped.__class__.__name__
    raise ValueError(
        f"MoseacReward needs a variable-time-step environment, and {name} is not one (it "
        "declares no t_min): wrap it in VariableTimeStep first, "
        "MoseacReward(VariableTimeStep(env, t_min, t_max)); an environment of your own that "
        "reports info['duration'] passes t_min=<seconds>"
    )


class MoseacReward(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """MOSEAC's adaptive reward on a variable-time-step environment, computed by moseac-sched.

    Each step's task reward R_t (the wrapped environment's reward) and its commanded duration t
    (``info["duration"]``, which ``VariableTimeStep`` and ``vts/Kinematics-v0`` report) become
    ``alpha_m * R_t * (t_min / t) - alpha_eps`` (Definitions 1 and 2); a terminating step's
    reward passes unscaled, as in the published code (``terminal="shaped"`` forms it like any
    other, Definition 1 read literally). When an episode ends its average shaped reward is
    collected, and at every update point the scheduler checks the trend if ``check_every``
    steps (or episodes) have passed since the last check, raising alpha_m by ``psi`` when the
    averages fall (Definitions 4 and 5); alpha_eps follows alpha_m (Definition 3).

    **Update points** are the environment steps from ``updates_from`` on (that step included)
    that are multiples of ``update_every``; with the defaults, every step. Give the learner's:
    Stable-Baselines3's SAC updates once ``num_timesteps > learning_starts``, every
    ``train_freq`` steps, so ``updates_from=learning_starts + 1, update_every=train_freq``;
    ``vts train`` updates once ``train.learning_starts`` steps have passed, so
    ``updates_from=train.learning_starts, update_every=train.update_every``. (``learning_starts``
    is still taken as the same as ``updates_from``, with a DeprecationWarning, for it reads as
    SB3's argument and is not.)

    **psi** defaults to the paper's 1e-4 (its Appendix C table, the ``"paper"`` preset; the
    authors' published code ran 0.1, the ``"published"`` preset). The paper warns that a high
    psi can make the reward explode and a small one needs long training; a value of one's own
    is an argument.

    Arguments left as ``None`` take the ``preset``'s value: ``"paper"`` (the paper's table: psi
    1e-4, alpha_m_init 1, no cap, Definition 1, the episode's mean reward per action, the slope
    over the averages collected) or ``"published"`` (the authors' code: psi 0.1,
    ``form="gain_on_penalty"``, ``episode_average={"per_slots": 500}``, ``slope={"padded":
    50}``). Both keep a terminating step's reward unscaled (``terminal="unscaled"``) and keep a
    check's averages when it finds fewer than two (``short_check="keep"``; ``"discard"`` empties
    them, as Algorithm 1 does). ``check_every`` is 50 environment steps in both; an int counts
    environment steps, ``{"episodes": n}`` counts episodes. ``alpha_m_max`` caps alpha_m: a
    raise that would cross it sets alpha_m to it exactly, and alpha_eps is Definition 3 of the
    capped gain; None, in both presets, is no cap. ``t_min`` defaults to the environment's
    shortest duration (``VariableTimeStep``'s or ``vts/Kinematics-v0``'s); an environment that
    declares none is refused unless ``t_min`` is given. ``docs/moseac-sched.md`` explains every
    switch.

    **info.** At every step ``info["moseac"]`` holds ``task_reward`` (R_t, also in
    ``info["task_reward"]``), ``shaped_reward`` (the reward returned), ``alpha_m`` and
    ``alpha_eps`` after the step's check (the step's reward used the values before it, which
    differ only when ``raised``), ``pending_averages`` (the averages collected since the last
    check), ``checks``, ``raises`` and ``raised`` (whether this step's check raised alpha_m); at
    an episode's last step also ``episode``: ``task_return`` (the sum of R_t, what the task
    scores), ``shaped_return``, ``steps`` and ``elapsed`` (seconds).
    ``vts_env.sb3.MoseacLogger`` logs them beside Stable-Baselines3's own
    ``rollout/ep_rew_mean``, which is the shaped return.

    **Vectorised environments** (SB3's ``n_envs``, ``gymnasium.vector``) build one
    ``MoseacReward`` per sub-environment, so each has its own scheduler, its own alpha_m, and
    sees only its share of the episodes. MOSEAC's Definitions 4 and 5 keep one alpha_m per
    training run, moved by the trend of the run's episode averages, so that every transition in
    the one replay buffer is shaped alike: train MOSEAC on one environment.

    ``state`` reads and sets the whole state (the scheduler's and the wrapper's counters), for
    checkpoints; the wrapper pickles exactly. A ``reset`` in the middle of an episode drops
    that episode: it is not collected.
    """

    def __init__(
        self,
        env: gym.Env,
        psi: float | None = None,
        alpha_m_init: float | None = None,
        check_every: int | dict[str, int] | None = None,
        *,
        preset: str = "paper",
        alpha_m_max: float | None = None,
        t_min: float | None = None,
        form: str | None = None,
        episode_average: str | dict[str, int] | None = None,
        slope: str | dict[str, int] | None = None,
        terminal: str | None = None,
        short_check: str | None = None,
        updates_from: int = 0,
        update_every: int = 1,
        learning_starts: int | None = None,
    ):
        if learning_starts is not None:
            if updates_from != 0:
                raise ValueError(
                    "learning_starts is the old name of updates_from: pass updates_from alone"
                )
            warnings.warn(
                "MoseacReward's learning_starts is deprecated, it is updates_from (the first "
                "environment step that is an update point); with Stable-Baselines3 pass "
                "updates_from=<its learning_starts> + 1",
                DeprecationWarning,
                stacklevel=2,
            )
            updates_from = learning_starts
        gym.utils.RecordConstructorArgs.__init__(
            self,
            psi=psi,
            alpha_m_init=alpha_m_init,
            check_every=check_every,
            preset=preset,
            alpha_m_max=alpha_m_max,
            t_min=t_min,
            form=form,
            episode_average=episode_average,
            slope=slope,
            terminal=terminal,
            short_check=short_check,
            updates_from=updates_from,
            update_every=update_every,
        )
        gym.Wrapper.__init__(self, env)
        from vts_env._native import MoseacScheduler

        if any(isinstance(e, MoseacReward) for e in _wrappers(env)):
            raise ValueError(
                "MoseacReward: the environment already has MOSEAC's reward (it is wrapped in "
                "MoseacReward); wrap it once"
            )
        for name, value, least in (
            ("updates_from", updates_from, 0),
            ("update_every", update_every, 1),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        config: dict[str, Any] = {
            "psi": psi,
            "alpha_m_init": alpha_m_init,
            "t_min": _seconds("t_min", t_min) if t_min is not None else _t_min_of(env),
            "form": form,
            "episode_average": episode_average,
            "slope": slope,
            "terminal": terminal,
            "short_check": short_check,
        }
        if check_every is not None:
            config["check_every"] = _check_every(check_every)
        if alpha_m_max is not None:
            config["alpha_m_max"] = alpha_m_max
        for name in ("psi", "alpha_m_init", "alpha_m_max"):
            value = config.get(name)
            if value is not None and (
                isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number))
            ):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if value is not None:
                config[name] = float(value)
        self.scheduler = MoseacScheduler(preset=preset, **config)
        #: The first environment step that is an update point.
        self.updates_from = int(updates_from)
        #: The environment steps between update points.
        self.update_every = int(update_every)
        self.env_steps = 0
        self.episodes = 0
        self.updates = 0
        self._episode = self._empty_episode()

    @staticmethod
    def _empty_episode() -> dict[str, float]:
        return {"shaped_return": 0.0, "task_return": 0.0, "steps": 0, "elapsed": 0.0}

    @property
    def alpha_m(self) -> float:
        """The gain alpha_m of Definition 1."""
        return self.scheduler.alpha_m

    @property
    def alpha_eps(self) -> float:
        """The per-step penalty alpha_eps of Definition 3."""
        return self.scheduler.alpha_eps

    @property
    def state(self) -> dict[str, Any]:
        """Everything the reward depends on: the scheduler's state and the wrapper's counters
        (environment steps, episodes, update points, the running episode's sums)."""
        return {
            "scheduler": self.scheduler.state,
            "env_steps": self.env_steps,
            "episodes": self.episodes,
            "updates": self.updates,
            "episode": dict(self._episode),
        }

    @state.setter
    def state(self, state: dict[str, Any]) -> None:
        from vts_env._native import MoseacScheduler

        missing = {"scheduler", "env_steps", "episodes", "updates", "episode"} - set(state)
        if missing:
            raise ValueError(f"state lacks {sorted(missing)}")
        scheduler = MoseacScheduler.from_state(state["scheduler"])
        episode = dict(state["episode"])
        if set(episode) != set(self._empty_episode()):
            raise ValueError(
                f"state['episode'] must have the keys {sorted(self._empty_episode())}, got "
                f"{sorted(episode)}"
            )
        self.scheduler = scheduler
        self.env_steps = int(state["env_steps"])
        self.episodes = int(state["episodes"])
        self.updates = int(state["updates"])
        self._episode = episode

    def _info(self, raised: bool) -> dict[str, Any]:
        s = self.scheduler
        return {
            "alpha_m": s.alpha_m,
            "alpha_eps": s.alpha_eps,
            "pending_averages": s.pending_averages,
            "checks": s.checks,
            "raises": s.raises,
            "raised": raised,
        }

    def reset(self, **kwargs):
        self._episode = self._empty_episode()
        obs, info = self.env.reset(**kwargs)
        info = dict(info)
        info["moseac"] = self._info(False)
        return obs, info

    def step(self, action):
        obs, task_reward, terminated, truncated, info = self.env.step(action)
        if "duration" not in info:
            raise ValueError(
                "MoseacReward needs the step's commanded duration in info['duration']; "
                f"{self.env.unwrapped.__class__.__name__} gives none: wrap it in "
                "VariableTimeStep first, MoseacReward(VariableTimeStep(env, t_min, t_max))"
            )
        task_reward = float(task_reward)
        duration = float(info["duration"])
        elapsed = float(info.get("elapsed", duration))
        terminal = bool(info.get("terminal", terminated))
        reward = self.scheduler.reward(task_reward, duration, elapsed, terminal)
        ep = self._episode
        ep["shaped_return"] += reward
        ep["task_return"] += task_reward
        ep["steps"] += 1
        ep["elapsed"] += elapsed
        self.env_steps += 1
        episode = None
        if terminated or truncated:
            self.scheduler.episode_end(
                ep["shaped_return"], ep["task_return"], ep["steps"], ep["elapsed"]
            )
            self.episodes += 1
            episode = ep
            self._episode = self._empty_episode()
        raised = False
        if self.env_steps >= self.updates_from and self.env_steps % self.update_every == 0:
            self.updates += 1
            raised = self.scheduler.update_tick(self.env_steps, self.episodes, self.updates)
        info = dict(info)
        info["task_reward"] = task_reward
        info["moseac"] = {
            "task_reward": task_reward,
            "shaped_reward": reward,
            **self._info(raised),
        }
        if episode is not None:
            info["moseac"]["episode"] = episode
        return obs, reward, terminated, truncated, info
