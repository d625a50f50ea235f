//! Emitters: `area` lights on shapes, `point` and `spot` lights, the
//! `constant` and `envmap` environments and the `directional` light, behind
//! one interface; and the choice of a light for next-event estimation
//! ([`LightSampler`]: uniform or proportional to power).

mod area;
mod constant;
mod directional;
mod envmap;
pub mod equirect;
mod light_sampler;
pub mod normal_tables;
mod point;
mod spot;

pub use area::AreaLight;
pub use constant::ConstantEnvironment;
pub use directional::DirectionalLight;
pub use envmap::{
    EnvCell, EnvCoords, EnvTable, EnvironmentMap, MAX_PLANES, NORMAL_TABLES, NO_TABLE,
};
pub use light_sampler::{DeltaLights, LightSampler, LightSamples};
pub use point::PointLight;
pub use spot::SpotLight;

use crate::geometry::Shape;
use glam::{Vec2, Vec3};

/// What a light needs to know of the scene.
pub struct LightContext<'a> {
    /// The scene's shapes (area lights refer to theirs by index).
    pub shapes: &'a [Shape],
    /// Centre of the scene's bounding sphere.
    pub scene_center: Vec3,
    /// Radius of the scene's bounding sphere.
    pub scene_radius: f32,
    /// Light densities must cover every direction a light reaches: an
    /// integrator without BSDF samples to count the rest asks for this
    /// (an environment map's MIS compensation is then off,
    /// [`EnvironmentMap::for_context`]).
    pub complete_light_pdfs: bool,
}

/// Incident radiance sampled towards a light from a reference point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// The point on the light (for infinite lights, a point far beyond the
    /// scene along `wi`).
    pub p: Vec3,
    /// The light's surface normal at `p` (zero where there is no surface).
    pub n: Vec3,
    /// Emitted radiance arriving along `wi` (not divided by the pdf).
    pub radiance: Vec3,
    /// Density per unit solid angle (1 for delta lights); without the
    /// probability of choosing this light.
    pub pdf: f32,
    /// True for lights that cannot be hit by rays (point, directional).
    pub delta: bool,
    /// True when `p` lies at infinity (shadow rays go to the scene bounds).
    pub infinite: bool,
}

impl LightSample {
    /// The shadow ray from the surface point `p` (geometric normal `n`)
    /// towards this sample: unbounded for a light at infinity, else
    /// stopping short of the light's point.
    #[inline]
    pub fn shadow_ray(&self, p: Vec3, n: Vec3) -> crate::geometry::Ray {
        use crate::geometry::ray::{spawn_ray, spawn_ray_to};
        if self.infinite {
            let mut r = spawn_ray(p, n, self.wi);
            r.t_max = f32::INFINITY;
            r
        } else {
            spawn_ray_to(p, n, self.p, self.n)
        }
    }
}

/// An emitter.
pub trait Light: Send + Sync + std::fmt::Debug {
    /// Samples a point on the light as seen from `r`.
    fn sample_li(&self, ctx: &LightContext, r: Vec3, u: Vec2) -> Option<LightSample>;
    /// Density per unit solid angle at `r` of sampling the light point `p`
    /// (normal `n`), or for infinite lights the direction `p` (unit).
    /// Zero by default: delta lights are never hit.
    fn pdf_li(&self, ctx: &LightContext, r: Vec3, p: Vec3, n: Vec3) -> f32 {
        let _ = (ctx, r, p, n);
        0.0
    }
    /// Radiance leaving a point of an area light towards `w` (world, unit,
    /// away from the surface) whose shading normal is `n`.
    /// Zero by default (only area lights have a surface).
    fn radiance(&self, n: Vec3, w: Vec3) -> Vec3 {
        let _ = (n, w);
        Vec3::ZERO
    }
    /// Radiance arriving from infinity along the direction `-d` (a ray with
    /// direction `d` that escaped the scene). Zero for finite lights.
    fn environment(&self, d: Vec3) -> Vec3 {
        let _ = d;
        Vec3::ZERO
    }
    /// [`Light::environment`] of `d` and [`Light::pdf_li`] of the direction
    /// `d` seen from `r`, together (an environment map shares the lookup
    /// of `d`'s texel between the two).
    fn environment_pdf(&self, ctx: &LightContext, r: Vec3, d: Vec3) -> (Vec3, f32) {
        (self.environment(d), self.pdf_li(ctx, r, d, Vec3::ZERO))
    }
    /// Emitted power (luminance-weighted watts) for light selection.
    fn power(&self, ctx: &LightContext) -> f32;
    /// True for point-like lights no ray can hit.
    fn is_delta(&self) -> bool;
    /// True for lights at infinity (environment, directional).
    fn is_infinite(&self) -> bool;
    /// True for an environment of the same radiance in every direction
    /// (`constant`), which BSDF sampling estimates at least as well as
    /// light sampling can ([`LightSampler::SkipConstant`]).
    fn is_constant_environment(&self) -> bool {
        false
    }
    /// The light as an [`AreaLight`], if it is one: integrators call the
    /// concrete type's methods, which inline, for the commonest emitter.
    fn as_area(&self) -> Option<&AreaLight> {
        None
    }
    /// The light as an [`EnvironmentMap`], if it is one (the wavefront
    /// batches its samples).
    fn as_envmap(&self) -> Option<&EnvironmentMap> {
        None
    }
    /// [`Light::as_envmap`], mutable (to add plane tables when the scene
    /// is built, [`EnvironmentMap::add_plane`]).
    fn as_envmap_mut(&mut self) -> Option<&mut EnvironmentMap> {
        None
    }
}

/// Luminance of linear sRGB.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.212_671 * c.x + 0.715_160 * c.y + 0.072_169 * c.z
}

/// A discrete distribution over lights proportional to weights (lights of
/// zero weight get none; all zero: uniform, or with
/// [`LightDistribution::excluding`] none at all); [`LightSampler::distribution`]
/// makes the one a light sampler uses.
#[derive(Clone, Debug, Default)]
pub struct LightDistribution {
    cdf: Vec<f32>,
    pmf: Vec<f32>,
}

impl LightDistribution {
    /// The distribution for weights `w` (non-negative).
    pub fn new(weights: &[f32]) -> Self {
        let total: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
        let n = weights.len();
        let pmf: Vec<f32> = if total > 0.0 {
            weights
                .iter()
                .map(|&w| (w.max(0.0) as f64 / total) as f32)
                .collect()
        } else {
            vec![1.0 / n.max(1) as f32; n]
        };
        Self::with_pmf(pmf)
    }

    /// The distribution for weights `w` (non-negative) where a zero weight
    /// always means "never chosen": with every weight zero no light is
    /// ever chosen ([`LightDistribution::sample`] gives None) and every
    /// probability is 0.
    pub fn excluding(weights: &[f32]) -> Self {
        if weights.iter().any(|&w| w > 0.0) {
            return Self::new(weights);
        }
        LightDistribution {
            cdf: vec![0.0; weights.len()],
            pmf: vec![0.0; weights.len()],
        }
    }

    /// The distribution of the probabilities `pmf` as they are (the
    /// normalized ones of [`LightDistribution::new`], or
    /// [`LightSampler::every`]'s ones).
    pub(crate) fn with_pmf(pmf: Vec<f32>) -> Self {
        let mut acc = 0.0f64;
        let cdf = pmf
            .iter()
            .map(|&p| {
                acc += p as f64;
                acc as f32
            })
            .collect();
        LightDistribution { cdf, pmf }
    }

    /// The indices of the lights of probability 1 (those sampled at every
    /// vertex, for [`LightSampler::every`]'s distribution).
    pub fn every_light(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.pmf.len()).filter(|&i| self.pmf[i] == 1.0)
    }

    /// True when there is no light.
    pub fn is_empty(&self) -> bool {
        self.pmf.is_empty()
    }

    /// Chooses a light with `u` in [0, 1): its index and probability.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        match self.pmf.len() {
            0 => return None,
            // What the search below gives for one light, without it.
            1 => return (self.pmf[0] > 0.0).then_some((0, self.pmf[0])),
            _ => {}
        }
        let total = *self.cdf.last().unwrap();
        if !(total > 0.0) {
            // `excluding` with every light excluded.
            return None;
        }
        let i = self
            .cdf
            .partition_point(|&c| c <= u * total)
            .min(self.pmf.len() - 1);
        // Skip zero-probability entries that rounding could land on.
        let i = (i..self.pmf.len())
            .find(|&j| self.pmf[j] > 0.0)
            .unwrap_or(i);
        Some((i, self.pmf[i]))
    }

    /// Probability of choosing light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf[i]
    }
}
