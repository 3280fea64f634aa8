"""Intel Open Image Denoise (OIDN, via `pyoidn`) for rendered HDR views, guided by albedo and normal.

    denoiser = Denoiser("cpu", threads=2)          # "cuda" when Mitsuba renders on cuda
    clean = denoiser(color, albedo, normal)        # (H, W, 3) float32 each -> (H, W, 3) float32

One OIDN device and one "RT" filter live for the denoiser's lifetime (OIDN loads its network
once). The CPU device works on the NumPy arrays in place (shared images); the CUDA device copies
them into device buffers and back. On the CPU a fixed thread count gives bit-identical output
for identical input (checked in tests/envs/test_denoise.py).
"""
from __future__ import annotations

import numpy as np

DEVICES = ("cpu", "cuda")
QUALITIES = ("high", "balanced", "fast")


def _check(device, what: str) -> None:
    """Raise RuntimeError with OIDN's message if the last call on `device` failed."""
    message = device.get_error()
    if message:
        raise RuntimeError(f"OIDN {what} failed: {message}")


def _as_image(name: str, image: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    image = np.ascontiguousarray(image, dtype=np.float32)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape != shape:
        raise ValueError(f"{name} must be (H, W, 3) like the colour image {shape}, got {image.shape}")
    return image


class Denoiser:
    """OIDN's RT filter on one device; `__call__(color, albedo, normal)` returns the denoised colour.

    `color` is linear HDR radiance (>= 0), `albedo` in [0, 1], `normal` in [-1, 1]; the guides are
    optional but go together. `threads` (CPU only, None = OIDN's choice) fixes the thread count.
    """

    def __init__(self, device: str = "cpu", threads: int | None = None, quality: str = "high"):
        import pyoidn

        if device not in DEVICES:
            raise ValueError(f"denoiser device must be one of {DEVICES}, got {device!r}")
        if quality not in QUALITIES:
            raise ValueError(f"denoiser quality must be one of {QUALITIES}, got {quality!r}")
        self.oidn, self.device_name = pyoidn, device
        kind = pyoidn.OIDN_DEVICE_TYPE_CUDA if device == "cuda" else pyoidn.OIDN_DEVICE_TYPE_CPU
        if device == "cuda" and not pyoidn.Device.is_cuda_available(0):
            raise RuntimeError("OIDN has no CUDA device here")
        self.device = pyoidn.Device(kind)
        if device == "cpu":
            self.device.set_bool("setAffinity", False)  # share the cores with Dr.Jit's pool, unpinned
            if threads is not None:
                self.device.set_int("numThreads", int(threads))
        self.device.commit()
        _check(self.device, "device creation")
        self.filter = pyoidn.Filter(self.device, pyoidn.OIDN_FILTER_TYPE_RT)
        self.filter.set_bool("hdr", True)
        self.filter.set_quality({"high": pyoidn.OIDN_QUALITY_HIGH, "balanced": pyoidn.OIDN_QUALITY_BALANCED,
                                 "fast": pyoidn.OIDN_QUALITY_FAST}[quality])
        _check(self.device, "filter creation")
        self._buffers: dict[str, object] = {}

    def __call__(self, color: np.ndarray, albedo: np.ndarray | None = None,
                 normal: np.ndarray | None = None) -> np.ndarray:
        color = np.ascontiguousarray(color, dtype=np.float32)
        if color.ndim != 3 or color.shape[2] != 3:
            raise ValueError(f"color must be (H, W, 3), got {color.shape}")
        if (albedo is None) != (normal is None):
            raise ValueError("give both albedo and normal, or neither")
        images = {"color": color}
        if albedo is not None:
            images["albedo"] = _as_image("albedo", albedo, color.shape)
            images["normal"] = _as_image("normal", normal, color.shape)
        output = np.empty_like(color)
        if self.device_name == "cpu":
            self._bind_shared(images, output)
        else:
            self._bind_device(images, color.shape)
        self.filter.commit()
        _check(self.device, "filter commit")
        self.filter.execute()
        _check(self.device, "denoising")
        if self.device_name == "cuda":
            self._buffers["output"].read(0, output.nbytes, output)
        return output

    def _bind_shared(self, images: dict[str, np.ndarray], output: np.ndarray) -> None:
        fmt = self.oidn.OIDN_FORMAT_FLOAT3
        for name in ("albedo", "normal"):
            if name not in images:
                self.filter.unset_image(name)
        for name, image in images.items():
            self.filter.set_image(name, image, fmt)
        self.filter.set_image("output", output, fmt)

    def _bind_device(self, images: dict[str, np.ndarray], shape: tuple[int, ...]) -> None:
        """Copy the inputs into device buffers (re-made when the size changes) and bind them."""
        fmt, (h, w, _) = self.oidn.OIDN_FORMAT_FLOAT3, shape
        nbytes = h * w * 3 * 4
        for name in ("albedo", "normal"):
            if name not in images:
                self.filter.unset_image(name)
        for name in (*images, "output"):
            buffer = self._buffers.get(name)
            if buffer is None or buffer.size != nbytes:
                if buffer is not None:
                    buffer.release()
                buffer = self._buffers[name] = self.oidn.Buffer(self.device, nbytes)
            if name != "output":
                buffer.write(0, nbytes, images[name])
            self.filter.set_image(name, buffer, fmt, w, h)
        _check(self.device, "device buffers")

    def close(self) -> None:
        """Release the OIDN filter, buffers and device."""
        for buffer in self._buffers.values():
            buffer.release()
        self._buffers.clear()
        self.filter.release()
        self.device.release()
