"""The Rust port of Pendulum-v1 (crates/vts-pendulum) against Gymnasium's own environment.

Both start from the same state (Gymnasium's ``env.unwrapped.state`` set by hand, since the port
draws its resets from its own generator) and take the same torques. Each step is compared from
the same state: the port is re-started in Gymnasium's state before every step it is compared on,
so that what is checked is one step of the dynamics and the reward, not how two chains of
floating-point roundings drift apart. The port computes in numpy's types (float32 torque,
float64 state, the C library's ``pow`` for squares), but the sine and cosine numpy calls are
the C library's on some CPUs and numpy's own vectorised ones on others (AVX-512), which may
differ in the last bit; so the new state is compared to 1e-12 relative (thousands of float64
ulps, far below any slip in the dynamics, whose terms are 1e-3 and larger), and observations,
which are float32, to one float32 ulp: the issue's "equal to float32 precision". The reward is a
function of the state before the step alone (no sine or cosine), so it is compared bit for bit.
The time limit, the base steps and the elapsed time are counts and compared exactly along one
uninterrupted episode of each.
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


def close_state(native, gym_env):
    theta, thetadot = gym_env.unwrapped.state
    return native.state == pytest.approx((theta, thetadot), rel=1e-12, abs=1e-12)


def same_obs(a, b):
    assert a.dtype == np.float32 and np.asarray(b).dtype == np.float32
    np.testing.assert_array_max_ulp(a, np.asarray(b), maxulp=1)


def test_single_steps_equal_gymnasiums_through_the_truncation():
    rng = np.random.default_rng(51)
    gym_env = gym.make("Pendulum-v1")
    native = PendulumEnv(reward="gymnasium")  # re-started in Gymnasium's state at every step
    episode_env = PendulumEnv(reward="gymnasium")  # one uninterrupted episode: the time limit
    steps = 0
    for episode, (theta, thetadot) in enumerate(start_states(rng, SINGLE_EPISODES)):
        obs_g = gym_reset_to(gym_env, theta, thetadot, seed=episode)
        same_obs(native.reset_to(theta, thetadot), obs_g)
        episode_env.reset_to(theta, thetadot)
        gym_return = 0.0
        for t in range(1, 201):
            before = tuple(float(x) for x in gym_env.unwrapped.state)
            native.reset_to(*before)
            # Torques past the bounds too, so that clipping is compared.
            torque = rng.uniform(-3.0, 3.0, size=1).astype(np.float32)
            obs_g, r_g, term_g, trunc_g, _ = gym_env.step(torque)
            obs_n, r_n, _, _, info = native.step(float(torque[0]), 0.05)
            _, r_e, term_e, trunc_e, info_e = episode_env.step(float(torque[0]), 0.05)
            steps += 1
            same_obs(obs_n, obs_g)
            assert r_n == r_g and info["gymnasium_reward"] == r_g, (episode, t, r_n, r_g)
            assert close_state(native, gym_env), (episode, t, native.state)
            assert (term_e, trunc_e) == (term_g, trunc_g) == (False, t == 200), (episode, t)
            assert info["base_steps"] == info_e["base_steps"] == 1
            gym_return += float(r_g)
            assert episode_env.gymnasium_return == pytest.approx(gym_return, rel=1e-9)
        assert episode_env.done and episode_env.base_steps == 200
    assert steps == 8000


def test_held_steps_equal_variable_time_step_over_random_durations():
    rng = np.random.default_rng(52)
    wrapped = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5)
    native = PendulumEnv(reward="gymnasium")  # re-started in the wrapper's state at every hold
    episode_env = PendulumEnv(reward="gymnasium")  # one uninterrupted episode: the time limit
    shifted = PendulumEnv(reward="shifted")
    actions = 0
    for episode, (theta, thetadot) in enumerate(start_states(rng, EPISODES)):
        obs_w = gym_reset_to(wrapped, theta, thetadot, seed=episode)
        same_obs(native.reset_to(theta, thetadot), obs_w)
        episode_env.reset_to(theta, thetadot)
        truncated = False
        while not truncated:
            before = tuple(float(x) for x in wrapped.unwrapped.state)
            duration = rng.uniform(0.05, 0.5)
            torque = rng.uniform(-3.0, 3.0)
            obs_w, r_w, term_w, truncated, info_w = wrapped.step(np.array([duration, torque]))
            _, _, term_e, trunc_e, info_e = episode_env.step(torque, duration)
            # The hold the wrapper ran (cut at the time limit), from the same state.
            held = info_w["base_steps"] * 0.05
            native.reset_to(*before)
            shifted.reset_to(*before)
            obs_n, r_n, _, _, info_n = native.step(torque, held)
            obs_s, r_s, _, _, info_s = shifted.step(torque, held)
            actions += 1
            same_obs(obs_n, obs_w)
            assert np.array_equal(obs_n, obs_s)
            assert close_state(native, wrapped), (episode, actions, native.state)
            # Several base steps: the later ones start from states that may differ in the
            # last bits, so the summed reward is compared to 1e-12 relative.
            assert r_n == pytest.approx(r_w, rel=1e-12, abs=1e-12), (episode, actions)
            assert (term_e, trunc_e) == (term_w, truncated)
            assert info_n["base_steps"] == info_e["base_steps"] == info_w["base_steps"]
            assert info_e["elapsed"] == info_w["elapsed"]
            # The shifted reward: Gymnasium's plus the largest cost per base step.
            assert info_s["gymnasium_reward"] == r_n
            expected = r_n + info_s["base_steps"] * shifted.max_cost
            assert r_s == pytest.approx(expected, rel=0, abs=1e-12)
            assert r_s >= 0.0
        assert episode_env.base_steps == 200 and episode_env.elapsed == pytest.approx(10.0)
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
