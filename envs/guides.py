"""Denoiser guides that see through glass: albedo and normal at the first non-specular surface.

Open Image Denoise wants, for a pixel whose first hit is a perfectly specular surface (our
dielectric glass), the albedo of what the specular chain reaches (times the chain's tint), so
that it keeps the texture seen through or mirrored in the glass instead of blurring it; Mitsuba's
`aov` integrator stops at the first hit, where a dielectric has no diffuse albedo (0). This
integrator follows delta (specular) bounces, choosing reflection or refraction at random by
Fresnel weight, up to `max_bounces`, then reports the diffuse albedo there; the normal is the
first hit's shading normal (world space). Radiance is 0: only the AOV channels carry data.

    mi.load_dict({"type": "glass_guides", "max_bounces": 6})   # after register(mi)
"""
from __future__ import annotations

GUIDE_INTEGRATOR = "glass_guides"
AOV_NAMES = ["albedo.R", "albedo.G", "albedo.B", "normal.X", "normal.Y", "normal.Z"]


_REGISTERED: set[str] = set()


def register(mi) -> None:
    """Register the `glass_guides` integrator with the active Mitsuba variant (idempotent)."""
    import drjit as dr

    if mi.variant() in _REGISTERED:
        return

    class GlassGuides(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)
            self.max_bounces = int(props.get("max_bounces", 6))

        def aov_names(self):
            return AOV_NAMES

        def sample(self, scene, sampler, ray, medium=None, active=True):
            ray = mi.Ray3f(ray)
            si = scene.ray_intersect(ray, active)
            hit = si.is_valid()
            normal = dr.select(hit, si.sh_frame.n, mi.Vector3f(0.0))
            weight = mi.Spectrum(1.0)
            ctx = mi.BSDFContext()
            for _ in range(self.max_bounces):
                bsdf = si.bsdf(ray)
                specular = si.is_valid() & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)
                sample, value = bsdf.sample(ctx, si, sampler.next_1d(specular), sampler.next_2d(specular), specular)
                specular &= dr.any(value != 0.0)
                weight[specular] = weight * value
                ray = dr.select(specular, si.spawn_ray(si.to_world(sample.wo)), ray)
                si = dr.select(specular, scene.ray_intersect(ray, specular), si)
            bsdf = si.bsdf(ray)
            surface = si.is_valid() & ~mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)
            albedo = dr.select(surface, weight * bsdf.eval_diffuse_reflectance(si, surface), 0.0)
            albedo = dr.clip(mi.Color3f(albedo), 0.0, 1.0)
            return mi.Spectrum(0.0), hit, [albedo.x, albedo.y, albedo.z, normal.x, normal.y, normal.z]

    mi.register_integrator(GUIDE_INTEGRATOR, lambda props: GlassGuides(props))
    _REGISTERED.add(mi.variant())
