//! `point`: an isotropic point light.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `intensity` | rgb | 1 (W/sr) |
//! | `position` or `to_world` | point / transform | origin |

use super::{luminance, Light, LightContext, LightSample};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Radiant intensity `I` from a point: irradiance `I cos θ / r²`.
#[derive(Clone, Debug)]
pub struct PointLight {
    /// Position.
    pub position: Vec3,
    /// Radiant intensity.
    pub intensity: Vec3,
}

impl Light for PointLight {
    fn sample_li(&self, _: &LightContext, r: Vec3, _: Vec2) -> Option<LightSample> {
        let d = self.position - r;
        let d2 = d.length_squared();
        if d2 <= 0.0 {
            return None;
        }
        Some(LightSample {
            wi: d / d2.sqrt(),
            p: self.position,
            n: Vec3::ZERO,
            // The delta pdf is 1; the 1/r² of the solid angle goes here.
            radiance: self.intensity / d2,
            pdf: 1.0,
            delta: true,
            infinite: false,
        })
    }

    fn power(&self, _: &LightContext) -> f32 {
        4.0 * PI * luminance(self.intensity)
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn is_infinite(&self) -> bool {
        false
    }
}
