#!/bin/sh
# Starts, or resumes, the paper-budget matrix (docs/results/paper-budget/README.md; finished on
# 2026-12-24, so now only the run beside it, below) in DIR
# (default /work/paper-budget), outside the repository, in the background:
#   - the first time, builds `vts` and `xtask` of the commit named in binaries.commit beside this
#     script (CTCO's training code since the fourth start) in a git worktree, DIR/src, copies them
#     into DIR/bin and records that commit in DIR/bin/COMMIT, so that no later change of the
#     repository alters a run halfway, and a start on a new machine trains what the last did;
#   - runs `xtask experiments --profile converge` on those copies at nice 10 (finished runs are
#     skipped, interrupted ones resume bit for bit from their checkpoints), for the one run
#     that was owed last: CTCO, unless its 3e6 results are committed (at-3m/runs/ctco__seed0:
#     it finished on 2026-12-24), when the matrix is done and only the run beside it starts. MOSEAC, SEAC and the two SACs finished first; their 3e6 results are
#     committed in docs/results/paper-budget/ and their run folders went with the third
#     machine (2026-12-21) and the fourth (after 2026-12-22 03:53 UTC), so the whole matrix
#     here would train them again. The report over all five is milestone.sh's, over each
#     milestone's folder, which holds all five;
#   - runs watch.py, which keeps each run's checkpoint at 1e6, 2e6 and 3e6 steps in
#     DIR/milestones/<step>/runs/<run>/.
# Run it from the repository, with libtorch provisioned (`cargo xtask setup`); the first time it
# builds for some minutes before anything trains.
set -eu
DIR=${1:-/work/paper-budget}
REPO=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$DIR/bin" "$DIR/milestones"
if [ ! -x "$DIR/bin/vts" ]; then
    PIN=$(cat "$REPO/scripts/paper-budget/binaries.commit")
    SRC="$DIR/src"
    [ -e "$REPO/.libtorch" ] || { echo "start.sh: no $REPO/.libtorch: run cargo xtask setup first" >&2; exit 2; }
    if [ ! -d "$SRC" ]; then
        git -C "$REPO" worktree prune
        git -C "$REPO" worktree add --detach "$SRC" "$PIN"
    fi
    # A worktree left from an earlier pin is moved to this one (bin/COMMIT records what built).
    git -C "$SRC" checkout --quiet --detach "$PIN"
    # The worktree's builds read libtorch from its own .libtorch (.cargo/config.toml).
    [ -e "$SRC/.libtorch" ] || ln -s "$(readlink -f "$REPO/.libtorch")" "$SRC/.libtorch"
    echo "building vts and xtask of $PIN in $SRC" >&2
    (cd "$SRC" && cargo build --release -p cli -p xtask)
    cp "$SRC/target/release/vts" "$SRC/target/release/xtask" "$DIR/bin/"
    git -C "$SRC" rev-parse HEAD > "$DIR/bin/COMMIT"
fi
# The matrix is finished once CTCO's 3e6 results are committed.
MATRIX_DONE=false
[ -d "$REPO/docs/results/paper-budget/at-3m/runs/ctco__seed0" ] && MATRIX_DONE=true
if $MATRIX_DONE; then
    echo "the matrix is finished (all five at 3e6 in docs/results/paper-budget/at-3m/): only the run beside it starts" >&2
elif pgrep -f "xtask experiments .*--out $DIR/results" > /dev/null; then
    echo "the matrix already runs in $DIR" >&2
else
    nohup nice -n 10 "$DIR/bin/xtask" experiments --profile converge --vts "$DIR/bin/vts" \
        --out "$DIR/results" --jobs 1 --algos ctco >> "$DIR/run.log" 2>&1 &
fi
if ! $MATRIX_DONE && ! pgrep -f "watch.py $DIR" > /dev/null; then
    cp "$REPO/scripts/paper-budget/watch.py" "$DIR/watch.py"
    nohup python3 "$DIR/watch.py" "$DIR" > /dev/null 2>&1 &
fi
# Beside the matrix: SAC 20 Hz under the published code's reward (docs/results/paper-budget/
# README.md, "Beside CTCO"), in DIR/extra, started the first time from a copy of its config kept
# there and resumed after, with its own watcher started from inside DIR/extra so that its command
# line never matches the one above.
EXTRA="$DIR/extra/runs/sac-20hz-moseac-reward__seed0"
mkdir -p "$DIR/extra"
[ -f "$DIR/extra/config.toml" ] ||
    cp "$REPO/docs/results/paper-budget/sac-20hz-moseac-reward/config.toml" "$DIR/extra/config.toml"
if [ "$(cat "$EXTRA/status" 2>/dev/null || true)" != finished ] &&
    ! pgrep -f "vts train .*$EXTRA" > /dev/null; then
    # Either checkpoint resumes it (vts train falls back to the previous one when the newest is
    # missing or damaged); a folder with neither starts afresh.
    if [ -f "$EXTRA/checkpoint.ckpt" ] || [ -f "$EXTRA/checkpoint.prev.ckpt" ]; then
        set -- train --resume "$EXTRA" --threads 1
    else
        set -- train --algo sac-20hz --config "$DIR/extra/config.toml" --seed 0 --threads 1 --run-dir "$EXTRA"
    fi
    nohup nice -n 10 "$DIR/bin/vts" "$@" >> "$DIR/extra/run.log" 2>&1 &
fi
if ! pgrep -f "watch.py \.$" > /dev/null; then
    cp "$REPO/scripts/paper-budget/watch.py" "$DIR/extra/watch.py"
    # watch.py reads ROOT/results/runs: here ./results is . itself.
    mkdir -p "$DIR/extra/milestones"
    [ -e "$DIR/extra/results" ] || ln -s . "$DIR/extra/results"
    (cd "$DIR/extra" && nohup python3 ./watch.py . > /dev/null 2>&1 &)
fi
if $MATRIX_DONE; then
    echo "binaries of $(cat "$DIR/bin/COMMIT"); log $DIR/extra/run.log; milestones $DIR/extra/milestones/watch.log"
else
    echo "binaries of $(cat "$DIR/bin/COMMIT"); log $DIR/run.log; milestones $DIR/milestones/watch.log"
fi
