# Set-up is part of every target: each creates .venv and installs what is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.install-stamp
LLVM   := $(VENV)/.llvm-stamp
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

# test: the fast tier (<= 5 min on 2 cores); test-all adds the end-to-end and slow tests (CI runs it).
test: install
	$(PY) -m pytest -q -m "not slow" --timeout 180

test-all: install
	$(PY) -m pytest -q --timeout 900

demo: install
	$(PY) -m envs.demo --out out/demo

# The main job: every shipped estimator on the same test scenes, pose and grasp tables.
# BENCH_RENDER: extra render options; empty = the env's defaults (4 spp + OIDN), which StereoPose,
# KeyPose, SPD and SGPA were trained on. DFNet (inside the _completed estimators) was trained on
# 16-spp raw frames and kept after validation against two trained on this rendering
# (results/dfnet_validation); its render_settings.json says so, and the benchmark warns.
BENCH_SCENES ?= 40
BENCH_RENDER ?=
bench: install
	$(PY) -m eval.benchmark --estimators stereopose spd_completed sgpa_completed keypose oracle \
		--split test --scenes $(BENCH_SCENES) --workers $(JOBS) $(BENCH_RENDER) --out out/bench


clean:
	rm -rf $(VENV) out .pytest_cache
