//! `quasar compare` and `quasar study` as a user meets them: JSON keys and
//! values, clear errors with status 2, plots and CSV files written.

mod common;

use common::quasar;
use quasar::film::image_io::{read_png, write_exr, write_pfm, ChannelData, ChannelImage, RgbImage};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("study", name)
}

fn ok(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "status {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
    k.sort();
    k
}

fn flat(w: usize, h: usize, v: f32) -> RgbImage {
    RgbImage {
        width: w,
        height: h,
        pixels: vec![[v; 3]; w * h],
    }
}

fn exr(path: &Path, img: &RgbImage, extra: &[(&str, f32)]) {
    let mut channels: Vec<(String, ChannelData)> = ["R", "G", "B"]
        .iter()
        .enumerate()
        .map(|(c, n)| {
            (
                n.to_string(),
                ChannelData::F32(img.pixels.iter().map(|p| p[c]).collect()),
            )
        })
        .collect();
    for (name, v) in extra {
        channels.push((
            name.to_string(),
            ChannelData::F32(vec![*v; img.pixels.len()]),
        ));
    }
    write_exr(
        path,
        &ChannelImage {
            width: img.width,
            height: img.height,
            channels,
        },
    )
    .unwrap();
}

#[test]
fn compare_reports_known_errors() {
    let d = temp_dir("compare");
    // Reference 0.5 everywhere; the test is 0.75 on the left half and 0.25
    // on the right: MSE = 0.0625, exact in binary.
    let reference = flat(8, 4, 0.5);
    let mut test = reference.clone();
    for (i, p) in test.pixels.iter_mut().enumerate() {
        *p = [if i % 8 < 4 { 0.75 } else { 0.25 }; 3];
    }
    write_pfm(&d.join("ref.pfm"), &reference).unwrap();
    write_pfm(&d.join("test.pfm"), &test).unwrap();
    let j = ok(&quasar(&["compare", "test.pfm", "ref.pfm", "--json"], &d));
    assert_eq!(keys(&j), ["mean_rel_diff", "mse", "psnr", "relmse", "rmse"]);
    assert_eq!(j["mse"].as_f64().unwrap(), 0.0625);
    assert_eq!(j["rmse"].as_f64().unwrap(), 0.25);
    assert!((j["psnr"].as_f64().unwrap() - 12.041199826559248).abs() < 1e-9);
    assert!((j["relmse"].as_f64().unwrap() - 0.0625 / 0.26).abs() < 1e-12);
    assert_eq!(j["mean_rel_diff"].as_f64().unwrap(), 0.0);

    // A crop of the left half: every difference is +0.25.
    let j = ok(&quasar(
        &[
            "compare", "test.pfm", "ref.pfm", "--json", "--crop", "0,0,4,4",
        ],
        &d,
    ));
    assert_eq!(j["mse"].as_f64().unwrap(), 0.0625);
    assert_eq!(j["mean_rel_diff"].as_f64().unwrap(), 0.5);

    // The table names every metric; the diff image is red left, blue right.
    let o = quasar(&["compare", "test.pfm", "ref.pfm", "--diff", "d.png"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for word in [
        "MSE",
        "relMSE",
        "RMSE",
        "PSNR",
        "mean rel diff",
        "block means",
        "d.png",
    ] {
        assert!(text.contains(word), "{word} missing in {text}");
    }
    let png = read_png(&d.join("d.png")).unwrap();
    assert_eq!((png.width, png.height), (8, 4));
    let (left, right) = (png.pixels[0], png.pixels[7]);
    assert!(
        left[0] > 2.0 * left[2] && right[2] > 2.0 * right[0],
        "{left:?} {right:?}"
    );
}

#[test]
fn compare_block_agreement_with_a_variance_layer() {
    let d = temp_dir("blocks");
    let reference = flat(32, 32, 0.5);
    let mut test = reference.clone();
    test.pixels[0] = [0.5 + 0.16; 3]; // block (0, 0) mean +0.16/256 = 6.25e-4
                                      // SE of a block mean: √(256 · 1e-6) / 256 = 6.25e-5: ten SE.
    exr(
        &d.join("test.exr"),
        &test,
        &[
            ("variance.R", 1e-6),
            ("variance.G", 1e-6),
            ("variance.B", 1e-6),
        ],
    );
    // Mitsuba writes RGBA.
    exr(&d.join("ref.exr"), &reference, &[("A", 1.0)]);
    let j = ok(&quasar(&["compare", "test.exr", "ref.exr", "--json"], &d));
    assert_eq!(
        keys(&j),
        [
            "block_max_se",
            "mean_rel_diff",
            "mse",
            "psnr",
            "relmse",
            "rmse"
        ]
    );
    let se = j["block_max_se"].as_f64().unwrap();
    assert!((se - 10.0).abs() < 1e-3, "{se}");
    // Without a variance layer there is no block test.
    let j = ok(&quasar(&["compare", "ref.exr", "test.exr", "--json"], &d));
    assert!(j.get("block_max_se").is_none());
}

#[test]
fn compare_bad_input_is_status_2() {
    let d = temp_dir("compare-bad");
    write_pfm(&d.join("a.pfm"), &flat(4, 4, 0.5)).unwrap();
    write_pfm(&d.join("b.pfm"), &flat(4, 3, 0.5)).unwrap();
    std::fs::write(d.join("junk.exr"), b"not an image").unwrap();
    let cases: &[&[&str]] = &[
        &["compare", "a.pfm", "b.pfm"],
        &["compare", "a.pfm", "missing.pfm"],
        &["compare", "junk.exr", "a.pfm"],
        &["compare", "a.pfm", "a.pfm", "--crop", "2,2,4,4"],
        &["compare", "a.pfm", "a.pfm", "--crop", "1,2,3"],
        &["compare", "a.pfm", "a.pfm", "--diff", "d.txt"],
    ];
    for args in cases {
        let o = quasar(args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("error"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let o = quasar(&["compare", "a.pfm", "b.pfm"], &d);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("4x4") && err.contains("4x3"), "{err}");
}

#[test]
fn study_integrand_json_plot_and_csv() {
    let d = temp_dir("integrand");
    let o = quasar(
        &[
            "study",
            "integrand",
            "--integrand",
            "disk",
            "--samplers",
            "independent",
            "--spp",
            "1..64",
            "--trials",
            "8",
            "--seed",
            "3",
            "--json",
            "-o",
            "p.svg",
            "-o",
            "p.png",
            "--csv",
            "c.csv",
        ],
        &d,
    );
    let j = ok(&o);
    assert_eq!(keys(&j), ["exact", "integrand", "results", "trials"]);
    assert_eq!(j["integrand"], "disk");
    assert_eq!(j["exact"].as_f64().unwrap(), 0.5);
    assert_eq!(j["trials"], 8);
    let r = &j["results"][0];
    assert_eq!(keys(r), ["randomize", "rmse", "sampler", "slope", "spp"]);
    assert_eq!(r["sampler"], "independent");
    assert_eq!(r["randomize"], "default");
    let spp: Vec<u64> = r["spp"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(spp, [1, 2, 4, 8, 16, 32, 64]);
    assert_eq!(r["rmse"].as_array().unwrap().len(), 7);
    assert!(r["slope"].as_f64().unwrap() < 0.0);
    let svg = std::fs::read_to_string(d.join("p.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("independent") && svg.contains("stroke-dasharray")
    );
    assert!(svg.contains("RMSE") && svg.contains("N (samples)"));
    let png = read_png(&d.join("p.png")).unwrap();
    assert!(png.width > 100 && png.height > 100);
    let csv = std::fs::read_to_string(d.join("c.csv")).unwrap();
    assert_eq!(csv.lines().count(), 8);
    assert!(csv.starts_with("integrand,sampler,randomize,spp,rmse"));

    // The same seed gives the same numbers; 4D through --dims.
    let again = ok(&quasar(
        &[
            "study",
            "integrand",
            "--integrand",
            "disk",
            "--spp",
            "1..64",
            "--trials",
            "8",
            "--seed",
            "3",
            "--json",
        ],
        &d,
    ));
    assert_eq!(again["results"][0]["rmse"], r["rmse"]);
    let j4 = ok(&quasar(
        &[
            "study",
            "integrand",
            "--integrand",
            "disk",
            "--dims",
            "4",
            "--spp",
            "4,16",
            "--trials",
            "2",
            "--json",
        ],
        &d,
    ));
    assert_eq!(j4["integrand"], "disk4");

    for args in [
        &["study", "integrand", "--integrand", "nope"][..],
        &[
            "study",
            "integrand",
            "--integrand",
            "disk",
            "--samplers",
            "nope",
        ],
        &[
            "study",
            "integrand",
            "--integrand",
            "bilinear",
            "--dims",
            "4",
        ],
        &["study", "integrand", "--integrand", "disk", "--spp", "0,4"],
        &["study", "integrand", "--integrand", "disk", "--spp", "3..8"],
        &[
            "study",
            "integrand",
            "--integrand",
            "disk",
            "--randomize",
            "bogus",
        ],
        &["study", "integrand", "--integrand", "disk", "--trials", "0"],
        &["study", "integrand", "--integrand", "disk", "-o", "p.gif"],
    ] {
        let o = quasar(args, &d);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn study_scene_against_a_reference() {
    let d = temp_dir("scene");
    let o = quasar(
        &[
            "render",
            "--spp",
            "32",
            "--resolution",
            "16x16",
            "--quiet",
            "-o",
            "ref.exr",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = ok(&quasar(
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "16x16",
            "--spp",
            "1,4",
            "--seed",
            "5",
            "--json",
            "-o",
            "s.svg",
            "--csv",
            "s.csv",
        ],
        &d,
    ));
    assert_eq!(
        keys(&j),
        ["reference", "resolution", "results", "scene", "trials"]
    );
    let r = &j["results"][0];
    assert_eq!(
        keys(r),
        [
            "efficiency",
            "integrator",
            "randomize",
            "relmse",
            "relmse_slope",
            "relmse_time_slope",
            "rmse",
            "rmse_slope",
            "sampler",
            "seconds",
            "spp"
        ]
    );
    let rel: Vec<f64> = r["relmse"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(rel[0] > 0.0 && rel[1] < rel[0], "{rel:?}");
    assert!(std::fs::read_to_string(d.join("s.svg"))
        .unwrap()
        .contains("relMSE"));
    assert_eq!(
        std::fs::read_to_string(d.join("s.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );

    for args in [
        &["study", "scene", "--reference", "ref.exr", "--spp", "1"][..],
        &[
            "study",
            "scene",
            "--reference",
            "missing.exr",
            "--resolution",
            "16x16",
            "--spp",
            "1",
        ],
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "16x16",
            "--vary",
            "nee=on,off",
        ],
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "16x16",
            "--samplers",
            "nope",
            "--spp",
            "1",
        ],
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "16x16",
        ],
    ] {
        let o = quasar(args, &d);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // --vary spp= is --spp.
    let j = ok(&quasar(
        &[
            "study",
            "scene",
            "--reference",
            "ref.exr",
            "--resolution",
            "16x16",
            "--vary",
            "spp=2",
            "--json",
        ],
        &d,
    ));
    assert_eq!(j["results"][0]["spp"][0], 2);
}
