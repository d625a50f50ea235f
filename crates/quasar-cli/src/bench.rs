//! `quasar bench`: ray-casting throughput on a mesh (`bench rays`) and the
//! speed of the full path tracer on a scene (`bench render`).
//!
//! `bench rays` builds the scene's BVH over one mesh (or over all the
//! triangles of a Mitsuba scene, `--mesh scene.xml`: the rooms path tracing
//! spends its rays in) and times three ray batches, single-threaded and on
//! every thread of the pool:
//!
//! - *primary*: coherent camera rays, 1024×1024 in 8×8 tiles, from a
//!   pinhole outside the mesh's bounding sphere looking at its centre;
//! - *incoherent*: origins uniform in the mesh's bounds, directions uniform
//!   on the sphere, unbounded (closest hit);
//! - *shadow*: from a uniform point of the bounds to another one, `t_max`
//!   their distance (any hit, `Scene::occluded`);
//! - *bounce*: the rays a diffuse path tracer traces after the camera's:
//!   from each primary hit, up to three bounces in cosine-weighted
//!   directions about the facing normal, origins offset off the surface as
//!   the renderer spawns them (`spawn_ray`), issued bounce by bounce over
//!   each 8×8 tile of primary rays as the wavefront does (closest hit).
//!
//! Batches can be written (`--dump-rays FILE`: the incoherent batch in
//! FILE, the others in FILE.primary, FILE.shadow and FILE.bounce) and read back
//! (`--rays FILE`), as raw little-endian float32 records `ox oy oz dx dy
//! dz tmin tmax` (32 bytes a ray, unit directions), and the triangles as
//! float32 `x y z` of three vertices each (`--dump-triangles FILE`), so
//! that another library (`benchmarks/embree_bench.c`) traces exactly the
//! same rays over exactly the same triangles.

use crate::Failure;
use clap::{Args, Subcommand};
use glam::{Vec2, Vec3};
use quasar::geometry::bvh_wide::BvhWidth;
use quasar::geometry::frame::Frame;
use quasar::geometry::ray::spawn_ray;
use quasar::geometry::shape::TriangleMesh;
use quasar::geometry::{Ray, Shape, ShapeGeometry};
use quasar::load::mesh::{load_obj, load_ply, MeshData};
use quasar::load::{load_scene_file, LoadOptions};
use quasar::render::{render, RenderOptions, RenderStats};
use quasar::sampling::pcg32::Pcg32;
use quasar::sampling::warp::{square_to_cosine_hemisphere, square_to_uniform_sphere};
use quasar::scene::Scene;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Arguments of `quasar bench`.
#[derive(Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchCommand,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Build time and Mrays/s of the BVH over a mesh.
    Rays(RaysArgs),
    /// Samples/s and Mrays/s of the path tracer on a scene.
    Render(RenderBenchArgs),
}

/// Arguments of `quasar bench rays`.
#[derive(Args)]
struct RaysArgs {
    /// The mesh (.obj or .ply), or a Mitsuba scene (.xml), whose triangle
    /// meshes are traced as one (analytic shapes are left out).
    #[arg(long)]
    mesh: PathBuf,
    /// Split every triangle into four this many times (midpoint
    /// subdivision), to get a bigger mesh of the same shape.
    #[arg(long, default_value_t = 0)]
    subdivide: u32,
    /// Rays per batch.
    #[arg(long, default_value_t = 1 << 20)]
    count: usize,
    /// Timed passes over each batch (the fastest counts).
    #[arg(long, default_value_t = 3)]
    repeat: u32,
    /// Threads of the multi-threaded runs (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the random batches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the batches: incoherent to FILE, primary to FILE.primary,
    /// shadow to FILE.shadow, bounce to FILE.bounce.
    #[arg(long, value_name = "FILE")]
    dump_rays: Option<PathBuf>,
    /// Read the batches written by --dump-rays instead of generating them
    /// (FILE.primary, FILE.shadow and FILE.bounce when present).
    #[arg(long, value_name = "FILE")]
    rays: Option<PathBuf>,
    /// Write the triangles (9 float32 a triangle, in the mesh's order).
    #[arg(long, value_name = "FILE")]
    dump_triangles: Option<PathBuf>,
    /// BVH node layout: 4 (SSE2), 8 (AVX2, where the CPU has it) or auto
    /// (the fastest this CPU runs, as scenes use).
    #[arg(long, default_value = "auto", value_parser = ["auto", "4", "8"])]
    bvh_width: String,
    /// Pairs of triangles that form a parallelogram (a scene's rectangles
    /// and cube faces): on (default, as scenes use: one planar primitive)
    /// or off (two triangles, as the Embree harness traces them).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    parallelograms: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `quasar bench render`.
#[derive(Args)]
struct RenderBenchArgs {
    /// The Mitsuba 3 scene file.
    scene: PathBuf,
    /// Samples per pixel (default: the scene's).
    #[arg(long)]
    spp: Option<u32>,
    /// Threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also render on one thread and report the speed-up.
    #[arg(long)]
    scaling: bool,
    /// Render this many times (with `--scaling`, alternating the N-thread
    /// and 1-thread renders) and report the best time of each: a short
    /// stall of the machine then costs one round, not the figure.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    rounds: u32,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `quasar bench`.
pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    match args.what {
        BenchCommand::Rays(a) => bench_rays(a),
        BenchCommand::Render(a) => bench_render(a),
    }
}

/// The triangles of `path`: a mesh file, or every triangle mesh of a
/// Mitsuba scene (with the number of analytic shapes left out).
fn load_mesh(path: &Path) -> Result<(MeshData, usize), Failure> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => Ok((load_obj(path)?, 0)),
        "ply" => Ok((load_ply(path)?, 0)),
        "xml" => {
            let loaded = load_scene_file(path, &LoadOptions::default())?;
            Ok(scene_triangles(&loaded.scene.shapes))
        }
        _ => Err(Failure::usage(format!(
            "{}: a mesh must be .obj, .ply or a scene .xml",
            path.display()
        ))),
    }
}

/// The triangles of every mesh among `shapes`, in world space, as one
/// mesh; and how many analytic shapes (spheres, disks) were left out,
/// since the peer harness traces triangles only.
fn scene_triangles(shapes: &[Shape]) -> (MeshData, usize) {
    let mut data = MeshData {
        positions: vec![],
        normals: None,
        uvs: None,
        indices: vec![],
    };
    let mut skipped = 0;
    for shape in shapes {
        match &shape.geometry {
            ShapeGeometry::Mesh(m) => {
                let base = data.positions.len() as u32;
                data.positions.extend_from_slice(&m.positions);
                data.indices
                    .extend(m.indices.iter().map(|t| t.map(|i| base + i)));
            }
            _ => skipped += 1,
        }
    }
    (data, skipped)
}

/// Splits each triangle into four at its edge midpoints (vertices on
/// shared edges are duplicated: the geometry is what matters here).
fn subdivide(positions: &[Vec3], indices: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::with_capacity(indices.len() * 6);
    let mut ix = Vec::with_capacity(indices.len() * 4);
    for &[a, b, c] in indices {
        let (a, b, c) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        let base = p.len() as u32;
        p.extend_from_slice(&[a, b, c, 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)]);
        let [a, b, c, ab, bc, ca] = std::array::from_fn(|i| base + i as u32);
        ix.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    (p, ix)
}

fn mesh_scene(mesh: TriangleMesh, width: BvhWidth, parallelograms: bool) -> Scene {
    let shape = Shape {
        geometry: ShapeGeometry::Mesh(mesh),
        flip_normals: false,
        bsdf: 0,
        light: None,
        name: "mesh".into(),
    };
    Scene::with_accel(vec![shape], vec![], vec![], width, parallelograms)
}

/// Coherent rays from a pinhole looking at the bounds' centre, in 8×8
/// tiles of a 1024-wide image.
fn primary_rays(scene: &Scene, count: usize) -> Vec<Ray> {
    let b = scene.bounds();
    let center = b.center();
    let radius = 0.5 * b.extent().length();
    let eye = center + Vec3::new(0.35, 0.45, 1.0).normalize() * 2.5 * radius;
    let fwd = (center - eye).normalize();
    let right = fwd.cross(Vec3::Y).normalize();
    let up = right.cross(fwd);
    let w = 1024usize;
    let h = count.div_ceil(w).max(1);
    let tan = radius / (2.5 * radius) * 1.1;
    let mut rays = Vec::with_capacity(w * h);
    for ty in (0..h).step_by(8) {
        for tx in (0..w).step_by(8) {
            for y in ty..(ty + 8).min(h) {
                for x in tx..tx + 8 {
                    let u = ((x as f32 + 0.5) / w as f32 * 2.0 - 1.0) * tan;
                    let v = (1.0 - (y as f32 + 0.5) / h as f32 * 2.0) * tan * h as f32 / w as f32;
                    let d = (fwd + u * right + v * up).normalize();
                    rays.push(Ray::new(eye, d));
                }
            }
        }
    }
    rays.truncate(count);
    rays
}

fn random_point(rng: &mut Pcg32, b: &quasar::geometry::Aabb) -> Vec3 {
    b.min + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * b.extent()
}

fn incoherent_rays(scene: &Scene, count: usize, seed: u64) -> Vec<Ray> {
    let b = scene.bounds();
    let mut rng = Pcg32::new(seed, 1);
    (0..count)
        .map(|_| {
            let o = random_point(&mut rng, &b);
            let d = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            Ray::new(o, d)
        })
        .collect()
}

fn shadow_rays(scene: &Scene, count: usize, seed: u64) -> Vec<Ray> {
    let b = scene.bounds();
    let mut rng = Pcg32::new(seed, 2);
    let mut rays = Vec::with_capacity(count);
    while rays.len() < count {
        let o = random_point(&mut rng, &b);
        let to = random_point(&mut rng, &b) - o;
        let len = to.length();
        if len > 0.0 {
            rays.push(Ray {
                o,
                d: to / len,
                t_max: len,
            });
        }
    }
    rays
}

/// Up to `count` diffuse bounce rays from the hits of `primary` (in its
/// 8×8 tiles): per tile, every path's first bounce, then the second of
/// those that hit, then the third; the tiles are cycled, with fresh
/// directions, until there are `count`.
fn bounce_rays(scene: &Scene, primary: &[Ray], count: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Pcg32::new(seed, 3);
    let mut rays = Vec::with_capacity(count);
    let mut front: Vec<Ray> = Vec::with_capacity(64);
    'cycle: loop {
        let before = rays.len();
        for tile in primary.chunks(64) {
            front.clear();
            front.extend_from_slice(tile);
            for _ in 0..3 {
                let mut next = Vec::with_capacity(front.len());
                for r in &front {
                    let Some(its) = scene.intersect(r) else {
                        continue;
                    };
                    let n = its.hit.n;
                    let n = if n.dot(r.d) > 0.0 { -n } else { n };
                    let u = Vec2::new(rng.next_f32(), rng.next_f32());
                    let d = Frame::from_normal(n).to_world(square_to_cosine_hemisphere(u));
                    next.push(spawn_ray(its.hit.p, n, d.normalize()));
                }
                for r in &next {
                    if rays.len() == count {
                        break 'cycle;
                    }
                    rays.push(*r);
                }
                front = next;
            }
        }
        if rays.len() == before {
            // No primary ray hits: no bounces to make.
            break;
        }
    }
    rays
}

fn write_rays(path: &Path, rays: &[Ray]) -> Result<(), Failure> {
    let mut bytes = Vec::with_capacity(rays.len() * 32);
    for r in rays {
        for x in [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z, 0.0, r.t_max] {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    write_bytes(path, &bytes)
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    quasar::film::image_io::atomic_write(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| quasar::Error::io(tmp, e))
    })?;
    Ok(())
}

fn read_rays(path: &Path) -> Result<Vec<Ray>, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| Failure::usage(format!("{}: cannot read: {e}", path.display())))?;
    if bytes.len() % 32 != 0 {
        return Err(Failure::usage(format!(
            "{}: {} bytes is not a whole number of 32-byte ray records",
            path.display(),
            bytes.len()
        )));
    }
    let mut rays = Vec::with_capacity(bytes.len() / 32);
    for (i, rec) in bytes.chunks_exact(32).enumerate() {
        let f: [f32; 8] =
            std::array::from_fn(|k| f32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().unwrap()));
        if f.iter().any(|x| x.is_nan()) || f[6] != 0.0 || f[7] <= 0.0 {
            return Err(Failure::usage(format!(
                "{}: ray {i}: NaN, tmin other than 0, or tmax not positive",
                path.display()
            )));
        }
        rays.push(Ray {
            o: Vec3::new(f[0], f[1], f[2]),
            d: Vec3::new(f[3], f[4], f[5]),
            t_max: f[7],
        });
    }
    Ok(rays)
}

fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Best-of-`repeat` throughput (Mrays/s) of `query` over `rays`, and how
/// many rays it answered true for.
fn time_batch(
    rays: &[Ray],
    repeat: u32,
    pool: Option<&rayon::ThreadPool>,
    query: &(dyn Fn(&Ray) -> bool + Sync),
) -> (f64, u64) {
    let mut best = f64::INFINITY;
    let mut hits = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        hits = match pool {
            None => rays.iter().filter(|r| query(r)).count() as u64,
            Some(pool) => pool.install(|| {
                rays.par_chunks(1024)
                    .map(|c| c.iter().filter(|r| query(r)).count() as u64)
                    .sum()
            }),
        };
        best = best.min(start.elapsed().as_secs_f64());
    }
    (rays.len() as f64 / best / 1e6, hits)
}

fn bench_rays(args: RaysArgs) -> Result<(), Failure> {
    let width = match args.bvh_width.as_str() {
        "4" => BvhWidth::Four,
        "8" => BvhWidth::Eight,
        _ => BvhWidth::fastest(),
    };
    if !width.is_available() {
        return Err(Failure::usage(
            "--bvh-width 8 needs a CPU with AVX2 and FMA",
        ));
    }
    let (data, skipped) = load_mesh(&args.mesh)?;
    let (mut positions, mut indices) = (data.positions, data.indices);
    for _ in 0..args.subdivide {
        (positions, indices) = subdivide(&positions, &indices);
    }
    if let Some(path) = &args.dump_triangles {
        let mut bytes = Vec::with_capacity(indices.len() * 36);
        for &[a, b, c] in &indices {
            for v in [a, b, c] {
                for x in positions[v as usize].to_array() {
                    bytes.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
        write_bytes(path, &bytes)?;
    }
    let mesh = TriangleMesh::new(positions, None, None, indices);
    // Build a few times; the fastest counts (the first run warms caches
    // and starts the thread pool).
    let mut build_ms = f64::INFINITY;
    let mut scene = None;
    for _ in 0..3 {
        let m = mesh.clone();
        let start = Instant::now();
        let s = mesh_scene(m, width, args.parallelograms == "on");
        build_ms = build_ms.min(start.elapsed().as_secs_f64() * 1e3);
        scene = Some(s);
    }
    let scene = scene.expect("built");
    // Triangles, not BVH primitives (a parallelogram is two).
    let triangles = if scene.primitive_count() == 0 {
        0
    } else {
        mesh.indices.len()
    };
    if triangles == 0 {
        return Err(Failure::usage(format!(
            "{}: no triangles",
            args.mesh.display()
        )));
    }
    let (incoherent, primary, shadow, bounce) = match &args.rays {
        Some(path) => {
            let inc = read_rays(path)?;
            let opt = |suffix: &str| -> Result<Vec<Ray>, Failure> {
                let p = with_suffix(path, suffix);
                if p.exists() {
                    read_rays(&p)
                } else {
                    Ok(vec![])
                }
            };
            (inc, opt(".primary")?, opt(".shadow")?, opt(".bounce")?)
        }
        None => {
            let primary = primary_rays(&scene, args.count);
            let bounce = bounce_rays(&scene, &primary, args.count, args.seed);
            (
                incoherent_rays(&scene, args.count, args.seed),
                primary,
                shadow_rays(&scene, args.count, args.seed),
                bounce,
            )
        }
    };
    if let Some(path) = &args.dump_rays {
        write_rays(path, &incoherent)?;
        write_rays(&with_suffix(path, ".primary"), &primary)?;
        write_rays(&with_suffix(path, ".shadow"), &shadow)?;
        write_rays(&with_suffix(path, ".bounce"), &bounce)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
    let threads = pool.current_num_threads();
    let closest = |r: &Ray| scene.closest_hit(r).is_some();
    let any = |r: &Ray| scene.occluded(r);
    let mut figures = Vec::new();
    for (name, rays, query) in [
        (
            "primary",
            &primary,
            &closest as &(dyn Fn(&Ray) -> bool + Sync),
        ),
        ("incoherent", &incoherent, &closest),
        ("shadow", &shadow, &any),
        ("bounce", &bounce, &closest),
    ] {
        if rays.is_empty() {
            continue;
        }
        let (one, hits) = time_batch(rays, args.repeat, None, query);
        let (many, _) = time_batch(rays, args.repeat, Some(&pool), query);
        figures.push((name, many, one, hits, rays.len()));
    }
    let mem = scene.accel_memory();
    let per_tri = mem.total() as f64 / triangles as f64;
    if args.json {
        let mut mrays = serde_json::Map::new();
        let mut hits = serde_json::Map::new();
        for &(name, many, one, h, n) in &figures {
            mrays.insert(name.into(), many.into());
            mrays.insert(format!("{name}_1t"), one.into());
            hits.insert(name.into(), serde_json::json!({"rays": n, "hits": h}));
        }
        let out = serde_json::json!({
            "mesh": args.mesh.display().to_string(),
            "triangles": triangles,
            "analytic_shapes_skipped": skipped,
            "build_ms": build_ms,
            "threads": threads,
            "bvh_width": if scene.bvh_width() == BvhWidth::Eight { 8 } else { 4 },
            "bvh_nodes": scene.bvh().node_count(),
            "bvh_mean_fill": scene.bvh().mean_fill(),
            "mrays_per_s": mrays,
            "hits": hits,
            "memory": {
                "bytes_per_triangle": per_tri,
                "nodes": mem.nodes,
                "triangles": mem.triangles,
                "indices": mem.indices,
            },
        });
        println!("{}", serde_json::to_string_pretty(&out).expect("json"));
    } else {
        println!(
            "{}: {triangles} triangles, {}-wide BVH build {build_ms:.1} ms, {per_tri:.1} bytes/triangle, {} nodes of {:.2} children",
            args.mesh.display(),
            if scene.bvh_width() == BvhWidth::Eight { 8 } else { 4 },
            scene.bvh().node_count(),
            scene.bvh().mean_fill(),
        );
        if skipped > 0 {
            println!("({skipped} analytic shapes of the scene left out: triangles only)");
        }
        println!("batch        rays     hit%   Mrays/s 1 thread   Mrays/s {threads} threads");
        for &(name, many, one, h, n) in &figures {
            println!(
                "{name:<10} {n:>8} {:>7.1} {one:>18.2} {many:>18.2}",
                100.0 * h as f64 / n as f64
            );
        }
    }
    Ok(())
}

fn bench_render(args: RenderBenchArgs) -> Result<(), Failure> {
    let start = Instant::now();
    let mut loaded = load_scene_file(&args.scene, &LoadOptions::default())?;
    let load_s = start.elapsed().as_secs_f64();
    if let Some(spp) = args.spp {
        if spp == 0 {
            return Err(Failure::usage("--spp must be at least 1"));
        }
        let mut spec = loaded.sampler_spec.clone();
        spec.spp = spp;
        loaded.set_sampler(spec)?;
    }
    let spp = loaded.sampler_spec.spp;
    let options = RenderOptions {
        sample_range: (0, spp),
        tile_size: 16,
        time_limit: None,
    };
    let cancel = AtomicBool::new(false);
    let job = loaded.job();
    let run = |threads: usize| -> Result<(f64, RenderStats, usize), Failure> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Failure::usage(format!("cannot start threads: {e}")))?;
        let n = pool.current_num_threads();
        let (_, stats) = pool.install(|| render(&job, &options, &|_| {}, &cancel));
        Ok((stats.elapsed.as_secs_f64(), stats, n))
    };
    // Best of the rounds, the N-thread and 1-thread renders alternating so
    // that both see the same drift of the machine's load.
    let (mut secs, stats, threads) = run(args.threads.unwrap_or(0))?;
    let (samples, rays) = (stats.samples, stats.rays);
    // The share of the path vertices the wavefront's eight-lane kernel shaded.
    let kernel_share = stats.kernel_vertices as f64 / stats.vertices.max(1) as f64;
    let mut times = vec![secs];
    let mut times_1t = Vec::new();
    for round in 0..args.rounds {
        if round > 0 {
            let t = run(args.threads.unwrap_or(0))?.0;
            times.push(t);
            secs = secs.min(t);
        }
        if args.scaling && threads > 1 {
            times_1t.push(run(1)?.0);
        }
    }
    let single = times_1t.iter().copied().reduce(f64::min);
    let (w, h) = loaded.film.crop_size;
    if args.json {
        let mut out = serde_json::json!({
            "scene": args.scene.display().to_string(),
            "resolution": [w, h],
            "spp": spp,
            "threads": threads,
            "load_s": load_s,
            "render_s": secs,
            "msamples_per_s": samples as f64 / secs / 1e6,
            "mrays_per_s": rays as f64 / secs / 1e6,
            "rays": rays,
            "vertices": stats.vertices,
            "kernel_vertices": stats.kernel_vertices,
        });
        if let Some(s1) = single {
            out["render_1t_s"] = s1.into();
            out["speedup"] = (s1 / secs).into();
        }
        if args.rounds > 1 {
            out["rounds"] = args.rounds.into();
            out["render_s_rounds"] = times.clone().into();
            if !times_1t.is_empty() {
                out["render_1t_s_rounds"] = times_1t.clone().into();
            }
        }
        println!("{}", serde_json::to_string_pretty(&out).expect("json"));
    } else {
        println!(
            "{}: {w}x{h}, {spp} spp, {threads} threads: load {load_s:.2} s, render {secs:.3} s, {:.3} Msamples/s, {:.2} Mrays/s",
            args.scene.display(),
            samples as f64 / secs / 1e6,
            rays as f64 / secs / 1e6
        );
        println!(
            "{} path vertices, {:.1} % shaded by the eight-lane kernel",
            stats.vertices,
            100.0 * kernel_share
        );
        if let Some(s1) = single {
            println!("1 thread: {s1:.3} s, speed-up {:.2}x", s1 / secs);
        }
        if args.rounds > 1 {
            let list = |v: &[f64]| {
                v.iter()
                    .map(|t| format!("{t:.3}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            print!(
                "best of {} rounds; {threads} threads: {} s",
                args.rounds,
                list(&times)
            );
            if !times_1t.is_empty() {
                print!("; 1 thread: {} s", list(&times_1t));
            }
            println!();
        }
    }
    Ok(())
}
