"""The kinematics environment of the MOSEAC paper as a Gymnasium environment.

The physics is the Rust crate ``vts-env`` itself, compiled into ``vts_env._native``: the same
code that ``vts train`` and ``vts rollout`` step, not a port. Importing this package registers
``vts/Kinematics-v0``::

    import gymnasium as gym
    import vts_env  # registers vts/Kinematics-v0

    env = gym.make("vts/Kinematics-v0", surface="snow", max_steps=200)
    obs, task = env.reset(seed=42)
    obs, reward, terminated, truncated, info = env.step([0.2, 100.0, 0.0])
    print(info["event"], info["elapsed"])

Observation (11 float64 numbers): agent x, y; obstacle x, y; goal x, y (m); agent vx, vy (m/s);
the last action's duration (s); the last force x, y as clamped (N). Action (3 numbers, in
physical units): duration (s) in [t_min, t_max], force x and y (N) in [-max_force, max_force];
values outside are clamped. The reward is the task reward R_t; ``info`` holds the event (``none``,
``goal``, ``obstacle``, ``wall``) and the reward parts (``task_reward``, ``duration``,
``elapsed``, ``terminal``) that SEAC's and MOSEAC's rewards are computed from.

A trained policy runs with no torch: ``vts export --run RUN`` writes ``RUN/policy.safetensors``,
and ``Policy.load(path).act(obs)`` gives its deterministic action in the environment's units
(for MOSEAC, SEAC and the fixed-rate SACs; a CTCO policy gives an option, its duration and
``2 * n_basis`` basis weights in newtons, which the environment does not take as one action)::

    policy = vts_env.Policy.load("runs/moseac/policy.safetensors")
    obs, task = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(policy.act(obs))

MOSEAC on any fixed-period environment: ``wrappers.VariableTimeStep`` adds the duration to its
action, ``wrappers.MoseacReward`` around it replaces its reward with MOSEAC's, computed by the
Rust moseac-sched (``MoseacScheduler``), and ``sb3.MoseacLogger`` (which needs
stable-baselines3) logs the task return beside Stable-Baselines3's shaped one::

    from vts_env.wrappers import MoseacReward, VariableTimeStep
    env = MoseacReward(VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5))
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vts_env._native import KinematicsEnv as NativeKinematicsEnv
from vts_env._native import MoseacScheduler, Policy, __version__
from vts_env import wrappers

__all__ = [
    "ENV_ID",
    "CONFIG_KEYS",
    "KinematicsEnv",
    "MoseacScheduler",
    "NativeKinematicsEnv",
    "Policy",
    "wrappers",
    "__version__",
]

#: The id under which importing this package registers the environment.
ENV_ID = "vts/Kinematics-v0"

#: The keyword arguments the environment takes: the keys of the Rust ``EnvConfig``.
CONFIG_KEYS = tuple(NativeKinematicsEnv().config)


class KinematicsEnv(gym.Env):
    """A 20 kg point mass on a friction surface, pushed by a force held for a chosen duration.

    Every keyword argument is a key of the Rust ``EnvConfig`` (see ``CONFIG_KEYS``): ``surface``
    (``"sunny"``, ``"rain"``, ``"snow"``, ``"ice"`` or a friction coefficient), ``mass`` (kg),
    ``gravity`` (m/s^2), ``t_min`` and ``t_max`` (s), ``max_force`` (N per axis), ``max_speed``
    (m/s per axis), ``contact_radius`` and ``world_half_extent`` (m), ``max_steps`` (actions,
    then ``truncated``) and ``collision`` (``"swept"`` or ``"endpoint"``). An unknown key or a
    bad value raises ``ValueError`` naming the key and what it accepts.

    ``reset(seed=s)`` draws the same task as the Rust ``reset(s)``; ``reset()`` without a seed
    draws the next seed from ``np_random``. ``reset(options={"task": {"agent": (x, y), "goal":
    (x, y), "obstacle": (x, y)}})`` starts an explicit task. The reset's info is the task.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        if render_mode is not None:
            raise ValueError(
                f"render_mode {render_mode!r}: this environment does not render "
                "(`vts rollout --svg` draws a trajectory)"
            )
        self._native = NativeKinematicsEnv(**config)
        #: The full configuration, every key with its value.
        self.config: dict[str, Any] = self._native.config
        c = self.config
        e, v, f = c["world_half_extent"], c["max_speed"], c["max_force"]
        self.observation_space = spaces.Box(
            low=np.array([-e] * 6 + [-v, -v, 0.0, -f, -f]),
            high=np.array([e] * 6 + [v, v, c["t_max"], f, f]),
            dtype=np.float64,
        )
        self.action_space = spaces.Box(
            low=np.array([c["t_min"], -f, -f]),
            high=np.array([c["t_max"], f, f]),
            dtype=np.float64,
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        task = options.pop("task", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; the one option is 'task'")
        if task is not None:
            missing = {"agent", "goal", "obstacle"} - set(task)
            if missing:
                raise ValueError(
                    f"options['task'] lacks {sorted(missing)}: it takes agent, goal and obstacle"
                )
            return self._native.reset_to(task["agent"], task["goal"], task["obstacle"])
        if seed is None:
            seed = int(self.np_random.integers(0, 2**63))
        return self._native.reset(seed)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        return self._native.step(action)

    @property
    def native(self) -> NativeKinematicsEnv:
        """The Rust environment: position, velocity, steps, elapsed time and task of the episode."""
        return self._native


gym.register(id=ENV_ID, entry_point=KinematicsEnv, nondeterministic=False)
