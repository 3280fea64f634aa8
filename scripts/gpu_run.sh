#!/usr/bin/env bash
# One prepared command for a CUDA machine: render StereoPose training data (Mitsuba cuda_ad_rgb),
# train --config paper until the wall-clock budget, export a <= 25 MB checkpoint, evaluate, and
# write checkpoint, train.json, loss curve, timings.json and summary.json to OUT_DIR.
#   scripts/gpu_run.sh OUT_DIR [--minutes 12] [--toy] [--work DIR] [--workers N] [--python PY] [--wheels DIR]
# --toy: the same stages on the CPU at toy sizes (about a minute). The logic is scripts/gpu_run/.
set -u
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-}"
if [ -z "$PY" ]; then
  if [ -x "$REPO/.venv/bin/python" ]; then PY="$REPO/.venv/bin/python"; else PY="$(command -v python3 || command -v python || true)"; fi
fi
if [ -z "$PY" ]; then
  echo "error: no python3 on PATH (Python >= 3.11 needed)" >&2
  exit 2
fi
export PYTHONPATH="$REPO${PYTHONPATH:+:$PYTHONPATH}"
exec "$PY" -m scripts.gpu_run "$@"
