"""MOSEAC on a classic-control task with Stable-Baselines3: Pendulum-v1 with a learned duration
(VariableTimeStep) and MOSEAC's adaptive reward (MoseacReward, the Rust moseac-sched).

    python crates/vts-env-py/examples/moseac_pendulum.py --steps 20000 --tensorboard runs/

It trains SB3's SAC, logging with vts_env.sb3.MoseacLogger the task return
(``rollout/ep_task_rew_mean``, Pendulum's own reward) beside SB3's ``rollout/ep_rew_mean``
(MOSEAC's shaped reward, what SAC maximises) and alpha_m, then runs the deterministic policy on a
few episodes and prints, for each, its energy (actions taken), its time (seconds simulated) and
its task return, and the final alpha_m and alpha_eps. An episode is Pendulum's 200 base steps of
0.05 s (10 s); a policy that holds its torque longer takes fewer actions. psi is the paper's
1e-4 unless ``--psi`` says otherwise.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
from stable_baselines3 import SAC

from vts_env.sb3 import MoseacLogger
from vts_env.wrappers import MoseacReward, VariableTimeStep


def make_env(psi: float | None, learning_starts: int) -> MoseacReward:
    env = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5)
    # SB3's SAC updates after every step once `num_timesteps > learning_starts`, from step
    # learning_starts + 1 on: the same update points for the trend check.
    return MoseacReward(env, psi=psi, updates_from=learning_starts + 1)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="training decisions")
    parser.add_argument("--episodes", type=int, default=5, help="evaluation episodes")
    parser.add_argument("--psi", type=float, default=None, help="MOSEAC's psi (default: the paper's 1e-4)")
    parser.add_argument("--learning-starts", type=int, default=1000, help="decisions before SAC learns")
    parser.add_argument("--tensorboard", default=None, metavar="DIR", help="write TensorBoard logs under DIR")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    env = make_env(args.psi, args.learning_starts)
    model = SAC(
        "MlpPolicy",
        env,
        learning_starts=args.learning_starts,
        seed=args.seed,
        device="cpu",
        tensorboard_log=args.tensorboard,
    )
    model.learn(total_timesteps=args.steps, callback=MoseacLogger())
    print(f"trained {model.num_timesteps} decisions: alpha_m {env.alpha_m:.4f} alpha_eps {env.alpha_eps:.4f}")

    test = VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05, t_max=0.5)
    for episode in range(args.episodes):
        obs, _ = test.reset(seed=10_000 + episode)
        actions, seconds, task_return = 0, 0.0, 0.0
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = test.step(action)
            actions += 1
            seconds += info["elapsed"]
            task_return += reward
            done = terminated or truncated
        print(f"episode {episode}: energy {actions} actions, time {seconds:.2f} s, task return {task_return:.1f}")


if __name__ == "__main__":
    main()
