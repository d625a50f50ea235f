//! Shapes in world space: triangle meshes, spheres and disks, with Mitsuba
//! 3's conventions for normals, `flip_normals` and uv coordinates; their
//! intersection and their sampling by area or solid angle.

use super::aabb::Aabb;
use super::frame::Frame;
use super::mesh_solid_angle::{self, EmitterSampling};
use super::ray::Ray;
use super::triangle::{self, RayShear};
use crate::sampling::warp;
use glam::{Affine3A, Vec2, Vec3};
use std::f32::consts::PI;

/// A triangle mesh in world space.
#[derive(Clone, Debug)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (normalized), if any (None also where
    /// they were every face's own normal, see [`TriangleMesh::new`]).
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates, if any.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangles as vertex indices.
    pub indices: Vec<[u32; 3]>,
    /// Running sum of triangle areas, for sampling by area.
    area_cdf: Vec<f32>,
    /// `1 / area()`, the density of area sampling.
    inv_area: f32,
    /// Per-triangle constants of [`mesh_surface`].
    constants: TriangleConstants,
    /// How the mesh is sampled as an emitter ([`mesh_solid_angle`]).
    pub sampling: EmitterSampling,
    /// Area-weighted centroid and Σ (area × unit normal) of the triangles:
    /// the cheap solid-angle estimate of [`mesh_solid_angle`] (zero for
    /// meshes above its `MAX_TRIANGLES`, which it samples by area).
    pub(super) centroid: Vec3,
    pub(super) area_normal: Vec3,
}

/// Meshes of at most this many triangles keep [`TriangleConstants`]: their
/// table (24–36 bytes a triangle) stays in cache, where reading it is
/// cheaper than the square roots and divisions it saves; for larger meshes
/// a miss would cost more than the arithmetic.
const MAX_CACHED_TRIANGLES: usize = 1 << 15;

/// Largest angle (radians) between a vertex normal and its triangle's face
/// normal that [`normals_are_face_normals`] takes for the same direction:
/// the normals Mitsuba computes for a planar mesh
/// (`MeshData::compute_vertex_normals`) differ from the face normals by
/// rounding, about 1e-7.
const FACE_NORMAL_TOLERANCE: f64 = 1e-5;

/// True when every vertex normal of every triangle with an area points the
/// way of the triangle's face normal (within [`FACE_NORMAL_TOLERANCE`]):
/// the interpolated shading normal is then the face normal, up to
/// rounding. Planar walls, plates and boxes get such normals from
/// Mitsuba's rule; interpolating and normalizing them at every hit (two
/// dependent square roots and divisions) was 12 % of cbox-spheres' time.
fn normals_are_face_normals(positions: &[Vec3], normals: &[Vec3], indices: &[[u32; 3]]) -> bool {
    indices.iter().all(|tri| {
        let [p0, p1, p2] = tri.map(|i| positions[i as usize].as_dvec3());
        let f = (p1 - p0).cross(p2 - p0);
        let len = f.length();
        if !(len > 0.0 && len.is_finite()) {
            return true;
        }
        let f = f / len;
        tri.iter().all(|&i| {
            let n = normals[i as usize].as_dvec3();
            let n_len = n.length();
            n_len > 0.0 && f.dot(n) > 0.0 && f.cross(n).length() <= FACE_NORMAL_TOLERANCE * n_len
        })
    })
}

/// What the shading geometry of a triangle needs that only its vertices
/// (and uvs) determine, computed once by [`TriangleMesh::new`] with the
/// same operations as at a hit, so hits are bit for bit the same.
#[derive(Clone, Debug)]
enum TriangleConstants {
    /// Not kept (large meshes): computed at every hit.
    None,
    /// Without vertex normals the shading frame is the same over the
    /// triangle: the frame, whose `n` is the geometric normal.
    Flat(Vec<Frame>),
    /// With vertex normals: the geometric normal and dp/du.
    Smooth(Vec<(Vec3, Vec3)>),
}

impl TriangleMesh {
    /// A mesh from world-space data (degenerate triangles are kept but never
    /// sampled). Vertex normals that are every triangle's face normal
    /// (each within 1e-5 rad of it, as Mitsuba's computed normals of a
    /// planar mesh are) are dropped: such a mesh is flat shaded either way.
    pub fn new(
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        indices: Vec<[u32; 3]>,
    ) -> Self {
        let normals = normals.filter(|ns| !normals_are_face_normals(&positions, ns, &indices));
        let mut acc = 0.0f64;
        let area_cdf = indices
            .iter()
            .map(|&[a, b, c]| {
                let (p0, p1, p2) = (
                    positions[a as usize],
                    positions[b as usize],
                    positions[c as usize],
                );
                acc += 0.5 * (p1 - p0).cross(p2 - p0).length() as f64;
                acc as f32
            })
            .collect();
        let mut mesh = TriangleMesh {
            positions,
            normals,
            uvs,
            indices,
            area_cdf,
            inv_area: 0.0,
            constants: TriangleConstants::None,
            sampling: EmitterSampling::default(),
            centroid: Vec3::ZERO,
            area_normal: Vec3::ZERO,
        };
        // Only meshes small enough to be sampled by solid angle read them.
        if mesh.indices.len() <= mesh_solid_angle::MAX_TRIANGLES {
            let (mut c, mut an) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
            for i in 0..mesh.indices.len() as u32 {
                let (p0, p1, p2) = mesh.vertices(i);
                let n = 0.5 * (p1 - p0).cross(p2 - p0).as_dvec3();
                an += n;
                c += (p0 + p1 + p2).as_dvec3() / 3.0 * n.length();
            }
            mesh.area_normal = an.as_vec3();
            mesh.centroid = (c / mesh.area().max(f32::MIN_POSITIVE) as f64).as_vec3();
        }
        mesh.inv_area = 1.0 / mesh.area();
        if mesh.indices.len() <= MAX_CACHED_TRIANGLES {
            let n = mesh.indices.len() as u32;
            mesh.constants = if mesh.normals.is_some() {
                TriangleConstants::Smooth((0..n).map(|i| triangle_normal_dpdu(&mesh, i)).collect())
            } else {
                TriangleConstants::Flat(
                    (0..n)
                        .map(|i| {
                            let (n, dpdu) = triangle_normal_dpdu(&mesh, i);
                            Frame::from_normal_tangent(n, dpdu)
                        })
                        .collect(),
                )
            };
        }
        mesh
    }

    /// The unit geometric normal of triangle `i` (zero if degenerate), as
    /// the vertices' winding gives it.
    #[inline(always)]
    fn face_normal(&self, i: u32) -> Vec3 {
        match &self.constants {
            TriangleConstants::Flat(f) => f[i as usize].n,
            TriangleConstants::Smooth(c) => c[i as usize].0,
            TriangleConstants::None => {
                let (p0, p1, p2) = self.vertices(i);
                (p1 - p0).cross(p2 - p0).normalize_or_zero()
            }
        }
    }

    /// The vertices of triangle `i`.
    #[inline]
    pub(super) fn vertices(&self, i: u32) -> (Vec3, Vec3, Vec3) {
        let [a, b, c] = self.indices[i as usize];
        (
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        )
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.area_cdf.last().copied().unwrap_or(0.0)
    }
}

/// A sphere (Mitsuba's `sphere`: `center`, `radius`, `to_world`).
#[derive(Clone, Debug)]
pub struct Sphere {
    /// Centre in world space.
    pub center: Vec3,
    /// Radius in world space.
    pub radius: f32,
    /// World to object (unit sphere at the origin) rotation, for uv.
    pub to_object: Affine3A,
}

/// A disk (Mitsuba's `disk`: radius 1 in the z = 0 plane, `to_world`).
#[derive(Clone, Debug)]
pub struct Disk {
    /// Object to world.
    pub to_world: Affine3A,
    /// World to object.
    pub to_object: Affine3A,
    /// World-space normal (object +z).
    pub normal: Vec3,
    area: f32,
}

impl Disk {
    /// A disk placed by `to_world`.
    pub fn new(to_world: Affine3A) -> Self {
        let du = to_world.transform_vector3(Vec3::X);
        let dv = to_world.transform_vector3(Vec3::Y);
        Disk {
            to_world,
            to_object: to_world.inverse(),
            normal: du.cross(dv).normalize(),
            area: PI * du.cross(dv).length(),
        }
    }
}

/// The geometry of a shape.
#[derive(Clone, Debug)]
pub enum ShapeGeometry {
    /// Triangles.
    Mesh(TriangleMesh),
    /// An analytic sphere.
    Sphere(Sphere),
    /// An analytic disk.
    Disk(Disk),
}

/// A shape of the scene: geometry, its material and its emitter.
#[derive(Clone, Debug)]
pub struct Shape {
    /// The geometry.
    pub geometry: ShapeGeometry,
    /// Negate normals (Mitsuba's `flip_normals`).
    pub flip_normals: bool,
    /// Index of the BSDF in the scene.
    pub bsdf: u32,
    /// Index of the area light in the scene, if the shape emits.
    pub light: Option<u32>,
    /// The id of the shape in the scene file, for messages.
    pub name: String,
}

/// The local geometry at a point on a shape.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Position.
    pub p: Vec3,
    /// Geometric normal (with `flip_normals` applied).
    pub n: Vec3,
    /// Shading frame (interpolated normal).
    pub shading: Frame,
    /// Texture coordinates.
    pub uv: Vec2,
}

/// A point sampled on a shape.
#[derive(Clone, Copy, Debug)]
pub struct ShapeSample {
    /// Position.
    pub p: Vec3,
    /// Geometric normal (with `flip_normals` applied).
    pub n: Vec3,
    /// Density per unit solid angle as seen from the reference point.
    pub pdf: f32,
    /// Distance from the reference point, `(p - r).length()`.
    pub dist: f32,
}

impl Shape {
    /// Number of primitives (triangles, or 1).
    pub fn primitive_count(&self) -> u32 {
        match &self.geometry {
            ShapeGeometry::Mesh(m) => m.indices.len() as u32,
            _ => 1,
        }
    }

    /// Bounds of primitive `i`.
    pub fn primitive_bounds(&self, i: u32) -> Aabb {
        match &self.geometry {
            ShapeGeometry::Mesh(m) => {
                let (a, b, c) = m.vertices(i);
                Aabb::from_points([a, b, c])
            }
            ShapeGeometry::Sphere(s) => Aabb {
                min: s.center - Vec3::splat(s.radius),
                max: s.center + Vec3::splat(s.radius),
            },
            ShapeGeometry::Disk(d) => {
                let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
                Aabb::from_points(
                    corners
                        .iter()
                        .map(|&(x, y)| d.to_world.transform_point3(Vec3::new(x, y, 0.0))),
                )
            }
        }
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        match &self.geometry {
            ShapeGeometry::Mesh(m) => m.area(),
            ShapeGeometry::Sphere(s) => 4.0 * PI * s.radius * s.radius,
            ShapeGeometry::Disk(d) => d.area,
        }
    }

    /// Intersects primitive `i` with the ray on (0, t_max); returns the
    /// distance and two primitive-specific coordinates (barycentrics for
    /// triangles) that [`Shape::surface`] turns into a surface point.
    #[inline]
    pub fn intersect(
        &self,
        i: u32,
        ray: &Ray,
        shear: &RayShear,
        t_max: f32,
    ) -> Option<(f32, Vec2)> {
        match &self.geometry {
            ShapeGeometry::Mesh(m) => {
                let (a, b, c) = m.vertices(i);
                triangle::intersect(shear, t_max, a, b, c).map(|(t, b1, b2)| (t, Vec2::new(b1, b2)))
            }
            ShapeGeometry::Sphere(s) => intersect_sphere(s, ray, t_max).map(|t| (t, Vec2::ZERO)),
            ShapeGeometry::Disk(d) => {
                let o = d.to_object.transform_point3(ray.o);
                let dir = d.to_object.transform_vector3(ray.d);
                if dir.z == 0.0 {
                    return None;
                }
                let t = -o.z / dir.z;
                if !(t > 0.0 && t < t_max) {
                    return None;
                }
                let q = o + t * dir;
                (q.x * q.x + q.y * q.y <= 1.0).then_some((t, Vec2::new(q.x, q.y)))
            }
        }
    }

    /// The surface point of a hit found by [`Shape::intersect`].
    pub fn surface(&self, i: u32, ray: &Ray, t: f32, coords: Vec2) -> SurfaceHit {
        self.surface_with(i, ray, t, coords, true)
    }

    /// [`Shape::surface`], with the uv left at zero unless `uv` (a sphere's
    /// and a disk's cost an `atan2` and an `acos` or a square root, a
    /// mesh's three uv reads and their interpolation).
    #[inline]
    pub fn surface_with(&self, i: u32, ray: &Ray, t: f32, coords: Vec2, uv: bool) -> SurfaceHit {
        let mut hit = match &self.geometry {
            ShapeGeometry::Mesh(m) => mesh_surface(m, i, coords, uv),
            ShapeGeometry::Sphere(s) => {
                // Reproject onto the sphere: o + t d carries the error of t.
                let p0 = ray.at(t);
                let n = (p0 - s.center).normalize();
                sphere_surface(s, n, uv)
            }
            ShapeGeometry::Disk(d) => {
                let local = Vec3::new(coords.x, coords.y, 0.0);
                disk_surface(d, local, uv)
            }
        };
        if self.flip_normals {
            hit.n = -hit.n;
            hit.shading = Frame {
                s: hit.shading.s,
                t: -hit.shading.t,
                n: -hit.shading.n,
            };
        }
        hit
    }

    /// A point uniformly distributed over the surface; its density per unit
    /// area is `1 / area()`.
    #[inline(always)]
    pub fn sample_area(&self, u: Vec2) -> (Vec3, Vec3) {
        let (p, n) = match &self.geometry {
            ShapeGeometry::Mesh(m) => mesh_sample_area(m, u),
            ShapeGeometry::Sphere(s) => {
                let n = warp::square_to_uniform_sphere(u);
                (s.center + s.radius * n, n)
            }
            ShapeGeometry::Disk(d) => {
                let q = warp::square_to_uniform_disk_concentric(u);
                (
                    d.to_world.transform_point3(Vec3::new(q.x, q.y, 0.0)),
                    d.normal,
                )
            }
        };
        (p, if self.flip_normals { -n } else { n })
    }

    /// A point on the surface sampled as seen from `r`: by solid angle for
    /// spheres seen from outside (uniform in the cone of directions they
    /// subtend) and for small meshes (uniform over the spherical triangles
    /// of the faces towards `r`, [`mesh_solid_angle`]), by area otherwise
    /// (converted to solid angle).
    ///
    /// Inlined where the light is sampled: the commonest case, a mesh
    /// sampled by area, is then a few table reads and no call; the solid
    /// angle samplers are calls.
    #[inline]
    pub fn sample_from(&self, r: Vec3, u: Vec2) -> Option<ShapeSample> {
        match &self.geometry {
            ShapeGeometry::Sphere(s) => {
                if let Some(sample) = self.sample_sphere_from(s, r, u) {
                    return Some(sample);
                }
            }
            ShapeGeometry::Mesh(m) => {
                if mesh_solid_angle::may_sample_solid_angle(m, r) {
                    if let Some(sample) = self.sample_mesh_solid_angle(m, r, u) {
                        return sample;
                    }
                }
            }
            ShapeGeometry::Disk(_) => {}
        }
        let (p, n) = self.sample_area(u);
        let (pdf, dist) = area_to_solid_angle_dist(self.inv_area(), r, p, n)?;
        Some(ShapeSample { p, n, pdf, dist })
    }

    /// [`Shape::sample_from`] by the cone a sphere subtends; None (sample by
    /// area) from inside it.
    fn sample_sphere_from(&self, s: &Sphere, r: Vec3, u: Vec2) -> Option<ShapeSample> {
        let (p, n, pdf) = sample_sphere_cone(s, r, u)?;
        let n = if self.flip_normals { -n } else { n };
        let dist = (p - r).length();
        Some(ShapeSample { p, n, pdf, dist })
    }

    /// [`Shape::sample_from`] by solid angle for a mesh that
    /// [`mesh_solid_angle::may_sample_solid_angle`] admits: None where the
    /// mesh is to be sampled by area after all, `Some(sample)` otherwise.
    fn sample_mesh_solid_angle(
        &self,
        m: &TriangleMesh,
        r: Vec3,
        u: Vec2,
    ) -> Option<Option<ShapeSample>> {
        let (omega, total) =
            mesh_solid_angle::facing_solid_angles_admitted(m, self.flip_normals, r)?;
        let Some((p, i, b, pdf, dist)) = mesh_solid_angle::sample(m, r, &omega, total, u) else {
            return Some(None);
        };
        let n = if m.normals.is_some() {
            mesh_point(m, i, b).1
        } else {
            m.face_normal(i)
        };
        let n = if self.flip_normals { -n } else { n };
        Some(Some(ShapeSample { p, n, pdf, dist }))
    }

    /// The density of [`Shape::sample_from`] for the point `p` (normal `n`)
    /// seen from `r`, per unit solid angle.
    pub fn pdf_from(&self, r: Vec3, p: Vec3, n: Vec3) -> f32 {
        match &self.geometry {
            ShapeGeometry::Sphere(s) => {
                let d2 = (s.center - r).length_squared();
                let r2 = s.radius * s.radius;
                if d2 > r2 * (1.0 + 1e-4) {
                    return sphere_cone_pdf(r2, d2);
                }
            }
            ShapeGeometry::Mesh(m) => {
                if let Some((_, total)) =
                    mesh_solid_angle::facing_solid_angles(m, self.flip_normals, r)
                {
                    // Flat meshes sample only the faces towards r.
                    let facing = m.normals.is_some() || (r - p).dot(n) > 0.0;
                    return if total > 0.0 && facing {
                        1.0 / total
                    } else {
                        0.0
                    };
                }
            }
            ShapeGeometry::Disk(_) => {}
        }
        area_to_solid_angle(self.inv_area(), r, p, n).unwrap_or(0.0)
    }

    /// `1 / area()` (kept by meshes).
    #[inline]
    pub(crate) fn inv_area(&self) -> f32 {
        match &self.geometry {
            ShapeGeometry::Mesh(m) => m.inv_area,
            _ => 1.0 / self.area(),
        }
    }
}

/// Converts a density per unit area at `p` (normal `n`) to one per unit
/// solid angle at `r`: p_ω = p_A d² / |cos θ|.
#[inline]
fn area_to_solid_angle(pdf_area: f32, r: Vec3, p: Vec3, n: Vec3) -> Option<f32> {
    area_to_solid_angle_dist(pdf_area, r, p, n).map(|(pdf, _)| pdf)
}

/// [`area_to_solid_angle`] and the distance |p − r| it computes on the way.
#[inline]
fn area_to_solid_angle_dist(pdf_area: f32, r: Vec3, p: Vec3, n: Vec3) -> Option<(f32, f32)> {
    let d = p - r;
    let d2 = d.length_squared();
    let dist = d2.sqrt();
    let cos = (d.dot(n) / dist).abs();
    (cos > 0.0 && d2 > 0.0).then(|| (pdf_area * d2 / cos, dist))
}

/// Cosine of the half-angle of the cone a sphere of squared radius `r2`
/// subtends at squared distance `d2`.
#[inline]
fn cone_cos_max(r2: f32, d2: f32) -> f32 {
    (1.0 - r2 / d2).max(0.0).sqrt()
}

/// Density of uniform directions in the cone a sphere subtends: 1 / (2π (1
/// − cos θmax)), with 1 − cos θmax = sin² θmax / (1 + cos θmax) in double
/// precision, which keeps its digits for small or distant spheres (where
/// 1 − cos θmax in f32 cancels to a few ulps).
#[inline]
fn sphere_cone_pdf(r2: f32, d2: f32) -> f32 {
    let sin2 = r2 as f64 / d2 as f64;
    let cos = (1.0 - sin2).max(0.0).sqrt();
    (1.0 / (2.0 * std::f64::consts::PI * (sin2 / (1.0 + cos)))) as f32
}

/// Uniform sampling of the cone of directions a sphere subtends at `r`
/// (pbrt-v4 §6.2.4), with a small-angle form that keeps precision for tiny
/// or distant spheres. None when `r` is inside the sphere.
fn sample_sphere_cone(s: &Sphere, r: Vec3, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
    let to_center = s.center - r;
    let d2 = to_center.length_squared();
    let r2 = s.radius * s.radius;
    if d2 <= r2 * (1.0 + 1e-4) {
        return None;
    }
    let dist = d2.sqrt();
    let sin2_max = r2 / d2;
    let sin_max = sin2_max.sqrt();
    let cos_max = cone_cos_max(r2, d2);
    let (mut cos_theta, mut sin2_theta) = {
        let c = (cos_max - 1.0) * u.x + 1.0;
        (c, 1.0 - c * c)
    };
    if sin2_max < 0.000_685_23 {
        // sin² θmax < sin² 1.5°: cos θ by its series, exact enough.
        sin2_theta = sin2_max * u.x;
        cos_theta = (1.0 - sin2_theta).sqrt();
    }
    // Angle alpha from the sphere's centre to the sampled point.
    let cos_alpha =
        sin2_theta / sin_max + cos_theta * (1.0 - sin2_theta / sin2_max).max(0.0).sqrt();
    let sin_alpha = (1.0 - cos_alpha * cos_alpha).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let frame = Frame::from_normal(to_center / dist);
    let w = Vec3::new(sin_alpha * phi.cos(), sin_alpha * phi.sin(), cos_alpha);
    let n = frame.to_world(-w);
    let p = s.center + s.radius * n;
    Some((p, n, sphere_cone_pdf(r2, d2)))
}

/// Ray–sphere intersection in single precision, with the discriminant of
/// Haines et al. 2019 (Ray Tracing Gems ch. 7, eq. 10): r² − |l|², where l
/// is the centre's offset from the ray's closest point, instead of
/// b² − 4ac, which cancels for large or distant spheres; the root of smaller
/// magnitude comes from c / q (Numerical Recipes §5.6), which does not
/// cancel either. The hit point is reprojected onto the sphere by
/// [`Shape::surface`], so the error of t only moves it along the surface.
///
/// Like pbrt-v4's sphere, a root is taken only where it is surely positive:
/// the small root c / q has the sign of c = |o|² − r², whose rounding error
/// is below 4ε (|o|² + r²); within that band (a ray starting on the
/// surface) it is dropped, so a ray spawned off the sphere cannot hit the
/// surface it leaves, even where its offset is smaller than that error
/// (large spheres). Tested against the double-precision solution.
#[inline]
pub(crate) fn intersect_sphere(s: &Sphere, ray: &Ray, t_max: f32) -> Option<f32> {
    sphere_hit(ray.o - s.center, ray.d, s.radius * s.radius, t_max)
}

/// [`intersect_sphere`] of the ray from `o` (relative to the centre) along
/// `d`, for the squared radius `r2` (also the sphere packets' lane test).
#[inline]
pub(crate) fn sphere_hit(o: Vec3, d: Vec3, r2: f32, t_max: f32) -> Option<f32> {
    let a = d.length_squared();
    let inv_a = 1.0 / a;
    let b = -o.dot(d);
    let l = o + (b * inv_a) * d;
    let disc = a * (r2 - l.length_squared());
    if !(disc >= 0.0) {
        return None;
    }
    let q = b + disc.sqrt().copysign(b);
    let o2 = o.length_squared();
    let c = o2 - r2;
    let c_err = 4.0 * f32::EPSILON * (o2 + r2);
    let t_large = q * inv_a;
    let t_small = if c.abs() > c_err { c / q } else { -1.0 };
    let (t0, t1) = if t_large < t_small {
        (t_large, t_small)
    } else {
        (t_small, t_large)
    };
    if t0 > 0.0 && t0 < t_max {
        Some(t0)
    } else if t1 > 0.0 && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

/// The double-precision solution the single-precision one is tested
/// against (the same formulas; what Quasar used before).
#[cfg(test)]
fn intersect_sphere_f64(s: &Sphere, ray: &Ray, t_max: f32) -> Option<f32> {
    let o = (ray.o - s.center).as_dvec3();
    let d = ray.d.as_dvec3();
    let a = d.length_squared();
    let b = -o.dot(d);
    let r = s.radius as f64;
    let l = o + (b / a) * d;
    let disc = a * (r * r - l.length_squared());
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = b + b.signum() * sq;
    let (mut t0, mut t1) = (
        q / a,
        if q != 0.0 {
            (o.length_squared() - r * r) / q
        } else {
            q / a
        },
    );
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    let t_max = t_max as f64;
    if t0 > 0.0 && t0 < t_max {
        Some(t0 as f32)
    } else if t1 > 0.0 && t1 < t_max {
        Some(t1 as f32)
    } else {
        None
    }
}

fn sphere_surface(s: &Sphere, n: Vec3, with_uv: bool) -> SurfaceHit {
    let p = s.center + s.radius * n;
    // Mitsuba's sphere uv: (phi / 2π, theta / π) in object space.
    let uv = if with_uv {
        let local = s.to_object.transform_vector3(n).normalize();
        let mut phi = local.y.atan2(local.x);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        let theta = local.z.clamp(-1.0, 1.0).acos();
        Vec2::new(phi / (2.0 * PI), theta / PI)
    } else {
        Vec2::ZERO
    };
    let dpdu = Vec3::new(-n.y, n.x, 0.0);
    SurfaceHit {
        p,
        n,
        shading: Frame::from_normal_tangent(n, dpdu),
        uv,
    }
}

fn disk_surface(d: &Disk, local: Vec3, with_uv: bool) -> SurfaceHit {
    let p = d.to_world.transform_point3(local);
    let uv = if with_uv {
        let r = (local.x * local.x + local.y * local.y).sqrt();
        let mut phi = local.y.atan2(local.x);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        Vec2::new(r, phi / (2.0 * PI))
    } else {
        Vec2::ZERO
    };
    let dpdu = d.to_world.transform_vector3(Vec3::X);
    SurfaceHit {
        p,
        n: d.normal,
        shading: Frame::from_normal_tangent(d.normal, dpdu),
        uv,
    }
}

/// A point uniformly distributed over the mesh by area, and its normal
/// (before `flip_normals`).
#[inline(always)]
fn mesh_sample_area(m: &TriangleMesh, u: Vec2) -> (Vec3, Vec3) {
    let total = m.area();
    let target = u.x * total;
    let i = m
        .area_cdf
        .partition_point(|&c| c <= target)
        .min(m.indices.len() - 1);
    let lo = if i == 0 { 0.0 } else { m.area_cdf[i - 1] };
    let width = m.area_cdf[i] - lo;
    // Reuse the sample: rescale u.x within the chosen triangle.
    let ux = if width > 0.0 {
        ((target - lo) / width).clamp(0.0, 1.0 - f32::EPSILON)
    } else {
        0.5
    };
    let b = warp::square_to_uniform_triangle(Vec2::new(ux, u.y));
    mesh_point(m, i as u32, b)
}

/// The point and geometric normal [`mesh_surface`] gives, without the
/// shading frame and uv (what area sampling needs).
#[inline(always)]
fn mesh_point(m: &TriangleMesh, i: u32, b: Vec2) -> (Vec3, Vec3) {
    let [i0, i1, i2] = m.indices[i as usize];
    let (p0, p1, p2) = m.vertices(i);
    let b0 = 1.0 - b.x - b.y;
    let p = b0 * p0 + b.x * p1 + b.y * p2;
    let mut n = m.face_normal(i);
    if let Some(ns) = &m.normals {
        let s = (b0 * ns[i0 as usize] + b.x * ns[i1 as usize] + b.y * ns[i2 as usize])
            .normalize_or_zero();
        if s != Vec3::ZERO && n.dot(s) < 0.0 {
            n = -n;
        }
    }
    (p, n)
}

/// The geometric normal and dp/du of triangle `i` ([`mesh_surface`]).
fn triangle_normal_dpdu(m: &TriangleMesh, i: u32) -> (Vec3, Vec3) {
    let [i0, i1, i2] = m.indices[i as usize];
    let (p0, p1, p2) = m.vertices(i);
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let n = e1.cross(e2).normalize_or_zero();
    let dpdu = match &m.uvs {
        Some(uvs) => {
            let (t0, t1, t2) = (uvs[i0 as usize], uvs[i1 as usize], uvs[i2 as usize]);
            let (du1, du2) = (t1 - t0, t2 - t0);
            let det = du1.x * du2.y - du1.y * du2.x;
            if det.abs() > 1e-12 {
                (du2.y * e1 - du1.y * e2) / det
            } else {
                e1
            }
        }
        None => e1,
    };
    (n, dpdu)
}

/// The surface point at barycentrics `b` of triangle `i`; its uv only when
/// `with_uv` (zero otherwise).
#[inline]
fn mesh_surface(m: &TriangleMesh, i: u32, b: Vec2, with_uv: bool) -> SurfaceHit {
    let [i0, i1, i2] = m.indices[i as usize];
    let (p0, p1, p2) = m.vertices(i);
    let b0 = 1.0 - b.x - b.y;
    let p = b0 * p0 + b.x * p1 + b.y * p2;
    let uv = match &m.uvs {
        _ if !with_uv => Vec2::ZERO,
        Some(uvs) => {
            let (t0, t1, t2) = (uvs[i0 as usize], uvs[i1 as usize], uvs[i2 as usize]);
            b0 * t0 + b.x * t1 + b.y * t2
        }
        None => b,
    };
    let (mut n, dpdu) = match &m.constants {
        TriangleConstants::Flat(f) => {
            let shading = f[i as usize];
            return SurfaceHit {
                p,
                n: shading.n,
                shading,
                uv,
            };
        }
        TriangleConstants::Smooth(c) => c[i as usize],
        TriangleConstants::None => triangle_normal_dpdu(m, i),
    };
    let ns = match &m.normals {
        Some(ns) => {
            let s = (b0 * ns[i0 as usize] + b.x * ns[i1 as usize] + b.y * ns[i2 as usize])
                .normalize_or_zero();
            if s == Vec3::ZERO {
                n
            } else {
                // The geometric normal follows the side the vertex normals
                // give the surface.
                if n.dot(s) < 0.0 {
                    n = -n;
                }
                s
            }
        }
        None => n,
    };
    SurfaceHit {
        p,
        n,
        shading: Frame::from_normal_tangent(ns, dpdu),
        uv,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cached_triangle_constants_give_the_same_hits() {
        // A bent strip with and without vertex normals and uvs: the hits and
        // area samples from the cached constants equal those computed from
        // the vertices, bit for bit.
        let positions = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.2, 1.0, 0.3),
            Vec3::new(1.3, 1.2, 0.9),
        ];
        let normals = vec![
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.3, 0.0, 1.0).normalize(),
            Vec3::new(0.0, -0.4, 1.0).normalize(),
            Vec3::new(0.2, 0.2, -1.0).normalize(),
        ];
        let uvs = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.2),
            Vec2::new(0.1, 1.0),
            Vec2::new(0.9, 0.8),
        ];
        let indices = vec![[0, 1, 2], [2, 1, 3]];
        for (n, t) in [
            (None, None),
            (None, Some(uvs.clone())),
            (Some(normals.clone()), None),
            (Some(normals), Some(uvs)),
        ] {
            let cached = TriangleMesh::new(positions.clone(), n, t, indices.clone());
            assert!(!matches!(cached.constants, TriangleConstants::None));
            let mut plain = cached.clone();
            plain.constants = TriangleConstants::None;
            let ray = Ray::new(Vec3::ZERO, Vec3::Z);
            for i in 0..2 {
                for k in 0..25 {
                    let b = Vec2::new((k % 5) as f32 / 5.0, (k / 5) as f32 / 6.0);
                    let shape = |m: &TriangleMesh| Shape {
                        geometry: ShapeGeometry::Mesh(m.clone()),
                        flip_normals: k % 2 == 0,
                        bsdf: 0,
                        light: None,
                        name: String::new(),
                    };
                    let (a, p) = (shape(&cached), shape(&plain));
                    let (ha, hp) = (a.surface(i, &ray, 1.0, b), p.surface(i, &ray, 1.0, b));
                    assert_eq!(
                        format!("{:?}", (ha.p, ha.n, ha.shading, ha.uv)),
                        format!("{:?}", (hp.p, hp.n, hp.shading, hp.uv))
                    );
                    assert_eq!(a.sample_area(b), p.sample_area(b));
                }
            }
        }
    }

    /// Vertex normals that are the face normals (Mitsuba's rule on a
    /// tilted planar quad) are dropped, and the hits' shading frames stay
    /// those the interpolated normals give, up to rounding; normals that
    /// bend, that point to the other side or that are off by more than the
    /// tolerance are kept.
    #[test]
    fn face_normals_as_vertex_normals_are_dropped() {
        let positions = vec![
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(1.2, 0.4, 0.1),
            Vec3::new(0.3, 1.1, 0.9),
            Vec3::new(1.4, 1.3, 0.7),
        ];
        let indices = vec![[0, 1, 2], [2, 1, 3]];
        let mut data = crate::load::mesh::MeshData {
            positions: positions.clone(),
            normals: None,
            uvs: None,
            indices: indices.clone(),
        };
        data.compute_vertex_normals();
        let computed = data.normals.clone().unwrap();
        let face = (positions[1] - positions[0])
            .cross(positions[2] - positions[0])
            .normalize();
        assert!(computed.iter().all(|n| n.dot(face) > 0.999_999));
        let flat = TriangleMesh::new(
            positions.clone(),
            Some(computed.clone()),
            None,
            indices.clone(),
        );
        assert!(flat.normals.is_none());
        // The same hits as with the normals interpolated, within rounding.
        let mut smooth = flat.clone();
        smooth.normals = Some(computed.clone());
        smooth.constants = TriangleConstants::None;
        for i in 0..2 {
            for k in 0..25 {
                let b = Vec2::new((k % 5) as f32 / 5.0, (k / 5) as f32 / 6.0);
                let (hf, hs) = (
                    mesh_surface(&flat, i, b, false),
                    mesh_surface(&smooth, i, b, false),
                );
                assert_eq!(hf.p, hs.p);
                for (a, b) in [
                    (hf.n, hs.n),
                    (hf.shading.n, hs.shading.n),
                    (hf.shading.s, hs.shading.s),
                    (hf.shading.t, hs.shading.t),
                ] {
                    assert!((a - b).length() < 1e-6, "{a} {b}");
                }
            }
        }
        // Kept: a bent normal (2e-5 rad off), one flipped, one zero.
        let v = computed[3];
        let bent = (v + 2e-5 * face.any_orthonormal_vector()).normalize();
        for changed in [bent, -v, Vec3::ZERO] {
            let mut ns = computed.clone();
            ns[3] = changed;
            let m = TriangleMesh::new(positions.clone(), Some(ns.clone()), None, indices.clone());
            assert_eq!(m.normals, Some(ns));
        }
    }

    /// Spheres of the test scenes' sizes, a small far one and a large
    /// ground-like one.
    fn test_spheres() -> Vec<Sphere> {
        [
            (Vec3::new(0.3, -0.5, 0.2), 0.3),
            (Vec3::ZERO, 1.0),
            (Vec3::new(2.0, 3.0, -1.0), 5.0),
            (Vec3::new(500.0, 20.0, -300.0), 0.05),
            (Vec3::new(0.0, -1000.0, 0.0), 1000.0),
        ]
        .into_iter()
        .map(|(center, radius)| Sphere {
            center,
            radius,
            to_object: Affine3A::IDENTITY,
        })
        .collect()
    }

    fn rand3(rng: &mut crate::sampling::pcg32::Pcg32) -> Vec3 {
        Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
    }

    #[test]
    fn f32_sphere_test_agrees_with_f64() {
        // Rays from all around towards points near each sphere (half of
        // them miss), unit and non-unit directions: hit or miss agree except
        // within 1e-4 r of tangency, and the distances agree to 2e-6 of the
        // ray's scale (|o| + r) except near tangency, where the root is
        // ill-conditioned.
        let mut rng = crate::sampling::pcg32::Pcg32::new(7, 11);
        for s in test_spheres() {
            let (mut hits, mut far, mut mismatched) = (0, 0, 0);
            let n = 20_000;
            for k in 0..n {
                let dist = s.radius * (1.05 + 20.0 * rng.next_f32());
                let dir = warp::square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
                let o = s.center + dist * dir;
                let target = s.center + 1.5 * s.radius * (2.0 * rand3(&mut rng) - Vec3::ONE);
                let mut d = target - o;
                if k % 2 == 0 {
                    d = d.normalize();
                }
                let ray = Ray::new(o, d);
                let (a, b) = (
                    intersect_sphere(&s, &ray, f32::INFINITY),
                    intersect_sphere_f64(&s, &ray, f32::INFINITY),
                );
                // Distance of the ray's line from the centre, in f64.
                let (od, dd) = ((o - s.center).as_dvec3(), d.as_dvec3());
                let line = od.cross(dd).length() / dd.length();
                let tangent = (line - s.radius as f64).abs() < 1e-4 * s.radius as f64;
                match (a, b) {
                    (Some(ta), Some(tb)) => {
                        hits += 1;
                        let scale = ((o - s.center).length() + s.radius) / d.length();
                        if (ta - tb).abs() > 2e-6 * scale {
                            far += 1;
                            assert!(tangent, "{s:?} {ray:?}: {ta} vs {tb}");
                        }
                    }
                    (None, None) => {}
                    _ => {
                        mismatched += 1;
                        assert!(tangent, "{s:?} {ray:?}: {a:?} vs {b:?}");
                    }
                }
            }
            assert!(hits > n / 4, "{s:?}: {hits} hits");
            assert!(
                far + mismatched < n / 500,
                "{s:?}: {far} far, {mismatched} mismatched"
            );
        }
    }

    #[test]
    fn rays_spawned_off_a_sphere_do_not_hit_it_again() {
        // From points on the surface: rays leaving outward never hit the
        // sphere; rays going inward hit its far side (the chord of length
        // 2 r cos θ), never the point they leave, including the large sphere
        // whose spawn offset is below the error of c.
        let mut rng = crate::sampling::pcg32::Pcg32::new(3, 5);
        for s in test_spheres() {
            for k in 0..20_000 {
                let mut n =
                    warp::square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
                if k % 2 == 0 {
                    // Half of the points where the offset is smallest against
                    // the sphere's size: near the world origin (the top of the
                    // ground sphere).
                    let near =
                        Vec3::new(4.0 * rng.next_f32() - 2.0, 0.0, 4.0 * rng.next_f32() - 2.0);
                    n = (near - s.center).normalize();
                }
                let p = s.center + s.radius * n;
                let w = warp::square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
                let ray = crate::geometry::ray::spawn_ray(p, n, w);
                let hit = intersect_sphere(&s, &ray, f32::INFINITY);
                let cos = n.dot(w);
                if cos >= 0.0 {
                    assert_eq!(hit, None, "{s:?} {ray:?}");
                } else if cos < -0.01 {
                    let chord = 2.0 * s.radius * -cos;
                    let t = hit.unwrap_or_else(|| panic!("{s:?} {ray:?}: no hit"));
                    // The spawn offset and the rounding of p (a few ulp of
                    // |centre| + r) move the origin off the surface by δ, which
                    // changes the distance by at most 2δ / |cos θ|.
                    let delta = (1.0 + p.abs().max_element()) * crate::geometry::ray::RAY_EPSILON
                        + 2.0 * f32::EPSILON * (s.center.length() + s.radius);
                    let tol = 1e-5 * chord + 2.0 * delta / -cos;
                    assert!(
                        (t - chord).abs() < tol,
                        "{s:?} {ray:?}: {t} vs chord {chord}"
                    );
                }
            }
        }
    }
}
