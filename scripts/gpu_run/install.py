"""Set-up of a GPU run: find a Python with the project's packages, install only what is missing.

Standard library only. The interpreter is, in order: --python, `.venv/bin/python` of the
checkout when it exists, else the one running this (on the GPU image, its python3 holds a CUDA
torch). Each pinned dependency of pyproject.toml that this interpreter lacks is installed with
pip into `SITE` (`pip install --target SITE --no-deps NAME==PIN`, then the same for any of their
requirements still unmet), and SITE goes first on PYTHONPATH; nothing already installed is
replaced (a different version is accepted and reported). With `--wheels DIR` (or a `.whl/`
folder in the checkout) pip installs from that folder only, for machines without a registry.
The checkout is put on PYTHONPATH instead of being pip-installed.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

_PROBE = r"""
import json, sys
from importlib import metadata
names, check = json.loads(sys.argv[1]), json.loads(sys.argv[2])
found = {}
for n in names:
    try:
        found[n] = metadata.version(n)
    except metadata.PackageNotFoundError:
        found[n] = None
try:
    from packaging.requirements import Requirement
except ImportError:
    from pip._vendor.packaging.requirements import Requirement
unmet = set()
for n in check:
    if found.get(n) is None:
        continue
    for text in metadata.requires(n) or []:
        r = Requirement(text)
        if r.marker is not None and not r.marker.evaluate({"extra": ""}):
            continue
        try:
            metadata.version(r.name)
        except metadata.PackageNotFoundError:
            unmet.add(r.name)
print(json.dumps({"python": sys.version.split()[0], "executable": sys.executable, "found": found,
                  "unmet": sorted(unmet)}))
"""

_TORCH = r"""
import json, torch
info = {"torch": torch.__version__, "cuda_build": torch.version.cuda, "cuda_available": torch.cuda.is_available()}
if info["cuda_available"]:
    p = torch.cuda.get_device_properties(0)
    info.update(device_name=p.name, device_memory_gb=round(p.total_memory / 2**30, 1),
                device_count=torch.cuda.device_count())
print(json.dumps(info))
"""


class SetupError(RuntimeError):
    """The environment cannot be made ready; the message says what is missing and what to do."""


@dataclass
class Environment:
    """The interpreter the stages run with, and what set-up found and did."""

    python: str
    env: dict[str, str]
    python_version: str = ""
    installed: list[str] = field(default_factory=list)
    version_mismatches: dict[str, str] = field(default_factory=dict)
    torch: dict = field(default_factory=dict)
    seconds: float = 0.0

    def report(self) -> dict:
        record = asdict(self)
        record.pop("env")
        return record


def pinned_requirements(pyproject: Path) -> dict[str, str]:
    """{distribution name: pinned version} of pyproject.toml's `dependencies` ("name==ver" only)."""
    deps = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    pins = {}
    for item in deps:
        match = re.fullmatch(r"\s*([A-Za-z0-9_.\-]+)\s*==\s*([^\s;]+)\s*", item)
        if not match:
            raise SetupError(f"{pyproject}: dependency {item!r} is not pinned as NAME==VERSION")
        pins[match.group(1)] = match.group(2)
    return pins


def choose_python(repo: Path, explicit: str | None = None) -> str:
    """--python, else the checkout's .venv interpreter when it exists, else this interpreter."""
    if explicit:
        return explicit
    venv = repo / ".venv" / "bin" / "python"
    return str(venv) if venv.exists() else sys.executable


def stage_environment(repo: Path, site: Path) -> dict[str, str]:
    """os.environ with SITE and the checkout first on PYTHONPATH, unbuffered output, quiet pip."""
    env = dict(os.environ)
    paths = [str(site), str(repo)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("PIP_DISABLE_PIP_VERSION_CHECK", "1")
    return env


def probe_packages(python: str, names: list[str], env: dict[str, str], check: list[str] = (),
                   timeout: float = 120.0) -> dict:
    """{"python", "executable", "found": {name: version | None}, "unmet": [requirements of the `check`
    distributions (those set-up installed) that are not installed]}."""
    try:
        run = subprocess.run([python, "-c", _PROBE, json.dumps(names), json.dumps(list(check))],
                             capture_output=True, text=True, env=env, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise SetupError(f"cannot run {python}: {err}") from None
    if run.returncode != 0:
        raise SetupError(f"{python} failed to list its packages: {(run.stderr or run.stdout).strip()[-400:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def pip_install(python: str, specs: list[str], site: Path, env: dict[str, str], wheels: Path | None,
                timeout: float) -> None:
    """`pip install --target SITE --no-deps SPECS` (from `wheels` only, when given); SetupError on failure."""
    site.mkdir(parents=True, exist_ok=True)
    cmd = [python, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site), "--no-compile",
           "--retries", "1"]
    if wheels is not None:
        cmd += ["--no-index", "--find-links", str(wheels)]
    try:
        run = subprocess.run(cmd + specs, capture_output=True, text=True, env=env, timeout=max(timeout, 1.0))
    except subprocess.TimeoutExpired:
        raise SetupError(f"pip did not install {' '.join(specs)} within {timeout:.0f} s") from None
    if run.returncode != 0:
        tail = (run.stderr or run.stdout).strip().splitlines()[-3:]
        where = f"the wheels in {wheels}" if wheels else "the package index (is it reachable?)"
        raise SetupError(f"pip could not install {' '.join(specs)} from {where}: {' | '.join(tail)}. "
                         "Preinstall them, or carry their wheels in a .whl/ folder of the checkout (--wheels DIR)")


def torch_info(python: str, env: dict[str, str], timeout: float = 180.0) -> dict:
    """{"torch", "cuda_build", "cuda_available"[, "device_name", "device_memory_gb", "device_count"]}."""
    try:
        run = subprocess.run([python, "-c", _TORCH], capture_output=True, text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise SetupError(f"importing torch with {python} took over {timeout:.0f} s") from None
    if run.returncode != 0:
        raise SetupError(f"torch does not import with {python}: {(run.stderr or run.stdout).strip()[-300:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def ensure_environment(repo: Path, site: Path, deadline: float, python: str | None = None,
                       wheels: Path | None = None, rounds: int = 4) -> Environment:
    """Make every pinned dependency importable by the chosen interpreter (see the module docstring)."""
    start = time.time()
    python = choose_python(repo, python)
    if wheels is None and (repo / ".whl").is_dir():
        wheels = repo / ".whl"
    env = stage_environment(repo, site)
    pins = pinned_requirements(repo / "pyproject.toml")
    state = probe_packages(python, list(pins), env)
    major, minor = (int(x) for x in state["python"].split(".")[:2])
    if (major, minor) < (3, 11):
        raise SetupError(f"{state['executable']} is Python {state['python']}; the project needs Python >= 3.11")
    result = Environment(python=python, env=env, python_version=state["python"])
    for _ in range(rounds):
        missing = [f"{n}=={pins[n]}" for n, v in state["found"].items() if v is None and n in pins]
        missing += [n for n in state["unmet"] if n not in pins]
        if not missing:
            break
        pip_install(python, missing, site, env, wheels, deadline - time.time())
        result.installed += missing
        names = [spec.split("==")[0] for spec in result.installed]
        state = probe_packages(python, sorted(set(pins) | set(state["found"]) | set(names)), env, check=names)
    else:
        raise SetupError(f"requirements still unmet after {rounds} rounds of installs: {state['unmet']}")
    result.version_mismatches = {n: f"pinned {pins[n]}, found {v}" for n, v in state["found"].items()
                                 if n in pins and v is not None and v != pins[n] and v.split("+")[0] != pins[n]}
    result.torch = torch_info(python, env)
    result.seconds = time.time() - start
    return result
