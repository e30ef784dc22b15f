"""The Gymnasium environment vts/Kinematics-v0: Gymnasium's checker, the spaces, the keyword
arguments, seeding, termination apart from truncation, and info."""

import copy
import pickle
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vts_env

# The one warning check_env gives: the action space is in physical units (s, N), as the paper's.
NOT_NORMALISED = "we recommend using a symmetric and normalized space"

# A task with the obstacle between the agent and the goal, on the x axis.
BLOCKED = {"agent": (-0.6, 0.0), "goal": (0.6, 0.0), "obstacle": (0.0, 0.0)}
# A clear way to the goal along x.
CLEAR = {"agent": (-0.5, 0.0), "goal": (0.0, 0.0), "obstacle": (0.0, 0.9)}


@pytest.mark.parametrize(
    "config",
    [{}, {"surface": "sunny", "collision": "endpoint"}, {"max_steps": 2, "t_max": 0.5}],
)
def test_gymnasiums_check_env_passes(config):
    env = gym.make(vts_env.ENV_ID, **config)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert messages, "check_env should warn that the action space is not normalised"
    assert all(NOT_NORMALISED in m for m in messages), messages


def test_the_spaces_are_the_papers_in_physical_units():
    env = gym.make(vts_env.ENV_ID)
    assert env.observation_space.shape == (11,)
    assert env.observation_space.dtype == np.float64
    assert env.action_space.shape == (3,)
    np.testing.assert_array_equal(env.action_space.low, [0.01, -100.0, -100.0])
    np.testing.assert_array_equal(env.action_space.high, [1.0, 100.0, 100.0])
    small = gym.make(vts_env.ENV_ID, t_min=0.05, t_max=0.5, max_force=50.0, world_half_extent=2.0)
    np.testing.assert_array_equal(small.action_space.low, [0.05, -50.0, -50.0])
    np.testing.assert_array_equal(small.action_space.high, [0.5, 50.0, 50.0])
    np.testing.assert_array_equal(small.observation_space.high[:6], [2.0] * 6)


def test_every_envconfig_key_is_a_keyword_argument():
    # A value other than the default for each key of the Rust EnvConfig; a new key fails here
    # until it is listed.
    values = {
        "surface": "snow",
        "mass": 10.0,
        "gravity": 9.0,
        "t_min": 0.02,
        "t_max": 0.5,
        "max_force": 50.0,
        "max_speed": 1.5,
        "contact_radius": 0.1,
        "world_half_extent": 2.0,
        "max_steps": 100,
        "collision": "endpoint",
    }
    assert vts_env.CONFIG_KEYS == tuple(values)
    default = gym.make(vts_env.ENV_ID).unwrapped.config
    for key, value in values.items():
        assert default[key] != value, key
        assert gym.make(vts_env.ENV_ID, **{key: value}).unwrapped.config[key] == value, key
    assert gym.make(vts_env.ENV_ID, **values).unwrapped.config == values
    # A surface is a name or a friction coefficient, as in TOML.
    assert gym.make(vts_env.ENV_ID, surface=0.3).unwrapped.config["surface"] == 0.3
    assert gym.make(vts_env.ENV_ID, surface=np.float64(0.3)).unwrapped.config["surface"] == 0.3
    assert gym.make(vts_env.ENV_ID, max_steps=np.int64(7)).unwrapped.config["max_steps"] == 7


@pytest.mark.parametrize(
    ("config", "says"),
    [
        # serde names an unknown key and lists the valid ones.
        (
            {"mas": 10.0},
            "unknown keyword argument `mas`, expected one of `surface`, `mass`, `gravity`, "
            "`t_min`, `t_max`, `max_force`, `max_speed`, `contact_radius`, `world_half_extent`, "
            "`max_steps`, `collision`",
        ),
        # EnvConfig::validate's messages.
        ({"t_min": 0.0}, "t_min must be > 0 seconds and <= t_max (1), got 0"),
        ({"t_min": 2.0}, "t_min must be > 0 seconds and <= t_max (1), got 2"),
        ({"mass": float("nan")}, "mass must be > 0 kilograms (finite), got NaN"),
        ({"contact_radius": 0.6}, "contact_radius must be > 0 metres and <= world_half_extent / 2"),
        ({"max_steps": 0}, "max_steps must be >= 1 env steps, got 0"),
        # Wrong types and names, with the key in front.
        ({"mass": "heavy"}, 'mass: invalid type: string "heavy", expected f64'),
        ({"max_steps": 1.5}, "max_steps: invalid type: floating point `1.5`, expected u32"),
        ({"surface": "mud"}, "surface: unknown surface 'mud': expected one of sunny, rain, snow"),
        ({"collision": "sideways"}, "collision: unknown variant `sideways`, expected `swept` or"),
        ({"gravity": [9.8]}, "gravity: invalid type: sequence, expected f64"),
        ({"gravity": object()}, "gravity: a value of type object is not a number, bool, string,"),
    ],
)
def test_a_bad_keyword_raises_value_error_naming_the_key(config, says):
    with pytest.raises(ValueError) as err:
        gym.make(vts_env.ENV_ID, **config)
    assert says in str(err.value)


def test_render_mode_is_refused():
    with pytest.raises(ValueError, match="does not render"):
        vts_env.KinematicsEnv(render_mode="human")


def test_a_seeded_reset_draws_the_same_task_and_lays_out_the_observation():
    env = gym.make(vts_env.ENV_ID)
    obs, task = env.reset(seed=7)
    again, same = env.reset(seed=7)
    np.testing.assert_array_equal(obs, again)
    assert task == same
    _, other = env.reset(seed=8)
    assert other != task
    # agent x, y; obstacle x, y; goal x, y; velocity; last duration and force, zero after a reset.
    np.testing.assert_array_equal(obs[0:2], task["agent"])
    np.testing.assert_array_equal(obs[2:4], task["obstacle"])
    np.testing.assert_array_equal(obs[4:6], task["goal"])
    np.testing.assert_array_equal(obs[6:], np.zeros(5))
    # Resets without a seed continue from the seeded generator.
    env.reset(seed=7)
    first = [env.reset()[1] for _ in range(3)]
    env.reset(seed=7)
    assert [env.reset()[1] for _ in range(3)] == first
    assert len({tuple(t["agent"]) for t in first}) == 3


def test_reset_takes_an_explicit_task():
    env = gym.make(vts_env.ENV_ID)
    obs, task = env.reset(options={"task": BLOCKED})
    assert task == BLOCKED
    np.testing.assert_array_equal(obs[:6], [-0.6, 0.0, 0.0, 0.0, 0.6, 0.0])
    with pytest.raises(ValueError, match="task goal must be finite and inside the world"):
        env.reset(options={"task": {**BLOCKED, "goal": (1.5, 0.0)}})
    with pytest.raises(ValueError, match="lacks"):
        env.reset(options={"task": {"agent": (0.0, 0.0)}})
    for point, bad in [("goal", (0.5, 0.0, 1.0)), ("obstacle", (0.5,)), ("agent", "xy")]:
        with pytest.raises(ValueError, match=rf"^{point} must be a point \(x, y\)"):
            env.reset(options={"task": {**BLOCKED, point: bad}})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"tsak": BLOCKED})


def test_terminated_and_truncated_apart_and_the_info():
    env = gym.make(vts_env.ENV_ID)
    env.reset(options={"task": CLEAR})
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 100.0, 0.0]))
    assert (terminated, truncated) == (True, False)
    assert reward == 500.0
    assert set(info) == {"event", "task_reward", "duration", "elapsed", "terminal"}
    assert info["event"] == "goal" and info["terminal"]
    assert info["task_reward"] == reward
    assert info["duration"] == 1.0
    assert 0.0 < info["elapsed"] < 1.0, "the goal is reached mid-step"
    np.testing.assert_array_equal(obs[8:], [1.0, 100.0, 0.0])

    # The obstacle is on the path: the swept check stops the episode there.
    env.reset(options={"task": BLOCKED})
    _, reward, terminated, truncated, info = env.step([0.8, 100.0, 0.0])
    assert (info["event"], reward, terminated, truncated) == ("obstacle", -500.0, True, False)

    env = gym.make(vts_env.ENV_ID, max_steps=3)
    near_the_wall = {"agent": (0.8, 0.0), "goal": (-0.9, 0.9), "obstacle": (-0.9, -0.9)}
    env.reset(options={"task": near_the_wall})
    ends = [env.step([1.0, 100.0, 0.0]) for _ in range(3)]
    assert [e[4]["event"] for e in ends] == ["wall", "wall", "wall"]
    assert [(e[2], e[3]) for e in ends] == [(False, False), (False, False), (False, True)]
    assert env.unwrapped.native.position == (1.0, 0.0)
    assert env.unwrapped.native.steps == 3
    assert env.unwrapped.native.elapsed == 3.0


def test_a_step_after_the_end_or_a_bad_action_raises_and_changes_nothing():
    env = vts_env.KinematicsEnv()
    env.reset(options={"task": BLOCKED})
    with pytest.raises(ValueError, match="non-finite"):
        env.step([0.5, float("nan"), 0.0])
    with pytest.raises(ValueError, match="three numbers"):
        env.step([0.5, 1.0])
    with pytest.raises(ValueError, match="three numbers"):
        env.step("fast")
    native = env.native
    assert (native.position, native.velocity, native.steps) == ((-0.6, 0.0), (0.0, 0.0), 0)
    # Lists, tuples and float32 arrays are actions too; out-of-range values are clamped.
    env.step((0.1, 0.0, 300.0))
    env.step(np.array([5.0, 0.0, 0.0], dtype=np.float32))
    obs, *_ = env.step([0.0, -1e9, 0.0])
    np.testing.assert_array_equal(obs[8:], [0.01, -100.0, 0.0])
    env.reset(options={"task": BLOCKED})
    assert env.step([0.8, 100.0, 0.0])[2], "the obstacle ends the episode"
    with pytest.raises(RuntimeError, match="finished episode"):
        env.step([0.1, 0.0, 0.0])


def test_a_copy_resumes_mid_episode_exactly():
    env = gym.make(vts_env.ENV_ID, surface="rain")
    env.reset(seed=3)
    env.step([0.3, 60.0, -40.0])
    clones = [copy.deepcopy(env.unwrapped), pickle.loads(pickle.dumps(env.unwrapped))]
    obs, *rest = env.step([0.2, 10.0, 90.0])
    for clone in clones:
        assert clone.config == env.unwrapped.config
        clone_obs, *clone_rest = clone.step([0.2, 10.0, 90.0])
        np.testing.assert_array_equal(clone_obs, obs)
        assert clone_rest == rest


def test_the_readme_example_runs(capsys):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    example = readme.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(example, "README.md", "exec"), {})
    event, steps, elapsed = capsys.readouterr().out.split()
    assert event in {"goal", "obstacle", "none", "wall"}
    assert int(steps) >= 1 and float(elapsed) > 0.0
