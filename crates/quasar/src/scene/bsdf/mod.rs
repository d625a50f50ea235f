//! BSDFs in a local shading frame (normal = +z), with Mitsuba 3's
//! conventions: `wi` points to where light goes (the camera side), `wo` to
//! where it comes from; `eval` includes the cosine of `wo`; a sample carries
//! its weight `f cos / pdf`.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::scene::bsdf::{Bsdf, BsdfContext, Diffuse};
//! let bsdf = Diffuse::new(Vec3::splat(0.5));
//! let ctx = BsdfContext::default();
//! let wi = Vec3::new(0.0, 0.6, 0.8);
//! let s = bsdf.sample(&ctx, wi, 0.5, Vec2::new(0.3, 0.7)).unwrap();
//! assert!((s.weight - Vec3::splat(0.5)).abs().max_element() < 1e-6);
//! assert!((bsdf.pdf(&ctx, wi, s.wo) - s.pdf).abs() < 1e-6);
//! ```

mod conductor;
pub mod conductor_ior;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod microfacet;
mod plastic;
mod roughconductor;
mod roughdielectric;
mod roughplastic;
mod thindielectric;
mod twosided;

pub use conductor::SmoothConductor;
pub use dielectric::SmoothDielectric;
pub use diffuse::Diffuse;
pub use plastic::Plastic;
pub use roughconductor::RoughConductor;
pub use roughdielectric::RoughDielectric;
pub use roughplastic::RoughPlastic;
pub use thindielectric::ThinDielectric;
pub use twosided::TwoSided;

use glam::{Vec2, Vec3};

/// Whether radiance (from the camera) or importance is being transported;
/// refraction scales radiance by the squared relative index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TransportMode {
    /// Paths traced from the camera.
    #[default]
    Radiance,
    /// Paths traced from the lights.
    Importance,
}

/// What a BSDF evaluation may depend on besides the directions.
#[derive(Clone, Copy, Debug, Default)]
pub struct BsdfContext {
    /// Texture coordinates of the shading point.
    pub uv: Vec2,
    /// Transport mode.
    pub mode: TransportMode,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// The sampled direction (local).
    pub wo: Vec3,
    /// `eval(wi, wo) / pdf` (for delta lobes: the lobe's weight).
    pub weight: Vec3,
    /// Density per unit solid angle; for a delta lobe, its discrete
    /// selection probability.
    pub pdf: f32,
    /// True when the sampled lobe is a Dirac delta.
    pub delta: bool,
    /// Relative index of refraction along the sampled direction (1 for
    /// reflection), for Russian roulette.
    pub eta: f32,
}

/// A bidirectional scattering distribution function.
pub trait Bsdf: Send + Sync + std::fmt::Debug {
    /// `f(wi, wo) |cos θo|` for the non-delta lobes.
    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3;
    /// Density of [`Bsdf::sample`] choosing `wo`, for the non-delta lobes.
    fn pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> f32;
    /// [`Bsdf::eval`] and [`Bsdf::pdf`] together, the same values bit for
    /// bit; BSDFs whose two share work (half vector, D, G1) override it.
    fn eval_pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        (self.eval(ctx, wi, wo), self.pdf(ctx, wi, wo))
    }
    /// Samples `wo` given `wi`; `u_lobe` picks a lobe, `u_dir` the direction.
    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, u_dir: Vec2) -> Option<BsdfSample>;
    /// True when every lobe is a Dirac delta (light sampling is useless).
    fn is_delta(&self) -> bool;
    /// Hemispherical reflectance-like colour, for albedo AOVs and for the
    /// reflectance form of Russian roulette.
    fn albedo(&self, ctx: &BsdfContext) -> Vec3;
    /// True for a Lambertian BSDF, whose directions an integrator may
    /// sample from another hemisphere density (`--hemisphere`).
    fn is_diffuse(&self) -> bool {
        false
    }
    /// The BSDF as a [`Diffuse`], if it is one: integrators call the
    /// concrete type's methods, which inline, for the commonest material
    /// instead of dispatching through the trait object at every bounce.
    fn as_diffuse(&self) -> Option<&Diffuse> {
        None
    }
    /// The BSDF as a [`TwoSided`], if it is one (the wavefront's kernel
    /// shades a two-sided diffuse surface by flipping its frame).
    fn as_two_sided(&self) -> Option<&TwoSided> {
        None
    }
    /// The BSDF as a [`Plastic`], if it is one (the wavefront's kernel
    /// shades smooth plastic with constant reflectances).
    fn as_plastic(&self) -> Option<&Plastic> {
        None
    }
    /// True when some parameter is a texture that varies over the surface,
    /// so the BSDF reads [`BsdfContext::uv`]. Where no BSDF of a shape does,
    /// the scene skips the shape's uv (a sphere's is an `atan2` and an
    /// `acos` a hit). The default, true, is always safe.
    fn reads_uv(&self) -> bool {
        true
    }
    /// True when no lobe transmits: every direction it scatters light in
    /// or out of lies on the side of the surface it is seen from, so a
    /// light density may leave the other side out (the plane tables of
    /// environment maps, [`crate::scene::Scene::env_table`]). The default,
    /// false, is always safe.
    fn reflects_only(&self) -> bool {
        false
    }
    /// For a sheet that lets light through undeviated (`thindielectric`):
    /// the fraction of the radiance crossing it along a direction at
    /// `cos_i` to its normal, its straight transmission lobe's weight
    /// times that lobe's probability, which a shadow ray may carry through
    /// it ([`crate::scene::Scene::transmittance`]). None for every other
    /// BSDF: a shadow ray stops there.
    fn straight_transmittance(&self, _ctx: &BsdfContext, _cos_i: f32) -> Option<Vec3> {
        None
    }
}

/// Mirror reflection about +z.
#[inline]
pub fn reflect(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}
