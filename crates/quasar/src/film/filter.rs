//! Pixel reconstruction filters. They are applied by splatting
//! ([`super::splat`], the default, as Mitsuba 3) or by filter importance
//! sampling (Ernst et al. 2006; `--filter-mode importance`): each sample's
//! film position is then drawn from the filter, so a pixel owns all its
//! samples (DESIGN.md invariant 4).
//!
//! | filter | parameters (Mitsuba 3 names) | default |
//! |---|---|---|
//! | `box` | `radius` | 0.5 |
//! | `tent` | `radius` | 1 |
//! | `gaussian` | `stddev` (radius is 4 `stddev`) | 0.5 |
//! | `mitchell` | `B`, `C`, `radius` (Mitchell & Netravali 1988) | 1/3, 1/3, 2 |
//! | `lanczos` | `tau` (Mitsuba: `lobes`), `radius` (default `tau`) | 3 |
//! | `none` | every sample through the pixel centre (aliases) | |
//!
//! Mitchell and Lanczos have negative lobes: they are sampled from |f| and
//! their samples carry signed weights ([`super::filter_table`]).
//! On the command line a filter is `NAME[:KEY=VALUE,...]`:
//!
//! ```
//! use quasar::film::Filter;
//! let f = Filter::parse("mitchell:b=0.5,c=0.25").unwrap();
//! assert_eq!(f.name(), "mitchell");
//! assert!(Filter::parse("lanczos:tau=2").unwrap().radius() == 2.0);
//! assert!(Filter::parse("box:stddev=1").is_err());
//! ```

use super::filter_table::FilterTable;
use crate::sampling::warp;
use glam::Vec2;
use std::f32::consts::PI;

const TABLE_SIZE: usize = 1024;

/// A separable pixel filter f(x) f(y).
#[derive(Clone, Debug)]
pub enum Filter {
    /// Constant over [-r, r]².
    Box {
        /// Half width.
        radius: f32,
    },
    /// Linear falloff 1 - |x|/r.
    Tent {
        /// Half width.
        radius: f32,
    },
    /// Gaussian minus its value at the radius (so it reaches zero there),
    /// as Mitsuba 3's `gaussian` evaluates it on the CPU (a polynomial
    /// fit to `exp`, see `gaussian_1d`).
    Gaussian {
        /// Standard deviation.
        stddev: f32,
        /// Support half width (4 stddev).
        radius: f32,
        /// Tabulated 1D CDF over [-radius, radius] for inversion.
        cdf: Vec<f32>,
        /// Integral of the 1D filter.
        integral: f32,
        /// The polynomial Mitsuba evaluates (see `gaussian_coefficients`).
        coeff: [f32; 10],
    },
    /// The Mitchell–Netravali cubic, scaled to the radius.
    Mitchell {
        /// The B parameter.
        b: f32,
        /// The C parameter.
        c: f32,
        /// Support half width (2 for the unscaled filter).
        radius: f32,
        /// |f| tabulated for sampling.
        table: FilterTable,
    },
    /// The Lanczos windowed sinc, sinc(x) sinc(x/τ) on |x| ≤ radius.
    Lanczos {
        /// Window width τ (Mitsuba's `lobes`).
        tau: f32,
        /// Support half width.
        radius: f32,
        /// |f| tabulated for sampling.
        table: FilterTable,
    },
    /// No filter: every sample at the pixel centre.
    None,
}

/// The filter names [`Filter::parse`] knows.
pub const FILTER_NAMES: &[&str] = &["box", "tent", "gaussian", "mitchell", "lanczos", "none"];

/// The Mitchell–Netravali cubic for |x| ≤ 2.
pub fn mitchell_1d(x: f32, b: f32, c: f32) -> f32 {
    let x = x.abs();
    if x <= 1.0 {
        ((12.0 - 9.0 * b - 6.0 * c) * x * x * x
            + (-18.0 + 12.0 * b + 6.0 * c) * x * x
            + (6.0 - 2.0 * b))
            / 6.0
    } else if x <= 2.0 {
        ((-b - 6.0 * c) * x * x * x
            + (6.0 * b + 30.0 * c) * x * x
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c))
            / 6.0
    } else {
        0.0
    }
}

/// sin(πx) / (πx).
fn sinc(x: f32) -> f32 {
    let x = x.abs();
    if x < 1e-5 {
        return 1.0 - PI * PI * x * x / 6.0;
    }
    (PI * x).sin() / (PI * x)
}

/// The Lanczos window sinc(x) sinc(x/τ) on |x| ≤ radius.
pub fn lanczos_1d(x: f32, tau: f32, radius: f32) -> f32 {
    if x.abs() > radius {
        return 0.0;
    }
    sinc(x) * sinc(x / tau)
}

impl Filter {
    /// Mitsuba's `gaussian` with the given standard deviation.
    pub fn gaussian(stddev: f32) -> Filter {
        let radius = 4.0 * stddev;
        let coeff = gaussian_coefficients(stddev, radius);
        let f = |x: f32| gaussian_1d(x, &coeff, radius);
        let dx = 2.0 * radius / TABLE_SIZE as f32;
        let mut cdf = Vec::with_capacity(TABLE_SIZE + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0f32);
        for i in 0..TABLE_SIZE {
            // Bin mass by Simpson's rule.
            let x0 = -radius + i as f32 * dx;
            let m = (f(x0) + 4.0 * f(x0 + 0.5 * dx) + f(x0 + dx)) as f64 * dx as f64 / 6.0;
            acc += m;
            cdf.push(acc as f32);
        }
        Filter::Gaussian {
            stddev,
            radius,
            cdf,
            integral: acc as f32,
            coeff,
        }
    }

    /// Mitchell–Netravali with parameters B, C over [-radius, radius].
    pub fn mitchell(b: f32, c: f32, radius: f32) -> Filter {
        let table = FilterTable::new(radius, |x| mitchell_1d(2.0 * x / radius, b, c));
        Filter::Mitchell {
            b,
            c,
            radius,
            table,
        }
    }

    /// Lanczos with window τ over [-radius, radius].
    pub fn lanczos(tau: f32, radius: f32) -> Filter {
        let table = FilterTable::new(radius, |x| lanczos_1d(x, tau, radius));
        Filter::Lanczos { tau, radius, table }
    }

    /// Parses `NAME[:KEY=VALUE,...]` (keys: `radius`; `stddev` for
    /// gaussian; `b`, `c` for mitchell; `tau` or `lobes` for lanczos).
    pub fn parse(spec: &str) -> Result<Filter, String> {
        let (name, params) = spec.split_once(':').unwrap_or((spec, ""));
        let mut kv: Vec<(String, f32)> = Vec::new();
        for item in params.split(',').filter(|s| !s.trim().is_empty()) {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| format!("filter parameter '{item}': expected KEY=VALUE"))?;
            let v: f32 = v
                .trim()
                .parse()
                .map_err(|_| format!("filter parameter '{k}': bad number '{v}'"))?;
            if !v.is_finite() {
                return Err(format!("filter parameter '{k}' must be finite"));
            }
            kv.push((k.trim().to_ascii_lowercase(), v));
        }
        let known: &[&str] = match name {
            "box" | "tent" => &["radius"],
            "gaussian" => &["stddev"],
            "mitchell" => &["b", "c", "radius"],
            "lanczos" => &["tau", "lobes", "radius"],
            "none" => &[],
            other => {
                return Err(format!(
                    "unknown filter '{other}' (known: {})",
                    FILTER_NAMES.join(", ")
                ))
            }
        };
        for (k, _) in &kv {
            if !known.contains(&k.as_str()) {
                return Err(format!(
                    "filter '{name}' has no parameter '{k}' (it has: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ));
            }
        }
        let get = |k: &str| kv.iter().rev().find(|(n, _)| n == k).map(|(_, v)| *v);
        Filter::build(name, get)
    }

    /// Builds filter `name` from a parameter lookup (shared by
    /// [`Filter::parse`] and the scene loader's `<rfilter>`).
    pub fn build(name: &str, get: impl Fn(&str) -> Option<f32>) -> Result<Filter, String> {
        let f = match name {
            "box" => Filter::Box {
                radius: get("radius").unwrap_or(0.5),
            },
            "tent" => Filter::Tent {
                radius: get("radius").unwrap_or(1.0),
            },
            "gaussian" => {
                let s = get("stddev").unwrap_or(0.5);
                if !(s > 0.0) {
                    return Err("gaussian stddev must be positive".into());
                }
                Filter::gaussian(s)
            }
            "mitchell" => {
                let r = get("radius").unwrap_or(2.0);
                if !(r > 0.0 && r <= 16.0) {
                    return Err("filter radius must lie in (0, 16]".into());
                }
                let f = Filter::mitchell(
                    get("b").unwrap_or(1.0 / 3.0),
                    get("c").unwrap_or(1.0 / 3.0),
                    r,
                );
                if let Filter::Mitchell { table, .. } = &f {
                    if !(table.integral() > 0.0) {
                        return Err("mitchell B, C give a filter that does not integrate to a positive value".into());
                    }
                }
                f
            }
            "lanczos" => {
                let tau = get("tau").or(get("lobes")).unwrap_or(3.0);
                if !(tau > 0.0) {
                    return Err("lanczos tau must be positive".into());
                }
                let r = get("radius").unwrap_or(tau);
                if !(r > 0.0 && r <= 16.0) {
                    return Err("filter radius must lie in (0, 16]".into());
                }
                Filter::lanczos(tau, r)
            }
            "none" => Filter::None,
            other => {
                return Err(format!(
                    "unknown filter '{other}' (known: {})",
                    FILTER_NAMES.join(", ")
                ))
            }
        };
        if !(matches!(f, Filter::None) || f.radius() > 0.0 && f.radius() <= 16.0) {
            return Err("filter radius must lie in (0, 16]".into());
        }
        Ok(f)
    }

    /// The filter's name.
    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box { .. } => "box",
            Filter::Tent { .. } => "tent",
            Filter::Gaussian { .. } => "gaussian",
            Filter::Mitchell { .. } => "mitchell",
            Filter::Lanczos { .. } => "lanczos",
            Filter::None => "none",
        }
    }

    /// Support half width (0 for `none`).
    pub fn radius(&self) -> f32 {
        match self {
            Filter::Box { radius } | Filter::Tent { radius } => *radius,
            Filter::Gaussian { radius, .. } => *radius,
            Filter::Mitchell { radius, .. } | Filter::Lanczos { radius, .. } => *radius,
            Filter::None => 0.0,
        }
    }

    /// Filter value at offset (x, y) from the pixel centre.
    pub fn eval(&self, p: Vec2) -> f32 {
        self.eval_1d(p.x) * self.eval_1d(p.y)
    }

    /// The 1D filter at offset x (the filter is f(x) f(y)).
    #[inline]
    pub fn eval_1d(&self, x: f32) -> f32 {
        match self {
            Filter::Box { radius } => (x.abs() <= *radius) as u8 as f32,
            Filter::Tent { radius } => (1.0 - x.abs() / radius).max(0.0),
            Filter::Gaussian { coeff, radius, .. } => gaussian_1d(x, coeff, *radius),
            Filter::Mitchell { b, c, radius, .. } => mitchell_1d(2.0 * x / radius, *b, *c),
            Filter::Lanczos { tau, radius, .. } => lanczos_1d(x, *tau, *radius),
            Filter::None => (x == 0.0) as u8 as f32,
        }
    }

    /// The density of [`Filter::sample`]'s offsets at p (None: a Dirac
    /// delta at the centre).
    pub fn sample_pdf(&self, p: Vec2) -> Option<f32> {
        let d1 = |x: f32| -> f32 {
            match self {
                Filter::Box { radius } => (x.abs() <= *radius) as u8 as f32 / (2.0 * radius),
                Filter::Tent { radius } => (1.0 - x.abs() / radius).max(0.0) / radius,
                Filter::Gaussian { radius, cdf, .. } => {
                    let n = cdf.len() - 1;
                    if x.abs() > *radius {
                        return 0.0;
                    }
                    let dx = 2.0 * radius / n as f32;
                    let i = (((x + radius) / dx) as usize).min(n - 1);
                    (cdf[i + 1] - cdf[i]) / (cdf[n] * dx)
                }
                Filter::Mitchell { table, .. } | Filter::Lanczos { table, .. } => table.pdf(x),
                Filter::None => 0.0,
            }
        };
        if matches!(self, Filter::None) {
            return None;
        }
        Some(d1(p.x) * d1(p.y))
    }

    /// An offset from the pixel centre distributed as the filter, and the
    /// sample's weight f / (pdf · ∫f) (1 for exactly sampled filters).
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        match self {
            Filter::Box { radius } => ((2.0 * u - Vec2::ONE) * *radius, 1.0),
            Filter::Tent { radius } => (
                Vec2::new(warp::sample_tent(u.x), warp::sample_tent(u.y)) * *radius,
                1.0,
            ),
            Filter::Gaussian {
                coeff,
                radius,
                cdf,
                integral,
                ..
            } => {
                let (x, px) = sample_table(cdf, *radius, u.x);
                let (y, py) = sample_table(cdf, *radius, u.y);
                let f = gaussian_1d(x, coeff, *radius) * gaussian_1d(y, coeff, *radius);
                let pdf = px * py;
                let w = if pdf > 0.0 {
                    f / (pdf * integral * integral)
                } else {
                    0.0
                };
                (Vec2::new(x, y), w)
            }
            Filter::Mitchell {
                b,
                c,
                radius,
                table,
            } => {
                let (x, px) = table.sample(u.x);
                let (y, py) = table.sample(u.y);
                let f =
                    mitchell_1d(2.0 * x / radius, *b, *c) * mitchell_1d(2.0 * y / radius, *b, *c);
                (Vec2::new(x, y), signed_weight(f, px * py, table.integral()))
            }
            Filter::Lanczos { tau, radius, table } => {
                let (x, px) = table.sample(u.x);
                let (y, py) = table.sample(u.y);
                let f = lanczos_1d(x, *tau, *radius) * lanczos_1d(y, *tau, *radius);
                (Vec2::new(x, y), signed_weight(f, px * py, table.integral()))
            }
            Filter::None => (Vec2::ZERO, 1.0),
        }
    }
}

/// f / (pdf (∫f)²): E[w] = 1, negative where f is.
#[inline]
fn signed_weight(f: f32, pdf: f32, integral_1d: f32) -> f32 {
    if pdf > 0.0 {
        f / (pdf * integral_1d * integral_1d)
    } else {
        0.0
    }
}

/// Coefficients of the degree-9 minimax polynomial in `s` for `exp(−s/2)`
/// on [0, 16] that Mitsuba 3's CPU variants evaluate in place of the
/// gaussian's `exp` (`src/rfilters/gaussian.cpp`, a Remez fit; `s = x²/σ²`
/// reaches 16 at the radius 4σ).
const MITSUBA_GAUSSIAN_REMEZ: [f64; 10] = [
    9.992604880e-1,
    -4.977025247e-1,
    1.222248550e-1,
    -1.932406282e-2,
    2.136713061e-3,
    -1.679873860e-4,
    9.202145248e-6,
    -3.329417433e-7,
    7.128382794e-9,
    -6.821193280e-11,
];

/// `Σ c_i s^i` by Estrin's scheme with fused multiply-adds, in the order
/// Mitsuba evaluates it (pairs `c_2i + s c_2i+1`, then the same in `s²`,
/// `s⁴`, …; an odd coefficient left over is carried up): near the radius
/// the terms cancel to 1e-4 of their size, so the order shows in f32.
fn polynomial(c: &[f32; 10], s: f32) -> f32 {
    let (mut c, mut n, mut x) = (*c, c.len(), s);
    while n > 1 {
        let pairs = n / 2;
        for i in 0..pairs {
            c[i] = x.mul_add(c[2 * i + 1], c[2 * i]);
        }
        if n % 2 == 1 {
            c[pairs] = c[n - 1];
        }
        n = n.div_ceil(2);
        x *= x;
    }
    c[0]
}

/// The coefficients of the windowed gaussian as Mitsuba 3 evaluates it on
/// the CPU: [`MITSUBA_GAUSSIAN_REMEZ`] scaled to a polynomial in `x²`
/// (`s = x²/σ²`), its constant shifted so that it reaches zero at the
/// radius. The polynomial departs from `exp(−x²/2σ²) − exp(−r²/2σ²)` by at
/// most 8e-4 of the peak, but by up to 2× in the tail's last half pixel;
/// evaluating the same one keeps Quasar's images equal to Mitsuba's
/// reference at bright edges.
fn gaussian_coefficients(stddev: f32, radius: f32) -> [f32; 10] {
    let mut c = [0.0f32; 10];
    let mut scale = 1.0f64;
    for (ci, &k) in c.iter_mut().zip(&MITSUBA_GAUSSIAN_REMEZ) {
        *ci = (k * scale) as f32;
        scale /= (stddev as f64) * (stddev as f64);
    }
    c[0] -= polynomial(&c, radius * radius);
    c
}

/// The windowed gaussian of [`gaussian_coefficients`] at `x` (0 beyond
/// the radius, where the polynomial turns).
#[inline]
fn gaussian_1d(x: f32, coeff: &[f32; 10], radius: f32) -> f32 {
    if x.abs() >= radius {
        return 0.0;
    }
    polynomial(coeff, x * x).max(0.0)
}

/// Inverts the piecewise-constant density tabulated by `cdf` over
/// [-radius, radius]; returns the point and its density.
fn sample_table(cdf: &[f32], radius: f32, u: f32) -> (f32, f32) {
    let n = cdf.len() - 1;
    let total = cdf[n];
    let target = u * total;
    let i = cdf.partition_point(|&c| c <= target).clamp(1, n) - 1;
    let mass = cdf[i + 1] - cdf[i];
    let dx = 2.0 * radius / n as f32;
    let t = if mass > 0.0 {
        ((target - cdf[i]) / mass).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let x = -radius + (i as f32 + t) * dx;
    (x, mass / (total * dx))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean of weight × g(offset) over stratified samples equals the
    /// filter-weighted average of g computed by quadrature.
    #[test]
    fn importance_sampling_reproduces_the_filter() {
        let g = |p: Vec2| (p.x * 1.3).cos() + p.y * p.y;
        for filter in [
            Filter::Box { radius: 0.5 },
            Filter::Tent { radius: 1.0 },
            Filter::gaussian(0.5),
            // Positive everywhere; the signed filters (whose weights jump
            // at zero crossings, so a grid converges slowly) are checked
            // with random samples and standard errors in tests/filters.rs.
            Filter::mitchell(1.0, 0.0, 2.0),
        ] {
            let r = filter.radius();
            let n = 400;
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for i in 0..n {
                for j in 0..n {
                    let p = Vec2::new(
                        -r + 2.0 * r * (i as f32 + 0.5) / n as f32,
                        -r + 2.0 * r * (j as f32 + 0.5) / n as f32,
                    );
                    let f = filter.eval(p) as f64;
                    num += f * g(p) as f64;
                    den += f;
                }
            }
            let expected = num / den;
            let m = 300;
            // Σ w g / Σ w, as the film computes a pixel: signed weights
            // jump at the filter's zero crossings, so their plain mean
            // converges only as 1/m on a grid, the ratio much faster.
            let (mut acc, mut wsum) = (0.0f64, 0.0f64);
            for i in 0..m {
                for j in 0..m {
                    let u = Vec2::new((i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32);
                    let (o, w) = filter.sample(u);
                    assert!(o.abs().max_element() <= r + 1e-5);
                    acc += w as f64 * g(o) as f64;
                    wsum += w as f64;
                }
            }
            let got = acc / wsum;
            assert!(
                (got - expected).abs() < 2e-3,
                "{filter:?}: {got} vs {expected}"
            );
        }
    }
}
