"""Package layering: perception and grasping never import eval (checked in a fresh interpreter)."""
import subprocess
import sys

import pytest


@pytest.mark.parametrize("modules", [
    "grasping, grasping.execution, grasping.planner",
    "perception, perception.registry, perception.oracle, perception.stereopose.estimator",
    "perception.baselines.spd_estimator, perception.baselines.keypose_estimator, perception.baselines.depth_completion",
    "perception.baselines.sgpa_estimator, perception.baselines.train_sgpa",
    "perception.training, perception.training.loop, perception.stereopose.trainer, perception.similarity",
])
def test_lower_packages_do_not_import_eval(modules):
    probe = (f"import sys; import {modules}; "
             "print(sorted(m for m in sys.modules if m == 'eval' or m.startswith('eval.')))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


PACKAGES = ("common", "assets", "physics", "grasping", "envs", "perception", "eval")


def _package_imports() -> dict[str, set[str]]:
    """{package: packages its modules import anywhere (module level or inside functions)}."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    graph: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for package in PACKAGES:
        for path in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
                graph[package] |= {n.split(".")[0] for n in names} & set(PACKAGES) - {package}
    return graph


def test_the_package_graph_has_no_cycle():
    graph = _package_imports()
    order: list[str] = []
    while graph:
        free = sorted(p for p, deps in graph.items() if not deps - set(order))
        assert free, f"import cycle among {sorted(graph)}: {graph}"
        order += free
        for p in free:
            del graph[p]
    assert order.index("grasping") < order.index("envs") and order[-1] == "eval"
