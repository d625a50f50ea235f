//! Tests of the `envmap`, `spot` and `directional` lights: the envmap's
//! radiance against values measured with Mitsuba 3.9.1, its sampling
//! against its density (chi-square) and its density against its luminance,
//! `pdf_li` against `sample_li`; spot and directional irradiance against
//! their closed forms; rendered irradiance through the loader; and bad input.

use glam::{Affine3A, Vec2, Vec3};
use quasar::film::image_io::{write_hdr, write_rgb, RgbImage};
use quasar::load::{load_scene_str, LoadOptions};
use quasar::sampling::pcg32::Pcg32;
use quasar::scene::light::{
    luminance, DirectionalLight, EnvironmentMap, Light, LightContext, SpotLight, NORMAL_TABLES,
    NO_TABLE,
};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;
use std::path::PathBuf;

fn ctx() -> LightContext<'static> {
    LightContext {
        shapes: &[],
        scene_center: Vec3::ZERO,
        scene_radius: 1.0,
        complete_light_pdfs: false,
    }
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quasar-lights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The 8×4 test image of the Mitsuba measurements: texel (x, y) = (x + 1,
/// y + 1, (x y mod 3) + ½).
fn probe_texels() -> Vec<[f32; 3]> {
    let mut t = Vec::new();
    for y in 0..4 {
        for x in 0..8 {
            t.push([(x + 1) as f32, (y + 1) as f32, ((x * y) % 3) as f32 + 0.5]);
        }
    }
    t
}

/// `mitsuba.load_dict({'type': 'envmap', 'filename': <the probe image as
/// EXR>, 'scale': 2})`, `eval()` of a surface interaction with `wi = -d`:
/// (d, radiance). Mitsuba 3.9.1, scalar_rgb.
const MITSUBA_ENVMAP_IDENTITY: &[([f32; 3], [f32; 3])] = &[
    ([0.0, 0.0, -1.0], [9.0, 5.0, 2.5]),
    ([1.0, 0.0, 0.0], [5.0, 5.0, 4.0]),
    ([0.0, 1.0, 0.0], [9.0, 2.0, 1.0]),
    ([0.0, -1.0, 0.0], [9.0, 8.0, 1.0]),
    (
        [0.30304575, 0.5050763, 0.80812204],
        [8.086399, 3.988786, 1.085915],
    ),
    (
        [-0.9370426, -0.31234753, 0.15617377],
        [12.57945, 5.606692, 2.699903],
    ),
    (
        [0.010049363, 0.99488693, -0.10049363],
        [7.223371, 2.193216, 1.072088],
    ),
    (
        [-0.7035265, 0.10050378, -0.7035265],
        [15.0, 4.807727, 2.403862],
    ),
];

/// The same with `to_world = ScalarTransform4f().rotate([0,1,0], 90)
/// .rotate([1,0,0], 30)`, i.e. in XML `<rotate x="1" angle="30"/><rotate
/// y="1" angle="90"/>`.
const MITSUBA_ENVMAP_ROTATED: &[([f32; 3], [f32; 3])] = &[
    ([0.0, 0.0, -1.0], [5.0, 5.0, 4.0]),
    ([1.0, 0.0, 0.0], [9.0, 4.0, 2.0]),
    ([0.0, 1.0, 0.0], [9.0, 3.0, 1.5]),
    ([0.0, -1.0, 0.0], [9.0, 7.0, 2.0]),
    (
        [0.30304575, 0.5050763, 0.80812204],
        [12.96878, 3.797292, 2.853399],
    ),
    (
        [-0.9370426, -0.31234753, 0.15617377],
        [13.17024, 6.588273, 3.252763],
    ),
    (
        [0.010049363, 0.99488693, -0.10049363],
        [5.385173, 2.997719, 1.241247],
    ),
    (
        [-0.7035265, 0.10050378, -0.7035265],
        [3.082178, 5.511686, 2.900135],
    ),
];

fn envmap_scene(filename: &str, extra: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
        <emitter type="envmap"><string name="filename" value="{filename}"/>
        <float name="scale" value="2"/>{extra}</emitter></scene>"#
    )
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol * b.abs().max_element().max(1.0)
}

#[test]
fn envmap_radiance_matches_mitsuba() {
    let exr = tmp("probe.exr");
    let image = RgbImage {
        width: 8,
        height: 4,
        pixels: probe_texels(),
    };
    write_rgb(&exr, &image, 0.0).unwrap();
    for (extra, table) in [
        ("", MITSUBA_ENVMAP_IDENTITY),
        (
            r#"<transform name="to_world"><rotate x="1" angle="30"/><rotate y="1" angle="90"/></transform>"#,
            MITSUBA_ENVMAP_ROTATED,
        ),
    ] {
        let xml = envmap_scene(exr.to_str().unwrap(), extra);
        let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
        let light = &loaded.scene.lights[0];
        assert!(light.is_infinite() && !light.is_delta());
        for &(d, want) in table {
            let got = light.environment(Vec3::from(d));
            assert!(
                close(got, Vec3::from(want), 2e-5),
                "d = {d:?}: {got} against Mitsuba's {want:?}"
            );
        }
    }
}

#[test]
fn envmap_reads_hdr_files() {
    // An RGBE file of values exactly representable with 8-bit mantissas.
    let pixels: Vec<[f32; 3]> = (0..24)
        .map(|i| [i as f32 + 1.0, 0.5 * (i % 5) as f32, 0.25])
        .collect();
    let hdr = tmp("probe.hdr");
    write_hdr(
        &hdr,
        &RgbImage {
            width: 6,
            height: 4,
            pixels: pixels.clone(),
        },
    )
    .unwrap();
    let back = quasar::film::image_io::read_hdr(&hdr).unwrap();
    assert_eq!((back.width, back.height), (6, 4));
    for (a, b) in back.pixels.iter().zip(&pixels) {
        for c in 0..3 {
            // 8-bit mantissas: within 1/128 of the largest channel.
            assert!(
                (a[c] - b[c]).abs() <= b[0].max(b[1]).max(b[2]) / 128.0,
                "{a:?} vs {b:?}"
            );
        }
    }
    let xml = envmap_scene(hdr.to_str().unwrap(), "");
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    // The top row (+y pole) is the image's first row, times scale 2.
    let top = loaded.scene.lights[0].environment(Vec3::Y);
    let want = 2.0 * 0.5 * (Vec3::from(back.pixels[2]) + Vec3::from(back.pixels[3]));
    assert!(close(top, want, 1e-5), "{top} vs {want}");
}

/// A test environment of high dynamic range: a sky gradient, a hot spot, a
/// black band, 24 × 12 texels.
fn hdr_envmap(to_world: Affine3A) -> EnvironmentMap {
    hdr_envmap_sized(1, to_world)
}

/// [`hdr_envmap`] at `k` times the resolution (each texel a `k × k`
/// square of them).
fn hdr_envmap_sized(k: usize, to_world: Affine3A) -> EnvironmentMap {
    let (w, h) = (24 * k, 12 * k);
    let mut t = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (xs, ys) = (x / k, y / k);
            let mut c = [0.2 + 0.05 * ys as f32, 0.3, 0.5 - 0.03 * ys as f32];
            if (xs, ys) == (5, 3) || (xs, ys) == (6, 3) {
                c = [40.0, 30.0, 20.0];
            }
            if ys == 8 {
                c = [0.0; 3];
            }
            t.push(c);
        }
    }
    EnvironmentMap::new(w, h, t, 1.5, to_world)
}

/// Local lat-long (φ, z = cos θ) of a world direction under `to_world`.
fn local(to_world: &Affine3A, d: Vec3) -> (f64, f64) {
    let v = to_world
        .inverse()
        .transform_vector3(d)
        .normalize()
        .as_dvec3();
    let phi = v.x.atan2(-v.z).rem_euclid(2.0 * PI);
    (phi, v.y.clamp(-1.0, 1.0))
}

fn from_local(to_world: &Affine3A, phi: f64, z: f64) -> Vec3 {
    let s = (1.0 - z * z).max(0.0).sqrt();
    let v = glam::DVec3::new(phi.sin() * s, z, -phi.cos() * s).as_vec3();
    to_world.transform_vector3(v).normalize()
}

#[test]
fn envmap_sampling_matches_its_pdf_chi2() {
    let to_world = Affine3A::from_rotation_x(0.4) * Affine3A::from_rotation_y(1.1);
    let env = hdr_envmap(to_world);
    assert!(env.is_compensated());
    // The compensated density (MIS compensation, the default) and the
    // full one (for integrators without BSDF samples).
    for complete in [false, true] {
        envmap_chi2(&env, &to_world, complete, NO_TABLE);
    }
}

/// The tables of planes and of cells of normals sample as their densities
/// say, and those densities integrate to 1 (the map's own density times
/// a ratio per block, `scene/light/normal_tables.rs`).
#[test]
fn envmap_tables_sample_as_their_pdfs_chi2() {
    use quasar::scene::light::normal_tables::octahedral_cell;
    let to_world = Affine3A::from_rotation_x(0.4) * Affine3A::from_rotation_y(1.1);
    let mut env = hdr_envmap(to_world);
    let tilted = Vec3::new(0.3, 0.8, -0.52).normalize();
    let plane = env.add_plane(tilted).expect("light above the plane");
    assert_eq!(env.plane_count(), 1);
    let grid = env.block_grid();
    assert!(env.add_normal_tables(grid));
    envmap_chi2(&env, &to_world, false, plane as u16);
    for n in [Vec3::Y, tilted, Vec3::new(-0.2, 0.5, 0.84).normalize()] {
        let k = NORMAL_TABLES + octahedral_cell(n) as u16;
        envmap_chi2(&env, &to_world, false, k);
    }
    let c = ctx();
    // A cell whose normal sees none of the compensated luminance (the hot
    // spot and the sky above the map's mean) samples nothing, and its
    // density is zero everywhere: BSDF sampling takes all.
    let dark = NORMAL_TABLES + octahedral_cell(Vec3::new(-0.6, -0.7, 0.4).normalize()) as u16;
    let t = env.for_context(&c).table(dark);
    let mut rng = Pcg32::new(3, 5);
    for _ in 0..100 {
        let u = Vec2::new(rng.next_f32(), rng.next_f32());
        assert!(t.sample_li(&c, Vec3::ZERO, u).is_none());
        let d = from_local(
            &to_world,
            2.0 * PI * rng.next_f32() as f64,
            1.0 - 2.0 * rng.next_f32() as f64,
        );
        assert_eq!(t.eval_pdf(d).1, 0.0);
    }
    // A map of 96 × 48 texels: blocks of 3 × 3 patches, chosen by the
    // table and then sampled within by the map's weights.
    let mut big = hdr_envmap_sized(4, to_world);
    let grid = big.block_grid();
    assert!(big.add_normal_tables(grid));
    for n in [Vec3::Y, tilted] {
        let k = NORMAL_TABLES + octahedral_cell(n) as u16;
        envmap_chi2(&big, &to_world, false, k);
    }
    // Directions far below a plane's horizon have no density.
    let t = env.for_context(&c).table(plane as u16);
    assert_eq!(t.eval_pdf(-tilted).1, 0.0);
    // Where the map alone (or no table) is asked for, its own density.
    for d in [Vec3::X, -tilted] {
        let own = env.pdf_li(&c, Vec3::ZERO, d, Vec3::ZERO);
        assert_eq!(env.for_context(&c).table(NO_TABLE).eval_pdf(d).1, own);
    }
}

fn envmap_chi2(env: &EnvironmentMap, to_world: &Affine3A, complete: bool, table: u16) {
    let to_world = *to_world;
    let c = LightContext {
        complete_light_pdfs: complete,
        ..ctx()
    };
    let tab = env.for_context(&c).table(table);
    // Bins equal in (φ, cos θ): equal solid angle.
    let (nphi, nz) = (48usize, 24usize);
    let n = 400_000usize;
    let mut observed = vec![0u64; nphi * nz];
    let mut rng = Pcg32::new(7, 3);
    let mut edge_misses = 0usize;
    for _ in 0..n {
        let u = Vec2::new(rng.next_f32(), rng.next_f32());
        let Some(s) = tab.sample_li(&c, Vec3::ZERO, u) else {
            // A table samples nothing only where its density is zero
            // everywhere, which the tested ones are not.
            panic!("table {table}: no sample for {u}");
        };
        assert!(s.pdf > 0.0 && s.pdf.is_finite() && !s.delta && s.infinite);
        // The sample's pdf is what pdf_li says, its radiance what the
        // environment says (up to the rounding of the direction, which
        // acos amplifies near the poles: see tests/envmap_bits.rs). The
        // compensated density falls to 0 inside patches, so it varies more
        // across one than the full density: its error is bounded relative
        // to the uniform density where it is below it.
        let p = tab.eval_pdf(s.wi).1;
        let bound = if complete {
            1e-4 * p
        } else {
            5e-4 * p.max(0.25 / std::f32::consts::PI)
        };
        if (p - s.pdf).abs() > bound {
            // A table's density ratio steps from block to block, so a
            // direction on a block's edge, rounded across it, may read the
            // neighbour's: a few samples in 10⁵ (a wrong ratio would be
            // off on most).
            edge_misses += 1;
            eprintln!("table {table}: pdf_li {p} vs sample {}", s.pdf);
            assert!(
                table >= NORMAL_TABLES && table != NO_TABLE,
                "pdf_li {p} vs sample {}",
                s.pdf
            );
        }
        let l = env.environment(s.wi);
        assert!(
            (s.radiance - l).abs().max_element() <= 2e-3 * l.max_element(),
            "radiance {} vs environment {l}",
            s.radiance
        );
        let (phi, z) = local(&to_world, s.wi);
        let i = ((phi / (2.0 * PI) * nphi as f64) as usize).min(nphi - 1);
        let j = (((1.0 - z) / 2.0 * nz as f64) as usize).min(nz - 1);
        observed[j * nphi + i] += 1;
    }
    assert!(
        edge_misses * 20_000 <= n,
        "table {table}: {edge_misses} of {n} samples' pdfs differ from pdf_li"
    );
    // Expected: the claimed density integrated exactly over each bin. On
    // each bilinear patch (columns between texel centres, rows between
    // texel rows) the density is bilinear in (φ, cos θ), so its integral
    // over the rectangle a bin and a patch share is the density at the
    // rectangle's centre times its area.
    let (w, h) = env.resolution();
    let mut expected = vec![0.0f64; nphi * nz];
    let overlap = |a0: f64, a1: f64, b0: f64, b1: f64| (a0.max(b0), a1.min(b1));
    for j in 0..h - 1 {
        let (t0, t1) = (
            PI * j as f64 / (h - 1) as f64,
            PI * (j + 1) as f64 / (h - 1) as f64,
        );
        let (z_hi, z_lo) = (t0.cos(), t1.cos());
        for i in 0..w {
            let p0 = 2.0 * PI * (i as f64 + 0.5) / w as f64;
            let p1 = 2.0 * PI * (i as f64 + 1.5) / w as f64;
            // The last column wraps around φ = 2π.
            let pieces = if p1 > 2.0 * PI {
                vec![(p0, 2.0 * PI), (0.0, p1 - 2.0 * PI)]
            } else {
                vec![(p0, p1)]
            };
            for bj in 0..nz {
                let (bz_hi, bz_lo) = (
                    1.0 - 2.0 * bj as f64 / nz as f64,
                    1.0 - 2.0 * (bj + 1) as f64 / nz as f64,
                );
                let (za, zb) = overlap(bz_lo, bz_hi, z_lo, z_hi);
                if zb <= za {
                    continue;
                }
                for bi in 0..nphi {
                    let (b0, b1) = (
                        2.0 * PI * bi as f64 / nphi as f64,
                        2.0 * PI * (bi + 1) as f64 / nphi as f64,
                    );
                    for &(a0, a1) in &pieces {
                        let (pa, pb) = overlap(a0, a1, b0, b1);
                        if pb <= pa {
                            continue;
                        }
                        let centre = from_local(&to_world, 0.5 * (pa + pb), 0.5 * (za + zb));
                        let rho = tab.eval_pdf(centre).1 as f64;
                        expected[bj * nphi + bi] += rho * (pb - pa) * (zb - za);
                    }
                }
            }
        }
    }
    let mass: f64 = expected.iter().sum();
    expected.iter_mut().for_each(|e| *e *= n as f64);
    assert!(
        (mass - 1.0).abs() < 1e-4,
        "table {table}: the density integrates to {mass}"
    );
    // Pearson's test with bins below 5 expected pooled.
    let (mut chi2, mut dof, mut pool_o, mut pool_e) = (0.0, 0usize, 0.0, 0.0);
    for (&o, &e) in observed.iter().zip(&expected) {
        if e < 5.0 {
            pool_o += o as f64;
            pool_e += e;
            if e == 0.0 {
                assert_eq!(o, 0, "a sample where the density is zero");
            }
        } else {
            chi2 += (o as f64 - e).powi(2) / e;
            dof += 1;
        }
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        dof += 1;
    }
    let p = 1.0 - ChiSquared::new((dof - 1) as f64).unwrap().cdf(chi2);
    assert!(
        p > 1e-3,
        "complete {complete}, table {table}: chi2 = {chi2} with {} dof: p = {p}",
        dof - 1
    );
}

#[test]
fn envmap_pdf_is_proportional_to_luminance() {
    // On a map constant along rows, the density per solid angle is
    // constant on each patch and proportional to the patch's luminance:
    // pdf(d) = L(d) / ∫L dω where L is constant on the patch (the full
    // density); compensated, (L(d) − L̄)⁺ / ∫(L − L̄)⁺ dω, L̄ = ∫L dω / 4π.
    let (w, h) = (16, 9);
    let lum = |x: usize, y: usize| {
        if y < 3 {
            4.0
        } else if x < 8 {
            1.0
        } else {
            0.25
        }
    };
    let mut t = Vec::new();
    for y in 0..h {
        for x in 0..w {
            t.push([lum(x, y) as f32; 3]);
        }
    }
    let env = EnvironmentMap::new(w, h, t, 1.0, Affine3A::IDENTITY);
    assert!(env.is_compensated());
    // ∫ f(L) dω of the map, computed independently: bands of rows.
    let band = |j: usize| (PI * j as f64 / 8.0).cos() - (PI * (j + 1) as f64 / 8.0).cos();
    let integral_of = |f: &dyn Fn(f64) -> f64| {
        let mut sum = 0.0;
        for j in 0..8 {
            for i in 0..16 {
                let m = (f(lum(i, j))
                    + f(lum((i + 1) % 16, j))
                    + f(lum(i, j + 1))
                    + f(lum((i + 1) % 16, j + 1)))
                    / 4.0;
                sum += m * 2.0 * PI / 16.0 * band(j);
            }
        }
        sum
    };
    let want = integral_of(&|l| l);
    assert!((env.luminance_integral() - want).abs() < 1e-6 * want);
    let mean = want / (4.0 * PI);
    let compensated = integral_of(&|l| (l - mean).max(0.0));
    for complete in [true, false] {
        let c = LightContext {
            complete_light_pdfs: complete,
            ..ctx()
        };
        let mut rng = Pcg32::new(11, 1);
        let (mut checked, mut zero) = (0, 0);
        for _ in 0..2000 {
            let d = quasar::sampling::warp::square_to_uniform_sphere(Vec2::new(
                rng.next_f32(),
                rng.next_f32(),
            ));
            // Directions well inside patches of uniform texels (rows 0-1: 4;
            // rows 3-7 away from the 8-column boundary).
            let (phi, z) = local(&Affine3A::IDENTITY, d);
            let t_ = z.acos() / PI * (h - 1) as f64;
            let u_ = (phi / (2.0 * PI) - 0.5 / w as f64).rem_euclid(1.0) * w as f64;
            let uniform_row = t_ < 1.9 || (t_ > 3.1 && t_ < 7.9);
            let uniform_col = t_ < 1.9 || (u_ > 0.1 && u_ < 6.9) || (u_ > 8.1 && u_ < 14.9);
            if !(uniform_row && uniform_col) {
                continue;
            }
            let l = luminance(env.environment(d)) as f64;
            let want_pdf = if complete {
                l / want
            } else {
                (l - mean).max(0.0) / compensated
            };
            let pdf = env.pdf_li(&c, Vec3::ZERO, d, Vec3::ZERO) as f64;
            assert!(
                (pdf - want_pdf).abs() <= 1e-4 * pdf,
                "complete {complete}: pdf {pdf} vs {want_pdf}"
            );
            checked += 1;
            zero += (pdf == 0.0) as u32;
        }
        assert!(checked > 500);
        // Compensated, the patches of 1 and 0.25 (below the mean) are left
        // to BSDF sampling.
        assert_eq!(zero > 0, !complete, "{zero} directions of density 0");
    }
    // A constant map has no texel above its mean: not compensated.
    let constant = EnvironmentMap::new(4, 3, vec![[0.7; 3]; 12], 1.0, Affine3A::IDENTITY);
    assert!(!constant.is_compensated());
}

#[test]
fn envmap_power_matches_constant() {
    let env = EnvironmentMap::new(4, 3, vec![[0.7; 3]; 12], 1.0, Affine3A::IDENTITY);
    let constant = quasar::scene::light::ConstantEnvironment {
        radiance: Vec3::splat(0.7),
    };
    let c = LightContext {
        shapes: &[],
        scene_center: Vec3::ZERO,
        scene_radius: 3.0,
        complete_light_pdfs: false,
    };
    assert!((env.power(&c) - constant.power(&c)).abs() < 1e-3 * constant.power(&c));
}

#[test]
fn spot_irradiance_and_falloff() {
    // A spot at (0, 0, 4) looking down -z, cutoff 30°, beam 10°. Mitsuba
    // 3.9.1's spot (sample_direction weight at unit distance, intensity 1)
    // gives 1 up to 10°, then 0.975 at 10.5°, 0.9 at 12°, 0.5 at 20°, 0.05
    // at 29° and 0 at 30.5°: the linear ramp below.
    let to_world = Affine3A::from_translation(Vec3::new(0.0, 0.0, 4.0))
        * Affine3A::from_rotation_x(std::f32::consts::PI);
    let i = Vec3::new(3.0, 2.0, 1.0);
    let spot = SpotLight::new(to_world, i, 30.0, 10.0);
    let c = ctx();
    for deg in [0.0f32, 5.0, 9.9, 12.0, 20.0, 29.0, 30.5, 60.0] {
        let theta = deg.to_radians();
        // A point on the plane z = 0 at angle θ from the axis.
        let r = Vec3::new(4.0 * theta.tan(), 0.0, 0.0);
        let d2 = r.length_squared() + 16.0;
        let falloff = if deg <= 10.0 {
            1.0
        } else if deg < 30.0 {
            (30.0 - deg) / 20.0
        } else {
            0.0
        };
        let got = spot.sample_li(&c, r, Vec2::ZERO);
        if falloff == 0.0 {
            assert!(got.is_none(), "{deg}°: light outside the cone");
            continue;
        }
        let s = got.unwrap();
        assert!(s.delta && !s.infinite && s.pdf == 1.0);
        assert!((s.wi - (Vec3::new(0.0, 0.0, 4.0) - r).normalize()).length() < 1e-5);
        // Irradiance on the plane: I f(θ) cos θ / d².
        let e = s.radiance * s.wi.z;
        let want = i * falloff * theta.cos() / d2;
        assert!(close(e, want, 2e-4), "{deg}°: {e} vs {want}");
    }
    // Power: ∫ I f dω for cutoff = beam is I 2π (1 − cos γ).
    let hard = SpotLight::new(Affine3A::IDENTITY, Vec3::ONE, 30.0, 30.0);
    let want = 2.0 * std::f32::consts::PI * (1.0 - 30f32.to_radians().cos());
    assert!((hard.power(&c) - want).abs() < 1e-5);
    // With a ramp, against a midpoint rule of the falloff.
    let soft = SpotLight::new(Affine3A::IDENTITY, Vec3::ONE, 30.0, 10.0);
    let m = 20000;
    let mut acc = 0.0f64;
    for k in 0..m {
        let t = (k as f64 + 0.5) / m as f64 * 0.6;
        let d = Vec3::new(t.sin() as f32, 0.0, t.cos() as f32);
        acc += soft.falloff(d) as f64 * t.sin() * 0.6 / m as f64;
    }
    let want = 2.0 * PI * acc;
    assert!((soft.power(&c) as f64 - want).abs() < 1e-4 * want);
}

#[test]
fn directional_irradiance() {
    let sun = DirectionalLight::new(Vec3::new(1.0, -1.0, -2.0), Vec3::new(2.0, 1.0, 0.5));
    let c = LightContext {
        shapes: &[],
        scene_center: Vec3::ZERO,
        scene_radius: 2.0,
        complete_light_pdfs: false,
    };
    for r in [Vec3::ZERO, Vec3::new(5.0, -3.0, 1.0)] {
        let s = sun.sample_li(&c, r, Vec2::new(0.3, 0.7)).unwrap();
        assert!(s.delta && s.infinite);
        assert!((s.wi - Vec3::new(-1.0, 1.0, 2.0).normalize()).length() < 1e-6);
        // The shadow-ray end lies beyond the scene's bounding sphere.
        assert!((s.p - c.scene_center).length() > c.scene_radius);
        // Irradiance on a horizontal surface: E cos θ.
        let e = s.radiance * s.wi.z;
        assert!(close(
            e,
            Vec3::new(2.0, 1.0, 0.5) * (2.0 / 6f32.sqrt()),
            1e-6
        ));
    }
    assert_eq!(sun.environment(Vec3::Z), Vec3::ZERO);
    assert!(
        (sun.power(&c) - std::f32::consts::PI * 4.0 * luminance(Vec3::new(2.0, 1.0, 0.5))).abs()
            < 1e-4
    );
}

/// Renders the irradiance a white diffuse plane at z = 0 receives, seen by
/// an orthographic-like narrow camera: radiance = E / π for albedo 1.
fn plane_radiance(emitter: &str) -> Vec3 {
    let xml = format!(
        r#"<scene version="3.0.0">
        <integrator type="path"><integer name="max_depth" value="2"/></integrator>
        <sensor type="perspective"><float name="fov" value="0.05"/>
          <transform name="to_world"><lookat origin="0, 0, 10" target="0, 0, 0" up="0, 1, 0"/></transform>
          <film type="hdrfilm"><integer name="width" value="2"/><integer name="height" value="2"/>
            <rfilter type="box"/></film>
          <sampler type="independent"><integer name="sample_count" value="4"/></sampler></sensor>
        {emitter}
        <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
          <bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf></shape>
        </scene>"#
    );
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    let job = loaded.job();
    let options = quasar::render::RenderOptions {
        sample_range: (0, 4),
        tile_size: 8,
        time_limit: None,
    };
    let (film, _) = quasar::render::render(
        &job,
        &options,
        &|_| {},
        &std::sync::atomic::AtomicBool::new(false),
    );
    film.pixel_mean(0, 0)
}

#[test]
fn rendered_irradiance_from_the_loader() {
    let pi = std::f32::consts::PI;
    // Directional at 60° from the normal: E cos 60° / π.
    let l = plane_radiance(
        r#"<emitter type="directional"><vector name="direction" x="0" y="0.8660254" z="-0.5"/>
           <rgb name="irradiance" value="2, 1, 4"/></emitter>"#,
    );
    assert!(close(l, Vec3::new(2.0, 1.0, 4.0) * 0.5 / pi, 1e-4), "{l}");
    // The same through to_world (local +z is the direction of travel).
    let l2 = plane_radiance(
        r#"<emitter type="directional"><rgb name="irradiance" value="2, 1, 4"/>
           <transform name="to_world"><rotate x="1" angle="120"/></transform></emitter>"#,
    );
    assert!(close(l2, l, 1e-4), "{l2} vs {l}");
    // A spot 2 above, straight down, 3 W/sr: E = I / d².
    let l = plane_radiance(
        r#"<emitter type="spot"><rgb name="intensity" value="3"/>
           <transform name="to_world"><lookat origin="0, 0, 2" target="0, 0, 0"/></transform></emitter>"#,
    );
    assert!(close(l, Vec3::splat(3.0 / 4.0 / pi), 1e-4), "{l}");
}

fn load_error(xml: &str) -> String {
    match load_scene_str(xml, "bad.xml".as_ref(), &LoadOptions::default()) {
        Ok(_) => panic!("loaded: {xml}"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e}");
            e.to_string()
        }
    }
}

#[test]
fn bad_light_input_is_an_error_naming_the_element() {
    let scene = |e: &str| format!(r#"<scene version="3.0.0">{e}</scene>"#);
    let e = load_error(&scene(
        r#"<emitter type="spot"><float name="cutoff_angle" value="0"/></emitter>"#,
    ));
    assert!(e.contains("cutoff_angle") && e.contains("bad.xml:1"), "{e}");
    let e = load_error(&scene(
        r#"<emitter type="spot"><float name="cutoff_angle" value="10"/><float name="beam_width" value="20"/></emitter>"#,
    ));
    assert!(e.contains("beam_width"), "{e}");
    let e = load_error(&scene(
        r#"<emitter type="directional"><vector name="direction" x="0" y="0" z="0"/></emitter>"#,
    ));
    assert!(e.contains("direction"), "{e}");
    let e = load_error(&scene(
        r#"<emitter type="envmap"><string name="filename" value="/nonexistent/sky.exr"/></emitter>"#,
    ));
    assert!(e.contains("envmap") && e.contains("sky.exr"), "{e}");
    let e = load_error(&scene(r#"<emitter type="envmap"/>"#));
    assert!(e.contains("filename"), "{e}");
    let exr = tmp("small.exr");
    write_rgb(&exr, &RgbImage::new(4, 4), 0.0).unwrap();
    let e = load_error(&scene(&format!(
        r#"<emitter type="envmap"><string name="filename" value="{}"/>
           <transform name="to_world"><scale x="1" y="2" z="1"/></transform></emitter>"#,
        exr.display()
    )));
    assert!(e.contains("rotation"), "{e}");
}
