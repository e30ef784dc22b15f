"""vts_env.wrappers.VariableTimeStep: a fixed-period Gymnasium environment with a duration in its
action, held for whole base steps, checked against the wrapped environment stepped by hand."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from vts_env.wrappers import VariableTimeStep


class Counter(gym.Env):
    """Reward 1 a step, the step count as observation, terminated after `end` steps; dt 0.1 s."""

    dt = 0.1

    def __init__(self, end=1000):
        self.end = end
        self.observation_space = spaces.Box(0.0, np.inf, (1,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.actions = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.n = 0
        self.actions = []
        return np.array([0.0]), {}

    def step(self, action):
        self.n += 1
        self.actions.append(np.array(action))
        return np.array([float(self.n)]), 1.0, self.n >= self.end, False, {"n": self.n}


def test_the_duration_is_held_for_its_rounded_number_of_base_steps():
    env = VariableTimeStep(Counter(), t_min=0.1, t_max=1.0)
    assert env.dt == 0.1
    assert env.action_space.shape == (3,)
    assert env.action_space.low[0] == np.float32(0.1) and env.action_space.high[0] == 1.0
    env.reset(seed=0)
    # 0.34 s is 3.4 base steps: 3, held 0.3 s; 0.14 s is 1.4: one.
    obs, reward, terminated, truncated, info = env.step([0.34, 0.5, -0.5])
    assert (reward, info["base_steps"], info["n"]) == (3.0, 3, 3)
    assert info["elapsed"] == pytest.approx(0.3) and info["duration"] == pytest.approx(0.3)
    assert info["requested_duration"] == pytest.approx(0.34)
    assert all(np.array_equal(a, np.float32([0.5, -0.5])) for a in env.unwrapped.actions)
    _, reward, *_ , info = env.step([0.14, 0.0, 0.0])
    assert (reward, info["base_steps"]) == (1.0, 1)
    assert [env.base_steps(d) for d in (0.04, 0.14, 0.16, 0.26, 1.0)] == [1, 1, 2, 3, 10]


def test_a_termination_inside_the_held_steps_ends_the_step_there():
    env = VariableTimeStep(Counter(end=4), t_min=0.1, t_max=1.0)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step([0.3, 0.0, 0.0])
    assert (reward, terminated, info["base_steps"]) == (3.0, False, 3)
    _, reward, terminated, _, info = env.step([1.0, 0.0, 0.0])
    assert (reward, terminated, info["base_steps"], info["n"]) == (1.0, True, 1, 4)
    # The duration held is the one commanded; the time that passed is the one step that ran.
    assert info["elapsed"] == pytest.approx(0.1) and info["duration"] == pytest.approx(1.0)


def test_a_truncation_inside_the_held_steps_ends_the_step_there():
    env = VariableTimeStep(gym.make("Pendulum-v1", max_episode_steps=7), t_min=0.05, t_max=1.0)
    env.reset(seed=1)
    _, _, _, truncated, info = env.step([0.25, 0.0])
    assert (truncated, info["base_steps"]) == (False, 5)
    _, _, terminated, truncated, info = env.step([0.5, 0.0])
    assert (terminated, truncated, info["base_steps"]) == (False, True, 2)


def test_the_reward_is_the_sum_of_the_wrapped_environments():
    # The same actions by hand on an unwrapped Pendulum give the same observation and summed reward.
    wrapped = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=1.0)
    plain = gym.make("Pendulum-v1")
    wrapped.reset(seed=3)
    plain.reset(seed=3)
    for duration, torque in [(0.2, 1.5), (0.05, -2.0), (0.45, 0.3)]:
        obs, reward, *_ = wrapped.step([duration, torque])
        total = 0.0
        for _ in range(round(duration / 0.05)):
            want, r, *_ = plain.step(np.float32([torque]))
            total += r
        assert np.array_equal(obs, want)
        assert reward == pytest.approx(total, rel=1e-12)


def test_gymnasiums_checker_passes_on_wrapped_environments():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(VariableTimeStep(gym.make("Pendulum-v1").unwrapped, 0.05, 0.5), skip_render_check=True)
    # The two warnings expected: the duration's Box is in seconds, not symmetric, as intended;
    # and the checker is told it checks a wrapper, which it does on purpose. Nothing else.
    expected = ("symmetric and normalized", "is different from the unwrapped version")
    others = [str(w.message) for w in caught if not any(e in str(w.message) for e in expected)]
    assert others == []


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"t_min": 0.0, "t_max": 1.0}, "t_min"),
        ({"t_min": 0.1, "t_max": float("nan")}, "t_max"),
        ({"t_min": 0.5, "t_max": 0.1}, "t_max must be >= t_min"),
        ({"t_min": 0.1, "t_max": 1.0, "dt": -1}, "dt"),
        ({"t_min": "soon", "t_max": 1.0}, "t_min"),
        ({"t_min": True, "t_max": 1.0}, "t_min must be a number of seconds > 0, got True"),
        ({"t_min": 0.1, "t_max": np.True_}, "t_max"),
        ({"t_min": 0.1, "t_max": 1.0, "dt": True}, "dt"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kwargs, says):
    with pytest.raises(ValueError, match=says):
        VariableTimeStep(Counter(), **kwargs)


def test_an_environment_without_a_period_needs_dt_and_a_box_action():
    class NoPeriod(Counter):
        dt = None

    with pytest.raises(ValueError, match="dt"):
        VariableTimeStep(NoPeriod(), 0.1, 1.0)
    assert VariableTimeStep(NoPeriod(), 0.1, 1.0, dt=0.02).dt == 0.02
    with pytest.raises(ValueError, match="one-dimensional Box"):
        VariableTimeStep(gym.make("CartPole-v1"), 0.02, 0.2)


def test_bad_durations_raise_and_step_nothing():
    env = VariableTimeStep(Counter(), t_min=0.1, t_max=1.0)
    env.reset(seed=0)
    for action, says in [
        ([float("nan"), 0.0, 0.0], "duration"),
        ([2.0, 0.0, 0.0], r"\[0.1, 1.0\]"),
        ([0.01, 0.0, 0.0], "duration"),
        ([0.5, 0.0], "3 values"),
        ([0.5, float("nan"), 0.0], r"wrapped action \(action\[1:\]\) must be finite numbers, got \[nan, 0.0\]"),
        ([0.5, 0.0, float("-inf")], "wrapped action"),
    ]:
        with pytest.raises(ValueError, match=says):
            env.step(action)
    assert env.unwrapped.n == 0


@pytest.mark.parametrize(
    "t_min, t_max, says",
    [
        # Below one base period: the environment cannot run it.
        (0.01, 1.0, r"t_min must be a whole number >= 1 of the base period dt = 0.1 s .* got 0.01; the nearest: 0.1$"),
        (0.05, 1.0, "the nearest: 0.1$"),
        # Between two multiples of dt.
        (0.15, 1.0, r"t_min .* got 0.15; the nearest: 0.1 or 0.2$"),
        (0.1, 0.95, r"t_max .* got 0.95; the nearest: 0.9 or 1$"),
    ],
)
def test_bounds_the_environment_cannot_run_are_refused(t_min, t_max, says):
    with pytest.raises(ValueError, match=says):
        VariableTimeStep(Counter(), t_min=t_min, t_max=t_max)


def test_bounds_on_the_grid_pass_despite_float_quotients():
    # 0.15 / 0.05 is 2.9999999999999996 and 0.7 / 0.1 is 6.999999999999999 in floats.
    env = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.15, t_max=0.7)
    assert env.base_steps(0.15) == 3 and env.base_steps(0.7) == 14
    # Within the bounds a duration rounds to its nearest whole step, never past them.
    assert [env.base_steps(d) for d in (0.15, 0.17, 0.18, 0.7)] == [3, 3, 4, 14]


def test_the_wrapped_environment_must_not_take_a_duration_already():
    with pytest.raises(ValueError, match="already takes a duration"):
        VariableTimeStep(VariableTimeStep(Counter(), 0.1, 1.0), 0.1, 1.0)


def test_sb3_sac_trains_on_a_wrapped_pendulum():
    # A smoke test: SB3 builds its policy on the wrapped spaces, learns 200 steps through the
    # wrapper, and its action steps the wrapper; it does not ask the agent to learn anything.
    # One torch thread: the machine is shared, and one is as fast for networks this small.
    sb3 = pytest.importorskip("stable_baselines3")
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    env = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5)
    model = sb3.SAC(
        "MlpPolicy",
        env,
        learning_starts=100,
        batch_size=64,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    model.learn(200)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action.astype(env.action_space.dtype))
    _, _, _, _, info = env.step(action)
    assert 1 <= info["base_steps"] <= 10
