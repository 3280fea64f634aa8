#!/usr/bin/env bash
# A further stage of StereoPose and KeyPose (docs/training.md, "Stage 3 of StereoPose and KeyPose" and
# "Stage 4 ..."): warm starts from the shipped checkpoints, 5000 steps x 16 each on the same union of
# crops, a snapshot every 1000 steps (the learning curve's points), into RUNS_DIR/{stereopose,
# keypose}_stageSTAGE. Both run at once on one thread each; StereoPose goes in 10-minute segments
# while KeyPose runs, then on SP_THREADS threads once KeyPose is done. Rerun it after any stop:
# every run resumes from its last checkpoint (every 250 steps), and a finished one returns at once.
#   STAGE=N [STEPS=5000] [SNAPSHOT_EVERY=1000] [SP_THREADS=2] scripts/train_stage.sh [DATA_DIR] [RUNS_DIR]
# SP_THREADS: StereoPose's threads once KeyPose is done (1 leaves a core for the validation runs).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
CACHE=${XDG_CACHE_HOME:-$HOME/.cache}/transparent-grasp
STAGE=${STAGE:?set STAGE, the stage number that names the run directories (3, 4, ...)}
DATA=${1:-$CACHE/data/stereopose_train_all}
RUNS=${2:-$CACHE/runs}
[ -f "$DATA/manifest.json" ] || { echo "no training data at $DATA (docs/training.md, step 1)" >&2; exit 2; }
COMMON=(--config cpu --steps "${STEPS:-5000}" --data "$DATA" --set train.snapshot_every="${SNAPSHOT_EVERY:-1000}"
        --set train.checkpoint_every=250 --workers 0 --no-progress)
KP=$RUNS/keypose_stage$STAGE SP=$RUNS/stereopose_stage$STAGE
resume() { [ -f "$1/resume/state.pt" ] && echo --resume || true; }
finished() { "$PY" -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1])).get("finished") else 1)' \
             "$1/train.json" 2>/dev/null; }
stereopose() { "$PY" -m perception.stereopose.train --init assets/checkpoints/stereopose_cpu "${COMMON[@]}" \
               --out "$SP" $(resume "$SP") "$@"; }
"$PY" -m perception.baselines.keypose.train --init assets/checkpoints/keypose "${COMMON[@]}" \
    --out "$KP" --threads 1 $(resume "$KP") &
keypose=$!
trap 'kill $keypose 2>/dev/null || true' EXIT INT TERM
while kill -0 "$keypose" 2>/dev/null && ! finished "$SP"; do
    stereopose --threads 1 --max-minutes 10
done
wait "$keypose"
trap - EXIT INT TERM
finished "$SP" || stereopose --threads "${SP_THREADS:-2}"
echo "stage $STAGE done: $SP $KP"
