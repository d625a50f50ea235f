//! The integrator, filter and AOV switches of `quasar render` and
//! `quasar study scene --vary`: they appear in `--help`, bad values and
//! contradictory combinations exit with status 2, the AOVs come out as EXR
//! layers.

mod common;

use common::quasar;
use std::path::PathBuf;
use std::process::Output;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("integ", name)
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn every_switch_is_in_help() {
    let d = temp_dir("help");
    let help = ok(&quasar(&["render", "--help"], &d));
    for flag in [
        "--integrator",
        "--branching",
        "--branch-depth",
        "--rr ",
        "--rr-depth",
        "--radiance-threshold",
        "--hemisphere",
        "--nee",
        "--mis",
        "--emitter-samples",
        "--bsdf-samples",
        "--ao-distance",
        "--filter",
        "mitchell",
        "lanczos",
        "albedo",
        "B^K",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
    let help = ok(&quasar(&["study", "scene", "--help"], &d));
    assert!(help.contains("branching=1,2,4") && help.contains("nee=on,off"));
}

#[test]
fn aovs_are_exr_layers() {
    let d = temp_dir("aov");
    ok(&quasar(
        &[
            "render",
            "--spp",
            "2",
            "--resolution",
            "16x16",
            "-o",
            "a.exr",
            "--aov",
            "albedo,normal,depth,variance,spp",
            "--filter",
            "mitchell:b=0.5,c=0.25",
            "-q",
        ],
        &d,
    ));
    let img = quasar::film::image_io::read_exr(&d.join("a.exr")).unwrap();
    let names: Vec<&str> = img.channels.iter().map(|(n, _)| n.as_str()).collect();
    for c in [
        "R",
        "variance.R",
        "spp",
        "albedo.R",
        "albedo.B",
        "normal.X",
        "normal.Z",
        "depth.Z",
    ] {
        assert!(names.contains(&c), "{names:?}");
    }
}

#[test]
fn every_integrator_renders() {
    let d = temp_dir("all");
    for args in [
        &[
            "--integrator",
            "stochastic",
            "--branching",
            "2",
            "--branch-depth",
            "2",
        ][..],
        &["--rr", "reflectance", "--rr-depth", "1"],
        &["--rr", "off", "--max-depth", "3"],
        &["--radiance-threshold", "0.1"],
        &["--hemisphere", "uniform", "--nee", "off"],
        &["--mis", "balance"],
        &["--integrator", "direct", "--bsdf-samples", "0"],
        &[
            "--integrator",
            "ao",
            "--ao-distance",
            "0.5",
            "--shading-samples",
            "2",
        ],
        &["--filter", "lanczos:tau=2"],
        &["--filter", "none"],
    ] {
        let mut a = vec![
            "render",
            "--spp",
            "2",
            "--resolution",
            "8x8",
            "-o",
            "x.exr",
            "-q",
        ];
        a.extend_from_slice(args);
        ok(&quasar(&a, &d));
    }
}

#[test]
fn bad_switches_are_status_2() {
    let d = temp_dir("bad");
    let spheres = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/scenes/cbox-spheres/scene.xml"
    );
    for args in [
        &["--rr", "sometimes"][..],
        &["--mis", "maybe"],
        &["--nee", "perhaps"],
        &["--hemisphere", "square"],
        &["--integrator", "bdpt"],
        &["--integrator", "stochastic", "--branching", "0"],
        &[
            "--integrator",
            "stochastic",
            "--branching",
            "8",
            "--branch-depth",
            "5",
        ],
        &["--branching", "2"], // the path tracer does not branch
        &["--integrator", "ao", "--mis", "off"],
        &["--filter", "sinc"],
        &["--filter", "mitchell:q=1"],
        &["--filter", "lanczos:tau=-2"],
        &["--aov", "curvature"],
        &["--radiance-threshold", "-1"],
        &[spheres, "--rr", "off"], // unlimited depth: paths would never end
    ] {
        let mut a = vec![
            "render",
            "--spp",
            "1",
            "--resolution",
            "4x4",
            "-o",
            "x.exr",
            "-q",
        ];
        a.extend_from_slice(args);
        let o = quasar(&a, &d);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn study_scene_varies_integrator_switches() {
    let d = temp_dir("vary");
    ok(&quasar(
        &[
            "render",
            "--spp",
            "16",
            "--resolution",
            "8x8",
            "-o",
            "ref.exr",
            "-q",
        ],
        &d,
    ));
    let out = ok(&quasar(
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "8x8",
            "--spp",
            "1,2",
            "--vary",
            "rr=throughput,reflectance",
            "--vary",
            "nee=on,off",
            "--vary",
            "branching=1,2",
            "--json",
        ],
        &d,
    ));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let results = j["results"].as_array().unwrap();
    assert_eq!(results.len(), 8);
    assert_eq!(results[7]["integrator"]["branching"], "2");
    assert_eq!(results[7]["integrator"]["nee"], "off");
    assert_eq!(results[7]["integrator"]["rr"], "reflectance");
    for r in results {
        assert!(r["relmse"][0].as_f64().unwrap() > 0.0);
    }
    let o = quasar(
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "8x8",
            "--spp",
            "1",
            "--vary",
            "branching=0",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(2));
}
