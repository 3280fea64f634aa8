"""Two Mitsuba plugins whose per-scene values are kernel inputs, not compiled-in constants.

Mitsuba 3.9's `dielectric` keeps its IOR as a C++ scalar and `bitmap` its `to_uv` transform,
so both enter a traced kernel as literals: every new scene (a new IOR per object, a new table
UV scale) recompiled the path tracer (docs/decisions.md, "Rendering: one compiled kernel for
every scene"). These plugins hold the same values as opaque JIT variables, so one compiled
kernel serves every scene:

- `tg_dielectric`: the smooth dielectric of Mitsuba's `dielectric` (same Fresnel lobe choice,
  same weights, unpolarised), its `eta` an opaque `Float`, its `specular_transmittance` a
  child texture as in `dielectric`. Parameters: `eta`, `specular_transmittance.*`.
- `tg_uv_scaled`: a texture that multiplies the surface's UV by an opaque `scale` and then
  evaluates its child `texture` (a `bitmap` with the identity `to_uv`). Parameters: `scale`,
  `texture.*`.

The third kind of such value, the `to_world` of the lights, projector and backdrop (a rectangle
light's sampling reads it as a literal), is set as an opaque transform by
`MitsubaScene._transform`. `register(mi)` registers both plugins once per process and variant;
the scalar variant has no kernels and uses Mitsuba's own plugins (`docs/design.md §rendering`).
"""
from __future__ import annotations

DIELECTRIC = "tg_dielectric"
UV_SCALED = "tg_uv_scaled"

_registered: set[str] = set()


def register(mi) -> None:
    """Register `tg_dielectric` and `tg_uv_scaled` for the active variant (idempotent)."""
    variant = mi.variant()
    if variant in _registered:
        return
    import drjit as dr

    class OpaqueIorDielectric(mi.BSDF):
        """Mitsuba's smooth dielectric with the relative IOR `eta` as a kernel input."""

        def __init__(self, props):
            super().__init__(props)
            self.eta = dr.opaque(mi.Float, float(props.get("eta", 1.5)))
            self.specular_transmittance = (props.get_texture("specular_transmittance")
                                           if props.has_property("specular_transmittance") else None)
            reflection = mi.BSDFFlags.DeltaReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            transmission = (mi.BSDFFlags.DeltaTransmission | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
                            | mi.BSDFFlags.NonSymmetric)
            self.m_components = [reflection, transmission]
            self.m_flags = reflection | transmission

        def sample(self, ctx, si, sample1, sample2, active):
            has_r = ctx.is_enabled(mi.BSDFFlags.DeltaReflection, 0)
            has_t = ctx.is_enabled(mi.BSDFFlags.DeltaTransmission, 1)
            cos_theta_i = mi.Frame3f.cos_theta(si.wi)
            r_i, cos_theta_t, eta_it, eta_ti = mi.fresnel(cos_theta_i, mi.Float(self.eta))
            t_i = 1.0 - r_i
            bs = dr.zeros(mi.BSDFSample3f)
            if has_r and has_t:
                selected_r = (sample1 <= r_i) & active
                bs.pdf = dr.detach(dr.select(selected_r, r_i, t_i))
                weight = mi.Spectrum(1.0)
            elif has_r or has_t:
                selected_r = mi.Bool(has_r) & active
                bs.pdf = mi.Float(1.0)
                weight = mi.Spectrum(r_i if has_r else t_i)
            else:
                return bs, mi.Spectrum(0.0)
            selected_t = ~selected_r & active
            bs.sampled_component = dr.select(selected_r, mi.UInt32(0), mi.UInt32(1))
            bs.sampled_type = dr.select(selected_r, mi.UInt32(int(mi.BSDFFlags.DeltaReflection)),
                                        mi.UInt32(int(mi.BSDFFlags.DeltaTransmission)))
            bs.wo = dr.select(selected_r, mi.reflect(si.wi), mi.refract(si.wi, cos_theta_t, eta_ti))
            bs.eta = dr.select(selected_r, mi.Float(1.0), eta_it)
            if self.specular_transmittance is not None:
                weight = dr.select(selected_t, weight * self.specular_transmittance.eval(si, selected_t), weight)
            if ctx.mode == mi.TransportMode.Radiance:
                weight = dr.select(selected_t, weight * dr.square(eta_ti), weight)
            return bs, dr.select(active, weight, 0.0)

        def eval(self, ctx, si, wo, active):
            return mi.Spectrum(0.0)

        def pdf(self, ctx, si, wo, active):
            return mi.Float(0.0)

        def eval_pdf(self, ctx, si, wo, active):
            return mi.Spectrum(0.0), mi.Float(0.0)

        def traverse(self, callback):
            callback.put("eta", self.eta, mi.ParamFlags.NonDifferentiable)
            if self.specular_transmittance is not None:
                callback.put_object("specular_transmittance", self.specular_transmittance,
                                    mi.ParamFlags.Differentiable)

        def to_string(self):
            return f"OpaqueIorDielectric[eta={self.eta}]"

    class UVScaledTexture(mi.Texture):
        """`texture` evaluated at `scale` times the surface's UV, `scale` a kernel input."""

        def __init__(self, props):
            super().__init__(props)
            self.texture = props.get_texture("texture")
            self.scale = dr.opaque(mi.Float, float(props.get("scale", 1.0)))

        def _scaled(self, si):
            scaled = mi.SurfaceInteraction3f(si)
            scaled.uv = si.uv * mi.Float(self.scale)
            return scaled

        def eval(self, si, active=True):
            return self.texture.eval(self._scaled(si), active)

        def eval_1(self, si, active=True):
            return self.texture.eval_1(self._scaled(si), active)

        def eval_3(self, si, active=True):
            return self.texture.eval_3(self._scaled(si), active)

        def mean(self):
            return self.texture.mean()

        def is_spatially_varying(self):
            return True

        def traverse(self, callback):
            callback.put("scale", self.scale, mi.ParamFlags.NonDifferentiable)
            callback.put_object("texture", self.texture, mi.ParamFlags.Differentiable)

        def to_string(self):
            return f"UVScaledTexture[scale={self.scale}]"

    mi.register_bsdf(DIELECTRIC, lambda props: OpaqueIorDielectric(props))
    mi.register_texture(UV_SCALED, lambda props: UVScaledTexture(props))
    _registered.add(variant)
