//! Integrators: estimators of the radiance arriving along a camera ray.
//!
//! | integrator | what it estimates |
//! |---|---|
//! | `path` | all light transport: NEE, MIS, Russian roulette ([`path`]) |
//! | `stochastic` | the same by trees with branching factor B ([`stochastic`]) |
//! | `direct` | emission and direct light only ([`direct`]) |
//! | `ao` | ambient occlusion ([`ao`]) |
//!
//! Every switch is a named option, settable from the command line and from
//! the scene's `<integrator>` ([`Integrator::set`]):
//!
//! ```
//! use quasar::integrator::Integrator;
//! let mut it = Integrator::with_name("stochastic", &Integrator::default()).unwrap();
//! it.set("branching", "4").unwrap();
//! it.set("rr", "reflectance").unwrap();
//! it.set("mis", "balance").unwrap();
//! assert_eq!(it.name(), "stochastic");
//! assert!(it.set("branching", "0").is_err());
//! assert!(Integrator::default().set("branching", "2").is_err()); // path does not branch
//! ```

pub mod ao;
pub mod aov;
pub mod direct;
pub mod hemisphere;
pub mod mis;
pub mod path;
pub mod roulette;
mod shade8;
pub mod stochastic;
pub mod wavefront;

pub use ao::AoIntegrator;
pub use direct::DirectIntegrator;
pub use path::PathIntegrator;
pub use stochastic::StochasticIntegrator;

use crate::geometry::Ray;
use crate::sampling::SampleStream;
use crate::scene::light::{DeltaLights, LightContext, LightSampler, LightSamples};
use crate::scene::Scene;
use glam::Vec3;
use hemisphere::Hemisphere;
use mis::Mis;
use roulette::RussianRoulette;

/// Counters an integrator updates while it works.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    /// Rays cast (closest-hit and shadow).
    pub rays: u64,
    /// Path vertices that scattered (next-event estimation and the next
    /// direction), by either tracer.
    pub vertices: u64,
    /// Of those, the ones the wavefront's eight-lane kernel shaded.
    pub kernel_vertices: u64,
}

/// The integrator names [`Integrator::with_name`] knows.
pub const INTEGRATOR_NAMES: &[&str] = &["path", "stochastic", "direct", "ao"];

/// The option names [`Integrator::set`] knows (not all apply to every
/// integrator).
pub const OPTION_NAMES: &[&str] = &[
    "max_depth",
    "rr_depth",
    "rr",
    "radiance_threshold",
    "hemisphere",
    "nee",
    "mis",
    "light_sampler",
    "delta_lights",
    "light_samples",
    "mis_compensation",
    "envmap_cosine",
    "sheet_shadows",
    "hide_emitters",
    "branching",
    "branch_depth",
    "emitter_samples",
    "bsdf_samples",
    "shading_samples",
    "ray_length",
    "wavefront",
];

/// An estimator of L(ray).
#[derive(Clone, Debug)]
pub enum Integrator {
    /// Unidirectional path tracing (NEE + MIS, Russian roulette).
    Path(PathIntegrator),
    /// Path tracing with a branching factor at the first vertices.
    Stochastic(StochasticIntegrator),
    /// Direct lighting.
    Direct(DirectIntegrator),
    /// Ambient occlusion.
    Ao(AoIntegrator),
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::Path(PathIntegrator::default())
    }
}

fn parse_bool(v: &str) -> Result<bool, String> {
    match v {
        "on" | "true" | "1" | "yes" => Ok(true),
        "off" | "false" | "0" | "no" => Ok(false),
        _ => Err(format!("expected on or off, got '{v}'")),
    }
}

fn parse_num<T: std::str::FromStr>(v: &str, what: &str) -> Result<T, String> {
    v.trim()
        .parse()
        .map_err(|_| format!("expected {what}, got '{v}'"))
}

impl Integrator {
    /// One sample of the radiance arriving along `ray`.
    #[inline]
    pub fn radiance(
        &self,
        scene: &Scene,
        lights: &LightContext,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
    ) -> Vec3 {
        match self {
            Integrator::Path(p) => p.radiance(scene, lights, ray, stream, counters),
            Integrator::Stochastic(s) => s.radiance(scene, lights, ray, stream, counters),
            Integrator::Direct(d) => d.radiance(scene, lights, ray, stream, counters),
            Integrator::Ao(a) => a.radiance(scene, ray, stream, counters),
        }
    }

    /// Whether the integrator needs light densities that cover every
    /// direction a light reaches ([`LightContext::complete_light_pdfs`]):
    /// `direct` without BSDF samples has no other technique to count the
    /// directions an environment map's compensated density leaves out, and
    /// `path` with `mis_compensation = false` asks for it.
    pub fn needs_complete_light_pdfs(&self) -> bool {
        match self {
            Integrator::Path(p) => !p.mis_compensation,
            Integrator::Stochastic(s) => !s.path.mis_compensation,
            Integrator::Direct(d) => d.bsdf_samples == 0,
            Integrator::Ao(_) => false,
        }
    }

    /// The integrator's name.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Path(_) => "path",
            Integrator::Stochastic(_) => "stochastic",
            Integrator::Direct(_) => "direct",
            Integrator::Ao(_) => "ao",
        }
    }

    /// The integrator `name`, keeping the settings of `from` that it
    /// shares (switching `path` to `stochastic` keeps depth, RR, NEE, …).
    pub fn with_name(name: &str, from: &Integrator) -> Result<Integrator, String> {
        let path = match from {
            Integrator::Path(p) => p.clone(),
            Integrator::Stochastic(s) => s.path.clone(),
            Integrator::Direct(d) => PathIntegrator {
                hide_emitters: d.hide_emitters,
                mis: d.mis,
                hemisphere: d.hemisphere,
                light_sampler: d.light_sampler,
                nee: d.emitter_samples > 0,
                ..Default::default()
            },
            Integrator::Ao(a) => PathIntegrator {
                hemisphere: a.hemisphere,
                ..Default::default()
            },
        };
        Ok(match name {
            "path" => Integrator::Path(path),
            "stochastic" => Integrator::Stochastic(match from {
                Integrator::Stochastic(s) => s.clone(),
                _ => StochasticIntegrator {
                    path,
                    ..Default::default()
                },
            }),
            "direct" => Integrator::Direct(match from {
                Integrator::Direct(d) => d.clone(),
                _ => DirectIntegrator {
                    hide_emitters: path.hide_emitters,
                    mis: path.mis,
                    hemisphere: path.hemisphere,
                    light_sampler: path.light_sampler,
                    emitter_samples: path.nee as u32,
                    ..Default::default()
                },
            }),
            "ao" => Integrator::Ao(match from {
                Integrator::Ao(a) => a.clone(),
                _ => AoIntegrator {
                    hemisphere: path.hemisphere,
                    ..Default::default()
                },
            }),
            other => {
                return Err(format!(
                    "unknown integrator '{other}' (known: {})",
                    INTEGRATOR_NAMES.join(", ")
                ))
            }
        })
    }

    /// Sets option `key` (a name of [`OPTION_NAMES`]) from its text; an
    /// option the integrator does not have, or a bad value, is an error.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let name = self.name();
        let not_here = || {
            let hint = match key {
                "branching" | "branch_depth" => " (it is an option of stochastic)",
                "emitter_samples" | "bsdf_samples" => " (it is an option of direct)",
                "ray_length" => " (it is an option of ao)",
                _ => "",
            };
            format!("'{key}' does not apply to the {name} integrator{hint}")
        };
        let v = value.trim();
        match self {
            Integrator::Path(p) => set_path(p, key, v).unwrap_or_else(|| Err(not_here())),
            Integrator::Stochastic(s) => match key {
                "branching" => {
                    let b = Branching {
                        factor: parse_num(v, "a branching factor ≥ 1")?,
                        ..s.branching
                    };
                    b.validate()?;
                    s.branching = b;
                    Ok(())
                }
                "branch_depth" => {
                    let b = Branching {
                        depth: parse_num(v, "a depth ≥ 0")?,
                        ..s.branching
                    };
                    b.validate()?;
                    s.branching = b;
                    Ok(())
                }
                _ => set_path(&mut s.path, key, v).unwrap_or_else(|| Err(not_here())),
            },
            Integrator::Direct(d) => match key {
                "emitter_samples" => {
                    d.emitter_samples = parse_num(v, "a sample count")?;
                    Ok(())
                }
                "bsdf_samples" => {
                    d.bsdf_samples = parse_num(v, "a sample count")?;
                    Ok(())
                }
                "shading_samples" => {
                    let n = parse_num(v, "a sample count")?;
                    d.emitter_samples = n;
                    d.bsdf_samples = n;
                    Ok(())
                }
                "nee" => {
                    let on = parse_bool(v)?;
                    d.emitter_samples = if on { d.emitter_samples.max(1) } else { 0 };
                    Ok(())
                }
                "mis" => {
                    d.mis = parse_mis(v)?;
                    Ok(())
                }
                "hemisphere" => {
                    d.hemisphere = parse_hemisphere(v)?;
                    Ok(())
                }
                "light_sampler" => {
                    d.light_sampler = parse_light_sampler(v)?;
                    Ok(())
                }
                "hide_emitters" => {
                    d.hide_emitters = parse_bool(v)?;
                    Ok(())
                }
                _ => Err(not_here()),
            },
            Integrator::Ao(a) => match key {
                "shading_samples" => {
                    a.shading_samples = parse_num(v, "a sample count ≥ 1")?;
                    if a.shading_samples == 0 {
                        return Err("shading_samples must be at least 1".into());
                    }
                    Ok(())
                }
                "ray_length" => {
                    let l: f32 = parse_num(v, "a distance")?;
                    if !(l > 0.0) {
                        return Err("ray_length must be positive".into());
                    }
                    a.ray_length = l;
                    Ok(())
                }
                "hemisphere" => {
                    a.hemisphere = parse_hemisphere(v)?;
                    Ok(())
                }
                _ => Err(not_here()),
            },
        }
        .map_err(|e| format!("{key}: {e}"))
    }

    /// Checks combinations of settings that cannot work together.
    pub fn validate(&self) -> Result<(), String> {
        let p = match self {
            Integrator::Path(p) => p,
            Integrator::Stochastic(s) => &s.path,
            Integrator::Direct(d) => {
                if d.emitter_samples == 0 && d.bsdf_samples == 0 {
                    return Err("direct: emitter_samples and bsdf_samples are both 0".into());
                }
                return Ok(());
            }
            Integrator::Ao(_) => return Ok(()),
        };
        if p.rr == RussianRoulette::Off && p.max_depth < 0 && p.radiance_threshold <= 0.0 {
            return Err(
                "rr off needs a finite max_depth (or a radiance_threshold): paths would never end"
                    .into(),
            );
        }
        Ok(())
    }
}

use stochastic::Branching;

fn parse_mis(v: &str) -> Result<Mis, String> {
    Mis::parse(v).ok_or_else(|| format!("expected power, balance or off, got '{v}'"))
}

fn parse_light_samples(v: &str) -> Result<LightSamples, String> {
    LightSamples::parse(v).ok_or_else(|| format!("expected auto, all or one, got '{v}'"))
}

fn parse_delta_lights(v: &str) -> Result<DeltaLights, String> {
    DeltaLights::parse(v).ok_or_else(|| format!("expected auto, all or choose, got '{v}'"))
}

fn parse_light_sampler(v: &str) -> Result<LightSampler, String> {
    LightSampler::parse(v)
        .ok_or_else(|| format!("expected skip-constant, uniform or power, got '{v}'"))
}

fn parse_hemisphere(v: &str) -> Result<Hemisphere, String> {
    Hemisphere::parse(v).ok_or_else(|| format!("expected cosine or uniform, got '{v}'"))
}

/// Sets a path-tracer option; `None` when `key` is not one.
fn set_path(p: &mut PathIntegrator, key: &str, v: &str) -> Option<Result<(), String>> {
    let r = (|| -> Result<(), String> {
        match key {
            "max_depth" => {
                let d: i32 = parse_num(v, "-1 (unlimited) or a depth ≥ 0")?;
                if d < -1 {
                    return Err("must be -1 (unlimited) or at least 0".into());
                }
                p.max_depth = d;
            }
            "rr_depth" => p.rr_depth = parse_num(v, "a depth ≥ 0")?,
            "rr" => {
                p.rr = RussianRoulette::parse(v)
                    .ok_or_else(|| format!("expected throughput, reflectance or off, got '{v}'"))?
            }
            "radiance_threshold" => {
                let t: f32 = parse_num(v, "a throughput threshold ≥ 0")?;
                if !(t >= 0.0 && t.is_finite()) {
                    return Err("must be a finite number ≥ 0".into());
                }
                p.radiance_threshold = t;
            }
            "hemisphere" => p.hemisphere = parse_hemisphere(v)?,
            "nee" => p.nee = parse_bool(v)?,
            "mis" => p.mis = parse_mis(v)?,
            "light_sampler" => p.light_sampler = parse_light_sampler(v)?,
            "delta_lights" => p.delta_lights = parse_delta_lights(v)?,
            "light_samples" => p.light_samples = parse_light_samples(v)?,
            "mis_compensation" => p.mis_compensation = parse_bool(v)?,
            "envmap_cosine" => p.envmap_cosine = parse_bool(v)?,
            "sheet_shadows" => p.sheet_shadows = parse_bool(v)?,
            "hide_emitters" => p.hide_emitters = parse_bool(v)?,
            "wavefront" => p.wavefront = parse_bool(v)?,
            _ => return Err(String::new()),
        }
        Ok(())
    })();
    match r {
        Err(e) if e.is_empty() => None,
        r => Some(r),
    }
}
