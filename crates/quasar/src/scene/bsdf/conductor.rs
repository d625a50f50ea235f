//! `conductor`: a smooth metal, a perfect mirror by default.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `material` | string: a name of [`super::conductor_ior`] or `none` | `none` (reflectance 1) |
//! | `eta`, `k` | texture or rgb | 0, 1 (with `material="none"`) |
//! | `specular_reflectance` | texture or rgb | 1 |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{conductor_ior, Bsdf, BsdfContext, SmoothConductor};
//! let (eta, k) = conductor_ior::lookup("Ag").unwrap();
//! let silver = SmoothConductor::new(eta, k, Vec3::ONE);
//! let s = silver.sample(&BsdfContext::default(), Vec3::Z, 0.5, Vec2::splat(0.5)).unwrap();
//! assert!(s.delta && s.wo == Vec3::Z && s.weight.min_element() > 0.9);
//! ```

use super::fresnel::fresnel_conductor_rgb;
use super::{reflect, Bsdf, BsdfContext, BsdfSample};
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};

/// Mirror reflection weighted by the conductor Fresnel term per channel.
#[derive(Clone, Debug)]
pub struct SmoothConductor {
    /// Real part of the relative index per channel.
    pub eta: Texture,
    /// Imaginary part (absorption) per channel.
    pub k: Texture,
    /// Extra multiplier.
    pub specular_reflectance: Texture,
}

impl SmoothConductor {
    /// A conductor of complex index `eta + i k`.
    pub fn new(
        eta: impl Into<Texture>,
        k: impl Into<Texture>,
        specular_reflectance: impl Into<Texture>,
    ) -> Self {
        SmoothConductor {
            eta: eta.into(),
            k: k.into(),
            specular_reflectance: specular_reflectance.into(),
        }
    }

    /// Mitsuba's default conductor: a perfect mirror (eta 0, k 1).
    pub fn mirror(specular_reflectance: impl Into<Texture>) -> Self {
        SmoothConductor::new(Vec3::ZERO, Vec3::ONE, specular_reflectance)
    }

    fn fresnel(&self, ctx: &BsdfContext, cos: f32) -> Vec3 {
        fresnel_conductor_rgb(cos, self.eta.eval(ctx.uv), self.k.eval(ctx.uv))
    }
}

impl Bsdf for SmoothConductor {
    fn reflects_only(&self) -> bool {
        true
    }

    fn reads_uv(&self) -> bool {
        !self.eta.is_constant() || !self.k.is_constant() || !self.specular_reflectance.is_constant()
    }

    fn eval(&self, _: &BsdfContext, _: Vec3, _: Vec3) -> Vec3 {
        Vec3::ZERO
    }

    fn pdf(&self, _: &BsdfContext, _: Vec3, _: Vec3) -> f32 {
        0.0
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, _: f32, _: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wo: reflect(wi),
            weight: self.specular_reflectance.eval(ctx.uv) * self.fresnel(ctx, wi.z),
            pdf: 1.0,
            delta: true,
            eta: 1.0,
        })
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn albedo(&self, ctx: &BsdfContext) -> Vec3 {
        self.specular_reflectance.eval(ctx.uv) * self.fresnel(ctx, 1.0)
    }
}
