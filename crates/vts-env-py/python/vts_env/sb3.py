"""Stable-Baselines3's logs of a MOSEAC run: the task return beside SB3's own shaped one.

SB3's ``rollout/ep_rew_mean`` is the mean return of the reward it trained on, which under
``MoseacReward`` is MOSEAC's shaped reward, not the task's. ``MoseacLogger`` reads what
``MoseacReward`` puts in ``info["moseac"]`` and records, at each of SB3's log dumps (TensorBoard,
CSV, stdout, whichever the model's logger writes)::

    from stable_baselines3 import SAC
    from vts_env.sb3 import MoseacLogger

    model = SAC("MlpPolicy", env, tensorboard_log="runs/")
    model.learn(20_000, callback=MoseacLogger())

- ``rollout/ep_task_rew_mean``: the mean task return (the sum of the wrapped environment's own
  rewards) of the last episodes, over the same window as SB3's ``rollout/ep_rew_mean`` (the
  model's ``stats_window_size``, 100 by default);
- ``train/alpha_m`` and ``train/alpha_eps``: MOSEAC's gain and penalty after the last step (the
  tags ``vts train`` writes); with several sub-environments, their mean over them, and a
  warning, for each sub-environment has its own scheduler where MOSEAC keeps one per run.

Importing this module needs stable-baselines3 (``pip install stable-baselines3``); the rest of
``vts_env`` does not.
"""

from __future__ import annotations

import warnings
from collections import deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["MoseacLogger"]


class MoseacLogger(BaseCallback):
    """Logs a ``MoseacReward`` environment's task return, alpha_m and alpha_eps to the model's
    logger; pass it as ``model.learn(..., callback=MoseacLogger())``."""

    def __init__(self, verbose: int = 0):
        super().__init__(verbose)
        #: The task returns of the last episodes, oldest first.
        self.task_returns: deque[float] = deque()

    def _on_training_start(self) -> None:
        self.task_returns = deque(maxlen=getattr(self.model, "_stats_window_size", 100))
        n = self.training_env.num_envs
        if n > 1:
            warnings.warn(
                f"MoseacLogger: {n} sub-environments, so {n} MoseacReward schedulers, each with "
                "its own alpha_m moved by its own episodes; MOSEAC keeps one per training run "
                "(train it on one environment); train/alpha_m logs their mean",
                UserWarning,
                stacklevel=2,
            )

    def _on_step(self) -> bool:
        infos = self.locals.get("infos", ())
        moseac = [info["moseac"] for info in infos if "moseac" in info]
        if len(moseac) != len(infos):
            raise ValueError(
                "MoseacLogger: the environment's info has no 'moseac' entry; wrap it in "
                "MoseacReward (MoseacReward(VariableTimeStep(env, t_min, t_max)))"
            )
        for m in moseac:
            if "episode" in m:
                self.task_returns.append(m["episode"]["task_return"])
        if self.task_returns:
            self.logger.record("rollout/ep_task_rew_mean", float(np.mean(self.task_returns)))
        self.logger.record("train/alpha_m", float(np.mean([m["alpha_m"] for m in moseac])))
        self.logger.record("train/alpha_eps", float(np.mean([m["alpha_eps"] for m in moseac])))
        return True
