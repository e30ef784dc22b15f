#!/bin/sh
# Copies what the paper-budget runs have measured so far into the repository, between milestones:
#   scripts/paper-budget/progress.sh [DIR]     (DIR default /work/paper-budget)
# For each run in DIR/results/runs/ with a metrics.csv, writes
# docs/results/paper-budget/progress/<run>.metrics.csv (its training evaluations so far, one row
# every 5,000 steps) and prints the run's row of the README's state table (the step of its last
# evaluation, when it was copied). A machine lost between milestones then loses the compute but
# not the curves. No checkpoint is copied. A curve that would replace a longer one already in the
# repository (a run started again from zero on a new machine) is left alone, with a warning,
# unless REPLACE_SHORTER=1: the longer one stays citable at its commit either way.
set -eu
# copy_curve SRC DEST: SRC over DEST, unless DEST reaches further and REPLACE_SHORTER is not 1,
# or SRC's last step is not a number; returns 1 (and says why) when it leaves DEST alone.
copy_curve() {
    new=$(tail -n 1 "$1" | cut -d, -f1)
    old=$(tail -n 1 "$2" 2>/dev/null | cut -d, -f1 || true)
    case "$new" in step) new=0 ;; esac
    case "$old" in ''|step) old=0 ;; esac
    case "$new$old" in *[!0-9]*)
        echo "progress.sh: the last steps of $1 ($new) and $2 ($old) are not both numbers: $2 left as it is" >&2
        return 1 ;;
    esac
    if [ "$new" -lt "$old" ] && [ "${REPLACE_SHORTER:-0}" != 1 ]; then
        echo "progress.sh: $2 reaches $old steps, $1 only $new: left as it is (REPLACE_SHORTER=1 replaces it)" >&2
        return 1
    fi
    cp "$1" "$2"
}
DIR=${1:-/work/paper-budget}
REPO=$(cd "$(dirname "$0")/../.." && pwd)
RUNS="$DIR/results/runs"
EXTRA="$DIR/extra/runs/sac-20hz-moseac-reward__seed0"
# Once the matrix is finished (start.sh starts no matrix on a new machine) only the run beside
# it may be there.
[ -d "$RUNS" ] || [ -d "$EXTRA" ] || { echo "progress.sh: neither $RUNS nor $EXTRA exists (nothing has started)" >&2; exit 2; }
OUT="$REPO/docs/results/paper-budget/progress"
mkdir -p "$OUT"
NOW=$(date -u '+%Y-%m-%d %H:%M UTC')
for run in "$RUNS"/*/; do
    run=${run%/}
    [ -d "$run" ] || continue
    name=$(basename "$run")
    [ -s "$run/metrics.csv" ] || continue
    copy_curve "$run/metrics.csv" "$OUT/$name.metrics.csv" || continue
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
if [ -s "$EXTRA/metrics.csv" ]; then
    if copy_curve "$EXTRA/metrics.csv" "$REPO/docs/results/paper-budget/sac-20hz-moseac-reward/progress.metrics.csv"; then
        echo "sac-20hz-moseac-reward__seed0: $(tail -n 1 "$EXTRA/metrics.csv" | cut -d, -f1) steps ($NOW)"
    fi
fi
echo "written: $OUT" >&2
