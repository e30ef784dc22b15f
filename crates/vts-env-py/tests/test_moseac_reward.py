"""vts_env.wrappers.MoseacReward: MOSEAC's reward through the Rust moseac-sched, equal bit for bit
to the reward stream of `vts train`.

`vts train --step-log FILE` writes every training decision (the task, the action, the task and
shaped rewards, alpha_m after the step's trend check); replaying those actions on
`gymnasium.make("vts/Kinematics-v0")` wrapped in `MoseacReward`, configured as the run was, must
give the same rewards and the same alpha_m after every step, compared with ==.
"""

import csv
import copy
import math
import pickle
import subprocess
import tomllib
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import vts_env
from test_policy import TINY
from test_rollout import vts_binary
from vts_env.wrappers import MoseacReward, VariableTimeStep

STEPS = 1500


def train_with_step_log(folder, preset):
    """A tiny MOSEAC run with short episodes (many averages per check), a small world (random
    actions reach the goal and the walls often, so that the published code's padded slope sees
    positive averages too) and psi 0.1 (visible raises); returns its config and its step log's
    rows."""
    command = [str(vts_binary()), "train", "--algo", "moseac", "--preset", preset]
    command += ["--steps", str(STEPS), "--seed", "5", "--run-dir", str(folder / "run"), *TINY]
    command += ["--set", "env.max_steps=40", "--set", "env.world_half_extent=0.2"]
    command += ["--set", "reward.psi=0.1"]
    command += ["--step-log", str(folder / "steps.csv")]
    subprocess.run(command, capture_output=True, check=True)
    config = tomllib.loads((folder / "run" / "config.toml").read_text())
    with open(folder / "steps.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return config, rows


def wrapped_like(config):
    """vts/Kinematics-v0 with the run's environment, in MoseacReward with the run's reward and
    the trainer's update points."""
    reward = dict(config["reward"])
    assert reward.pop("kind") == "moseac"
    env = gym.make(vts_env.ENV_ID, **config["env"])
    return MoseacReward(
        env,
        updates_from=config["train"]["learning_starts"],
        update_every=config["train"]["update_every"],
        **reward,
    )


@pytest.mark.parametrize("preset", ["paper", "published"])
def test_the_reward_stream_is_vts_trains_bit_for_bit(tmp_path, preset):
    config, rows = train_with_step_log(tmp_path, preset)
    assert len(rows) == STEPS
    env = wrapped_like(config)
    episode = None
    raises = 0
    for row in rows:
        if row["episode"] != episode:
            episode = row["episode"]
            task = {k: (float(row[k + "_x"]), float(row[k + "_y"])) for k in ("agent", "goal", "obstacle")}
            env.reset(options={"task": task})
        action = [float(row["duration"]), float(row["force_x"]), float(row["force_y"])]
        _, reward, terminated, truncated, info = env.step(action)
        step = row["step"]
        assert info["task_reward"] == float(row["task_reward"]), step
        assert reward == float(row["reward"]), step
        assert (terminated, truncated) == (row["terminated"] == "true", row["truncated"] == "true"), step
        assert env.alpha_m == float(row["alpha_m"]), step
        assert env.alpha_eps == float(row["alpha_eps"]), step
        raises += info["moseac"]["raised"]
    # The stream went through checks that raised alpha_m, and episodes that ended: otherwise
    # the equality above says nothing of Definitions 4 and 5.
    assert raises >= 2 and env.alpha_m > 1.0
    assert env.episodes >= 20
    assert env.scheduler.checks > raises or preset == "published"


class Ramp(gym.Env):
    """dt 0.1 s; reward 1 on every base step, an episode of `end` base steps, no termination."""

    dt = 0.1

    def __init__(self, end=10):
        self.end = end
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.n = 0
        return np.array([0.0]), {}

    def step(self, action):
        self.n += 1
        return np.array([float(self.n)]), 1.0, False, self.n >= self.end, {}


def test_definition_1_on_a_wrapped_environment():
    # t_min 0.1 from VariableTimeStep; a 0.3 s action is three base steps of reward 1, so
    # R_t = 3, R_tau = 1/3 and the shaped reward is alpha_m * 1 - alpha_eps = 0.9.
    env = MoseacReward(VariableTimeStep(Ramp(), t_min=0.1, t_max=1.0))
    env.reset(seed=0)
    _, reward, _, _, info = env.step([0.3, 0.0])
    assert reward == pytest.approx(1.0 * 3.0 * (0.1 / 0.3) - 0.1, rel=1e-15)
    assert info["task_reward"] == 3.0
    assert info["moseac"]["alpha_m"] == 1.0 and info["moseac"]["alpha_eps"] == 0.1
    assert env.scheduler.config["t_min"] == 0.1


class Goal(Ramp):
    """Ramp, but the episode's last base step reaches a goal: reward 500 and terminated."""

    def step(self, action):
        obs, reward, _, truncated, info = super().step(action)
        if truncated:
            return obs, 500.0, True, False, info
        return obs, reward, False, False, info


def test_a_terminating_steps_reward_is_unscaled_or_shaped_as_asked():
    # One base step of 0.1 s reaches the goal: R_t = 500, R_tau = 1.
    for terminal, expected in [(None, 500.0), ("unscaled", 500.0), ("shaped", 1.0 * 500.0 * 1.0 - 0.1)]:
        env = MoseacReward(VariableTimeStep(Goal(end=1), 0.1, 1.0), terminal=terminal)
        env.reset(seed=0)
        _, reward, terminated, _, info = env.step([0.1, 0.0])
        assert terminated and info["task_reward"] == 500.0
        assert reward == expected, terminal
        assert env.scheduler.config["terminal"] == (terminal or "unscaled")


def test_short_check_keeps_or_discards_a_lone_average():
    # Episodes of two 0.1-s actions, a check at every step: the first episode's end meets a
    # check with one average.
    pending = {}
    for short_check in ("keep", "discard"):
        env = MoseacReward(VariableTimeStep(Ramp(end=2), 0.1, 1.0), check_every=1, short_check=short_check)
        env.reset(seed=0)
        env.step([0.1, 0.0])
        _, _, _, truncated, info = env.step([0.1, 0.0])
        assert truncated and info["moseac"]["checks"] == 2
        pending[short_check] = info["moseac"]["pending_averages"]
    assert len(pending["keep"]) == 1 and pending["discard"] == []


def test_a_falling_trend_raises_alpha_m_at_the_check():
    # Episodes of 10, 5 and 2 one-step actions with shrinking averages; check every 3 episodes.
    env = MoseacReward(VariableTimeStep(Ramp(), 0.1, 1.0), psi=0.25, check_every={"episodes": 3})
    averages = []
    for length, duration in [(10, 0.1), (5, 0.1), (2, 1.0)]:
        env.unwrapped.end = length
        env.reset(seed=0)
        rewards = []
        while True:
            _, reward, terminated, truncated, info = env.step([duration, 0.0])
            rewards.append(reward)
            if terminated or truncated:
                break
        averages.append(sum(rewards) / len(rewards))
    # (10 x 0.9) / 10, (5 x 0.9) / 5, then 0.2 s held 1.0 s: R_t 10 would need 10 base steps,
    # but the episode ends after 2, so R_t = 2 and R_tau = 0.1: 2 * 0.1 - 0.1 = 0.1.
    assert averages == pytest.approx([0.9, 0.9, 0.1])
    assert info["moseac"]["raised"] and info["moseac"]["checks"] == 1
    assert env.alpha_m == 1.25 and env.alpha_eps < 0.1
    assert info["moseac"]["pending_averages"] == []


def falling_rounds(env, rounds):
    """`rounds` times the three episodes above, whose averages alpha_m - alpha_eps, the same and
    0.2 alpha_m - alpha_eps fall whatever alpha_m is, each round ending in the check; returns,
    per round, its rewards and the check's outcome (raised, alpha_m, alpha_eps)."""
    out = []
    for _ in range(rounds):
        rewards = []
        for length, duration in [(10, 0.1), (5, 0.1), (2, 1.0)]:
            env.unwrapped.end = length
            env.reset(seed=0)
            while True:
                _, reward, terminated, truncated, info = env.step([duration, 0.0])
                rewards.append(reward)
                if terminated or truncated:
                    break
        out.append((rewards, info["moseac"]["raised"], env.alpha_m, env.alpha_eps))
    return out


def test_alpha_m_max_caps_alpha_m_and_alpha_eps_follows_the_capped_gain():
    def wrapped(**kwargs):
        return MoseacReward(
            VariableTimeStep(Ramp(), 0.1, 1.0), psi=0.25, check_every={"episodes": 3}, **kwargs
        )

    capped, free = wrapped(alpha_m_max=1.6), wrapped()
    assert capped.scheduler.config["alpha_m_max"] == 1.6
    assert "alpha_m_max" not in free.scheduler.config  # None, as both presets: no cap
    got, want = falling_rounds(capped, 4), falling_rounds(free, 4)
    assert [m for _, _, m, _ in want] == [1.25, 1.5, 1.75, 2.0]
    # The uncapped schedule exactly, rewards included, until it crosses the cap at round 3 ...
    assert got[:2] == want[:2]
    assert got[2][0] == want[2][0]
    # ... where alpha_m lands on the cap exactly and alpha_eps is Definition 3 of it; then
    # falling checks raise nothing.
    at_cap = 0.2 / (1.0 + math.exp(1.6 - 1.0))
    assert [(raised, m) for _, raised, m, _ in got[2:]] == [(True, 1.6), (False, 1.6)]
    assert [eps for _, _, _, eps in got[2:]] == pytest.approx([at_cap, at_cap], rel=1e-15)
    assert got[3][0] != want[3][0]
    assert capped.scheduler.checks == 4 and capped.scheduler.raises == 3
    # The state keeps the cap; one that spells the key alpha_max (the shipped runs' spelling)
    # reads as the same.
    state = capped.state
    assert state["scheduler"]["config"]["alpha_m_max"] == 1.6
    old = copy.deepcopy(state)
    old["scheduler"]["config"]["alpha_max"] = old["scheduler"]["config"].pop("alpha_m_max")
    for saved in (state, old):
        restored = wrapped()
        restored.state = saved
        assert restored.scheduler.config["alpha_m_max"] == 1.6
        assert falling_rounds(restored, 1)[0][1:] == (False, 1.6, capped.alpha_eps)


def test_the_state_is_read_set_and_pickled_exactly():
    def run(env, n, seed):
        rng = np.random.default_rng(seed)
        low, high = env.action_space.low, env.action_space.high
        rewards = []
        for _ in range(n):
            _, reward, terminated, truncated, _ = env.step(rng.uniform(low, high))
            rewards.append(reward)
            if terminated or truncated:
                env.reset()
        return rewards

    def fresh():
        return MoseacReward(gym.make(vts_env.ENV_ID, max_steps=20), psi=0.1, check_every=20)

    env = fresh()
    env.reset(seed=1)
    run(env, 230, 0)
    assert env.scheduler.raises >= 1 and env.scheduler.pending_averages
    saved = copy.deepcopy(env.state)
    # Pickling copies the environment mid-episode too: both go on alike.
    copied = pickle.loads(pickle.dumps(env))
    assert copied.state == saved
    assert run(env, 100, 7) == run(copied, 100, 7) and env.state == copied.state
    # A fresh wrapper given the state goes on from a new episode as the original does.
    restored = fresh()
    restored.state = saved
    assert restored.state == saved and restored.alpha_m == saved["scheduler"]["alpha_m"]
    again = fresh()
    again.state = saved
    restored.reset(seed=9)
    again.reset(seed=9)
    assert run(restored, 150, 3) == run(again, 150, 3)
    assert restored.state == again.state and restored.scheduler.checks > saved["scheduler"]["checks"]
    # And a wrapper that was not given it does not.
    other = fresh()
    other.reset(seed=9)
    run(other, 150, 3)
    assert other.state != restored.state


def test_the_state_setter_checks_what_it_is_given():
    env = MoseacReward(gym.make(vts_env.ENV_ID))
    state = env.state
    with pytest.raises(ValueError, match="lacks"):
        env.state = {"scheduler": state["scheduler"]}
    bad = copy.deepcopy(state)
    bad["scheduler"]["alpha_m"] = 0.5  # below alpha_m_init
    with pytest.raises(ValueError, match="alpha_m"):
        env.state = bad
    assert env.state == state


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"psi": -1.0}, "psi must be a finite number >= 0"),
        ({"psi": float("nan")}, "psi"),
        ({"psi": "big"}, "psi must be a number"),
        ({"alpha_m_init": -0.5}, "alpha_m_init must be a finite number >= 0"),
        ({"alpha_m_max": 0.5}, r"alpha_m_max must be a finite number >= alpha_m_init \(1\) or absent, got 0.5"),
        ({"alpha_m_max": float("inf")}, r"alpha_m_max must be a finite number >= alpha_m_init \(1\) or absent, got inf"),
        ({"alpha_m_init": 2.0, "alpha_m_max": 1.5}, r"alpha_m_max must be .* >= alpha_m_init \(2\) or absent, got 1.5"),
        ({"alpha_m_max": "big"}, "alpha_m_max must be a number"),
        ({"check_every": 0}, "check_every must be an integer >= 1"),
        ({"check_every": {"decades": 2}}, "check_every"),
        ({"preset": "code"}, 'preset must be "paper" or "published"'),
        ({"form": "other"}, "form"),
        ({"slope": {"padded": 1}}, "slope.padded"),
        ({"terminal": "scaled"}, "terminal"),
        ({"short_check": "drop"}, "short_check"),
        ({"t_min": 0.0}, "t_min"),
        ({"update_every": 0}, "update_every must be an integer >= 1"),
        ({"updates_from": -1}, "updates_from must be an integer >= 0"),
        ({"updates_from": True}, "updates_from"),
        ({"psi": True}, "psi must be a number"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kwargs, says):
    with pytest.raises(ValueError, match=says):
        MoseacReward(gym.make(vts_env.ENV_ID), **kwargs)


def test_the_wrapping_order_is_checked_and_the_error_says_what_to_do():
    # A fixed-period environment: no t_min to be found (Pendulum's action low bound, -2 N m, is
    # not one), so the message says to wrap it in VariableTimeStep first.
    wrap_first = r"Pendulum.* declares no t_min\): wrap it in VariableTimeStep first, MoseacReward\(VariableTimeStep\(env, t_min, t_max\)\)"
    with pytest.raises(ValueError, match=wrap_first):
        MoseacReward(gym.make("Pendulum-v1"))
    # VariableTimeStep around MoseacReward: the reverse order.
    moseac = MoseacReward(VariableTimeStep(gym.make("Pendulum-v1"), 0.05, 0.5))
    with pytest.raises(ValueError, match=r"VariableTimeStep goes inside MoseacReward.*MoseacReward\(VariableTimeStep\(env, t_min, t_max\)\)"):
        VariableTimeStep(moseac, 0.05, 0.5)
    with pytest.raises(ValueError, match="already has MOSEAC's reward"):
        MoseacReward(moseac)
    # vts/Kinematics-v0 takes its duration itself.
    with pytest.raises(ValueError, match="KinematicsEnv already takes a duration"):
        VariableTimeStep(gym.make(vts_env.ENV_ID), 0.05, 0.5)
    # The right order, and the environment that is variable-time-step itself, pass.
    assert moseac.scheduler.config["t_min"] == 0.05
    assert MoseacReward(gym.make(vts_env.ENV_ID)).scheduler.config["t_min"] == 0.01


def test_learning_starts_is_updates_from_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match=r"updates_from=<its learning_starts> \+ 1"):
        old = MoseacReward(gym.make(vts_env.ENV_ID), learning_starts=7)
    assert old.updates_from == 7
    with pytest.raises(ValueError, match="pass updates_from alone"):
        MoseacReward(gym.make(vts_env.ENV_ID), learning_starts=7, updates_from=8)


def test_the_reward_is_formed_from_the_duration_held():
    # dt 0.1 s: 0.34 s runs three base steps (0.3 s) of reward 1, so R_t = 3 and R_tau = 0.1 /
    # 0.3, not 0.1 / 0.34: the shaped reward is 3 * (1/3) - 0.1 = 0.9.
    env = MoseacReward(VariableTimeStep(Ramp(), t_min=0.1, t_max=1.0))
    env.reset(seed=0)
    _, reward, _, _, info = env.step([0.34, 0.0])
    assert info["duration"] == pytest.approx(0.3) and info["requested_duration"] == 0.34
    assert reward == pytest.approx(0.9, rel=1e-14)


def test_info_holds_each_steps_rewards_and_gains_and_each_episodes_task_return():
    # Random durations on episodes of 7 base steps, psi 0.05 and a check every 4 steps: the
    # rewards, gains and returns in info are recomputed here from Definition 1 and the sums.
    env = MoseacReward(VariableTimeStep(Ramp(end=7), 0.1, 0.5), psi=0.05, check_every=4)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    alpha_m, alpha_eps = 1.0, 0.1
    task, shaped, steps, seconds, episodes = 0.0, 0.0, 0, 0.0, 0
    for _ in range(120):
        duration = float(rng.uniform(0.1, 0.5))
        _, reward, terminated, truncated, info = env.step([duration, 0.0])
        m = info["moseac"]
        k = round(duration / 0.1)
        assert m["task_reward"] == info["task_reward"] == info["base_steps"] <= k
        assert m["shaped_reward"] == reward
        assert reward == pytest.approx(alpha_m * m["task_reward"] * 0.1 / (k * 0.1) - alpha_eps, rel=1e-12)
        assert (m["alpha_m"], m["alpha_eps"]) == (env.alpha_m, env.alpha_eps)
        alpha_m, alpha_eps = m["alpha_m"], m["alpha_eps"]
        task, shaped, steps, seconds = task + m["task_reward"], shaped + reward, steps + 1, seconds + info["elapsed"]
        if terminated or truncated:
            episodes += 1
            assert m["episode"]["task_return"] == task == 7.0
            assert m["episode"]["shaped_return"] == pytest.approx(shaped, rel=1e-12)
            assert m["episode"]["steps"] == steps
            assert m["episode"]["elapsed"] == pytest.approx(seconds) and seconds == pytest.approx(0.7)
            task, shaped, steps, seconds = 0.0, 0.0, 0, 0.0
            env.reset()
        else:
            assert "episode" not in m
    assert episodes >= 20 and env.scheduler.raises >= 1, "the gains moved while info was read"


def test_vectorised_environments_have_one_scheduler_each():
    # Two sub-environments of SB3's DummyVecEnv, episodes of two base steps, a check every two
    # episodes. Sub-environment 0 acts 0.1 s throughout: its averages are flat. Sub-environment
    # 1's second episode is one 1.0-s action (R_t 2, R_tau 0.1): its averages fall, and only
    # its alpha_m rises.
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    venv = vec_env.DummyVecEnv(
        [lambda: MoseacReward(VariableTimeStep(Ramp(end=2), 0.1, 1.0), psi=0.25, check_every={"episodes": 2})] * 2
    )
    venv.seed(0)
    venv.reset()
    for second in (0.1, 0.1, 1.0, 0.1):
        venv.step(np.array([[0.1, 0.0], [second, 0.0]]))
    assert venv.get_attr("alpha_m") == [1.0, 1.25]
    assert venv.get_attr("episodes") == [2, 2] and venv.get_attr("env_steps") == [4, 4]
    first, other = venv.envs
    assert first.scheduler is not other.scheduler


def test_an_environment_without_durations_is_refused_at_its_first_step():
    env = MoseacReward(Ramp(), t_min=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="VariableTimeStep"):
        env.step([0.0])


def test_the_presets_are_the_run_presets():
    paper = MoseacReward(gym.make(vts_env.ENV_ID)).scheduler.config
    published = MoseacReward(gym.make(vts_env.ENV_ID), preset="published").scheduler.config
    assert (paper["psi"], paper["form"], paper["slope"]) == (1e-4, "definition1", "collected")
    assert published["psi"] == 0.1 and published["form"] == "gain_on_penalty"
    assert published["episode_average"] == {"per_slots": 500}
    assert published["slope"] == {"padded": 50}
    # An argument overrides the preset's value; None keeps it.
    mixed = MoseacReward(gym.make(vts_env.ENV_ID), psi=0.3, slope=None, preset="published")
    assert mixed.scheduler.config["psi"] == 0.3 and mixed.scheduler.config["slope"] == {"padded": 50}


def test_gymnasiums_checker_passes_on_wrapped_environments():
    for env in [
        MoseacReward(gym.make(vts_env.ENV_ID).unwrapped),
        MoseacReward(VariableTimeStep(gym.make("Pendulum-v1").unwrapped, 0.05, 0.5)),
    ]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, skip_render_check=True)
        # As for VariableTimeStep: the duration's Box is in seconds, and a wrapper is checked.
        expected = ("symmetric and normalized", "is different from the unwrapped version")
        others = [str(w.message) for w in caught if not any(e in str(w.message) for e in expected)]
        assert others == []
