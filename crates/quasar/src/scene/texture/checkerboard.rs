//! `checkerboard`: two colours alternating over the unit square, as Mitsuba
//! 3's plugin.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `color0` | rgb / spectrum | 0.4 |
//! | `color1` | rgb / spectrum | 0.2 |
//! | `to_uv` | transform of the uv coordinates | identity |
//!
//! After `to_uv`, a point whose fractional parts are both above ½ or both
//! at most ½ gets `color0`, otherwise `color1`: 2 × 2 squares per unit.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::texture::{Checkerboard, UvTransform};
//! let c = Checkerboard { color0: Vec3::ONE, color1: Vec3::ZERO, to_uv: UvTransform::IDENTITY };
//! assert_eq!(c.eval(Vec2::new(0.25, 0.25)), Vec3::ONE);
//! assert_eq!(c.eval(Vec2::new(0.75, 0.25)), Vec3::ZERO);
//! ```

use super::UvTransform;
use glam::{Vec2, Vec3};

/// Mitsuba's checkerboard texture.
#[derive(Clone, Debug)]
pub struct Checkerboard {
    /// Colour of the squares at the origin.
    pub color0: Vec3,
    /// Colour of the other squares.
    pub color1: Vec3,
    /// uv transform.
    pub to_uv: UvTransform,
}

impl Checkerboard {
    /// The colour at `uv` (before `to_uv`).
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        let p = self.to_uv.apply(uv);
        let fx = p.x - p.x.floor() > 0.5;
        let fy = p.y - p.y.floor() > 0.5;
        if fx == fy {
            self.color0
        } else {
            self.color1
        }
    }
}
