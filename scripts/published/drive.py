"""Runs the authors' published MOSEAC code (github.com/alpaficia/MOSEAC, main.py) unchanged, and
records what its adaptive reward did: every training episode's reward sum and the average its
`reward_average_buffer` received, every trend check, every raise of the gain, and the gain at
every evaluation.

    python scripts/published/drive.py --code CHECKOUT --out DIR [--steps 200000] [main.py flags]

CHECKOUT is a checkout of the published repository (commit 9f0eab3 was used); its main.py runs
in CHECKOUT as its working directory (it writes model/ and runs/ there). Nothing of its code is
changed: this script imports main.py as a module and wraps, from outside, the functions and
classes that main() looks up by name (`evaluate_policy`, `is_downtrend`, `QueueUpdater`,
`gymnasium.make`, the environment's `update_gain_r`), each wrapper calling the original and
writing a line. main.py's own flags pass through (`--total_steps` is set from --steps).

Writes into DIR:
- `events.jsonl`: one JSON object a line, in the order they happened, `step` being the number of
  training environment steps taken so far:
  `{"kind": "episode", "step", "steps", "shaped_return", "published_average"}` (the episode's
  summed reward in order, and `np.mean` of main.py's zero-padded 500-slot `reward_buffer`);
  `{"kind": "check", "step", "n", "downtrend"}` (main.py's trend check over its 50-slot
  `reward_average_buffer`, n of them filled); `{"kind": "raise", "step", "gain", "gain_eps"}`
  (after `update_gain_r`).
- `evaluations.csv`: main.py's evaluation every `--eval_interval` steps (score, average time,
  average energy over `--eval_turn` episodes) with the gain and gain_eps at that moment.
- `stdout.log` is what main.py prints, if the caller redirects it there.

The published main.py seeds nothing, so two runs differ.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import os
import sys
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", type=Path, required=True, help="a checkout of alpaficia/MOSEAC")
    parser.add_argument("--out", type=Path, required=True, help="where the records go")
    parser.add_argument("--steps", type=int, default=200_000, help="training environment steps")
    args, passthrough = parser.parse_known_args()
    code = args.code.resolve()
    if not (code / "main.py").is_file():
        parser.error(f"--code {code}: no main.py there (a checkout of alpaficia/MOSEAC)")
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)

    os.chdir(code)
    sys.path.insert(0, str(code))
    sys.argv = ["main.py", "--total_steps", str(args.steps), *passthrough]
    published = importlib.import_module("main")
    envs = importlib.import_module("envs.dynamic_world")

    events = open(out / "events.jsonl", "w", buffering=1)
    evaluations = open(out / "evaluations.csv", "w", newline="", buffering=1)
    table = csv.writer(evaluations)
    table.writerow(["step", "score", "average_time", "average_energy", "gain", "gain_eps"])
    state = {"env": None, "eval": False, "step": 0, "sum": 0.0, "n": 0, "episode": None}

    def write(event: dict) -> None:
        events.write(json.dumps(event) + "\n")

    class Recorder(published.gymnasium.Wrapper):
        """Outermost around main.py's environment: sees what main() sees."""

        def reset(self, **kwargs):
            if not state["eval"]:
                state["sum"], state["n"] = 0.0, 0
            return self.env.reset(**kwargs)

        def step(self, action):
            obs, rew, terminated, truncated, info = self.env.step(action)
            if not state["eval"]:
                state["step"] += 1
                state["sum"] += float(rew)
                state["n"] += 1
                if terminated or truncated:
                    # main.py appends the episode's average right after this step returns.
                    state["episode"] = {
                        "kind": "episode",
                        "step": state["step"],
                        "steps": state["n"],
                        "shaped_return": state["sum"],
                    }
            return obs, rew, terminated, truncated, info

    make = published.gymnasium.make

    def recorded_make(*a, **kw):
        env = Recorder(make(*a, **kw))
        state["env"] = env
        return env

    published.gymnasium.make = recorded_make

    class RecordingQueue(published.QueueUpdater):
        def append(self, e):
            super().append(e)
            # The 50-slot buffer of episode averages (capacity update_every): one per episode.
            if self.capacity == published.opt.update_every and state["episode"] is not None:
                write({**state["episode"], "published_average": float(e)})
                state["episode"] = None

    published.QueueUpdater = RecordingQueue

    is_downtrend = published.is_downtrend

    def recorded_is_downtrend(data):
        result = bool(is_downtrend(data))
        n = next(q.len for q in RecordingQueue.instances if q.capacity == len(data))
        write({"kind": "check", "step": state["step"], "n": n, "downtrend": result})
        return result

    # Find the 50-slot queue when a check reads it: remember every instance made.
    RecordingQueue.instances = []
    init = RecordingQueue.__init__

    def remembering_init(self, *a, **kw):
        init(self, *a, **kw)
        RecordingQueue.instances.append(self)

    RecordingQueue.__init__ = remembering_init
    published.is_downtrend = recorded_is_downtrend

    update_gain_r = envs.DynamicWorldNDEnv.update_gain_r

    def recorded_update_gain_r(self, increase_amount):
        update_gain_r(self, increase_amount)
        write({"kind": "raise", "step": state["step"], "gain": float(self.gain),
               "gain_eps": float(self.gain_eps)})

    envs.DynamicWorldNDEnv.update_gain_r = recorded_update_gain_r

    evaluate_policy = published.evaluate_policy

    def recorded_evaluate_policy(env, *a, **kw):
        state["eval"] = True
        try:
            score, average_time, average_energy = evaluate_policy(env, *a, **kw)
        finally:
            state["eval"] = False
        world = env.unwrapped
        table.writerow([state["step"], score, average_time, average_energy,
                        float(world.gain), float(world.gain_eps)])
        return score, average_time, average_energy

    published.evaluate_policy = recorded_evaluate_policy
    published.main()


if __name__ == "__main__":
    main()
