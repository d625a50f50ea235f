//! Microfacet distributions (Beckmann and GGX / Trowbridge–Reitz, isotropic
//! or anisotropic) with Smith's shadowing-masking and the sampling of
//! visible normals, as Mitsuba 3's `MicrofacetDistribution`.
//!
//! - D: Walter et al. 2007, "Microfacet Models for Refraction through Rough
//!   Surfaces", eqs. 25 and 33, with the anisotropic forms of Heitz 2014,
//!   "Understanding the Masking-Shadowing Function", eqs. 71 and 75.
//! - Smith G1 = 1 / (1 + Λ) (Heitz 2014, eqs. 72 and 86), with the exact Λ
//!   for Beckmann (Mitsuba uses a rational fit with < 0.35 % error; the
//!   exact form keeps the visible-normal pdf normalized, which the
//!   chi-square tests check to 1e-3).
//! - Visible normals: GGX by Heitz 2018, "Sampling the GGX Distribution of
//!   Visible Normals" (the hemisphere construction); Beckmann by Jakob
//!   2014, "An Improved Visible Normal Sampling Routine for the Beckmann
//!   Distribution" (Newton inversion of the slope CDF in the erf domain),
//!   both through the stretch / sample in the α = 1 configuration /
//!   unstretch scheme of Heitz & d'Eon 2014.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::microfacet::{MicrofacetDistribution, MicrofacetType};
//! let d = MicrofacetDistribution::new(MicrofacetType::Ggx, 0.3, 0.3, true);
//! let wi = Vec3::new(0.6, 0.0, 0.8);
//! let (m, pdf) = d.sample(wi, Vec2::new(0.25, 0.75));
//! assert!((m.length() - 1.0).abs() < 1e-5 && m.z > 0.0);
//! assert!((d.pdf(wi, m) - pdf).abs() <= 1e-4 * pdf);
//! ```

use crate::sampling::warp;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::f64::consts::PI as PI64;
use std::sync::OnceLock;

/// The shape of the microfacet normal distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetType {
    /// Beckmann: a Gaussian distribution of slopes.
    Beckmann,
    /// GGX / Trowbridge–Reitz: longer tails.
    Ggx,
}

impl MicrofacetType {
    /// Mitsuba's `distribution` names (case-insensitive).
    pub fn parse(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "beckmann" => Some(MicrofacetType::Beckmann),
            "ggx" => Some(MicrofacetType::Ggx),
            _ => None,
        }
    }
}

/// Least roughness: Mitsuba clamps `alpha_u`, `alpha_v` to 1e-4.
pub const MIN_ALPHA: f32 = 1e-4;

/// A microfacet distribution in the local frame (macro normal +z, `alpha_u`
/// along x, `alpha_v` along y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MicrofacetDistribution {
    /// Distribution shape.
    pub kind: MicrofacetType,
    /// Roughness along the first tangent.
    pub alpha_u: f32,
    /// Roughness along the second tangent.
    pub alpha_v: f32,
    /// Sample visible normals (true) or D(m) cos θm (false).
    pub sample_visible: bool,
}

impl MicrofacetDistribution {
    /// A distribution; roughness values below [`MIN_ALPHA`] are clamped.
    pub fn new(kind: MicrofacetType, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Self {
        MicrofacetDistribution {
            kind,
            alpha_u: alpha_u.max(MIN_ALPHA),
            alpha_v: alpha_v.max(MIN_ALPHA),
            sample_visible,
        }
    }

    /// Multiplies both roughness values (Walter et al.'s widening trick).
    pub fn scale_alpha(&mut self, s: f32) {
        self.alpha_u *= s;
        self.alpha_v *= s;
    }

    /// True when `alpha_u == alpha_v`.
    pub fn is_isotropic(&self) -> bool {
        self.alpha_u == self.alpha_v
    }

    /// The distribution of normals D(m) (per unit solid angle of m; its
    /// projection ∫ D(m) cos θm dm = 1).
    pub fn eval(&self, m: Vec3) -> f32 {
        let cos2 = m.z * m.z;
        let (xu, yv) = (m.x / self.alpha_u, m.y / self.alpha_v);
        let a_uv = self.alpha_u * self.alpha_v;
        let d = match self.kind {
            MicrofacetType::Beckmann => {
                (-(xu * xu + yv * yv) / cos2).exp() / (PI * a_uv * cos2 * cos2)
            }
            MicrofacetType::Ggx => {
                let t = xu * xu + yv * yv + cos2;
                1.0 / (PI * a_uv * t * t)
            }
        };
        if d * m.z > 1e-20 && d.is_finite() {
            d
        } else {
            0.0
        }
    }

    /// Smith's Λ(v) for the distribution (Heitz 2014, eqs. 72 and 86).
    fn smith_lambda(&self, v: Vec3) -> f32 {
        let xy2 = (self.alpha_u * v.x).powi(2) + (self.alpha_v * v.y).powi(2);
        if xy2 == 0.0 {
            return 0.0;
        }
        // α tan θ of the direction, squared.
        let t2 = xy2 / (v.z * v.z);
        match self.kind {
            MicrofacetType::Beckmann => {
                let a = 1.0 / (t2 as f64).sqrt();
                if a > 6.0 {
                    return 0.0;
                }
                let l = 0.5 * (libm::erf(a) - 1.0) + (-a * a).exp() / (2.0 * a * PI64.sqrt());
                l.max(0.0) as f32
            }
            MicrofacetType::Ggx => 0.5 * ((1.0 + t2).sqrt() - 1.0),
        }
    }

    /// Smith's shadowing-masking of one direction `v` for the microfacet
    /// `m`; 0 when `v` sees the back of the facet.
    pub fn smith_g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.smith_lambda(v))
    }

    /// Separable Smith shadowing-masking G1(wi) G1(wo), as Mitsuba.
    pub fn g(&self, wi: Vec3, wo: Vec3, m: Vec3) -> f32 {
        self.smith_g1(wi, m) * self.smith_g1(wo, m)
    }

    /// Density of [`MicrofacetDistribution::sample`] choosing `m` (per
    /// unit solid angle of m): D G1(wi) |wi·m| / cos θi for visible
    /// normals, D cos θm otherwise.
    pub fn pdf(&self, wi: Vec3, m: Vec3) -> f32 {
        let d = self.eval(m);
        if self.sample_visible {
            d * self.smith_g1(wi, m) * wi.dot(m).abs() / wi.z
        } else {
            d * m.z
        }
    }

    /// [`Self::pdf`] given `d = self.eval(m)` and `g1_wi =
    /// self.smith_g1(wi, m)` (which callers evaluating the BSDF have).
    #[inline]
    pub fn pdf_given(&self, d: f32, g1_wi: f32, wi: Vec3, m: Vec3) -> f32 {
        if self.sample_visible {
            d * g1_wi * wi.dot(m).abs() / wi.z
        } else {
            d * m.z
        }
    }

    /// Samples a microfacet normal (seen from `wi`, which must lie above
    /// the surface, for visible normals). Returns `(m, pdf)`.
    pub fn sample(&self, wi: Vec3, u: Vec2) -> (Vec3, f32) {
        let m = if self.sample_visible {
            self.sample_visible_normal(wi, u)
        } else {
            self.sample_all_normals(u)
        };
        (m, self.pdf(wi, m))
    }

    /// D(m) cos θm: the polar angle by inverting its marginal, the
    /// azimuth by the elliptical warp for anisotropic roughness.
    fn sample_all_normals(&self, u: Vec2) -> Vec3 {
        let (sin_phi, cos_phi, alpha2) = if self.is_isotropic() {
            let (s, c) = (2.0 * PI * u.y).sin_cos();
            (s, c, self.alpha_u * self.alpha_u)
        } else {
            // tan φ = (αv / αu) tan(2π u), quadrant kept.
            let ratio = self.alpha_v / self.alpha_u;
            let t = ratio * (2.0 * PI * u.y).tan();
            let mut c = 1.0 / (t * t + 1.0).sqrt();
            if (u.y - 0.5).abs() - 0.25 < 0.0 {
                c = -c;
            }
            let s = c * t;
            let a2 = 1.0 / ((c / self.alpha_u).powi(2) + (s / self.alpha_v).powi(2));
            (s, c, a2)
        };
        let tan2 = match self.kind {
            MicrofacetType::Beckmann => -alpha2 * (1.0 - u.x).ln(),
            MicrofacetType::Ggx => alpha2 * u.x / (1.0 - u.x),
        };
        let cos_theta = 1.0 / (1.0 + tan2).sqrt();
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        Vec3::new(cos_phi * sin_theta, sin_phi * sin_theta, cos_theta)
    }

    /// Visible normals: stretch `wi` to the α = 1 configuration, sample
    /// the slopes there with `wi` in the xz-plane, rotate back and
    /// unstretch (Heitz & d'Eon 2014, §4).
    fn sample_visible_normal(&self, wi: Vec3, u: Vec2) -> Vec3 {
        let (stretched, sin_phi, cos_phi) = self.stretch(wi);
        let slope = match self.kind {
            MicrofacetType::Beckmann => beckmann_visible_slope(stretched.z as f64, u),
            MicrofacetType::Ggx => ggx_visible_slope(stretched.z, u),
        };
        self.unstretch(slope, sin_phi, cos_phi)
    }

    /// `wi` in the α = 1 configuration, with the sine and cosine of its
    /// azimuth ([`Self::sample_visible_normal`]).
    #[inline]
    fn stretch(&self, wi: Vec3) -> (Vec3, f32, f32) {
        let stretched = Vec3::new(self.alpha_u * wi.x, self.alpha_v * wi.y, wi.z).normalize();
        let sin_theta2 = stretched.x * stretched.x + stretched.y * stretched.y;
        let (sin_phi, cos_phi) = if sin_theta2 > 0.0 {
            let inv = 1.0 / sin_theta2.sqrt();
            (stretched.y * inv, stretched.x * inv)
        } else {
            (0.0, 1.0)
        };
        (stretched, sin_phi, cos_phi)
    }

    /// The normal of the α = 1 slope rotated by the azimuth of `wi` and
    /// unstretched ([`Self::sample_visible_normal`]).
    #[inline]
    fn unstretch(&self, slope: Vec2, sin_phi: f32, cos_phi: f32) -> Vec3 {
        let sx = (cos_phi * slope.x - sin_phi * slope.y) * self.alpha_u;
        let sy = (sin_phi * slope.x + cos_phi * slope.y) * self.alpha_v;
        Vec3::new(-sx, -sy, 1.0).normalize()
    }
}

/// Slopes of the visible GGX normals (α = 1) seen from the direction
/// (sin θ, 0, cos θ): Heitz 2018's construction — a uniform point on the
/// disk projected onto the hemisphere, the half-disk hidden behind the
/// direction compressed — returned as the slope -(n.x, n.y) / n.z.
fn ggx_visible_slope(cos_theta: f32, u: Vec2) -> Vec2 {
    let cos_theta = cos_theta.clamp(0.0, 1.0);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let p = warp::square_to_uniform_disk_concentric(u);
    let s = 0.5 * (1.0 + cos_theta);
    let t1 = p.x;
    let t2 = (1.0 - s) * (1.0 - t1 * t1).max(0.0).sqrt() + s * p.y;
    let t3 = (1.0 - t1 * t1 - t2 * t2).max(0.0).sqrt();
    // Basis of the projection: T1 = (0, 1, 0), T2 = (-cos θ, 0, sin θ),
    // V = (sin θ, 0, cos θ); n = t1 T1 + t2 T2 + t3 V.
    let n = Vec3::new(
        -t2 * cos_theta + t3 * sin_theta,
        t1,
        t2 * sin_theta + t3 * cos_theta,
    );
    let nz = n.z.max(1e-7);
    Vec2::new(-n.x / nz, -n.y / nz)
}

/// Slopes of the visible Beckmann normals (α = 1) seen from the direction
/// of cosine `cos_theta` in the xz-plane (Jakob 2014): x-slope by a
/// Newton inversion of its CDF in the erf domain, y-slope Gaussian.
fn beckmann_visible_slope(cos_theta: f64, u: Vec2) -> Vec2 {
    Vec2::new(
        beckmann_visible_slope_x(cos_theta, u.x),
        beckmann_visible_slope_y(u.y),
    )
}

/// The sample coordinate as [`beckmann_visible_slope`] clamps it.
#[inline]
#[allow(clippy::manual_clamp)]
fn beckmann_clamp_u(u: f32) -> f64 {
    // max then min, as glam's component-wise clamp (which maps NaN to the
    // lower bound, where f64::clamp keeps it).
    (u as f64).max(1e-6).min(1.0 - 1e-6)
}

/// The y-slope of [`beckmann_visible_slope`]: it depends on `u.y` only.
fn beckmann_visible_slope_y(u_y: f32) -> f32 {
    // Giles' approximation is accurate to a few f32 ulps: enough for slopes
    // returned in single precision.
    erfinv_approx(2.0 * beckmann_clamp_u(u_y) - 1.0) as f32
}

/// The x-slope of [`beckmann_visible_slope`]: it depends on `u.x` and the
/// direction only, so a tensor quadrature computes it once per node.
fn beckmann_visible_slope_x(cos_theta: f64, u_x: f32) -> f32 {
    let cos_theta = cos_theta.clamp(1e-7, 1.0);
    let tan_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt() / cos_theta;
    let ux = beckmann_clamp_u(u_x);
    let inv_sqrt_pi = 1.0 / PI64.sqrt();
    let slope_x = if tan_theta < 1e-6 {
        // Normal incidence: the slope distribution is the Gaussian itself.
        erfinv_approx(2.0 * ux - 1.0)
    } else {
        let cot_theta = 1.0 / tan_theta;
        // The CDF, as a function of x = erf(slope) ∈ (-1, erf(cot θ)), is
        // proportional to 1 + x + tan θ exp(-slope²) / √π.
        let maxval = libm::erf(cot_theta);
        let target = ux * (1.0 + maxval + inv_sqrt_pi * tan_theta * (-cot_theta * cot_theta).exp());
        // Initial guess: the exact inverse at θ = 90°.
        let mut x = maxval - (maxval + 1.0) * libm::erf((-ux.ln()).sqrt());
        for _ in 0..6 {
            let slope = erfinv_approx(x);
            let value = 1.0 + x + inv_sqrt_pi * tan_theta * (-slope * slope).exp() - target;
            let derivative = 1.0 - slope * tan_theta;
            let step = value / derivative;
            x = (x - step).clamp(-1.0 + 1e-15, maxval);
            // Newton's convergence is quadratic: after a step below 1e-7 the
            // error is of the order of its square, far below what the f32
            // slope resolves (waiting for a step below 1e-12 cost a fifth
            // iteration of ~4.5 on average).
            if step.abs() < 1e-7 {
                break;
            }
        }
        erfinv_approx(x)
    };
    slope_x as f32
}

/// The inverse error function: [`erfinv_approx`] refined by two Newton
/// steps on `libm::erf` (double precision).
pub fn erfinv(y: f64) -> f64 {
    if y <= -1.0 {
        return f64::NEG_INFINITY;
    }
    if y >= 1.0 {
        return f64::INFINITY;
    }
    let mut x = erfinv_approx(y);
    let two_over_sqrt_pi = 2.0 / PI64.sqrt();
    for _ in 0..2 {
        let err = libm::erf(x) - y;
        x -= err / (two_over_sqrt_pi * (-x * x).exp());
    }
    x
}

/// Giles 2010, "Approximating the erfinv function": single-precision
/// accuracy (relative error ~ 1e-7) for |y| < 1.
pub fn erfinv_approx(y: f64) -> f64 {
    let w = -((1.0 - y) * (1.0 + y)).ln();
    if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_36e-08;
        for c in [
            3.432_739_39e-07,
            -3.523_387_7e-06,
            -4.391_506_54e-06,
            0.000_218_580_87,
            -0.001_253_725_03,
            -0.004_177_681_64,
            0.246_640_727,
            1.501_409_41,
        ] {
            p = c + p * w;
        }
        p * y
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_257;
        for c in [
            0.000_100_950_558,
            0.001_349_343_22,
            -0.003_673_428_44,
            0.005_739_507_73,
            -0.007_622_461_3,
            0.009_438_870_47,
            1.001_674_06,
            2.832_976_82,
        ] {
            p = c + p * w;
        }
        p * y
    }
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton's method on the
/// Legendre recurrence; exact for polynomials of degree < 2n).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n {
        // Initial guess (Tricomi), then Newton.
        let mut x = (PI64 * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            // p1 = P_n(x), p0 = P_{n-1}(x).
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        nodes[n - 1 - i] = x;
        weights[n - 1 - i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (nodes, weights)
}

/// Directional albedo of a rough dielectric interface's reflection from
/// `wi` (above it): ∫ F(wi·m) G1(wo) over the visible normals, by a tensor
/// Gauss–Legendre rule on the sample square (32² nodes for `eta` > 1,
/// 128² otherwise), as Mitsuba's `eval_reflectance`.
pub fn rough_dielectric_reflectance(distr: &MicrofacetDistribution, wi: Vec3, eta: f32) -> f32 {
    quadrature_over_visible_normals(distr, wi, eta, |m| {
        let (f, ..) = super::fresnel::fresnel_dielectric(wi.dot(m), eta);
        let wo = 2.0 * wi.dot(m) * m - wi;
        if wo.z <= 0.0 || wi.z <= 0.0 {
            0.0
        } else {
            f * distr.smith_g1(wo, m)
        }
    })
}

/// Directional transmittance of a rough dielectric interface from `wi`:
/// ∫ (1 - F(wi·m)) G1(wt) over the visible normals (Mitsuba's
/// `eval_transmittance`).
pub fn rough_dielectric_transmittance(distr: &MicrofacetDistribution, wi: Vec3, eta: f32) -> f32 {
    quadrature_over_visible_normals(distr, wi, eta, |m| {
        let (f, cos_t, _, eta_ti) = super::fresnel::fresnel_dielectric(wi.dot(m), eta);
        let wt = refract(wi, m, cos_t, eta_ti);
        if wt.z * wi.z >= 0.0 {
            0.0
        } else {
            (1.0 - f) * distr.smith_g1(wt, m)
        }
    })
}

fn quadrature_over_visible_normals(
    distr: &MicrofacetDistribution,
    wi: Vec3,
    eta: f32,
    integrand: impl Fn(Vec3) -> f32,
) -> f32 {
    // The two rules, computed once per process (every table entry of
    // every rough BSDF uses one of them).
    static RULES: [OnceLock<(Vec<f64>, Vec<f64>)>; 2] = [OnceLock::new(), OnceLock::new()];
    let (rule, n) = if eta > 1.0 {
        (&RULES[0], 32)
    } else {
        (&RULES[1], 128)
    };
    let (nodes, weights) = rule.get_or_init(|| gauss_legendre(n));
    let visible = MicrofacetDistribution {
        sample_visible: true,
        ..*distr
    };
    let us: Vec<f32> = nodes.iter().map(|x| (0.5 * x + 0.5) as f32).collect();
    // Beckmann's slopes are separable in (u.x, u.y): each coordinate's
    // Newton inversion once per node instead of once per pair (the normals
    // are those of `sample_visible_normal`, bit for bit).
    let (stretched, sin_phi, cos_phi) = visible.stretch(wi);
    let beckmann = visible.kind == MicrofacetType::Beckmann;
    let (slopes_x, slopes_y): (Vec<f32>, Vec<f32>) = if beckmann {
        let z = stretched.z as f64;
        us.iter()
            .map(|&u| (beckmann_visible_slope_x(z, u), beckmann_visible_slope_y(u)))
            .unzip()
    } else {
        (Vec::new(), Vec::new())
    };
    let mut sum = 0.0f64;
    for (a, wa) in weights.iter().enumerate() {
        for (b, wb) in weights.iter().enumerate() {
            let m = if beckmann {
                let slope = Vec2::new(slopes_x[a], slopes_y[b]);
                visible.unstretch(slope, sin_phi, cos_phi)
            } else {
                visible.sample_visible_normal(wi, Vec2::new(us[a], us[b]))
            };
            sum += integrand(m) as f64 * wa * wb * 0.25;
        }
    }
    sum as f32
}

/// Refraction of `wi` through the microfacet `m`, given the refracted
/// cosine `cos_t` (signed, relative to m) and the relative index `eta_ti`
/// from [`super::fresnel::fresnel_dielectric`] of `wi·m`.
#[inline]
pub fn refract(wi: Vec3, m: Vec3, cos_t: f32, eta_ti: f32) -> Vec3 {
    m * (wi.dot(m) * eta_ti + cos_t) - wi * eta_ti
}

/// Mirror reflection of `wi` about the microfacet `m`.
#[inline]
pub fn reflect_about(wi: Vec3, m: Vec3) -> Vec3 {
    2.0 * wi.dot(m) * m - wi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separable_quadrature_matches_the_plain_one() {
        // The tables of roughplastic must not change: the quadrature with
        // Beckmann slopes per node equals the plain double loop over
        // sample_visible_normal, bit for bit.
        for kind in [MicrofacetType::Beckmann, MicrofacetType::Ggx] {
            let distr = MicrofacetDistribution::new(kind, 0.07, 0.07, true);
            for (mu, eta) in [(0.05f32, 1.5f32), (0.6, 1.0 / 1.5), (1.0, 1.5)] {
                let wi = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                let integrand = |m: Vec3| m.z * m.z + 0.25 * m.x;
                let n = if eta > 1.0 { 32 } else { 128 };
                let (nodes, weights) = gauss_legendre(n);
                let mut plain = 0.0f64;
                for (xa, wa) in nodes.iter().zip(&weights) {
                    for (xb, wb) in nodes.iter().zip(&weights) {
                        let u = Vec2::new((0.5 * xa + 0.5) as f32, (0.5 * xb + 0.5) as f32);
                        let m = distr.sample_visible_normal(wi, u);
                        plain += integrand(m) as f64 * wa * wb * 0.25;
                    }
                }
                let fast = quadrature_over_visible_normals(&distr, wi, eta, integrand);
                assert_eq!(
                    fast.to_bits(),
                    (plain as f32).to_bits(),
                    "{kind:?} {mu} {eta}"
                );
            }
        }
    }

    #[test]
    fn erfinv_inverts_erf() {
        for y in [-0.999999, -0.9, -0.3, 0.0, 1e-8, 0.5, 0.99, 0.9999999] {
            let x = erfinv(y);
            assert!((libm::erf(x) - y).abs() < 1e-14, "{y}: {x}");
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let (x, w) = gauss_legendre(5);
        // ∫ x^8 over [-1, 1] = 2/9; exact for degree ≤ 9.
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
        assert!((s - 2.0 / 9.0).abs() < 1e-14);
        let total: f64 = w.iter().sum();
        assert!((total - 2.0).abs() < 1e-14);
    }

    /// ∫ D(m) cos θm dm = 1 and ∫ D(m) max(0, wi·m) dm = cos θi / G1(wi)
    /// (the projected area of the microsurface), by a midpoint rule.
    #[test]
    fn normalization_and_projected_area() {
        for kind in [MicrofacetType::Beckmann, MicrofacetType::Ggx] {
            for (au, av) in [(0.2f32, 0.2f32), (0.5, 0.15), (0.8, 0.8)] {
                let d = MicrofacetDistribution::new(kind, au, av, true);
                let wi = Vec3::new(0.5, 0.3, 0.6).normalize();
                let (nt, np) = (2000, 400);
                let (mut a, mut b) = (0.0f64, 0.0f64);
                for i in 0..nt {
                    // Substitution cos θ = 1 - t² keeps resolution at the pole.
                    let t = (i as f64 + 0.5) / nt as f64;
                    let c = 1.0 - t * t;
                    let s = (1.0 - c * c).max(0.0).sqrt();
                    for j in 0..np {
                        let p = 2.0 * PI64 * (j as f64 + 0.5) / np as f64;
                        let m = Vec3::new((s * p.cos()) as f32, (s * p.sin()) as f32, c as f32);
                        let dm = d.eval(m) as f64 * 2.0 * t / nt as f64 * 2.0 * PI64 / np as f64;
                        a += dm * c;
                        b += dm * (wi.dot(m) as f64).max(0.0);
                    }
                }
                assert!((a - 1.0).abs() < 2e-3, "{kind:?} {au} {av}: ∫D cos = {a}");
                let g1 = d.smith_g1(wi, Vec3::Z) as f64;
                assert!(
                    (b * g1 / wi.z as f64 - 1.0).abs() < 2e-3,
                    "{kind:?} {au} {av}: {b} {g1}"
                );
            }
        }
    }
}
