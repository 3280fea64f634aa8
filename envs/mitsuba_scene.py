"""A persistent Mitsuba scene with a fixed structure, re-posed per scene through parameters.

The scene holds a table, a backdrop wall, an environment map, `max_lights` area lights, an IR dot
projector and `max_objects` glass mesh slots; a new `SceneSpec` only changes parameter values
(mesh buffers, textures, transforms, radiances) so Mitsuba reuses its compiled kernels. Unused
object slots hold a tiny triangle far below the table, unused lights are black.

Two geometry-only twins serve exact ground truth: `object_scene` holds just the object meshes
and `environment_scene` just the table and backdrop, so rays can meet an object's surfaces
without a coplanar table face (an object resting on it) hiding one of them, and vice versa.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.backend import BackendChoice, activate, select_backend
from envs.camera import CV_TO_MITSUBA, StereoRig
from envs.denoise import QUALITIES as DENOISE_QUALITIES
from envs import kernel_inputs
from envs.guides import GUIDE_INTEGRATOR, register as register_guides
from envs.scene import GlassMaterial, SceneSpec
from envs.textures import TextureSpec, dot_pattern, make_texture, srgb_to_linear

HIDDEN_Z = -50.0
SAMPLERS = ("independent", "stratified", "multijitter", "ldsampler")
"""Mitsuba samplers a RenderConfig may name."""
GUIDE_SPP = 4
"""Samples per pixel of the denoiser's albedo and normal guides (anti-aliased edges)."""
DENOISE_GUIDES = ("none", "first_hit", "through_glass")
"""What OIDN is fed beside the colour: nothing, Mitsuba's `aov` albedo and normal at the first
hit (albedo 0 on glass), or `envs.guides`' albedo at the end of the specular chain."""


@dataclass(frozen=True)
class RenderConfig:
    """Structure and quality of the Mitsuba scene (fixed for the scene's lifetime)."""

    width: int = 640
    height: int = 480
    spp: int = 4
    """Samples per pixel for the RGB views. 4 + OIDN: glass pixels ~6 dB cleaner than 16 spp
    raw in about a third to a half of its time (results/render_quality.json); above 4 spp the
    denoised glass PSNR rises only slowly (8 spp: +0.7 dB for ~1.5x the time; docs/decisions.md)."""
    ir_spp: int = 4
    """Samples per pixel for the IR views. 4 halves the IR time of 8 and the sensor still fails on
    glass (results/sensor_study.json: glass 57.4 % missing / 94.3 % wrong, opaque twin 5.3 / 4.8 %;
    docs/decisions.md)."""
    ir_scale: int = 1
    """The IR pair is rendered and matched at the image size divided by this (width and height
    must divide), and the depth is enlarged back (nearest) to the image size; 1 = full size.
    2 costs a quarter of the IR time but the sensor then fails otherwise: on the first 9
    sensor-study scenes glass pixels lack a reading 31 % of the time (59 % at 1) and table
    readings are off by > 1 cm 19 % of the time (6 %)."""
    denoise: bool = True
    """Denoise the RGB views with Intel Open Image Denoise (IR views stay raw)."""
    denoise_quality: str = "high"
    """OIDN's filter quality, one of DENOISE_QUALITIES. On the CPU "balanced" gives "high"'s
    pixels; "fast" takes about half the time, and on the quality bench's three 320x240 scenes
    its glass PSNR is 0.09 dB below "high"'s, its images 36-41 dB from "high"'s (the shipped
    checkpoints saw "high")."""
    denoise_guides: str = "none"
    """Auxiliary images fed to the denoiser, one of DENOISE_GUIDES. "none" measured best on glass
    pixels and cheapest (results/render_quality.json): first-hit guides have albedo 0 on glass,
    and through-glass guides gain 0.3 dB on the whole image for ~40 % of a 4-spp render."""
    sampler: str = "independent"
    """Mitsuba sampler of every view: one of SAMPLERS ("stratified"/"multijitter" round spp up
    to a square, "ldsampler" to a power of two)."""
    sample_dark_lights: bool = False
    """Give unused (radiance 0) area lights emitter-sampling weight 1, as the rendering of the
    16-spp checkpoints did; off, they get no samples. Only for comparisons with that noise."""
    max_depth: int = 16
    """Path length limit; thick glass needs many interfaces."""
    max_objects: int = 8
    max_lights: int = 2
    texture_size: int = 512
    envmap_size: tuple[int, int] = (512, 256)
    rough_glass: bool = False
    """Use rough dielectric glass (per-object alpha from the material)."""
    opaque: bool = False
    """Render the objects as grey diffuse solids instead of glass (the "opaque twin")."""
    opaque_albedo: float = 0.5
    projector_power: float = 6.0
    """Irradiance scale of the IR dot projector."""
    ir_ambient: float = 0.04
    """Fraction of the visible lighting that reaches the IR cameras."""
    pattern_seed: int = 0
    """Seed of the projector's dot pattern (fixed per device, like a real projector)."""

    def __post_init__(self) -> None:
        for name in ("width", "height", "spp", "ir_spp", "ir_scale", "max_depth", "max_objects", "texture_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        lights = self.max_lights
        if isinstance(lights, bool) or not isinstance(lights, (int, np.integer)) or lights < 0:
            raise ValueError(f"max_lights must be an integer >= 0, got {self.max_lights!r}")
        for name in ("denoise", "sample_dark_lights", "rough_glass", "opaque"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool (True or False), got {getattr(self, name)!r}")
        if self.sampler not in SAMPLERS:
            raise ValueError(f"sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.denoise_guides not in DENOISE_GUIDES:
            raise ValueError(f"denoise_guides must be one of {DENOISE_GUIDES}, got {self.denoise_guides!r}")
        if self.denoise_quality not in DENOISE_QUALITIES:
            raise ValueError(f"denoise_quality must be one of {DENOISE_QUALITIES}, got {self.denoise_quality!r}")
        if self.width % self.ir_scale or self.height % self.ir_scale:
            raise ValueError(f"ir_scale {self.ir_scale} must divide the image size {self.width}x{self.height}")

    @property
    def ir_size(self) -> tuple[int, int]:
        """(width, height) of the IR images."""
        return self.width // self.ir_scale, self.height // self.ir_scale


def assign(params, key: str, value) -> None:
    """`params[key] = value`, also for buffers that change size under the scalar variant (whose
    no-op check compares old and new buffers element-wise and fails on a size change)."""
    try:
        params[key] = value
    except RuntimeError as err:
        if "incompatible input sizes" not in str(err):
            raise
        cur, value_type, node, _ = params.properties[key]
        params.set_dirty(key)
        if value_type is None:
            params.set_property(cur, value)
        else:
            params.set_property(cur, value_type, value)


def _load_scene(mi, description: dict):
    """`mi.load_dict` with every child built first, one by one, in the dict's order.

    Loading children inside the scene description orders the scene's shapes (and so its
    emitters) by when each finished loading, which changes which light a given random number
    picks, hence the noise pattern, from one run to the next. Built children keep their order.
    """
    children = {k: mi.load_dict(v, parallel=False) if isinstance(v, dict) else v
                for k, v in description.items() if k != "type"}
    return mi.load_dict({"type": "scene", **children}, parallel=False)


def _normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (V, 3)."""
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    # Each vertex sums its faces' normals in the order corner 0 of every face, then corner 1, then 2.
    corners = faces.T.ravel()
    n = np.stack([np.bincount(corners, np.tile(face_n[:, c], 3), len(vertices)) for c in range(3)], 1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def _rectangle_to_world(centre, x_axis, y_axis, half_x: float, half_y: float) -> np.ndarray:
    """(4, 4) transform placing Mitsuba's [-1,1]^2 rectangle (normal +z) in the world."""
    x, y = np.asarray(x_axis, float), np.asarray(y_axis, float)
    x, y = x / np.linalg.norm(x), y / np.linalg.norm(y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x * half_x, y * half_y, np.cross(x, y), centre
    return T


class MitsubaScene:
    """The scene and its parameter handles; `load(spec)` re-poses it, `render(view, ...)` renders."""

    def __init__(self, config: RenderConfig = RenderConfig(), backend: BackendChoice | str | None = None):
        self.config = config
        self.backend = backend if isinstance(backend, BackendChoice) else select_backend(backend)
        self.mi = activate(self.backend)
        import drjit

        self.dr = drjit
        # Every per-scene value a kernel input (IORs, the table's UV scale, poses): one kernel for all.
        self._kernel_inputs = self.backend.name != "scalar"
        if self._kernel_inputs:
            kernel_inputs.register(self.mi)
        self._build()
        self.spec: SceneSpec | None = None

    # -- construction -----------------------------------------------------------------
    def _bitmap(self, image: np.ndarray):
        return self.mi.Bitmap(np.ascontiguousarray(image, dtype=np.float32))

    def _object_bsdf(self):
        c = self.config
        if c.opaque:
            return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [c.opaque_albedo] * 3}}
        tint = {"type": "rgb", "value": [1.0, 1.0, 1.0]}
        if c.rough_glass:
            return {"type": "roughdielectric", "int_ior": 1.5, "specular_transmittance": tint, "alpha": 0.01}
        if self._kernel_inputs:
            return {"type": kernel_inputs.DIELECTRIC, "eta": 1.5, "specular_transmittance": tint}
        return {"type": "dielectric", "int_ior": 1.5, "specular_transmittance": tint}

    def _table_reflectance(self, texture: dict) -> dict:
        """The table's texture; its UV scale a kernel input where there are kernels."""
        if self._kernel_inputs:
            return {"type": kernel_inputs.UV_SCALED, "scale": 1.0, "texture": texture}
        return texture

    def _sensor_description(self, width: int, height: int, spp: int) -> dict:
        return {"type": "perspective", "fov_axis": "x", "fov": 60.0, "near_clip": 0.01, "far_clip": 100.0,
                "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"},
                         "pixel_format": "rgb"},
                "sampler": {"type": self.config.sampler, "sample_count": spp}}

    def _build(self) -> None:
        mi, c = self.mi, self.config
        tex = np.full((c.texture_size, c.texture_size, 3), 0.5, np.float32)
        env_w, env_h = c.envmap_size
        d = {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": c.max_depth},
            "sensor": self._sensor_description(c.width, c.height, c.spp),
            **({"ir_sensor": self._sensor_description(*c.ir_size, c.ir_spp)} if c.ir_scale > 1 else {}),
            "table": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([1.5, 1.5, 1.0]),
                      "bsdf": {"type": "diffuse", "reflectance": self._table_reflectance(
                          {"type": "bitmap", "bitmap": self._bitmap(tex)})}},
            "backdrop": {"type": "rectangle",
                         "bsdf": {"type": "diffuse", "reflectance": {"type": "bitmap", "bitmap": self._bitmap(tex)}}},
            "envmap": {"type": "envmap", "bitmap": self._bitmap(np.full((env_h, env_w, 3), 0.5, np.float32))},
            "projector": {"type": "projector", "scale": 0.0, "fov": 70.0,
                          "irradiance": {"type": "bitmap", "raw": True,
                                         "bitmap": self._bitmap(np.repeat(dot_pattern(c.pattern_seed)[..., None], 3, 2))}},
        }
        for k in range(c.max_lights):
            d[f"light{k}"] = {"type": "rectangle", "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [0.0] * 3}}}
        self._meshes = []
        for k in range(c.max_objects):
            props = mi.Properties()
            props["bsdf"] = mi.load_dict(self._object_bsdf(), parallel=False)
            mesh = mi.Mesh(f"obj{k}", 3, 1, has_vertex_normals=True, props=props)
            d[f"obj{k}"] = mesh
            self._meshes.append(mesh)
        self.scene = _load_scene(mi, d)
        self.params = mi.traverse(self.scene)
        self._sensors = {"sensor": self.scene.sensors()[0]}
        if c.ir_scale > 1:
            self._sensors["ir_sensor"] = next(s for s in self.scene.sensors() if s.id() == "ir_sensor")
        self._guide_integrators: dict = {}
        self.object_scene = _load_scene(mi, {"type": "scene", **{f"obj{k}": mi.Mesh(f"obj{k}", 3, 1)
                                                                  for k in range(c.max_objects)}})
        self.object_params = mi.traverse(self.object_scene)
        self.environment_scene = _load_scene(mi, {"type": "scene", "table": d["table"] | {"bsdf": {"type": "diffuse"}},
                                                  "backdrop": {"type": "rectangle"}})
        self.environment_params = mi.traverse(self.environment_scene)
        for k in range(c.max_objects):
            self._set_mesh(k, None)
        self.params.update()
        self.object_params.update()

    # -- per-scene parameters -----------------------------------------------------------
    def _set_mesh(self, k: int, vertices_faces: tuple[np.ndarray, np.ndarray] | None) -> None:
        p = self.params
        if vertices_faces is None:
            v = np.array([[0, 0, HIDDEN_Z], [1e-4, 0, HIDDEN_Z], [0, 1e-4, HIDDEN_Z]], np.float64)
            f = np.array([[0, 1, 2]], np.int64)
        else:
            v, f = vertices_faces
        buffer = lambda key, a: type(p[key])(np.ascontiguousarray(a).ravel())  # noqa: E731 (variant's array type)
        positions = buffer(f"obj{k}.vertex_positions", v.astype(np.float32))
        faces = buffer(f"obj{k}.faces", f.astype(np.uint32))
        assign(p, f"obj{k}.vertex_positions", positions)
        assign(p, f"obj{k}.vertex_normals", buffer(f"obj{k}.vertex_normals", _normals(v, f).astype(np.float32)))
        assign(p, f"obj{k}.faces", faces)
        assign(self.object_params, f"obj{k}.vertex_positions", positions)
        assign(self.object_params, f"obj{k}.faces", faces)

    def _set_material(self, k: int, material: GlassMaterial) -> None:
        if self.config.opaque:
            return
        p = self.params
        p[f"obj{k}.bsdf.eta"] = self._uniform(material.ior)
        p[f"obj{k}.bsdf.specular_transmittance.value"] = self.mi.Color3f(*material.tint)
        if self.config.rough_glass:
            p[f"obj{k}.bsdf.alpha.value"] = float(max(material.roughness, 1e-3))

    def _set_texture(self, key: str, spec: TextureSpec, shape: tuple[int, int]) -> None:
        img = make_texture(spec, shape[0])
        if shape[0] != shape[1]:
            import cv2
            img = cv2.resize(img, shape, interpolation=cv2.INTER_AREA)
        img = srgb_to_linear(img)
        if key == "envmap.data":  # the envmap stores its bitmap with one wrapped column each side
            img = np.concatenate([img[:, -1:], img, img[:, :1]], axis=1)
        assign(self.params, key, self.mi.TensorXf(np.ascontiguousarray(img)))

    def load(self, spec: SceneSpec) -> None:
        """Re-pose the scene for `spec` (objects, textures, lights, backdrop)."""
        c, p, mi = self.config, self.params, self.mi
        if len(spec.objects) > c.max_objects:
            raise ValueError(f"scene has {len(spec.objects)} objects; the renderer holds at most {c.max_objects}")
        if len(spec.environment.lights) > c.max_lights:
            raise ValueError(f"scene has {len(spec.environment.lights)} lights; at most {c.max_lights}")
        for k in range(c.max_objects):
            if k < len(spec.objects):
                obj = spec.objects[k]
                self._set_mesh(k, (obj.world_vertices(), obj.asset.faces))
                self._set_material(k, obj.material)
            else:
                self._set_mesh(k, None)
        env = spec.environment
        uv_scale = 1.5 * env.table_uv_scale
        if self._kernel_inputs:
            self._set_texture("table.bsdf.reflectance.texture.data", env.table, (c.texture_size, c.texture_size))
            p["table.bsdf.reflectance.scale"] = self._uniform(uv_scale)
        else:
            self._set_texture("table.bsdf.reflectance.data", env.table, (c.texture_size, c.texture_size))
            p["table.bsdf.reflectance.to_uv"] = mi.ScalarTransform3f().scale([uv_scale] * 2)
        self._set_texture("backdrop.bsdf.reflectance.data", env.backdrop, (c.texture_size, c.texture_size))
        self._set_texture("envmap.data", env.envmap, c.envmap_size)
        p["envmap.scale"] = self._uniform(env.envmap_scale)
        self._place_backdrop(spec.rig, env.backdrop_distance)
        for k in range(c.max_lights):
            if k < len(env.lights):
                light = env.lights[k]
                p[f"light{k}.to_world"] = self._transform(_rectangle_to_world(
                    light.centre, (1, 0, 0), (0, -1, 0), light.size / 2, light.size / 2))
                p[f"light{k}.emitter.radiance.value"] = mi.Color3f(*light.radiance)
                lit = max(light.radiance) > 0 or c.sample_dark_lights
                p[f"light{k}.emitter.sampling_weight"] = 1.0 if lit else 0.0
            else:
                p[f"light{k}.to_world"] = self._transform(_rectangle_to_world((0, 0, HIDDEN_Z), (1, 0, 0), (0, -1, 0), 1e-3, 1e-3))
                p[f"light{k}.emitter.radiance.value"] = mi.Color3f(0.0, 0.0, 0.0)
                # No light samples wasted on an unused (dark) light.
                p[f"light{k}.emitter.sampling_weight"] = 1.0 if c.sample_dark_lights else 0.0
        p["projector.to_world"] = self._transform(spec.rig.T_world_projector @ CV_TO_MITSUBA)
        for key in self._sensors:
            p[f"{key}.x_fov"] = spec.rig.intrinsics.fov_x_deg
        p.update()
        self.object_params.update()
        self.environment_params.update()
        self._radiances = {k: env.lights[k].radiance for k in range(len(env.lights))}
        self._envmap_scale = env.envmap_scale
        self.spec = spec

    def _place_backdrop(self, rig: StereoRig, distance: float) -> None:
        """A wall `distance` behind the table centre as seen from the camera, facing it."""
        forward = rig.T_world_left[:3, 2].copy()
        forward[2] = 0.0
        forward /= max(np.linalg.norm(forward), 1e-9)
        centre = np.array([forward[0] * distance, forward[1] * distance, 0.6])
        x_axis = np.cross(np.array([0.0, 0.0, 1.0]), -forward)
        to_world = self._transform(_rectangle_to_world(centre, x_axis, (0, 0, 1), 2.0, 1.2))
        self.params["backdrop.to_world"] = to_world
        self.environment_params["backdrop.to_world"] = to_world

    # -- rendering ----------------------------------------------------------------------
    def _uniform(self, value: float):
        """`value` as an opaque JIT scalar (a kernel input, not a constant compiled into it), so
        that the RGB and IR lightings of a scene share one path-tracing kernel; as is on scalar."""
        return value if self.backend.name == "scalar" else self.dr.opaque(self.mi.Float, float(value))

    def _transform(self, matrix: np.ndarray):
        """The (4, 4) `matrix` as a shape's or emitter's `to_world`: an opaque JIT transform (kernel
        input) where there are kernels, so that a new pose does not recompile the path tracer."""
        transform = self.mi.ScalarTransform4f(np.asarray(matrix, float))
        if not self._kernel_inputs:
            return transform
        transform = self.mi.AffineTransform4f(transform)  # the scalar inverse, as Mitsuba computes it
        self.dr.make_opaque(transform)
        return transform

    def set_lighting(self, mode: str) -> None:
        """"rgb": visible lights, projector off; "ir": projector on, visible light dimmed."""
        if self.spec is None:
            raise RuntimeError("load a SceneSpec before rendering")
        c, p, mi = self.config, self.params, self.mi
        ambient = c.ir_ambient if mode == "ir" else 1.0
        if mode not in ("rgb", "ir"):
            raise ValueError(f"unknown lighting mode {mode!r}")
        for k, radiance in self._radiances.items():
            p[f"light{k}.emitter.radiance.value"] = mi.Color3f(*(float(ambient * r) for r in radiance))
        p["envmap.scale"] = self._uniform(ambient * self._envmap_scale)
        p["projector.scale"] = self._uniform(c.projector_power if mode == "ir" else 0.0)
        # Emitter sampling: no light samples wasted on the dark projector in RGB, most on it in IR.
        p["projector.sampling_weight"] = 4.0 * c.max_lights if mode == "ir" else 0.0
        p.update()

    def render(self, T_world_camera: np.ndarray, spp: int, seed: int,
               window: tuple[int, int, int, int] | None = None, aovs: bool = False) -> np.ndarray:
        """(H, W, 3) float32 linear radiance seen from the OpenCV pose `T_world_camera`.

        `window` = (x0, y0, width, height) renders only that pixel rectangle of the image
        (returned as (height, width, 3)); the pixels are those of the full image. With `aovs`
        the result is (H, W, 9): radiance, then `render_guides`' six channels (config's kind).
        """
        if isinstance(spp, bool) or not isinstance(spp, (int, np.integer)) or spp < 1:
            raise ValueError(f"spp must be an integer >= 1, got {spp!r}")  # Mitsuba itself dies of SIGFPE
        self._set_view(T_world_camera, window)
        image = np.asarray(self.mi.render(self.scene, spp=int(spp), seed=seed), dtype=np.float32)
        return np.concatenate([image, self._guides(seed, self.config.denoise_guides)], axis=2) if aovs else image

    def render_ir(self, T_world_camera: np.ndarray, spp: int, seed: int) -> np.ndarray:
        """(h, w, 3) float32 linear radiance at the config's `ir_size` (`render` itself at
        ir_scale 1). Call `set_lighting("ir")` first."""
        if self.config.ir_scale == 1:
            return self.render(T_world_camera, spp, seed)
        if isinstance(spp, bool) or not isinstance(spp, (int, np.integer)) or spp < 1:
            raise ValueError(f"spp must be an integer >= 1, got {spp!r}")
        p = self.params
        p["ir_sensor.to_world"] = self.mi.ScalarTransform4f(np.asarray(T_world_camera, float) @ CV_TO_MITSUBA)
        p.update()
        image = self.mi.render(self.scene, sensor=self._sensors["ir_sensor"], spp=int(spp), seed=seed)
        return np.asarray(image, dtype=np.float32)

    def render_guides(self, T_world_camera: np.ndarray, seed: int, window: tuple[int, int, int, int] | None = None,
                      kind: str | None = None) -> np.ndarray:
        """(H, W, 6) denoiser guides from a GUIDE_SPP pass: albedo in [0, 1] and the first hit's
        world-space shading normal in [-1, 1] (0 where nothing is hit). `kind` (default: the
        config's) "first_hit": albedo there (0 on glass, which has no diffuse lobe);
        "through_glass": albedo where the specular chain ends, times its tint."""
        self._set_view(T_world_camera, window)
        return self._guides(seed, kind or self.config.denoise_guides)

    def _guides(self, seed: int, kind: str) -> np.ndarray:
        if kind not in DENOISE_GUIDES[1:]:
            raise ValueError(f"guide kind must be one of {DENOISE_GUIDES[1:]}, got {kind!r}")
        if kind not in self._guide_integrators:
            if kind == "first_hit":  # a pass of its own: nested around the path integrator it costs ~0.6 s/view
                description = {"type": "aov", "aovs": "albedo:albedo,normal:sh_normal"}
            else:
                register_guides(self.mi)
                description = {"type": GUIDE_INTEGRATOR}
            self._guide_integrators[kind] = self.mi.load_dict(description, parallel=False)
        guides = self.mi.render(self.scene, spp=GUIDE_SPP, seed=seed, integrator=self._guide_integrators[kind])
        return np.asarray(guides, dtype=np.float32)[..., -6:]

    def _set_view(self, T_world_camera: np.ndarray, window: tuple[int, int, int, int] | None) -> None:
        """Point the sensor at `T_world_camera` (OpenCV pose) and crop the film to `window`."""
        mi, p, c = self.mi, self.params, self.config
        x0, y0, w, h = window if window is not None else (0, 0, c.width, c.height)
        if w < 1 or h < 1 or x0 < 0 or y0 < 0 or x0 + w > c.width or y0 + h > c.height:
            raise ValueError(f"render window {window} is not inside the {c.width}x{c.height} image")
        p["sensor.film.crop_offset"] = mi.ScalarPoint2u(int(x0), int(y0))
        p["sensor.film.crop_size"] = mi.ScalarVector2u(int(w), int(h))
        p.update()
        # The sensor derives its sampling from the film's crop: update it after the film, always,
        # or the first render after a crop change seeds its samples from the previous crop.
        p["sensor.to_world"] = mi.ScalarTransform4f(np.asarray(T_world_camera, float) @ CV_TO_MITSUBA)
        p.set_dirty("sensor.to_world")
        p.update()
