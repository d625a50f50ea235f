//! Arbitrary output variables at the first hit of the camera rays:
//! `albedo` (the BSDF's [`crate::scene::bsdf::Bsdf::albedo`]), `normal`
//! (world-space shading normal) and `depth` (distance from the camera),
//! as extra EXR layers (`albedo.R/G/B`, `normal.X/Y/Z`, `depth.Z`).
//!
//! They are averaged over the same camera samples (same pixel offsets,
//! same filter weights) as the radiance: pixel (x, y) uses samples
//! `first .. first + n` where n is the count the film holds for it, so an
//! AOV matches its image also after a time limit or adaptive stopping.
//! Camera rays that escape count as 0.

use crate::film::Film;
use crate::render::RenderJob;
use crate::sampling::{dims, SampleStream};
use crate::scene::bsdf::BsdfContext;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// An output variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Surface albedo (RGB).
    Albedo,
    /// Shading normal (XYZ, world space).
    Normal,
    /// Distance from the camera.
    Depth,
}

impl Aov {
    /// Parses `albedo`, `normal` or `depth`.
    pub fn parse(s: &str) -> Option<Aov> {
        match s {
            "albedo" => Some(Aov::Albedo),
            "normal" | "normals" | "sh_normal" => Some(Aov::Normal),
            "depth" => Some(Aov::Depth),
            _ => None,
        }
    }

    /// The EXR channel names of this AOV.
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo => &["albedo.R", "albedo.G", "albedo.B"],
            Aov::Normal => &["normal.X", "normal.Y", "normal.Z"],
            Aov::Depth => &["depth.Z"],
        }
    }

    fn value(self, job: &RenderJob, its: &crate::scene::Intersection, ray_len: f32) -> Vec3 {
        match self {
            Aov::Albedo => {
                let shape = &job.scene.shapes[its.shape as usize];
                let ctx = BsdfContext {
                    uv: its.hit.uv,
                    ..Default::default()
                };
                job.scene.bsdfs[shape.bsdf as usize].albedo(&ctx)
            }
            Aov::Normal => its.hit.shading.n,
            Aov::Depth => Vec3::splat(its.t * ray_len),
        }
    }
}

/// Renders `aovs` for the pixels of `film` (the radiance film of `job`,
/// whose sample counts say how many samples each pixel gets, starting at
/// sample index `first`); returns (channel name, values) pairs.
pub fn render_aovs(
    job: &RenderJob,
    film: &Film,
    first: u32,
    aovs: &[Aov],
) -> Vec<(String, Vec<f32>)> {
    let spec = job.film;
    let (w, h) = (film.width, film.height);
    let inv = Vec2::new(1.0 / spec.width as f32, 1.0 / spec.height as f32);
    let rows: Vec<Vec<Vec<Vec3>>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let px = spec.crop_offset.0 + x as u32;
                    let py = spec.crop_offset.1 + y as u32;
                    let n = film.pixels[y * w + x].count as u32;
                    let mut sums = vec![glam::DVec3::ZERO; aovs.len()];
                    let mut wsum = 0.0f64;
                    for index in first..first.saturating_add(n) {
                        let mut stream = SampleStream::new(job.sampler, (px, py), index);
                        let (offset, weight) = spec.filter.sample(stream.next_2d());
                        let lens = stream.next_2d();
                        stream.seek(dims::CAMERA);
                        let film_pos = (Vec2::new(px as f32 + 0.5, py as f32 + 0.5) + offset) * inv;
                        let on_film =
                            film_pos.cmpge(Vec2::ZERO).all() && film_pos.cmplt(Vec2::ONE).all();
                        if !(on_film && weight.is_finite()) {
                            continue;
                        }
                        wsum += weight as f64;
                        let ray = job.camera.generate_ray(film_pos, lens);
                        if let Some(its) = job.scene.intersect_shading(&ray) {
                            let len = ray.d.length();
                            for (s, a) in sums.iter_mut().zip(aovs) {
                                *s += a.value(job, &its, len).as_dvec3() * weight as f64;
                            }
                        }
                    }
                    sums.iter()
                        .map(|s| {
                            if wsum != 0.0 {
                                (*s / wsum).as_vec3()
                            } else {
                                Vec3::ZERO
                            }
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for (k, a) in aovs.iter().enumerate() {
        for (c, name) in a.channels().iter().enumerate() {
            let data = rows
                .iter()
                .flat_map(|row| row.iter().map(move |px| px[k][c]))
                .collect();
            out.push((name.to_string(), data));
        }
    }
    out
}
