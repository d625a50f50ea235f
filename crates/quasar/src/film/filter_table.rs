//! Filter importance sampling of a 1D filter that may be negative
//! (pbrt-v4's `FilterSampler`): offsets are drawn from a tabulated
//! piecewise-constant density proportional to |f|, and each sample carries
//! the signed weight f / (p ∫f), so that E[w g] = ∫ f g / ∫ f for any g
//! and the film's Σ w L / Σ w is the filtered estimate. Negative lobes
//! give negative weights.
//!
//! ```
//! use quasar::film::filter_table::FilterTable;
//! let tent = |x: f32| 1.0 - x.abs();
//! let t = FilterTable::new(1.0, tent);
//! let (x, pdf) = t.sample(0.5);
//! assert!(x.abs() < 1e-3 && (pdf - 1.0).abs() < 1e-2);
//! assert!((t.integral() - 1.0).abs() < 1e-6);
//! ```

/// Bins of the table over [-radius, radius].
const TABLE_SIZE: usize = 1024;

/// The tabulated |f| of a 1D filter on [-radius, radius].
#[derive(Clone, Debug)]
pub struct FilterTable {
    radius: f32,
    /// CDF of |f| at the bin edges (unnormalized).
    cdf: Vec<f32>,
    /// Signed integral ∫ f.
    integral: f32,
}

impl FilterTable {
    /// Tabulates `f` (bin masses by Simpson's rule on |f| and on f).
    pub fn new(radius: f32, f: impl Fn(f32) -> f32) -> FilterTable {
        let dx = 2.0 * radius as f64 / TABLE_SIZE as f64;
        let mut cdf = Vec::with_capacity(TABLE_SIZE + 1);
        cdf.push(0.0f32);
        let (mut acc, mut signed) = (0.0f64, 0.0f64);
        for i in 0..TABLE_SIZE {
            let x0 = -radius as f64 + i as f64 * dx;
            let (a, m, b) = (
                f(x0 as f32) as f64,
                f((x0 + 0.5 * dx) as f32) as f64,
                f((x0 + dx) as f32) as f64,
            );
            acc += (a.abs() + 4.0 * m.abs() + b.abs()) * dx / 6.0;
            signed += (a + 4.0 * m + b) * dx / 6.0;
            cdf.push(acc as f32);
        }
        FilterTable {
            radius,
            cdf,
            integral: signed as f32,
        }
    }

    /// ∫ f over the support (signed).
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// ∫ |f| over the support.
    pub fn abs_integral(&self) -> f32 {
        self.cdf[TABLE_SIZE]
    }

    /// Support half width.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// A point x drawn with density p(x) ∝ the tabulated |f|, and p(x).
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32) {
        let cdf = &self.cdf;
        let n = cdf.len() - 1;
        let total = cdf[n];
        let target = u * total;
        let i = cdf.partition_point(|&c| c <= target).clamp(1, n) - 1;
        let mass = cdf[i + 1] - cdf[i];
        let dx = 2.0 * self.radius / n as f32;
        let t = if mass > 0.0 {
            ((target - cdf[i]) / mass).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let x = -self.radius + (i as f32 + t) * dx;
        (x, mass / (total * dx))
    }

    /// The density [`FilterTable::sample`] has at x.
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.cdf.len() - 1;
        if x.abs() > self.radius {
            return 0.0;
        }
        let dx = 2.0 * self.radius / n as f32;
        let i = (((x + self.radius) / dx) as usize).min(n - 1);
        (self.cdf[i + 1] - self.cdf[i]) / (self.cdf[n] * dx)
    }
}
