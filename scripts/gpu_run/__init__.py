"""One prepared command for a CUDA machine: render StereoPose data, train, evaluate, report.

    scripts/gpu_run.sh OUT_DIR [--minutes 12] [--toy] [--work DIR] [--workers N] [--python PY] [--wheels DIR]

Stages (each a child process with a deadline derived from --minutes, see budget.py): set-up
(install.py), collision hulls, render timing, test shards, training shards (until their
deadline), training (`--config paper` unless it does not fit; stops on time), checkpoint export
(<= 25 MB), NOCS evaluation, pose evaluation, scoring. OUT_DIR/summary.json is rewritten after
every stage, so whatever finished is recorded even when a later stage fails or is cut short.
`--toy` runs every stage on the CPU in about a minute (tests/scripts/test_gpu_run.py).
The modules run before set-up (orchestrate, budget, plan, install, device, runner, report) use
the standard library only; the stage modules (stage, stages_*) use the project.
"""
