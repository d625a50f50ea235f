//! A heat map of samples per pixel with a colour bar, to show where an
//! adaptive render spent its samples.
//!
//! Colours follow the viridis map (van der Walt & Smith, matplotlib), on a
//! log₂ scale of the sample count from the fewest to the most samples (a
//! linear scale when they are equal); the bar on the right is labelled with
//! the fewest, the most and the powers of two between them.
//!
//! ```
//! use quasar::film::spp_map::spp_heat_map;
//! let counts = [4u64, 8, 16, 64];
//! let img = spp_heat_map(&counts, 2, 2);
//! assert!(img.width > 2 && img.height >= 2);
//! // The pixel with the most samples is the brightest (yellow) end.
//! let (lo, hi) = (img.pixels[0], img.pixels[img.width + 1]);
//! assert!(hi[1] > lo[1]);
//! ```

use super::image_io::{srgb_eotf, RgbImage};

/// Viridis at nine evenly spaced points (sRGB, 0–255).
const VIRIDIS: [[f32; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// 3×5 digit glyphs, one row of three bits per entry, top row first.
const DIGITS: [[u8; 5]; 10] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
];

const SCALE: usize = 2;
const GAP: usize = 6;
const BAR: usize = 14;
const LABEL_GAP: usize = 4;

/// The colour of `t ∈ [0, 1]` as linear RGB (so that the sRGB encoding of a
/// PNG shows the viridis colour).
pub fn viridis(t: f32) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f32;
    let mut c = [0.0; 3];
    for (k, ck) in c.iter_mut().enumerate() {
        let v = VIRIDIS[i][k] + f * (VIRIDIS[i + 1][k] - VIRIDIS[i][k]);
        *ck = srgb_eotf(v / 255.0);
    }
    c
}

/// The heat map of `counts` (row-major, `width × height`) with a labelled
/// colour bar to its right, as linear RGB for [`super::image_io::write_png`]
/// at exposure 0.
pub fn spp_heat_map(counts: &[u64], width: usize, height: usize) -> RgbImage {
    assert_eq!(counts.len(), width * height);
    let lo = counts.iter().copied().min().unwrap_or(0);
    let hi = counts.iter().copied().max().unwrap_or(0);
    let log = lo > 0 && hi > lo;
    let to_t = |n: u64| -> f32 {
        if hi == lo {
            0.5
        } else if log {
            ((n as f64 / lo as f64).log2() / (hi as f64 / lo as f64).log2()) as f32
        } else {
            ((n - lo) as f64 / (hi - lo) as f64) as f32
        }
    };
    let digits_w = |n: u64| n.to_string().len() * 4 * SCALE;
    let label_w = digits_w(hi).max(digits_w(lo));
    let glyph_h = 5 * SCALE;
    let out_w = width + GAP + BAR + LABEL_GAP + label_w + 2;
    let out_h = height.max(4 * glyph_h);
    let white = [1.0f32; 3];
    let mut img = RgbImage {
        width: out_w,
        height: out_h,
        pixels: vec![white; out_w * out_h],
    };
    for y in 0..height {
        for x in 0..width {
            img.pixels[y * out_w + x] = viridis(to_t(counts[y * width + x]));
        }
    }
    // The bar: top = most samples.
    let bar_x = width + GAP;
    let bar_h = out_h;
    for y in 0..bar_h {
        let t = 1.0 - y as f32 / (bar_h - 1).max(1) as f32;
        for x in bar_x..bar_x + BAR {
            img.pixels[y * out_w + x] = viridis(t);
        }
    }
    // Labels: the extremes, and powers of two between them (log scale).
    let mut ticks = vec![lo, hi];
    if log {
        let mut p = lo.next_power_of_two();
        while p < hi {
            if p > lo {
                ticks.push(p);
            }
            p *= 2;
        }
    }
    ticks.sort_unstable();
    ticks.dedup();
    // The extremes first, then the powers of two that do not overlap a
    // label already drawn.
    ticks.sort_by_key(|&n| (n != hi && n != lo, n));
    let label_x = bar_x + BAR + LABEL_GAP;
    let mut drawn: Vec<usize> = Vec::new();
    for &n in &ticks {
        let cy = ((1.0 - to_t(n)) * (bar_h - 1) as f32).round() as usize;
        let y = cy.saturating_sub(glyph_h / 2).min(out_h - glyph_h);
        if drawn.iter().any(|&d| y.abs_diff(d) < glyph_h + 2) {
            continue;
        }
        draw_number(&mut img, label_x, y, n);
        // A tick mark on the bar.
        for x in bar_x + BAR - 3..bar_x + BAR {
            img.pixels[cy.min(out_h - 1) * out_w + x] = [0.0; 3];
        }
        drawn.push(y);
    }
    img
}

fn draw_number(img: &mut RgbImage, x0: usize, y0: usize, n: u64) {
    for (k, ch) in n.to_string().bytes().enumerate() {
        let glyph = DIGITS[(ch - b'0') as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    for dy in 0..SCALE {
                        for dx in 0..SCALE {
                            let x = x0 + (k * 4 + col) * SCALE + dx;
                            let y = y0 + row * SCALE + dy;
                            if x < img.width && y < img.height {
                                img.pixels[y * img.width + x] = [0.0; 3];
                            }
                        }
                    }
                }
            }
        }
    }
}
