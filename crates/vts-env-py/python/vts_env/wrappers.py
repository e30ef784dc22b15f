"""Gymnasium wrappers that carry variable time steps to any environment.

``VariableTimeStep(env, t_min, t_max)`` turns an environment with a fixed control period into a
variable-time-step one: the action gains a leading duration, and the wrapped environment's
action is held for as many of its base steps as the duration covers.
"""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["VariableTimeStep"]


def _finite_positive(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of seconds > 0, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a finite number of seconds > 0, got {value!r}")
    return x


class VariableTimeStep(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Any environment with a fixed control period, as a variable-time-step one.

    The action is ``[duration, *action]``: a duration in ``[t_min, t_max]`` seconds before the
    wrapped environment's own action. A step holds that action for ``k`` base steps of the
    environment's period ``dt`` and returns the sum of their rewards; it stops early when the
    episode terminates or is truncated inside the held steps.

    **Rounding.** ``k = max(1, round(duration / dt))``: the duration rounded to the nearest whole
    number of base steps, at least one (the quotient is a float, so a duration at an exact half
    step may round either way). So the time that
    passes is a multiple of ``dt``, within ``dt / 2`` of the duration asked for (or ``dt`` itself
    for a duration below ``dt / 2``); ``info["elapsed"]`` says what it was, and
    ``info["base_steps"]`` how many steps ran (fewer than ``k`` when the episode ended inside
    them). ``info["duration"]`` is the duration asked for.

    The period is ``dt`` if given, else the wrapped environment's own ``dt`` (Pendulum and the
    MuJoCo environments have one; MountainCarContinuous, for one, does not); an environment
    without one needs ``dt``. The wrapped action space must be a one-dimensional ``Box`` of
    floats.
    """

    def __init__(self, env: gym.Env, t_min: float, t_max: float, dt: float | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, t_min=t_min, t_max=t_max, dt=dt)
        gym.Wrapper.__init__(self, env)
        self.t_min = _finite_positive("t_min", t_min)
        self.t_max = _finite_positive("t_max", t_max)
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
                    f"dt: {env.unwrapped.__class__.__name__} has no control period `dt`; pass "
                    "dt=<seconds per base step>"
                )
        self.dt = _finite_positive("dt", dt)
        dtype = base.dtype
        self.action_space = spaces.Box(
            low=np.concatenate([[self.t_min], base.low]).astype(dtype),
            high=np.concatenate([[self.t_max], base.high]).astype(dtype),
            dtype=dtype,
        )

    def base_steps(self, duration: float) -> int:
        """The base steps a duration covers: ``max(1, round(duration / dt))``."""
        return max(1, round(duration / self.dt))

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
        inner = action[1:].astype(self.env.action_space.dtype)
        k = self.base_steps(min(max(duration, self.t_min), self.t_max))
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
        info.update(duration=duration, elapsed=steps * self.dt, base_steps=steps)
        return obs, float(total), terminated, truncated, info
