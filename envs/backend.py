"""Mitsuba backend choice (docs/design.md §rendering): cuda -> llvm (libLLVM >= 17) -> scalar.

drjit 1.5's LLVM backend aborts the whole process with LLVM 15 and `set_variant` succeeds anyway
(the crash comes with the first kernel), so every candidate is probed in a subprocess that
renders a tiny scene. The outcome is cached on disk per machine and library versions; set
`TGRASP_RENDER_BACKEND` (auto, cuda, llvm, scalar) or pass `requested` to override.
"""
from __future__ import annotations

import glob
import json
import os
import platform
import re
import subprocess
import sys
import warnings
from dataclasses import asdict, dataclass
from importlib.metadata import version
from pathlib import Path

from assets.cache import cache_dir
from common.atomic import atomic_write_text

VARIANTS = {"cuda": "cuda_ad_rgb", "llvm": "llvm_ad_rgb", "scalar": "scalar_rgb"}
MIN_LLVM = 17
DEFAULT_LLVM_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib",
                     "/usr/local/lib", "/usr/lib/llvm-*/lib", "/opt/homebrew/opt/llvm/lib")

_PROBE = """
import mitsuba as mi, drjit as dr, sys
mi.set_variant(sys.argv[1])
scene = mi.load_dict({'type': 'scene', 'integrator': {'type': 'path'},
                      'shape': {'type': 'sphere', 'bsdf': {'type': 'dielectric'}},
                      'light': {'type': 'constant'},
                      'sensor': {'type': 'perspective', 'film': {'type': 'hdrfilm', 'width': 8, 'height': 8}}})
img = mi.render(scene, spp=2)
dr.eval(img)
print('ok')
"""


@dataclass(frozen=True)
class BackendChoice:
    """The Mitsuba variant to use and why."""

    name: str
    """"cuda", "llvm" or "scalar"."""
    variant: str
    llvm_path: str | None
    reason: str


def llvm_version(path: str) -> int | None:
    """Major version encoded in a libLLVM file name (libLLVM-19.so, libLLVM.so.19.1), or None."""
    match = re.search(r"libLLVM(?:-(\d+)|\.so\.(\d+))", os.path.basename(path))
    return int(match.group(1) or match.group(2)) if match else None


def find_libllvm(search_dirs: tuple[str, ...] | None = None) -> tuple[str | None, list[str]]:
    """Newest libLLVM >= 17 in `search_dirs` (globs allowed); also the too-old ones it saw.

    `DRJIT_LIBLLVM_PATH`, when set and `search_dirs` is None, is tried first.
    """
    candidates: list[str] = []
    if search_dirs is None:
        env = os.environ.get("DRJIT_LIBLLVM_PATH")
        if env and os.path.exists(env):
            candidates.append(env)
        search_dirs = DEFAULT_LLVM_DIRS
    for pattern in search_dirs:
        for directory in glob.glob(pattern):
            candidates += glob.glob(os.path.join(directory, "libLLVM*.so*"))
            candidates += glob.glob(os.path.join(directory, "libLLVM*.dylib"))
    versions = [(llvm_version(c), c) for c in candidates]
    good = sorted((v, c) for v, c in versions if v is not None and v >= MIN_LLVM)
    too_old = sorted({c for v, c in versions if v is not None and v < MIN_LLVM})
    return (good[-1][1] if good else None), too_old


def probe_variant(variant: str, llvm_path: str | None = None, timeout: float = 300.0) -> tuple[bool, str]:
    """Render a tiny scene with `variant` in a fresh subprocess; (works, message)."""
    env = dict(os.environ)
    if llvm_path:
        env["DRJIT_LIBLLVM_PATH"] = llvm_path
    try:
        run = subprocess.run([sys.executable, "-c", _PROBE, variant], capture_output=True, text=True,
                             timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return False, f"{variant}: probe timed out after {timeout:.0f} s"
    if run.returncode == 0 and run.stdout.startswith("ok"):
        return True, f"{variant}: probe rendered"
    tail = (run.stderr or run.stdout).strip().splitlines()[-1:] or [f"exit code {run.returncode}"]
    return False, f"{variant}: probe failed ({tail[0][:200]})"


def _cache_file(llvm_path: str | None) -> Path:
    key = "-".join([platform.node(), version("mitsuba"), version("drjit"), str(llvm_path).replace("/", "_")])
    return cache_dir("backend") / f"{re.sub(r'[^A-Za-z0-9_.-]', '_', key)}.json"


def select_backend(requested: str | None = None, *, llvm_search_dirs: tuple[str, ...] | None = None,
                   use_cache: bool = True) -> BackendChoice:
    """Choose the backend: `requested` (or $TGRASP_RENDER_BACKEND, default "auto").

    "auto" takes the first of cuda, llvm, scalar whose precondition holds and whose probe renders;
    an explicit "cuda" or "llvm" that cannot work raises RuntimeError naming the reason.
    """
    requested = (requested or os.environ.get("TGRASP_RENDER_BACKEND") or "auto").lower()
    if requested not in ("auto", *VARIANTS):
        raise ValueError(f"unknown render backend {requested!r}; expected auto, cuda, llvm or scalar")
    if requested == "scalar":
        return BackendChoice("scalar", VARIANTS["scalar"], None, "requested")
    llvm_path, too_old = find_libllvm(llvm_search_dirs)
    cache = _cache_file(llvm_path)
    if use_cache and cache.exists():
        cached = BackendChoice(**json.loads(cache.read_text()))
        if requested == "auto" or requested == cached.name:
            return cached
    notes = []
    if requested in ("auto", "cuda"):
        ok, msg = probe_variant(VARIANTS["cuda"])
        if ok:
            return _store(cache, BackendChoice("cuda", VARIANTS["cuda"], None, msg), use_cache)
        if requested == "cuda":
            raise RuntimeError(f"render backend 'cuda' unavailable: {msg}")
        notes.append(msg)
    if llvm_path is None:
        msg = (f"llvm: no libLLVM >= {MIN_LLVM} found" + (f" (too old: {', '.join(too_old)})" if too_old else "")
               + "; install Debian's libllvm19 or set DRJIT_LIBLLVM_PATH")
        if requested == "llvm":
            raise RuntimeError(f"render backend 'llvm' unavailable: {msg}")
        notes.append(msg)
    else:
        ok, msg = probe_variant(VARIANTS["llvm"], llvm_path)
        if ok:
            return _store(cache, BackendChoice("llvm", VARIANTS["llvm"], llvm_path, msg), use_cache)
        if requested == "llvm":
            raise RuntimeError(f"render backend 'llvm' unavailable: {msg}")
        notes.append(msg)
    warnings.warn("Mitsuba falls back to the slow scalar backend: " + "; ".join(notes), RuntimeWarning, stacklevel=2)
    return _store(cache, BackendChoice("scalar", VARIANTS["scalar"], None, "; ".join(notes)), use_cache)


def _store(path: Path, choice: BackendChoice, use_cache: bool) -> BackendChoice:
    if use_cache:
        atomic_write_text(path, json.dumps(asdict(choice)))
    return choice


def activate(choice: BackendChoice):
    """Set the Mitsuba variant of `choice` in this process and return the mitsuba module."""
    if choice.llvm_path:
        os.environ["DRJIT_LIBLLVM_PATH"] = choice.llvm_path
    import mitsuba as mi

    if mi.variant() != choice.variant:
        mi.set_variant(choice.variant)
    return mi
