//! `thindielectric`: a thin dielectric sheet (a window pane) whose two
//! parallel interfaces are not modelled as geometry: light is reflected
//! with the reflectance of the sheet summed over its internal
//! reflections, R' = R + T R T + T R³ T + … = 2R / (1 + R), or passes
//! straight through (no refraction offset).
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `int_ior` | float or name | 1.5046 (bk7) |
//! | `ext_ior` | float or name | 1.000277 (air) |
//! | `specular_reflectance` | texture or rgb | 1 |
//! | `specular_transmittance` | texture or rgb | 1 |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, ThinDielectric};
//! let pane = ThinDielectric::new(1.5, 1.0);
//! let wi = Vec3::new(0.0, 0.6, -0.8);
//! let s = pane.sample(&BsdfContext::default(), wi, 0.99, Vec2::ZERO).unwrap();
//! assert_eq!(s.wo, -wi); // transmitted, undeviated
//! ```

use super::fresnel::fresnel_dielectric;
use super::{reflect, Bsdf, BsdfContext, BsdfSample};
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};

/// A thin dielectric sheet (two-sided).
#[derive(Clone, Debug)]
pub struct ThinDielectric {
    /// Relative index: sheet over surroundings.
    pub eta: f32,
    /// Reflection multiplier.
    pub specular_reflectance: Texture,
    /// Transmission multiplier.
    pub specular_transmittance: Texture,
}

impl ThinDielectric {
    /// A clear sheet of index `int_ior` in a medium of index `ext_ior`.
    pub fn new(int_ior: f32, ext_ior: f32) -> Self {
        ThinDielectric {
            eta: int_ior / ext_ior,
            specular_reflectance: Vec3::ONE.into(),
            specular_transmittance: Vec3::ONE.into(),
        }
    }

    /// Reflectance of the sheet, internal reflections included.
    pub fn reflectance(&self, cos_i: f32) -> f32 {
        let (r, ..) = fresnel_dielectric(cos_i.abs(), self.eta);
        2.0 * r / (1.0 + r)
    }
}

impl Bsdf for ThinDielectric {
    fn reads_uv(&self) -> bool {
        !self.specular_reflectance.is_constant() || !self.specular_transmittance.is_constant()
    }

    fn eval(&self, _: &BsdfContext, _: Vec3, _: Vec3) -> Vec3 {
        Vec3::ZERO
    }

    fn pdf(&self, _: &BsdfContext, _: Vec3, _: Vec3) -> f32 {
        0.0
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, _: Vec2) -> Option<BsdfSample> {
        if wi.z == 0.0 {
            return None;
        }
        let r = self.reflectance(wi.z);
        let (wo, weight, pdf) = if u_lobe <= r {
            (reflect(wi), self.specular_reflectance.eval(ctx.uv), r)
        } else {
            (-wi, self.specular_transmittance.eval(ctx.uv), 1.0 - r)
        };
        Some(BsdfSample {
            wo,
            weight,
            pdf,
            delta: true,
            eta: 1.0,
        })
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn straight_transmittance(&self, ctx: &BsdfContext, cos_i: f32) -> Option<Vec3> {
        // `sample`'s transmission: weight T over probability 1 − R'.
        Some(self.specular_transmittance.eval(ctx.uv) * (1.0 - self.reflectance(cos_i)))
    }

    fn albedo(&self, _: &BsdfContext) -> Vec3 {
        Vec3::ONE
    }
}
