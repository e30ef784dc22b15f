"""Stable-Baselines3's SAC trains on vts/Kinematics-v0 as it comes from gymnasium.make, and on any
fixed-period environment through VariableTimeStep and MoseacReward."""

import contextlib
import io
import runpy
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

import vts_env
from vts_env.wrappers import MoseacReward, VariableTimeStep

STEPS = 2000
# SB3's SAC updates once `num_timesteps > learning_starts`: MoseacReward's update points (from
# `learning_starts` on) match it given one more.
SB3_STARTS = 200


def test_sb3_sac_trains_for_a_few_thousand_steps():
    # One thread: the machine is shared, and one is as fast for networks this small.
    torch.set_num_threads(1)
    env = gym.make(vts_env.ENV_ID, max_steps=50)
    model = SAC(
        "MlpPolicy",
        env,
        learning_starts=200,
        batch_size=64,
        buffer_size=STEPS,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=STEPS)

    assert model.num_timesteps == STEPS
    assert model.replay_buffer.full, "every step went into the replay buffer"
    assert len(model.ep_info_buffer) > 0, "episodes ended and were counted"
    # Truncated episodes are stored as timeouts, which SAC bootstraps, apart from terminal ones.
    dones = model.replay_buffer.dones[:, 0]
    timeouts = model.replay_buffer.timeouts[:, 0]
    assert timeouts.any()
    assert np.all(dones[timeouts == 1] == 1)
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert action in env.action_space
    env.step(action)


class Recorded(gym.Wrapper):
    """Keeps every reward the wrapped environment gives, to compare with SB3's replay buffer."""

    def __init__(self, env):
        super().__init__(env)
        self.rewards = []

    def step(self, action):
        out = self.env.step(action)
        self.rewards.append(out[1])
        return out


def learn_and_check(env, steps):
    """SB3's SAC learns `steps` decisions on `env` (a MoseacReward made with `learning_starts=
    SB3_STARTS + 1`, inside a recorder): the rewards it stored are MOSEAC's, the wrapper's update
    points are SB3's updates, one for one, and the scheduler's trend checks ran at them."""
    assert env.learning_starts == SB3_STARTS + 1
    torch.set_num_threads(1)
    recorded = Recorded(env)
    model = SAC(
        "MlpPolicy",
        recorded,
        learning_starts=SB3_STARTS,
        batch_size=64,
        buffer_size=steps,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=steps)
    assert model.num_timesteps == steps and env.env_steps == steps
    stored = model.replay_buffer.rewards[:steps, 0]
    assert np.array_equal(stored, np.float32(recorded.rewards)), "SB3 trained on MOSEAC's reward"
    assert env.updates == model._n_updates == steps - SB3_STARTS, "an update point per SB3 update"
    # The first update point is past 50 steps, so it checks; then every 50 steps.
    checks = len(range(SB3_STARTS + 1, steps + 1, 50))
    assert env.scheduler.checks == checks, "a trend check every 50 environment steps"
    return model


def test_sb3_sac_trains_on_pendulum_with_learned_durations_and_moseacs_reward():
    env = MoseacReward(
        VariableTimeStep(gym.make("Pendulum-v1"), 0.05, 0.5), psi=0.1, learning_starts=SB3_STARTS + 1
    )
    model = learn_and_check(env, STEPS)
    # Pendulum's reward is never positive, so Definition 1's averages fall as often as not.
    assert env.episodes > 0
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    _, _, _, _, info = env.step(action)
    assert 1 <= info["base_steps"] <= 10 and "moseac" in info


def test_sb3_sac_trains_on_kinematics_with_moseacs_reward():
    env = MoseacReward(gym.make(vts_env.ENV_ID, max_steps=50), psi=0.1, learning_starts=SB3_STARTS + 1)
    learn_and_check(env, STEPS)
    assert env.episodes >= STEPS // 50


def test_the_example_trains_and_prints_energy_and_time():
    example = Path(__file__).resolve().parents[1] / "examples" / "moseac_pendulum.py"
    module = runpy.run_path(str(example))
    torch.set_num_threads(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        module["main"](["--steps", "600", "--learning-starts", "400", "--episodes", "2"])
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("trained 600 decisions: alpha_m ")
    assert [line.split(":")[0] for line in lines[1:]] == ["episode 0", "episode 1"]
    for line in lines[1:]:
        energy = int(line.split("energy ")[1].split(" ")[0])
        seconds = float(line.split("time ")[1].split(" ")[0])
        # 200 base steps of 0.05 s: 10 s, in between 20 and 200 actions of 0.5 s to 0.05 s.
        assert 20 <= energy <= 200 and seconds == pytest.approx(10.0)
