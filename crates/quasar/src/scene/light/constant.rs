//! `constant`: uniform radiance from every direction at infinity.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `radiance` | rgb | 1 |

use super::{luminance, Light, LightContext, LightSample};
use crate::sampling::warp;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A constant environment, sampled uniformly over the sphere (as Mitsuba).
#[derive(Clone, Debug)]
pub struct ConstantEnvironment {
    /// Radiance.
    pub radiance: Vec3,
}

impl Light for ConstantEnvironment {
    fn sample_li(&self, ctx: &LightContext, r: Vec3, u: Vec2) -> Option<LightSample> {
        let wi = warp::square_to_uniform_sphere(u);
        let far = 2.0 * ctx.scene_radius + (r - ctx.scene_center).length();
        Some(LightSample {
            wi,
            p: r + wi * far,
            n: Vec3::ZERO,
            radiance: self.radiance,
            pdf: warp::uniform_sphere_pdf(),
            delta: false,
            infinite: true,
        })
    }

    fn pdf_li(&self, _: &LightContext, _: Vec3, _: Vec3, _: Vec3) -> f32 {
        warp::uniform_sphere_pdf()
    }

    fn environment(&self, _: Vec3) -> Vec3 {
        self.radiance
    }

    fn power(&self, ctx: &LightContext) -> f32 {
        // Flux through the scene's bounding sphere: π L · 4π R².
        let r = ctx.scene_radius.max(1e-3);
        PI * luminance(self.radiance) * 4.0 * PI * r * r
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn is_infinite(&self) -> bool {
        true
    }

    fn is_constant_environment(&self) -> bool {
        true
    }
}
