//! `quasar study`: error-vs-samples experiments on test integrands with
//! known integrals (`study integrand`) and on scenes against a reference
//! image (`study scene`), as tables, JSON, CSV and log-log plots (SVG with
//! text; PNG rasterized without text).
//!
//! The computation is `quasar::study`; this file parses arguments, runs the
//! renders, prints and draws.

use crate::Failure;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use quasar::film::image_io::{read_rgb, srgb_eotf, write_png, RgbImage};
use quasar::integrator::Integrator;
use quasar::load::{load_cornell_box, load_scene_file, LoadOptions, LoadedScene};
use quasar::render::{render as render_job, RenderOptions};
use quasar::sampling::{Randomize, SAMPLER_NAMES};
use quasar::study::convergence::{
    integrand_convergence, least_squares_slope, loglog_slope, randomize_name,
};
use quasar::study::integrands::{Integrand, TestIntegrand};
use quasar::study::metrics::image_metrics;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Arguments of `quasar study`.
#[derive(Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    command: StudyCommand,
}

#[derive(Subcommand)]
enum StudyCommand {
    /// RMSE against N on a test integrand with a known integral, over
    /// independent trials, and the log-log slope.
    Integrand(IntegrandArgs),
    /// relMSE and RMSE of renders against a reference image, against spp
    /// and render time, and the efficiency 1/(relMSE·seconds).
    Scene(SceneArgs),
}

/// Arguments of `quasar study integrand`.
#[derive(Args)]
struct IntegrandArgs {
    /// Test integrand: disk, triangle, step, gaussian, bilinear (2D);
    /// gaussian4, sum4, disk4 (4D).
    #[arg(long)]
    integrand: String,
    /// Samplers, comma-separated; NAME:RANDOMIZE fixes the randomization of
    /// one entry (e.g. sobol:owen,sobol:none).
    #[arg(long, default_value = "independent", value_delimiter = ',')]
    samplers: Vec<String>,
    /// Randomizations for entries without one, comma-separated: default,
    /// none, cp, permute, xor, owen (each sampler is run with each).
    #[arg(long, default_value = "default", value_delimiter = ',')]
    randomize: Vec<String>,
    /// Sample counts: a comma-separated list; A..B is every power of two
    /// from A to B.
    #[arg(long, default_value = "1..4096", value_parser = parse_spp)]
    spp: SppList,
    /// Independent trials per sample count (trial t uses seed SEED + t).
    #[arg(long, default_value_t = 64)]
    trials: u32,
    /// Dimension: picks the integrand's 2D or 4D version (disk/disk4,
    /// gaussian/gaussian4); must match the others.
    #[arg(long)]
    dims: Option<usize>,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Log-log plot (.svg with text, or .png without); repeatable.
    #[arg(short, long = "output")]
    output: Vec<PathBuf>,
    /// Write the curves as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// Arguments of `quasar study scene`.
#[derive(Args)]
struct SceneArgs {
    /// Mitsuba 3 XML scene; without it, the built-in Cornell box.
    scene: Option<PathBuf>,
    /// The reference image (EXR, PFM or PNG) of the same size as the
    /// renders (see --resolution).
    #[arg(long)]
    reference: PathBuf,
    /// Samplers, comma-separated; NAME:RANDOMIZE fixes the randomization of
    /// one entry.
    #[arg(long, value_delimiter = ',')]
    samplers: Option<Vec<String>>,
    /// Randomizations for entries without one, comma-separated.
    #[arg(long, default_value = "default", value_delimiter = ',')]
    randomize: Vec<String>,
    /// Samples per pixel: a comma-separated list; A..B is every power of
    /// two from A to B.
    #[arg(long, value_parser = parse_spp)]
    spp: Option<SppList>,
    /// What to vary, KEY=LIST (repeatable; several keys give every
    /// combination): spp=LIST or sampler=LIST (the same as --spp and
    /// --samplers), integrator=path,stochastic,direct,ao, or any integrator
    /// option: rr=throughput,reflectance,off, nee=on,off,
    /// mis=power,balance,off, hemisphere=cosine,uniform, branching=1,2,4
    /// (stochastic), branch_depth, max_depth, rr_depth, radiance_threshold,
    /// emitter_samples, bsdf_samples.
    #[arg(long, value_name = "KEY=LIST")]
    vary: Vec<String>,
    /// Renders per setting (trial t uses seed SEED + t); errors and times
    /// are averaged over them.
    #[arg(long, default_value_t = 1)]
    trials: u32,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Image size WxH (replaces the film size and crop; the reference must
    /// have it).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Scene parameter NAME=VALUE (overrides <default>); repeatable.
    #[arg(short = 'D', value_parser = parse_define)]
    define: Vec<(String, String)>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Plot of relMSE against spp and against seconds (.svg or .png);
    /// repeatable.
    #[arg(short, long = "output")]
    output: Vec<PathBuf>,
    /// Write the curves as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// A list of sample counts.
#[derive(Clone, Debug)]
struct SppList(Vec<u32>);

fn parse_spp(s: &str) -> Result<SppList, String> {
    let mut out = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let num = |t: &str| -> Result<u32, String> {
            match t.trim().parse::<u32>() {
                Ok(n) if n > 0 => Ok(n),
                _ => Err(format!("bad sample count '{t}' (a positive integer)")),
            }
        };
        if let Some((a, b)) = item.split_once("..") {
            let (a, b) = (num(a)?, num(b)?);
            if !a.is_power_of_two() || !b.is_power_of_two() || a > b {
                return Err(format!(
                    "range '{item}' needs powers of two A <= B, e.g. 1..4096"
                ));
            }
            let mut n = a;
            while n <= b {
                out.push(n);
                match n.checked_mul(2) {
                    Some(m) => n = m,
                    None => break,
                }
            }
        } else {
            out.push(num(item)?);
        }
    }
    if out.is_empty() {
        return Err("no sample counts given".into());
    }
    Ok(SppList(out))
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or("expected WxH, e.g. 64x64")?;
    let w: u32 = w.parse().map_err(|_| format!("bad width '{w}'"))?;
    let h: u32 = h.parse().map_err(|_| format!("bad height '{h}'"))?;
    if w == 0 || h == 0 || w > 65536 || h > 65536 {
        return Err("width and height must lie in [1, 65536]".into());
    }
    Ok((w, h))
}

fn parse_define(s: &str) -> Result<(String, String), String> {
    let (k, v) = s.split_once('=').ok_or("expected NAME=VALUE")?;
    Ok((k.to_string(), v.to_string()))
}

/// Runs `quasar study`.
pub fn study(args: StudyArgs) -> Result<(), Failure> {
    match args.command {
        StudyCommand::Integrand(a) => study_integrand(a),
        StudyCommand::Scene(a) => study_scene(a),
    }
}

/// One (sampler, randomization) to study.
#[derive(Clone, Debug)]
struct Setting {
    sampler: String,
    randomize: Randomize,
}

impl Setting {
    fn label(&self) -> String {
        if self.randomize == Randomize::Default {
            self.sampler.clone()
        } else {
            format!("{}:{}", self.sampler, randomize_name(self.randomize))
        }
    }
}

fn parse_randomize(r: &str) -> Result<Randomize, Failure> {
    Randomize::parse(r).ok_or_else(|| {
        Failure::usage(format!(
            "unknown randomization '{r}' (default, none, cp, permute, xor, owen)"
        ))
    })
}

/// The settings of `--samplers` × `--randomize` (entries NAME:R keep R).
fn settings(samplers: &[String], randomize: &[String]) -> Result<Vec<Setting>, Failure> {
    let defaults: Vec<Randomize> = randomize
        .iter()
        .map(|r| parse_randomize(r.trim()))
        .collect::<Result<_, _>>()?;
    if defaults.is_empty() {
        return Err(Failure::usage("--randomize needs at least one value"));
    }
    let mut out = Vec::new();
    for entry in samplers.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let (name, fixed) = match entry.split_once(':') {
            Some((n, r)) => (n, Some(parse_randomize(r)?)),
            None => (entry, None),
        };
        if name.is_empty() {
            return Err(Failure::usage(format!("empty sampler name in '{entry}'")));
        }
        let list = fixed.map_or_else(|| defaults.clone(), |r| vec![r]);
        for r in list {
            out.push(Setting {
                sampler: name.to_string(),
                randomize: r,
            });
        }
    }
    if out.is_empty() {
        return Err(Failure::usage(format!(
            "no samplers given (known: {})",
            SAMPLER_NAMES.join(", ")
        )));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// study integrand

struct IntegrandResult {
    setting: Setting,
    curve: quasar::study::ConvergenceCurve,
}

fn study_integrand(args: IntegrandArgs) -> Result<(), Failure> {
    let mut integrand = TestIntegrand::parse(&args.integrand).ok_or_else(|| {
        Failure::usage(format!(
            "unknown integrand '{}' (known: {})",
            args.integrand,
            TestIntegrand::names().join(", ")
        ))
    })?;
    if let Some(d) = args.dims {
        integrand = integrand.with_dims(d).ok_or_else(|| {
            Failure::usage(format!(
                "integrand '{}' has no {d}-dimensional version (2D: disk, triangle, step, gaussian, bilinear; 4D: gaussian4, sum4, disk4)",
                args.integrand
            ))
        })?;
    }
    if args.trials == 0 {
        return Err(Failure::usage("--trials must be at least 1"));
    }
    for o in &args.output {
        check_plot_extension(o)?;
    }
    let settings = settings(&args.samplers, &args.randomize)?;
    let spp = &args.spp.0;
    let mut results = Vec::new();
    for s in settings {
        let curve = integrand_convergence(
            &s.sampler,
            s.randomize,
            &integrand,
            spp,
            args.trials,
            args.seed,
        )
        .map_err(|e| Failure::usage(format!("{}: {e}", s.label())))?;
        for w in &curve.warnings {
            eprintln!("quasar: warning: {w}");
        }
        results.push(IntegrandResult { setting: s, curve });
    }

    if let Some(path) = &args.csv {
        let mut text = String::from("integrand,sampler,randomize,spp,rmse,mean_error\n");
        for r in &results {
            for i in 0..spp.len() {
                let _ = writeln!(
                    text,
                    "{},{},{},{},{:e},{:e}",
                    integrand.name(),
                    r.setting.sampler,
                    randomize_name(r.setting.randomize),
                    r.curve.spp[i],
                    r.curve.rmse[i],
                    r.curve.mean_error[i]
                );
            }
        }
        write_text(path, &text)?;
    }
    if !args.output.is_empty() {
        let any_det = results.iter().any(|r| r.curve.deterministic);
        let panel = Panel {
            title: format!(
                "{}: {}, {} trials{}",
                integrand.name(),
                integrand.description(),
                args.trials,
                if any_det {
                    " (* deterministic: |error|)"
                } else {
                    ""
                }
            ),
            xlabel: "N (samples)".into(),
            ylabel: "RMSE".into(),
            x_pow2: true,
            series: results
                .iter()
                .map(|r| Series {
                    label: format!(
                        "{}{} ({})",
                        r.setting.label(),
                        if r.curve.deterministic { "*" } else { "" },
                        fmt_slope(r.curve.slope)
                    ),
                    xs: r.curve.spp.iter().map(|&n| f64::from(n)).collect(),
                    ys: r.curve.rmse.clone(),
                })
                .collect(),
            ref_slopes: vec![-0.5, -0.75, -1.0, -1.5],
            ref_label: "N",
        };
        for o in &args.output {
            write_plot(o, std::slice::from_ref(&panel))?;
        }
    }
    if args.json {
        let j = serde_json::json!({
            "integrand": integrand.name(),
            "exact": integrand.exact(),
            "trials": args.trials,
            "results": results.iter().map(|r| serde_json::json!({
                "sampler": r.setting.sampler,
                "randomize": randomize_name(r.setting.randomize),
                "spp": r.curve.spp,
                "rmse": r.curve.rmse,
                "slope": r.curve.slope,
            })).collect::<Vec<_>>(),
        });
        println!("{j}");
        return Ok(());
    }
    println!(
        "integrand {} ({}), exact {:.12}, dims {}, {} trials from seed {}",
        integrand.name(),
        integrand.description(),
        integrand.exact(),
        integrand.dims(),
        args.trials,
        args.seed
    );
    let labels: Vec<String> = results
        .iter()
        .map(|r| {
            format!(
                "{}{}",
                r.setting.label(),
                if r.curve.deterministic { "*" } else { "" }
            )
        })
        .collect();
    let width = labels.iter().map(|l| l.len()).max().unwrap_or(0).max(10) + 2;
    let mut head = format!("{:>8}", "N");
    for l in &labels {
        let _ = write!(head, "{l:>width$}");
    }
    println!("{head}");
    for (i, n) in spp.iter().enumerate() {
        let mut row = format!("{n:>8}");
        for r in &results {
            let _ = write!(row, "{:>width$}", format!("{:.4e}", r.curve.rmse[i]));
        }
        println!("{row}");
    }
    let mut row = format!("{:>8}", "slope");
    for r in &results {
        let _ = write!(row, "{:>width$}", fmt_slope(r.curve.slope));
    }
    println!("{row}");
    if results.iter().any(|r| r.curve.deterministic) {
        println!(
            "* deterministic: every trial gave the same estimate, so RMSE is that one |error|"
        );
    }
    Ok(())
}

fn fmt_slope(s: Option<f64>) -> String {
    s.map_or_else(|| "n/a".into(), |s| format!("{s:+.3}"))
}

fn write_text(path: &Path, text: &str) -> Result<(), Failure> {
    quasar::film::image_io::atomic_write(path, |tmp| {
        std::fs::write(tmp, text).map_err(|e| quasar::Error::io(tmp, e))
    })?;
    Ok(())
}

// ---------------------------------------------------------------------------
// study scene

struct SceneResult {
    setting: Setting,
    /// The integrator options of this run (empty: the scene's).
    variant: Vec<(String, String)>,
    relmse: Vec<f64>,
    rmse: Vec<f64>,
    seconds: Vec<f64>,
}

impl SceneResult {
    /// The sampler, then the varied integrator options.
    fn label(&self) -> String {
        let mut l = self.setting.label();
        for (k, v) in &self.variant {
            l += &format!(" {k}={v}");
        }
        l
    }

    fn efficiency(&self) -> Vec<f64> {
        self.relmse
            .iter()
            .zip(&self.seconds)
            .map(|(r, s)| 1.0 / (r * s.max(1e-9)))
            .collect()
    }
}

fn study_scene(args: SceneArgs) -> Result<(), Failure> {
    let mut samplers = args.samplers.clone();
    let mut spp = args.spp.clone().map(|s| s.0);
    let mut vary_keys: Vec<(String, Vec<String>)> = Vec::new();
    for v in &args.vary {
        let (key, list) = v
            .split_once('=')
            .ok_or_else(|| Failure::usage(format!("--vary '{v}': expected KEY=LIST")))?;
        match key.trim() {
            "spp" => {
                if spp.is_some() {
                    return Err(Failure::usage("the sample counts are given twice"));
                }
                spp = Some(parse_spp(list).map_err(Failure::usage)?.0);
            }
            "sampler" | "samplers" => {
                if samplers.is_some() {
                    return Err(Failure::usage("the samplers are given twice"));
                }
                samplers = Some(list.split(',').map(str::to_string).collect());
            }
            k if k == "integrator" || quasar::integrator::OPTION_NAMES.contains(&k) => {
                let values: Vec<String> = list
                    .split(',')
                    .map(|x| x.trim().to_string())
                    .filter(|x| !x.is_empty())
                    .collect();
                if values.is_empty() {
                    return Err(Failure::usage(format!("--vary {k}=: no values")));
                }
                vary_keys.push((k.to_string(), values));
            }
            other => {
                return Err(Failure::usage(format!(
                    "--vary: unknown key '{other}' (known: spp, sampler, integrator, {})",
                    quasar::integrator::OPTION_NAMES.join(", ")
                )))
            }
        }
    }
    let spp = spp.ok_or_else(|| Failure::usage("give the sample counts: --spp LIST"))?;
    let samplers = samplers.unwrap_or_else(|| vec!["independent".into()]);
    let settings = settings(&samplers, &args.randomize)?;
    if args.trials == 0 {
        return Err(Failure::usage("--trials must be at least 1"));
    }
    for o in &args.output {
        check_plot_extension(o)?;
    }

    let options = LoadOptions {
        defines: args.define.clone(),
        ..Default::default()
    };
    let mut loaded = match &args.scene {
        Some(path) => load_scene_file(path, &options)?,
        None => load_cornell_box(&options)?,
    };
    if let Some((w, h)) = args.resolution {
        set_resolution(&mut loaded, w, h);
    }
    let reference = read_rgb(&args.reference)?;
    let (cw, ch) = loaded.film.crop_size;
    if (reference.width, reference.height) != (cw as usize, ch as usize) {
        return Err(Failure::usage(format!(
            "{} is {}x{} but the renders are {cw}x{ch} (use --resolution {}x{}, or a reference of the render's size)",
            args.reference.display(),
            reference.width,
            reference.height,
            reference.width,
            reference.height
        )));
    }
    // Every combination of the varied integrator options, built up front
    // so that a bad value fails at once.
    let mut variants: Vec<Vec<(String, String)>> = vec![vec![]];
    for (k, values) in &vary_keys {
        variants = variants
            .iter()
            .flat_map(|v| {
                values.iter().map(move |x| {
                    let mut v = v.clone();
                    v.push((k.clone(), x.clone()));
                    v
                })
            })
            .collect();
    }
    let base_integrator = loaded.integrator.clone();
    let integrators: Vec<Integrator> = variants
        .iter()
        .map(|v| integrator_variant(&base_integrator, v))
        .collect::<Result<_, _>>()?;
    // Build every sampler once up front, so that a bad name fails at once.
    for s in &settings {
        let mut spec = loaded.sampler_spec.clone();
        spec.name = s.sampler.clone();
        spec.randomize = s.randomize;
        spec.spp = spp[0];
        loaded
            .set_sampler(spec)
            .map_err(|e| Failure::usage(format!("{}: {e}", s.label())))?;
    }

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
    let interactive = !args.quiet && std::io::stderr().is_terminal();
    let total =
        settings.len() as u64 * variants.len() as u64 * spp.len() as u64 * u64::from(args.trials);
    let bar = if interactive {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] [{bar:40}] {pos}/{len} renders {msg}",
            )
            .expect("progress template")
            .progress_chars("=> "),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    } else {
        ProgressBar::hidden()
    };
    let cancel = AtomicBool::new(false);
    let mut results = Vec::new();
    for (s, (variant, integrator)) in settings
        .iter()
        .flat_map(|s| variants.iter().zip(&integrators).map(move |v| (s, v)))
    {
        loaded.integrator = integrator.clone();
        let mut r = SceneResult {
            setting: s.clone(),
            variant: variant.clone(),
            relmse: vec![],
            rmse: vec![],
            seconds: vec![],
        };
        for &n in &spp {
            bar.set_message(format!("{} at {n} spp", r.label()));
            let (mut rel, mut mse, mut secs) = (0.0, 0.0, 0.0);
            for t in 0..args.trials {
                let mut spec = loaded.sampler_spec.clone();
                spec.name = s.sampler.clone();
                spec.randomize = s.randomize;
                spec.spp = n;
                spec.seed = args.seed.wrapping_add(u64::from(t));
                loaded.set_sampler(spec)?;
                let job = loaded.job();
                let ro = RenderOptions {
                    sample_range: (0, n),
                    tile_size: 16,
                    time_limit: None,
                };
                let (film, stats) = pool.install(|| render_job(&job, &ro, &|_| {}, &cancel));
                let m = image_metrics(&film.image(), &reference)?;
                rel += m.relmse;
                mse += m.mse;
                secs += stats.elapsed.as_secs_f64();
                bar.inc(1);
            }
            let k = f64::from(args.trials);
            r.relmse.push(rel / k);
            r.rmse.push((mse / k).sqrt());
            r.seconds.push(secs / k);
        }
        results.push(r);
    }
    bar.finish_and_clear();
    let mut seen = Vec::new();
    for w in &loaded.warnings {
        if !seen.contains(w) {
            eprintln!("quasar: warning: {w}");
            seen.push(w.clone());
        }
    }

    let scene_name = args.scene.as_ref().map_or_else(
        || "builtin:cornell-box".to_string(),
        |p| p.display().to_string(),
    );
    if let Some(path) = &args.csv {
        let mut text =
            String::from("scene,sampler,randomize,spp,relmse,rmse,seconds,efficiency,integrator\n");
        for r in &results {
            let eff = r.efficiency();
            for i in 0..spp.len() {
                let _ = writeln!(
                    text,
                    "{},{},{},{},{:e},{:e},{:e},{:e},{}",
                    scene_name,
                    r.setting.sampler,
                    randomize_name(r.setting.randomize),
                    spp[i],
                    r.relmse[i],
                    r.rmse[i],
                    r.seconds[i],
                    eff[i],
                    r.variant
                        .iter()
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect::<Vec<_>>()
                        .join(";")
                );
            }
        }
        write_text(path, &text)?;
    }
    let slopes = |r: &SceneResult| {
        let log = |v: &[f64]| v.iter().map(|x| x.ln()).collect::<Vec<_>>();
        (
            loglog_slope(&spp, &r.relmse),
            loglog_slope(&spp, &r.rmse),
            least_squares_slope(&log(&r.seconds), &log(&r.relmse)),
        )
    };
    if !args.output.is_empty() {
        let title = format!("{scene_name} ({cw}x{ch}), {} trial(s)", args.trials);
        let series = |by_time: bool| -> Vec<Series> {
            results
                .iter()
                .map(|r| {
                    let (s_spp, _, s_time) = slopes(r);
                    Series {
                        label: format!(
                            "{} ({})",
                            r.label(),
                            fmt_slope(if by_time { s_time } else { s_spp })
                        ),
                        xs: if by_time {
                            r.seconds.clone()
                        } else {
                            spp.iter().map(|&n| f64::from(n)).collect()
                        },
                        ys: r.relmse.clone(),
                    }
                })
                .collect()
        };
        let panels = [
            Panel {
                title: format!("relMSE vs spp: {title}"),
                xlabel: "samples per pixel".into(),
                ylabel: "relMSE".into(),
                x_pow2: true,
                series: series(false),
                ref_slopes: vec![-1.0, -1.5, -2.0],
                ref_label: "spp",
            },
            Panel {
                title: "relMSE vs render time".into(),
                xlabel: "seconds".into(),
                ylabel: "relMSE".into(),
                x_pow2: false,
                series: series(true),
                ref_slopes: vec![-1.0, -1.5, -2.0],
                ref_label: "t",
            },
        ];
        for o in &args.output {
            write_plot(o, &panels)?;
        }
    }
    if args.json {
        let j = serde_json::json!({
            "scene": scene_name,
            "reference": args.reference.display().to_string(),
            "resolution": [cw, ch],
            "trials": args.trials,
            "results": results.iter().map(|r| {
                let (s_rel, s_rmse, s_time) = slopes(r);
                serde_json::json!({
                    "sampler": r.setting.sampler,
                    "randomize": randomize_name(r.setting.randomize),
                    "integrator": r.variant.iter().map(|(k, v)| (k.clone(), serde_json::Value::from(v.clone()))).collect::<serde_json::Map<_, _>>(),
                    "spp": spp,
                    "relmse": r.relmse,
                    "rmse": r.rmse,
                    "seconds": r.seconds,
                    "efficiency": r.efficiency(),
                    "relmse_slope": s_rel,
                    "rmse_slope": s_rmse,
                    "relmse_time_slope": s_time,
                })
            }).collect::<Vec<_>>(),
        });
        println!("{j}");
        return Ok(());
    }
    println!(
        "{scene_name} at {cw}x{ch} against {}, {} trial(s) from seed {}",
        args.reference.display(),
        args.trials,
        args.seed
    );
    let width = results
        .iter()
        .map(|r| r.label().len() + 2)
        .max()
        .unwrap_or(0)
        .max(22);
    println!(
        "{:<width$}{:>8}{:>14}{:>14}{:>12}{:>14}",
        "setting", "spp", "relMSE", "RMSE", "seconds", "1/(relMSE s)"
    );
    for r in &results {
        let eff = r.efficiency();
        for i in 0..spp.len() {
            println!(
                "{:<width$}{:>8}{:>14.4e}{:>14.4e}{:>12.4}{:>14.4e}",
                r.label(),
                spp[i],
                r.relmse[i],
                r.rmse[i],
                r.seconds[i],
                eff[i]
            );
        }
        let (s_rel, s_rmse, s_time) = slopes(r);
        println!(
            "{:<width$}slopes: relMSE/spp {}, RMSE/spp {}, relMSE/seconds {}",
            r.label(),
            fmt_slope(s_rel),
            fmt_slope(s_rmse),
            fmt_slope(s_time)
        );
    }
    Ok(())
}

/// The scene's integrator with the options of one `--vary` combination:
/// `integrator=NAME` switches it; `branching`/`branch_depth` imply
/// `stochastic`.
fn integrator_variant(
    base: &Integrator,
    variant: &[(String, String)],
) -> Result<Integrator, Failure> {
    let mut it = base.clone();
    for (k, v) in variant {
        if k == "integrator" {
            it = Integrator::with_name(v, &it).map_err(Failure::usage)?;
        } else if (k == "branching" || k == "branch_depth") && it.name() != "stochastic" {
            it = Integrator::with_name("stochastic", &it).map_err(Failure::usage)?;
        }
    }
    for (k, v) in variant {
        if k != "integrator" {
            it.set(k, v)
                .map_err(|e| Failure::usage(format!("--vary {k}={v}: {e}")))?;
        }
    }
    it.validate().map_err(Failure::usage)?;
    Ok(it)
}

/// `--resolution`: the film size, no crop, the scene's fov kept along its
/// axis (as `quasar render` does).
fn set_resolution(loaded: &mut LoadedScene, w: u32, h: u32) {
    loaded.film.width = w;
    loaded.film.height = h;
    loaded.film.crop_offset = (0, 0);
    loaded.film.crop_size = (w, h);
    let (fov, axis) = loaded.fov;
    loaded.camera.set_aspect(w as f32 / h as f32, fov, axis);
}

// ---------------------------------------------------------------------------
// Log-log plots

/// One curve of a plot.
#[derive(Clone)]
struct Series {
    label: String,
    xs: Vec<f64>,
    ys: Vec<f64>,
}

/// One log-log panel: curves, dashed reference slopes, legend, labels.
#[derive(Clone)]
struct Panel {
    title: String,
    xlabel: String,
    ylabel: String,
    /// Ticks at powers of two (else decades).
    x_pow2: bool,
    series: Vec<Series>,
    /// Slopes of the dashed reference lines.
    ref_slopes: Vec<f64>,
    /// The variable in the reference lines' labels ("N^-0.5").
    ref_label: &'static str,
}

const PANEL_W: f64 = 760.0;
const PANEL_H: f64 = 480.0;
const PLOT_X0: f64 = 80.0;
const PLOT_X1: f64 = 520.0;
const PLOT_Y0: f64 = 50.0;
const PLOT_Y1: f64 = 420.0;

const PALETTE: [[u8; 3]; 10] = [
    [0x1f, 0x77, 0xb4],
    [0xff, 0x7f, 0x0e],
    [0x2c, 0xa0, 0x2c],
    [0xd6, 0x27, 0x28],
    [0x94, 0x67, 0xbd],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0x7f, 0x7f, 0x7f],
    [0xbc, 0xbd, 0x22],
    [0x17, 0xbe, 0xcf],
];
const BLACK: [u8; 3] = [0, 0, 0];
const GREY: [u8; 3] = [0x88, 0x88, 0x88];
const GRID: [u8; 3] = [0xe4, 0xe4, 0xe4];

/// What a plot is drawn with: SVG elements or pixels.
trait Canvas {
    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3], width: f64, dash: bool);
    fn marker(&mut self, p: (f64, f64), color: [u8; 3]);
    /// Text at `p`; `anchor` is "start", "middle" or "end"; `rotate` turns
    /// it 90° counter-clockwise. Pixel canvases draw no text.
    fn text(&mut self, p: (f64, f64), s: &str, anchor: &str, size: f64, rotate: bool);
}

fn check_plot_extension(p: &Path) -> Result<(), Failure> {
    match plot_format(p) {
        Some(_) => Ok(()),
        None => Err(Failure::usage(format!(
            "{}: unknown plot format (use .svg or .png)",
            p.display()
        ))),
    }
}

fn plot_format(p: &Path) -> Option<&'static str> {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("svg") => Some("svg"),
        Some("png") => Some("png"),
        _ => None,
    }
}

fn write_plot(path: &Path, panels: &[Panel]) -> Result<(), Failure> {
    let width = PANEL_W * panels.len() as f64;
    match plot_format(path) {
        Some("svg") => {
            let mut svg = Svg::new(width, PANEL_H);
            for (i, p) in panels.iter().enumerate() {
                draw_panel(&mut svg, p, i as f64 * PANEL_W);
            }
            write_text(path, &svg.finish())
        }
        _ => {
            let mut r = Raster::new(width as usize, PANEL_H as usize);
            for (i, p) in panels.iter().enumerate() {
                draw_panel(&mut r, p, i as f64 * PANEL_W);
            }
            write_png(path, &r.image, 0.0)?;
            Ok(())
        }
    }
}

/// Ticks of a log axis over [lo, hi].
fn log_ticks(lo: f64, hi: f64, pow2: bool) -> Vec<f64> {
    let mut t = Vec::new();
    if pow2 {
        let (a, b) = (lo.log2().ceil() as i32, hi.log2().floor() as i32);
        let step = ((b - a) / 8 + 1).max(1);
        let mut k = a;
        while k <= b {
            t.push(2f64.powi(k));
            k += step;
        }
    } else {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        for k in a..=b {
            for m in [1.0, 2.0, 5.0] {
                let v = m * 10f64.powi(k);
                if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                    t.push(v);
                }
            }
        }
        let decades: Vec<f64> = t
            .iter()
            .copied()
            .filter(|v| (v.log10() - v.log10().round()).abs() < 1e-9)
            .collect();
        if decades.len() >= 2 {
            t = decades;
        }
    }
    t
}

fn tick_label(v: f64) -> String {
    if (1.0..100_000.0).contains(&v) && (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as u64)
    } else if (0.001..1.0).contains(&v) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').to_string()
    } else {
        format!("{v:.0e}")
    }
}

fn draw_panel(c: &mut dyn Canvas, p: &Panel, ox: f64) {
    let pts = |s: &Series| -> Vec<(f64, f64)> {
        s.xs.iter()
            .zip(&s.ys)
            .filter(|(x, y)| **x > 0.0 && **y > 0.0 && x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect()
    };
    let all: Vec<(f64, f64)> = p.series.iter().flat_map(pts).collect();
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &all {
        xlo = xlo.min(x);
        xhi = xhi.max(x);
        ylo = ylo.min(y);
        yhi = yhi.max(y);
    }
    if all.is_empty() {
        (xlo, xhi, ylo, yhi) = (1.0, 10.0, 0.1, 1.0);
    }
    if xhi <= xlo * 1.000001 {
        xlo /= 2.0;
        xhi *= 2.0;
    }
    // Whole decades on y.
    ylo = 10f64.powf(ylo.log10().floor());
    yhi = 10f64.powf(yhi.log10().ceil());
    if yhi <= ylo * 1.000001 {
        yhi = ylo * 10.0;
    }
    let (lx0, lx1, ly0, ly1) = (xlo.ln(), xhi.ln(), ylo.ln(), yhi.ln());
    let map = |x: f64, y: f64| -> (f64, f64) {
        (
            ox + PLOT_X0 + (x.ln() - lx0) / (lx1 - lx0) * (PLOT_X1 - PLOT_X0),
            PLOT_Y1 - (y.ln() - ly0) / (ly1 - ly0) * (PLOT_Y1 - PLOT_Y0),
        )
    };

    // Grid and ticks.
    for x in log_ticks(xlo, xhi, p.x_pow2) {
        let (px, _) = map(x, ylo);
        c.line((px, PLOT_Y0), (px, PLOT_Y1), GRID, 1.0, false);
        c.line((px, PLOT_Y1), (px, PLOT_Y1 + 5.0), BLACK, 1.0, false);
        c.text((px, PLOT_Y1 + 20.0), &tick_label(x), "middle", 12.0, false);
    }
    for y in log_ticks(ylo, yhi, false) {
        let (_, py) = map(xlo, y);
        c.line((ox + PLOT_X0, py), (ox + PLOT_X1, py), GRID, 1.0, false);
        c.line(
            (ox + PLOT_X0 - 5.0, py),
            (ox + PLOT_X0, py),
            BLACK,
            1.0,
            false,
        );
        c.text(
            (ox + PLOT_X0 - 8.0, py + 4.0),
            &tick_label(y),
            "end",
            12.0,
            false,
        );
    }
    // Frame.
    let corners = [
        (ox + PLOT_X0, PLOT_Y0),
        (ox + PLOT_X1, PLOT_Y0),
        (ox + PLOT_X1, PLOT_Y1),
        (ox + PLOT_X0, PLOT_Y1),
    ];
    for i in 0..4 {
        c.line(corners[i], corners[(i + 1) % 4], BLACK, 1.0, false);
    }
    c.text(
        (ox + PANEL_W / 2.0 - 60.0, 28.0),
        &p.title,
        "middle",
        14.0,
        false,
    );
    c.text(
        (ox + (PLOT_X0 + PLOT_X1) / 2.0, PLOT_Y1 + 45.0),
        &p.xlabel,
        "middle",
        13.0,
        false,
    );
    c.text(
        (ox + 22.0, (PLOT_Y0 + PLOT_Y1) / 2.0),
        &p.ylabel,
        "middle",
        13.0,
        true,
    );

    // Reference slopes, from the geometric mean of the curves' first points.
    let firsts: Vec<f64> = p
        .series
        .iter()
        .filter_map(|s| pts(s).into_iter().min_by(|a, b| a.0.total_cmp(&b.0)))
        .map(|(x, y)| y * (xlo / x).powf(-0.75))
        .collect();
    if !firsts.is_empty() {
        let anchor = (firsts.iter().map(|y| y.ln()).sum::<f64>() / firsts.len() as f64).exp();
        for &s in &p.ref_slopes {
            // y = anchor (x / xlo)^s, clipped at the bottom of the plot.
            let x_end = if s < 0.0 && anchor * (xhi / xlo).powf(s) < ylo {
                xlo * (ylo / anchor).powf(1.0 / s)
            } else {
                xhi
            };
            let y_end = anchor * (x_end / xlo).powf(s);
            if anchor > yhi || anchor < ylo {
                continue;
            }
            c.line(map(xlo, anchor), map(x_end, y_end), GREY, 1.2, true);
            let (tx, ty) = map(x_end, y_end);
            c.text(
                (tx.min(ox + PLOT_X1 - 2.0), ty - 4.0),
                &format!("{}^{s}", p.ref_label),
                "end",
                11.0,
                false,
            );
        }
    }
    // Curves.
    for (i, s) in p.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts = pts(s);
        for w in pts.windows(2) {
            c.line(map(w[0].0, w[0].1), map(w[1].0, w[1].1), color, 2.0, false);
        }
        for &(x, y) in &pts {
            c.marker(map(x, y), color);
        }
    }
    // Legend.
    let lx = ox + PLOT_X1 + 15.0;
    for (i, s) in p.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = PLOT_Y0 + 10.0 + 20.0 * i as f64;
        c.line((lx, y), (lx + 24.0, y), color, 2.0, false);
        c.marker((lx + 12.0, y), color);
        c.text((lx + 30.0, y + 4.0), &s.label, "start", 12.0, false);
    }
    let y = PLOT_Y0 + 10.0 + 20.0 * p.series.len() as f64;
    c.line((lx, y), (lx + 24.0, y), GREY, 1.2, true);
    c.text(
        (lx + 30.0, y + 4.0),
        "reference slopes",
        "start",
        12.0,
        false,
    );
}

struct Svg {
    out: String,
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl Svg {
    fn new(w: f64, h: f64) -> Svg {
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
        );
        let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        Svg { out }
    }

    fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }
}

impl Canvas for Svg {
    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3], width: f64, dash: bool) {
        let _ = writeln!(
            self.out,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{}" stroke-width="{width}"{}/>"#,
            a.0,
            a.1,
            b.0,
            b.1,
            hex(color),
            if dash {
                r#" stroke-dasharray="6,4""#
            } else {
                ""
            }
        );
    }

    fn marker(&mut self, p: (f64, f64), color: [u8; 3]) {
        let _ = writeln!(
            self.out,
            r#"<circle cx="{:.2}" cy="{:.2}" r="3" fill="{}"/>"#,
            p.0,
            p.1,
            hex(color)
        );
    }

    fn text(&mut self, p: (f64, f64), s: &str, anchor: &str, size: f64, rotate: bool) {
        let transform = if rotate {
            format!(r#" transform="rotate(-90 {:.2} {:.2})""#, p.0, p.1)
        } else {
            String::new()
        };
        let _ = writeln!(
            self.out,
            r#"<text x="{:.2}" y="{:.2}" font-size="{size}" text-anchor="{anchor}"{transform}>{}</text>"#,
            p.0,
            p.1,
            xml_escape(s)
        );
    }
}

/// A pixel canvas (linear RGB, written as sRGB PNG); no text.
struct Raster {
    image: RgbImage,
}

impl Raster {
    fn new(w: usize, h: usize) -> Raster {
        Raster {
            image: RgbImage {
                width: w,
                height: h,
                pixels: vec![[1.0; 3]; w * h],
            },
        }
    }

    fn dot(&mut self, x: f64, y: f64, r: f64, color: [u8; 3]) {
        let lin = color.map(|v| srgb_eotf(f32::from(v) / 255.0));
        let (w, h) = (self.image.width as i64, self.image.height as i64);
        let r2 = (r * r).max(0.25);
        for py in (y - r).floor() as i64..=(y + r).ceil() as i64 {
            for px in (x - r).floor() as i64..=(x + r).ceil() as i64 {
                let (dx, dy) = (px as f64 + 0.5 - x, py as f64 + 0.5 - y);
                if px >= 0 && py >= 0 && px < w && py < h && dx * dx + dy * dy <= r2 {
                    self.image.pixels[(py * w + px) as usize] = lin;
                }
            }
        }
    }
}

impl Canvas for Raster {
    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3], width: f64, dash: bool) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            if dash && (t * len) % 10.0 >= 6.0 {
                continue;
            }
            self.dot(
                a.0 + (b.0 - a.0) * t,
                a.1 + (b.1 - a.1) * t,
                width / 2.0,
                color,
            );
        }
    }

    fn marker(&mut self, p: (f64, f64), color: [u8; 3]) {
        self.dot(p.0, p.1, 3.0, color);
    }

    fn text(&mut self, _: (f64, f64), _: &str, _: &str, _: f64, _: bool) {}
}
