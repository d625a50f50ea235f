//! `area`: a diffuse emitter on a shape, emitting on the side its normal
//! faces.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `radiance` | rgb | 1 |

use super::{luminance, Light, LightContext, LightSample};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Constant radiance over a shape's front side.
#[derive(Clone, Debug)]
pub struct AreaLight {
    /// Index of the shape in the scene.
    pub shape: u32,
    /// Emitted radiance.
    pub radiance: Vec3,
}

impl Light for AreaLight {
    #[inline]
    fn sample_li(&self, ctx: &LightContext, r: Vec3, u: Vec2) -> Option<LightSample> {
        let shape = &ctx.shapes[self.shape as usize];
        let s = shape.sample_from(r, u)?;
        let d = s.p - r;
        let dist = s.dist;
        // pdf in (0, ∞): two comparisons (NaN fails both).
        if dist <= 0.0 || !(s.pdf > 0.0 && s.pdf < f32::INFINITY) {
            return None;
        }
        let wi = d / dist;
        let radiance = if s.n.dot(-wi) > 0.0 {
            self.radiance
        } else {
            Vec3::ZERO
        };
        Some(LightSample {
            wi,
            p: s.p,
            n: s.n,
            radiance,
            pdf: s.pdf,
            delta: false,
            infinite: false,
        })
    }

    fn pdf_li(&self, ctx: &LightContext, r: Vec3, p: Vec3, n: Vec3) -> f32 {
        ctx.shapes[self.shape as usize].pdf_from(r, p, n)
    }

    fn radiance(&self, n: Vec3, w: Vec3) -> Vec3 {
        if n.dot(w) > 0.0 {
            self.radiance
        } else {
            Vec3::ZERO
        }
    }

    fn power(&self, ctx: &LightContext) -> f32 {
        PI * ctx.shapes[self.shape as usize].area() * luminance(self.radiance)
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn is_infinite(&self) -> bool {
        false
    }

    fn as_area(&self) -> Option<&AreaLight> {
        Some(self)
    }
}
