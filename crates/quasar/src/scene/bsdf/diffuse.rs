//! `diffuse`: the Lambertian BSDF (one-sided, as Mitsuba's).
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `reflectance` | texture or rgb | 0.5 |

use super::{Bsdf, BsdfContext, BsdfSample};
use crate::sampling::warp;
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// Lambertian reflection f = ρ/π, sampled by the cosine-weighted hemisphere.
#[derive(Clone, Debug)]
pub struct Diffuse {
    /// Albedo ρ.
    pub reflectance: Texture,
}

impl Diffuse {
    /// A diffuse BSDF with albedo `reflectance`.
    pub fn new(reflectance: impl Into<Texture>) -> Self {
        Diffuse {
            reflectance: reflectance.into(),
        }
    }
}

impl Bsdf for Diffuse {
    fn reflects_only(&self) -> bool {
        true
    }

    fn reads_uv(&self) -> bool {
        !self.reflectance.is_constant()
    }

    #[inline]
    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        self.reflectance.eval(ctx.uv) * (FRAC_1_PI * wo.z)
    }

    #[inline]
    fn pdf(&self, _: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        warp::cosine_hemisphere_pdf(wo)
    }

    #[inline]
    fn sample(&self, ctx: &BsdfContext, wi: Vec3, _: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let wo = warp::square_to_cosine_hemisphere(u);
        let pdf = warp::cosine_hemisphere_pdf(wo);
        (pdf > 0.0).then_some(BsdfSample {
            wo,
            weight: self.reflectance.eval(ctx.uv),
            pdf,
            delta: false,
            eta: 1.0,
        })
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn albedo(&self, ctx: &BsdfContext) -> Vec3 {
        self.reflectance.eval(ctx.uv)
    }

    fn is_diffuse(&self) -> bool {
        true
    }

    fn as_diffuse(&self) -> Option<&Diffuse> {
        Some(self)
    }
}
