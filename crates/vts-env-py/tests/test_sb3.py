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
from vts_env.sb3 import MoseacLogger
from vts_env.wrappers import MoseacReward, VariableTimeStep

STEPS = 2000
# SB3's SAC updates once `num_timesteps > learning_starts`: MoseacReward's update points (from
# `updates_from` on) match it given one more.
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
    """Keeps every reward and info the wrapped environment gives, to compare with what SB3
    stored and logged."""

    def __init__(self, env):
        super().__init__(env)
        self.rewards = []
        self.infos = []

    def step(self, action):
        out = self.env.step(action)
        self.rewards.append(out[1])
        self.infos.append(out[4])
        return out


def learn_and_check(env, steps):
    """SB3's SAC learns `steps` decisions on `env` (a MoseacReward made with `updates_from=
    SB3_STARTS + 1`, inside a recorder): the rewards it stored are MOSEAC's, the wrapper's update
    points are SB3's updates, one for one, and the scheduler's trend checks ran at them."""
    assert env.updates_from == SB3_STARTS + 1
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
        VariableTimeStep(gym.make("Pendulum-v1"), 0.05, 0.5), psi=0.1, updates_from=SB3_STARTS + 1
    )
    model = learn_and_check(env, STEPS)
    # Pendulum's reward is never positive, so Definition 1's averages fall as often as not.
    assert env.episodes > 0
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    _, _, _, _, info = env.step(action)
    assert 1 <= info["base_steps"] <= 10 and "moseac" in info


def test_sb3_sac_trains_on_kinematics_with_moseacs_reward():
    env = MoseacReward(gym.make(vts_env.ENV_ID, max_steps=50), psi=0.1, updates_from=SB3_STARTS + 1)
    learn_and_check(env, STEPS)
    assert env.episodes >= STEPS // 50


class Ramp(gym.Env):
    """dt 0.1 s; episodes of 6 base steps, no termination; each base step's reward is the
    number of resets so far, so the n-th episode's task return is 6 n whatever the durations."""

    dt = 0.1
    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    resets = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.n = 0
        self.resets += 1
        return np.array([0.0]), {}

    def step(self, action):
        self.n += 1
        return np.array([float(self.n)]), float(self.resets), False, self.n >= 6, {}


def test_the_logger_puts_the_task_return_beside_sb3s_shaped_one_in_tensorboard(tmp_path):
    # No gradient step (learning_starts past the run), so 300 steps take a few seconds; psi
    # 0.05 and a check every 5 steps move alpha_m. SB3 dumps its logs after every episode
    # (log_interval=1); at each dump the logged means must be those of the last 100 episodes
    # (SB3's window) that the recorder saw end by then, and alpha_m the wrapper's after that
    # step.
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    env = MoseacReward(VariableTimeStep(Ramp(), 0.1, 0.5), psi=0.05, check_every=5)
    recorded = Recorded(env)
    model = SAC("MlpPolicy", recorded, learning_starts=10_000, seed=0, device="cpu", tensorboard_log=str(tmp_path))
    model.learn(300, callback=MoseacLogger(), log_interval=1)
    events = EventAccumulator(str(next(tmp_path.iterdir()))).Reload()
    scalars = {tag: {e.step: e.value for e in events.Scalars(tag)} for tag in events.Tags()["scalars"]}
    want_task, want_shaped, want_alpha = {}, {}, {}
    task_returns, shaped_returns = [], []
    for step, info in enumerate(recorded.infos, start=1):
        if "episode" in info["moseac"]:
            task_returns.append(info["moseac"]["episode"]["task_return"])
            shaped_returns.append(info["moseac"]["episode"]["shaped_return"])
            want_task[step] = np.mean(task_returns[-100:])
            want_shaped[step] = np.mean(shaped_returns[-100:])
            want_alpha[step] = info["moseac"]["alpha_m"]
    assert len(want_task) > 100 and env.scheduler.raises >= 1
    assert task_returns == [6.0 * n for n in range(1, len(task_returns) + 1)]
    assert scalars["rollout/ep_task_rew_mean"] == pytest.approx(want_task, rel=1e-6)
    assert scalars["rollout/ep_rew_mean"] == pytest.approx(want_shaped, rel=1e-5)
    assert scalars["train/alpha_m"] == pytest.approx(want_alpha, rel=1e-6)
    assert scalars["rollout/ep_rew_mean"] != pytest.approx(scalars["rollout/ep_task_rew_mean"], rel=1e-3)


def test_the_logger_refuses_an_environment_without_moseacs_reward():
    model = SAC("MlpPolicy", VariableTimeStep(Ramp(), 0.1, 0.5), learning_starts=10_000, device="cpu")
    with pytest.raises(ValueError, match="wrap it in MoseacReward"):
        model.learn(5, callback=MoseacLogger())


def test_the_logger_warns_that_sub_environments_have_a_scheduler_each():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(lambda: MoseacReward(VariableTimeStep(Ramp(), 0.1, 0.5)), n_envs=2, seed=0)
    model = SAC("MlpPolicy", venv, learning_starts=10_000, device="cpu")
    with pytest.warns(UserWarning, match="2 sub-environments, so 2 MoseacReward schedulers"):
        model.learn(4, callback=MoseacLogger())
    assert venv.get_attr("env_steps") == [2, 2]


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
