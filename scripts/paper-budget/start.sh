#!/bin/sh
# Starts, or resumes, the paper-budget matrix (docs/results/paper-budget/README.md) in DIR
# (default /work/paper-budget), outside the repository, in the background:
#   - the first time, copies the release `vts` and `xtask` into DIR/bin and records their
#     commit in DIR/bin/COMMIT, so that no later change of the repository alters a run halfway;
#   - runs `xtask experiments --profile converge --jobs 2` on those copies at nice 10 (finished
#     runs are skipped, interrupted ones resume bit for bit from their checkpoints), in the order
#     the issue asks for: MOSEAC, SEAC, SAC 20 Hz and SAC 60 Hz first (xtask runs its --algos in
#     its own order, which would put CTCO third), then the whole matrix, that is CTCO, and the
#     report over all five;
#   - runs watch.py, which keeps each run's checkpoint at 1e6, 2e6 and 3e6 steps in
#     DIR/milestones/<step>/runs/<run>/.
# Run it from the repository; `cargo build --release -p cli -p xtask` first.
set -eu
DIR=${1:-/work/paper-budget}
REPO=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$DIR/bin" "$DIR/milestones"
if [ ! -x "$DIR/bin/vts" ]; then
    cp "$REPO/target/release/vts" "$REPO/target/release/xtask" "$DIR/bin/"
    git -C "$REPO" rev-parse HEAD > "$DIR/bin/COMMIT"
fi
if pgrep -f "xtask experiments .*--out $DIR/results" > /dev/null; then
    echo "the matrix already runs in $DIR" >&2
else
    XTASK="$DIR/bin/xtask experiments --profile converge --jobs 2 --vts $DIR/bin/vts"
    nohup nice -n 10 sh -c "$XTASK --algos moseac,seac,sac-20hz,sac-60hz --out $DIR/results \
        && $XTASK --out $DIR/results" >> "$DIR/run.log" 2>&1 &
fi
if ! pgrep -f "watch.py $DIR" > /dev/null; then
    cp "$REPO/scripts/paper-budget/watch.py" "$DIR/watch.py"
    nohup python3 "$DIR/watch.py" "$DIR" > /dev/null 2>&1 &
fi
echo "binaries of $(cat "$DIR/bin/COMMIT"); log $DIR/run.log; milestones $DIR/milestones/watch.log"
