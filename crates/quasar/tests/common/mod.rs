//! The chi-square goodness-of-fit harness shared by the test files (see
//! `chi2.rs` for what it checks). A file that uses it defines
//! `const CHI2_TEST_COUNT: usize`, the number of its chi-square tests, for
//! the Bonferroni correction.

#![allow(dead_code)]

use glam::{DVec3, Vec2};
use quasar::sampling::pcg32::Pcg32;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;

// ---------------------------------------------------------------------------
// The harness.

// The number of chi-square tests, `CHI2_TEST_COUNT`, is defined by each
// test file that uses this module.

/// Family-wise significance level.
pub const SIGNIFICANCE: f64 = 0.01;

/// Least sub-grid resolution per bin side on the rim of a density's support.
pub const REFINE: usize = 64;

/// Largest sub-grid resolution per bin side.
pub const MAX_SUB: usize = 256;

/// Pool bins whose expected count is below this.
pub const POOL_THRESHOLD: f64 = 5.0;

/// An orthonormal basis in double precision.
#[derive(Clone, Copy, Debug)]
pub struct Basis {
    pub s: DVec3,
    pub t: DVec3,
    pub n: DVec3,
}

impl Basis {
    /// A basis around the unit vector `n` (Duff et al. 2017).
    pub fn around(n: DVec3) -> Self {
        let n = n.normalize();
        let sign = 1.0f64.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = DVec3::new(b, sign + n.y * n.y * a, -n.y);
        Basis { s, t, n }
    }
}

/// A spherical cap `1 - cos θ ∈ [0, u_max]` about an axis (the whole sphere
/// for `u_max = 2`), cut into `n_u × n_phi` bins of equal solid angle
/// `u_max · 2π / (n_u n_phi)`.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    pub basis: Basis,
    pub u_max: f64,
    pub n_u: usize,
    pub n_phi: usize,
}

impl Domain {
    /// The whole sphere about +z.
    pub fn sphere(n_u: usize, n_phi: usize) -> Self {
        Domain::cap(DVec3::Z, 2.0, n_u, n_phi)
    }

    /// The cap of directions within `acos(1 - u_max)` of `axis`.
    pub fn cap(axis: DVec3, u_max: f64, n_u: usize, n_phi: usize) -> Self {
        assert!(u_max > 0.0 && u_max <= 2.0);
        Domain {
            basis: Basis::around(axis),
            u_max,
            n_u,
            n_phi,
        }
    }

    /// The smallest cap about `axis` holding the directions `dirs`, widened
    /// by `margin` (relative) so that no support boundary lies on a bin edge.
    pub fn bounding_cap(
        axis: DVec3,
        dirs: impl Iterator<Item = DVec3>,
        margin: f64,
        n_u: usize,
        n_phi: usize,
    ) -> Self {
        let probe = Domain::cap(axis, 2.0, 1, 1);
        let u = dirs.map(|d| probe.param(d).0).fold(0.0, f64::max);
        Domain::cap(axis, (u * (1.0 + margin)).min(2.0), n_u, n_phi)
    }

    /// `(1 - cos θ, φ)` of a direction, with `1 - cos θ` computed without
    /// cancellation near the axis.
    pub fn param(&self, d: DVec3) -> (f64, f64) {
        let d = d.normalize();
        let (x, y, z) = (
            d.dot(self.basis.s),
            d.dot(self.basis.t),
            d.dot(self.basis.n),
        );
        let u = if z > 0.0 {
            (x * x + y * y) / (1.0 + z)
        } else {
            1.0 - z
        };
        let mut phi = y.atan2(x);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        (u, phi)
    }

    /// The direction of `(1 - cos θ, φ)`.
    pub fn direction(&self, u: f64, phi: f64) -> DVec3 {
        let z = 1.0 - u;
        let r = (u * (2.0 - u)).max(0.0).sqrt();
        let b = &self.basis;
        b.s * (r * phi.cos()) + b.t * (r * phi.sin()) + b.n * z
    }

    /// The bin holding `d`, or None outside the domain. Directions within a
    /// relative 1e-4 of the cap's rim (rounding) count as inside.
    pub fn bin(&self, d: DVec3) -> Option<usize> {
        let (u, phi) = self.param(d);
        if u.is_nan() || u > self.u_max * (1.0 + 1e-4) {
            return None;
        }
        let iu = ((u / self.u_max * self.n_u as f64) as usize).min(self.n_u - 1);
        let ip = ((phi / (2.0 * PI) * self.n_phi as f64) as usize).min(self.n_phi - 1);
        Some(iu * self.n_phi + ip)
    }

    /// The integral of `pdf` over bin `(iu, ip)` by the midpoint rule on a
    /// `k × k` grid (dω = du dφ), and whether some grid point had zero and
    /// some positive density.
    pub fn integrate(
        &self,
        iu: usize,
        ip: usize,
        k: usize,
        pdf: impl Fn(DVec3) -> f64,
    ) -> (f64, bool, bool) {
        let du = self.u_max / self.n_u as f64;
        let dp = 2.0 * PI / self.n_phi as f64;
        let (mut sum, mut zero, mut positive) = (0.0, false, false);
        for a in 0..k {
            let u = (iu as f64 + (a as f64 + 0.5) / k as f64) * du;
            for b in 0..k {
                let phi = (ip as f64 + (b as f64 + 0.5) / k as f64) * dp;
                let f = pdf(self.direction(u, phi));
                if f > 0.0 {
                    positive = true;
                    sum += f;
                } else {
                    zero = true;
                }
            }
        }
        (sum * du * dp / (k * k) as f64, zero, positive)
    }

    pub fn bins(&self) -> usize {
        self.n_u * self.n_phi
    }

    /// `θ` range (degrees) and `φ` range (degrees) of a bin, for messages.
    pub fn describe(&self, bin: usize) -> String {
        let (iu, ip) = (bin / self.n_phi, bin % self.n_phi);
        let du = self.u_max / self.n_u as f64;
        let dp = 360.0 / self.n_phi as f64;
        let theta = |u: f64| (1.0 - u).clamp(-1.0, 1.0).acos().to_degrees();
        format!(
            "θ ∈ [{:.4}°, {:.4}°], φ ∈ [{:.1}°, {:.1}°]",
            theta(iu as f64 * du),
            theta((iu + 1) as f64 * du),
            ip as f64 * dp,
            (ip + 1) as f64 * dp
        )
    }
}

/// One chi-square goodness-of-fit test.
pub struct Chi2 {
    pub name: String,
    pub domain: Domain,
    /// Number of samples drawn.
    pub samples: usize,
    /// Sub-grid resolution per bin side for integrating the pdf.
    pub sub: usize,
    /// PCG32 stream.
    pub seed: u64,
    /// What the pdf should integrate to over the domain.
    pub mass: f64,
    /// Allowed |∫ pdf - mass|: the accuracy of the midpoint rule on this
    /// domain (boundaries of the support cutting bins limit it).
    pub integral_tol: f64,
    /// Samples that may come back as None or land where the claimed pdf is
    /// 0 (rounding on the support's boundary), per million.
    pub max_bad_per_million: usize,
}

/// What a [`Chi2`] test measured.
#[derive(Debug)]
pub struct Chi2Outcome {
    pub name: String,
    pub samples: usize,
    pub chi2: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Integral of the claimed pdf over the domain.
    pub integral: f64,
    /// Samples the routine declined (None).
    pub declined: usize,
    /// Samples outside the domain.
    pub outside: usize,
    /// Samples where the claimed pdf is zero.
    pub zero_pdf: usize,
    /// Samples that are not unit vectors.
    pub not_unit: usize,
    pub pooled_in: usize,
    pub pooled_out: usize,
    /// Bins integrated on the fine grid.
    pub refined: usize,
    /// The bins with the largest standardized deviations.
    pub worst: String,
    /// First problems seen while sampling.
    pub notes: Vec<String>,
    pub failures: Vec<String>,
}

impl Chi2 {
    pub fn new(name: impl Into<String>, domain: Domain, samples: usize, seed: u64) -> Self {
        Chi2 {
            name: name.into(),
            domain,
            samples,
            sub: 4,
            seed,
            mass: 1.0,
            integral_tol: 1e-3,
            max_bad_per_million: 0,
        }
    }

    pub fn sub(mut self, sub: usize) -> Self {
        self.sub = sub;
        self
    }

    pub fn integral_tol(mut self, tol: f64) -> Self {
        self.integral_tol = tol;
        self
    }

    pub fn max_bad_per_million(mut self, n: usize) -> Self {
        self.max_bad_per_million = n;
        self
    }

    /// Draws `samples` directions with `sample` and tests them against the
    /// density `pdf` (per unit solid angle).
    pub fn run(
        &self,
        mut sample: impl FnMut(&mut Pcg32) -> Option<DVec3>,
        pdf: impl Fn(DVec3) -> f64,
    ) -> Chi2Outcome {
        let dom = &self.domain;
        let mut rng = Pcg32::new(self.seed, 0x0c41_5eed);
        let mut hist = vec![0u64; dom.bins()];
        let (mut declined, mut outside, mut zero_pdf, mut not_unit) = (0, 0, 0, 0);
        let mut notes = Vec::new();
        for _ in 0..self.samples {
            let Some(d) = sample(&mut rng) else {
                declined += 1;
                continue;
            };
            if !d.is_finite() || (d.length() - 1.0).abs() > 1e-5 {
                not_unit += 1;
                if notes.len() < 5 {
                    notes.push(format!("not a unit vector: {d:?}"));
                }
                continue;
            }
            match dom.bin(d) {
                Some(b) => hist[b] += 1,
                None => {
                    outside += 1;
                    if notes.len() < 5 {
                        notes.push(format!("outside the domain: {d:?} {:?}", dom.param(d)));
                    }
                }
            }
            let f = pdf(d);
            if f.is_nan() || f <= 0.0 {
                zero_pdf += 1;
                if notes.len() < 5 {
                    notes.push(format!("claimed pdf 0 at a sample: {d:?}"));
                }
            }
        }

        // Expected counts: the pdf integrated over each bin by the midpoint
        // rule on a `sub × sub` grid, refined by doubling the grid until two
        // successive estimates agree to a tenth of the bin's Poisson noise
        // (the density may jump inside a bin where a projected edge of a
        // mesh crosses it). Bins on the rim of the support (some grid points
        // with zero density and some not, or all zero next to a bin with
        // density: a thin sliver of support may hide in it) are integrated
        // on at least a `REFINE × REFINE` grid.
        let n = self.samples as f64;
        let coarse: Vec<(f64, bool, bool)> = (0..dom.bins())
            .map(|b| dom.integrate(b / dom.n_phi, b % dom.n_phi, self.sub, &pdf))
            .collect();
        let mut refined = 0;
        let expected: Vec<f64> = (0..dom.bins())
            .map(|b| {
                let (iu, ip) = (b / dom.n_phi, b % dom.n_phi);
                let (mut value, zero, positive) = coarse[b];
                let neighbour_positive = [iu.wrapping_sub(1), iu, iu + 1]
                    .into_iter()
                    .filter(|&j| j < dom.n_u)
                    .any(|j| {
                        (0..3)
                            .any(|k| coarse[j * dom.n_phi + (ip + dom.n_phi + k - 1) % dom.n_phi].2)
                    });
                let rim = zero && (positive || neighbour_positive);
                let mut k = self.sub;
                while k < MAX_SUB {
                    k *= 2;
                    let finer = dom.integrate(iu, ip, k, &pdf).0;
                    let converged = (finer - value).abs() * n <= 0.1 * (finer * n).max(1.0).sqrt();
                    value = finer;
                    if converged && (!rim || k >= REFINE) {
                        break;
                    }
                }
                if k > 2 * self.sub {
                    refined += 1;
                }
                value
            })
            .collect();
        let integral: f64 = expected.iter().sum();
        let expected: Vec<f64> = expected.iter().map(|e| e * n).collect();

        let (chi2, dof, pooled_in, pooled_out) = pearson(&hist, &expected);
        let p_value = if dof > 0 {
            ChiSquared::new(dof as f64).unwrap().sf(chi2)
        } else {
            f64::NAN
        };

        // The worst bins, for debugging.
        let mut dev: Vec<(f64, usize)> = (0..dom.bins())
            .filter(|&b| expected[b] > 0.0 || hist[b] > 0)
            .map(|b| {
                let e = expected[b].max(1e-12);
                ((hist[b] as f64 - e) / e.sqrt(), b)
            })
            .collect();
        dev.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
        let worst = dev
            .iter()
            .take(5)
            .map(|&(z, b)| {
                format!(
                    "    {}: observed {}, expected {:.1} ({:+.2}%, {:+.1} σ)",
                    dom.describe(b),
                    hist[b],
                    expected[b],
                    100.0 * (hist[b] as f64 / expected[b] - 1.0),
                    z
                )
            })
            .collect::<Vec<_>>()
            .join("\n");

        let mut failures = Vec::new();
        let alpha = SIGNIFICANCE / crate::CHI2_TEST_COUNT as f64;
        if dof < 1 {
            failures.push(format!("too few degrees of freedom ({dof})"));
        } else if p_value.is_nan() || p_value < alpha {
            failures.push(format!(
                "chi-square rejects the density: p = {p_value:.3e} < {alpha:.3e}"
            ));
        }
        if (integral - self.mass).abs() > self.integral_tol {
            failures.push(format!(
                "the pdf integrates to {integral:.6} over the domain, not {} (± {:.0e})",
                self.mass, self.integral_tol
            ));
        }
        if outside > 0 || not_unit > 0 {
            failures.push(format!(
                "{outside} samples outside the domain, {not_unit} not unit vectors"
            ));
        }
        let bad_allowed = self.max_bad_per_million * self.samples / 1_000_000;
        if declined + zero_pdf > bad_allowed {
            failures.push(format!(
                "{declined} samples declined and {zero_pdf} where the claimed pdf is 0 \
                 (at most {bad_allowed} allowed)"
            ));
        }
        Chi2Outcome {
            name: self.name.clone(),
            samples: self.samples,
            chi2,
            dof,
            p_value,
            integral,
            declined,
            outside,
            zero_pdf,
            not_unit,
            pooled_in,
            pooled_out,
            refined,
            worst,
            notes,
            failures,
        }
    }
}

/// Pearson's statistic of `observed` against `expected`, pooling (as Mitsuba
/// 3's `chi2`) the bins of lowest expectation until each pool expects at
/// least [`POOL_THRESHOLD`]. Returns (χ², degrees of freedom, bins pooled,
/// pools made).
pub fn pearson(observed: &[u64], expected: &[f64]) -> (f64, usize, usize, usize) {
    let mut order: Vec<usize> = (0..observed.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let mut cells: Vec<(f64, f64)> = Vec::new();
    let (mut pool_o, mut pool_e, mut pooled_in, mut pools) = (0.0, 0.0, 0, 0);
    for &i in &order {
        let (o, e) = (observed[i] as f64, expected[i]);
        if o == 0.0 && e == 0.0 {
            continue;
        }
        if e < POOL_THRESHOLD {
            pool_o += o;
            pool_e += e;
            pooled_in += 1;
            if pool_e >= POOL_THRESHOLD {
                cells.push((pool_o, pool_e));
                pools += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
        } else {
            cells.push((o, e));
        }
    }
    if pool_o > 0.0 || pool_e > 0.0 {
        // A last pool expecting less than the threshold joins the smallest
        // cell (the bins are sorted, so the first one).
        match cells.first_mut() {
            Some(c) => {
                c.0 += pool_o;
                c.1 += pool_e;
            }
            None => {
                cells.push((pool_o, pool_e));
                pools += 1;
            }
        }
    }
    let chi2 = cells
        .iter()
        .map(|&(o, e)| {
            if e > 0.0 {
                (o - e) * (o - e) / e
            } else {
                f64::INFINITY
            }
        })
        .sum();
    (chi2, cells.len().saturating_sub(1), pooled_in, pools)
}

impl Chi2Outcome {
    pub fn report(&self) -> String {
        let mut s = format!(
            "{}: N = {}, χ² = {:.1}, dof = {}, p = {:.4}, ∫pdf = {:.6}, declined {}, \
             outside {}, zero-pdf {}, not unit {}, pooled {} bins into {} cells, {} bins refined",
            self.name,
            self.samples,
            self.chi2,
            self.dof,
            self.p_value,
            self.integral,
            self.declined,
            self.outside,
            self.zero_pdf,
            self.not_unit,
            self.pooled_in,
            self.pooled_out,
            self.refined
        );
        for n in &self.notes {
            s += &format!("\n    note: {n}");
        }
        s
    }

    /// Panics with the histogram-vs-expected deviations when a check failed.
    pub fn assert_pass(&self) {
        println!("{}", self.report());
        if !self.failures.is_empty() {
            panic!(
                "{}\n  FAILED:\n    {}\n  largest deviations (histogram vs expected):\n{}",
                self.report(),
                self.failures.join("\n    "),
                self.worst
            );
        }
    }
}

/// Max relative difference of two values, with an absolute floor.
pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(a.abs()).max(1e-30)
}

/// A uniform 2D point.
pub fn next_2d(rng: &mut Pcg32) -> Vec2 {
    let x = rng.next_f32();
    Vec2::new(x, rng.next_f32())
}
