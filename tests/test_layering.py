"""Layering: lower packages never import higher ones, and no two modules import each other in a circle."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("common", "assets", "physics", "grasping", "envs", "perception", "eval", "studies")


@pytest.mark.parametrize("modules", [
    "grasping, grasping.execution, grasping.planner",
    "perception, perception.registry, perception.oracle, perception.stereopose.estimator",
    "perception.baselines.spd.estimator, perception.baselines.keypose.estimator, perception.baselines.dfnet.completion",
    "perception.baselines.sgpa.estimator, perception.baselines.sgpa.train",
    "perception.training, perception.training.loop, perception.stereopose.training_task, perception.similarity",
])
def test_lower_packages_do_not_import_eval(modules):
    probe = (f"import sys; import {modules}; "
             "print(sorted(m for m in sys.modules if m.split('.')[0] in ('eval', 'studies')))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def _modules() -> dict[str, Path]:
    """{dotted module name: file} of every module of the project's packages."""
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            rel = path.relative_to(ROOT).with_suffix("")
            out[".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)] = path
    return out


def _imported(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules `name` imports anywhere in its file (module level or inside functions)."""
    deps: set[str] = set()
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            deps |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            for alias in node.names:
                deps |= {f"{base}.{alias.name}"} if f"{base}.{alias.name}" in modules else \
                    {base} if base in modules else set()
    return deps - {name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_import_cycle():
    modules = _modules()
    graph = {name: _imported(name, path, modules) for name, path in modules.items()}
    assert _cycles(graph) == []


def test_the_package_graph_has_no_cycle():
    modules = _modules()
    graph: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for name, path in modules.items():
        graph[name.split(".")[0]] |= {d.split(".")[0] for d in _imported(name, path, modules)}
    for package in graph:
        graph[package].discard(package)
    order: list[str] = []
    while graph:
        free = sorted(p for p, deps in graph.items() if not deps - set(order))
        assert free, f"import cycle among {sorted(graph)}: {graph}"
        order += free
        for p in free:
            del graph[p]
    assert order.index("grasping") < order.index("envs") and order[-2:] == ["eval", "studies"]
