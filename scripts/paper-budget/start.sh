#!/bin/sh
# Starts, or resumes, the paper-budget matrix (docs/results/paper-budget/README.md) in DIR
# (default /work/paper-budget), outside the repository, in the background:
#   - the first time, copies the release `vts` and `xtask` into DIR/bin and records their
#     commit in DIR/bin/COMMIT, so that no later change of the repository alters a run halfway;
#   - runs `xtask experiments --profile converge --algos ctco,sac-20hz,sac-60hz` on those copies
#     at nice 10 (finished runs are skipped, interrupted ones resume bit for bit from their
#     checkpoints), three runs at a time: MOSEAC and SEAC finished first (they ran two at a time,
#     as the issue asks; their 3e6 results are committed in docs/results/paper-budget/, and their
#     run folders went with the machine on 2026-12-21, so the whole matrix here would train them
#     again), and SAC 20 Hz, SAC 60 Hz and CTCO share the two cores, so that no core idles while
#     CTCO would train alone after the other two. The report over all five is milestone.sh's, over
#     each milestone's folder, which holds MOSEAC and SEAC beside them;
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
    nohup nice -n 10 "$DIR/bin/xtask" experiments --profile converge --jobs 3 \
        --algos ctco,sac-20hz,sac-60hz --vts "$DIR/bin/vts" --out "$DIR/results" >> "$DIR/run.log" 2>&1 &
fi
if ! pgrep -f "watch.py $DIR" > /dev/null; then
    cp "$REPO/scripts/paper-budget/watch.py" "$DIR/watch.py"
    nohup python3 "$DIR/watch.py" "$DIR" > /dev/null 2>&1 &
fi
echo "binaries of $(cat "$DIR/bin/COMMIT"); log $DIR/run.log; milestones $DIR/milestones/watch.log"
