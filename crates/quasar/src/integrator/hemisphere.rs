//! `--hemisphere`: how directions are drawn at diffuse surfaces.
//!
//! The lecture's Monte Carlo estimate of the reflected radiance,
//! L = (1/N) Σ f(ω) L(ω) cos θ / p(ω), holds for any density p that covers
//! the hemisphere; the choice changes the variance only. `cosine`
//! (p = cos θ / π, the diffuse BSDF's own sampling, the default) cancels
//! the cosine; `uniform` (p = 1 / 2π) does not. Other BSDFs are always
//! sampled by their own routine.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::integrator::hemisphere::Hemisphere;
//! use quasar::scene::bsdf::{BsdfContext, Diffuse};
//! let bsdf = Diffuse::new(Vec3::splat(0.5));
//! let ctx = BsdfContext::default();
//! let wi = Vec3::Z;
//! let s = Hemisphere::Uniform.sample(&bsdf, &ctx, wi, 0.0, Vec2::new(0.3, 0.6)).unwrap();
//! // weight = f cos / p with p = 1/(2π): 0.5/π · cos θ · 2π.
//! assert!((s.weight.x - s.wo.z).abs() < 1e-5);
//! assert_eq!(Hemisphere::Uniform.pdf(&bsdf, &ctx, wi, s.wo), s.pdf);
//! ```

use crate::sampling::warp;
use crate::scene::bsdf::{Bsdf, BsdfContext, BsdfSample};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// The direction density used at diffuse surfaces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Hemisphere {
    /// Cosine-weighted (the BSDF's own sampling).
    #[default]
    Cosine,
    /// Uniform over the hemisphere on the side of `wi`.
    Uniform,
}

impl Hemisphere {
    /// Parses `cosine` or `uniform`.
    pub fn parse(s: &str) -> Option<Hemisphere> {
        match s {
            "cosine" => Some(Hemisphere::Cosine),
            "uniform" => Some(Hemisphere::Uniform),
            _ => None,
        }
    }

    /// The switch's name.
    pub fn name(self) -> &'static str {
        match self {
            Hemisphere::Cosine => "cosine",
            Hemisphere::Uniform => "uniform",
        }
    }

    #[inline]
    fn applies<B: Bsdf + ?Sized>(self, bsdf: &B) -> bool {
        self == Hemisphere::Uniform && bsdf.is_diffuse()
    }

    /// Samples the direction of the next segment: the BSDF's own routine,
    /// or this strategy's density at a diffuse surface.
    #[inline]
    pub fn sample<B: Bsdf + ?Sized>(
        self,
        bsdf: &B,
        ctx: &BsdfContext,
        wi: Vec3,
        u_lobe: f32,
        u_dir: Vec2,
    ) -> Option<BsdfSample> {
        if !self.applies(bsdf) {
            return bsdf.sample(ctx, wi, u_lobe, u_dir);
        }
        let mut wo = warp::square_to_uniform_hemisphere(u_dir);
        if wi.z < 0.0 {
            wo.z = -wo.z;
        }
        let f = bsdf.eval(ctx, wi, wo);
        if f == Vec3::ZERO {
            return None;
        }
        let pdf = 0.5 * FRAC_1_PI;
        Some(BsdfSample {
            wo,
            weight: f / pdf,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }

    /// `(bsdf.eval(..), self.pdf(bsdf, ..))` in one call, so that BSDFs
    /// share the work of the two ([`Bsdf::eval_pdf`]).
    #[inline]
    pub fn eval_pdf<B: Bsdf + ?Sized>(
        self,
        bsdf: &B,
        ctx: &BsdfContext,
        wi: Vec3,
        wo: Vec3,
    ) -> (Vec3, f32) {
        if !self.applies(bsdf) {
            return bsdf.eval_pdf(ctx, wi, wo);
        }
        (bsdf.eval(ctx, wi, wo), self.pdf(bsdf, ctx, wi, wo))
    }

    /// The density [`Hemisphere::sample`] has at `wo` (for MIS).
    #[inline]
    pub fn pdf<B: Bsdf + ?Sized>(self, bsdf: &B, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if !self.applies(bsdf) {
            return bsdf.pdf(ctx, wi, wo);
        }
        if wi.z * wo.z > 0.0 {
            0.5 * FRAC_1_PI
        } else {
            0.0
        }
    }
}
