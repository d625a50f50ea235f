//! `roughplastic`: Mitsuba 3's rough plastic — a diffuse base under a rough
//! dielectric coating. The coating reflects by the microfacet model
//! (Walter et al. 2007) with the dielectric Fresnel term; the diffuse base
//! is seen through it with the coating's directional transmittances
//! T(θi) T(θo) in place of the smooth (1 - F) factors, and its internal
//! reflections are summed with the coating's hemispherical internal
//! reflectance ρ_int:
//!
//! f_diffuse cos θo = ρ / (1 - ρ_int) · T(θi) T(θo) cos θo / (π η²)
//!
//! (`nonlinear` multiplies ρ_int by ρ). T(μ) is tabulated at 64 cosines
//! from 0 to 1 and ρ_int computed once, both by Gauss–Legendre quadrature
//! over the visible normals of the coating
//! ([`super::microfacet::rough_dielectric_transmittance`] and
//! `rough_dielectric_reflectance`), as Mitsuba does. The specular lobe is
//! chosen with probability (1 - T(θi)) s / ((1 - T(θi)) s + T(θi) (1 - s)),
//! s = mean(specular) / (mean(diffuse) + mean(specular)); the pdf is the
//! mixture of both lobes and a sample's weight is eval / pdf.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `distribution` | `beckmann` or `ggx` | `beckmann` |
//! | `alpha` | float | 0.1 |
//! | `sample_visible` | boolean | true |
//! | `diffuse_reflectance` | texture or rgb | 0.5 |
//! | `specular_reflectance` | texture or rgb | 1 |
//! | `int_ior` | float or name | 1.49 (polypropylene) |
//! | `ext_ior` | float or name | 1.000277 (air) |
//! | `nonlinear` | boolean | false |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, RoughPlastic};
//! use quasar::scene::bsdf::microfacet::MicrofacetType;
//! let p = RoughPlastic::new(MicrofacetType::Ggx, 0.2, Vec3::splat(0.5), 1.49, 1.000277);
//! let ctx = BsdfContext::default();
//! let wi = Vec3::new(0.0, 0.6, 0.8);
//! let s = p.sample(&ctx, wi, 0.9, Vec2::new(0.3, 0.3)).unwrap();
//! assert!((p.eval(&ctx, wi, s.wo) / p.pdf(&ctx, wi, s.wo) - s.weight).abs().max_element() < 1e-4);
//! ```

use super::fresnel::fresnel_dielectric;
use super::microfacet::{
    reflect_about, rough_dielectric_reflectance, rough_dielectric_transmittance,
    MicrofacetDistribution, MicrofacetType,
};
use super::plastic::{mean, sampling_weight};
use super::{Bsdf, BsdfContext, BsdfSample};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// Number of cosines the coating's transmittance is tabulated at.
pub const TRANSMITTANCE_RES: usize = 64;

/// Rough plastic (one-sided).
#[derive(Clone, Debug)]
pub struct RoughPlastic {
    /// The coating's microfacet distribution (isotropic).
    pub distr: MicrofacetDistribution,
    /// Albedo of the diffuse base.
    pub diffuse_reflectance: Texture,
    /// Multiplier of the coating's reflection.
    pub specular_reflectance: Texture,
    /// Relative index of the coating: interior over exterior.
    pub eta: f32,
    /// Colour-dependent internal scattering.
    pub nonlinear: bool,
    external_transmittance: Vec<f32>,
    internal_reflectance: f32,
    specular_sampling_weight: f32,
}

impl RoughPlastic {
    /// A rough plastic with visible-normal sampling and a white coating.
    pub fn new(
        distribution: MicrofacetType,
        alpha: f32,
        diffuse_reflectance: impl Into<Texture>,
        int_ior: f32,
        ext_ior: f32,
    ) -> Self {
        RoughPlastic::with(
            MicrofacetDistribution::new(distribution, alpha, alpha, true),
            diffuse_reflectance.into(),
            Vec3::ONE.into(),
            int_ior / ext_ior,
            false,
        )
    }

    /// Every parameter; tabulates the coating's transmittance.
    pub fn with(
        distr: MicrofacetDistribution,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> Self {
        // The tables always integrate over visible normals (Mitsuba
        // builds them with its default distribution of the same type and
        // roughness).
        let table_distr = MicrofacetDistribution {
            sample_visible: true,
            ..distr
        };
        let mus: Vec<f32> = (0..TRANSMITTANCE_RES)
            .map(|i| (i as f32 / (TRANSMITTANCE_RES - 1) as f32).max(1e-6))
            .collect();
        let wi = |mu: f32| Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
        let external_transmittance: Vec<f32> = mus
            .par_iter()
            .map(|&mu| rough_dielectric_transmittance(&table_distr, wi(mu), eta))
            .collect();
        // ρ_int = 2 ∫ R(μ) μ dμ, by the plain mean over the same cosines
        // (Mitsuba's estimate).
        let internal: f32 = mus
            .par_iter()
            .map(|&mu| rough_dielectric_reflectance(&table_distr, wi(mu), 1.0 / eta) * mu)
            .sum();
        let internal_reflectance = 2.0 * internal / TRANSMITTANCE_RES as f32;
        let specular_sampling_weight =
            sampling_weight(mean(&diffuse_reflectance), mean(&specular_reflectance));
        RoughPlastic {
            distr,
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            external_transmittance,
            internal_reflectance,
            specular_sampling_weight,
        }
    }

    /// The coating's directional transmittance T(μ) (linear in the table).
    pub fn external_transmittance(&self, mu: f32) -> f32 {
        let x = mu.clamp(0.0, 1.0) * (TRANSMITTANCE_RES - 1) as f32;
        let i = (x as usize).min(TRANSMITTANCE_RES - 2);
        let t = x - i as f32;
        let v = &self.external_transmittance;
        v[i] * (1.0 - t) + v[i + 1] * t
    }

    /// The coating's hemispherical reflectance from inside, ρ_int.
    pub fn internal_reflectance(&self) -> f32 {
        self.internal_reflectance
    }

    fn prob_specular(&self, t_i: f32) -> f32 {
        let s = (1.0 - t_i) * self.specular_sampling_weight;
        let d = t_i * (1.0 - self.specular_sampling_weight);
        if s + d > 0.0 {
            s / (s + d)
        } else {
            0.5
        }
    }
}

impl Bsdf for RoughPlastic {
    fn reflects_only(&self) -> bool {
        true
    }

    fn reads_uv(&self) -> bool {
        !self.diffuse_reflectance.is_constant() || !self.specular_reflectance.is_constant()
    }

    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let h = (wi + wo).normalize();
        let d = self.distr.eval(h);
        let (f, ..) = fresnel_dielectric(wi.dot(h), self.eta);
        let g = self.distr.g(wi, wo, h);
        let specular = self.specular_reflectance.eval(ctx.uv) * (f * d * g / (4.0 * wi.z));
        let rho = self.diffuse_reflectance.eval(ctx.uv);
        let inner = if self.nonlinear {
            rho * self.internal_reflectance
        } else {
            Vec3::splat(self.internal_reflectance)
        };
        let t_i = self.external_transmittance(wi.z);
        let t_o = self.external_transmittance(wo.z);
        let diffuse =
            rho / (Vec3::ONE - inner) * (FRAC_1_PI / (self.eta * self.eta) * wo.z * t_i * t_o);
        specular + diffuse
    }

    fn eval_pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        // `eval` and `pdf` with the half vector, D, G1(wi) and T(wi.z)
        // computed once (the same operations in the same order).
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let h = (wi + wo).normalize();
        let d = self.distr.eval(h);
        let g1_wi = self.distr.smith_g1(wi, h);
        let (f, ..) = fresnel_dielectric(wi.dot(h), self.eta);
        let g = g1_wi * self.distr.smith_g1(wo, h);
        let specular = self.specular_reflectance.eval(ctx.uv) * (f * d * g / (4.0 * wi.z));
        let rho = self.diffuse_reflectance.eval(ctx.uv);
        let inner = if self.nonlinear {
            rho * self.internal_reflectance
        } else {
            Vec3::splat(self.internal_reflectance)
        };
        let t_i = self.external_transmittance(wi.z);
        let t_o = self.external_transmittance(wo.z);
        let diffuse =
            rho / (Vec3::ONE - inner) * (FRAC_1_PI / (self.eta * self.eta) * wo.z * t_i * t_o);
        let p_spec = self.prob_specular(t_i);
        let specular_pdf = if h.is_finite() && wo.dot(h) > 0.0 {
            self.distr.pdf_given(d, g1_wi, wi, h) / (4.0 * wo.dot(h))
        } else {
            0.0
        };
        let pdf = p_spec * specular_pdf + (1.0 - p_spec) * warp::cosine_hemisphere_pdf(wo);
        (specular + diffuse, pdf)
    }

    fn pdf(&self, _: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let p_spec = self.prob_specular(self.external_transmittance(wi.z));
        let h = (wi + wo).normalize();
        let specular = if h.is_finite() && wo.dot(h) > 0.0 {
            self.distr.pdf(wi, h) / (4.0 * wo.dot(h))
        } else {
            0.0
        };
        p_spec * specular + (1.0 - p_spec) * warp::cosine_hemisphere_pdf(wo)
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let p_spec = self.prob_specular(self.external_transmittance(wi.z));
        let wo = if u_lobe < p_spec {
            let (m, _) = self.distr.sample(wi, u);
            reflect_about(wi, m)
        } else {
            warp::square_to_cosine_hemisphere(u)
        };
        let (value, pdf) = self.eval_pdf(ctx, wi, wo);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(BsdfSample {
            wo,
            weight: value / pdf,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn albedo(&self, ctx: &BsdfContext) -> Vec3 {
        self.diffuse_reflectance.eval(ctx.uv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::warp;

    #[test]
    fn eval_pdf_is_eval_and_pdf_bit_for_bit() {
        let ctx = BsdfContext::default();
        for kind in [MicrofacetType::Beckmann, MicrofacetType::Ggx] {
            let b = RoughPlastic::new(kind, 0.2, Vec3::new(0.5, 0.3, 0.2), 1.5, 1.0);
            for i in 0..200u32 {
                let u = |k: u32| ((i * 7 + k * 13) % 101) as f32 / 101.0 + 0.003;
                let wi = warp::square_to_uniform_sphere(Vec2::new(u(1), u(2)));
                let wo = warp::square_to_uniform_sphere(Vec2::new(u(3), u(5)));
                let (f, pdf) = b.eval_pdf(&ctx, wi, wo);
                assert_eq!(f, b.eval(&ctx, wi, wo));
                assert_eq!(pdf.to_bits(), b.pdf(&ctx, wi, wo).to_bits());
            }
        }
    }
}
