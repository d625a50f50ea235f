//! `dielectric`: a smooth interface between two dielectrics (glass, water):
//! Fresnel-weighted mirror reflection and refraction, total internal
//! reflection.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `int_ior` | float or name | 1.5046 (bk7) |
//! | `ext_ior` | float or name | 1.000277 (air) |
//! | `specular_reflectance` | texture or rgb | 1 |
//! | `specular_transmittance` | texture or rgb | 1 |

use super::fresnel::fresnel_dielectric;
use super::{reflect, Bsdf, BsdfContext, BsdfSample, TransportMode};
use crate::scene::texture::Texture;
use glam::{Vec2, Vec3};

/// Smooth dielectric; the lobe is chosen with probability equal to its
/// Fresnel weight, so sample weights carry only the colour multipliers.
#[derive(Clone, Debug)]
pub struct SmoothDielectric {
    /// Relative index: interior over exterior.
    pub eta: f32,
    /// Reflection multiplier.
    pub specular_reflectance: Texture,
    /// Transmission multiplier.
    pub specular_transmittance: Texture,
}

impl SmoothDielectric {
    /// A clear dielectric with the given interior and exterior indices.
    pub fn new(int_ior: f32, ext_ior: f32) -> Self {
        SmoothDielectric {
            eta: int_ior / ext_ior,
            specular_reflectance: Vec3::ONE.into(),
            specular_transmittance: Vec3::ONE.into(),
        }
    }
}

impl Bsdf for SmoothDielectric {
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
        let (r, cos_t, eta_it, eta_ti) = fresnel_dielectric(wi.z, self.eta);
        if u_lobe < r {
            Some(BsdfSample {
                wo: reflect(wi),
                weight: self.specular_reflectance.eval(ctx.uv),
                pdf: r,
                delta: true,
                eta: 1.0,
            })
        } else {
            // Refraction (Snell): wo = -eta_ti wi + (eta_ti cos_i + cos_t) n.
            let wo = Vec3::new(-eta_ti * wi.x, -eta_ti * wi.y, cos_t);
            // Radiance is compressed into the narrower cone of the denser
            // medium (Veach 1997, §5.2): scale by (eta_ti)².
            let factor = match ctx.mode {
                TransportMode::Radiance => eta_ti * eta_ti,
                TransportMode::Importance => 1.0,
            };
            Some(BsdfSample {
                wo,
                weight: self.specular_transmittance.eval(ctx.uv) * factor,
                pdf: 1.0 - r,
                delta: true,
                eta: eta_it,
            })
        }
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn albedo(&self, _: &BsdfContext) -> Vec3 {
        Vec3::ONE
    }
}
