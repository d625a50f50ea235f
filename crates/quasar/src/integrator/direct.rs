//! `direct`: emission plus direct lighting at the first surface hit, by
//! light sampling, BSDF sampling or both combined by MIS, as Mitsuba 3's
//! `direct` integrator. This is the integrator of Veach's MIS figure:
//! `emitter_samples = 0` is BSDF sampling only, `bsdf_samples = 0` light
//! sampling only.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `shading_samples` | integer | 1: sets both counts below |
//! | `emitter_samples` | integer | `shading_samples`: light samples per hit |
//! | `bsdf_samples` | integer | `shading_samples`: BSDF samples per hit |
//! | `hide_emitters` | boolean | false |
//! | `mis` | string | `power`, `balance` (multi-sample heuristics, Veach eq. 9.13) or `off` |
//! | `hemisphere` | string | `cosine` or `uniform` at diffuse surfaces |
//! | `light_sampler` | string | `skip-constant` (default), `uniform` or `power` ([`LightSampler`]) |
//!
//! Dimensions: sample j of either strategy uses bounce block j
//! (`dims::bounce(j)`: light choice and point for the j-th light sample,
//! lobe and direction for the j-th BSDF sample), so the budget is
//! `CAMERA + 7 max(emitter_samples, bsdf_samples)`.

use super::hemisphere::Hemisphere;
use super::mis::Mis;
use super::Counters;
use crate::geometry::ray::spawn_ray;
use crate::geometry::Ray;
use crate::sampling::{dims, SampleStream};
use crate::scene::bsdf::BsdfContext;
use crate::scene::light::{LightContext, LightSampler};
use crate::scene::Scene;
use glam::Vec3;

/// Settings of the direct-lighting integrator.
#[derive(Clone, Debug)]
pub struct DirectIntegrator {
    /// Light samples per hit.
    pub emitter_samples: u32,
    /// BSDF samples per hit.
    pub bsdf_samples: u32,
    /// Do not show emitters seen directly by the camera.
    pub hide_emitters: bool,
    /// How the two strategies are combined.
    pub mis: Mis,
    /// Direction sampling at diffuse surfaces.
    pub hemisphere: Hemisphere,
    /// How light samples pick a light.
    pub light_sampler: LightSampler,
}

impl Default for DirectIntegrator {
    fn default() -> Self {
        DirectIntegrator {
            emitter_samples: 1,
            bsdf_samples: 1,
            hide_emitters: false,
            mis: Mis::Power,
            hemisphere: Hemisphere::Cosine,
            light_sampler: LightSampler::SkipConstant,
        }
    }
}

impl DirectIntegrator {
    /// The estimate of emitted plus directly reflected light along `ray`.
    pub fn radiance(
        &self,
        scene: &Scene,
        lights: &LightContext,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
    ) -> Vec3 {
        let dist = scene.light_selection(self.light_sampler);
        let (ne, nb) = (self.emitter_samples, self.bsdf_samples);
        counters.rays += 1;
        let Some(its) = scene.intersect_shading(&ray) else {
            if self.hide_emitters {
                return Vec3::ZERO;
            }
            return scene
                .infinite_lights
                .iter()
                .map(|&li| scene.lights[li as usize].environment(ray.d))
                .sum();
        };
        let shape = &scene.shapes[its.shape as usize];
        let hit = &its.hit;
        let wi_world = -ray.d;
        let mut l = Vec3::ZERO;
        if let (Some(li), false) = (shape.light, self.hide_emitters) {
            l += scene.lights[li as usize].radiance(hit.shading.n, wi_world);
        }
        let bsdf = scene.bsdfs[shape.bsdf as usize].as_ref();
        let ctx = BsdfContext {
            uv: hit.uv,
            ..Default::default()
        };
        let frame = hit.shading;
        let wi = frame.to_local(wi_world);
        // Light samples are useless at a purely specular surface; BSDF
        // samples there take the whole weight.
        let ne = if bsdf.is_delta() { 0 } else { ne };

        for j in 0..ne {
            stream.seek(dims::bounce(j) + dims::LIGHT_CHOICE);
            let u_light = stream.next_1d();
            let u_point = stream.next_2d();
            let Some((li, pmf)) = dist.sample(u_light) else {
                break;
            };
            let light = &scene.lights[li];
            let Some(ls) = light.sample_li(lights, hit.p, u_point) else {
                continue;
            };
            let wo = frame.to_local(ls.wi);
            let f = bsdf.eval(&ctx, wi, wo);
            if ls.radiance == Vec3::ZERO || f == Vec3::ZERO || ls.pdf <= 0.0 {
                continue;
            }
            let shadow = ls.shadow_ray(hit.p, hit.n);
            counters.rays += 1;
            if scene.occluded(&shadow) {
                continue;
            }
            let light_pdf = pmf * ls.pdf;
            let w = if ls.delta {
                1.0
            } else {
                let bsdf_pdf = self.hemisphere.pdf(bsdf, &ctx, wi, wo);
                self.mis.weight_n(ne, light_pdf, nb, bsdf_pdf, true)
            };
            l += f * ls.radiance * (w / (light_pdf * ne as f32));
        }

        for j in 0..nb {
            stream.seek(dims::bounce(j) + dims::BSDF_LOBE);
            let u_lobe = stream.next_1d();
            let u_dir = stream.next_2d();
            let Some(bs) = self.hemisphere.sample(bsdf, &ctx, wi, u_lobe, u_dir) else {
                continue;
            };
            let wo_world = frame.to_world(bs.wo);
            let r = spawn_ray(hit.p, hit.n, wo_world);
            counters.rays += 1;
            let (le, light_pdf) = match scene.intersect_shading(&r) {
                Some(h2) => {
                    let s2 = &scene.shapes[h2.shape as usize];
                    let Some(li) = s2.light else { continue };
                    let light = &scene.lights[li as usize];
                    let le = light.radiance(h2.hit.shading.n, -wo_world);
                    let pdf =
                        dist.pmf(li as usize) * light.pdf_li(lights, hit.p, h2.hit.p, h2.hit.n);
                    (le, pdf)
                }
                None => {
                    let mut le = Vec3::ZERO;
                    let mut pdf = 0.0;
                    for &li in &scene.infinite_lights {
                        let light = &scene.lights[li as usize];
                        let (l, p) = light.environment_pdf(lights, hit.p, wo_world);
                        le += l;
                        pdf += dist.pmf(li as usize) * p;
                    }
                    (le, pdf)
                }
            };
            if le == Vec3::ZERO {
                continue;
            }
            let w = if bs.delta || ne == 0 {
                1.0
            } else {
                self.mis.weight_n(nb, bs.pdf, ne, light_pdf, false)
            };
            l += bs.weight * le * (w / nb as f32);
        }
        l
    }
}
