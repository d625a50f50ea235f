//! `ao`: ambient occlusion, the fraction of the cosine-weighted hemisphere
//! above the first hit that is open out to a distance (Zhukov et al.
//! 1998; pbrt-v4's `ambientocclusion`, Mitsuba 0.6's `ao`). White where
//! nothing is within `ray_length`, black in creases; 0 where the camera
//! ray escapes.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `shading_samples` | integer | 1: occlusion rays per camera sample |
//! | `ray_length` | float | ∞: occluders farther than this do not count |
//! | `hemisphere` | string | `cosine` (p = cos θ/π) or `uniform` (p = 1/2π) |
//!
//! Dimensions: occlusion ray j uses the BSDF-direction pair of bounce
//! block j (`dims::bounce(j) + BSDF_DIRECTION`).

use super::hemisphere::Hemisphere;
use super::Counters;
use crate::geometry::ray::spawn_ray;
use crate::geometry::Ray;
use crate::sampling::{dims, warp, SampleStream};
use crate::scene::Scene;
use glam::Vec3;

/// Settings of the ambient occlusion integrator.
#[derive(Clone, Debug)]
pub struct AoIntegrator {
    /// Occlusion rays per camera sample.
    pub shading_samples: u32,
    /// Largest occluder distance.
    pub ray_length: f32,
    /// Direction density.
    pub hemisphere: Hemisphere,
}

impl Default for AoIntegrator {
    fn default() -> Self {
        AoIntegrator {
            shading_samples: 1,
            ray_length: f32::INFINITY,
            hemisphere: Hemisphere::Cosine,
        }
    }
}

impl AoIntegrator {
    /// The estimate of (1/π) ∫ V(ω) cos θ dω at the first hit along `ray`.
    pub fn radiance(
        &self,
        scene: &Scene,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
    ) -> Vec3 {
        counters.rays += 1;
        let Some(its) = scene.intersect_shading(&ray) else {
            return Vec3::ZERO;
        };
        let hit = &its.hit;
        // The hemisphere on the camera's side of the surface.
        let frame = if hit.shading.n.dot(ray.d) > 0.0 {
            crate::geometry::Frame::from_normal(-hit.shading.n)
        } else {
            hit.shading
        };
        let n = self.shading_samples.max(1);
        let mut open = 0.0f32;
        for j in 0..n {
            stream.seek(dims::bounce(j) + dims::BSDF_DIRECTION);
            let u = stream.next_2d();
            let (local, weight) = match self.hemisphere {
                Hemisphere::Cosine => (warp::square_to_cosine_hemisphere(u), 1.0),
                // cos θ / π over p = 1/(2π).
                Hemisphere::Uniform => {
                    let w = warp::square_to_uniform_hemisphere(u);
                    (w, 2.0 * w.z)
                }
            };
            let d = frame.to_world(local);
            if d.dot(hit.n) * frame.n.dot(hit.n) <= 0.0 {
                continue; // below the geometric surface: blocked by it
            }
            let mut r = spawn_ray(hit.p, hit.n, d);
            r.t_max = self.ray_length;
            counters.rays += 1;
            if !scene.occluded(&r) {
                open += weight;
            }
        }
        Vec3::splat(open / n as f32)
    }
}
