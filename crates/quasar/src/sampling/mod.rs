//! Samplers, warps and the random numbers behind them.
//!
//! A sample is a pure function of (pixel, sample index, dimension, seed):
//! the [`Sampler`] trait has no mutable state, so any sample of any pixel can
//! be drawn anywhere, in any order, on any thread, with the same result.
//! [`SampleStream`] walks the dimensions of one pixel sample in order, with
//! the fixed dimension budget of [`dims`].
//!
//! ```
//! use quasar::sampling::{IndependentSampler, Sampler, SampleStream};
//! let sampler = IndependentSampler::new(7);
//! let mut a = SampleStream::new(&sampler, (3, 4), 10);
//! let mut b = SampleStream::new(&sampler, (3, 4), 10);
//! assert_eq!(a.next_2d(), b.next_2d());
//! let u = a.next_1d();
//! assert!((0.0..1.0).contains(&u));
//! ```

pub mod cmj;
pub mod discrepancy;
pub mod distribution;
pub mod halton;
pub mod hammersley;
pub mod hash;
pub mod independent;
pub mod ldsampler;
pub mod nrooks;
pub mod orthogonal;
pub mod pcg32;
pub mod pmj02;
pub mod primes;
pub mod radical_inverse;
pub mod scramble;
pub mod sobol;
pub mod sobol_matrices;
pub mod spherical_triangle;
pub mod stratified;
pub mod warp;

pub use cmj::CmjSampler;
pub use halton::HaltonSampler;
pub use hammersley::HammersleySampler;
pub use independent::IndependentSampler;
pub use ldsampler::LdSampler;
pub use nrooks::NRooksSampler;
pub use orthogonal::OrthogonalArraySampler;
pub use pmj02::Pmj02Sampler;
pub use sobol::{PaddedSobolSampler, SobolSampler, ZSobolSampler};
pub use stratified::StratifiedSampler;

use glam::Vec2;
use pcg32::Pcg32;

/// The fixed dimension budget (DESIGN.md invariant 2): the camera consumes
/// [`dims::CAMERA`] dimensions, each bounce [`dims::PER_BOUNCE`], always in
/// the same order whether used or not, so low-discrepancy dimensions line up
/// across samples.
pub mod dims {
    /// Film position inside the pixel (2D, filter importance sampled).
    pub const PIXEL: u32 = 0;
    /// Lens position (2D).
    pub const LENS: u32 = 2;
    /// Time (1D, reserved).
    pub const TIME: u32 = 4;
    /// Dimensions the camera consumes.
    pub const CAMERA: u32 = 5;
    /// Offset of the light choice (1D) within a bounce.
    pub const LIGHT_CHOICE: u32 = 0;
    /// Offset of the point on the light (2D).
    pub const LIGHT_POINT: u32 = 1;
    /// Offset of the BSDF lobe choice (1D).
    pub const BSDF_LOBE: u32 = 3;
    /// Offset of the BSDF direction (2D).
    pub const BSDF_DIRECTION: u32 = 4;
    /// Offset of the Russian roulette decision (1D).
    pub const RUSSIAN_ROULETTE: u32 = 6;
    /// Dimensions each bounce consumes.
    pub const PER_BOUNCE: u32 = 7;

    /// First dimension of bounce `depth` (0 = first surface hit).
    #[inline]
    pub fn bounce(depth: u32) -> u32 {
        CAMERA + depth * PER_BOUNCE
    }
}

/// How a deterministic point set is randomized (`--randomize`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Randomize {
    /// The sampler's default.
    #[default]
    Default,
    /// No randomization: the plain deterministic points.
    None,
    /// Cranley–Patterson rotation: a random toroidal shift per dimension.
    CranleyPatterson,
    /// Random digit permutations (per digit position and dimension).
    Permute,
    /// Random digit scrambling by xor (Kollig–Keller "random digital shift").
    Xor,
    /// Nested uniform (Owen) scrambling, hash-based.
    Owen,
}

impl Randomize {
    /// Parses `none`, `cp`, `permute`, `xor`, `owen` (and `default`).
    pub fn parse(s: &str) -> Option<Randomize> {
        Some(match s {
            "default" => Randomize::Default,
            "none" => Randomize::None,
            "cp" => Randomize::CranleyPatterson,
            "permute" => Randomize::Permute,
            "xor" => Randomize::Xor,
            "owen" => Randomize::Owen,
            _ => return None,
        })
    }
}

/// What a sampler is built from.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerConfig {
    /// Samples per pixel the render will take (point sets like Hammersley
    /// and stratified patterns are built for this count).
    pub spp: u32,
    /// Seed of every random choice.
    pub seed: u64,
    /// Randomization of deterministic point sets.
    pub randomize: Randomize,
    /// Film size (samplers with one sequence over the image need it).
    pub resolution: (u32, u32),
    /// Jitter within strata (false: stratum centres).
    pub jitter: bool,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        SamplerConfig {
            spp: 16,
            seed: 0,
            randomize: Randomize::Default,
            resolution: (1, 1),
            jitter: true,
        }
    }
}

/// The sampler called `name` (or an alias: `lhs` for `nrooks`, `cmj` for
/// `multijitter`), built for `config`.
pub fn make_sampler(
    name: &str,
    config: &SamplerConfig,
    warnings: &mut Vec<String>,
) -> Result<Box<dyn Sampler>, String> {
    Ok(match name {
        "independent" => {
            if !matches!(config.randomize, Randomize::Default | Randomize::None) {
                return Err("sampler 'independent' takes no --randomize".into());
            }
            Box::new(IndependentSampler::new(config.seed))
        }
        "stratified" => Box::new(StratifiedSampler::new(config, warnings)?),
        "nrooks" | "lhs" => Box::new(NRooksSampler::new(config, warnings)?),
        "multijitter" | "cmj" => Box::new(CmjSampler::new(config, warnings)?),
        "pmj02" => Box::new(Pmj02Sampler::new(config, warnings)?),
        "ldsampler" => Box::new(LdSampler::new(config, warnings)?),
        "orthogonal" => Box::new(OrthogonalArraySampler::new(config, warnings)?),
        "halton" => Box::new(HaltonSampler::new(config, warnings)?),
        "hammersley" => Box::new(HammersleySampler::new(config, warnings)?),
        "sobol" => Box::new(SobolSampler::new(config, warnings)?),
        "paddedsobol" => Box::new(PaddedSobolSampler::new(config, warnings)?),
        "zsobol" => Box::new(ZSobolSampler::new(config, warnings)?),
        other => {
            return Err(format!(
                "unknown sampler '{other}' (known: {})",
                SAMPLER_NAMES.join(", ")
            ))
        }
    })
}

/// Names [`make_sampler`] knows.
pub const SAMPLER_NAMES: &[&str] = &[
    "independent",
    "stratified",
    "nrooks",
    "multijitter",
    "pmj02",
    "ldsampler",
    "orthogonal",
    "halton",
    "hammersley",
    "sobol",
    "paddedsobol",
    "zsobol",
];

/// A sample generator: a pure function of pixel, sample index and
/// dimension (its seed and randomization are fixed at construction).
///
/// Every value lies in [0, 1). `get_2d(p, i, d)` covers dimensions `d` and
/// `d + 1`; samplers whose 2D points are better than two 1D values (Sobol'
/// pairs, jittered strata) return those.
pub trait Sampler: Send + Sync {
    /// A short name ("independent", "sobol", ...).
    fn name(&self) -> &str;
    /// Dimension `dim` of sample `index` of `pixel`.
    fn get_1d(&self, pixel: (u32, u32), index: u32, dim: u32) -> f32;
    /// Dimensions `dim` and `dim + 1` of sample `index` of `pixel`.
    fn get_2d(&self, pixel: (u32, u32), index: u32, dim: u32) -> Vec2 {
        Vec2::new(
            self.get_1d(pixel, index, dim),
            self.get_1d(pixel, index, dim + 1),
        )
    }
    /// For samplers whose dimension `d` of a sample is output `d` of one
    /// PCG32 generator (`independent`), that generator at dimension 0 of
    /// sample `index` of `pixel`; `None` (the default) otherwise. Such a
    /// sampler's `get_2d(p, i, d)` must equal `(get_1d(p, i, d), get_1d(p, i,
    /// d + 1))`. [`SampleStream`] then steps the generator instead of hashing
    /// (pixel, index) and jumping to the dimension on every draw; the values
    /// are the same bit for bit.
    fn sequential_rng(&self, _pixel: (u32, u32), _index: u32) -> Option<Pcg32> {
        None
    }
    /// What every dimension of sample `index` of `pixel` needs and only
    /// (pixel, index) determines (the Sobol' sampler's index in its global
    /// sequence), for [`SampleStream`] to compute once per sample and pass
    /// to [`Sampler::get_1d_keyed`] and [`Sampler::get_2d_keyed`]; 0 by
    /// default.
    fn sample_key(&self, _pixel: (u32, u32), _index: u32) -> u64 {
        0
    }
    /// [`Sampler::get_1d`] given `key = self.sample_key(pixel, index)`:
    /// the same value bit for bit, maybe faster.
    fn get_1d_keyed(&self, key: u64, pixel: (u32, u32), index: u32, dim: u32) -> f32 {
        let _ = key;
        self.get_1d(pixel, index, dim)
    }
    /// [`Sampler::get_2d`] given `key = self.sample_key(pixel, index)`:
    /// the same value bit for bit, maybe faster.
    fn get_2d_keyed(&self, key: u64, pixel: (u32, u32), index: u32, dim: u32) -> Vec2 {
        let _ = key;
        self.get_2d(pixel, index, dim)
    }
}

/// The samples of one bounce, in the order of [`dims`]
/// ([`SampleStream::next_bounce`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BounceSample {
    /// Which light next-event estimation picks ([`dims::LIGHT_CHOICE`]).
    pub light_choice: f32,
    /// The point on that light ([`dims::LIGHT_POINT`]).
    pub light_point: Vec2,
    /// The BSDF lobe ([`dims::BSDF_LOBE`]).
    pub bsdf_lobe: f32,
    /// The BSDF direction ([`dims::BSDF_DIRECTION`]).
    pub bsdf_direction: Vec2,
    /// The Russian roulette decision ([`dims::RUSSIAN_ROULETTE`]).
    pub russian_roulette: f32,
}

/// A PCG32 generator kept at a known dimension, for [`SampleStream`].
struct SequentialRng {
    /// The generator at dimension 0 (kept for backward seeks).
    start: Pcg32,
    /// The generator at dimension `at`.
    cur: Pcg32,
    at: u32,
    /// `cur`'s offsets for [`Pcg32::next_f32x7_avx2`] where the CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    wide: Option<[u64; 8]>,
}

impl SequentialRng {
    /// The generator positioned at dimension `dim`: a forward jump costs
    /// O(log delta) and none at all when draws are consecutive.
    #[inline]
    fn at(&mut self, dim: u32) -> &mut Pcg32 {
        if dim != self.at {
            if dim < self.at {
                self.cur = self.start.clone();
                self.at = 0;
            }
            self.cur.advance(u64::from(dim - self.at));
        }
        &mut self.cur
    }
}

/// A cursor over the dimensions of one pixel sample.
pub struct SampleStream<'a> {
    sampler: &'a dyn Sampler,
    pixel: (u32, u32),
    index: u32,
    dim: u32,
    /// The sampler's generator, when it has one (see [`Sampler::sequential_rng`]).
    rng: Option<SequentialRng>,
    /// [`Sampler::sample_key`] of this sample.
    key: u64,
}

impl<'a> SampleStream<'a> {
    /// Starts sample `index` of `pixel` at dimension 0.
    pub fn new(sampler: &'a dyn Sampler, pixel: (u32, u32), index: u32) -> Self {
        let rng = sampler
            .sequential_rng(pixel, index)
            .map(|start| SequentialRng {
                cur: start.clone(),
                #[cfg(target_arch = "x86_64")]
                wide: std::arch::is_x86_feature_detected!("avx2").then(|| start.steps8_offsets()),
                start,
                at: 0,
            });
        let key = if rng.is_some() {
            0
        } else {
            sampler.sample_key(pixel, index)
        };
        SampleStream {
            sampler,
            pixel,
            index,
            dim: 0,
            rng,
            key,
        }
    }

    /// The next dimension.
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        let v = match &mut self.rng {
            Some(rng) => {
                let v = rng.at(self.dim).next_f32();
                rng.at = self.dim + 1;
                v
            }
            None => self
                .sampler
                .get_1d_keyed(self.key, self.pixel, self.index, self.dim),
        };
        self.dim += 1;
        v
    }

    /// The next two dimensions as a 2D point.
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let v = match &mut self.rng {
            Some(rng) => {
                let g = rng.at(self.dim);
                let x = g.next_f32();
                let v = Vec2::new(x, g.next_f32());
                rng.at = self.dim + 2;
                v
            }
            None => self
                .sampler
                .get_2d_keyed(self.key, self.pixel, self.index, self.dim),
        };
        self.dim += 2;
        v
    }

    /// The [`dims::PER_BOUNCE`] dimensions from `dim` on, as `seek(dim)`
    /// and then `next_1d`, `next_2d`, `next_1d`, `next_2d`, `next_1d` give
    /// them (the same values bit for bit), with one position check for a
    /// sequential generator instead of one per draw.
    #[inline(always)]
    pub fn next_bounce(&mut self, dim: u32) -> BounceSample {
        self.dim = dim;
        if let Some(rng) = &mut self.rng {
            rng.at(dim);
            let g = &mut rng.cur;
            let mut u = [0.0f32; 8];
            #[cfg(target_arch = "x86_64")]
            if let Some(offsets) = &rng.wide {
                // SAFETY: `wide` is set only where AVX2 was detected.
                u = unsafe { g.next_f32x7_avx2(offsets) };
            } else {
                for v in &mut u[..dims::PER_BOUNCE as usize] {
                    *v = g.next_f32();
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            for v in &mut u[..dims::PER_BOUNCE as usize] {
                *v = g.next_f32();
            }
            rng.at = dim + dims::PER_BOUNCE;
            self.dim = dim + dims::PER_BOUNCE;
            return BounceSample {
                light_choice: u[0],
                light_point: Vec2::new(u[1], u[2]),
                bsdf_lobe: u[3],
                bsdf_direction: Vec2::new(u[4], u[5]),
                russian_roulette: u[6],
            };
        }
        // Fields are evaluated in the order written: the order of `dims`.
        BounceSample {
            light_choice: self.next_1d(),
            light_point: self.next_2d(),
            bsdf_lobe: self.next_1d(),
            bsdf_direction: self.next_2d(),
            russian_roulette: self.next_1d(),
        }
    }

    /// Moves to dimension `dim` (to keep the per-bounce budget fixed).
    #[inline]
    pub fn seek(&mut self, dim: u32) {
        self.dim = dim;
    }

    /// The dimension the next draw will use.
    #[inline]
    pub fn dimension(&self) -> u32 {
        self.dim
    }

    /// The pixel this stream samples.
    pub fn pixel(&self) -> (u32, u32) {
        self.pixel
    }

    /// The sample index of this stream.
    pub fn index(&self) -> u32 {
        self.index
    }

    /// The sampler behind this stream.
    pub fn sampler(&self) -> &'a dyn Sampler {
        self.sampler
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_bounce_equals_the_single_draws() {
        // Bit for bit what seek + next_1d / next_2d give, for a sequential
        // generator (forward skips, backward seeks, consecutive blocks) and
        // for samplers drawn per dimension (Sobol' pairs).
        let config = SamplerConfig {
            spp: 8,
            resolution: (8, 8),
            ..Default::default()
        };
        let mut warnings = Vec::new();
        for name in ["independent", "sobol", "zsobol", "stratified"] {
            let sampler = make_sampler(name, &config, &mut warnings).unwrap();
            for index in [0u32, 3, 7] {
                let mut a = SampleStream::new(sampler.as_ref(), (2, 5), index);
                let mut b = SampleStream::new(sampler.as_ref(), (2, 5), index);
                a.next_2d();
                b.next_2d();
                for dim in [5u32, 12, 19, 40, 9, 9, 16] {
                    let u = a.next_bounce(dim);
                    b.seek(dim);
                    let v = BounceSample {
                        light_choice: b.next_1d(),
                        light_point: b.next_2d(),
                        bsdf_lobe: b.next_1d(),
                        bsdf_direction: b.next_2d(),
                        russian_roulette: b.next_1d(),
                    };
                    assert_eq!(format!("{u:?}"), format!("{v:?}"), "{name} {index} {dim}");
                    assert_eq!(a.dimension(), b.dimension());
                    assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits());
                }
            }
        }
    }
}
