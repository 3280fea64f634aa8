# Set-up is part of every target: each creates .venv and installs what is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.install-stamp
LLVM   := $(VENV)/.llvm-stamp
RAY    := $(VENV)/.ray-stamp
JOBS   ?= 2
# JOBS: worker processes of `make bench` (one per core).

.PHONY: install test test-all demo bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

$(LLVM): scripts/ensure_llvm.sh | $(PY)
	scripts/ensure_llvm.sh
	touch $(LLVM)

install: $(STAMP) $(LLVM)

# the `ray` extra (pinned in pyproject.toml): test-all runs the benchmark on a local Ray instance
$(RAY): pyproject.toml | $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,ray]'
	touch $(RAY)

# test: the fast tier (<= 5 min on 2 cores); test-all adds the end-to-end and slow tests (CI runs it).
test: install
	$(PY) -m pytest -q -m "not slow" --timeout 180

test-all: install $(RAY)
	$(PY) -m pytest -q --timeout 900

demo: install
	$(PY) -m envs.demo --out out/demo

# The main job: every shipped estimator on the same test scenes, pose and grasp tables.
# BENCH_RENDER: extra render options; empty = the env's defaults (4 spp + OIDN), which StereoPose,
# KeyPose, SPD and SGPA were trained on. DFNet (inside the _completed estimators) was trained on
# 16-spp raw frames and kept after validation against two trained on this rendering
# (results/dfnet_validation); its render_settings.json says so, and the benchmark warns.
# BENCH_OBJECTS: test scenes are taken in order until this many objects are evaluated (the last
# scene whole): 400 paired grasp trials per estimator pair, about 160 scenes (2.5 objects each,
# 101 in the first 40): the paired-difference 95 % half-width of KeyPose vs StereoPose, 12.9 points
# over those 101, projects (by 1/sqrt(n)) to about 6.5. BENCH_SCENES: the most scenes to try.
# BENCH_MASKS: the estimators' masks, gt (the renderer's) or learned (the trained segmenter's,
# docs/benchmark.md §masks); learned runs write to out/bench_learned (a run directory holds one source).
BENCH_OBJECTS ?= 400
BENCH_SCENES ?= 200
BENCH_RENDER ?=
BENCH_MASKS ?= gt
BENCH_OUT ?= $(if $(filter learned,$(BENCH_MASKS)),out/bench_learned,out/bench)
bench: install
	$(PY) -m eval.benchmark --estimators stereopose stereopose_refined spd_completed sgpa_completed keypose oracle \
		--split test --objects $(BENCH_OBJECTS) --scenes $(BENCH_SCENES) --workers $(JOBS) $(BENCH_RENDER) \
		--masks $(BENCH_MASKS) --out $(BENCH_OUT)


clean:
	rm -rf $(VENV) out .pytest_cache
