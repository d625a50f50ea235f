//! `quasar render --adaptive`: the budget is spent exactly, the `spp` layer
//! and the `--spp-map` heat map are written, and contradictory flags exit
//! with status 2 without writing anything.

mod common;

use common::quasar;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("adaptive", name)
}

#[test]
fn budget_render_writes_image_spp_layer_and_map() {
    let d = temp_dir("budget");
    let out = quasar(
        &[
            "render",
            "--resolution",
            "24x16",
            "--adaptive",
            "--budget",
            "6",
            "--min-spp",
            "2",
            "--sampler",
            "sobol",
            "-o",
            "a.exr",
            "--aov",
            "spp",
            "--spp-map",
            "map.png",
        ],
        &d,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = quasar::film::image_io::read_exr(&d.join("a.exr")).unwrap();
    let spp = img
        .channels
        .iter()
        .find(|(n, _)| n == "spp")
        .map(|(_, c)| match c {
            quasar::film::image_io::ChannelData::F32(v) => v.clone(),
            _ => panic!("spp is float"),
        })
        .expect("spp layer");
    let total: f64 = spp.iter().map(|&x| x as f64).sum();
    assert_eq!(total, 24.0 * 16.0 * 6.0);
    assert!(
        spp.iter().any(|&x| x != 6.0),
        "the samples were not spread evenly"
    );
    let map = quasar::film::image_io::read_rgb(&d.join("map.png")).unwrap();
    assert!(
        map.width > 24 && map.height >= 16,
        "{}x{}",
        map.width,
        map.height
    );
}

#[test]
fn contradictions_exit_with_status_2() {
    let d = temp_dir("bad");
    let cases: &[&[&str]] = &[
        &["--adaptive", "--min-spp", "32", "--max-spp", "16"],
        &["--adaptive", "--budget", "8", "--min-spp", "16"],
        &["--adaptive", "--budget", "64", "--max-spp", "32"],
        &["--adaptive", "--budget", "8", "--threshold", "0.01"],
        &["--adaptive", "--budget", "8", "--time-limit", "3"],
        &["--adaptive", "--threshold", "-1"],
        &["--adaptive", "--min-spp", "1"],
        &["--adaptive", "--spp", "64", "--max-spp", "64"],
        &["--adaptive", "--sample-range", "0:4"],
        &["--adaptive", "--adaptive-estimate", "nonsense"],
        &["--adaptive", "--spp-map", "map.exr"],
        &["--threshold", "0.01"],
        &["--budget", "16"],
        &["--min-spp", "4"],
        // Stratified patterns are built for --min-spp samples: --max-spp
        // must be a whole number of them.
        &[
            "--adaptive",
            "--sampler",
            "stratified",
            "--min-spp",
            "16",
            "--max-spp",
            "40",
        ],
    ];
    for extra in cases {
        let mut args = vec!["render", "--resolution", "8x8", "-o", "x.exr"];
        args.extend_from_slice(extra);
        let out = quasar(&args, &d);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!d.join("x.exr").exists(), "{extra:?} wrote an image");
    }
}

#[test]
fn time_and_threshold_modes_finish() {
    let d = temp_dir("modes");
    for extra in [
        &["--time-limit", "1", "--max-spp", "32"][..],
        &[
            "--threshold",
            "0.2",
            "--max-spp",
            "32",
            "--sampler",
            "stratified",
            "--min-spp",
            "4",
        ][..],
    ] {
        let mut args = vec![
            "render",
            "--resolution",
            "12x8",
            "--adaptive",
            "-o",
            "t.exr",
            "--aov",
            "spp",
            "--json",
        ];
        args.extend_from_slice(extra);
        let out = quasar(&args, &d);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let (lo, hi) = (
            j["spp_min"].as_u64().unwrap(),
            j["spp_max"].as_u64().unwrap(),
        );
        assert!(lo >= 4 && hi <= 32 && lo <= hi, "{extra:?}: {lo}..{hi}");
    }
}
