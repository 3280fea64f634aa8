"""`python -m scripts.gpu_run OUT_DIR ...` (what scripts/gpu_run.sh runs)."""
import sys

from scripts.gpu_run.orchestrate import main

sys.exit(main())
