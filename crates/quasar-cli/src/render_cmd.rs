//! `quasar render` and `quasar merge`.

use crate::Failure;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use quasar::film::image_io::{write_exr, write_rgb};
use quasar::film::{image_io, Film};
use quasar::integrator::Integrator;
use quasar::load::{load_cornell_box, load_scene_file, LoadOptions, LoadedScene};
use quasar::render::{render as render_job, RenderOptions, RenderStats};
use quasar::sampling::Randomize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `quasar render`. Options override what the scene file says.
#[derive(Args)]
pub struct RenderArgs {
    /// Mitsuba 3 XML scene; without it, the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Output image(s): .exr (linear float), .png (sRGB), .pfm; repeatable.
    /// Default: SCENE-NAME.png and SCENE-NAME.exr.
    #[arg(short, long = "output")]
    output: Vec<PathBuf>,
    /// Samples per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Sampler (independent, ...).
    #[arg(long)]
    sampler: Option<String>,
    /// Randomization of deterministic point sets: none, cp, permute, xor, owen.
    #[arg(long)]
    randomize: Option<String>,
    /// Jitter within strata (false: stratum centres).
    #[arg(long)]
    jitter: Option<bool>,
    /// Seed of the sampler.
    #[arg(long)]
    seed: Option<u64>,
    /// Integrator: path, stochastic (branching factor), direct (direct
    /// light only), ao (ambient occlusion).
    #[arg(long)]
    integrator: Option<String>,
    /// Longest path (-1: unlimited).
    #[arg(long, allow_hyphen_values = true)]
    max_depth: Option<i32>,
    /// Depth from which Russian roulette applies.
    #[arg(long)]
    rr_depth: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Image size WxH (replaces the film size and crop).
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Stop after this many seconds and write what was rendered.
    #[arg(long)]
    time_limit: Option<f64>,
    /// Render only samples [A, B) of every pixel.
    #[arg(long, value_parser = parse_range)]
    sample_range: Option<(u32, u32)>,
    /// Write the raw accumulation (for `quasar merge`) to this EXR.
    #[arg(long)]
    raw: Option<PathBuf>,
    /// Extra EXR layers: variance (of the mean of each pixel's own samples), spp, albedo,
    /// normal, depth (at the camera rays' first hits).
    #[arg(long, value_delimiter = ',')]
    aov: Vec<String>,
    /// PNG exposure in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    exposure: f32,
    #[command(flatten)]
    integrator_args: Box<crate::integrator_args::IntegratorArgs>,
    /// Scene parameter NAME=VALUE (overrides <default>); repeatable.
    #[arg(short = 'D', value_parser = parse_define)]
    define: Vec<(String, String)>,
    /// Pairs of mesh triangles that form a parallelogram (rectangles, cube
    /// faces, quads): on (default; intersected as one planar primitive) or
    /// off (two triangles, each with the watertight test).
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    parallelograms: Option<bool>,
    /// Print `spp,seconds,mse,relmse` against this reference image as the
    /// render progresses (samples are rendered in doubling chunks and merged
    /// exactly, so the final image equals a plain run).
    #[arg(long)]
    mse_reference: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// No progress bar and no summary.
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    adaptive: crate::adaptive_cmd::AdaptiveArgs,
}

/// Arguments of `quasar merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// Raw accumulation files written by `render --raw`.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// Output image(s) (.exr, .png, .pfm); an output named *.raw.exr gets
    /// the merged raw accumulation.
    #[arg(short, long = "output", required = true)]
    output: Vec<PathBuf>,
    /// Extra EXR layers: variance, spp.
    #[arg(long, value_delimiter = ',')]
    aov: Vec<String>,
    /// PNG exposure in stops.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    exposure: f32,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WxH, e.g. 640x480")?;
    let w: u32 = w.parse().map_err(|_| format!("bad width '{w}'"))?;
    let h: u32 = h.parse().map_err(|_| format!("bad height '{h}'"))?;
    if w == 0 || h == 0 || w > 65536 || h > 65536 {
        return Err("width and height must lie in [1, 65536]".into());
    }
    Ok((w, h))
}

fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s.split_once(':').ok_or("expected A:B, e.g. 0:64")?;
    let a: u32 = a.parse().map_err(|_| format!("bad start '{a}'"))?;
    let b: u32 = b.parse().map_err(|_| format!("bad end '{b}'"))?;
    if b <= a {
        return Err("the range A:B needs A < B".into());
    }
    Ok((a, b))
}

fn parse_define(s: &str) -> Result<(String, String), String> {
    let (k, v) = s.split_once('=').ok_or("expected NAME=VALUE")?;
    Ok((k.to_string(), v.to_string()))
}

struct Aovs {
    variance: bool,
    spp: bool,
    /// First-hit AOVs, rendered after the image.
    hit: Vec<quasar::integrator::aov::Aov>,
    /// Their channels, once rendered.
    channels: Vec<(String, Vec<f32>)>,
}

fn parse_aovs(list: &[String]) -> Result<Aovs, Failure> {
    let mut a = Aovs {
        variance: false,
        spp: false,
        hit: Vec::new(),
        channels: Vec::new(),
    };
    for name in list {
        match name.as_str() {
            "variance" => a.variance = true,
            "spp" => a.spp = true,
            other => match quasar::integrator::aov::Aov::parse(other) {
                Some(h) if !a.hit.contains(&h) => a.hit.push(h),
                Some(_) => {}
                None => {
                    return Err(Failure::usage(format!(
                        "unknown AOV '{other}' (known: variance, spp, albedo, normal, depth)"
                    )))
                }
            },
        }
    }
    Ok(a)
}

fn check_output_extension(p: &Path) -> Result<(), Failure> {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("exr" | "png" | "pfm") => Ok(()),
        _ => Err(Failure::usage(format!(
            "{}: unknown output format (use .exr, .png or .pfm)",
            p.display()
        ))),
    }
}

/// Writes the film to each output, choosing the format by extension.
fn write_outputs(
    film: &Film,
    outputs: &[PathBuf],
    aovs: &Aovs,
    exposure: f32,
) -> Result<(), Failure> {
    for out in outputs {
        let is_exr = out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if is_exr {
            let mut img = film.channels(aovs.variance, aovs.spp);
            for (name, data) in &aovs.channels {
                img.channels
                    .push((name.clone(), image_io::ChannelData::F32(data.clone())));
            }
            write_exr(out, &img)?;
        } else {
            write_rgb(out, &film.image(), exposure)?;
        }
    }
    Ok(())
}

fn apply_overrides(loaded: &mut LoadedScene, args: &RenderArgs) -> Result<(), Failure> {
    if let Some(name) = &args.integrator {
        loaded.integrator =
            Integrator::with_name(name, &loaded.integrator).map_err(Failure::usage)?;
    }
    if let Some(d) = args.max_depth {
        if d < -1 {
            return Err(Failure::usage(
                "--max-depth must be -1 (unlimited) or at least 0",
            ));
        }
        loaded
            .integrator
            .set("max_depth", &d.to_string())
            .map_err(|e| Failure::usage(format!("--max-depth: {e}")))?;
    }
    if let Some(d) = args.rr_depth {
        loaded
            .integrator
            .set("rr_depth", &d.to_string())
            .map_err(|e| Failure::usage(format!("--rr-depth: {e}")))?;
    }
    if let Some(filter) = args.integrator_args.apply(&mut loaded.integrator)? {
        loaded.film.filter = filter;
    }
    if let Some(mode) = args.integrator_args.filter_mode {
        loaded.film.reconstruction = mode;
    }
    if let Some(mode) = args.integrator_args.emitter_sampling {
        for shape in &mut loaded.scene.shapes {
            if let quasar::geometry::ShapeGeometry::Mesh(m) = &mut shape.geometry {
                m.sampling = mode;
            }
        }
    }
    loaded.integrator.validate().map_err(Failure::usage)?;
    if let Some((w, h)) = args.resolution {
        loaded.film.width = w;
        loaded.film.height = h;
        loaded.film.crop_offset = (0, 0);
        loaded.film.crop_size = (w, h);
        let (fov, axis) = loaded.fov;
        loaded.camera.set_aspect(w as f32 / h as f32, fov, axis);
    }
    let mut spec = loaded.sampler_spec.clone();
    if let Some(name) = &args.sampler {
        spec.name = name.clone();
    }
    if let Some(spp) = args.spp {
        if spp == 0 {
            return Err(Failure::usage("--spp must be at least 1"));
        }
        spec.spp = spp;
    }
    if let Some(seed) = args.seed {
        spec.seed = seed;
    }
    if let Some(r) = &args.randomize {
        spec.randomize = Randomize::parse(r).ok_or_else(|| {
            Failure::usage(format!(
                "unknown --randomize '{r}' (none, cp, permute, xor, owen)"
            ))
        })?;
    }
    if let Some(j) = args.jitter {
        spec.jitter = j;
    }
    // Rebuilt always: the film size may have changed.
    loaded.set_sampler(spec)?;
    Ok(())
}

/// Runs `quasar render`.
pub fn render(args: RenderArgs) -> Result<(), Failure> {
    let mut aovs = parse_aovs(&args.aov)?;
    let outputs: Vec<PathBuf> = if args.output.is_empty() {
        let stem = args
            .scene
            .as_ref()
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "cornell-box".into());
        if args.raw.is_some() {
            vec![]
        } else {
            vec![
                PathBuf::from(format!("{stem}.png")),
                PathBuf::from(format!("{stem}.exr")),
            ]
        }
    } else {
        args.output.clone()
    };
    for o in outputs.iter().chain(args.raw.iter()) {
        check_output_extension(o)?;
    }
    if let Some(t) = args.time_limit {
        if !(t > 0.0 && t.is_finite()) {
            return Err(Failure::usage(
                "--time-limit must be a positive number of seconds",
            ));
        }
    }
    let options = LoadOptions {
        defines: args.define.clone(),
        triangles_only: args.parallelograms == Some(false),
    };
    let mut loaded = match &args.scene {
        Some(path) => load_scene_file(path, &options)?,
        None => load_cornell_box(&options)?,
    };
    let adaptive_plan = args.adaptive.plan(
        args.spp,
        loaded.sampler_spec.spp,
        args.sampler.as_deref().unwrap_or(&loaded.sampler_spec.name),
        args.time_limit,
        args.sample_range.is_some(),
    )?;
    let mut args = args;
    if let Some(plan) = &adaptive_plan {
        // The sampler is built for the adaptive render's sample indices.
        args.spp = Some(plan.sampler_spp);
    }
    apply_overrides(&mut loaded, &args)?;
    for w in &loaded.warnings {
        eprintln!("quasar: warning: {w}");
    }
    let spp = loaded.sampler_spec.spp;
    let sample_range = args.sample_range.unwrap_or((0, spp));

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
    let threads = pool.current_num_threads();

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // A second Ctrl-C ends the process at once.
        let _ = ctrlc::set_handler(move || {
            if cancel.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let interactive =
        !args.quiet && std::io::stdout().is_terminal() && std::io::stderr().is_terminal();
    let (cw, ch) = loaded.film.crop_size;
    let total = (sample_range.1 - sample_range.0) as u64 * cw as u64 * ch as u64;
    let bar = if interactive {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] [{bar:40}] {percent:>3}% ETA {eta} {msg}",
            )
            .expect("progress template")
            .progress_chars("=> "),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    } else {
        ProgressBar::hidden()
    };
    let start = std::time::Instant::now();
    let report = |p: quasar::render::Progress| {
        bar.set_length(p.samples_total);
        bar.set_position(p.samples_done);
        let secs = start.elapsed().as_secs_f64().max(1e-3);
        bar.set_message(format!(
            "{:.2} Msamples/s, {:.1} Mrays/s",
            p.samples_done as f64 / secs / 1e6,
            p.rays as f64 / secs / 1e6
        ));
    };
    let render_options = RenderOptions {
        sample_range,
        tile_size: 16,
        time_limit: args.time_limit.map(Duration::from_secs_f64),
    };
    let job = loaded.job();
    let (film, stats) = match &args.mse_reference {
        _ if adaptive_plan.is_some() => {
            let plan = adaptive_plan.as_ref().expect("adaptive plan");
            let reference = match &args.mse_reference {
                Some(path) => Some(read_reference(path, cw, ch)?),
                None => None,
            };
            crate::adaptive_cmd::run(&pool, &job, plan, &report, &cancel, reference.as_ref())?
        }
        None => pool.install(|| render_job(&job, &render_options, &report, &cancel)),
        Some(path) => {
            let reference = quasar::film::image_io::read_rgb(path)?;
            if (reference.width, reference.height) != (cw as usize, ch as usize) {
                return Err(Failure::usage(format!(
                    "{}: the reference is {}x{}, the render {cw}x{ch}",
                    path.display(),
                    reference.width,
                    reference.height
                )));
            }
            render_with_error_curve(&pool, &job, &render_options, &report, &cancel, &reference)?
        }
    };
    bar.finish_and_clear();

    if !aovs.hit.is_empty() {
        aovs.channels = pool.install(|| {
            quasar::integrator::aov::render_aovs(&job, &film, sample_range.0, &aovs.hit)
        });
    }
    write_outputs(&film, &outputs, &aovs, args.exposure)?;
    crate::adaptive_cmd::write_spp_map(&args.adaptive, &film)?;
    if let Some(raw) = &args.raw {
        write_exr(raw, &film.to_raw())?;
    }
    if !args.quiet || args.json {
        summary(
            &film,
            &stats,
            threads,
            sample_range,
            &outputs,
            args.raw.as_deref(),
            args.json,
        );
    }
    Ok(())
}

/// Reads the `--mse-reference` image, which must be `w × h`.
fn read_reference(path: &Path, w: u32, h: u32) -> Result<image_io::RgbImage, Failure> {
    let reference = image_io::read_rgb(path)?;
    if (reference.width, reference.height) != (w as usize, h as usize) {
        return Err(Failure::usage(format!(
            "{}: the reference is {}x{}, the render {w}x{h}",
            path.display(),
            reference.width,
            reference.height
        )));
    }
    Ok(reference)
}

/// Renders the sample range in chunks ending at powers of two ([a, a+1),
/// [a+1, a+2), [a+2, a+4), [a+4, a+8), …), merging each into the film (exactly: the result equals
/// one run) and printing `spp,seconds,mse,relmse` against `reference` after
/// each chunk, as the render progresses.
fn render_with_error_curve(
    pool: &rayon::ThreadPool,
    job: &quasar::render::RenderJob,
    options: &RenderOptions,
    report: &(dyn Fn(quasar::render::Progress) + Sync),
    cancel: &AtomicBool,
    reference: &image_io::RgbImage,
) -> Result<(Film, RenderStats), Failure> {
    use quasar::study::metrics::{mse, relmse};
    let (a, b) = options.sample_range;
    let mut film: Option<Film> = None;
    let mut total = RenderStats::default();
    let done = std::sync::atomic::AtomicU64::new(0);
    println!("spp,seconds,mse,relmse");
    let mut start = a;
    while start < b && !total.stopped_early {
        let end = a.saturating_add((start - a + 1).next_power_of_two()).min(b);
        let chunk = RenderOptions {
            sample_range: (start, end),
            time_limit: options.time_limit.map(|l| l.saturating_sub(total.elapsed)),
            ..options.clone()
        };
        let base = done.load(Ordering::Relaxed);
        let offset_report = |p: quasar::render::Progress| {
            report(quasar::render::Progress {
                samples_done: base + p.samples_done,
                ..p
            })
        };
        let (part, stats) = pool.install(|| render_job(job, &chunk, &offset_report, cancel));
        done.store(base + stats.samples, Ordering::Relaxed);
        match &mut film {
            None => film = Some(part),
            Some(f) => f.merge(&part)?,
        }
        total.samples += stats.samples;
        total.rays += stats.rays;
        total.vertices += stats.vertices;
        total.kernel_vertices += stats.kernel_vertices;
        total.dropped += stats.dropped;
        total.elapsed += stats.elapsed;
        total.stopped_early |= stats.stopped_early;
        let image = film.as_ref().expect("film").image();
        println!(
            "{},{:.4},{:.6e},{:.6e}",
            end - a,
            total.elapsed.as_secs_f64(),
            mse(&image, reference)?,
            relmse(&image, reference)?
        );
        start = end;
        if cancel.load(Ordering::Relaxed) {
            total.stopped_early = true;
        }
    }
    Ok((film.expect("at least one chunk"), total))
}

fn summary(
    film: &Film,
    stats: &RenderStats,
    threads: usize,
    range: (u32, u32),
    outputs: &[PathBuf],
    raw: Option<&Path>,
    json: bool,
) {
    let secs = stats.elapsed.as_secs_f64();
    let mrays = stats.rays as f64 / secs.max(1e-9) / 1e6;
    let (lo, hi) = film.sample_count_range();
    if json {
        let j = serde_json::json!({
            "width": film.width, "height": film.height,
            "sample_range": [range.0, range.1],
            "samples": stats.samples, "seconds": secs, "rays": stats.rays,
            "mrays_per_s": mrays, "threads": threads, "dropped": stats.dropped,
            "stopped_early": stats.stopped_early, "spp_min": lo, "spp_max": hi,
            "outputs": outputs.iter().map(|p| p.display().to_string()).chain(raw.map(|p| p.display().to_string())).collect::<Vec<_>>(),
        });
        println!("{j}");
        return;
    }
    if stats.stopped_early {
        eprintln!("quasar: stopped early: pixels have between {lo} and {hi} samples");
    }
    let names: Vec<String> = outputs
        .iter()
        .chain(raw.map(|p| p.to_path_buf()).as_ref())
        .map(|p| p.display().to_string())
        .collect();
    eprintln!(
        "{}x{}, {} spp, {:.2} s, {:.2} Mrays/s on {} threads, {} dropped (NaN/Inf) samples -> {}",
        film.width,
        film.height,
        if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}-{hi}")
        },
        secs,
        mrays,
        threads,
        stats.dropped,
        names.join(", ")
    );
}

/// Runs `quasar merge`.
pub fn merge(args: MergeArgs) -> Result<(), Failure> {
    let aovs = parse_aovs(&args.aov)?;
    if !aovs.hit.is_empty() {
        return Err(Failure::usage(
            "merge writes only the variance and spp AOVs (albedo, normal, depth need the scene: render them)",
        ));
    }
    for o in &args.output {
        check_output_extension(o)?;
    }
    let mut film: Option<Film> = None;
    for part in &args.parts {
        let img = image_io::read_exr(part)?;
        let f = Film::from_raw(&img, part)?;
        match &mut film {
            None => film = Some(f),
            Some(acc) => acc.merge(&f).map_err(|_| {
                Failure::usage(format!(
                    "{}: {}x{} does not match the first part's {}x{}",
                    part.display(),
                    f.width,
                    f.height,
                    acc.width,
                    acc.height
                ))
            })?,
        }
    }
    let film = film.expect("at least one part");
    let (raw_outs, outs): (Vec<PathBuf>, Vec<PathBuf>) = args
        .output
        .iter()
        .cloned()
        .partition(|p| p.to_string_lossy().ends_with(".raw.exr"));
    write_outputs(&film, &outs, &aovs, args.exposure)?;
    for r in raw_outs {
        write_exr(&r, &film.to_raw())?;
    }
    let (lo, hi) = film.sample_count_range();
    eprintln!(
        "merged {} parts: {}x{}, {} spp",
        args.parts.len(),
        film.width,
        film.height,
        if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}-{hi}")
        }
    );
    Ok(())
}

/// `on` or `off`.
fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("expected on or off, not {s:?}")),
    }
}
