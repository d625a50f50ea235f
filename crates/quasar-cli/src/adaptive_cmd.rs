//! The adaptive-sampling flags of `quasar render` (`--adaptive` and its
//! options) and the `--spp-map` heat map.

use crate::Failure;
use clap::Args;
use quasar::film::adaptive::{AdaptiveParams, ErrorEstimate};
use quasar::film::image_io::{write_png, RgbImage};
use quasar::film::spp_map::spp_heat_map;
use quasar::film::Film;
use quasar::render::{Progress, RenderJob, RenderStats};
use quasar::render_adaptive::{render_adaptive, AdaptiveMode, AdaptiveOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Samplers for which any prefix of a pixel's samples is well distributed
/// (a sequence, or a point set whose power-of-two prefixes are nets): they
/// are built for `--max-spp` samples and pixels stop anywhere. The others
/// (stratified, N-rooks, multi-jitter, ldsampler, orthogonal, Hammersley)
/// are built for `--min-spp` samples and adaptive rounds add whole patterns.
const PROGRESSIVE: &[&str] = &[
    "independent",
    "sobol",
    "paddedsobol",
    "zsobol",
    "halton",
    "pmj02",
];

/// Adaptive sampling (`quasar render --adaptive`).
#[derive(Args, Clone, Debug, Default)]
pub struct AdaptiveArgs {
    /// Adaptive sampling: rounds of samples, each pixel stopping on its
    /// estimated error (see docs/adaptive.md).
    #[arg(long)]
    pub adaptive: bool,
    /// Stop pixels whose estimated relative error is below this (default
    /// 0.01 without --budget or --time-limit).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Samples every pixel gets before the first decision (default:
    /// budget/4, else 16).
    #[arg(long)]
    pub min_spp: Option<u32>,
    /// Most samples a pixel gets (default: 16 × budget with --budget, else
    /// --spp or the scene's sample count).
    #[arg(long)]
    pub max_spp: Option<u32>,
    /// Spend exactly width × height × AVG_SPP samples.
    #[arg(long, value_name = "AVG_SPP")]
    pub budget: Option<u32>,
    /// Error estimate: cycles (half buffer), variance (sum of squares),
    /// hybrid (variance over the neighbourhood, pixel left out; default).
    #[arg(long, value_name = "NAME")]
    pub adaptive_estimate: Option<String>,
    /// Neighbourhood radius of the hybrid estimate (default 3: a 7×7 box).
    #[arg(long, value_name = "R")]
    pub adaptive_radius: Option<u32>,
    /// Radius of the max-filter dilation of the error estimate.
    #[arg(long, value_name = "R")]
    pub adaptive_dilate: Option<u32>,
    /// Weight in [0, 1] of a pixel's own variance in the hybrid estimate
    /// (default 0: no pixel decides its own sample count; more trades bias
    /// for relMSE, see docs/adaptive.md).
    #[arg(long, value_name = "W")]
    pub adaptive_self_weight: Option<f64>,
    /// Factor by which the samples spent grow each round (> 1).
    #[arg(long, value_name = "F")]
    pub adaptive_growth: Option<f64>,
    /// Write a heat map of samples per pixel (with a colour bar) to this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub spp_map: Option<PathBuf>,
}

/// The resolved plan of an adaptive render.
pub struct Plan {
    /// The loop's options (time limit filled in by the caller).
    pub options: AdaptiveOptions,
    /// Samples per pixel the sampler is built for.
    pub sampler_spp: u32,
}

impl AdaptiveArgs {
    /// Checks the flags and resolves the defaults; `spp_flag` is `--spp`,
    /// `scene_spp` the sample count in force, `sampler` its name. `None`
    /// without `--adaptive`.
    pub fn plan(
        &self,
        spp_flag: Option<u32>,
        scene_spp: u32,
        sampler: &str,
        time_limit: Option<f64>,
        sample_range: bool,
    ) -> Result<Option<Plan>, Failure> {
        if let Some(p) = &self.spp_map {
            check_png(p)?;
        }
        if !self.adaptive {
            let given = [
                ("--threshold", self.threshold.is_some()),
                ("--min-spp", self.min_spp.is_some()),
                ("--max-spp", self.max_spp.is_some()),
                ("--budget", self.budget.is_some()),
                ("--adaptive-estimate", self.adaptive_estimate.is_some()),
                ("--adaptive-radius", self.adaptive_radius.is_some()),
                ("--adaptive-dilate", self.adaptive_dilate.is_some()),
                ("--adaptive-growth", self.adaptive_growth.is_some()),
                (
                    "--adaptive-self-weight",
                    self.adaptive_self_weight.is_some(),
                ),
            ];
            if let Some((name, _)) = given.iter().find(|(_, g)| *g) {
                return Err(Failure::usage(format!("{name} needs --adaptive")));
            }
            return Ok(None);
        }
        if sample_range {
            return Err(Failure::usage(
                "--adaptive chooses every pixel's sample count itself: it cannot take --sample-range",
            ));
        }
        if self.budget.is_some() && self.threshold.is_some() {
            return Err(Failure::usage(
                "--budget spends an exact number of samples and --threshold stops pixels early: give one of them",
            ));
        }
        if spp_flag.is_some() && self.max_spp.is_some() {
            return Err(Failure::usage(
                "with --adaptive, --max-spp replaces --spp: give one of them",
            ));
        }
        let mode = match (self.budget, self.threshold, time_limit) {
            (Some(avg_spp), _, _) => AdaptiveMode::Budget { avg_spp },
            (None, Some(threshold), _) => AdaptiveMode::Threshold { threshold },
            (None, None, Some(_)) => AdaptiveMode::Time,
            (None, None, None) => AdaptiveMode::Threshold { threshold: 0.01 },
        };
        let max_spp = match (self.max_spp, self.budget) {
            (Some(m), _) => m,
            (None, Some(b)) => b.saturating_mul(16),
            (None, None) => spp_flag.unwrap_or(scene_spp),
        };
        let min_spp = match (self.min_spp, self.budget) {
            (Some(m), _) => m,
            (None, Some(b)) => (b / 4).max(2),
            (None, None) => 16.min(max_spp),
        };
        let progressive = PROGRESSIVE.contains(&sampler);
        let granule = if progressive { 1 } else { min_spp.max(1) };
        let mut params = AdaptiveParams::default();
        if let Some(name) = &self.adaptive_estimate {
            params.estimate = ErrorEstimate::parse(name).ok_or_else(|| {
                Failure::usage(format!(
                    "unknown --adaptive-estimate '{name}' (cycles, variance, hybrid)"
                ))
            })?;
        }
        if let Some(r) = self.adaptive_radius {
            if r == 0 {
                return Err(Failure::usage("--adaptive-radius must be at least 1"));
            }
            params.smooth_radius = r;
        }
        if let Some(w) = self.adaptive_self_weight {
            if !(0.0..=1.0).contains(&w) {
                return Err(Failure::usage("--adaptive-self-weight must lie in [0, 1]"));
            }
            params.self_weight = w;
        }
        // The neighbourhood of the hybrid estimate is its dilation (a box
        // filter); the per-pixel estimates get Cycles' 3×3 max filter.
        params.dilate_radius = match (self.adaptive_dilate, params.estimate) {
            (Some(r), _) => r,
            (None, ErrorEstimate::Hybrid) => 0,
            (None, _) => 1,
        };
        let mut options = AdaptiveOptions::new(mode, min_spp, max_spp);
        options.granule = granule;
        options.params = params;
        if let Some(g) = self.adaptive_growth {
            options.growth = g;
        }
        options.time_limit = time_limit.map(Duration::from_secs_f64);
        options.validate()?;
        Ok(Some(Plan {
            options,
            sampler_spp: if progressive { max_spp } else { granule },
        }))
    }
}

fn check_png(p: &Path) -> Result<(), Failure> {
    if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        Ok(())
    } else {
        Err(Failure::usage(format!(
            "{}: --spp-map writes a PNG (use a .png name)",
            p.display()
        )))
    }
}

/// Runs the adaptive render on `pool`; with a `reference`, prints
/// `spp,seconds,mse,relmse` (spp = average samples per pixel) after every
/// round.
pub fn run(
    pool: &rayon::ThreadPool,
    job: &RenderJob,
    plan: &Plan,
    report: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
    reference: Option<&RgbImage>,
) -> Result<(Film, RenderStats), Failure> {
    use quasar::study::metrics::{mse, relmse};
    let mut failure: Option<Failure> = None;
    if reference.is_some() {
        println!("spp,seconds,mse,relmse");
    }
    let mut on_round = |info: quasar::render_adaptive::RoundInfo, film: &Film| {
        let Some(r) = reference else { return };
        let img = film.image();
        match (mse(&img, r), relmse(&img, r)) {
            (Ok(m), Ok(rel)) => println!(
                "{:.3},{:.4},{m:.6e},{rel:.6e}",
                info.samples as f64 / (film.width * film.height) as f64,
                info.elapsed.as_secs_f64()
            ),
            (Err(e), _) | (_, Err(e)) => failure = Some(e.into()),
        }
    };
    let (film, stats, _rounds) =
        pool.install(|| render_adaptive(job, &plan.options, report, &mut on_round, cancel))?;
    if let Some(f) = failure {
        return Err(f);
    }
    Ok((film, stats))
}

/// Writes the `--spp-map` heat map of `film`, when asked for.
pub fn write_spp_map(args: &AdaptiveArgs, film: &Film) -> Result<(), Failure> {
    if let Some(path) = &args.spp_map {
        let counts: Vec<u64> = film.pixels.iter().map(|p| p.count).collect();
        write_png(path, &spp_heat_map(&counts, film.width, film.height), 0.0)?;
    }
    Ok(())
}
