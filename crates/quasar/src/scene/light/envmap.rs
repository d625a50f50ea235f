//! `envmap`: radiance at infinity from a latitude-longitude image, with
//! Mitsuba 3's conventions, importance-sampled by luminance.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `filename` | string (EXR, HDR, PNG, PFM) | required |
//! | `scale` | float | 1 |
//! | `to_world` | transform (a rotation) | identity |
//!
//! Conventions (Mitsuba 3's `envmap`): a local direction `v` has
//! `u = atan2(v.x, −v.z) / 2π` and `t = acos(v.y) / π`: `+y` is the top
//! row, the image's left edge (`u = 0`) is `−z`, `u = ¼` is `+x` and the
//! centre (`u = ½`) is `+z`. Radiance is the bilinear interpolation of the texels:
//! column `i`'s centre at `u = (i + ½) / W` (periodic), row `j` at
//! `t = j / (H − 1)` (the first and last rows lie on the poles), times
//! `scale`.
//!
//! Sampling: the bilinear patches between texel centres (`W × (H − 1)`)
//! are chosen with probability proportional to their mean luminance times
//! their solid angle (a piecewise-constant 2D distribution over luminance ×
//! sin θ, [`Distribution2D`]). Within the patch, parameterized by `φ` and
//! `cos θ` (so that area there is solid angle), the direction has the
//! density of the bilinear interpolation of the four corner texels'
//! luminances ([`warp::square_to_bilinear`]): the density per unit solid
//! angle follows the luminance inside a patch as well as across patches, so
//! a patch with one bright corner (the edge of a sun) is not sampled evenly.
//!
//! MIS compensation (Karlík, Šik, Vévoda, Skřivan and Křivánek 2019, "MIS
//! compensation: optimizing sampling techniques in multiple importance
//! sampling"): the luminance the sampling follows is `max(0, L − L̄)`, L̄
//! the map's mean over the sphere, so that light samples go where the map
//! is brighter than what BSDF sampling, the other technique of the MIS
//! mixture, already covers evenly. The density is then zero where the map
//! is at most its mean: BSDF sampling alone estimates those directions
//! (their MIS weight is 1, with `mis = off` too), and an integrator without
//! BSDF samples asks for the full density instead
//! ([`LightContext::complete_light_pdfs`]; `direct` with `bsdf_samples = 0`,
//! `path` with `mis_compensation = false`). A map with no texel above its
//! mean (a constant one) keeps the full density. At 16 spp the relMSE falls
//! by 47 % on `scenes/envmap-hdr.xml`, 26 % on `scenes/matpreview-diffuse.xml`,
//! 21 % on matpreview and 46 % on `scenes/lights-textures.xml`
//! (`docs/performance.md`, "MIS compensation").
//!
//! Receivers of known normal (`envmap_cosine`, [`EnvironmentMap::table`]):
//! at a reflecting surface, light samples follow the sampled luminance
//! times the clamped cosine to the normal, exactly for the largest planes
//! ([`EnvironmentMap::add_plane`]), per block of patches for cells of
//! normals elsewhere ([`super::normal_tables`]); BSDF sampling takes what
//! a table leaves out.
//!
//! ```
//! use glam::{Affine3A, Vec2, Vec3};
//! use quasar::scene::light::{EnvironmentMap, Light, LightContext};
//! let env = EnvironmentMap::new(4, 3, vec![[1.0; 3]; 12], 2.0, Affine3A::IDENTITY);
//! assert_eq!(env.environment(Vec3::Y), Vec3::splat(2.0));
//! let ctx = LightContext { shapes: &[], scene_center: Vec3::ZERO, scene_radius: 1.0, complete_light_pdfs: false };
//! let s = env.sample_li(&ctx, Vec3::ZERO, Vec2::new(0.3, 0.6)).unwrap();
//! assert!((s.pdf - 1.0 / (4.0 * std::f32::consts::PI)).abs() < 1e-5);
//! ```

use super::normal_tables::{BlockGrid, NormalTable, NormalTables, CELLS};
use super::{equirect, luminance, Light, LightContext, LightSample};
use crate::sampling::distribution::{prefetch, Distribution2D};
use crate::sampling::warp;
use glam::{Affine3A, Mat3, Vec2, Vec3, Vec4};
use std::f32::consts::PI;
use std::sync::OnceLock;

/// Mitsuba's environment map emitter.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    /// Linear RGB texels × scale and the luminance the sampling follows
    /// (clamped at 0; less the map's mean where compensated) in the fourth
    /// lane, row-major, top row (+y
    /// pole) first; `width + 1` per row, the last a copy of the first, so a
    /// patch's corners are two adjacent pairs.
    texels: Vec<Vec4>,
    /// `width` and `0.5 / width` as f32, as the coordinates use them.
    width_f: f32,
    half_texel: f32,
    /// `1 / width` when the width is a power of two (then `x / width` and
    /// `x * (1 / width)` are the same exact quotient, rounded alike), else 0.
    inv_width: f32,
    to_world: Mat3,
    to_local: Mat3,
    /// Over the `width × (height − 1)` bilinear patches.
    distribution: Distribution2D,
    /// `cos(π j / rows)` for the `rows + 1` row boundaries (f32, as the
    /// sampling computed them).
    boundary_cos: Vec<f32>,
    /// ∫ sampled luminance dω (per patch mean × solid angle, summed).
    integral: f64,
    /// ∫ luminance dω of the map itself (the integral above without the
    /// compensation).
    full_integral: f64,
    /// Whether the sampling follows the compensated luminance.
    compensated: bool,
    /// The same map sampled by its full luminance, for integrators that
    /// need a light density covering every direction the map lights
    /// (built on first use; only where `compensated`).
    complete: OnceLock<Box<EnvironmentMap>>,
    /// The sampling tables of receiving planes ([`EnvironmentMap::add_plane`]).
    planes: Vec<EnvironmentMap>,
    /// The sampling tables of receivers by their normal's cell
    /// ([`EnvironmentMap::add_normal_tables`]).
    normals: Option<NormalTables>,
}

/// The table index of a point that samples the map alone
/// ([`EnvironmentMap::table`]).
pub const NO_TABLE: u16 = u16::MAX;

/// Most plane tables a map keeps: each is a copy of the map.
pub const MAX_PLANES: usize = 4;

/// Table index of the first cell of normals: indices below are planes'.
pub const NORMAL_TABLES: u16 = MAX_PLANES as u16;

impl EnvironmentMap {
    /// An environment from `width × height` linear RGB texels (top row
    /// first; `width ≥ 1`, `height ≥ 2`), scaled by `scale`, turned by the
    /// rotation part of `to_world`.
    pub fn new(
        width: usize,
        height: usize,
        texels: Vec<[f32; 3]>,
        scale: f32,
        to_world: Affine3A,
    ) -> Self {
        assert!(width >= 1 && height >= 2 && texels.len() == width * height);
        let texels: Vec<Vec3> = texels.iter().map(|&t| Vec3::from(t) * scale).collect();
        Self::build(width, height, texels, Mat3::from(to_world.matrix3), true)
    }

    /// The map of the scaled `texels`, its sampling compensated where
    /// `compensate` and some texel lies above the mean.
    fn build(
        width: usize,
        height: usize,
        texels: Vec<Vec3>,
        to_world: Mat3,
        compensate: bool,
    ) -> Self {
        let lum: Vec<f32> = texels.iter().map(|&t| luminance(t).max(0.0)).collect();
        let (_, full_integral) = patch_weights(&lum, width, height);
        let mean = (full_integral / (4.0 * std::f64::consts::PI)) as f32;
        let compensated_lum: Vec<f32> = lum.iter().map(|&l| (l - mean).max(0.0)).collect();
        let compensated = compensate && compensated_lum.iter().any(|&l| l > 0.0);
        let lum = if compensated { compensated_lum } else { lum };
        let padded: Vec<Vec4> = (0..height)
            .flat_map(|j| (0..=width).map(move |i| j * width + i % width))
            .map(|k| texels[k].extend(lum[k]))
            .collect();
        Self::from_parts(
            width,
            height,
            padded,
            &lum,
            to_world,
            full_integral,
            compensated,
        )
    }

    /// The map of the padded texels `padded` whose fourth lanes hold `lum`
    /// (one per texel, unpadded), the luminance the sampling follows.
    fn from_parts(
        width: usize,
        height: usize,
        padded: Vec<Vec4>,
        lum: &[f32],
        to_world: Mat3,
        full_integral: f64,
        compensated: bool,
    ) -> Self {
        let (weights, integral) = patch_weights(lum, width, height);
        let rows = height - 1;
        let boundary_cos = (0..=rows)
            .map(|j| (PI * j as f32 / rows as f32).cos())
            .collect();
        EnvironmentMap {
            width,
            height,
            texels: padded,
            width_f: width as f32,
            half_texel: 0.5 / width as f32,
            inv_width: if width.is_power_of_two() {
                1.0 / width as f32
            } else {
                0.0
            },
            to_world,
            to_local: to_world.inverse(),
            distribution: Distribution2D::new(&weights, width, rows),
            boundary_cos,
            integral,
            full_integral,
            compensated,
            complete: OnceLock::new(),
            planes: Vec::new(),
            normals: None,
        }
    }

    /// The map's patches in blocks, with their sampling and luminance
    /// weights ([`super::normal_tables::BlockGrid`]).
    pub fn block_grid(&self) -> BlockGrid {
        let (w, h) = (self.width, self.height);
        let texel = |lane: fn(Vec4) -> f32| -> Vec<f32> {
            (0..h)
                .flat_map(|j| (0..w).map(move |i| j * (w + 1) + i))
                .map(|k| lane(self.texels[k]))
                .collect()
        };
        let (weights, _) = patch_weights(&texel(|t| t.w), w, h);
        let (full, _) = patch_weights(&texel(|t| luminance(t.truncate()).max(0.0)), w, h);
        BlockGrid::new(&weights, &full, w, h - 1, self.to_world)
    }

    /// Builds the sampling tables of receivers by their normal's cell
    /// ([`super::normal_tables`]) from `grid` ([`EnvironmentMap::block_grid`]);
    /// false where the map sends no light.
    pub fn add_normal_tables(&mut self, grid: BlockGrid) -> bool {
        self.normals = NormalTables::new(grid);
        self.normals.is_some()
    }

    /// How many plane tables the map has ([`EnvironmentMap::add_plane`]).
    pub fn plane_count(&self) -> usize {
        self.planes.len()
    }

    /// Whether the map has tables by normal ([`EnvironmentMap::add_normal_tables`]).
    pub fn has_normal_tables(&self) -> bool {
        self.normals.is_some()
    }

    /// The sampling of table `k`: plane `k` ([`EnvironmentMap::add_plane`])
    /// below [`NORMAL_TABLES`], the cell of normals `k − NORMAL_TABLES`
    /// ([`super::normal_tables::octahedral_cell`]) from there, this map
    /// alone for [`NO_TABLE`] and any index it has no table for.
    #[inline]
    pub fn table(&self, k: u16) -> EnvTable<'_> {
        if let Some(p) = self.planes.get(k as usize) {
            return EnvTable {
                map: p,
                normal: None,
            };
        }
        let normal = match &self.normals {
            Some(n) if k >= NORMAL_TABLES && k != NO_TABLE => {
                let cell = (k - NORMAL_TABLES) as usize;
                (cell < CELLS).then(|| (n, n.table(cell)))
            }
            _ => None,
        };
        EnvTable { map: self, normal }
    }

    /// Adds the sampling table of receivers on a plane of unit normal `n`
    /// (world, pointing to the side they are lit from): the sampled
    /// luminance times the clamped cosine `max(0, n · ω)` at each texel's
    /// direction, the product of the map and the cosine every reflected
    /// radiance integral at such a point has (product sampling, Clarberg
    /// et al. 2005, for the one normal a plane has). Returns its index for
    /// [`EnvironmentMap::table`], None where the map sends nothing to
    /// that side of the plane.
    ///
    /// Where a table's density is zero (below the plane's horizon, and
    /// where the compensated luminance is), BSDF sampling alone estimates
    /// the integral, with MIS weight 1; a BSDF that transmits would need
    /// light from below, so only reflecting surfaces use the table.
    pub fn add_plane(&mut self, n: Vec3) -> Option<u8> {
        if self.planes.len() >= MAX_PLANES {
            return None;
        }
        let (w, h) = (self.width, self.height);
        let n = n.as_dvec3();
        let to_world = self.to_world.as_dmat3();
        let dir = |i: usize, j: usize| {
            let phi = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / w as f64;
            let theta = std::f64::consts::PI * j as f64 / (h - 1) as f64;
            let (s, c) = phi.sin_cos();
            to_world * glam::DVec3::new(s * theta.sin(), theta.cos(), -c * theta.sin())
        };
        let lum: Vec<f32> = (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| {
                let l = self.texels[j * (w + 1) + i].w;
                (l as f64 * n.dot(dir(i, j)).max(0.0)) as f32
            })
            .collect();
        if !lum.iter().any(|&l| l > 0.0) {
            return None;
        }
        let padded: Vec<Vec4> = (0..h)
            .flat_map(|j| (0..=w).map(move |i| (j, i % w)))
            .map(|(j, i)| {
                self.texels[j * (w + 1) + i]
                    .truncate()
                    .extend(lum[j * w + i])
            })
            .collect();
        let table = Self::from_parts(
            w,
            h,
            padded,
            &lum,
            self.to_world,
            self.full_integral,
            self.compensated,
        );
        self.planes.push(table);
        Some((self.planes.len() - 1) as u8)
    }

    /// Whether the sampling follows the compensated luminance (MIS
    /// compensation; false for a map with no texel above its mean).
    pub fn is_compensated(&self) -> bool {
        self.compensated
    }

    /// The map whose light density `ctx` asks for: this one, or where
    /// `ctx.complete_light_pdfs` and this one is compensated, the same map
    /// sampled by its full luminance.
    #[inline]
    pub fn for_context(&self, ctx: &LightContext) -> &EnvironmentMap {
        if !(ctx.complete_light_pdfs && self.compensated) {
            return self;
        }
        self.complete.get_or_init(|| {
            let w = self.width;
            let texels = (0..self.height)
                .flat_map(|j| (0..w).map(move |i| j * (w + 1) + i))
                .map(|k| self.texels[k].truncate())
                .collect();
            Box::new(Self::build(w, self.height, texels, self.to_world, false))
        })
    }

    /// Width and height in texels.
    pub fn resolution(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// ∫ luminance dω over the sphere (of the bilinear patches' means).
    pub fn luminance_integral(&self) -> f64 {
        self.full_integral
    }

    /// (Shifted u with texel centres at `(i + ½)/W` moved to `i/W`, in
    /// [0, 1); t in [0, 1]; cos θ) of a world direction.
    #[inline]
    fn coords(&self, d: Vec3) -> (f32, f32, f32) {
        let v = (self.to_local * d).normalize_or_zero();
        let u = equirect::atan2(v.x, -v.z) * (0.5 / PI) - self.half_texel;
        // u − ⌊u⌋ without the floor: |atan2| ≤ π (f32) and π · (½/π) rounds
        // to ½, so u is in [−½ − ½/W, ½] ⊂ [−1, ½], and never −0 (x − ½/W
        // with ½/W > 0 is not); ⌊u⌋ is −1 or 0, and u − (−1) is u + 1.
        let u = if u < 0.0 { u + 1.0 } else { u };
        let z = v.y.clamp(-1.0, 1.0);
        let t = equirect::acos(z) / PI;
        (if u >= 1.0 { 0.0 } else { u }, t, z)
    }

    /// [`EnvironmentMap::coords_prefetched`] of eight directions at once:
    /// the scalar coordinates' operations in AVX lanes (the same bits).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub unsafe fn coords8_prefetched(&self, d: &[Vec3; 8]) -> [EnvCoords; 8] {
        use std::arch::x86_64::*;
        let c = _mm256_set1_ps;
        let (add, mul) = (|a, b| _mm256_add_ps(a, b), |a, b| _mm256_mul_ps(a, b));
        let axis = |a: usize| {
            _mm256_setr_ps(
                d[0][a], d[1][a], d[2][a], d[3][a], d[4][a], d[5][a], d[6][a], d[7][a],
            )
        };
        let (dx, dy, dz) = (axis(0), axis(1), axis(2));
        let m = &self.to_local;
        // Mat3 * Vec3: (x_axis dx + y_axis dy) + z_axis dz.
        let row = |a: usize| {
            add(
                add(mul(c(m.x_axis[a]), dx), mul(c(m.y_axis[a]), dy)),
                mul(c(m.z_axis[a]), dz),
            )
        };
        let v = [row(0), row(1), row(2)];
        // normalize_or_zero: × 1 / √(v · v) where that is finite and > 0.
        let len = _mm256_sqrt_ps(add(add(mul(v[0], v[0]), mul(v[1], v[1])), mul(v[2], v[2])));
        let rcp = _mm256_div_ps(c(1.0), len);
        let ok = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_andnot_ps(c(-0.0), rcp), c(f32::INFINITY)),
            _mm256_cmp_ps::<_CMP_GT_OQ>(rcp, _mm256_setzero_ps()),
        );
        let v = v.map(|x| _mm256_and_ps(ok, mul(x, rcp)));
        let u = _mm256_sub_ps(
            mul(
                equirect::x86::atan2_8(v[0], _mm256_xor_ps(v[2], c(-0.0))),
                c(0.5 / PI),
            ),
            c(self.half_texel),
        );
        let neg = _mm256_cmp_ps::<_CMP_LT_OQ>(u, _mm256_setzero_ps());
        let u = _mm256_blendv_ps(u, add(u, c(1.0)), neg);
        let wrap = _mm256_cmp_ps::<_CMP_GE_OQ>(u, c(1.0));
        let u = _mm256_andnot_ps(wrap, u);
        // clamp(-1, 1): NaN stays NaN.
        let z = v[1];
        let z = _mm256_blendv_ps(z, c(-1.0), _mm256_cmp_ps::<_CMP_LT_OQ>(z, c(-1.0)));
        let z = _mm256_blendv_ps(z, c(1.0), _mm256_cmp_ps::<_CMP_GT_OQ>(z, c(1.0)));
        let t = _mm256_div_ps(equirect::x86::acos8(z), c(PI));
        let (mut us, mut ts, mut zs) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
        _mm256_storeu_ps(us.as_mut_ptr(), u);
        _mm256_storeu_ps(ts.as_mut_ptr(), t);
        _mm256_storeu_ps(zs.as_mut_ptr(), z);
        std::array::from_fn(|k| {
            let (i, j, _, _) = self.patch_at(us[k], ts[k]);
            self.prefetch_corners(i, j);
            EnvCoords((us[k], ts[k], zs[k]))
        })
    }

    /// `x / width`, as a product where that rounds the same.
    #[inline]
    fn over_width(&self, x: f32) -> f32 {
        if self.inv_width > 0.0 {
            x * self.inv_width
        } else {
            x / self.width_f
        }
    }

    /// The patch holding shifted coordinates `us`, `t`: its column and row
    /// and the position in it (bilinear weights of the radiance).
    #[inline]
    fn patch_at(&self, us: f32, t: f32) -> (usize, usize, f32, f32) {
        let x = us * self.width_f;
        let y = t * (self.height - 1) as i32 as f32;
        // As `(x as usize).min(width − 1)` for every x (NaN and negative
        // give 0), in the cheaper i32 conversions.
        let i = (x as i32).max(0).min(self.width as i32 - 1);
        let j = (y as i32).max(0).min(self.height as i32 - 2);
        (i as usize, j as usize, x - i as f32, y - j as f32)
    }

    /// The texels (and luminances) at patch (`i`, `j`)'s corners in
    /// [`warp::bilinear`]'s order: x along u, y from row `j` to row `j + 1`.
    #[inline]
    fn corners(&self, i: usize, j: usize) -> [Vec4; 4] {
        let k = j * (self.width + 1) + i;
        let (top, bottom) = (
            &self.texels[k..k + 2],
            &self.texels[k + self.width + 1..k + self.width + 3],
        );
        [top[0], top[1], bottom[0], bottom[1]]
    }

    /// Prefetches the two texel pairs that [`EnvironmentMap::corners`]
    /// reads for patch (`i`, `j`).
    #[inline(always)]
    fn prefetch_corners(&self, i: usize, j: usize) {
        let k = j * (self.width + 1) + i;
        prefetch(&self.texels[k]);
        prefetch(&self.texels[k + self.width + 1]);
    }

    /// Radiance and density per unit solid angle at shifted coordinates
    /// `us`, `t` with `z = cos θ`, from one fetch of the patch's texels.
    /// The density is the patch's probability over its solid angle times
    /// the bilinear density inside it; as a patch's probability is its mean
    /// luminance times its solid angle over ∫L dω, that is the corner
    /// luminances interpolated at (u, cos θ) over ∫L dω.
    #[inline(always)]
    fn lookup(&self, us: f32, t: f32, z: f32) -> (Vec3, f32) {
        let (radiance, pdf, _) = self.lookup_patch(us, t, z);
        (radiance, pdf)
    }

    /// [`EnvironmentMap::lookup`], with the patch (column, row).
    #[inline(always)]
    fn lookup_patch(&self, us: f32, t: f32, z: f32) -> (Vec3, f32, (usize, usize)) {
        let (i, j, fx, fy) = self.patch_at(us, t);
        let c = self.corners(i, j);
        let radiance = bilinear_radiance(&c, fx, fy);
        if !(self.integral > 0.0) {
            return (radiance, 0.0, (i, j));
        }
        let (c0, c1) = (self.boundary_cos[j], self.boundary_cos[j + 1]);
        let yc = ((c0 - z) / (c0 - c1)).clamp(0.0, 1.0);
        let lum = c.map(|t| t.w);
        let b = warp::bilinear(Vec2::new(fx.clamp(0.0, 1.0), yc), lum);
        (radiance, (b as f64 / self.integral) as f32, (i, j))
    }

    /// The map coordinates of direction `d` (world), its patch's texels
    /// prefetched: the first of a batch's two passes over the directions
    /// of escaped paths ([`EnvironmentMap::eval_at_coords`],
    /// [`EnvironmentMap::eval_pdf_at_coords`] finish them).
    #[inline]
    pub fn coords_prefetched(&self, d: Vec3) -> EnvCoords {
        let c = self.coords(d);
        let (i, j, _, _) = self.patch_at(c.0, c.1);
        self.prefetch_corners(i, j);
        EnvCoords(c)
    }

    /// [`EnvironmentMap::eval`] of the direction of coordinates `c`.
    #[inline]
    pub fn eval_at_coords(&self, c: EnvCoords) -> Vec3 {
        self.eval_at(c.0 .0, c.0 .1)
    }

    /// [`EnvironmentMap::eval_pdf`] of the direction of coordinates `c`.
    #[inline]
    pub fn eval_pdf_at_coords(&self, c: EnvCoords) -> (Vec3, f32) {
        self.lookup(c.0 .0, c.0 .1, c.0 .2)
    }

    /// The radiance arriving from direction `d` (world, towards the
    /// environment).
    pub fn eval(&self, d: Vec3) -> Vec3 {
        let (us, t, _) = self.coords(d);
        self.eval_at(us, t)
    }

    /// [`EnvironmentMap::eval`] and [`EnvironmentMap::pdf`] of `d` from one
    /// lookup of its coordinates (the `atan2` and `acos` are most of the
    /// cost of either).
    #[inline]
    pub fn eval_pdf(&self, d: Vec3) -> (Vec3, f32) {
        let (us, t, z) = self.coords(d);
        self.lookup(us, t, z)
    }

    /// The bilinear radiance at shifted coordinates.
    fn eval_at(&self, us: f32, t: f32) -> Vec3 {
        let (i, j, fx, fy) = self.patch_at(us, t);
        bilinear_radiance(&self.corners(i, j), fx, fy)
    }

    /// Density per unit solid angle of sampling direction `d` (world).
    pub fn pdf(&self, d: Vec3) -> f32 {
        let (us, t, z) = self.coords(d);
        self.lookup(us, t, z).1
    }

    /// A direction (world) sampled from `u`, with its density.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, f32)> {
        self.sample_eval(u).map(|(d, _, pdf)| (d, pdf))
    }

    /// [`EnvironmentMap::sample`] with the radiance from the sampled
    /// direction: `(direction, radiance, density)`.
    pub fn sample_eval(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        self.sample_eval_cell(self.distribution.sample(u))
    }

    /// Prefetches the table entry that [`EnvironmentMap::sample_cell`]
    /// will read for `u` (the first of a batch's two passes over its light
    /// samples: the table is megabytes, so each sample's entry and texels
    /// are cache misses, which a batch overlaps).
    #[inline]
    pub fn prefetch_sample(&self, u: Vec2) {
        self.distribution.prefetch(u);
    }

    /// The cell that `u` picks (`Distribution2D::sample`), its corner
    /// texels prefetched for [`EnvironmentMap::sample_eval_cell`].
    #[inline]
    pub fn sample_cell(&self, u: Vec2) -> EnvCell {
        let cell = self.distribution.sample(u);
        let ((i, j), _, p) = cell;
        if p > 0.0 {
            self.prefetch_corners(i, j);
        }
        cell
    }

    /// [`EnvironmentMap::sample_eval`] of the cell `u` picked.
    #[inline]
    pub fn sample_eval_cell(&self, cell: EnvCell) -> Option<(Vec3, Vec3, f32)> {
        let ((i, j), f, p) = cell;
        if !(p > 0.0) {
            return None;
        }
        // Bilinear in (u, cos θ) within the patch.
        let corners = self.corners(i, j);
        let lum = corners.map(|t| t.w);
        let f = warp::square_to_bilinear(f, lum);
        let us = self.over_width(i as i32 as f32 + f.x);
        let (c0, c1) = (self.boundary_cos[j], self.boundary_cos[j + 1]);
        let cos_theta = (c0 + f.y * (c1 - c0)).clamp(-1.0, 1.0);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let phi = 2.0 * PI * (us + self.half_texel);
        let (s, c) = phi.sin_cos();
        let local = Vec3::new(s * sin_theta, cos_theta, -c * sin_theta);
        let d = (self.to_world * local).normalize();
        // Radiance and density at the sampled point of the patch, without
        // the round trip through `d` (`to_local`, `atan2`, the patch
        // search): the radiance is bilinear in (u, t), t = θ / π, so only
        // t's fraction needs the `acos`; the density is the corners'
        // luminance interpolated at the sampled (u, cos θ) position over
        // ∫L dω, the very density `square_to_bilinear` drew from. Both are
        // continuous across patches, so they equal `eval_pdf(d)` up to the
        // rounding of `d`, which `atan2` and, near the poles, `acos`
        // amplify (at most 9.1e-4 relative on matpreview's 512-wide map;
        // `tests/envmap_bits.rs`).
        let y = equirect::acos(cos_theta) / PI * (self.height - 1) as i32 as f32;
        let fy = (y - j as i32 as f32).clamp(0.0, 1.0);
        let radiance = bilinear_radiance(&corners, f.x, fy);
        let pdf = (warp::bilinear(f, lum) as f64 / self.integral) as f32;
        (pdf > 0.0).then_some((d, radiance, pdf))
    }
}

/// A direction's coordinates on the map (shifted u, t = θ / π, cos θ).
#[derive(Clone, Copy, Debug)]
pub struct EnvCoords((f32, f32, f32));

/// A cell of the environment map's sampling grid as
/// `Distribution2D::sample` gives it: (column, row), the position within
/// it, its probability.
pub type EnvCell = ((usize, usize), Vec2, f32);

/// The radiance interpolated between corner texels `c` ([`warp::bilinear`]'s
/// order) at `(fx, fy)`: along each row, then between the rows (four lanes
/// at once, each rounded as the three-component sum was).
#[inline]
fn bilinear_radiance(c: &[Vec4; 4], fx: f32, fy: f32) -> Vec3 {
    ((c[0] * (1.0 - fx) + c[1] * fx) * (1.0 - fy) + (c[2] * (1.0 - fx) + c[3] * fx) * fy).truncate()
}

/// Each bilinear patch's weight for the sampling, its mean `lum` (of the
/// four corners) times its solid angle, and their sum ∫ lum dω.
fn patch_weights(lum: &[f32], width: usize, height: usize) -> (Vec<f32>, f64) {
    let rows = height - 1;
    let dphi = 2.0 * std::f64::consts::PI / width as f64;
    let mut weights = vec![0.0f32; width * rows];
    let mut integral = 0.0f64;
    for j in 0..rows {
        let omega = dphi * band(j, rows);
        for i in 0..width {
            let i1 = (i + 1) % width;
            let m = 0.25
                * (lum[j * width + i]
                    + lum[j * width + i1]
                    + lum[(j + 1) * width + i]
                    + lum[(j + 1) * width + i1]) as f64;
            weights[j * width + i] = (m * omega) as f32;
            integral += m * omega;
        }
    }
    (weights, integral)
}

/// cos θ_j − cos θ_{j+1} for row band `j` of `rows` bands over [0, π].
fn band(j: usize, rows: usize) -> f64 {
    let pi = std::f64::consts::PI;
    (pi * j as f64 / rows as f64).cos() - (pi * (j + 1) as f64 / rows as f64).cos()
}

impl EnvironmentMap {
    /// [`Light::sample_li`] from the cell that `u` picked
    /// ([`EnvironmentMap::sample_cell`]).
    #[inline]
    pub fn sample_li_cell(
        &self,
        ctx: &LightContext,
        r: Vec3,
        cell: EnvCell,
    ) -> Option<LightSample> {
        let (wi, radiance, pdf) = self.sample_eval_cell(cell)?;
        let far = 2.0 * ctx.scene_radius + (r - ctx.scene_center).length();
        Some(LightSample {
            wi,
            p: r + wi * far,
            n: -wi,
            radiance,
            pdf,
            delta: false,
            infinite: true,
        })
    }
}

/// One sampling table of a map ([`EnvironmentMap::table`]): the map's
/// own, a plane's, or a cell of normals'.
#[derive(Clone, Copy, Debug)]
pub struct EnvTable<'a> {
    /// The map whose texels and density this table reads (a plane's copy,
    /// or the map).
    map: &'a EnvironmentMap,
    /// The cell of normals' ratios to `map`'s density, if any.
    normal: Option<(&'a NormalTables, &'a NormalTable)>,
}

impl EnvTable<'_> {
    /// Prefetches what [`EnvTable::sample_cell`] will read for `u`.
    #[inline]
    pub fn prefetch_sample(&self, u: Vec2) {
        match self.normal {
            Some((tables, t)) => tables.prefetch(t, u),
            None => self.map.prefetch_sample(u),
        }
    }

    /// The second of a batch's prefetching passes (after
    /// [`EnvTable::prefetch_sample`], before [`EnvTable::sample_cell`]):
    /// a cell of normals' table chooses its block and prefetches the
    /// block's table; nothing for the others.
    #[inline]
    pub fn prefetch_block(&self, u: Vec2) {
        if let Some((tables, t)) = self.normal {
            tables.prefetch_block(t, u);
        }
    }

    /// The cell that `u` picks, its texels prefetched: for a cell of
    /// normals, its third field is the ratio of the table's density to the
    /// map's (0: no sample), else the map's cell probability.
    #[inline]
    pub fn sample_cell(&self, u: Vec2) -> EnvCell {
        match self.normal {
            Some((tables, t)) => {
                let cell = tables.sample(t, u);
                let ((i, j), _, ratio) = cell;
                if ratio > 0.0 {
                    self.map.prefetch_corners(i, j);
                }
                cell
            }
            None => self.map.sample_cell(u),
        }
    }

    /// [`Light::sample_li`] from the cell that [`EnvTable::sample_cell`]
    /// gave.
    #[inline]
    pub fn sample_li_cell(
        &self,
        ctx: &LightContext,
        r: Vec3,
        cell: EnvCell,
    ) -> Option<LightSample> {
        let mut ls = self.map.sample_li_cell(ctx, r, cell)?;
        if self.normal.is_some() {
            ls.pdf *= cell.2;
        }
        Some(ls)
    }

    /// [`Light::sample_li`] from this table.
    #[inline]
    pub fn sample_li(&self, ctx: &LightContext, r: Vec3, u: Vec2) -> Option<LightSample> {
        match self.normal {
            Some(_) => self.sample_li_cell(ctx, r, self.sample_cell(u)),
            None => self
                .map
                .sample_li_cell(ctx, r, self.map.distribution.sample(u)),
        }
    }

    /// Radiance and this table's density along `d` (world).
    #[inline]
    pub fn eval_pdf(&self, d: Vec3) -> (Vec3, f32) {
        let (us, t, z) = self.map.coords(d);
        self.lookup(us, t, z)
    }

    /// [`EnvTable::eval_pdf`] of the direction of coordinates `c`.
    #[inline]
    pub fn eval_pdf_at_coords(&self, c: EnvCoords) -> (Vec3, f32) {
        let (us, t, z) = c.0;
        self.lookup(us, t, z)
    }

    /// The radiance along the direction of coordinates `c`.
    #[inline]
    pub fn eval_at_coords(&self, c: EnvCoords) -> Vec3 {
        self.map.eval_at_coords(c)
    }

    #[inline(always)]
    fn lookup(&self, us: f32, t: f32, z: f32) -> (Vec3, f32) {
        let (radiance, pdf, (i, j)) = self.map.lookup_patch(us, t, z);
        match self.normal {
            Some((tables, table)) => (radiance, pdf * tables.ratio(table, i, j)),
            None => (radiance, pdf),
        }
    }
}

impl Light for EnvironmentMap {
    fn as_envmap(&self) -> Option<&EnvironmentMap> {
        Some(self)
    }

    fn as_envmap_mut(&mut self) -> Option<&mut EnvironmentMap> {
        Some(self)
    }

    fn sample_li(&self, ctx: &LightContext, r: Vec3, u: Vec2) -> Option<LightSample> {
        self.for_context(ctx).table(NO_TABLE).sample_li(ctx, r, u)
    }

    fn pdf_li(&self, ctx: &LightContext, _: Vec3, p: Vec3, _: Vec3) -> f32 {
        self.for_context(ctx).pdf(p)
    }

    fn environment(&self, d: Vec3) -> Vec3 {
        self.eval(d)
    }

    fn environment_pdf(&self, ctx: &LightContext, _: Vec3, d: Vec3) -> (Vec3, f32) {
        self.for_context(ctx).eval_pdf(d)
    }

    fn power(&self, ctx: &LightContext) -> f32 {
        // Flux through the scene's bounding sphere: π R² ∫ L dω (for a
        // constant L: π L · 4π R², as `constant`).
        let r = ctx.scene_radius.max(1e-3) as f64;
        (std::f64::consts::PI * r * r * self.full_integral) as f32
    }

    fn is_delta(&self) -> bool {
        false
    }

    fn is_infinite(&self) -> bool {
        true
    }
}
