//! Tests of the `serialized` mesh loader: files written here (several
//! meshes, normals, uvs, face normals, errors), and the matpreview meshes
//! of `../shared/scenes/matpreview` when they are there.

use glam::{Vec2, Vec3};
use quasar::load::mesh::MeshData;
use quasar::load::serialized::{load_serialized, serialized_mesh_count, write_serialized};
use quasar::load::{load_scene_str, LoadOptions};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quasar-serialized-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn quad() -> MeshData {
    MeshData {
        positions: vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        normals: Some(vec![Vec3::Z; 4]),
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        indices: vec![[0, 1, 2], [2, 3, 0]],
    }
}

fn tetra() -> MeshData {
    MeshData {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
        normals: None,
        uvs: None,
        indices: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

fn two_meshes() -> PathBuf {
    let path = tmp("two.serialized");
    write_serialized(&path, &[quad(), tetra()]).unwrap();
    path
}

#[test]
fn round_trip_of_several_meshes() {
    let path = two_meshes();
    assert_eq!(serialized_mesh_count(&path).unwrap(), 2);
    assert_eq!(load_serialized(&path, 0).unwrap(), (quad(), false));
    assert_eq!(load_serialized(&path, 1).unwrap(), (tetra(), false));
    let e = load_serialized(&path, 2).unwrap_err().to_string();
    assert!(e.contains("shape_index 2") && e.contains("2 meshes"), "{e}");
}

/// A version-4 file written byte by byte, as Mitsuba writes it, with double
/// precision, face normals and vertex colours (which are skipped).
#[test]
fn reads_double_precision_colours_and_face_normals() {
    let mut body = Vec::new();
    let flags: u32 = 0x2000 | 0x0008 | 0x0010;
    body.extend(flags.to_le_bytes());
    body.extend(b"tri\0");
    body.extend(3u64.to_le_bytes());
    body.extend(1u64.to_le_bytes());
    for v in [0.0f64, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0, 0.0] {
        body.extend(v.to_le_bytes());
    }
    for v in [1.0f64; 9] {
        body.extend(v.to_le_bytes()); // colours
    }
    for i in [0u32, 1, 2] {
        body.extend(i.to_le_bytes());
    }
    use std::io::Write;
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(&body).unwrap();
    let mut file = vec![0x1C, 0x04, 4, 0];
    file.extend(enc.finish().unwrap());
    file.extend(0u64.to_le_bytes());
    file.extend(1u32.to_le_bytes());
    let path = tmp("double.serialized");
    std::fs::write(&path, &file).unwrap();
    let (mesh, face_normals) = load_serialized(&path, 0).unwrap();
    assert!(face_normals);
    assert_eq!(mesh.positions[1], Vec3::new(2.0, 0.0, 0.0));
    assert_eq!(mesh.indices, vec![[0, 1, 2]]);
    assert!(mesh.normals.is_none() && mesh.uvs.is_none());
    // Truncated: the zlib stream is cut.
    let cut = tmp("cut.serialized");
    let mut short = file[..file.len() - 20].to_vec();
    short.extend(0u64.to_le_bytes());
    short.extend(1u32.to_le_bytes());
    std::fs::write(&cut, &short).unwrap();
    let e = load_serialized(&cut, 0).unwrap_err().to_string();
    assert!(e.contains("truncated") || e.contains("corrupt"), "{e}");
}

fn scene_with(path: &Path, index: &str, extra: &str) -> String {
    format!(
        r#"<scene version="3.0.0"><shape type="serialized" id="mesh">
        <string name="filename" value="{}"/>{index}{extra}</shape></scene>"#,
        path.display()
    )
}

#[test]
fn loader_places_meshes_and_names_bad_input() {
    let path = two_meshes();
    // shape 0 (the quad, with uvs) moved by to_world.
    let xml = scene_with(
        &path,
        r#"<integer name="shape_index" value="0"/>"#,
        r#"<transform name="to_world"><translate z="2"/></transform>"#,
    );
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    let ray = quasar::geometry::Ray::new(Vec3::new(0.25, 0.5, 5.0), -Vec3::Z);
    let its = loaded.scene.intersect(&ray).expect("hit the quad");
    assert!((its.t - 3.0).abs() < 1e-5);
    assert!((its.hit.uv - Vec2::new(0.25, 0.5)).length() < 1e-5);
    // shape 1 (no normals: Mitsuba's vertex normals are computed).
    let xml = scene_with(&path, r#"<integer name="shape_index" value="1"/>"#, "");
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    assert_eq!(loaded.scene.primitive_count(), 4);
    // Errors name the file, line and element.
    for (index, want) in [
        (r#"<integer name="shape_index" value="5"/>"#, "shape_index"),
        (
            r#"<integer name="shape_index" value="-1"/>"#,
            "non-negative",
        ),
    ] {
        let xml = scene_with(&path, index, "");
        let e = load_scene_str(&xml, "bad.xml".as_ref(), &LoadOptions::default())
            .err()
            .expect("an error");
        let text = e.to_string();
        assert!(
            e.is_bad_input() && text.contains(want) && text.contains("bad.xml:"),
            "{text}"
        );
    }
    let xml = scene_with(Path::new("/nonexistent/m.serialized"), "", "");
    let e = load_scene_str(&xml, "bad.xml".as_ref(), &LoadOptions::default())
        .err()
        .expect("an error")
        .to_string();
    assert!(
        e.contains("m.serialized") && e.contains("serialized"),
        "{e}"
    );
    let junk = tmp("junk.serialized");
    std::fs::write(&junk, b"not a mesh at all").unwrap();
    let e = load_serialized(&junk, 0).unwrap_err().to_string();
    assert!(e.contains("not a serialized"), "{e}");
}

#[test]
fn matpreview_meshes_when_present() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/matpreview/matpreview.serialized");
    if !path.exists() {
        eprintln!("skipped: {} is not there", path.display());
        return;
    }
    let count = serialized_mesh_count(&path).unwrap();
    assert!(count >= 3, "{count} meshes");
    for k in 0..count {
        let (m, _) = load_serialized(&path, k).unwrap();
        assert!(!m.indices.is_empty() && m.positions.iter().all(|p| p.is_finite()));
        if let Some(ns) = &m.normals {
            assert!(ns.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
        }
        if let Some(uv) = &m.uvs {
            assert_eq!(uv.len(), m.positions.len());
        }
    }
    // The plane (shape 0) has uvs for the checkerboard.
    assert!(load_serialized(&path, 0).unwrap().0.uvs.is_some());
}
