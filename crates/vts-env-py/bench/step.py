"""Times one environment step from Python, in microseconds: the native object, the Gymnasium
environment, and the same behind gymnasium.make's wrappers; with --published, the published
MOSEAC code's Python environment the same ways.

    .venv/bin/python crates/vts-env-py/bench/step.py [--steps 100000] [--published DIR]

DIR is a checkout of the published code (github.com/alpaficia/MOSEAC), or just its `envs` folder
inside DIR (`git archive HEAD envs | tar -x -C DIR` in a clone); nothing of it is kept here. Its environment imports pygame for rendering only, so a stand-in module is used when pygame
is not installed (rendering is never called). Each loop steps random actions in the action
ranges, drawn before the clock starts, and resets when an episode ends. A benchmark, not a test:
the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import types
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import vts_env


def per_step(step, reset, actions, repeats):
    """The median over `repeats` runs of the time per step, in microseconds."""
    times = []
    for _ in range(repeats):
        reset()
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = step(action)
            if terminated or truncated:
                reset()
        times.append((time.perf_counter() - start) / len(actions) * 1e6)
    return statistics.median(times)


#: The id the published environment is registered under here (its main.py says "DynamicWorld").
PUBLISHED_ID = "published/DynamicWorld-v0"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--published", type=Path, help="a checkout of the published MOSEAC code")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    low, high = np.array([0.01, -100.0, -100.0]), np.array([1.0, 100.0, 100.0])
    actions = [rng.uniform(low, high) for _ in range(args.steps)]

    rows = []
    native = vts_env.NativeKinematicsEnv()
    seeds = iter(range(10**9))

    def measure(name, env, reset, actions):
        rows.append((name, per_step(env.step, reset, actions, args.repeats)))

    measure("vts-env, native object", native, lambda: native.reset(next(seeds)), actions)
    env = vts_env.KinematicsEnv()
    measure("vts-env, gymnasium.Env", env, env.reset, actions)
    made = gym.make(vts_env.ENV_ID)
    measure(f"vts-env, gymnasium.make('{vts_env.ENV_ID}')", made, made.reset, actions)

    if args.published is not None:
        try:
            import pygame  # noqa: F401
        except ImportError:
            sys.modules["pygame"] = types.ModuleType("pygame")
        sys.path.insert(0, str(args.published.resolve()))
        from envs.dynamic_world import DynamicWorldNDEnv

        # Its action is (duration, fx, fy, last step flag); the flag stays 0 as in training.
        published_actions = [np.append(a, 0.0) for a in actions]
        theirs = DynamicWorldNDEnv()
        measure("published, gymnasium.Env", theirs, theirs.reset, published_actions)
        # Registered as its main.py does, with a time limit of 500 steps (its episode length).
        gym.register(id=PUBLISHED_ID, entry_point=DynamicWorldNDEnv, max_episode_steps=500)
        theirs = gym.make(PUBLISHED_ID)
        # Gymnasium's checker warns (once) that its observations leave the space and share arrays.
        warnings.simplefilter("ignore")
        measure("published, gymnasium.make (TimeLimit 500)", theirs, theirs.reset, published_actions)

    width = max(len(name) for name, _ in rows)
    print(f"{'environment':<{width}}  us/step  ({args.steps} steps, median of {args.repeats})")
    for name, us in rows:
        print(f"{name:<{width}}  {us:7.2f}")


if __name__ == "__main__":
    main()
