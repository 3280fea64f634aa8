"""Package layering: perception and grasping never import eval (checked in a fresh interpreter)."""
import subprocess
import sys

import pytest


@pytest.mark.parametrize("modules", [
    "grasping, grasping.execution, grasping.planner",
    "perception, perception.registry, perception.oracle, perception.stereopose.estimator",
    "perception.baselines.spd_estimator, perception.baselines.keypose_estimator, perception.baselines.depth_completion",
    "perception.training, perception.training.loop, perception.stereopose.trainer, perception.similarity",
])
def test_lower_packages_do_not_import_eval(modules):
    probe = (f"import sys; import {modules}; "
             "print(sorted(m for m in sys.modules if m == 'eval' or m.startswith('eval.')))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"
