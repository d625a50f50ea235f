//! Sobol' points (Sobol' 1967) with the Joe–Kuo direction numbers, and the
//! three samplers built on them.
//!
//! [`sobol_sample`] is the plain definition: dimension `d` of point `a` is
//! the generator matrix of `d` times the bits of `a` over GF(2), computed
//! directly (no Gray code), so any point costs the same. Its first two
//! dimensions form a (0,2)-sequence in base 2: every block of 2^m points
//! starting at a multiple of 2^m is a (0,m,2)-net, and xor or Owen
//! scrambling keeps that.
//!
//! - [`SobolSampler`]: one Sobol' sequence over the whole image, as
//!   pbrt-v4's `SobolSampler`: the first two dimensions, scaled by the
//!   power-of-two square covering the film, choose the pixel, so the
//!   samples of a pixel are the points of the sequence that fall into it
//!   (found by solving a small linear system over GF(2)).
//! - [`PaddedSobolSampler`]: per-pixel 2D Sobol' points, each pair of
//!   dimensions with its own hashed Owen shuffle of the sample index
//!   (Burley 2020, "Practical Hash-based Owen Scrambling", §4 "padding").
//! - [`ZSobolSampler`]: Ahmed & Wonka 2020, "Screen-space blue-noise
//!   diffusion of Monte Carlo sampling error via hierarchical ordering of
//!   pixels": pixels in Morton order share one Owen-scrambled Sobol'
//!   sequence whose base-4 index digits are randomly permuted.
//!
//! ```
//! use quasar::sampling::scramble::BinaryRandomizer;
//! use quasar::sampling::sobol::sobol_sample;
//! // Dimension 0 is van der Corput, dimension 1 starts 0, 1/2, 3/4, 1/4.
//! let x: Vec<f32> = (0..4).map(|a| sobol_sample(a, 0, BinaryRandomizer::None)).collect();
//! let y: Vec<f32> = (0..4).map(|a| sobol_sample(a, 1, BinaryRandomizer::None)).collect();
//! assert_eq!(x, [0.0, 0.5, 0.25, 0.75]);
//! assert_eq!(y, [0.0, 0.5, 0.75, 0.25]);
//!
//! use quasar::sampling::{Randomize, Sampler, SamplerConfig};
//! use quasar::sampling::sobol::SobolSampler;
//! let config = SamplerConfig { spp: 16, resolution: (64, 48), randomize: Randomize::Owen, ..Default::default() };
//! let mut warnings = Vec::new();
//! let sampler = SobolSampler::new(&config, &mut warnings).unwrap();
//! assert!(warnings.is_empty());
//! let u = sampler.get_2d((10, 20), 3, 0); // film position inside pixel (10, 20)
//! assert!(u.x >= 0.0 && u.x < 1.0 && u.y >= 0.0 && u.y < 1.0);
//! ```

use glam::Vec2;

use super::hash::{hash_words, mix_bits};
use super::scramble::{
    check_config, fast_owen_scramble, laine_karras_permutation, resolve_randomize, u32_to_unit_f32,
    warn_power_of_two, BinaryRandomizer,
};
use super::sobol_matrices::{NUM_SOBOL_DIMENSIONS, SOBOL_MATRICES_32, SOBOL_MATRIX_SIZE};
use super::{Randomize, Sampler, SamplerConfig};

/// The index bits the generator matrices use.
const INDEX_MASK: u64 = if SOBOL_MATRIX_SIZE >= 64 {
    u64::MAX
} else {
    (1u64 << SOBOL_MATRIX_SIZE) - 1
};

/// Dimension `dim` of Sobol' point `index` as 32-bit fixed point, then
/// randomized: the xor of the generator-matrix columns selected by the
/// set bits of `index` (Bratley & Fox 1988). Index bits beyond
/// [`SOBOL_MATRIX_SIZE`] are ignored (the sequence repeats after
/// 2^SOBOL_MATRIX_SIZE points).
///
/// Panics if `dim` is not below [`NUM_SOBOL_DIMENSIONS`].
#[inline]
pub fn sobol_sample_u32(index: u64, dim: usize, randomizer: BinaryRandomizer) -> u32 {
    let columns = &SOBOL_MATRICES_32[dim];
    let a = index & INDEX_MASK;
    // Branch-free over all columns (column k masked by bit k of the index),
    // which the compiler turns into a few vector xors.
    let mut v = 0u32;
    for (k, &c) in columns.iter().enumerate() {
        v ^= c & ((a >> k) as u32 & 1).wrapping_neg();
    }
    randomizer.apply(v)
}

/// [`sobol_sample_u32`] as an `f32` in [0, 1), truncated to 24 bits (see
/// [`u32_to_unit_f32`]): the float lies in the same elementary intervals
/// as the integer.
#[inline]
pub fn sobol_sample(index: u64, dim: usize, randomizer: BinaryRandomizer) -> f32 {
    u32_to_unit_f32(sobol_sample_u32(index, dim, randomizer))
}

/// Dimensions at or past the table cycle through `first..NUM_SOBOL_DIMENSIONS`
/// (their randomization is still seeded by the true dimension).
#[inline]
fn wrap_dimension(dim: u32, first: usize) -> usize {
    let d = dim as usize;
    if d < NUM_SOBOL_DIMENSIONS {
        d
    } else {
        first + (d - first) % (NUM_SOBOL_DIMENSIONS - first)
    }
}

/// A pixel as one 64-bit word for hashing.
#[inline]
fn pixel_word(pixel: (u32, u32)) -> u64 {
    ((pixel.0 as u64) << 32) | pixel.1 as u64
}

/// `ceil(log2(n))` for `n ≥ 1`.
#[inline]
fn ceil_log2(n: u32) -> u32 {
    32 - (n - 1).leading_zeros()
}

// ---------------------------------------------------------------------------

/// One Sobol' sequence over the whole image (pbrt-v4's `SobolSampler`).
///
/// The film is covered by the square of side `2^m ≥ max(width, height)`;
/// sample `i` of pixel `p` is the `i`-th point of the global sequence whose
/// first two dimensions, times `2^m`, fall into `p` (Grünschloß, Raab &
/// Keller 2012, "Enumerating quasi-Monte Carlo point sequences in
/// elementary intervals"). Because the first 2^(2m) points form a
/// (0,2m,2)-net, every block of 2^(2m) consecutive indices holds exactly
/// one point per pixel, so the global index is `i · 4^m + low` with the
/// `2m` low bits solved from the pixel through the inverse of the 2m×2m
/// upper part of the first two generator matrices ([`Self::global_index`]).
///
/// Dimensions 0 and 1 return the position inside the pixel (the global
/// point scaled by 2^m minus the pixel); dimension `d ≥ 2` is Sobol'
/// dimension `d` of the global point (dimensions past
/// [`NUM_SOBOL_DIMENSIONS`] cycle through `2..NUM_SOBOL_DIMENSIONS` with
/// their own scrambling seed).
///
/// Randomization (`Randomize::Default` = `owen`):
/// - `none`: the plain sequence (on a 1×1 film, sample `i` is Sobol' point
///   `i`);
/// - `xor`: a random digital shift per dimension;
/// - `owen`: hash-based Owen scrambling per dimension
///   ([`fast_owen_scramble`]); in dimensions 0 and 1 only the digits below
///   the pixel are scrambled, with a seed per pixel (the Owen scramble of
///   the subtree of the pixel), so the pixel is kept;
/// - `cp`: a Cranley–Patterson shift per dimension (in dimensions 0 and 1,
///   of the position inside the pixel).
///
/// Limits: the film must fit in 2^16 × 2^16 and `spp · 4^m` may not exceed
/// 2^[`SOBOL_MATRIX_SIZE`] (an error otherwise). Sample indices past that
/// capacity (adaptive sampling beyond it) repeat the samples of earlier
/// indices. A non-power-of-two `spp` is allowed with a warning.
#[derive(Clone, Debug)]
pub struct SobolSampler {
    spp: u32,
    seed: u64,
    randomize: Randomize,
    log2_scale: u32,
    /// Index bits available for the frame (the sample number in a pixel).
    frame_mask: u64,
    /// `inverse[b]`: the low 2m index bits whose first two dimensions have
    /// only target bit `b` set (target = `(p.x << m) | p.y`).
    inverse: [u64; 64],
    /// `frame_delta[f]`: the target bits that frame bit `f` moves.
    frame_delta: [u64; 64],
    /// The generator matrices of the first dimensions as nibble tables,
    /// bit-reversed for Owen scrambling ([`NibbleMatrix`]).
    matrices: Vec<NibbleMatrix>,
    /// `dim_key` of the first dimensions.
    dim_keys: Vec<u32>,
}

/// Dimensions whose matrices and keys [`SobolSampler`] tabulates: the
/// camera and 35 bounces (512 bytes of table a dimension); deeper ones are
/// computed as [`sobol_sample_u32`] does.
const TABULATED_DIMENSIONS: usize = 5 + 7 * 35;

/// A 32×32 generator matrix over GF(2) as eight tables of 16 entries:
/// entry `x` of table `k` is the xor of the columns `4k..4k + 4` selected
/// by the bits of `x`, so a matrix–vector product is eight lookups instead
/// of 32 masked xors. With `reversed` the columns are bit-reversed, which
/// gives the bit-reversed product (reversal is linear over xor) that Owen
/// scrambling starts from ([`fast_owen_scramble`] reverses its input).
#[derive(Clone, Debug)]
struct NibbleMatrix([[u32; 16]; SOBOL_MATRIX_SIZE / 4]);

impl NibbleMatrix {
    fn new(dim: usize, reversed: bool) -> Self {
        let mut t = [[0u32; 16]; SOBOL_MATRIX_SIZE / 4];
        for (k, table) in t.iter_mut().enumerate() {
            for (x, e) in table.iter_mut().enumerate() {
                for b in 0..4 {
                    if (x >> b) & 1 == 1 {
                        let c = SOBOL_MATRICES_32[dim][4 * k + b];
                        *e ^= if reversed { c.reverse_bits() } else { c };
                    }
                }
            }
        }
        NibbleMatrix(t)
    }

    /// The product with the low [`SOBOL_MATRIX_SIZE`] bits of `index`:
    /// `sobol_sample_u32(index, dim, None)`, bit-reversed if built so.
    #[inline]
    fn product(&self, index: u64) -> u32 {
        let a = (index & INDEX_MASK) as u32;
        let mut v = 0u32;
        for (k, table) in self.0.iter().enumerate() {
            v ^= table[((a >> (4 * k)) & 15) as usize];
        }
        v
    }
}

impl SobolSampler {
    /// The sampler for `config.resolution` and `config.spp`; randomization
    /// `none`, `xor`, `owen` (default) or `cp`.
    pub fn new(config: &SamplerConfig, warnings: &mut Vec<String>) -> Result<Self, String> {
        const NAME: &str = "sobol";
        check_config(NAME, config)?;
        let randomize = resolve_randomize(
            NAME,
            config.randomize,
            &[
                Randomize::None,
                Randomize::Xor,
                Randomize::Owen,
                Randomize::CranleyPatterson,
            ],
            Randomize::Owen,
        )?;
        let (w, h) = config.resolution;
        let m = ceil_log2(w.max(h));
        if 2 * m as usize > SOBOL_MATRIX_SIZE || m > 16 {
            return Err(format!(
                "{NAME}: resolution {w}x{h} is too large (at most 65536 pixels a side)"
            ));
        }
        let frame_bits = SOBOL_MATRIX_SIZE - 2 * m as usize;
        let frame_mask = if frame_bits >= 64 {
            u64::MAX
        } else {
            (1u64 << frame_bits) - 1
        };
        if config.spp as u64 - 1 > frame_mask {
            return Err(format!(
                "{NAME}: {} spp at {w}x{h} exceed its {} samples per pixel \
                 (2^{SOBOL_MATRIX_SIZE} points over a {}x{} square); use `zsobol` or `paddedsobol`",
                config.spp,
                frame_mask as u128 + 1,
                1u64 << m,
                1u64 << m
            ));
        }
        warn_power_of_two(NAME, config.spp, warnings);

        let mut inverse = [0u64; 64];
        let mut frame_delta = [0u64; 64];
        if m > 0 {
            // Column c of the map from index bits to the target bits: the
            // top m bits of dimensions 0 and 1 of the generator columns.
            let column = |c: usize| -> u64 {
                let x = (SOBOL_MATRICES_32[0][c] >> (32 - m)) as u64;
                let y = (SOBOL_MATRICES_32[1][c] >> (32 - m)) as u64;
                (x << m) | y
            };
            let n = 2 * m as usize;
            // Gauss–Jordan elimination over GF(2) on (column, index bits).
            let mut cols = [(0u64, 0u64); 64];
            for (c, col) in cols.iter_mut().enumerate().take(n) {
                *col = (column(c), 1u64 << c);
            }
            for b in 0..n {
                let pivot = (b..n)
                    .find(|&i| (cols[i].0 >> b) & 1 == 1)
                    .ok_or_else(|| format!("{NAME}: singular Sobol' matrix (m = {m})"))?;
                cols.swap(b, pivot);
                let (pv, pc) = cols[b];
                for (i, col) in cols.iter_mut().enumerate().take(n) {
                    if i != b && (col.0 >> b) & 1 == 1 {
                        col.0 ^= pv;
                        col.1 ^= pc;
                    }
                }
            }
            for b in 0..n {
                debug_assert_eq!(cols[b].0, 1u64 << b);
                inverse[b] = cols[b].1;
            }
            for (f, delta) in frame_delta.iter_mut().enumerate().take(frame_bits.min(64)) {
                *delta = column(n + f);
            }
        }
        let reversed = randomize == Randomize::Owen;
        let mut sampler = SobolSampler {
            spp: config.spp,
            seed: config.seed,
            randomize,
            log2_scale: m,
            frame_mask,
            inverse,
            frame_delta,
            matrices: (0..TABULATED_DIMENSIONS)
                .map(|d| NibbleMatrix::new(wrap_dimension(d as u32, 2), reversed))
                .collect(),
            dim_keys: Vec::new(),
        };
        sampler.dim_keys = (0..TABULATED_DIMENSIONS as u32)
            .map(|d| sampler.compute_dim_key(d))
            .collect();
        Ok(sampler)
    }

    /// Samples per pixel this sampler was built for.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// The randomization in use (never `Default`).
    pub fn randomize(&self) -> Randomize {
        self.randomize
    }

    /// `m`: the film is covered by a 2^m × 2^m square.
    pub fn log2_scale(&self) -> u32 {
        self.log2_scale
    }

    /// The index in the global Sobol' sequence of sample `index` of
    /// `pixel` (pixel coordinates are taken modulo 2^m): the unique index
    /// in block `index` of 4^m points whose first two (unrandomized)
    /// dimensions, times 2^m, lie in `pixel`.
    #[inline]
    pub fn global_index(&self, pixel: (u32, u32), index: u32) -> u64 {
        let m = self.log2_scale;
        let frame = index as u64 & self.frame_mask;
        if m == 0 {
            return frame;
        }
        let mask = (1u64 << m) - 1;
        let mut target = (((pixel.0 as u64) & mask) << m) | ((pixel.1 as u64) & mask);
        let mut f = frame;
        while f != 0 {
            target ^= self.frame_delta[f.trailing_zeros() as usize];
            f &= f - 1;
        }
        let mut low = 0u64;
        while target != 0 {
            low ^= self.inverse[target.trailing_zeros() as usize];
            target &= target - 1;
        }
        (frame << (2 * m)) | low
    }

    /// The per-dimension seed.
    #[inline]
    fn compute_dim_key(&self, dim: u32) -> u32 {
        mix_bits(self.seed ^ (dim as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)) as u32
    }

    /// [`Self::compute_dim_key`], from the table where it has it.
    #[inline]
    fn dim_key(&self, dim: u32) -> u32 {
        match self.dim_keys.get(dim as usize) {
            Some(&k) => k,
            None => self.compute_dim_key(dim),
        }
    }

    #[inline]
    fn sample_dim(&self, g: u64, pixel: (u32, u32), dim: u32) -> f32 {
        let Some(matrix) = self.matrices.get(dim as usize) else {
            return self.sample_dim_untabulated(g, pixel, dim);
        };
        // The product is bit-reversed exactly when the randomization is
        // Owen's: fast_owen_scramble(v, s) = reverse(LK(reverse(v), s)).
        let owen = |rv: u32, seed: u32| laine_karras_permutation(rv, seed).reverse_bits();
        let v = matrix.product(g);
        let r = if dim < 2 {
            // The digits below the pixel: the position inside it.
            match self.randomize {
                Randomize::Owen => {
                    let seed = hash_words(&[self.seed, dim as u64, pixel_word(pixel)]) as u32;
                    owen(v >> self.log2_scale, seed)
                }
                Randomize::Xor => (v << self.log2_scale) ^ self.dim_key(dim),
                Randomize::CranleyPatterson => {
                    (v << self.log2_scale).wrapping_add(self.dim_key(dim))
                }
                _ => v << self.log2_scale,
            }
        } else {
            match self.randomize {
                Randomize::Owen => owen(v, self.dim_key(dim)),
                r => BinaryRandomizer::from_randomize(r, self.dim_key(dim)).apply(v),
            }
        };
        u32_to_unit_f32(r)
    }

    /// [`Self::sample_dim`] for dimensions past the tables.
    #[cold]
    fn sample_dim_untabulated(&self, g: u64, pixel: (u32, u32), dim: u32) -> f32 {
        if dim < 2 {
            let v = sobol_sample_u32(g, dim as usize, BinaryRandomizer::None);
            // The digits below the pixel: the position inside it.
            let frac = if self.log2_scale == 0 {
                v
            } else {
                v << self.log2_scale
            };
            let r = match self.randomize {
                Randomize::Xor => frac ^ self.dim_key(dim),
                Randomize::CranleyPatterson => frac.wrapping_add(self.dim_key(dim)),
                Randomize::Owen => {
                    let seed = hash_words(&[self.seed, dim as u64, pixel_word(pixel)]) as u32;
                    fast_owen_scramble(frac, seed)
                }
                _ => frac,
            };
            u32_to_unit_f32(r)
        } else {
            let randomizer = BinaryRandomizer::from_randomize(self.randomize, self.dim_key(dim));
            sobol_sample(g, wrap_dimension(dim, 2), randomizer)
        }
    }
}

impl Sampler for SobolSampler {
    fn name(&self) -> &str {
        "sobol"
    }

    fn get_1d(&self, pixel: (u32, u32), index: u32, dim: u32) -> f32 {
        self.sample_dim(self.global_index(pixel, index), pixel, dim)
    }

    fn get_2d(&self, pixel: (u32, u32), index: u32, dim: u32) -> Vec2 {
        self.get_2d_keyed(self.global_index(pixel, index), pixel, index, dim)
    }

    fn sample_key(&self, pixel: (u32, u32), index: u32) -> u64 {
        self.global_index(pixel, index)
    }

    fn get_1d_keyed(&self, key: u64, pixel: (u32, u32), _index: u32, dim: u32) -> f32 {
        self.sample_dim(key, pixel, dim)
    }

    fn get_2d_keyed(&self, key: u64, pixel: (u32, u32), _index: u32, dim: u32) -> Vec2 {
        Vec2::new(
            self.sample_dim(key, pixel, dim),
            self.sample_dim(key, pixel, dim + 1),
        )
    }
}

// ---------------------------------------------------------------------------

/// Per-pixel 2D Sobol' points padded across dimensions (pbrt-v4's
/// `PaddedSobolSampler`, with Burley 2020's Owen shuffle of the index).
///
/// `get_2d(p, i, d)` is point `π(i)` of Sobol' dimensions (0, 1), where
/// `π` is a hash-based Owen scramble of the bits of `i` seeded by
/// (pixel, `d`, seed) — it maps every aligned block of 2^k indices onto an
/// aligned block, so the first 2^k samples of a pixel are a (0,k,2)-net in
/// every pair — and each coordinate is then scrambled with its own seed.
/// `get_1d(p, i, d)` is the first coordinate of `get_2d(p, i, d)` (and
/// `get_2d(p, i, d).y` is not `get_1d(p, i, d + 1)`: each call is keyed by
/// its first dimension). Different dimensions are decorrelated by their
/// shuffles, so any number of dimensions is available.
///
/// Randomization (`Randomize::Default` = `owen`): `xor`, `owen`, `cp` (the
/// shuffle is always applied). A non-power-of-two `spp` is allowed with a
/// warning; any sample index works (adaptive sampling can go on past
/// `spp`).
#[derive(Clone, Debug)]
pub struct PaddedSobolSampler {
    spp: u32,
    seed: u64,
    randomize: Randomize,
}

impl PaddedSobolSampler {
    /// The sampler for `config`; randomization `xor`, `owen` (default) or
    /// `cp`.
    pub fn new(config: &SamplerConfig, warnings: &mut Vec<String>) -> Result<Self, String> {
        const NAME: &str = "paddedsobol";
        check_config(NAME, config)?;
        let randomize = resolve_randomize(
            NAME,
            config.randomize,
            &[Randomize::Xor, Randomize::Owen, Randomize::CranleyPatterson],
            Randomize::Owen,
        )?;
        warn_power_of_two(NAME, config.spp, warnings);
        Ok(PaddedSobolSampler {
            spp: config.spp,
            seed: config.seed,
            randomize,
        })
    }

    /// Samples per pixel this sampler was built for.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// The randomization in use.
    pub fn randomize(&self) -> Randomize {
        self.randomize
    }

    /// (shuffled index, seed of x, seed of y) for a pixel and dimension.
    #[inline]
    fn shuffle(&self, pixel: (u32, u32), index: u32, dim: u32) -> (u64, u32, u32) {
        let h = hash_words(&[pixel_word(pixel), dim as u64, self.seed]);
        let h2 = mix_bits(h ^ 0xa54f_f53a_5f1d_36f1);
        let shuffled = fast_owen_scramble(index, h as u32);
        (shuffled as u64, (h >> 32) as u32, h2 as u32)
    }
}

impl Sampler for PaddedSobolSampler {
    fn name(&self) -> &str {
        "paddedsobol"
    }

    fn get_1d(&self, pixel: (u32, u32), index: u32, dim: u32) -> f32 {
        let (i, sx, _) = self.shuffle(pixel, index, dim);
        sobol_sample(i, 0, BinaryRandomizer::from_randomize(self.randomize, sx))
    }

    fn get_2d(&self, pixel: (u32, u32), index: u32, dim: u32) -> Vec2 {
        let (i, sx, sy) = self.shuffle(pixel, index, dim);
        Vec2::new(
            sobol_sample(i, 0, BinaryRandomizer::from_randomize(self.randomize, sx)),
            sobol_sample(i, 1, BinaryRandomizer::from_randomize(self.randomize, sy)),
        )
    }
}

// ---------------------------------------------------------------------------

/// The 24 permutations of four digits, in lexicographic order.
const PERMUTATIONS_4: [[u8; 4]; 24] = {
    let mut table = [[0u8; 4]; 24];
    let mut n = 0;
    let mut a = 0;
    while a < 4 {
        let mut b = 0;
        while b < 4 {
            let mut c = 0;
            while c < 4 {
                if a != b && a != c && b != c {
                    table[n] = [a, b, c, 6 - a - b - c];
                    n += 1;
                }
                c += 1;
            }
            b += 1;
        }
        a += 1;
    }
    table
};

/// Spreads the low 16 bits of `v` to the even bits.
#[inline]
fn spread_bits(v: u32) -> u64 {
    let mut x = (v & 0xffff) as u64;
    x = (x | (x << 8)) & 0x00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333;
    x = (x | (x << 1)) & 0x5555_5555;
    x
}

/// The Morton (Z-order) code of a pixel: x in the even bits, y in the odd.
#[inline]
pub fn encode_morton2(x: u32, y: u32) -> u64 {
    spread_bits(x) | (spread_bits(y) << 1)
}

/// Ahmed & Wonka 2020's ZSobol sampler (pbrt-v4's `ZSobolSampler`).
///
/// Pixels are enumerated in Morton order and share one Sobol' sequence:
/// sample `i` of pixel `p` starts from the index `(morton(p) << log2 spp)
/// | i`, whose base-4 digits are then permuted, each by one of the 24
/// permutations of four digits chosen by hashing the digits above it and
/// the dimension (a base-4 Owen scramble of the index; for an odd `log2
/// spp` the last binary digit is flipped by a hash). Neighbouring pixels
/// thus get disjoint, well-stratified parts of the sequence, which spreads
/// the error as blue noise. Each dimension pair uses Sobol' dimensions 0
/// and 1 at that index, scrambled with a seed per dimension.
///
/// Sample indices at or past `spp` continue in the next block of the
/// sequence (the pass number is put above the Morton code), so adaptive
/// sampling can go on past them (up to the capacity below, after which the
/// sequence repeats). `get_1d(p, i, d)` is the first coordinate of
/// `get_2d(p, i, d)`, and as in [`PaddedSobolSampler`] each call is keyed
/// by its first dimension.
///
/// Randomization (`Randomize::Default` = `owen`): `xor`, `owen`, `cp`. A
/// non-power-of-two `spp` is allowed with a warning (the index space is
/// that of the next power of two). The film side rounded up to a power of
/// two, squared, times `spp` rounded up may not exceed
/// 2^[`SOBOL_MATRIX_SIZE`].
#[derive(Clone, Debug)]
pub struct ZSobolSampler {
    spp: u32,
    seed: u64,
    randomize: Randomize,
    log2_spp: u32,
    log2_res: u32,
    n_base4_digits: u32,
}

impl ZSobolSampler {
    /// The sampler for `config`; randomization `xor`, `owen` (default) or
    /// `cp`.
    pub fn new(config: &SamplerConfig, warnings: &mut Vec<String>) -> Result<Self, String> {
        const NAME: &str = "zsobol";
        check_config(NAME, config)?;
        let randomize = resolve_randomize(
            NAME,
            config.randomize,
            &[Randomize::Xor, Randomize::Owen, Randomize::CranleyPatterson],
            Randomize::Owen,
        )?;
        let (w, h) = config.resolution;
        let log2_res = ceil_log2(w.max(h));
        let log2_spp = ceil_log2(config.spp);
        if log2_res > 16 || (2 * log2_res + log2_spp) as usize > SOBOL_MATRIX_SIZE {
            return Err(format!(
                "{NAME}: {} spp at {w}x{h} need {} index bits, more than the {SOBOL_MATRIX_SIZE} \
                 of its Sobol' matrices; use `paddedsobol`",
                config.spp,
                2 * log2_res + log2_spp
            ));
        }
        warn_power_of_two(NAME, config.spp, warnings);
        Ok(ZSobolSampler {
            spp: config.spp,
            seed: config.seed,
            randomize,
            log2_spp,
            log2_res,
            n_base4_digits: log2_res + log2_spp.div_ceil(2),
        })
    }

    /// Samples per pixel this sampler was built for.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// The randomization in use.
    pub fn randomize(&self) -> Randomize {
        self.randomize
    }

    /// The per-dimension key of the digit permutations.
    #[inline]
    fn dim_key(&self, dim: u32) -> u64 {
        hash_words(&[self.seed, dim as u64])
    }

    /// The Sobol' index of sample `index` of `pixel` in dimension `dim`:
    /// the Morton index with its base-4 digits permuted. For a fixed
    /// dimension it is a bijection from (pixel in the covering square,
    /// index) to indices.
    #[inline]
    pub fn sample_index(&self, pixel: (u32, u32), index: u32, dim: u32) -> u64 {
        let res_mask = (1u32 << self.log2_res) - 1;
        let spp_mask = (1u64 << self.log2_spp) - 1;
        let low = index as u64 & spp_mask;
        let pass = (index as u64) >> self.log2_spp;
        let morton = encode_morton2(pixel.0 & res_mask, pixel.1 & res_mask);
        let permuted_bits = 2 * self.log2_res + self.log2_spp;
        let morton_index = (pass << permuted_bits) | (morton << self.log2_spp) | low;
        let key = self.dim_key(dim);

        // The pass number stays as it is; the digits below it are permuted.
        let mut sample_index = pass << permuted_bits;
        let odd = self.log2_spp & 1;
        for i in (odd..self.n_base4_digits).rev() {
            let shift = 2 * i - odd;
            let digit = ((morton_index >> shift) & 3) as usize;
            let higher = morton_index >> (shift + 2);
            let p = ((mix_bits(higher ^ key) >> 24) % 24) as usize;
            sample_index |= (PERMUTATIONS_4[p][digit] as u64) << shift;
        }
        if odd == 1 {
            let flip = mix_bits((morton_index >> 1) ^ key) & 1;
            sample_index |= (morton_index & 1) ^ flip;
        }
        sample_index
    }

    #[inline]
    fn randomizers(&self, dim: u32) -> (BinaryRandomizer, BinaryRandomizer) {
        let bits = mix_bits(self.dim_key(dim) ^ 0x3c6e_f372_fe94_f82b);
        (
            BinaryRandomizer::from_randomize(self.randomize, bits as u32),
            BinaryRandomizer::from_randomize(self.randomize, (bits >> 32) as u32),
        )
    }
}

impl Sampler for ZSobolSampler {
    fn name(&self) -> &str {
        "zsobol"
    }

    fn get_1d(&self, pixel: (u32, u32), index: u32, dim: u32) -> f32 {
        let i = self.sample_index(pixel, index, dim);
        sobol_sample(i, 0, self.randomizers(dim).0)
    }

    fn get_2d(&self, pixel: (u32, u32), index: u32, dim: u32) -> Vec2 {
        let i = self.sample_index(pixel, index, dim);
        let (rx, ry) = self.randomizers(dim);
        Vec2::new(sobol_sample(i, 0, rx), sobol_sample(i, 1, ry))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_table_is_complete() {
        let mut all: Vec<[u8; 4]> = PERMUTATIONS_4.to_vec();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 24);
        assert!(all.iter().all(|p| {
            let mut q = *p;
            q.sort();
            q == [0, 1, 2, 3]
        }));
    }

    #[test]
    fn tables_and_stream_match_the_definition() {
        // The nibble tables (bit-reversed for Owen) and the per-sample key
        // of SampleStream must give the values of the plain definition
        // (`sample_dim_untabulated`) bit for bit, in every dimension.
        use crate::sampling::SampleStream;
        for randomize in [
            Randomize::None,
            Randomize::Xor,
            Randomize::Owen,
            Randomize::CranleyPatterson,
        ] {
            for resolution in [(1, 1), (5, 3), (256, 200)] {
                let config = SamplerConfig {
                    spp: 64,
                    seed: 9,
                    randomize,
                    resolution,
                    ..Default::default()
                };
                let s = SobolSampler::new(&config, &mut Vec::new()).unwrap();
                for (pixel, index) in [((0, 0), 0), ((4, 2), 5), ((3, 1), 63), ((200, 150), 37)] {
                    let g = s.global_index(pixel, index);
                    let mut st = SampleStream::new(&s, pixel, index);
                    for dim in (0..TABULATED_DIMENSIONS as u32 + 20).step_by(3) {
                        let want = s.sample_dim_untabulated(g, pixel, dim);
                        assert_eq!(s.sample_dim(g, pixel, dim).to_bits(), want.to_bits());
                        assert_eq!(s.get_1d(pixel, index, dim).to_bits(), want.to_bits());
                        st.seek(dim);
                        let p = st.next_2d();
                        assert_eq!(p, s.get_2d(pixel, index, dim));
                        assert_eq!(p.x.to_bits(), want.to_bits(), "{randomize:?} {dim}");
                    }
                }
            }
        }
    }

    #[test]
    fn morton() {
        assert_eq!(encode_morton2(0, 0), 0);
        assert_eq!(encode_morton2(1, 0), 1);
        assert_eq!(encode_morton2(0, 1), 2);
        assert_eq!(encode_morton2(3, 3), 15);
        assert_eq!(encode_morton2(0xffff, 0), 0x5555_5555);
    }
}
