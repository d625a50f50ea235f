//! `quasar bench rays`: the JSON keys the peer scripts read, a ray batch
//! written with `--dump-rays` and read back with `--rays` gives the same
//! hits, and a malformed batch is a usage error (status 2).

mod common;

use common::quasar;
use std::path::PathBuf;
use std::process::Output;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("bench", name)
}

/// A closed box of 12 triangles.
const CUBE: &str =
    "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
f 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

#[test]
fn bench_rays_reports_and_round_trips_its_batches() {
    let d = temp_dir("rays");
    std::fs::write(d.join("cube.obj"), CUBE).unwrap();
    let common = [
        "bench",
        "rays",
        "--mesh",
        "cube.obj",
        "--repeat",
        "1",
        "--threads",
        "2",
        "--json",
    ];
    let mut first: Vec<&str> = common.to_vec();
    first.extend([
        "--count",
        "2000",
        "--dump-rays",
        "r.bin",
        "--dump-triangles",
        "t.bin",
    ]);
    let a = json(&quasar(&first, &d));
    assert_eq!(a["triangles"], 12);
    assert!(a["build_ms"].as_f64().unwrap() >= 0.0);
    for k in ["primary", "incoherent", "incoherent_1t", "shadow", "bounce"] {
        assert!(a["mrays_per_s"][k].as_f64().unwrap() > 0.0, "{k}");
    }
    assert!(a["memory"]["bytes_per_triangle"].as_f64().unwrap() > 0.0);
    // Every ray starts inside the closed cube: all of them hit, and every
    // shadow ray (both ends inside) is unblocked.
    assert_eq!(a["hits"]["incoherent"]["hits"], 2000);
    assert_eq!(a["hits"]["shadow"]["hits"], 0);
    assert_eq!(std::fs::metadata(d.join("r.bin")).unwrap().len(), 2000 * 32);
    // Bounces leave the convex cube's outside away from it: none hits it
    // again (a wrong facing normal or origin offset would).
    assert_eq!(a["hits"]["bounce"]["rays"], 2000);
    assert_eq!(a["hits"]["bounce"]["hits"], 0);
    let bounce = std::fs::read(d.join("r.bin.bounce")).unwrap();
    assert_eq!(bounce.len(), 2000 * 32);
    for rec in bounce.chunks_exact(32) {
        let f: Vec<f32> = rec
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        // The origin just outside a face, the direction unit and leaving it.
        let (axis, &m) = f[..3]
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .unwrap();
        assert!((1.0..1.001).contains(&m.abs()), "origin {:?}", &f[..3]);
        assert!(f[3 + axis] * m.signum() > 0.0, "direction {:?}", &f[3..6]);
        let len = (f[3] * f[3] + f[4] * f[4] + f[5] * f[5]).sqrt();
        assert!((len - 1.0).abs() < 1e-5);
        assert_eq!((f[6], f[7]), (0.0, f32::INFINITY));
    }
    assert_eq!(std::fs::metadata(d.join("t.bin")).unwrap().len(), 12 * 36);

    let mut again: Vec<&str> = common.to_vec();
    again.extend(["--rays", "r.bin"]);
    let b = json(&quasar(&again, &d));
    assert_eq!(a["hits"], b["hits"]);

    std::fs::write(d.join("bad.bin"), [0u8; 33]).unwrap();
    let out = quasar(
        &["bench", "rays", "--mesh", "cube.obj", "--rays", "bad.bin"],
        &d,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.bin"));
    let out = quasar(&["bench", "rays", "--mesh", "cube.txt"], &d);
    assert_eq!(out.status.code(), Some(2));
}

/// `--mesh scene.xml` traces the scene's triangles in world space (the
/// cube's 12 and the moved rectangle's 2) and counts the sphere it leaves
/// out; a malformed scene is a usage error.
#[test]
fn bench_rays_takes_a_scenes_triangles() {
    let d = temp_dir("rays-scene");
    let scene = r#"<scene version="3.0.0">
  <shape type="cube"/>
  <shape type="rectangle">
    <transform name="to_world"><translate x="5" y="0" z="0"/></transform>
  </shape>
  <shape type="sphere"><float name="radius" value="0.5"/></shape>
</scene>"#;
    std::fs::write(d.join("s.xml"), scene).unwrap();
    let a = json(&quasar(
        &[
            "bench",
            "rays",
            "--mesh",
            "s.xml",
            "--count",
            "500",
            "--repeat",
            "1",
            "--threads",
            "1",
            "--json",
            "--dump-triangles",
            "t.bin",
        ],
        &d,
    ));
    assert_eq!(a["triangles"], 14);
    assert_eq!(a["analytic_shapes_skipped"], 1);
    let bytes = std::fs::read(d.join("t.bin")).unwrap();
    assert_eq!(bytes.len(), 14 * 36);
    let xs: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .step_by(3)
        .collect();
    let max_x = xs.iter().cloned().fold(f32::MIN, f32::max);
    assert_eq!(max_x, 6.0, "the rectangle is moved to x = 5 (half-width 1)");

    std::fs::write(
        d.join("bad.xml"),
        "<scene version=\"3.0.0\"><shape type=\"cube\">",
    )
    .unwrap();
    let out = quasar(&["bench", "rays", "--mesh", "bad.xml"], &d);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.xml"));
}

#[test]
fn bench_render_rounds_alternate_and_report_the_best() {
    let d = temp_dir("render-rounds");
    let scene = r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
  </sensor>
  <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
  <shape type="rectangle"><transform name="to_world"><translate z="-2"/><scale value="4"/></transform></shape>
</scene>"#;
    std::fs::write(d.join("s.xml"), scene).unwrap();
    let a = json(&quasar(
        &[
            "bench",
            "render",
            "s.xml",
            "--spp",
            "2",
            "--threads",
            "2",
            "--scaling",
            "--rounds",
            "3",
            "--json",
        ],
        &d,
    ));
    assert_eq!(a["rounds"], 3);
    let times: Vec<f64> = a["render_s_rounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    let times_1t: Vec<f64> = a["render_1t_s_rounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert_eq!((times.len(), times_1t.len()), (3, 3));
    let best = times.iter().cloned().fold(f64::INFINITY, f64::min);
    let best_1t = times_1t.iter().cloned().fold(f64::INFINITY, f64::min);
    // Exact: the dev-dependency's `float_roundtrip` parses the printed
    // values back bit for bit (the default parser may be one ulp off).
    assert_eq!(a["render_s"].as_f64().unwrap(), best);
    assert_eq!(a["render_1t_s"].as_f64().unwrap(), best_1t);
    assert_eq!(a["speedup"].as_f64().unwrap(), best_1t / best);
    // Every sample casts at least its camera ray.
    assert!(a["rays"].as_u64().unwrap() >= 16 * 16 * 2);
    // The camera sees the diffuse rectangle around the sphere: vertices
    // scatter, and on a CPU with AVX2 the eight-lane kernel shades them.
    let (v, k) = (
        a["vertices"].as_u64().unwrap(),
        a["kernel_vertices"].as_u64().unwrap(),
    );
    assert!(v >= 16 * 16 && k <= v, "{a}");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        assert!(k > v / 2, "{a}");
    }

    let out = quasar(&["bench", "render", "s.xml", "--rounds", "0"], &d);
    assert_eq!(out.status.code(), Some(2));
}
