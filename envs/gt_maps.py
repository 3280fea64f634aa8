"""Exact ground truth by ray casting the straight (unrefracted) camera rays (paper §III-B; docs/design.md §nocs).

Per view: the instance mask (first hit), the z-depth of the first surface, and for each object
the front and back NOCS maps — the NOCS of the nearest and of the farthest intersection of the
pixel's ray with that object's model, over the pixels where the object is the first hit. Also
per object: whether a mug's handle is hit (front or back) by a ray through its mask, and the
visible fraction (first-hit pixels over the pixels whose ray meets the object at all).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.camera import Intrinsics, pixel_rays, pixel_rays_at, project
from envs.mitsuba_scene import MitsubaScene
from envs.scene import PlacedObject

OTHER, MISS = -2, -1
STEP = 2e-5
"""Distance (m) a continued ray starts past the surface it passed through."""


@dataclass
class ObjectTruth:
    """Per-object ground truth of one view."""

    pixels: int
    """First-hit (modal) pixel count."""
    amodal_pixels: int
    """Pixels whose ray meets the object at all (occluders ignored), inside the image."""
    handle_visible: bool

    @property
    def visible_fraction(self) -> float:
        return self.pixels / self.amodal_pixels if self.amodal_pixels else 0.0


@dataclass
class ViewTruth:
    """Ground-truth maps of one view (H, W)."""

    instance_mask: np.ndarray
    """uint8: 0 none, k + 1 = object k is the first surface hit."""
    depth: np.ndarray
    """float32 z-depth (m) of the first surface hit, glass included; 0 where nothing is hit."""
    background_depth: np.ndarray
    """float32 z-depth of the first non-object surface (what a sensor sees through glass); 0 if none."""
    front_nocs: np.ndarray
    """float32 (H, W, 3) NOCS of the nearest intersection with the mask's object; 0 elsewhere."""
    back_nocs: np.ndarray
    """float32 (H, W, 3) NOCS of the farthest intersection with the mask's object; 0 elsewhere."""
    objects: list[ObjectTruth]


PAD_UP_TO = 1 << 17
"""Ray batches up to this size are padded to the next power of two (`padded_size`)."""


def padded_size(n: int) -> int:
    """The batch size `RayCaster.cast` traces n rays in: the next power of two up to PAD_UP_TO,
    else n itself (a full image's rays are one fixed size per camera)."""
    return 1 << (n - 1).bit_length() if 0 < n <= PAD_UP_TO else n


class RayCaster:
    """Casts rays against a loaded `MitsubaScene` and labels what they hit."""

    def __init__(self, scene: MitsubaScene):
        self.scene = scene
        self.mi = scene.mi
        slot_of = {f"obj{k}": k for k in range(scene.config.max_objects)}
        self._scenes = {name: getattr(scene, attr) for name, attr in
                        (("render", "scene"), ("objects", "object_scene"), ("environment", "environment_scene"))}
        self._slot_lookup = {name: np.array([slot_of.get(shape.id(), OTHER) for shape in s.shapes()], np.int64)
                             for name, s in self._scenes.items()}

    def cast(self, origins: np.ndarray, dirs: np.ndarray, geometry: str = "render"):
        """First hits of rays (N, 3), (N, 3) (unit directions) in one of the scene's geometries.

        `geometry`: "render" (everything), "objects" (object meshes only) or "environment"
        (table and backdrop only). Returns shape index (N,) (object slot k, OTHER for any other
        surface, MISS), distance t (N,) (inf on a miss), hit points (N, 3) and face indices (N,).
        """
        mi, dr = self.mi, self.scene.dr
        if len(dirs) == 0:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int64)
        o = np.broadcast_to(origins, dirs.shape)
        if self.scene.backend.name == "scalar":
            return self._cast_scalar(o, dirs, geometry)
        n, size = len(dirs), padded_size(len(dirs))
        # Extra copies of the first ray fill the batch to a size seen before: Dr.Jit compiles a
        # kernel per batch size, and each ray's hit does not depend on the others in the batch.
        o_pad = np.concatenate([o, np.broadcast_to(o[:1], (size - n, 3))]) if size > n else o
        d_pad = np.concatenate([dirs, np.broadcast_to(dirs[:1], (size - n, 3))]) if size > n else dirs
        ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o_pad.T, np.float32)),
                       mi.Vector3f(np.ascontiguousarray(d_pad.T, np.float32)))
        hit = self._scenes[geometry].ray_intersect_preliminary(ray, coherent=False)
        dr.eval(hit.t, hit.prim_index, hit.shape_index)
        t = np.asarray(hit.t, np.float64)[:n]
        valid = np.isfinite(t)
        shape_index = np.asarray(hit.shape_index, np.int64)[:n]
        index = np.full(len(t), MISS, np.int64)
        index[valid] = self._slot_lookup[geometry][shape_index[valid]]
        t = np.where(valid, t, np.inf)
        points = o + dirs * np.where(valid, t, 0.0)[:, None]
        return index, t, points, np.asarray(hit.prim_index, np.int64)[:n]

    def _cast_scalar(self, origins: np.ndarray, dirs: np.ndarray, geometry: str):
        """`cast` for the scalar backend: one ray at a time (slow; the vectorised backends batch)."""
        mi = self.mi
        scene = self._scenes[geometry]
        slot_of = {shape.id(): slot for shape, slot in zip(scene.shapes(), self._slot_lookup[geometry])}
        n = len(dirs)
        index, t, prim = np.full(n, MISS, np.int64), np.full(n, np.inf), np.zeros(n, np.int64)
        for i in range(n):
            hit = scene.ray_intersect_preliminary(mi.Ray3f(mi.Point3f(*origins[i]), mi.Vector3f(*dirs[i])))
            if hit.is_valid():
                index[i], t[i], prim[i] = slot_of[hit.shape.id()], float(hit.t), int(hit.prim_index)
        points = origins + dirs * np.where(np.isfinite(t), t, 0.0)[:, None]
        return index, t, points, prim

    def cast_until(self, origins: np.ndarray, dirs: np.ndarray, accept, max_hops: int = 32,
                   geometry: str = "objects"):
        """Follow rays through surfaces of `geometry` until `accept(shape_index)` holds or they miss.

        Returns (accepted shape index or MISS (N,), distance from the original origin (N,),
        points (N, 3), prim (N,)).
        """
        return self.follow(origins, dirs, lambda index, _rays: accept(index), max_hops, geometry)

    def cast_to_targets(self, origins: np.ndarray, dirs: np.ndarray, targets: np.ndarray, max_hops: int = 32,
                        geometry: str = "objects"):
        """`cast_until` where ray i is accepted on meeting object slot `targets[i]` (targets (N,))."""
        return self.follow(origins, dirs, lambda index, rays: index == targets[rays], max_hops, geometry)

    def slots_met(self, origins: np.ndarray, dirs: np.ndarray, max_hops: int = 32,
                  geometry: str = "objects") -> np.ndarray:
        """(N, max_objects) bool: the object slots ray i meets among its first `max_hops`
        surfaces of `geometry`, each ray followed through every surface as `cast_until` does."""
        met = np.zeros((len(dirs), self.scene.config.max_objects), bool)

        def record(index: np.ndarray, rays: np.ndarray) -> np.ndarray:
            hit = index >= 0
            met[rays[hit], index[hit]] = True
            return np.zeros(len(index), bool)

        self.follow(origins, dirs, record, max_hops, geometry)
        return met

    def follow(self, origins: np.ndarray, dirs: np.ndarray, accept, max_hops: int = 32,
               geometry: str = "objects"):
        """`cast_until` with `accept(shape_index (M,), ray ids (M,))` for the M rays still going;
        the same returns."""
        n = len(dirs)
        origins = np.array(np.broadcast_to(origins, dirs.shape), np.float64)
        found = np.full(n, MISS, np.int64)
        dist = np.full(n, np.inf)
        points = np.zeros((n, 3))
        prims = np.zeros(n, np.int64)
        travelled = np.zeros(n)
        active = np.arange(n)
        for _ in range(max_hops):
            if len(active) == 0:
                break
            index, t, p, prim = self.cast(origins[active], dirs[active], geometry)
            hit = index != MISS
            ok = hit & accept(index, active)
            sel = active[ok]
            found[sel], dist[sel], points[sel], prims[sel] = index[ok], travelled[active][ok] + t[ok], p[ok], prim[ok]
            go = hit & ~ok
            nxt = active[go]
            travelled[nxt] += t[go] + STEP
            origins[nxt] = p[go] + STEP * dirs[nxt]
            active = nxt
        return found, dist, points, prims


@dataclass
class PixelTruth:
    """Ground truth at N arbitrary pixel positions of one view."""

    index: np.ndarray
    """(N,) int: object slot k of the first surface hit, OTHER, or MISS."""
    depth: np.ndarray
    """(N,) float32 z-depth of the first surface (0 = none)."""
    front: np.ndarray
    """(N, 3) float32 front NOCS (0 unless an object is the first hit)."""
    back: np.ndarray
    """(N, 3) float32 back NOCS of the first-hit object."""
    handle_hit: np.ndarray
    """(N,) bool: the first-hit object's handle is its nearest or farthest intersection."""
    z_per_t: np.ndarray
    t: np.ndarray


def truth_at_pixels(caster: RayCaster, objects: tuple[PlacedObject, ...], K: np.ndarray,
                    T_world_camera: np.ndarray, uv: np.ndarray, with_back: bool = True) -> PixelTruth:
    """Instance, depth and front/back NOCS along the straight rays through pixel positions `uv`.

    Without `with_back` the back NOCS stay 0 and handle hits count front hits only (faster).
    """
    eye, dirs, z_per_t = pixel_rays_at(K, T_world_camera, np.asarray(uv, np.float64))
    return _truth_along_rays(caster, objects, eye, dirs, z_per_t, with_back)


def _truth_along_rays(caster: RayCaster, objects: tuple[PlacedObject, ...], eye: np.ndarray, dirs: np.ndarray,
                      z_per_t: np.ndarray, with_back: bool) -> PixelTruth:
    """`truth_at_pixels` for rays from `eye` along unit `dirs` (N, 3) with their z_per_t (N,)."""
    index, t, points, prims = caster.cast(eye, dirs)
    n = len(dirs)
    depth = np.where(np.isfinite(t), t * z_per_t, 0.0).astype(np.float32)
    front = np.zeros((n, 3), np.float32)
    back = np.zeros((n, 3), np.float32)
    handle_hit = np.zeros(n, bool)
    to_nocs, handles, pixels = [], [], []
    for k, obj in enumerate(objects):
        pix = np.where(index == k)[0]
        T_obj_world = np.linalg.inv(obj.T_world_object)
        to_nocs.append(lambda p, T=T_obj_world, a=obj.asset: a.to_nocs(p @ T[:3, :3].T + T[:3, 3]))
        handles.append(obj.asset.part_labels.astype(bool))
        pixels.append(pix)
        if len(pix):
            front[pix] = to_nocs[k](points[pix])
            handle_hit[pix] = handles[k][prims[pix]]
    if with_back and any(len(pix) for pix in pixels):
        # Each pixel's ray is followed back from beyond its object until it meets that object.
        order = np.concatenate(pixels)
        targets = np.concatenate([np.full(len(pix), k, np.int64) for k, pix in enumerate(pixels)])
        scale = np.concatenate([np.full(len(pix), obj.asset.nocs_scale) for pix, obj in zip(pixels, objects)])
        start = eye + dirs[order] * (t[order] + scale + 0.01)[:, None]
        found, _, p_back, prim_back = caster.cast_to_targets(start, -dirs[order], targets)
        at = 0
        for k, pix in enumerate(pixels):
            ok = found[at:at + len(pix)] == k
            back[pix[ok]] = to_nocs[k](p_back[at:at + len(pix)][ok])
            handle_hit[pix] |= ok & handles[k][prim_back[at:at + len(pix)]]
            at += len(pix)
    return PixelTruth(index, depth, front, back, handle_hit, z_per_t, t)


def view_truth(caster: RayCaster, objects: tuple[PlacedObject, ...], intrinsics: Intrinsics,
               T_world_camera: np.ndarray, with_back: bool = True) -> ViewTruth:
    """All ground-truth maps of one view of the loaded scene (back NOCS only `with_back`)."""
    w, h = intrinsics.width, intrinsics.height
    eye, dirs, z_per_t = pixel_rays(intrinsics, T_world_camera)
    truth = _truth_along_rays(caster, objects, eye, dirs, z_per_t, with_back)
    mask = np.where(truth.index >= 0, truth.index + 1, 0).astype(np.uint8)
    bg_index, bg_t, _, _ = caster.cast(eye, dirs, "environment")
    bg = np.where(bg_index != MISS, bg_t * z_per_t, 0.0).astype(np.float32)
    amodal = _amodal_pixels(caster, objects, intrinsics, T_world_camera, eye, dirs)
    truths = [ObjectTruth(int((truth.index == k).sum()), amodal[k], bool(truth.handle_hit[truth.index == k].any()))
              for k in range(len(objects))]
    return ViewTruth(mask.reshape(h, w), truth.depth.reshape(h, w), bg.reshape(h, w),
                     truth.front.reshape(h, w, 3), truth.back.reshape(h, w, 3), truths)


def box_pixels(obj: PlacedObject, intrinsics: Intrinsics, T_world_camera: np.ndarray,
                T_camera_world: np.ndarray) -> np.ndarray:
    """Flat indices of the image pixels inside the projection of the object's bounding box
    (none when a box corner lies behind the camera, or the box is off the image)."""
    ext = obj.asset.extents
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * ext / 2
    world = corners @ obj.T_world_object[:3, :3].T + obj.T_world_object[:3, 3]
    if np.any((world - T_world_camera[:3, 3]) @ T_world_camera[:3, 2] <= 0):
        return np.zeros(0, np.int64)
    uv = project(intrinsics.K, T_camera_world, world)
    u0, v0 = np.floor(uv.min(0)).astype(int)
    u1, v1 = np.ceil(uv.max(0)).astype(int)
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, intrinsics.width - 1), min(v1, intrinsics.height - 1)
    if u1 < u0 or v1 < v0:
        return np.zeros(0, np.int64)
    vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
    return (vv * intrinsics.width + uu).ravel()


def _amodal_pixels(caster: RayCaster, objects: tuple[PlacedObject, ...], intrinsics: Intrinsics,
                   T_world_camera: np.ndarray, eye: np.ndarray, dirs: np.ndarray) -> list[int]:
    """Per object, the pixels (inside the image and its box's projection) whose ray meets it,
    occluders ignored. The rays of all boxes are followed together through the object geometry."""
    T_camera_world = np.linalg.inv(T_world_camera)
    boxes = [box_pixels(obj, intrinsics, T_world_camera, T_camera_world) for obj in objects]
    if not any(len(b) for b in boxes):
        return [0] * len(objects)
    rays = np.unique(np.concatenate(boxes))
    met = caster.slots_met(eye, dirs[rays])
    return [int(met[np.searchsorted(rays, box), k].sum()) if len(box) else 0 for k, box in enumerate(boxes)]
