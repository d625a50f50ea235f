//! `--rr`: when a path ends.
//!
//! | mode | survival probability q at each bounce from `rr_depth` | bias |
//! |---|---|---|
//! | `throughput` | min(max(β) η², 0.95) (Mitsuba 3, pbrt-v4) | none |
//! | `reflectance` | min(max(albedo), 0.95): the lecture's P = albedo, absorption α = 1 − P | none |
//! | `off` | 1: paths end only at `max_depth` | darker (missing long paths) |
//!
//! Survivors are reweighted by 1/q, so the estimate's expectation is kept
//! (Arvo & Kirk 1990). q is capped at 0.95 so that paths in a white
//! furnace still end. A `radiance_threshold` cut (ending paths whose
//! throughput falls below it, without reweighting) is always biased
//! darker; it is there to show why roulette is needed.
//!
//! ```
//! use glam::Vec3;
//! use quasar::integrator::roulette::RussianRoulette;
//! let q = RussianRoulette::Reflectance.survival(Vec3::splat(0.2), 1.0, Vec3::splat(0.5));
//! assert_eq!(q, 0.5);
//! assert_eq!(RussianRoulette::Off.survival(Vec3::splat(0.2), 1.0, Vec3::ZERO), 1.0);
//! ```

use glam::Vec3;

/// The Russian roulette rule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RussianRoulette {
    /// Survival by the path throughput (and the squared relative index).
    #[default]
    Throughput,
    /// Survival by the albedo of the surface just left.
    Reflectance,
    /// No roulette.
    Off,
}

impl RussianRoulette {
    /// Parses `throughput`, `reflectance` or `off`.
    pub fn parse(s: &str) -> Option<RussianRoulette> {
        match s {
            "throughput" => Some(RussianRoulette::Throughput),
            "reflectance" | "albedo" => Some(RussianRoulette::Reflectance),
            "off" | "none" => Some(RussianRoulette::Off),
            _ => None,
        }
    }

    /// The switch's name.
    pub fn name(self) -> &'static str {
        match self {
            RussianRoulette::Throughput => "throughput",
            RussianRoulette::Reflectance => "reflectance",
            RussianRoulette::Off => "off",
        }
    }

    /// Survival probability given the path throughput `beta`, the product
    /// of relative indices `eta` and the albedo of the last surface.
    #[inline]
    pub fn survival(self, beta: Vec3, eta: f32, albedo: Vec3) -> f32 {
        match self {
            RussianRoulette::Throughput => (beta.max_element() * eta * eta).min(0.95),
            RussianRoulette::Reflectance => albedo.max_element().clamp(0.0, 0.95),
            RussianRoulette::Off => 1.0,
        }
    }
}
