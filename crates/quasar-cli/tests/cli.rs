//! The `quasar` command as a user meets it: the README's render command,
//! merging of sample ranges, and clear errors (status 2, file and line, no
//! panic, no output file) for a corpus of malformed scenes.

mod common;

use common::quasar;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("cli", name)
}

#[test]
fn renders_the_builtin_cornell_box() {
    let d = temp_dir("cbox");
    let out = quasar(
        &[
            "render",
            "--spp",
            "2",
            "--resolution",
            "32x32",
            "-o",
            "c.png",
            "-o",
            "c.exr",
            "--aov",
            "variance,spp",
        ],
        &d,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("32x32, 2 spp") && stderr.contains("Mrays/s") && stderr.contains("dropped"),
        "{stderr}"
    );
    let img = quasar::film::image_io::read_exr(&d.join("c.exr")).unwrap();
    let names: Vec<&str> = img.channels.iter().map(|(n, _)| n.as_str()).collect();
    for c in ["R", "G", "B", "variance.R", "spp"] {
        assert!(names.contains(&c), "{names:?}");
    }
    assert!(d.join("c.png").exists());
}

#[test]
fn merged_sample_ranges_equal_one_run() {
    let d = temp_dir("merge");
    let common = ["render", "--spp", "6", "--resolution", "24x24", "--quiet"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = common.iter().chain(extra).copied().collect();
        let o = quasar(&args, &d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["-o", "full.pfm"]);
    run(&["--sample-range", "0:2", "--raw", "a.exr"]);
    run(&["--sample-range", "2:6", "--raw", "b.exr"]);
    let o = quasar(&["merge", "a.exr", "b.exr", "-o", "merged.pfm"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = std::fs::read(d.join("full.pfm")).unwrap();
    let merged = std::fs::read(d.join("merged.pfm")).unwrap();
    assert!(full == merged, "merged image differs from the single run");
    // Merging a non-raw image is bad input.
    let o = quasar(&["merge", "full.pfm", "-o", "x.exr"], &d);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bit_identical_at_one_and_two_threads() {
    let d = temp_dir("threads");
    for t in ["1", "2"] {
        let o = quasar(
            &[
                "render",
                "--spp",
                "3",
                "--resolution",
                "20x20",
                "--threads",
                t,
                "-o",
                &format!("t{t}.pfm"),
                "--quiet",
            ],
            &d,
        );
        assert!(o.status.success());
    }
    assert!(std::fs::read(d.join("t1.pfm")).unwrap() == std::fs::read(d.join("t2.pfm")).unwrap());
}

const HEAD: &str = r#"<scene version="3.0.0">
    <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
"#;

/// (file name, scene body after HEAD, expected line of the error, text the
/// message must contain).
fn corpus() -> Vec<(&'static str, String, u32, &'static str)> {
    vec![
        ("bad-number.xml", r#"    <shape type="sphere"><float name="radius" value="1.5x"/></shape>"#.into(), 3, "1.5x"),
        ("missing-mesh.xml", r#"    <shape type="obj"><string name="filename" value="nope.obj"/></shape>"#.into(), 3, "nope.obj"),
        ("unknown-ref.xml", r#"    <shape type="sphere"><ref id="nothing"/></shape>"#.into(), 3, "nothing"),
        ("nan-transform.xml", r#"    <shape type="sphere"><transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1e39"/></transform></shape>"#.into(), 3, "transform"),
        ("zero-area.xml", r#"    <shape type="ply"><string name="filename" value="flat.ply"/><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#.into(), 3, "zero area"),
        ("truncated-ply.xml", r#"    <shape type="ply"><string name="filename" value="truncated.ply"/></shape>"#.into(), 3, "truncated.ply:11"),
        ("unknown-plugin.xml", r#"    <shape type="sphere"><bsdf type="velvet"/></shape>"#.into(), 3, "velvet"),
        ("malformed.xml", r#"    <shape type="sphere">"#.into(), 3, "never closed"),
        ("negative-radiance.xml", r#"    <shape type="sphere"><emitter type="area"><rgb name="radiance" value="-1"/></emitter></shape>"#.into(), 3, "radiance"),
    ]
}

#[test]
fn malformed_scenes_exit_2_with_file_and_line_and_no_output() {
    let d = temp_dir("malformed");
    // A degenerate (zero-area) triangle, and a PLY cut short.
    std::fs::write(
        d.join("flat.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n",
    )
    .unwrap();
    std::fs::write(
        d.join("truncated.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
    )
    .unwrap();
    for (name, body, line, needle) in corpus() {
        let text = if name == "malformed.xml" {
            format!("{HEAD}{body}\n")
        } else {
            format!("{HEAD}{body}\n</scene>\n")
        };
        std::fs::write(d.join(name), text).unwrap();
        let out_name = format!("{name}.png");
        let o = quasar(&["render", name, "-o", &out_name], &d);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{name}: message lacks '{needle}': {stderr}"
        );
        if line > 0 {
            assert!(
                stderr.contains(&format!("{name}:{line}")),
                "{name}: no file:line: {stderr}"
            );
        }
        assert!(!d.join(&out_name).exists(), "{name}: wrote an output file");
    }
    // A missing scene file.
    let o = quasar(&["render", "absent.xml"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("absent.xml"));
    // Bad options.
    let o = quasar(&["render", "--resolution", "0x5"], &d);
    assert_eq!(o.status.code(), Some(2));
    let o = quasar(&["render", "-o", "image.jpg"], &d);
    assert_eq!(o.status.code(), Some(2));
}

/// `--mse-reference` prints the error after each power-of-two sample count
/// and leaves the image exactly as a plain run writes it.
#[test]
fn mse_reference_prints_an_error_curve_without_changing_the_image() {
    let d = temp_dir("mse");
    let common = ["render", "--resolution", "16x16", "--quiet"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = common.iter().chain(extra).copied().collect();
        let o = quasar(&args, &d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    run(&["--spp", "64", "-o", "ref.pfm"]);
    run(&["--spp", "6", "-o", "plain.pfm"]);
    let out = run(&[
        "--spp",
        "6",
        "--seed",
        "0",
        "-o",
        "curve.pfm",
        "--mse-reference",
        "ref.pfm",
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "spp,seconds,mse,relmse");
    let spp: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(spp, ["1", "2", "4", "6"]);
    let mse: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(mse[3] < mse[0], "{mse:?}");
    assert!(
        std::fs::read(d.join("plain.pfm")).unwrap() == std::fs::read(d.join("curve.pfm")).unwrap()
    );
    // A reference of another size is bad input.
    let o = quasar(
        &[
            "render",
            "--resolution",
            "8x8",
            "--spp",
            "1",
            "-o",
            "x.pfm",
            "--mse-reference",
            "ref.pfm",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(2));
}
