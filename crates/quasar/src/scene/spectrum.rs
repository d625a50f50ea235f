//! Spectra to RGB, as Mitsuba 3's RGB variants convert a `<spectrum>` given
//! as `wavelength:value` pairs or as a file when they load a scene.
//!
//! The spectrum is linearly interpolated between its samples (zero outside
//! them), integrated against the CIE 1931 colour matching functions by a
//! 1000-point rule over 360–830 nm, normalized by ∫ȳ and taken from XYZ to
//! linear sRGB. Reflectance-like parameters are weighted by the D65
//! illuminant (so that a flat spectrum of 1 is white) and clipped to [0, 1];
//! emission is not weighted and only clipped below at 0; `eta`, `k` and
//! other unbounded parameters are weighted by D65 and clipped below at 0.
//!
//! ```
//! use quasar::scene::spectrum::{spectrum_to_rgb, SpectrumUse};
//! let flat = [(360.0, 1.0), (830.0, 1.0)];
//! let white = spectrum_to_rgb(&flat, SpectrumUse::Reflectance);
//! assert!((white - glam::Vec3::ONE).abs().max_element() < 0.01);
//! ```

use super::cie_tables::{CIE_MAX, CIE_MIN, CIE_TABLE, CIE_Y_NORMALIZATION};
use crate::error::{Error, Location, Result};
use glam::{DVec3, Vec3};
use std::path::Path;

/// What a spectrum describes, which decides how it becomes RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumUse {
    /// Emitted radiance, intensity, irradiance: no white point, ≥ 0.
    Emission,
    /// A reflectance or other [0, 1] quantity: D65-weighted, clipped to [0, 1].
    Reflectance,
    /// An unbounded non-emissive quantity (`eta`, `k`): D65-weighted, ≥ 0.
    Unbounded,
}

/// Number of points of Mitsuba's integration rule.
const STEPS: usize = 1000;

/// The CIE table (x̄, ȳ, z̄, D65) at wavelength `w` in [360, 830] nm, linearly
/// interpolated between the nanometre samples.
fn cie_at(w: f64) -> [f64; 4] {
    let x = (w - CIE_MIN).clamp(0.0, CIE_MAX - CIE_MIN);
    let i = (x.floor() as usize).min(CIE_TABLE.len() - 2);
    let t = x - i as f64;
    let (a, b) = (CIE_TABLE[i], CIE_TABLE[i + 1]);
    std::array::from_fn(|k| (1.0 - t) * a[k] as f64 + t * b[k] as f64)
}

/// CIE XYZ to linear sRGB (Rec. 709 primaries, D65 white), Mitsuba's matrix.
pub fn xyz_to_srgb(xyz: DVec3) -> DVec3 {
    DVec3::new(
        3.240479 * xyz.x - 1.53715 * xyz.y - 0.498535 * xyz.z,
        -0.969256 * xyz.x + 1.875991 * xyz.y + 0.041556 * xyz.z,
        0.055648 * xyz.x - 0.204043 * xyz.y + 1.057311 * xyz.z,
    )
}

/// The linear sRGB colour of the piecewise-linear spectrum through `samples`
/// (wavelength in nm, value; wavelengths increasing), for the given use.
pub fn spectrum_to_rgb(samples: &[(f32, f32)], usage: SpectrumUse) -> Vec3 {
    if samples.is_empty() {
        return Vec3::ZERO;
    }
    if samples.len() == 1 {
        // One sample: a constant (Mitsuba needs two; be lenient).
        return Vec3::splat(samples[0].1);
    }
    let (lo, hi) = (samples[0].0 as f64, samples[samples.len() - 1].0 as f64);
    let d65 = usage != SpectrumUse::Emission;
    let mut xyz = DVec3::ZERO;
    for i in 0..STEPS {
        let w = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        if w < lo || w > hi {
            continue;
        }
        let j = samples
            .partition_point(|&(x, _)| (x as f64) <= w)
            .clamp(1, samples.len() - 1);
        let ((x0, y0), (x1, y1)) = (samples[j - 1], samples[j]);
        let (x0, y0, x1, y1) = (x0 as f64, y0 as f64, x1 as f64, y1 as f64);
        let mut y = y0 + (y1 - y0) * (w - x0) / (x1 - x0);
        let c = cie_at(w);
        if d65 {
            y *= c[3];
        }
        xyz += DVec3::new(c[0], c[1], c[2]) * y;
    }
    xyz *= (CIE_MAX - CIE_MIN) / STEPS as f64 * CIE_Y_NORMALIZATION;
    let rgb = xyz_to_srgb(xyz);
    let rgb = match usage {
        SpectrumUse::Reflectance => rgb.clamp(DVec3::ZERO, DVec3::ONE),
        _ => rgb.max(DVec3::ZERO),
    };
    rgb.as_vec3()
}

/// Reads a spectrum file as Mitsuba does: one `wavelength value` pair per
/// line, `#` comments and blank lines ignored, wavelengths increasing.
pub fn read_spectrum_file(path: &Path) -> Result<Vec<(f32, f32)>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(Location::file(path), format!("cannot read spectrum: {e}")))?;
    let mut out: Vec<(f32, f32)> = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = || {
            Error::input(
                Location::file(path),
                format!("line {}: expected 'wavelength value', got '{line}'", k + 1),
            )
        };
        let mut it = line.split_whitespace();
        let w: f32 = it.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        let v: f32 = it.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        if it.next().is_some() || !w.is_finite() || !v.is_finite() {
            return Err(bad());
        }
        if let Some(&(prev, _)) = out.last() {
            if w <= prev {
                return Err(Error::input(
                    Location::file(path),
                    format!(
                        "line {}: wavelengths must increase ({w} after {prev})",
                        k + 1
                    ),
                ));
            }
        }
        out.push((w, v));
    }
    if out.len() < 2 {
        return Err(Error::input(
            Location::file(path),
            "a spectrum file needs at least two samples",
        ));
    }
    Ok(out)
}
