"""A hand-made one-frame TOD dataset in the published layout (KeyPose's README and data.proto),
written without the project's exporter: a mug seen by a 64x48 stereo camera.

The mug's object file is in TOD's convention (z up, handle along +y, keypoints kp.000 top,
kp.001 bottom, kp.002 handle); its pose in the left camera is `POSE`.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenEXR

W, H = 64, 48
FX, FY, CX, CY, BASELINE = 60.0, 60.0, 31.5, 23.5, 0.12
RADIUS, HEIGHT, HANDLE = 0.035, 0.08, 0.055
"""Body radius, body height and the handle keypoint's distance from the axis (m)."""
KEYPOINTS_MESH = np.array([[0.0, 0.0, HEIGHT], [0.0, 0.0, 0.0], [0.0, HANDLE, 0.06]])


def _rotation(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


R_CAM_MESH = _rotation([1.0, 0.3, -0.2], 2.1)
T_CAM_MESH = np.array([0.01, -0.02, 0.6])
CAM_T_WORLD = np.eye(4)
CAM_T_WORLD[:3, :3], CAM_T_WORLD[:3, 3] = _rotation([0.2, 1.0, 0.1], 0.7), [0.1, 0.2, 0.9]


def mesh_vertices() -> np.ndarray:
    """A cylinder (radius RADIUS, z in [0, HEIGHT]) and a handle out to y = HANDLE + 0.005."""
    angles = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    ring = np.stack([RADIUS * np.cos(angles), RADIUS * np.sin(angles)], axis=1)
    body = np.concatenate([np.column_stack([ring, np.full(36, z)]) for z in (0.0, HEIGHT / 2, HEIGHT)])
    handle = np.array([[0.0, RADIUS + t * (HANDLE + 0.005 - RADIUS), 0.02 + 0.04 * t] for t in np.linspace(0, 1, 9)])
    return np.concatenate([body, handle])


def object_file_text(vertices: np.ndarray = None, keypoints: np.ndarray = KEYPOINTS_MESH) -> str:
    vertices = mesh_vertices() if vertices is None else vertices
    cube = 0.0005 * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    lines = []
    for i, kp in enumerate(keypoints):
        lines.append(f"o kp.{i:03d}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in kp + cube]
    lines.append("o mesh")
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    return "\n".join(lines) + "\n"


def camera_block(indent: str = "") -> str:
    return (f"{indent}camera {{\n{indent}  fx: {FX}\n{indent}  fy: {FY}\n{indent}  cx: {CX}\n{indent}  cy: {CY}\n"
            f"{indent}  baseline: {BASELINE}\n{indent}  resx: {float(W)}\n{indent}  resy: {float(H)}\n{indent}}}\n")


def keypoints_camera() -> np.ndarray:
    """The object file's keypoints (cube means) in the left camera frame."""
    return KEYPOINTS_MESH @ R_CAM_MESH.T + T_CAM_MESH


def target_text() -> str:
    lines = ["kp_target {", "  transform {"] + [f"    element: {e:.8f}" for e in CAM_T_WORLD.reshape(-1)] + ["  }"]
    text = "\n".join(lines) + "\n" + camera_block("  ")
    for x, y, z in keypoints_camera():
        u, v = FX * x / z + CX, FY * y / z + CY
        text += f"  keypoints {{\n    u: {u:.8f}\n    v: {v:.8f}\n    x: {u / W:.8f}\n    y: {v / H:.8f}\n" \
                f"    z: {z:.8f}\n    visible: 1.0\n  }}\n"
    return text + "}\n"


def write_depth(path: Path, depth: np.ndarray, channel: str = "D") -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {channel: depth.astype(np.float32)}) as exr:
        exr.write(str(path))


MASK_BOX = (20, 12, 40, 36)
"""Left mask: columns 20..39, rows 12..35."""
OPAQUE_DEPTH = 0.6
"""The opaque twin's depth (m) everywhere: disparity FX * BASELINE / 0.6 = 12 px."""


def write_frame(root: Path, obj: str = "mug_0", sequence: str = "texture_1_pose_2", frame: str = "000003") -> Path:
    """One frame of `obj` with data_params.pbtxt; returns the sequence folder."""
    folder = root / obj / sequence
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "data_params.pbtxt").write_text(f"resx: {W}\nresy: {H}\nnum_kp: 3\n" + camera_block())
    rng = np.random.default_rng(0)
    for view in "LR":
        cv2.imwrite(str(folder / f"{frame}_{view}.png"), rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
        (folder / f"{frame}_{view}.pbtxt").write_text(target_text())
    mask = np.zeros((H, W), np.uint8)
    c0, r0, c1, r1 = MASK_BOX
    mask[r0:r1, c0:c1] = 255
    cv2.imwrite(str(folder / f"{frame}_mask.png"), mask)
    cv2.imwrite(str(folder / f"{frame}_border.png"), np.zeros((H, W), np.uint8))
    depth = np.full((H, W), 0.7, np.float32)
    depth[r0:r1, c0:c1] = 0.0  # the sensor misses the glass
    write_depth(folder / f"{frame}_Dt.exr", depth)
    write_depth(folder / f"{frame}_Do.exr", np.full((H, W), OPAQUE_DEPTH, np.float32))
    objects = root.parent / "objects"
    objects.mkdir(parents=True, exist_ok=True)
    (objects / f"{obj}.obj").write_text(object_file_text())
    return folder
