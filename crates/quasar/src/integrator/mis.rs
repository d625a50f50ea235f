//! Multiple importance sampling weights (Veach & Guibas 1995), and the
//! `--mis` switch that chooses how light sampling and BSDF sampling are
//! combined.
//!
//! ```
//! use quasar::integrator::mis::Mis;
//! // Without MIS, light sampling owns every direction a light can be
//! // sampled in; BSDF sampling only what it cannot reach.
//! assert_eq!(Mis::Off.light_weight(0.3, 0.7), 1.0);
//! assert_eq!(Mis::Off.bsdf_weight(0.7, 0.3), 0.0);
//! assert_eq!(Mis::Off.bsdf_weight(0.7, 0.0), 1.0);
//! let (a, b) = (Mis::Power.light_weight(0.3, 0.7), Mis::Power.bsdf_weight(0.7, 0.3));
//! assert!((a + b - 1.0).abs() < 1e-6);
//! ```

/// How the light-sampling (next-event) and BSDF-sampling estimates of
/// direct light are combined. Every choice gives weights that sum to one
/// for each direction, so none double counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mis {
    /// The power heuristic, β = 2 (Veach's recommendation; the default).
    #[default]
    Power,
    /// The balance heuristic (provably within a factor of the best
    /// combination, Veach 1997 §9.2).
    Balance,
    /// No combination: light sampling takes all it can sample, BSDF
    /// sampling only directions of zero light pdf (delta lights excepted,
    /// they cannot be hit anyway).
    Off,
}

impl Mis {
    /// Parses `power`, `balance` or `off`.
    pub fn parse(s: &str) -> Option<Mis> {
        match s {
            "power" => Some(Mis::Power),
            "balance" => Some(Mis::Balance),
            "off" | "none" => Some(Mis::Off),
            _ => None,
        }
    }

    /// The switch's name.
    pub fn name(self) -> &'static str {
        match self {
            Mis::Power => "power",
            Mis::Balance => "balance",
            Mis::Off => "off",
        }
    }

    /// Weight of a light sample (density `light_pdf`, the BSDF strategy
    /// would have had `bsdf_pdf`), one sample of each strategy.
    #[inline]
    pub fn light_weight(self, light_pdf: f32, bsdf_pdf: f32) -> f32 {
        match self {
            Mis::Power => power_heuristic(light_pdf, bsdf_pdf),
            Mis::Balance => balance_heuristic(light_pdf, bsdf_pdf),
            Mis::Off => 1.0,
        }
    }

    /// Weight of a BSDF sample that found an emitter (density `bsdf_pdf`;
    /// light sampling would have had `light_pdf`).
    #[inline]
    pub fn bsdf_weight(self, bsdf_pdf: f32, light_pdf: f32) -> f32 {
        match self {
            Mis::Power => power_heuristic(bsdf_pdf, light_pdf),
            Mis::Balance => balance_heuristic(bsdf_pdf, light_pdf),
            Mis::Off => (light_pdf <= 0.0) as u8 as f32,
        }
    }

    /// Weight of strategy a with `n_a` samples of density `p_a` against
    /// strategy b with `n_b` of `p_b` (the multi-sample heuristics,
    /// Veach 1997 eq. 9.13); `a_is_light` says which side `Off` favours.
    #[inline]
    pub fn weight_n(self, n_a: u32, p_a: f32, n_b: u32, p_b: f32, a_is_light: bool) -> f32 {
        let (a, b) = (n_a as f32 * p_a, n_b as f32 * p_b);
        match self {
            Mis::Power => power_heuristic(a, b),
            Mis::Balance => balance_heuristic(a, b),
            Mis::Off => {
                if a_is_light {
                    (n_a > 0) as u8 as f32
                } else {
                    (b <= 0.0) as u8 as f32
                }
            }
        }
    }
}

/// The power heuristic with β = 2 for two strategies taking one sample
/// each: w_a = p_a² / (p_a² + p_b²).
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let (a, b) = (pdf_a * pdf_a, pdf_b * pdf_b);
    if a == 0.0 {
        return 0.0;
    }
    if a.is_infinite() {
        return 1.0;
    }
    a / (a + b)
}

/// The balance heuristic: w_a = p_a / (p_a + p_b).
#[inline]
pub fn balance_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    if pdf_a == 0.0 {
        return 0.0;
    }
    pdf_a / (pdf_a + pdf_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one() {
        for (a, b) in [(1.0, 2.0), (0.1, 10.0), (3.0, 3.0)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-6);
            assert!((balance_heuristic(a, b) + balance_heuristic(b, a) - 1.0).abs() < 1e-6);
        }
        assert_eq!(power_heuristic(0.0, 1.0), 0.0);
    }
}
