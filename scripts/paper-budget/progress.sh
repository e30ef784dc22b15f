#!/bin/sh
# Copies what the paper-budget runs have measured so far into the repository, between milestones:
#   scripts/paper-budget/progress.sh [DIR]     (DIR default /work/paper-budget)
# For each run in DIR/results/runs/ with a metrics.csv, writes
# docs/results/paper-budget/progress/<run>.metrics.csv (its training evaluations so far, one row
# every 5,000 steps) and prints the run's row of the README's state table (the step of its last
# evaluation, when it was copied). A machine lost between milestones then loses the compute but
# not the curves. No checkpoint is copied.
set -eu
DIR=${1:-/work/paper-budget}
REPO=$(cd "$(dirname "$0")/../.." && pwd)
RUNS="$DIR/results/runs"
[ -d "$RUNS" ] || { echo "progress.sh: $RUNS does not exist (the matrix has not started)" >&2; exit 2; }
OUT="$REPO/docs/results/paper-budget/progress"
mkdir -p "$OUT"
NOW=$(date -u '+%Y-%m-%d %H:%M UTC')
for run in "$RUNS"/*/; do
    run=${run%/}
    name=$(basename "$run")
    [ -s "$run/metrics.csv" ] || continue
    cp "$run/metrics.csv" "$OUT/$name.metrics.csv"
    step=$(tail -n 1 "$run/metrics.csv" | cut -d, -f1)
    case "$step" in
        step) step=0 ;;
    esac
    state=training
    [ "$(cat "$run/status" 2>/dev/null || true)" = finished ] && state=finished
    printf '| %s | %s | %s (%s) | %s |\n' "$name" "$(date -u -r "$run/config.toml" '+%Y-%m-%d %H:%M UTC')" \
        "$(printf '%s' "$step" | sed ':a;s/\B[0-9]\{3\}\>/,&/;ta')" "$NOW" "$state"
done
# The run beside the matrix (README, "Beside CTCO"): its curve so far, beside its config.
EXTRA="$DIR/extra/runs/sac-20hz-moseac-reward__seed0"
if [ -s "$EXTRA/metrics.csv" ]; then
    cp "$EXTRA/metrics.csv" "$REPO/docs/results/paper-budget/sac-20hz-moseac-reward/progress.metrics.csv"
    echo "sac-20hz-moseac-reward__seed0: $(tail -n 1 "$EXTRA/metrics.csv" | cut -d, -f1) steps ($NOW)"
fi
echo "written: $OUT" >&2
