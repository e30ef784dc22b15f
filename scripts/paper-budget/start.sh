#!/bin/sh
# Starts, or resumes, the paper-budget matrix (docs/results/paper-budget/README.md) in DIR
# (default /work/paper-budget), outside the repository, in the background:
#   - the first time, copies the release `vts` and `xtask` into DIR/bin and records their
#     commit in DIR/bin/COMMIT, so that no later change of the repository alters a run halfway;
#   - runs `xtask experiments --profile converge` on those copies at nice 10 (finished runs are
#     skipped, interrupted ones resume bit for bit from their checkpoints), for the three runs
#     still owed, in the issue's order: SAC 20 Hz and SAC 60 Hz, two at a time, then CTCO.
#     MOSEAC and SEAC finished first; their 3e6 results are committed in
#     docs/results/paper-budget/ and their run folders went with the machine on 2026-12-21, so
#     the whole matrix here would train them again. Two at a time, not three: a run dies when
#     its machine is not handed on (three times so far), so the fewer sessions a run spans the
#     likelier it finishes, and claim 3 needs only the two SACs. The report over all five is
#     milestone.sh's, over each milestone's folder, which holds MOSEAC and SEAC beside them;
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
    # `;`, not `&&`: the first stage's report, over two runs, may fail without stopping CTCO.
    nohup nice -n 10 sh -c 'd=$1
        run() { "$d/bin/xtask" experiments --profile converge --vts "$d/bin/vts" --out "$d/results" "$@"; }
        run --jobs 2 --algos sac-20hz,sac-60hz
        run --jobs 1 --algos ctco' sh "$DIR" >> "$DIR/run.log" 2>&1 &
fi
if ! pgrep -f "watch.py $DIR" > /dev/null; then
    cp "$REPO/scripts/paper-budget/watch.py" "$DIR/watch.py"
    nohup python3 "$DIR/watch.py" "$DIR" > /dev/null 2>&1 &
fi
# Beside the matrix, once its SACs finished: SAC 20 Hz under the published code's reward
# (docs/results/paper-budget/README.md, "Beside CTCO"), in DIR/extra, resumed here too, with its
# own watcher started from inside DIR/extra so that its command line never matches the one above.
EXTRA="$DIR/extra/runs/sac-20hz-moseac-reward__seed0"
if [ -f "$EXTRA/checkpoint.ckpt" ] && [ "$(cat "$EXTRA/status" 2>/dev/null || true)" != finished ]; then
    if ! pgrep -f "vts train .*$EXTRA" > /dev/null; then
        nohup nice -n 10 "$DIR/bin/vts" train --resume "$EXTRA" --threads 1 >> "$DIR/extra/run.log" 2>&1 &
    fi
    if ! pgrep -f "watch.py \.$" > /dev/null; then
        (cd "$DIR/extra" && nohup python3 ./watch.py . > /dev/null 2>&1 &)
    fi
fi
echo "binaries of $(cat "$DIR/bin/COMMIT"); log $DIR/run.log; milestones $DIR/milestones/watch.log"
