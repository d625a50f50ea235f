//! `spot`: a point light emitting in a cone along its local +z axis, with
//! Mitsuba 3's falloff: full intensity within `beam_width` of the axis,
//! then linear in the angle down to zero at `cutoff_angle`.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `intensity` | rgb / spectrum | 1 (W/sr, on the axis) |
//! | `cutoff_angle` | float (degrees) | 20 |
//! | `beam_width` | float (degrees) | 3/4 of `cutoff_angle` |
//! | `to_world` | transform | identity |
//!
//! ```
//! use glam::{Affine3A, Vec2, Vec3};
//! use quasar::scene::light::{Light, LightContext, SpotLight};
//! let spot = SpotLight::new(Affine3A::IDENTITY, Vec3::ONE, 20.0, 15.0);
//! let ctx = LightContext { shapes: &[], scene_center: Vec3::ZERO, scene_radius: 1.0, complete_light_pdfs: false };
//! let s = spot.sample_li(&ctx, Vec3::new(0.0, 0.0, 2.0), Vec2::ZERO).unwrap();
//! assert!((s.radiance.x - 0.25).abs() < 1e-6); // I / r² on the axis
//! assert!(spot.sample_li(&ctx, Vec3::new(0.0, 2.0, 0.1), Vec2::ZERO).is_none());
//! ```

use super::{luminance, Light, LightContext, LightSample};
use glam::{Affine3A, Vec2, Vec3};
use std::f32::consts::PI;

/// Mitsuba's spot light.
#[derive(Clone, Debug)]
pub struct SpotLight {
    position: Vec3,
    /// World to light (rotation part), for the angle to the axis.
    to_local: Affine3A,
    intensity: Vec3,
    cutoff: f32,
    cos_cutoff: f32,
    beam: f32,
    cos_beam: f32,
}

impl SpotLight {
    /// A spot placed by `to_world` (angles in degrees, `0 < beam_width ≤
    /// cutoff_angle` checked by the loader).
    pub fn new(to_world: Affine3A, intensity: Vec3, cutoff_deg: f32, beam_deg: f32) -> Self {
        let cutoff = cutoff_deg.to_radians();
        let beam = beam_deg.to_radians();
        SpotLight {
            position: to_world.transform_point3(Vec3::ZERO),
            to_local: to_world.inverse(),
            intensity,
            cutoff,
            cos_cutoff: cutoff.cos(),
            beam,
            cos_beam: beam.cos(),
        }
    }

    /// The falloff factor in [0, 1] for a direction leaving the light
    /// (world space).
    pub fn falloff(&self, w: Vec3) -> f32 {
        let local = self.to_local.transform_vector3(w).normalize_or_zero();
        let cos = local.z;
        if !(cos > self.cos_cutoff) {
            0.0
        } else if cos >= self.cos_beam {
            1.0
        } else {
            ((self.cutoff - cos.clamp(-1.0, 1.0).acos()) / (self.cutoff - self.beam))
                .clamp(0.0, 1.0)
        }
    }
}

impl Light for SpotLight {
    fn sample_li(&self, _: &LightContext, r: Vec3, _: Vec2) -> Option<LightSample> {
        let d = self.position - r;
        let d2 = d.length_squared();
        if !(d2 > 0.0) {
            return None;
        }
        let wi = d / d2.sqrt();
        let f = self.falloff(-wi);
        if !(f > 0.0) {
            return None;
        }
        Some(LightSample {
            wi,
            p: self.position,
            n: Vec3::ZERO,
            radiance: self.intensity * (f / d2),
            pdf: 1.0,
            delta: true,
            infinite: false,
        })
    }

    fn power(&self, _: &LightContext) -> f32 {
        // ∫ falloff dω = 2π [(1 − cos β) + ∫_β^γ (γ − θ)/(γ − β) sin θ dθ],
        // the ramp integral in closed form.
        let (b, g) = (self.beam, self.cutoff);
        // ∫_β^γ (γ − θ) sin θ dθ = (γ − β) cos β − (sin γ − sin β).
        let ramp = if g > b {
            ((g - b) * b.cos() - (g.sin() - b.sin())) / (g - b)
        } else {
            0.0
        };
        2.0 * PI * ((1.0 - b.cos()) + ramp) * luminance(self.intensity)
    }

    fn is_delta(&self) -> bool {
        true
    }

    fn is_infinite(&self) -> bool {
        false
    }
}
