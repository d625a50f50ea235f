//! `roughdielectric`: a rough interface between two dielectrics (frosted
//! glass), the microfacet reflection and refraction model of Walter et al.
//! 2007 (eqs. 20 and 21), sampled by visible normals; the lobe is chosen
//! with probability equal to the Fresnel reflectance of the sampled
//! microfacet.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `distribution` | `beckmann` or `ggx` | `beckmann` |
//! | `alpha` or `alpha_u`, `alpha_v` | float or texture | 0.1 |
//! | `sample_visible` | boolean | true |
//! | `int_ior` | float or name | 1.5046 (bk7) |
//! | `ext_ior` | float or name | 1.000277 (air) |
//! | `specular_reflectance` | texture or rgb | 1 |
//! | `specular_transmittance` | texture or rgb | 1 |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, RoughDielectric};
//! use quasar::scene::bsdf::microfacet::MicrofacetType;
//! let glass = RoughDielectric::new(MicrofacetType::Ggx, 0.3, 1.5, 1.0);
//! let ctx = BsdfContext::default();
//! let wi = Vec3::new(0.0, 0.6, 0.8);
//! let s = glass.sample(&ctx, wi, 0.9, Vec2::new(0.3, 0.6)).unwrap();
//! assert!(s.wo.z < 0.0 && (s.eta - 1.5).abs() < 1e-6);
//! assert!((glass.pdf(&ctx, wi, s.wo) - s.pdf).abs() < 1e-3 * s.pdf);
//! ```

use super::fresnel::fresnel_dielectric;
use super::microfacet::{reflect_about, refract, MicrofacetDistribution, MicrofacetType};
use super::{Bsdf, BsdfContext, BsdfSample, TransportMode};
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};

/// A rough dielectric interface (two-sided: the interior is below).
#[derive(Clone, Debug)]
pub struct RoughDielectric {
    /// Beckmann or GGX.
    pub distribution: MicrofacetType,
    /// Roughness along the first tangent.
    pub alpha_u: Texture,
    /// Roughness along the second tangent.
    pub alpha_v: Texture,
    /// Sample visible normals (else D cos θm with Walter's widening).
    pub sample_visible: bool,
    /// Relative index: interior over exterior.
    pub eta: f32,
    /// Reflection multiplier.
    pub specular_reflectance: Texture,
    /// Transmission multiplier.
    pub specular_transmittance: Texture,
}

impl RoughDielectric {
    /// A clear rough dielectric of isotropic roughness `alpha`.
    pub fn new(distribution: MicrofacetType, alpha: f32, int_ior: f32, ext_ior: f32) -> Self {
        RoughDielectric {
            distribution,
            alpha_u: alpha.into(),
            alpha_v: alpha.into(),
            sample_visible: true,
            eta: int_ior / ext_ior,
            specular_reflectance: Vec3::ONE.into(),
            specular_transmittance: Vec3::ONE.into(),
        }
    }

    fn distr(&self, ctx: &BsdfContext) -> MicrofacetDistribution {
        MicrofacetDistribution::new(
            self.distribution,
            self.alpha_u.eval_1(ctx.uv),
            self.alpha_v.eval_1(ctx.uv),
            self.sample_visible,
        )
    }

    /// The distribution normals are drawn from: without visible-normal
    /// sampling, Walter et al.'s roughness widening (1.2 - 0.2 √|cos θi|).
    fn sampling_distr(&self, ctx: &BsdfContext, cos_i: f32) -> MicrofacetDistribution {
        let mut d = self.distr(ctx);
        if !d.sample_visible {
            d.scale_alpha(1.2 - 0.2 * cos_i.abs().sqrt());
        }
        d
    }

    /// The generalized half-vector of `wi`, `wo` (Walter et al. eq. 16),
    /// turned to the +z side, and whether the pair is a reflection, and the
    /// relative index on the transmitted side.
    fn half_vector(&self, wi: Vec3, wo: Vec3) -> (Vec3, bool, f32) {
        let reflect = wi.z * wo.z > 0.0;
        let eta = if wi.z > 0.0 { self.eta } else { 1.0 / self.eta };
        let s = if reflect { 1.0 } else { eta as f64 };
        let m = (wi.as_dvec3() + wo.as_dvec3() * s).normalize().as_vec3();
        (if m.z < 0.0 { -m } else { m }, reflect, eta)
    }
}

/// |dωm / dωo| of the half-vector map (Walter et al. eqs. 14 and 17), in
/// double precision: near the critical angle the refraction denominator
/// cancels.
fn jacobian(wi: Vec3, wo: Vec3, m: Vec3, reflect: bool, eta: f32) -> f64 {
    let (wi, wo, m) = (wi.as_dvec3(), wo.as_dvec3(), m.as_dvec3());
    if reflect {
        (1.0 / (4.0 * wo.dot(m))).abs()
    } else {
        let eta = eta as f64;
        let denom = wi.dot(m) + eta * wo.dot(m);
        (eta * eta * wo.dot(m) / (denom * denom)).abs()
    }
}

impl Bsdf for RoughDielectric {
    fn reads_uv(&self) -> bool {
        !self.alpha_u.is_constant()
            || !self.alpha_v.is_constant()
            || !self.specular_reflectance.is_constant()
            || !self.specular_transmittance.is_constant()
    }

    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z == 0.0 || wo.z == 0.0 {
            return Vec3::ZERO;
        }
        let (m, reflect, eta) = self.half_vector(wi, wo);
        if !m.is_finite() {
            return Vec3::ZERO;
        }
        let distr = self.distr(ctx);
        let d = distr.eval(m);
        let g = distr.g(wi, wo, m);
        if d == 0.0 || g == 0.0 {
            return Vec3::ZERO;
        }
        let (f, ..) = fresnel_dielectric(wi.dot(m), self.eta);
        if reflect {
            self.specular_reflectance.eval(ctx.uv) * (f * d * g / (4.0 * wi.z.abs()))
        } else {
            // Radiance is compressed into the narrower cone of the denser
            // medium (the (1/eta)² factor is absent for importance).
            let scale = match ctx.mode {
                TransportMode::Radiance => 1.0 / (eta * eta),
                TransportMode::Importance => 1.0,
            };
            let denom = wi.dot(m) + eta * wo.dot(m);
            let value = (scale * (1.0 - f) * d * g * eta * eta * wi.dot(m) * wo.dot(m)
                / (wi.z * denom * denom))
                .abs();
            self.specular_transmittance.eval(ctx.uv) * value
        }
    }

    fn pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z == 0.0 || wo.z == 0.0 {
            return 0.0;
        }
        let (m, reflect, eta) = self.half_vector(wi, wo);
        // Micro- and macro-surface must agree on the sides (as smith_g1).
        if !m.is_finite() || wi.dot(m) * wi.z <= 0.0 || wo.dot(m) * wo.z <= 0.0 {
            return 0.0;
        }
        let dwh_dwo = jacobian(wi, wo, m, reflect, eta);
        let wi_up = if wi.z < 0.0 { -wi } else { wi };
        let (f, ..) = fresnel_dielectric(wi.dot(m), self.eta);
        let lobe = if reflect { f } else { 1.0 - f };
        (self.sampling_distr(ctx, wi.z).pdf(wi_up, m) as f64 * lobe as f64 * dwh_dwo) as f32
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z == 0.0 {
            return None;
        }
        let distr = self.distr(ctx);
        let sampling = self.sampling_distr(ctx, wi.z);
        // Normals visible from wi, mirrored to the upper side if needed.
        let wi_up = if wi.z < 0.0 { -wi } else { wi };
        let (m, pdf_m) = sampling.sample(wi_up, u);
        if !(pdf_m > 0.0 && pdf_m.is_finite()) {
            return None;
        }
        let (f, cos_t, eta_it, eta_ti) = fresnel_dielectric(wi.dot(m), self.eta);
        let (wo, lobe_weight, eta) = if u_lobe <= f {
            (
                reflect_about(wi, m),
                self.specular_reflectance.eval(ctx.uv),
                1.0,
            )
        } else {
            let wo = refract(wi, m, cos_t, eta_ti);
            let factor = match ctx.mode {
                TransportMode::Radiance => eta_ti * eta_ti,
                TransportMode::Importance => 1.0,
            };
            (
                wo,
                self.specular_transmittance.eval(ctx.uv) * factor,
                eta_it,
            )
        };
        let g = if distr.sample_visible {
            distr.smith_g1(wo, m)
        } else {
            distr.g(wi, wo, m) * wi.dot(m).abs() / (wi.z.abs() * m.z)
        };
        // The density of wo as pdf() computes it from (wi, wo), which MIS
        // uses too: recomputing the half-vector from the rounded wo moves
        // it by up to ~1e-3 relative near the critical angle.
        let pdf = self.pdf(ctx, wi, wo);
        if g <= 0.0 || !(pdf > 0.0 && pdf.is_finite()) || wo.z == 0.0 {
            return None;
        }
        // Without visible normals the weight is G |wi·m| / (|cos θi| cos θm)
        // for the unwidened distribution, times D / D_sampling.
        let ratio = if distr.sample_visible {
            1.0
        } else {
            distr.eval(m) / sampling.eval(m)
        };
        Some(BsdfSample {
            wo,
            weight: lobe_weight * (g * ratio),
            pdf,
            delta: false,
            eta,
        })
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn albedo(&self, _: &BsdfContext) -> Vec3 {
        Vec3::ONE
    }
}
