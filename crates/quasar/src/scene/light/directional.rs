//! `directional`: light arriving from one direction with the same
//! irradiance everywhere (a distant sun), as Mitsuba 3's plugin.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `irradiance` | rgb / spectrum | 1 (W/m², on a surface facing the light) |
//! | `direction` | vector: where the light travels | — |
//! | `to_world` | transform: the light travels along local +z | identity |
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::light::{DirectionalLight, Light, LightContext};
//! let sun = DirectionalLight::new(Vec3::new(0.0, 0.0, -1.0), Vec3::splat(2.0));
//! let ctx = LightContext { shapes: &[], scene_center: Vec3::ZERO, scene_radius: 1.0, complete_light_pdfs: false };
//! let s = sun.sample_li(&ctx, Vec3::ZERO, Vec2::ZERO).unwrap();
//! assert_eq!(s.wi, Vec3::Z);
//! assert_eq!(s.radiance, Vec3::splat(2.0));
//! ```

use super::{luminance, Light, LightContext, LightSample};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Mitsuba's directional emitter.
#[derive(Clone, Debug)]
pub struct DirectionalLight {
    /// Unit direction in which the light travels.
    pub direction: Vec3,
    /// Irradiance on a surface perpendicular to `direction`.
    pub irradiance: Vec3,
}

impl DirectionalLight {
    /// Light travelling along `direction` (normalized here).
    pub fn new(direction: Vec3, irradiance: Vec3) -> Self {
        DirectionalLight {
            direction: direction.normalize(),
            irradiance,
        }
    }
}

impl Light for DirectionalLight {
    fn sample_li(&self, ctx: &LightContext, r: Vec3, _: Vec2) -> Option<LightSample> {
        let wi = -self.direction;
        let far = 2.0 * ctx.scene_radius + (r - ctx.scene_center).length();
        Some(LightSample {
            wi,
            p: r + wi * far,
            n: self.direction,
            radiance: self.irradiance,
            pdf: 1.0,
            delta: true,
            infinite: true,
        })
    }

    fn power(&self, ctx: &LightContext) -> f32 {
        // Flux through the scene's bounding sphere: E · π R².
        let r = ctx.scene_radius.max(1e-3);
        PI * r * r * luminance(self.irradiance)
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn is_infinite(&self) -> bool {
        true
    }
}
