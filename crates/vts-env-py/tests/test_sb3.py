"""Stable-Baselines3's SAC trains on vts/Kinematics-v0 as it comes from gymnasium.make."""

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC

import vts_env

STEPS = 2000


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
