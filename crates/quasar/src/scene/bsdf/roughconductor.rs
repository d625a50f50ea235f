//! `roughconductor`: a rough metal, the Cook–Torrance microfacet model with
//! the conductor Fresnel term (Walter et al. 2007, eq. 20), sampled by
//! visible normals.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `distribution` | `beckmann` or `ggx` | `beckmann` |
//! | `alpha` or `alpha_u`, `alpha_v` | float or texture | 0.1 |
//! | `sample_visible` | boolean | true |
//! | `material` | string: a name of [`super::conductor_ior`] or `none` | `none` (reflectance 1) |
//! | `eta`, `k` | texture or rgb | 0, 1 (with `material="none"`) |
//! | `specular_reflectance` | texture or rgb | 1 |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, RoughConductor};
//! use quasar::scene::bsdf::microfacet::MicrofacetType;
//! let b = RoughConductor::mirror(MicrofacetType::Ggx, 0.2);
//! let ctx = BsdfContext::default();
//! let wi = Vec3::new(0.3, 0.0, 0.95).normalize();
//! let s = b.sample(&ctx, wi, 0.5, Vec2::new(0.4, 0.6)).unwrap();
//! let w = b.eval(&ctx, wi, s.wo) / b.pdf(&ctx, wi, s.wo);
//! assert!((s.weight - w).abs().max_element() < 1e-4);
//! ```

use super::fresnel::fresnel_conductor_rgb;
use super::microfacet::{reflect_about, MicrofacetDistribution, MicrofacetType};
use super::{Bsdf, BsdfContext, BsdfSample};
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};

/// A rough conductor.
#[derive(Clone, Debug)]
pub struct RoughConductor {
    /// Beckmann or GGX.
    pub distribution: MicrofacetType,
    /// Roughness along the first tangent.
    pub alpha_u: Texture,
    /// Roughness along the second tangent.
    pub alpha_v: Texture,
    /// Sample visible normals (else D cos θm, as Mitsuba's option).
    pub sample_visible: bool,
    /// Real part of the relative index per channel.
    pub eta: Texture,
    /// Imaginary part per channel.
    pub k: Texture,
    /// Extra multiplier.
    pub specular_reflectance: Texture,
}

impl RoughConductor {
    /// A rough perfect mirror (Fresnel 1) of isotropic roughness `alpha`.
    pub fn mirror(distribution: MicrofacetType, alpha: f32) -> Self {
        RoughConductor {
            distribution,
            alpha_u: alpha.into(),
            alpha_v: alpha.into(),
            sample_visible: true,
            eta: Vec3::ZERO.into(),
            k: Vec3::ONE.into(),
            specular_reflectance: Vec3::ONE.into(),
        }
    }

    /// The microfacet distribution at the shading point.
    pub fn distr(&self, ctx: &BsdfContext) -> MicrofacetDistribution {
        MicrofacetDistribution::new(
            self.distribution,
            self.alpha_u.eval_1(ctx.uv),
            self.alpha_v.eval_1(ctx.uv),
            self.sample_visible,
        )
    }

    fn fresnel(&self, ctx: &BsdfContext, cos: f32) -> Vec3 {
        fresnel_conductor_rgb(cos, self.eta.eval(ctx.uv), self.k.eval(ctx.uv))
            * self.specular_reflectance.eval(ctx.uv)
    }
}

impl Bsdf for RoughConductor {
    fn reflects_only(&self) -> bool {
        true
    }

    fn reads_uv(&self) -> bool {
        !self.alpha_u.is_constant()
            || !self.alpha_v.is_constant()
            || !self.eta.is_constant()
            || !self.k.is_constant()
            || !self.specular_reflectance.is_constant()
    }

    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let h = (wi + wo).normalize();
        let distr = self.distr(ctx);
        let d = distr.eval(h);
        if d == 0.0 {
            return Vec3::ZERO;
        }
        // f cos θo = D G F / (4 cos θi).
        let value = d * distr.g(wi, wo, h) / (4.0 * wi.z);
        self.fresnel(ctx, wi.dot(h)) * value
    }

    fn pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let h = (wi + wo).normalize();
        if wi.dot(h) <= 0.0 || wo.dot(h) <= 0.0 {
            return 0.0;
        }
        // The half-vector's density times the Jacobian 1 / (4 wo·h).
        self.distr(ctx).pdf(wi, h) / (4.0 * wo.dot(h))
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, _: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let distr = self.distr(ctx);
        let (m, pdf_m) = distr.sample(wi, u);
        let wo = reflect_about(wi, m);
        if pdf_m <= 0.0 || wo.z <= 0.0 || !pdf_m.is_finite() {
            return None;
        }
        // f cos / pdf: G1(wo) for visible normals (the D G1(wi) of the
        // pdf cancels), G |wi·m| / (cos θi cos θm) otherwise.
        let g = if distr.sample_visible {
            distr.smith_g1(wo, m)
        } else {
            distr.g(wi, wo, m) * wi.dot(m) / (wi.z * m.z)
        };
        if g <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wo,
            weight: self.fresnel(ctx, wi.dot(m)) * g,
            pdf: pdf_m / (4.0 * wo.dot(m)),
            delta: false,
            eta: 1.0,
        })
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn albedo(&self, ctx: &BsdfContext) -> Vec3 {
        self.fresnel(ctx, 1.0)
    }
}
