//! `plastic`: Mitsuba 3's smooth plastic — a diffuse base under a smooth
//! dielectric coating. Light is reflected by the coating with the Fresnel
//! reflectance F(θi) (a delta lobe), or enters, scatters diffusely with
//! the internal reflections at the coating summed in closed form (Weidlich
//! & Wilkie 2007), and leaves with the factor 1 - F(θo):
//!
//! f_diffuse cos θo = ρ / (1 - ρ_int) · (1 - F(θi)) (1 - F(θo)) cos θo / (π η²),
//!
//! where ρ_int is the diffuse Fresnel reflectance of the inner side
//! ([`super::fresnel::fresnel_diffuse_reflectance`] of 1/η) and, with
//! `nonlinear`, ρ_int is multiplied by ρ (the colour shift of repeated
//! bounces on a coloured base). The specular lobe is chosen with
//! probability proportional to F(θi) · s / (F(θi) · s + (1 - F(θi)) · (1 - s)),
//! s = mean(specular) / (mean(diffuse) + mean(specular)).
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `diffuse_reflectance` | texture or rgb | 0.5 |
//! | `specular_reflectance` | texture or rgb | 1 |
//! | `int_ior` | float or name | 1.49 (polypropylene) |
//! | `ext_ior` | float or name | 1.000277 (air) |
//! | `nonlinear` | boolean | false |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, Plastic};
//! let p = Plastic::new(Vec3::new(0.5, 0.1, 0.1), 1.49, 1.000277);
//! let ctx = BsdfContext::default();
//! let wi = Vec3::new(0.0, 0.6, 0.8);
//! let s = p.sample(&ctx, wi, 0.9, Vec2::new(0.3, 0.3)).unwrap();
//! assert!(!s.delta);
//! assert!((p.eval(&ctx, wi, s.wo) / s.pdf - s.weight).abs().max_element() < 1e-5);
//! ```

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use super::{reflect, Bsdf, BsdfContext, BsdfSample};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Smooth plastic (one-sided).
#[derive(Clone, Debug)]
pub struct Plastic {
    /// Albedo of the diffuse base.
    pub diffuse_reflectance: Texture,
    /// Multiplier of the coating's reflection.
    pub specular_reflectance: Texture,
    /// Relative index of the coating: interior over exterior.
    pub eta: f32,
    /// Colour-dependent internal scattering.
    pub nonlinear: bool,
    fdr_int: f32,
    specular_sampling_weight: f32,
}

impl Plastic {
    /// A plastic with the given base colour and indices.
    pub fn new(diffuse_reflectance: impl Into<Texture>, int_ior: f32, ext_ior: f32) -> Self {
        Plastic::with(
            diffuse_reflectance.into(),
            Vec3::ONE.into(),
            int_ior / ext_ior,
            false,
        )
    }

    /// Every parameter.
    pub fn with(
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> Self {
        let d_mean = mean(&diffuse_reflectance);
        let s_mean = mean(&specular_reflectance);
        Plastic {
            fdr_int: fresnel_diffuse_reflectance(1.0 / eta),
            specular_sampling_weight: sampling_weight(d_mean, s_mean),
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
        }
    }

    /// Probability of choosing the specular lobe, given F(θi).
    fn prob_specular(&self, f_i: f32) -> f32 {
        let s = f_i * self.specular_sampling_weight;
        let d = (1.0 - f_i) * (1.0 - self.specular_sampling_weight);
        s / (s + d)
    }

    fn diffuse(&self, ctx: &BsdfContext, f_i: f32, cos_o: f32) -> Vec3 {
        let rho = self.diffuse_reflectance.eval(ctx.uv);
        let inner = if self.nonlinear {
            rho * self.fdr_int
        } else {
            Vec3::splat(self.fdr_int)
        };
        let (f_o, ..) = fresnel_dielectric(cos_o, self.eta);
        rho / (Vec3::ONE - inner) * ((1.0 - f_i) * (1.0 - f_o) / (self.eta * self.eta))
    }
}

/// What the eight-lane kernel (`integrator/shade8.rs`) shades a plastic
/// with: the values its formulas compute from the parameters alone, each
/// rounded as there.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) struct PlasticConstants {
    /// The base's albedo ρ (what Russian roulette by reflectance reads).
    pub(crate) rho: Vec3,
    /// ρ / (1 − ρ_int), per channel: the factor of [`Plastic`]'s diffuse term.
    pub(crate) k: Vec3,
    pub(crate) specular: Vec3,
    pub(crate) eta: f32,
    /// 1 / η and η², as `fresnel_dielectric` and the diffuse term form them.
    pub(crate) inv_eta: f32,
    pub(crate) eta2: f32,
    pub(crate) specular_sampling_weight: f32,
}

impl Plastic {
    /// The kernel's constants, where both reflectances are constant (the
    /// kernel exists on x86-64 only).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    pub(crate) fn kernel_constants(&self) -> Option<PlasticConstants> {
        let (Texture::Constant(rho), Texture::Constant(specular)) =
            (&self.diffuse_reflectance, &self.specular_reflectance)
        else {
            return None;
        };
        let inner = if self.nonlinear {
            *rho * self.fdr_int
        } else {
            Vec3::splat(self.fdr_int)
        };
        Some(PlasticConstants {
            rho: *rho,
            k: *rho / (Vec3::ONE - inner),
            specular: *specular,
            eta: self.eta,
            inv_eta: 1.0 / self.eta,
            eta2: self.eta * self.eta,
            specular_sampling_weight: self.specular_sampling_weight,
        })
    }
}

/// Mitsuba's specular sampling weight s / (d + s) (½ when both are 0).
pub(super) fn sampling_weight(d_mean: f32, s_mean: f32) -> f32 {
    if d_mean + s_mean > 0.0 {
        s_mean / (d_mean + s_mean)
    } else {
        0.5
    }
}

/// The mean of a texture as Mitsuba's `Texture::mean` (channel average).
pub(super) fn mean(t: &Texture) -> f32 {
    let m = t.mean();
    (m.x + m.y + m.z) / 3.0
}

impl Bsdf for Plastic {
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
        let (f_i, ..) = fresnel_dielectric(wi.z, self.eta);
        self.diffuse(ctx, f_i, wo.z) * (FRAC_1_PI * wo.z)
    }

    fn pdf(&self, _: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let (f_i, ..) = fresnel_dielectric(wi.z, self.eta);
        (1.0 - self.prob_specular(f_i)) * warp::cosine_hemisphere_pdf(wo)
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let (f_i, ..) = fresnel_dielectric(wi.z, self.eta);
        let p_spec = self.prob_specular(f_i);
        if u_lobe < p_spec {
            return Some(BsdfSample {
                wo: reflect(wi),
                weight: self.specular_reflectance.eval(ctx.uv) * (f_i / p_spec),
                pdf: p_spec,
                delta: true,
                eta: 1.0,
            });
        }
        let wo = warp::square_to_cosine_hemisphere(u);
        let pdf = (1.0 - p_spec) * warp::cosine_hemisphere_pdf(wo);
        (pdf > 0.0).then(|| BsdfSample {
            wo,
            weight: self.diffuse(ctx, f_i, wo.z) / (1.0 - p_spec),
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

    fn as_plastic(&self) -> Option<&Plastic> {
        Some(self)
    }
}
