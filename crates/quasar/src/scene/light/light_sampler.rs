//! The light sampler: how next-event estimation picks one of the scene's
//! lights (pbrt-v4's `lightsampler` integrator parameter).
//!
//! | value | probability of light i | |
//! |---|---|---|
//! | `uniform` (default) | 1 / N | Mitsuba 3's choice |
//! | `power` | Φ_i / Σ Φ | pbrt-v4's `power` |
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
//! let by_power = LightSampler::Power.distribution(&powers);
//! let uniform = LightSampler::Uniform.distribution(&powers);
//! assert!((by_power.pmf(0) - 200.0 / 202.0).abs() < 1e-6);
//! assert_eq!(uniform.pmf(2), 1.0 / 3.0);
//! assert_eq!(LightSampler::parse("power"), Some(LightSampler::Power));
//! ```

use super::LightDistribution;

/// How a light is chosen for next-event estimation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightSampler {
    /// Every light with probability 1/N.
    #[default]
    Uniform,
    /// Proportional to the lights' power.
    Power,
}

impl LightSampler {
    /// The names [`LightSampler::parse`] takes.
    pub const NAMES: &'static [&'static str] = &["uniform", "power"];

    /// `uniform` or `power`.
    pub fn parse(s: &str) -> Option<LightSampler> {
        match s {
            "uniform" => Some(LightSampler::Uniform),
            "power" => Some(LightSampler::Power),
            _ => None,
        }
    }

    /// The name [`LightSampler::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            LightSampler::Uniform => "uniform",
            LightSampler::Power => "power",
        }
    }

    /// The distribution over lights of power `powers`.
    pub fn distribution(self, powers: &[f32]) -> LightDistribution {
        match self {
            LightSampler::Uniform => LightDistribution::new(&vec![1.0; powers.len()]),
            LightSampler::Power => LightDistribution::new(powers),
        }
    }
}
