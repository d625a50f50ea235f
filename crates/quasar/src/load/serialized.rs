//! Mitsuba's `serialized` mesh format: one or more zlib-compressed triangle
//! meshes in a file, with a table of their offsets at the end.
//!
//! Each mesh: `u16` 0x041C, `u16` version (3 or 4), then a zlib stream of
//! `u32` flags (0x1 normals, 0x2 uvs, 0x8 colours, 0x10 face normals,
//! 0x1000 single / 0x2000 double precision), a NUL-terminated name
//! (version 4 only), `u64` vertex and triangle counts, positions, the
//! normals, uvs and colours the flags announce, and `u32` triangle indices.
//! The file ends with the offsets of the meshes (`u64`, or `u32` in version
//! 3) and their `u32` count. All little-endian.
//!
//! ```
//! use quasar::load::serialized::{load_serialized, write_serialized};
//! use quasar::load::mesh::MeshData;
//! use glam::Vec3;
//! let tri = MeshData {
//!     positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
//!     normals: None, uvs: None, indices: vec![[0, 1, 2]],
//! };
//! let path = std::env::temp_dir().join(format!("doc-{}.serialized", std::process::id()));
//! write_serialized(&path, &[tri.clone()]).unwrap();
//! let (back, face_normals) = load_serialized(&path, 0).unwrap();
//! assert_eq!(back, tri);
//! assert!(!face_normals);
//! # std::fs::remove_file(&path).ok();
//! ```

use super::mesh::MeshData;
use crate::error::{Error, Location, Result};
use glam::{Vec2, Vec3};
use std::io::{Read, Write};
use std::path::Path;

/// The format's magic number.
const FORMAT_HEADER: u16 = 0x041C;
const HAS_NORMALS: u32 = 0x0001;
const HAS_TEXCOORDS: u32 = 0x0002;
const HAS_COLORS: u32 = 0x0008;
const FACE_NORMALS: u32 = 0x0010;
const DOUBLE_PRECISION: u32 = 0x2000;

/// Most vertices or triangles a mesh may declare (guards allocations).
const MAX_COUNT: u64 = 1 << 31;

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::input(Location::file(path), message)
}

/// Number of meshes in a serialized file.
pub fn serialized_mesh_count(path: &Path) -> Result<usize> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, format!("cannot read: {e}")))?;
    Ok(offsets(path, &bytes)?.len())
}

/// Reads the offset table at the end of the file.
fn offsets(path: &Path, bytes: &[u8]) -> Result<Vec<usize>> {
    if bytes.len() < 8 {
        return Err(bad(path, "not a serialized mesh file (too short)"));
    }
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    if u16_at(0) != FORMAT_HEADER {
        return Err(bad(path, "not a serialized mesh file (bad header)"));
    }
    let version = u16_at(2);
    if version != 3 && version != 4 {
        return Err(bad(
            path,
            format!("unsupported serialized version {version}"),
        ));
    }
    let n = bytes.len();
    let count = u32::from_le_bytes(bytes[n - 4..].try_into().unwrap()) as usize;
    let entry = if version == 4 { 8 } else { 4 };
    let table = count
        .checked_mul(entry)
        .and_then(|t| t.checked_add(4))
        .filter(|&t| t <= n)
        .ok_or_else(|| bad(path, format!("bad mesh count {count} in the offset table")))?;
    let start = n - table;
    (0..count)
        .map(|k| {
            let p = start + k * entry;
            let off = if version == 4 {
                u64::from_le_bytes(bytes[p..p + 8].try_into().unwrap()) as usize
            } else {
                u32::from_le_bytes(bytes[p..p + 4].try_into().unwrap()) as usize
            };
            if off + 4 > start {
                return Err(bad(
                    path,
                    format!("offset of mesh {k} lies outside the file"),
                ));
            }
            Ok(off)
        })
        .collect()
}

/// Loads mesh `shape_index` of a serialized file; also says whether the
/// file asks for face normals.
pub fn load_serialized(path: &Path, shape_index: usize) -> Result<(MeshData, bool)> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, format!("cannot read: {e}")))?;
    let table = offsets(path, &bytes)?;
    let Some(&off) = table.get(shape_index) else {
        return Err(bad(
            path,
            format!(
                "shape_index {shape_index} is out of range: the file has {} mesh{}",
                table.len(),
                if table.len() == 1 { "" } else { "es" }
            ),
        ));
    };
    let head = &bytes[off..];
    if u16::from_le_bytes([head[0], head[1]]) != FORMAT_HEADER {
        return Err(bad(path, format!("mesh {shape_index}: bad header")));
    }
    let version = u16::from_le_bytes([head[2], head[3]]);
    let mut z = flate2::read::ZlibDecoder::new(&head[4..]);
    let trunc = |what: &str| {
        bad(
            path,
            format!("mesh {shape_index}: truncated or corrupt ({what})"),
        )
    };
    let mut read = |buf: &mut [u8], what: &str| z.read_exact(buf).map_err(|_| trunc(what));
    let mut b4 = [0u8; 4];
    read(&mut b4, "flags")?;
    let flags = u32::from_le_bytes(b4);
    if version == 4 {
        let mut c = [0u8; 1];
        loop {
            read(&mut c, "name")?;
            if c[0] == 0 {
                break;
            }
        }
    }
    let mut b8 = [0u8; 8];
    read(&mut b8, "vertex count")?;
    let nv = u64::from_le_bytes(b8);
    read(&mut b8, "triangle count")?;
    let nt = u64::from_le_bytes(b8);
    if nv > MAX_COUNT || nt > MAX_COUNT {
        return Err(bad(
            path,
            format!("mesh {shape_index}: too large ({nv} vertices, {nt} triangles)"),
        ));
    }
    if nt == 0 {
        return Err(bad(path, format!("mesh {shape_index} has no triangles")));
    }
    let (nv, nt) = (nv as usize, nt as usize);
    let double = flags & DOUBLE_PRECISION != 0;
    let mut floats = |count: usize, what: &str| -> Result<Vec<f32>> {
        let size = if double { 8 } else { 4 };
        let mut buf = vec![0u8; count * size];
        read(&mut buf, what)?;
        Ok(if double {
            buf.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()) as f32)
                .collect()
        } else {
            buf.chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        })
    };
    let pos = floats(3 * nv, "positions")?;
    let positions: Vec<Vec3> = pos.chunks_exact(3).map(Vec3::from_slice).collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(bad(
            path,
            format!("mesh {shape_index}: a position is not finite"),
        ));
    }
    let normals = if flags & HAS_NORMALS != 0 {
        let n = floats(3 * nv, "normals")?;
        Some(
            n.chunks_exact(3)
                .map(|c| {
                    let v = Vec3::from_slice(c).normalize_or_zero();
                    if v == Vec3::ZERO || !v.is_finite() {
                        Vec3::X
                    } else {
                        v
                    }
                })
                .collect(),
        )
    } else {
        None
    };
    let uvs = if flags & HAS_TEXCOORDS != 0 {
        let t = floats(2 * nv, "texture coordinates")?;
        Some(t.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect())
    } else {
        None
    };
    if flags & HAS_COLORS != 0 {
        floats(3 * nv, "colours")?;
    }
    let mut idx = vec![0u8; 12 * nt];
    read(&mut idx, "indices")?;
    // Reading on to the stream's end checks its Adler-32 checksum.
    let mut rest = Vec::new();
    z.read_to_end(&mut rest).map_err(|_| trunc("checksum"))?;
    let indices: Vec<[u32; 3]> = idx
        .chunks_exact(12)
        .map(|c| [0, 4, 8].map(|k| u32::from_le_bytes(c[k..k + 4].try_into().unwrap())))
        .collect();
    if let Some(bad_index) = indices.iter().flatten().find(|&&i| i as usize >= nv) {
        return Err(bad(
            path,
            format!("mesh {shape_index}: index {bad_index} out of range ({nv} vertices)"),
        ));
    }
    Ok((
        MeshData {
            positions,
            normals,
            uvs,
            indices,
        },
        flags & FACE_NORMALS != 0,
    ))
}

/// Writes meshes as a version-4 serialized file (single precision), for
/// tests and tools. The write is atomic.
pub fn write_serialized(path: &Path, meshes: &[MeshData]) -> Result<()> {
    let mut out: Vec<u8> = Vec::new();
    let mut table = Vec::new();
    for (k, m) in meshes.iter().enumerate() {
        table.push(out.len() as u64);
        out.extend_from_slice(&FORMAT_HEADER.to_le_bytes());
        out.extend_from_slice(&4u16.to_le_bytes());
        let mut body: Vec<u8> = Vec::new();
        let mut flags = 0x1000u32;
        if m.normals.is_some() {
            flags |= HAS_NORMALS;
        }
        if m.uvs.is_some() {
            flags |= HAS_TEXCOORDS;
        }
        body.extend_from_slice(&flags.to_le_bytes());
        body.extend_from_slice(format!("mesh{k}\0").as_bytes());
        body.extend_from_slice(&(m.positions.len() as u64).to_le_bytes());
        body.extend_from_slice(&(m.indices.len() as u64).to_le_bytes());
        let mut push = |v: &[f32]| {
            v.iter()
                .for_each(|x| body.extend_from_slice(&x.to_le_bytes()))
        };
        m.positions.iter().for_each(|p| push(&p.to_array()));
        if let Some(ns) = &m.normals {
            ns.iter().for_each(|n| push(&n.to_array()));
        }
        if let Some(ts) = &m.uvs {
            ts.iter().for_each(|t| push(&t.to_array()));
        }
        for t in &m.indices {
            t.iter()
                .for_each(|i| body.extend_from_slice(&i.to_le_bytes()));
        }
        let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(&body).map_err(|e| Error::io(path, e))?;
        out.extend_from_slice(&enc.finish().map_err(|e| Error::io(path, e))?);
    }
    for off in table {
        out.extend_from_slice(&off.to_le_bytes());
    }
    out.extend_from_slice(&(meshes.len() as u32).to_le_bytes());
    crate::film::image_io::atomic_write(path, |tmp| {
        std::fs::write(tmp, &out).map_err(|e| Error::io(tmp, e))
    })
}
