//! Sampling a small triangle mesh by the solid angle it subtends at the
//! shading point, instead of by area.
//!
//! Area sampling converted to solid angle has density d² / (A cos θ_l): it
//! varies over the light with the distance and the light's cosine, which
//! close to a light makes the estimator noisy. Here each triangle facing
//! the point is chosen with probability Ω_i / Σ Ω (its solid angle, Van
//! Oosterom & Strackee 1983) and a direction is drawn uniformly inside its
//! spherical triangle (Arvo 1995, [`crate::sampling::spherical_triangle`]),
//! so the density is 1 / Σ Ω over the whole visible mesh, what pbrt-v4
//! does for each triangle (§6.5.4). A rectangle (two triangles) is then
//! sampled uniformly over its spherical rectangle: the same density as
//! Ureña et al. 2013's parametrization, so that method would only change
//! the cost, not the noise.
//!
//! Back faces emit nothing (an `area` emitter is one-sided), so for flat
//! meshes (no vertex normals, where the face normal decides the side) they
//! get no samples, which for a closed emitter halves the wasted samples.
//!
//! The density depends only on the point, not on which triangle was hit,
//! so the MIS density of a BSDF-sampled hit needs no primitive index.

use super::shape::TriangleMesh;
use crate::sampling::spherical_triangle::{solid_angle, SphericalTriangle};
use glam::{Vec2, Vec3};

/// Meshes of at most this many triangles are sampled by solid angle: each
/// sample computes the solid angle of every facing triangle (an `atan2`
/// and three square roots each), which for larger meshes costs more than
/// it saves. Parallelograms (2), quads and small polygons (≤ 8) qualify.
pub const MAX_TRIANGLES: usize = 8;

/// Below this total solid angle (sr) the mesh is sampled by area. There
/// area sampling's density is already nearly uniform in solid angle (its
/// spread over the light is of the order of the light's angular size, √Ω),
/// so the variance gained is negligible against the cost; the f32 solid
/// angles that choose the triangle and scale the f64 map are good to
/// ~5e-7 relative. The chi-square tests pass down to 1.7e-3 sr
/// (`tests/chi2.rs`); the value is the order of pbrt-v4's 3e-4 sr, rounded
/// up, not measured below.
pub const MIN_SOLID_ANGLE: f32 = 1e-3;

/// With [`EmitterSampling::Auto`], meshes that subtend less than this (sr,
/// estimated as A cos θ / d² from the centroid) are sampled by area. A
/// solid-angle sample costs ~110 ns more than an area sample (two `atan2`,
/// a `sin_cos` and a chain of f64 square roots and divisions): 26 % more
/// CPU time on the Cornell box, for 4 % less relMSE, since there most
/// points see the light small. Measured at 32 spp (CPU time, relMSE
/// against area sampling): Cornell box, solid-angle everywhere 1.26,
/// 0.960; auto at 0.2 sr 1.02, 0.991; the Cornell box with a 1.6 × 1.4 m
/// light, solid-angle 1.33, 0.661, auto 1.34, 0.711 (`docs/performance.md`).
/// At 0.2 sr area sampling's unoccluded irradiance from a square light has
/// 8.5× the variance (`tests/mesh_emitter.rs`).
pub const AUTO_SOLID_ANGLE: f32 = 0.2;

/// Above this solid angle (sr) of a single triangle (at most 2π, for a
/// point on its plane and inside it) the mesh is sampled by area: the
/// spherical triangle degenerates into a hemisphere, whose interior angles
/// approach π and whose map loses precision (pbrt-v4 uses 6.22 sr).
pub const MAX_TRIANGLE_SOLID_ANGLE: f32 = 6.22;

/// The solid angles the triangles of `m` facing `r` subtend there (zero for
/// the others), and their sum. None when the mesh is to be sampled by area
/// (too many triangles, too small or too large a solid angle).
///
/// `flip` is the shape's `flip_normals`. With vertex normals every
/// triangle counts as facing (the side is decided per point there).
#[inline]
pub fn facing_solid_angles(
    m: &TriangleMesh,
    flip: bool,
    r: Vec3,
) -> Option<([f32; MAX_TRIANGLES], f32)> {
    if !may_sample_solid_angle(m, r) {
        return None;
    }
    facing_solid_angles_admitted(m, flip, r)
}

/// [`facing_solid_angles`] where [`may_sample_solid_angle`] holds.
pub fn facing_solid_angles_admitted(
    m: &TriangleMesh,
    flip: bool,
    r: Vec3,
) -> Option<([f32; MAX_TRIANGLES], f32)> {
    let n = m.indices.len();
    let cull = m.normals.is_none();
    let mut triples = [0.0f32; MAX_TRIANGLES];
    let mut any_facing = false;
    for (i, t) in triples.iter_mut().enumerate().take(n) {
        let (p0, p1, p2) = m.vertices(i as u32);
        // a · (b × c) = a · N with N = (p1 − p0) × (p2 − p0): exact to
        // rounding even where the triangle is small against |a|.
        let triple = (p0 - r).dot((p1 - p0).cross(p2 - p0));
        // The face normal points towards r when a · N < 0.
        let facing = if cull {
            (if flip { triple } else { -triple }) > 0.0
        } else {
            triple != 0.0
        };
        if facing {
            any_facing = true;
            *t = triple;
        }
    }
    if cull && !any_facing {
        // Only back faces: nothing to sample, density zero everywhere.
        return Some(([0.0; MAX_TRIANGLES], 0.0));
    }
    let mut omega = [0.0f32; MAX_TRIANGLES];
    let mut total = 0.0f32;
    for i in 0..n {
        if triples[i] != 0.0 {
            let (p0, p1, p2) = m.vertices(i as u32);
            omega[i] = solid_angle(p0 - r, p1 - r, p2 - r, triples[i]);
            if !(omega[i] <= MAX_TRIANGLE_SOLID_ANGLE) {
                return None;
            }
            total += omega[i];
        }
    }
    (total >= MIN_SOLID_ANGLE).then_some((omega, total))
}

/// The cheap tests that [`facing_solid_angles`] starts with (triangle
/// count, sampling mode, estimated solid angle): where false, it returns
/// None and the mesh is sampled by area; inlined, so that the common case
/// of a light sampled by area calls nothing.
#[inline]
pub fn may_sample_solid_angle(m: &TriangleMesh, r: Vec3) -> bool {
    let n = m.indices.len();
    if n > MAX_TRIANGLES || n == 0 || m.sampling == EmitterSampling::Area {
        return false;
    }
    // First the cheap estimate |(c − r) · Σ A_i n_i| / |c − r|³ (c the
    // centroid; A cos θ / d² for a flat mesh), which decides the strategy:
    // any function of r does, as long as pdf_from decides the same way.
    let threshold = m.sampling.threshold();
    if threshold > 0.0 {
        let d = m.centroid - r;
        let d2 = d.length_squared();
        // Squared, without the square root's latency (the two sides are
        // not negative; the decision differs only within rounding of the
        // threshold, and pdf_from decides with this same function).
        let a = d.dot(m.area_normal);
        if !(a * a >= threshold * threshold * (d2 * d2 * d2)) {
            return false;
        }
    }
    true
}

/// How a triangle-mesh emitter is sampled from a shading point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EmitterSampling {
    /// By area, converted to solid angle (Mitsuba 3's way).
    Area,
    /// By solid angle wherever the spherical map is well conditioned
    /// (Ω ≥ [`MIN_SOLID_ANGLE`], no triangle above
    /// [`MAX_TRIANGLE_SOLID_ANGLE`], at most [`MAX_TRIANGLES`] triangles).
    SolidAngle,
    /// By solid angle where the mesh subtends at least
    /// [`AUTO_SOLID_ANGLE`] (estimated), by area elsewhere (the default).
    #[default]
    Auto,
}

impl EmitterSampling {
    /// Parses `area`, `solid-angle` (or `solid_angle`), `auto`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "area" => Ok(EmitterSampling::Area),
            "solid-angle" | "solid_angle" => Ok(EmitterSampling::SolidAngle),
            "auto" => Ok(EmitterSampling::Auto),
            o => Err(format!(
                "unknown emitter sampling '{o}' (known: area, solid-angle, auto)"
            )),
        }
    }

    /// The estimated solid angle from which a mesh is sampled by solid
    /// angle.
    #[inline]
    fn threshold(self) -> f32 {
        match self {
            EmitterSampling::Area => f32::INFINITY,
            EmitterSampling::SolidAngle => 0.0,
            EmitterSampling::Auto => AUTO_SOLID_ANGLE,
        }
    }
}

/// A point sampled on the facing triangles of `m` uniformly in the solid
/// angle they subtend at `r`: (point, triangle, barycentrics of the point
/// (zero for meshes without vertex normals, which do not need them),
/// density 1 / Σ Ω, distance). `omega`, `total` come from
/// [`facing_solid_angles`]; None where nothing faces `r` or the spherical
/// triangle is degenerate in f32.
#[inline]
pub fn sample(
    m: &TriangleMesh,
    r: Vec3,
    omega: &[f32; MAX_TRIANGLES],
    total: f32,
    u: Vec2,
) -> Option<(Vec3, u32, Vec2, f32, f32)> {
    if !(total > 0.0) {
        return None;
    }
    let n = m.indices.len();
    // Choose a triangle by solid angle, reusing u.x within it.
    let target = u.x * total;
    let mut acc = 0.0f32;
    let mut i = n;
    let mut ux = 0.0;
    for (k, &o) in omega.iter().enumerate().take(n) {
        if o > 0.0 {
            i = k;
            if target < acc + o {
                ux = ((target - acc) / o).clamp(0.0, 1.0);
                break;
            }
            acc += o;
            ux = 1.0;
        }
    }
    if i == n {
        return None;
    }
    // In double precision from here (see [`SphericalTriangle`]); the
    // differences of f32 points are exact in f64.
    let (p0, p1, p2) = m.vertices(i as u32);
    let (p0, p1, p2, rd) = (p0.as_dvec3(), p1.as_dvec3(), p2.as_dvec3(), r.as_dvec3());
    let (a, b, c) = (p0 - rd, p1 - rd, p2 - rd);
    let tri = SphericalTriangle::new(a.normalize(), b.normalize(), c.normalize(), omega[i] as f64)?;
    let w = tri.sample(Vec2::new(ux, u.y));
    // Where the direction meets the triangle's plane.
    let (e1, e2) = (p1 - p0, p2 - p0);
    let nn = e1.cross(e2);
    let t = a.dot(nn) / w.dot(nn);
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    let p = rd + t * w;
    // Barycentrics, for the normal of meshes with vertex normals only:
    // b1 = ((p − p0) × e2) · N / |N|², b2 = (e1 × (p − p0)) · N / |N|².
    let bary = if m.normals.is_some() {
        let q = p - p0;
        let inv = 1.0 / nn.length_squared();
        Vec2::new(
            (q.cross(e2).dot(nn) * inv) as f32,
            (e1.cross(q).dot(nn) * inv) as f32,
        )
    } else {
        Vec2::ZERO
    };
    let p = p.as_vec3();
    Some((p, i as u32, bary, 1.0 / total, (p - r).length()))
}
