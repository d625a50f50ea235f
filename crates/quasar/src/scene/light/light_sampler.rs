//! The light sampler: how next-event estimation picks one of the scene's
//! lights (pbrt-v4's `lightsampler` integrator parameter).
//!
//! | value | probability of light i | |
//! |---|---|---|
//! | `skip-constant` (default) | 1 / N' over the N' lights other than a constant environment, 0 for that one | `uniform` where the scene has no constant environment |
//! | `uniform` | 1 / N | Mitsuba 3's choice |
//! | `power` | Φ_i / Σ Φ | pbrt-v4's `power` |
//!
//! `skip-constant` leaves a constant environment (`constant`) to BSDF
//! sampling alone: a path that escapes counts its radiance with MIS weight
//! 1, as the light's density in the mixture is 0 (pbrt-v4 returns no light
//! sample for its uniform infinite light, `allowIncompletePDF`; here the
//! light is not chosen either, so its share of the light samples goes to
//! the other lights). The estimate stays unbiased because BSDF sampling
//! reaches every direction where the BSDF is not zero. It is the better
//! strategy because a uniform direction on the sphere never samples the
//! sky better than the BSDF does: half of them point below the surface, and
//! the rest ignore the cosine and the lobe. At 64 spp on `scenes/spot-sky.xml`
//! (a point light and a sky) the relMSE falls 15× (2.9e-3 to 1.9e-4), as
//! the point light's samples no longer carry the choice between two lights;
//! on `scenes/materials.xml` (two area lights and a sky) by 31 %; on a sky
//! alone, by 36 % while a fifth of the rays (the shadow rays towards the
//! sky: 3.03 to 2.42 million at 16 spp) are saved (`docs/performance.md`, "Skipping the constant
//! environment in the light choice").
//!
//! Choosing by power is optimal only where every light contributes in
//! proportion to its power. It is not where a weak light is close or seen
//! in a glossy reflection: Veach's MIS scene has one sphere light 200× as
//! powerful as the other four, which then get 0.5 % of the light samples
//! each, and its per-pixel relMSE at 16 spp was 0.121 by power against
//! 0.0236 uniform (Mitsuba 0.0223). Infinite lights make it worse: their
//! power is their flux through the scene's bounding sphere, which grows
//! with the scene. Uniform choice has no such failure: no light gets less
//! than 1/N of the samples (`docs/performance.md`, "Light sampler").
//!
//! ```
//! use quasar::scene::light::{LightDistribution, LightSampler};
//! let powers = [200.0, 1.0, 1.0];
//! // The third light is a constant environment.
//! let constant = [false, false, true];
//! let by_power = LightSampler::Power.distribution(&powers, &constant);
//! let uniform = LightSampler::Uniform.distribution(&powers, &constant);
//! let skip = LightSampler::SkipConstant.distribution(&powers, &constant);
//! assert!((by_power.pmf(0) - 200.0 / 202.0).abs() < 1e-6);
//! assert_eq!(uniform.pmf(2), 1.0 / 3.0);
//! assert_eq!((skip.pmf(0), skip.pmf(2)), (0.5, 0.0));
//! // A constant environment alone: no light is ever chosen.
//! let sky = LightSampler::SkipConstant.distribution(&[1.0], &[true]);
//! assert_eq!(sky.sample(0.5), None);
//! assert_eq!(LightSampler::parse("power"), Some(LightSampler::Power));
//! assert_eq!(LightSampler::default(), LightSampler::SkipConstant);
//! ```

use super::LightDistribution;

/// How a light is chosen for next-event estimation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightSampler {
    /// Every light but a constant environment with the same probability;
    /// the constant environment never (BSDF sampling estimates it).
    #[default]
    SkipConstant,
    /// Every light with probability 1/N.
    Uniform,
    /// Proportional to the lights' power.
    Power,
}

impl LightSampler {
    /// The names [`LightSampler::parse`] takes.
    pub const NAMES: &'static [&'static str] = &["skip-constant", "uniform", "power"];

    /// `skip-constant`, `uniform` or `power`.
    pub fn parse(s: &str) -> Option<LightSampler> {
        match s {
            "skip-constant" => Some(LightSampler::SkipConstant),
            "uniform" => Some(LightSampler::Uniform),
            "power" => Some(LightSampler::Power),
            _ => None,
        }
    }

    /// The name [`LightSampler::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            LightSampler::SkipConstant => "skip-constant",
            LightSampler::Uniform => "uniform",
            LightSampler::Power => "power",
        }
    }

    /// The distribution over lights of power `powers`, of which those
    /// flagged in `constant_environment` are constant environments.
    pub fn distribution(self, powers: &[f32], constant_environment: &[bool]) -> LightDistribution {
        LightDistribution::from_weights(&self.weights(powers, constant_environment), self)
    }

    /// Probability 1 for every light but those flagged in `apart` that
    /// `self` gives a probability, 0 for the others: the distribution
    /// whose `pmf` the MIS weights read where every light is sampled at
    /// each vertex ([`LightSamples::All`]; it is not sampled).
    pub fn every(
        self,
        powers: &[f32],
        constant_environment: &[bool],
        apart: &[bool],
    ) -> LightDistribution {
        let w = self.weights(powers, constant_environment);
        let pmf: Vec<f32> = w
            .iter()
            .zip(apart)
            .map(|(&w, &a)| if w > 0.0 && !a { 1.0 } else { 0.0 })
            .collect();
        LightDistribution::with_pmf(pmf)
    }

    /// [`LightSampler::distribution`] without the lights flagged in
    /// `apart` (sampled apart: [`DeltaLights`]); with none left, no light
    /// is ever chosen.
    pub fn distribution_without(
        self,
        powers: &[f32],
        constant_environment: &[bool],
        apart: &[bool],
    ) -> LightDistribution {
        let mut w = self.weights(powers, constant_environment);
        for (w, &a) in w.iter_mut().zip(apart) {
            if a {
                *w = 0.0;
            }
        }
        LightDistribution::excluding(&w)
    }

    fn weights(self, powers: &[f32], constant_environment: &[bool]) -> Vec<f32> {
        debug_assert_eq!(powers.len(), constant_environment.len());
        match self {
            LightSampler::SkipConstant => constant_environment
                .iter()
                .map(|&c| if c { 0.0 } else { 1.0 })
                .collect(),
            LightSampler::Uniform => vec![1.0; powers.len()],
            LightSampler::Power => powers.to_vec(),
        }
    }
}

impl LightDistribution {
    /// The distribution of `sampler` over `weights`: all zero means none
    /// for `skip-constant` (every light is a constant environment), uniform
    /// for the others (as before there was a choice to skip).
    fn from_weights(weights: &[f32], sampler: LightSampler) -> LightDistribution {
        match sampler {
            LightSampler::SkipConstant => LightDistribution::excluding(weights),
            _ => LightDistribution::new(weights),
        }
    }
}

/// How next-event estimation treats point-like lights (`point`, `spot`,
/// `directional`), whose sample needs no random numbers: the integrator
/// property `delta_lights`.
///
/// | value | |
/// |---|---|
/// | `auto` (default) | `all` with at most [`DeltaLights::AUTO_MAX`] of them, else `choose` |
/// | `all` | each one at every vertex (a shadow ray each), apart from the one light chosen among the others |
/// | `choose` | one light chosen among all of them, these included (Mitsuba 3) |
///
/// Choosing one light among several leaves each delta light's contribution
/// to the chance of being chosen: a deterministic term (given visibility)
/// becomes a coin flip, with variance of the order of its square. Taking
/// every one of them at each vertex removes that variance at the price of
/// their shadow rays and BSDF evaluations (pbrt-v3's "sample all lights"
/// for the lights that need no samples). The light choice is then over the
/// other lights only (delta lights are never hit by BSDF samples, so no
/// MIS weight involves them), and the dimension budget of a bounce is
/// unchanged. On `scenes/lights-textures.xml` (a spot light, a directional
/// light and an environment map) at 32 spp the relMSE halves (3.30e-3 to
/// 1.60e-3) for 47 % more render time (`docs/performance.md`, "Delta
/// lights apart").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DeltaLights {
    /// `All` with at most [`DeltaLights::AUTO_MAX`] delta lights.
    #[default]
    Auto,
    /// Every delta light at every vertex.
    All,
    /// Delta lights take part in the light choice.
    Choose,
}

impl DeltaLights {
    /// The names [`DeltaLights::parse`] takes.
    pub const NAMES: &'static [&'static str] = &["auto", "all", "choose"];

    /// Most delta lights `Auto` samples at every vertex: a shadow ray each.
    pub const AUTO_MAX: usize = 4;

    /// `auto`, `all` or `choose`.
    pub fn parse(s: &str) -> Option<DeltaLights> {
        match s {
            "auto" => Some(DeltaLights::Auto),
            "all" => Some(DeltaLights::All),
            "choose" => Some(DeltaLights::Choose),
            _ => None,
        }
    }

    /// The name [`DeltaLights::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            DeltaLights::Auto => "auto",
            DeltaLights::All => "all",
            DeltaLights::Choose => "choose",
        }
    }

    /// Whether `count` delta lights are sampled at every vertex.
    pub fn all(self, count: usize) -> bool {
        match self {
            DeltaLights::Auto => count <= Self::AUTO_MAX,
            DeltaLights::All => true,
            DeltaLights::Choose => false,
        }
    }
}

/// How many lights next-event estimation samples at a vertex: the
/// integrator property `light_samples`.
///
/// | value | |
/// |---|---|
/// | `auto` (default) | `all` with at most [`LightSamples::AUTO_MAX`] lights taking part, else `one` |
/// | `all` | one sample of every light the light sampler gives a probability (each delta light too), at every vertex |
/// | `one` | one light, chosen by the light sampler (Mitsuba 3), besides the delta lights [`DeltaLights`] takes apart |
///
/// With one light chosen among N, each light's contribution is found at a
/// vertex with probability about 1/N, and the choice itself becomes most of
/// the variance where one light dominates a pixel. Veach's MIS scene shows
/// both sides: its backdrop is lit by a sphere light 200× as powerful as
/// the other four, which a uniform choice picks a fifth of the time, while
/// each plate reflects one of the four small ones, which a choice by power
/// starves. Sampling every light serves both: relMSE at 32 spp 1.15e-2 →
/// 1.19e-3 for 2.9× the time (the eight-lane kernel takes one light a
/// vertex, so it stands aside); materials (two area lights) 4.19e-3 →
/// 2.42e-3 for 1.45× (pbrt-v3's `UniformSampleAllLights`;
/// `docs/performance.md`, "Every light at every vertex"). Where several
/// lights of like power light diffuse surfaces, the choice costs less
/// variance and `one` can be the more efficient. A constant environment
/// left to BSDF sampling (`skip-constant`) takes no part, and where at most
/// one light that is not a delta light takes part, `all` is `one` (with
/// the delta lights apart).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightSamples {
    /// `All` with at most [`LightSamples::AUTO_MAX`] lights taking part.
    #[default]
    Auto,
    /// A sample of every light at every vertex.
    All,
    /// One light chosen by the light sampler.
    One,
}

impl LightSamples {
    /// The names [`LightSamples::parse`] takes.
    pub const NAMES: &'static [&'static str] = &["auto", "all", "one"];

    /// Most lights `Auto` samples at every vertex: a shadow ray each.
    pub const AUTO_MAX: usize = 8;

    /// `auto`, `all` or `one`.
    pub fn parse(s: &str) -> Option<LightSamples> {
        match s {
            "auto" => Some(LightSamples::Auto),
            "all" => Some(LightSamples::All),
            "one" => Some(LightSamples::One),
            _ => None,
        }
    }

    /// The name [`LightSamples::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            LightSamples::Auto => "auto",
            LightSamples::All => "all",
            LightSamples::One => "one",
        }
    }

    /// Whether `count` lights taking part are all sampled at every vertex.
    pub fn all(self, count: usize) -> bool {
        match self {
            LightSamples::Auto => count <= Self::AUTO_MAX,
            LightSamples::All => true,
            LightSamples::One => false,
        }
    }
}
