//! The integrator and filter switches of `quasar render` (each overrides
//! the scene's `<integrator>` / `<rfilter>`).

use crate::Failure;
use clap::Args;
use quasar::film::Filter;
use quasar::geometry::mesh_solid_angle::EmitterSampling;
use quasar::integrator::Integrator;
use quasar::render::Reconstruction;

/// Integrator switches. The names follow the scene file's properties.
#[derive(Args, Clone, Debug, Default)]
pub struct IntegratorArgs {
    /// Branching factor B of the stochastic integrator: B rays at each of
    /// the first --branch-depth hits, so up to B^K paths per camera sample
    /// (cost grows as B^K); B = 1 is the path tracer.
    #[arg(long, help_heading = "Integrator")]
    pub branching: Option<u32>,
    /// Number K of vertices that branch (stochastic; default 1).
    #[arg(long, help_heading = "Integrator")]
    pub branch_depth: Option<u32>,
    /// Russian roulette: throughput (default; survival by path throughput),
    /// reflectance (survival P = surface albedo), off (paths end at
    /// --max-depth only: biased).
    #[arg(long, help_heading = "Integrator")]
    pub rr: Option<String>,
    /// End paths whose throughput falls below this value (biased: darker).
    #[arg(long, help_heading = "Integrator")]
    pub radiance_threshold: Option<f32>,
    /// Direction sampling at diffuse surfaces: cosine (default) or uniform;
    /// other BSDFs use their own sampling.
    #[arg(long, help_heading = "Integrator")]
    pub hemisphere: Option<String>,
    /// Next-event estimation (light sampling): on or off.
    #[arg(long, help_heading = "Integrator")]
    pub nee: Option<String>,
    /// Combination of light and BSDF sampling: power (default), balance, or
    /// off (light sampling for direct light, BSDF sampling for the rest).
    #[arg(long, help_heading = "Integrator")]
    pub mis: Option<String>,
    /// How next-event estimation picks a light: skip-constant (default;
    /// as uniform, but a constant environment is never picked and BSDF
    /// sampling alone estimates it), uniform (every light with probability
    /// 1/N, as Mitsuba 3) or power (proportional to the lights' power).
    #[arg(long, help_heading = "Integrator")]
    pub light_sampler: Option<String>,
    /// Point, spot and directional lights in next-event estimation: all
    /// (each one at every vertex, a shadow ray each, apart from the light
    /// picked among the others), choose (picked like any other light, as
    /// Mitsuba 3) or auto (default: all with at most 4 of them).
    #[arg(long, help_heading = "Integrator")]
    pub delta_lights: Option<String>,
    /// Lights sampled by next-event estimation at a vertex: all (one sample
    /// of every light, a shadow ray each), one (one light chosen by the
    /// light sampler, as Mitsuba 3) or auto (default: all with at most 8).
    #[arg(long, help_heading = "Integrator")]
    pub light_samples: Option<String>,
    /// Environment maps' light samples: on (default; by their luminance
    /// above the mean, leaving the rest to BSDF sampling: MIS compensation)
    /// or off (by their full luminance, as Mitsuba 3).
    #[arg(long, help_heading = "Integrator")]
    pub mis_compensation: Option<String>,
    /// Environment maps' light samples at reflecting surfaces: on (default;
    /// by the map times the cosine to the surface normal, from tables for
    /// the four largest planes and for 256 cells of normals, built where
    /// the map gains from them) or off (by the map alone; with
    /// --mis-compensation off too, as Mitsuba 3).
    #[arg(long, help_heading = "Integrator")]
    pub envmap_cosine: Option<String>,
    /// Shadow rays at thin dielectric sheets (window panes): on (default;
    /// they pass through, carrying the sheet's straight transmittance) or
    /// off (a sheet blocks them, as in Mitsuba 3).
    #[arg(long, help_heading = "Integrator")]
    pub sheet_shadows: Option<String>,
    /// How a point on a triangle-mesh emitter is sampled (up to 8 triangles: rectangles,
    /// quads): auto (default; by solid angle where the light subtends at
    /// least 0.2 sr, by area elsewhere), solid-angle (wherever it is well
    /// conditioned), area (Mitsuba 3's way).
    #[arg(long, help_heading = "Integrator", value_name = "MODE", value_parser = parse_emitter_sampling)]
    pub emitter_sampling: Option<EmitterSampling>,
    /// Light samples per hit (direct).
    #[arg(long, help_heading = "Integrator")]
    pub emitter_samples: Option<u32>,
    /// BSDF samples per hit (direct).
    #[arg(long, help_heading = "Integrator")]
    pub bsdf_samples: Option<u32>,
    /// Occlusion rays per camera sample (ao).
    #[arg(long, help_heading = "Integrator")]
    pub shading_samples: Option<u32>,
    /// Largest occluder distance (ao; default: unlimited).
    #[arg(long, help_heading = "Integrator")]
    pub ao_distance: Option<f32>,
    /// Hide emitters seen directly by the camera: true or false.
    #[arg(long, help_heading = "Integrator")]
    pub hide_emitters: Option<bool>,
    /// Path tracer execution: on (default; a tile's paths in lockstep, the
    /// common shading eight lanes wide) or off (path by path); the image
    /// is the same bit for bit.
    #[arg(long, help_heading = "Integrator")]
    pub wavefront: Option<String>,
    /// Pixel filter NAME[:KEY=VALUE,...]: box[:radius=0.5], tent[:radius=1],
    /// gaussian[:stddev=0.5], mitchell[:b=1/3,c=1/3,radius=2],
    /// lanczos[:tau=3,radius=tau], none (every sample at the pixel centre:
    /// aliasing).
    #[arg(long, help_heading = "Integrator")]
    pub filter: Option<String>,
    /// How the pixel filter is applied: splat (each sample weighted into
    /// every pixel of the filter's support, as Mitsuba 3; default) or
    /// importance (filter importance sampling, as pbrt-v4: independent
    /// pixels). Adaptive renders always use importance.
    #[arg(long, help_heading = "Integrator", value_name = "MODE", value_parser = parse_filter_mode)]
    pub filter_mode: Option<Reconstruction>,
}

fn parse_emitter_sampling(s: &str) -> Result<EmitterSampling, String> {
    EmitterSampling::parse(s)
}

fn parse_filter_mode(s: &str) -> Result<Reconstruction, String> {
    Reconstruction::parse(s)
}

impl IntegratorArgs {
    /// The (option, value) pairs given, in the names of [`Integrator::set`].
    pub fn options(&self) -> Vec<(&'static str, String)> {
        let mut v = Vec::new();
        let mut push = |k: &'static str, x: Option<String>| {
            if let Some(x) = x {
                v.push((k, x));
            }
        };
        push("branching", self.branching.map(|x| x.to_string()));
        push("branch_depth", self.branch_depth.map(|x| x.to_string()));
        push("rr", self.rr.clone());
        push(
            "radiance_threshold",
            self.radiance_threshold.map(|x| x.to_string()),
        );
        push("hemisphere", self.hemisphere.clone());
        push("nee", self.nee.clone());
        push("mis", self.mis.clone());
        push("light_sampler", self.light_sampler.clone());
        push("delta_lights", self.delta_lights.clone());
        push("light_samples", self.light_samples.clone());
        push("mis_compensation", self.mis_compensation.clone());
        push("envmap_cosine", self.envmap_cosine.clone());
        push("sheet_shadows", self.sheet_shadows.clone());
        push(
            "emitter_samples",
            self.emitter_samples.map(|x| x.to_string()),
        );
        push("bsdf_samples", self.bsdf_samples.map(|x| x.to_string()));
        push(
            "shading_samples",
            self.shading_samples.map(|x| x.to_string()),
        );
        push("ray_length", self.ao_distance.map(|x| x.to_string()));
        push("hide_emitters", self.hide_emitters.map(|x| x.to_string()));
        push("wavefront", self.wavefront.clone());
        v
    }

    /// Applies the switches to `integrator` and returns the filter asked
    /// for, if any.
    pub fn apply(&self, integrator: &mut Integrator) -> Result<Option<Filter>, Failure> {
        for (k, v) in self.options() {
            integrator
                .set(k, &v)
                .map_err(|e| Failure::usage(format!("--{}: {e}", flag_name(k))))?;
        }
        self.filter
            .as_deref()
            .map(Filter::parse)
            .transpose()
            .map_err(|e| Failure::usage(format!("--filter: {e}")))
    }
}

/// The command-line flag of an integrator option.
pub fn flag_name(option: &str) -> String {
    match option {
        "ray_length" => "ao-distance".into(),
        o => o.replace('_', "-"),
    }
}
