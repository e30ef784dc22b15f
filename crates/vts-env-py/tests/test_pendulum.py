"""The Rust port of Pendulum-v1 (crates/vts-pendulum) against Gymnasium's own environment.

Both start from the same state (Gymnasium's ``env.unwrapped.state`` set by hand, since the port
draws its resets from its own generator) and take the same torques. The comparison is bit for
bit, with no tolerance: the port computes in numpy's types (float32 torque, float64 state, the C
library's ``pow`` for squares, which is not always ``x * x``, and its ``sin`` and ``cos``), so on a machine where numpy's float64
``sin`` and ``cos`` are the C library's (any x86-64 without AVX-512, where numpy may use its own
vectorised ones) every observation, reward and state is the same float.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

from vts_env._native import PendulumEnv
from vts_env.wrappers import VariableTimeStep

EPISODES = 6  # held steps: 6 episodes, each to its truncation
SINGLE_EPISODES = 40  # 40 x 200 = 8,000 single steps


def start_states(rng, n):
    """Start states over the whole range the dynamics reach: any angle, |thetadot| <= 8 (wider
    than Gymnasium's own [-pi, pi] x [-1, 1] draw)."""
    return [(rng.uniform(-2 * math.pi, 2 * math.pi), rng.uniform(-8.0, 8.0)) for _ in range(n)]


def gym_reset_to(env, theta, thetadot, seed):
    env.reset(seed=seed)
    env.unwrapped.state = np.array([theta, thetadot])
    return env.unwrapped._get_obs()


def bits(x):
    return np.asarray(x).tobytes()


def test_single_steps_equal_gymnasiums_bit_for_bit_through_the_truncation():
    rng = np.random.default_rng(51)
    gym_env = gym.make("Pendulum-v1")
    native = PendulumEnv(reward="gymnasium")
    steps = 0
    for episode, (theta, thetadot) in enumerate(start_states(rng, SINGLE_EPISODES)):
        obs_g = gym_reset_to(gym_env, theta, thetadot, seed=episode)
        obs_n = native.reset_to(theta, thetadot)
        assert obs_n.dtype == np.float32 and bits(obs_n) == bits(obs_g)
        gym_return = 0.0
        for t in range(1, 201):
            # Torques past the bounds too, so that clipping is compared.
            torque = rng.uniform(-3.0, 3.0, size=1).astype(np.float32)
            obs_g, r_g, term_g, trunc_g, _ = gym_env.step(torque)
            obs_n, r_n, term_n, trunc_n, info = native.step(float(torque[0]), 0.05)
            steps += 1
            assert bits(obs_n) == bits(obs_g), (episode, t, obs_n, obs_g)
            assert r_n == r_g and info["gymnasium_reward"] == r_g, (episode, t, r_n, r_g)
            assert native.state == tuple(gym_env.unwrapped.state), (episode, t)
            assert (term_n, trunc_n) == (term_g, trunc_g) == (False, t == 200), (episode, t)
            assert info["base_steps"] == 1
            gym_return += float(r_g)
        assert native.done and native.base_steps == 200
        assert native.gymnasium_return == gym_return
    assert steps == 8000


def test_held_steps_equal_variable_time_step_over_random_durations():
    rng = np.random.default_rng(52)
    wrapped = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5)
    native = PendulumEnv(reward="gymnasium")
    shifted = PendulumEnv(reward="shifted")
    actions = 0
    for episode, (theta, thetadot) in enumerate(start_states(rng, EPISODES)):
        obs_w = gym_reset_to(wrapped, theta, thetadot, seed=episode)
        assert bits(native.reset_to(theta, thetadot)) == bits(obs_w)
        shifted.reset_to(theta, thetadot)
        truncated = False
        while not truncated:
            duration = rng.uniform(0.05, 0.5)
            torque = rng.uniform(-3.0, 3.0)
            obs_w, r_w, term_w, truncated, info_w = wrapped.step(np.array([duration, torque]))
            obs_n, r_n, term_n, trunc_n, info_n = native.step(torque, duration)
            obs_s, r_s, _, _, info_s = shifted.step(torque, duration)
            actions += 1
            assert bits(obs_n) == bits(obs_w) == bits(obs_s), (episode, actions)
            assert r_n == r_w, (episode, actions, r_n, r_w)
            assert (term_n, trunc_n) == (term_w, truncated)
            assert info_n["base_steps"] == info_w["base_steps"]
            assert info_n["elapsed"] == info_w["elapsed"]
            # The shifted reward: Gymnasium's plus the largest cost per base step.
            assert info_s["gymnasium_reward"] == r_w
            expected = r_w + info_s["base_steps"] * shifted.max_cost
            assert r_s == pytest.approx(expected, rel=0, abs=1e-12)
            assert r_s >= 0.0
        assert native.base_steps == 200 and native.elapsed == pytest.approx(10.0)
        assert native.gymnasium_return == shifted.gymnasium_return
    assert actions > EPISODES * 20  # more than one action per max-length hold


def test_bad_actions_states_and_keys_are_refused():
    native = PendulumEnv()
    native.reset_to(1.0, 0.5)
    for torque, duration in [(math.nan, 0.1), (0.0, math.inf), (math.inf, 0.1)]:
        with pytest.raises(ValueError, match="non-finite"):
            native.step(torque, duration)
        assert native.state == (1.0, 0.5) and native.base_steps == 0
    with pytest.raises(ValueError, match="thetadot must be in \\[-8, 8\\]"):
        native.reset_to(0.0, 9.0)
    with pytest.raises(ValueError, match="unknown keyword argument `gravity`"):
        PendulumEnv(gravity=9.81)
    with pytest.raises(ValueError, match="t_min must be a whole number >= 1 of base steps"):
        PendulumEnv(t_min=0.01)
    with pytest.raises(ValueError, match="reward"):
        PendulumEnv(reward="negative")
    assert PendulumEnv(g=9.81).config["g"] == 9.81
    assert PendulumEnv().config["reward"] == "gymnasium"
