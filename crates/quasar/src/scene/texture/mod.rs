//! Textures: colours that vary over a surface's uv coordinates, usable
//! wherever Mitsuba 3 accepts a texture (reflectances, roughness).
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::texture::Texture;
//! let t = Texture::from(Vec3::new(0.2, 0.4, 0.6));
//! assert_eq!(t.eval(Vec2::new(0.3, 0.9)), Vec3::new(0.2, 0.4, 0.6));
//! assert!((t.eval_1(Vec2::ZERO) - 0.4).abs() < 1e-6);
//! ```

use glam::{Vec2, Vec3};

/// A texture: an RGB value per uv coordinate.
#[derive(Clone, Debug)]
pub enum Texture {
    /// The same colour everywhere (`rgb`, `spectrum`, or a plain float).
    Constant(Vec3),
}

impl Texture {
    /// The colour at `uv`.
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        let _ = uv;
        match self {
            Texture::Constant(c) => *c,
        }
    }

    /// A scalar at `uv` (the channel mean, as Mitsuba's `eval_1` for RGB).
    #[inline]
    pub fn eval_1(&self, uv: Vec2) -> f32 {
        let c = self.eval(uv);
        (c.x + c.y + c.z) / 3.0
    }

    /// The texture's average colour over [0, 1]² (for light power and
    /// albedo estimates).
    pub fn mean(&self) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
        }
    }

    /// The largest value any channel takes.
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_element(),
        }
    }

    /// True when the texture does not vary.
    pub fn is_constant(&self) -> bool {
        matches!(self, Texture::Constant(_))
    }
}

impl From<Vec3> for Texture {
    fn from(c: Vec3) -> Self {
        Texture::Constant(c)
    }
}

impl From<f32> for Texture {
    fn from(v: f32) -> Self {
        Texture::Constant(Vec3::splat(v))
    }
}
