//! `bitmap`: an image texture, looked up as Mitsuba 3 does.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `filename` | string (PNG, EXR, HDR, PFM) | required |
//! | `filter_type` | `bilinear` or `nearest` | `bilinear` |
//! | `wrap_mode` | `repeat`, `mirror` or `clamp` | `repeat` |
//! | `raw` | boolean: keep 8/16-bit values as stored (no sRGB decoding) | false |
//! | `to_uv` | transform of the uv coordinates | identity |
//!
//! Texel `(i, j)` (row `j` from the top of the file) has its centre at
//! `uv = ((i + ½) / W, (j + ½) / H)`: `v = 0` is the image's top edge.
//! Bilinear filtering interpolates the four nearest texel centres, after
//! the wrap mode has mapped their indices into the image. PNG values are
//! decoded from sRGB to linear before filtering (unless `raw`).
//!
//! ```
//! use glam::Vec2;
//! use quasar::scene::texture::{BitmapTexture, FilterType, UvTransform, WrapMode};
//! let t = BitmapTexture::new(2, 1, vec![[0.0; 3], [1.0; 3]], FilterType::Bilinear,
//!                            WrapMode::Clamp, UvTransform::IDENTITY);
//! assert_eq!(t.eval(Vec2::new(0.5, 0.5)).x, 0.5);
//! assert_eq!(t.eval(Vec2::new(0.9, 0.5)).x, 1.0);
//! ```

use super::UvTransform;
use glam::{Vec2, Vec3};

/// Texel lookup between texel centres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterType {
    /// Interpolate the four nearest texels.
    Bilinear,
    /// The texel containing the point.
    Nearest,
}

/// What lies outside [0, 1]².
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    /// Periodic.
    Repeat,
    /// Periodic with every other copy mirrored.
    Mirror,
    /// The edge texels extend outwards.
    Clamp,
}

impl FilterType {
    /// Parses Mitsuba's name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "bilinear" => Some(FilterType::Bilinear),
            "nearest" => Some(FilterType::Nearest),
            _ => None,
        }
    }
}

impl WrapMode {
    /// Parses Mitsuba's name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "repeat" => Some(WrapMode::Repeat),
            "mirror" => Some(WrapMode::Mirror),
            "clamp" => Some(WrapMode::Clamp),
            _ => None,
        }
    }

    /// Maps texel index `i` (any integer) into [0, n).
    #[inline]
    pub fn wrap(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        (match self {
            WrapMode::Clamp => i.clamp(0, n - 1),
            WrapMode::Repeat => i.rem_euclid(n),
            WrapMode::Mirror => {
                let k = i.rem_euclid(2 * n);
                if k < n {
                    k
                } else {
                    2 * n - 1 - k
                }
            }
        }) as usize
    }
}

/// A linear RGB image with its lookup settings.
#[derive(Clone, Debug)]
pub struct BitmapTexture {
    width: usize,
    height: usize,
    /// Row-major, top row first.
    pixels: Vec<[f32; 3]>,
    filter: FilterType,
    wrap: WrapMode,
    to_uv: UvTransform,
    mean: Vec3,
    max: f32,
}

impl BitmapTexture {
    /// A texture from `width × height` linear RGB pixels (top row first).
    pub fn new(
        width: usize,
        height: usize,
        pixels: Vec<[f32; 3]>,
        filter: FilterType,
        wrap: WrapMode,
        to_uv: UvTransform,
    ) -> Self {
        assert!(width > 0 && height > 0 && pixels.len() == width * height);
        let sum = pixels
            .iter()
            .fold(glam::DVec3::ZERO, |a, p| a + Vec3::from(*p).as_dvec3());
        let mean = (sum / pixels.len() as f64).as_vec3();
        let max = pixels
            .iter()
            .flat_map(|p| p.iter().copied())
            .fold(0.0f32, f32::max);
        BitmapTexture {
            width,
            height,
            pixels,
            filter,
            wrap,
            to_uv,
            mean,
            max,
        }
    }

    /// Width and height in texels.
    pub fn resolution(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    #[inline]
    fn texel(&self, i: i64, j: i64) -> Vec3 {
        let x = self.wrap.wrap(i, self.width);
        let y = self.wrap.wrap(j, self.height);
        Vec3::from(self.pixels[y * self.width + x])
    }

    /// The filtered colour at `uv` (before `to_uv`).
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        let uv = self.to_uv.apply(uv);
        let (w, h) = (self.width as f32, self.height as f32);
        match self.filter {
            FilterType::Nearest => {
                let i = (uv.x * w).floor() as i64;
                let j = (uv.y * h).floor() as i64;
                self.texel(i, j)
            }
            FilterType::Bilinear => {
                let x = uv.x * w - 0.5;
                let y = uv.y * h - 0.5;
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = (x - x0, y - y0);
                let (i, j) = (x0 as i64, y0 as i64);
                let top = self.texel(i, j) * (1.0 - fx) + self.texel(i + 1, j) * fx;
                let bottom = self.texel(i, j + 1) * (1.0 - fx) + self.texel(i + 1, j + 1) * fx;
                top * (1.0 - fy) + bottom * fy
            }
        }
    }

    /// Mean of the texels.
    pub fn mean(&self) -> Vec3 {
        self.mean
    }

    /// Largest channel value of any texel.
    pub fn max_value(&self) -> f32 {
        self.max
    }
}
