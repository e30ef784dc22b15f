#!/bin/sh
# Turns the checkpoints that watch.py kept at a milestone into what the repository ships:
#   scripts/paper-budget/milestone.sh STEP [DIR]     (STEP 1000000, 2000000 or 3000000)
# For each run kept in DIR/milestones/STEP/runs/ (DIR default /work/paper-budget), with the
# repository's release vts (build it first: cargo build --release -p cli):
#   - docs/results/paper-budget/<label>/runs/<run>/: config.toml, metrics.csv cut at STEP,
#     eval.csv (vts eval --run on the checkpoint of STEP, the 300 tasks of seed 2024),
#     policy.safetensors (vts export: the report draws its trajectory from it) and a
#     status of `finished` with total_steps set to STEP, so that `cargo xtask report` takes the
#     copy as a policy trained STEP steps (the run itself trains on; the folder's README says so);
#   - docs/results/paper-budget/policies/<algo>.safetensors (a copy of it) and <algo>.eval.csv
#     (vts eval --policy on it), the shipped policies the main job evaluates first, unless a
#     later milestone's folder already holds the run;
#   - then the report over the milestone's folder.
# No checkpoint is copied into the repository.
set -eu
STEP=${1:?usage: milestone.sh STEP [DIR]}
DIR=${2:-/work/paper-budget}
REPO=$(cd "$(dirname "$0")/../.." && pwd)
VTS="$REPO/target/release/vts"
case "$STEP" in
    1000000) LABEL=at-1m LATER="at-2m at-3m" ;;
    2000000) LABEL=at-2m LATER=at-3m ;;
    3000000) LABEL=at-3m LATER= ;;
    *) echo "milestone.sh: STEP must be 1000000, 2000000 or 3000000, not $STEP" >&2; exit 2 ;;
esac
KEPT="$DIR/milestones/$STEP/runs"
[ -d "$KEPT" ] || { echo "milestone.sh: $KEPT does not exist (no run has passed $STEP)" >&2; exit 2; }
[ -x "$VTS" ] || { echo "milestone.sh: build $VTS first (cargo build --release -p cli)" >&2; exit 2; }
OUT="$REPO/docs/results/paper-budget/$LABEL"
POLICIES="$REPO/docs/results/paper-budget/policies"
mkdir -p "$OUT/runs" "$POLICIES"
# The matrix is all five algorithms, but a start with --algos (every start.sh stage but one)
# writes a manifest that names fewer: the copy names all five, so that the report calls no
# queued run "not run in this matrix". A milestone folder that has a manifest keeps it (its
# commit, jobs and machine those of the matrix's start, which its first runs came from): each
# `xtask experiments` stage rewrites DIR/results/experiments.json with its own, and the commit
# of the binaries that trained each later run is in the folder's README.
python3 - "$DIR/results/experiments.json" "$OUT/experiments.json" <<'EOF'
import json, os, sys
source = sys.argv[2] if os.path.exists(sys.argv[2]) else sys.argv[1]
manifest = json.load(open(source))
manifest["algos"] = ["moseac", "seac", "ctco", "sac-20hz", "sac-60hz"]
open(sys.argv[2], "w").write(json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
EOF
for run in "$KEPT"/*/; do
    run=${run%/}
    name=$(basename "$run")
    algo=${name%%__seed*}
    dest="$OUT/runs/$name"
    mkdir -p "$dest"
    [ -f "$run/eval.csv" ] || "$VTS" eval --run "$run" --tasks 300 --seed 2024 --out "$run/eval.csv"
    cp "$run/eval.csv" "$dest/eval.csv"
    awk -F, -v step="$STEP" 'NR == 1 || $1 <= step' "$run/metrics.csv" > "$dest/metrics.csv"
    sed "s/^total_steps = .*/total_steps = $STEP/" "$run/config.toml" > "$dest/config.toml"
    echo finished > "$dest/status"
    # A milestone run again (for a run that joined it later) exports every kept run again: a
    # policy whose tensors and metadata are those already there, but the exporting commit and the
    # checksum over it, stays as it was, so that its file changes only when its policy does.
    # (A failed export stops the script and leaves the .new file; the next run overwrites it.)
    "$VTS" export --run "$run" --out "$dest/policy.safetensors.new"
    if [ -f "$dest/policy.safetensors" ] && python3 - "$dest/policy.safetensors" "$dest/policy.safetensors.new" <<'EOF'
import json, struct, sys
def policy(path):
    raw = open(path, "rb").read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    meta = {k: v for k, v in header.pop("__metadata__", {}).items() if k not in ("commit", "checksum")}
    return header, meta, raw[8 + n:]
sys.exit(0 if policy(sys.argv[1]) == policy(sys.argv[2]) else 1)
EOF
    then
        rm "$dest/policy.safetensors.new"
    else
        mv "$dest/policy.safetensors.new" "$dest/policy.safetensors"
    fi
    # policies/ ships each algorithm's latest milestone: a run kept at an earlier step (MOSEAC's
    # 1e6 checkpoint when the 1e6 milestone is run again for the fixed-rate SACs) leaves it be.
    newer=
    for later in $LATER; do
        if [ -d "$REPO/docs/results/paper-budget/$later/runs/$name" ]; then newer=$later; fi
    done
    if [ -n "$newer" ]; then
        echo "milestone.sh: policies/$algo.safetensors stays the policy of $newer/"
        continue
    fi
    cp "$dest/policy.safetensors" "$POLICIES/$algo.safetensors"
    "$VTS" eval --policy "$POLICIES/$algo.safetensors" --tasks 300 --seed 2024 --out "$POLICIES/$algo.eval.csv"
    if ! cmp -s "$run/eval.csv" "$POLICIES/$algo.eval.csv"; then
        echo "milestone.sh: WARNING: $algo's policy file evaluates differently from its checkpoint" >&2
    fi
done
cd "$REPO" && cargo xtask report "docs/results/paper-budget/$LABEL" --vts "$VTS"
echo "written: $OUT and $POLICIES; update docs/results/paper-budget/README.md's state table"
