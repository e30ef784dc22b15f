"""The Python environment gives exactly the numbers `vts rollout` prints for the same task and
actions: it is the same Rust code.

`vts rollout --task ... --actions FILE` replays a CSV of actions and prints one JSON line per
step; its floats are the shortest decimals that read back to the same f64, so comparing the parsed
numbers with == compares the bits. `cargo xtask test` passes the binary's path in VTS_BIN; run by
hand without it, the tests build the workspace's debug binary first (a no-op when it is up to
date), so that they never compare against a binary older than the sources.
"""

import functools
import json
import os
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vts_env

ROOT = Path(__file__).resolve().parents[3]


@functools.cache
def vts_binary() -> Path:
    if "VTS_BIN" in os.environ:
        path = Path(os.environ["VTS_BIN"])
        assert path.is_file(), f"VTS_BIN={path} is not a file"
        return path
    command = ["cargo", "build", "--quiet", "-p", "cli", "--bin", "vts"]
    built = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert built.returncode == 0, f"`{' '.join(command)}` failed:\n{built.stderr}"
    return ROOT / "target" / "debug" / "vts"


def rollout(tmp_path, task, actions, options):
    """`vts rollout`'s lines for `task` and `actions`, with `options` as its flags."""
    csv = tmp_path / "actions.csv"
    # repr() writes the shortest decimal of each float, which Rust reads back to the same f64.
    csv.write_text("duration,fx,fy\n" + "".join(",".join(map(repr, a)) + "\n" for a in actions))
    numbers = [*task["agent"], *task["goal"], *task["obstacle"]]
    command = [str(vts_binary()), "rollout", "--task=" + ",".join(map(repr, numbers))]
    command += ["--actions", str(csv)]
    for key, value in options.items():
        command += ["--" + key.replace("_", "-"), str(value)]
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def python_steps(task, actions, options):
    """The same quantities as `vts rollout`'s lines, from the Gymnasium environment."""
    env = gym.make(vts_env.ENV_ID, **options)
    env.reset(options={"task": task})
    lines = []
    for i, action in enumerate(actions):
        obs, reward, terminated, truncated, info = env.step(np.array(action))
        assert reward == info["task_reward"]
        lines.append(step_line(i + 1, obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return lines


def step_line(step, obs, reward, terminated, truncated, info):
    """One step of the Gymnasium environment as `vts rollout` prints it."""
    return {
        "step": step,
        "x": obs[0],
        "y": obs[1],
        "vx": obs[6],
        "vy": obs[7],
        "task_reward": reward,
        "elapsed": info["elapsed"],
        "event": info["event"],
        "terminated": terminated,
        "truncated": truncated,
    }


def random_actions(rng, n):
    # Past the ranges on purpose (durations to 1.3 s, forces to 130 N): clamping is compared too.
    return [
        tuple(float(x) for x in rng.uniform([0.0, -130.0, -130.0], [1.3, 130.0, 130.0]))
        for _ in range(n)
    ]


# (name, options of both the env and `vts rollout`)
SETTINGS = [
    ("ice, swept", {}),
    ("snow, endpoint", {"surface": "snow", "collision": "endpoint"}),
    ("sunny", {"surface": "sunny"}),
    ("a friction coefficient", {"surface": 0.05}),
    ("truncated after 7", {"max_steps": 7}),
]


@pytest.mark.parametrize(("name", "options"), SETTINGS, ids=[s[0] for s in SETTINGS])
def test_random_tasks_and_actions_match_vts_rollout(tmp_path, name, options):
    rng = np.random.default_rng([s[0] for s in SETTINGS].index(name))
    env = gym.make(vts_env.ENV_ID, **options)
    events = set()
    for seed in range(6):
        _, task = env.reset(seed=seed)
        actions = random_actions(rng, 60)
        expected = rollout(tmp_path, task, actions, options)
        got = python_steps(task, actions, options)
        assert got == expected, f"seed {seed}"
        events.update(line["event"] for line in expected)
    assert "wall" in events, "the random rollouts should reach a wall"


@pytest.mark.parametrize(
    ("task", "actions", "event"),
    [
        (
            {"agent": (-0.5, 0.0), "goal": (0.0, 0.0), "obstacle": (0.0, 0.9)},
            [(0.3, 100.0, 0.0), (1.0, 100.0, 0.0)],
            "goal",
        ),
        (
            {"agent": (-0.6, 0.0), "goal": (0.6, 0.0), "obstacle": (0.0, 0.0)},
            [(0.8, 100.0, 0.0)],
            "obstacle",
        ),
        (
            {"agent": (0.8, 0.1), "goal": (-0.9, 0.9), "obstacle": (-0.9, -0.9)},
            [(1.0, 100.0, 20.0)] * 3,
            "wall",
        ),
    ],
    ids=["goal", "obstacle", "wall"],
)
def test_each_event_matches_vts_rollout(tmp_path, task, actions, event):
    expected = rollout(tmp_path, task, actions, {})
    assert expected[-1]["event"] == event
    assert python_steps(task, actions, {}) == expected
