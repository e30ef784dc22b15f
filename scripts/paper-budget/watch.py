#!/usr/bin/env python3
"""Usage: watch.py [DIR] (default /work/paper-budget).

Keeps each run's checkpoint at 1e6, 2e6 and 3e6 steps: hard-links it into
milestones/<M>/runs/<run>/ as it passes (checkpoints are replaced by rename, so a link keeps
exactly that step's file). Polls every 15 s; logs to milestones/watch.log."""
import json, os, struct, sys, time, shutil
ROOT = sys.argv[1] if len(sys.argv) > 1 else "/work/paper-budget"
RUNS = f"{ROOT}/results/runs"
MILESTONES = (1_000_000, 2_000_000, 3_000_000)
LOG = f"{ROOT}/milestones/watch.log"

def log(msg):
    with open(LOG, "a") as f:
        f.write(time.strftime("%Y-%m-%d %H:%M:%S UTC ", time.gmtime()) + msg + "\n")

def step_of(path):
    with open(path, "rb") as f:
        head = f.read(20)
        if head[:8] != b"VTSCKPT\0":
            return None
        (n,) = struct.unpack("<Q", head[12:20])
        return json.loads(f.read(n))["extra"]["state"]["env_steps"]

seen = {}
log("watcher started")
while True:
    for run in sorted(os.listdir(RUNS)) if os.path.isdir(RUNS) else []:
        ck = f"{RUNS}/{run}/checkpoint.ckpt"
        try:
            ino = os.stat(ck).st_ino
        except FileNotFoundError:
            continue
        if seen.get(run) == ino:
            continue
        tmp = f"{ROOT}/milestones/.{run}.tmp"
        try:
            if os.path.exists(tmp):
                os.unlink(tmp)
            os.link(ck, tmp)
            step = step_of(tmp)
        except Exception as e:  # renamed under us: try again next poll
            log(f"{run}: {e}")
            continue
        seen[run] = ino
        if step in MILESTONES:
            dest = f"{ROOT}/milestones/{step}/runs/{run}"
            os.makedirs(dest, exist_ok=True)
            if not os.path.exists(f"{dest}/checkpoint.ckpt"):
                os.rename(tmp, f"{dest}/checkpoint.ckpt")
                for name in ("config.toml", "metrics.csv"):
                    shutil.copy(f"{RUNS}/{run}/{name}", f"{dest}/{name}")
                log(f"{run}: kept the checkpoint of step {step}")
        if os.path.exists(tmp):
            os.unlink(tmp)
    time.sleep(15)
