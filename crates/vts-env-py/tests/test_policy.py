"""A trained policy from Python with no torch: `vts_env.Policy` is the Rust crate vts-policy, so
it acts exactly as `vts` does on the checkpoint the file came from.

A tiny MOSEAC run is trained and exported with the `vts` binary (`cargo xtask test` passes its
path in VTS_BIN); `vts rollout --run` replays that run's deterministic policy on a task and
prints every step, and the same policy file, rolled out on `gymnasium.make("vts/Kinematics-v0")`,
must give the same steps. The step's numbers are compared with ==: `vts rollout` prints the
shortest decimals that read back to the same f64, and the two paths compute the same bits.
"""

import json
import math
import subprocess

import gymnasium as gym
import numpy as np
import pytest

import vts_env
from test_rollout import step_line, vts_binary

STEPS = 800

# A run small enough for a test, as in the end-to-end tests of `vts` (crates/cli/tests/cli.rs).
TINY = [
    "--set", "sac.hidden=[32, 32]",
    "--set", "sac.batch_size=32",
    "--set", "sac.buffer_capacity=5000",
    "--set", "train.random_steps=300",
    "--set", "train.learning_starts=300",
    "--eval-every", "400",
    "--checkpoint-every", "400",
]  # fmt: skip

TASKS = [
    {"agent": (-0.6, -0.6), "goal": (0.6, 0.5), "obstacle": (0.0, 0.0)},
    {"agent": (0.3, -0.2), "goal": (-0.5, 0.4), "obstacle": (0.8, 0.8)},
]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A trained and exported run: (its folder, its policy file)."""
    folder = tmp_path_factory.mktemp("policy") / "run"
    vts = str(vts_binary())
    command = [vts, "train", "--algo", "moseac", "--steps", str(STEPS), "--seed", "3"]
    subprocess.run([*command, "--run-dir", str(folder), *TINY], capture_output=True, check=True)
    subprocess.run([vts, "export", "--run", str(folder)], capture_output=True, check=True)
    return folder, folder / "policy.safetensors"


def rollout_of_run(folder, task):
    numbers = [*task["agent"], *task["goal"], *task["obstacle"]]
    command = [str(vts_binary()), "rollout", "--run", str(folder)]
    command.append("--task=" + ",".join(map(repr, numbers)))
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def rollout_of_file(policy, task):
    env = gym.make(vts_env.ENV_ID)
    obs, _ = env.reset(options={"task": task})
    lines = []
    while True:
        action = policy.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        lines.append(step_line(len(lines) + 1, obs, reward, terminated, truncated, info))
        if terminated or truncated:
            return lines


def test_the_file_says_where_it_comes_from(run):
    _, path = run
    policy = vts_env.Policy.load(path)
    assert policy.algorithm == "moseac"
    assert policy.env_step == STEPS
    assert policy.obs_dim == 11
    assert 'algo = "moseac"' in policy.config_toml
    assert "moseac" in repr(policy)


@pytest.mark.parametrize("task", TASKS)
def test_a_rollout_from_python_takes_the_steps_vts_takes(run, task):
    folder, path = run
    want = rollout_of_run(folder, task)
    got = rollout_of_file(vts_env.Policy.load(path), task)
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g == w


def test_the_action_is_in_the_environments_units_and_the_normalised_one_maps_to_it(run):
    _, path = run
    policy = vts_env.Policy.load(path)
    env = gym.make(vts_env.ENV_ID)
    obs, _ = env.reset(seed=5)
    action = policy.act(obs)
    u = policy.act_normalised(obs)
    assert action.dtype == np.float64 and action.shape == (3,)
    assert u.dtype == np.float32 and u.shape == (3,)
    assert np.all(np.abs(u) <= 1.0)
    # Duration in [t_min, t_max] = [0.01, 1.0] s, forces in [-100, 100] N.
    assert env.action_space.contains(action)
    assert math.isclose(action[0], 0.01 + (float(u[0]) + 1.0) / 2.0 * 0.99, rel_tol=1e-6)
    assert math.isclose(action[1], float(u[1]) * 100.0, rel_tol=1e-6)
    # A list acts like the array.
    assert np.array_equal(policy.act(list(obs)), action)


def test_bad_files_and_observations_raise_naming_the_problem(run, tmp_path):
    _, path = run
    with pytest.raises(FileNotFoundError):
        vts_env.Policy.load(tmp_path / "missing.safetensors")
    text = tmp_path / "text.safetensors"
    text.write_text("not a policy")
    with pytest.raises(ValueError, match="safetensors"):
        vts_env.Policy.load(text)
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(ValueError):
        vts_env.Policy.load(cut)
    policy = vts_env.Policy.load(path)
    with pytest.raises(ValueError, match="11"):
        policy.act(np.zeros(10))
    with pytest.raises(ValueError, match="finite|NaN|nan"):
        policy.act(np.full(11, np.nan))
    with pytest.raises(ValueError, match="numbers"):
        policy.act("eleven numbers")
