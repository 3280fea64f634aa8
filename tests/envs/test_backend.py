import os
import shutil

import pytest

from envs.backend import find_libllvm, llvm_version, select_backend

HAS_GPU = shutil.which("nvidia-smi") is not None


def test_llvm_version_from_file_names():
    assert llvm_version("/usr/lib/x86_64-linux-gnu/libLLVM-19.so") == 19
    assert llvm_version("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1") == 19
    assert llvm_version("/usr/lib/llvm-15/lib/libLLVM-15.so.1") == 15
    assert llvm_version("/usr/lib/libfoo.so") is None


def test_no_libllvm_falls_back_to_scalar(tmp_path):
    if HAS_GPU:
        pytest.skip("a working GPU takes precedence over the LLVM fallback")
    with pytest.warns(RuntimeWarning, match="scalar"):
        choice = select_backend("auto", llvm_search_dirs=(str(tmp_path),), use_cache=False)
    assert choice.name == "scalar" and choice.variant == "scalar_rgb"
    assert "no libLLVM >= 17" in choice.reason


def test_llvm_15_alone_is_refused(tmp_path):
    real = find_libllvm()[1]
    fifteen = [p for p in real if llvm_version(p) == 15]
    target = fifteen[0] if fifteen else __file__  # any file: only the name is read
    os.symlink(target, tmp_path / "libLLVM-15.so")
    assert find_libllvm((str(tmp_path),)) == (None, [str(tmp_path / "libLLVM-15.so")])
    with pytest.raises(RuntimeError, match="too old"):
        select_backend("llvm", llvm_search_dirs=(str(tmp_path),), use_cache=False)


def test_explicit_cuda_without_a_gpu_raises():
    if HAS_GPU:
        pytest.skip("this machine has a GPU")
    with pytest.raises(RuntimeError, match="cuda"):
        select_backend("cuda", use_cache=False)


def test_auto_takes_llvm_when_a_new_libllvm_exists():
    path, _ = find_libllvm()
    if path is None or HAS_GPU:
        pytest.skip("needs libLLVM >= 17 and no GPU")
    choice = select_backend("auto", use_cache=False)
    assert choice.name == "llvm" and choice.llvm_path == path


def test_scalar_on_request_and_unknown_names():
    assert select_backend("scalar").variant == "scalar_rgb"
    with pytest.raises(ValueError, match="unknown render backend"):
        select_backend("vulkan")


def test_environment_variable_overrides(monkeypatch):
    monkeypatch.setenv("TGRASP_RENDER_BACKEND", "scalar")
    assert select_backend().name == "scalar"
