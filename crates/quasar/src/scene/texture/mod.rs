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

mod bitmap;
mod checkerboard;

pub use bitmap::{BitmapTexture, FilterType, WrapMode};
pub use checkerboard::Checkerboard;

use glam::{Mat4, Vec2, Vec3};
use std::sync::Arc;

/// A texture: an RGB value per uv coordinate.
#[derive(Clone, Debug)]
pub enum Texture {
    /// The same colour everywhere (`rgb`, `spectrum`, or a plain float).
    Constant(Vec3),
    /// An image (`bitmap`).
    Bitmap(Arc<BitmapTexture>),
    /// Mitsuba's `checkerboard`.
    Checkerboard(Checkerboard),
}

/// A 2D affine map of uv coordinates (Mitsuba's `to_uv`): `uv' = A uv + b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// Rows of the linear part.
    pub a: [[f32; 2]; 2],
    /// Translation.
    pub b: [f32; 2],
}

impl UvTransform {
    /// The identity.
    pub const IDENTITY: UvTransform = UvTransform {
        a: [[1.0, 0.0], [0.0, 1.0]],
        b: [0.0, 0.0],
    };

    /// The 2D part of a 4×4 transform as Mitsuba takes it: rows and columns
    /// x, y and the translation column (z is dropped).
    pub fn from_mat4(m: &Mat4) -> Self {
        let e = |r: usize, c: usize| m.col(c)[r];
        UvTransform {
            a: [[e(0, 0), e(0, 1)], [e(1, 0), e(1, 1)]],
            b: [e(0, 3), e(1, 3)],
        }
    }

    /// Applies the map.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        Vec2::new(
            self.a[0][0] * uv.x + self.a[0][1] * uv.y + self.b[0],
            self.a[1][0] * uv.x + self.a[1][1] * uv.y + self.b[1],
        )
    }
}

impl Texture {
    /// The colour at `uv`.
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap(b) => b.eval(uv),
            Texture::Checkerboard(c) => c.eval(uv),
        }
    }

    /// A scalar at `uv`, as Mitsuba's `eval_1`: the luminance of a bitmap's
    /// colour (Mitsuba 3.9.1's `bitmap`), the channel mean otherwise (its
    /// `srgb` constants). The two agree on grey textures.
    #[inline]
    pub fn eval_1(&self, uv: Vec2) -> f32 {
        let c = self.eval(uv);
        match self {
            Texture::Bitmap(_) => crate::scene::light::luminance(c),
            _ => (c.x + c.y + c.z) / 3.0,
        }
    }

    /// The texture's average colour over [0, 1]² (for light power and
    /// albedo estimates).
    pub fn mean(&self) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap(b) => b.mean(),
            // Equal areas of both colours over any whole period.
            Texture::Checkerboard(c) => 0.5 * (c.color0 + c.color1),
        }
    }

    /// The largest value any channel takes.
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_element(),
            Texture::Bitmap(b) => b.max_value(),
            Texture::Checkerboard(c) => c.color0.max(c.color1).max_element(),
        }
    }

    /// True when the texture does not vary.
    #[inline]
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
