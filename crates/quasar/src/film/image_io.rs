//! Reading and writing images: OpenEXR, PNG and PFM.
//!
//! Two in-memory forms are used:
//!
//! - [`ChannelImage`]: a set of named channels (`"R"`, `"G"`, `"B"`,
//!   `"variance.R"`, `"spp"`, ...) of `f32` or `u32` samples, for EXR files
//!   holding more than colour;
//! - [`RgbImage`]: linear RGB, for textures, environment maps and the
//!   rendered picture.
//!
//! Both store pixels row-major with the top row first, whatever the file
//! format's own row order (PFM stores its rows bottom to top).
//!
//! Every writer goes through [`atomic_write`]: the file appears under its
//! name complete or not at all. Readers report a missing, unreadable or
//! malformed file as [`Error::Input`] located at the file; writers report a
//! failure to write as [`Error::Io`].
//!
//! ```
//! use quasar::film::image_io::{read_pfm, write_pfm, RgbImage};
//!
//! let dir = std::env::temp_dir().join(format!("quasar-image-io-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("tiny.pfm");
//!
//! let image = RgbImage {
//!     width: 2,
//!     height: 2,
//!     pixels: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.5, 0.5]],
//! };
//! write_pfm(&path, &image).unwrap();
//! let back = read_pfm(&path).unwrap();
//! assert_eq!(back, image);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::ffi::OsStr;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Cursor, Write};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image, Layer,
    LayerAttributes, LineOrder, MetaData, ReadChannels, ReadLayers, SmallVec, Text, Vec2,
    WritableImage,
};

use crate::error::{Error, Location, Result};

/// The most samples (pixels × channels) an EXR file may declare before it is
/// refused as implausible, so that a corrupt header cannot make the reader
/// try to allocate terabytes.
const MAX_EXR_SAMPLES: usize = 1 << 31;

/// The most bytes the PNG decoder may allocate.
const MAX_PNG_ALLOC: u64 = 1 << 32;

/// The first four bytes of every OpenEXR file.
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// The first eight bytes of every PNG file.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Pixel data of one channel, one sample per pixel, row-major, top row
/// first.
#[derive(Debug, Clone, PartialEq)]
pub enum ChannelData {
    /// 32-bit float samples (half-float channels are widened to these when
    /// read).
    F32(Vec<f32>),
    /// 32-bit unsigned integer samples (sample counts, ids).
    U32(Vec<u32>),
}

impl ChannelData {
    /// The number of samples.
    pub fn len(&self) -> usize {
        match self {
            ChannelData::F32(v) => v.len(),
            ChannelData::U32(v) => v.len(),
        }
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The samples as `f32` (integers converted by value).
    pub fn to_f32(&self) -> Vec<f32> {
        match self {
            ChannelData::F32(v) => v.clone(),
            ChannelData::U32(v) => v.iter().map(|&x| x as f32).collect(),
        }
    }
}

/// An image as a set of named channels (`"R"`, `"G"`, `"B"`, `"A"`,
/// `"variance.R"`, `"spp"`, `"sum.R.0"`, ...), each row-major with the top
/// row first and `width * height` samples long.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The channels, by name. Their order carries no meaning: EXR files
    /// store channels sorted by name.
    pub channels: Vec<(String, ChannelData)>,
}

impl ChannelImage {
    /// The channel called `name`, if there is one.
    pub fn channel(&self, name: &str) -> Option<&ChannelData> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, data)| data)
    }
}

/// A linear RGB image, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` pixels, row after row from the top.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// A black image of the given size.
    pub fn new(width: usize, height: usize) -> Self {
        RgbImage {
            width,
            height,
            pixels: vec![[0.0; 3]; width * height],
        }
    }
}

// ---------------------------------------------------------------------------
// sRGB

/// The sRGB opto-electronic transfer function (linear to encoded), the exact
/// piecewise curve of IEC 61966-2-1: `12.92 x` up to `x = 0.0031308`,
/// `1.055 x^(1/2.4) - 0.055` above. Does not clamp; values below zero follow
/// the linear segment.
pub fn srgb_oetf(linear: f32) -> f32 {
    let x = f64::from(linear);
    let y = if x <= 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    y as f32
}

/// The sRGB electro-optical transfer function (encoded to linear), the
/// inverse of [`srgb_oetf`]: `x / 12.92` up to `x = 0.04045`,
/// `((x + 0.055) / 1.055)^2.4` above. Does not clamp.
pub fn srgb_eotf(encoded: f32) -> f32 {
    let x = f64::from(encoded);
    let y = if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    };
    y as f32
}

// ---------------------------------------------------------------------------
// Atomic writes

/// Writes a file atomically: `write` is called with the path of a temporary
/// file in the same directory as `path` (its name starts with `.` and ends
/// in `path`'s extension, so that writers that pick the format by extension
/// work), which is then flushed to disk and renamed over `path`.
///
/// On any error, or if `write` panics, the temporary file is removed and an
/// existing file at `path` is left untouched. An [`Error::Io`] that `write`
/// reports about the temporary file is reported about `path` instead. The
/// directory must exist; failing to create the temporary file, to sync it or
/// to rename it is an [`Error::Io`].
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);

    let stem = match path.file_stem() {
        Some(stem) if path.file_name().is_some() => stem.to_string_lossy().into_owned(),
        _ => return Err(Error::io(path, "not a file name")),
    };
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let extension = path.extension().map(OsStr::to_string_lossy);

    // Reserve a fresh name, so that concurrent writers never share one.
    let mut attempt = 0;
    let tmp = loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = format!(".{stem}.{}-{n}.tmp", std::process::id());
        if let Some(ext) = &extension {
            name.push('.');
            name.push_str(ext);
        }
        let candidate = dir.join(name);
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(_) => break candidate,
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 100 => attempt += 1,
            Err(e) => {
                return Err(Error::io(
                    path,
                    format!("cannot create a file in {}: {e}", dir.display()),
                ))
            }
        }
    };
    let mut guard = TempFile {
        path: tmp,
        keep: false,
    };

    write(&guard.path).map_err(|err| match err {
        Error::Io { path: p, message } if p == guard.path => Error::Io {
            path: path.to_path_buf(),
            message,
        },
        other => other,
    })?;

    OpenOptions::new()
        .write(true)
        .open(&guard.path)
        .and_then(|f| f.sync_all())
        .map_err(|e| Error::io(path, format!("cannot sync: {e}")))?;
    fs::rename(&guard.path, path).map_err(|e| Error::io(path, format!("cannot replace: {e}")))?;
    guard.keep = true;

    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        // Best effort: makes the rename itself durable.
        let _ = d.sync_all();
    }
    Ok(())
}

/// Removes the temporary file of [`atomic_write`] unless told to keep it.
struct TempFile {
    path: PathBuf,
    keep: bool,
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.keep {
            let _ = fs::remove_file(&self.path);
        }
    }
}

// ---------------------------------------------------------------------------
// Shared helpers

/// An [`Error::Input`] located at `path`.
fn bad_input(path: &Path, message: impl Into<String>) -> Error {
    Error::input(Location::file(path), message)
}

/// Reads a whole input file, refusing missing, unreadable and empty files.
fn read_input(path: &Path) -> Result<Vec<u8>> {
    let bytes = fs::read(path).map_err(|e| {
        let what = match e.kind() {
            io::ErrorKind::NotFound => "file not found".to_string(),
            _ => format!("cannot read file: {e}"),
        };
        bad_input(path, what)
    })?;
    if bytes.is_empty() {
        return Err(bad_input(path, "file is empty"));
    }
    Ok(bytes)
}

/// The lower-case extension of `path`, if any.
fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

/// An error for an unknown image extension.
fn unknown_format(path: &Path) -> Error {
    let what = match extension(path) {
        Some(ext) => format!("unknown image format '.{ext}'"),
        None => "image file name has no extension".to_string(),
    };
    bad_input(path, format!("{what} (expected .exr, .png or .pfm)"))
}

/// Checks the size of an image to be written.
fn check_size(path: &Path, width: usize, height: usize, len: usize, what: &str) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::io(
            path,
            format!("cannot write an empty {width}×{height} image"),
        ));
    }
    if width.checked_mul(height) != Some(len) {
        return Err(Error::io(
            path,
            format!(
                "{what} has {len} samples, expected {width}×{height} = {}",
                width.saturating_mul(height)
            ),
        ));
    }
    Ok(())
}

/// Creates `tmp` and writes `bytes` into it.
fn write_bytes(tmp: &Path, bytes: &[u8]) -> Result<()> {
    let mut file = File::create(tmp).map_err(|e| Error::io(tmp, e))?;
    file.write_all(bytes).map_err(|e| Error::io(tmp, e))
}

// ---------------------------------------------------------------------------
// EXR

/// Writes an OpenEXR file: one part, scan lines, ZIP compression, `f32`
/// channels as float and `u32` channels as uint, with the channel names as
/// given (`R`, `G`, `B` at the top level are what viewers show;
/// `variance.R`-style names are extra channels of the same part).
///
/// The write is atomic (see [`atomic_write`]). A channel whose length is not
/// `width * height`, a repeated or empty name, or a name with characters
/// outside Latin-1 is an [`Error::Io`] and nothing is written.
pub fn write_exr(path: &Path, image: &ChannelImage) -> Result<()> {
    if image.channels.is_empty() {
        return Err(Error::io(
            path,
            "cannot write an EXR image with no channels",
        ));
    }
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (i, (name, data)) in image.channels.iter().enumerate() {
        check_size(
            path,
            image.width,
            image.height,
            data.len(),
            &format!("channel '{name}'"),
        )?;
        if name.is_empty() || name.len() > 255 {
            return Err(Error::io(
                path,
                format!("invalid EXR channel name '{name}'"),
            ));
        }
        if image.channels[..i].iter().any(|(n, _)| n == name) {
            return Err(Error::io(path, format!("channel '{name}' given twice")));
        }
        let text = Text::new_or_none(name)
            .ok_or_else(|| Error::io(path, format!("invalid EXR channel name '{name}'")))?;
        let samples = match data {
            ChannelData::F32(v) => FlatSamples::F32(v.clone()),
            ChannelData::U32(v) => FlatSamples::U32(v.clone()),
        };
        list.push(AnyChannel::new(text, samples));
    }
    let layer = Layer::new(
        Vec2(image.width, image.height),
        LayerAttributes::default(),
        Encoding {
            compression: Compression::ZIP16,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        AnyChannels::sort(list),
    );
    let exr_image = Image::from_layer(layer);

    atomic_write(path, |tmp| {
        let file = File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        exr_image
            .write()
            .to_unbuffered(file)
            .map_err(|e| Error::io(tmp, format!("cannot write EXR: {e}")))
    })
}

/// Reads an OpenEXR file: the first flat (non-deep) part, at its largest
/// resolution level, scan lines or tiles, any compression the `exr` crate
/// decodes. Half-float channels are widened to `f32`, float stay `f32`, uint
/// stay `u32`. Channel names are as stored (`R`, `variance.R`, ...), in the
/// file's (alphabetical) order. The image is the data window of that part.
///
/// Missing, unreadable, truncated and malformed files, deep-only files and
/// subsampled channels are [`Error::Input`].
pub fn read_exr(path: &Path) -> Result<ChannelImage> {
    let bytes = read_input(path)?;
    if bytes.len() < EXR_MAGIC.len() || bytes[..EXR_MAGIC.len()] != EXR_MAGIC {
        return Err(bad_input(path, "not an EXR file"));
    }

    // Check the headers before any pixel memory is allocated.
    let meta = guard_panic(path, || MetaData::read_from_buffered(&bytes[..], false))?
        .map_err(|e| exr_read_error(path, e))?;
    if meta.headers.iter().all(|h| h.deep) {
        return Err(bad_input(path, "deep EXR images are not supported"));
    }
    for header in meta.headers.iter() {
        let size = header.layer_size;
        let samples = size
            .width()
            .checked_mul(size.height())
            .and_then(|n| n.checked_mul(header.channels.list.len()));
        if !matches!(samples, Some(n) if n <= MAX_EXR_SAMPLES) {
            return Err(bad_input(
                path,
                format!(
                    "EXR image too large: {}×{} pixels with {} channels",
                    size.width(),
                    size.height(),
                    header.channels.list.len()
                ),
            ));
        }
        if let Some(c) = header
            .channels
            .list
            .iter()
            .find(|c| c.sampling != Vec2(1, 1))
        {
            return Err(bad_input(
                path,
                format!(
                    "EXR channel '{}' is subsampled {}×{}, which is not supported",
                    c.name,
                    c.sampling.x(),
                    c.sampling.y()
                ),
            ));
        }
    }

    let image = guard_panic(path, || {
        exr::image::read::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(Cursor::new(&bytes[..]))
    })?
    .map_err(|e| exr_read_error(path, e))?;

    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let mut channels = Vec::with_capacity(layer.channel_data.list.len());
    for channel in layer.channel_data.list {
        let name = channel.name.to_string();
        let data = match channel.sample_data {
            FlatSamples::F16(v) => ChannelData::F32(v.iter().map(|x| x.to_f32()).collect()),
            FlatSamples::F32(v) => ChannelData::F32(v),
            FlatSamples::U32(v) => ChannelData::U32(v),
        };
        if data.len() != width * height {
            return Err(bad_input(
                path,
                format!("EXR channel '{name}' has the wrong number of samples"),
            ));
        }
        channels.push((name, data));
    }
    Ok(ChannelImage {
        width,
        height,
        channels,
    })
}

/// Runs a decoder, turning a panic on malformed data into an error.
fn guard_panic<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    panic::catch_unwind(AssertUnwindSafe(f))
        .map_err(|_| bad_input(path, "malformed EXR file (the decoder failed)"))
}

/// Turns an error of the `exr` crate while reading into an [`Error::Input`].
fn exr_read_error(path: &Path, err: exr::error::Error) -> Error {
    let message = match err {
        exr::error::Error::Io(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
            "EXR file truncated".to_string()
        }
        exr::error::Error::Io(e) => format!("cannot read EXR: {e}"),
        // The `exr` crate reports an unexpected end of file this way.
        exr::error::Error::Invalid(m) if m == "reference to missing bytes" => {
            "EXR file truncated".to_string()
        }
        exr::error::Error::Invalid(m) => format!("malformed EXR file: {m}"),
        exr::error::Error::NotSupported(m) => format!("unsupported EXR feature: {m}"),
        exr::error::Error::Aborted => "reading the EXR file was aborted".to_string(),
    };
    bad_input(path, message)
}

/// Picks the colour of an EXR image: `R`, `G`, `B`, else `Y` as grey; where
/// those are missing at the top level, the first layer (`name.R`, ...) that
/// has them.
fn rgb_from_channels(path: &Path, image: &ChannelImage) -> Result<RgbImage> {
    let find = |name: &str| image.channel(name);
    let rgb_of = |prefix: &str| -> Option<[&ChannelData; 3]> {
        Some([
            find(&format!("{prefix}R"))?,
            find(&format!("{prefix}G"))?,
            find(&format!("{prefix}B"))?,
        ])
    };
    let mut prefixes: Vec<String> = vec![String::new()];
    for (name, _) in &image.channels {
        if let Some(dot) = name.rfind('.') {
            let prefix = name[..=dot].to_string();
            if !prefixes.contains(&prefix) {
                prefixes.push(prefix);
            }
        }
    }
    prefixes[1..].sort();

    let n = image.width * image.height;
    if let Some([r, g, b]) = prefixes.iter().find_map(|p| rgb_of(p)) {
        let (r, g, b) = (r.to_f32(), g.to_f32(), b.to_f32());
        let pixels = (0..n).map(|i| [r[i], g[i], b[i]]).collect();
        return Ok(RgbImage {
            width: image.width,
            height: image.height,
            pixels,
        });
    }
    if let Some(y) = prefixes.iter().find_map(|p| find(&format!("{p}Y"))) {
        let pixels = y.to_f32().into_iter().map(|v| [v, v, v]).collect();
        return Ok(RgbImage {
            width: image.width,
            height: image.height,
            pixels,
        });
    }
    let names: Vec<&str> = image.channels.iter().map(|(n, _)| n.as_str()).collect();
    Err(bad_input(
        path,
        format!(
            "EXR image has no R, G, B or Y channels (it has: {})",
            names.join(", ")
        ),
    ))
}

// ---------------------------------------------------------------------------
// PNG

/// Writes an 8-bit sRGB PNG: each value is multiplied by `2^exposure`,
/// clamped to [0, 1] (NaN becomes 0), encoded with [`srgb_oetf`] and
/// rounded to the nearest of 256 levels. The write is atomic.
pub fn write_png(path: &Path, image: &RgbImage, exposure: f32) -> Result<()> {
    check_size(path, image.width, image.height, image.pixels.len(), "image")?;
    let (width, height) = match (u32::try_from(image.width), u32::try_from(image.height)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => return Err(Error::io(path, "image too large for PNG")),
    };
    let scale = exposure.exp2();
    let encode = |v: f32| -> u8 {
        let v = v * scale;
        let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        (srgb_oetf(v) * 255.0).round() as u8
    };
    let bytes: Vec<u8> = image.pixels.iter().flat_map(|p| p.map(encode)).collect();

    atomic_write(path, |tmp| {
        use image::ImageEncoder;
        let file = File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let mut out = BufWriter::new(file);
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&bytes, width, height, image::ExtendedColorType::Rgb8)
            .map_err(|e| Error::io(tmp, format!("cannot write PNG: {e}")))?;
        out.flush().map_err(|e| Error::io(tmp, e))
    })
}

/// Reads a PNG (8 or 16 bits, grey, grey + alpha, RGB, RGBA or palette) as
/// linear RGB: grey is copied to all three channels, alpha is dropped and
/// values are decoded with [`srgb_eotf`] (the file is taken to be sRGB,
/// whatever gamma it declares).
pub fn read_png(path: &Path) -> Result<RgbImage> {
    read_png_with(path, true)
}

/// Reads a PNG as [`read_png`] does but keeps the stored values (divided by
/// 255 or 65535) without sRGB decoding: Mitsuba's `raw` textures.
pub fn read_png_encoded(path: &Path) -> Result<RgbImage> {
    read_png_with(path, false)
}

fn read_png_with(path: &Path, decode: bool) -> Result<RgbImage> {
    let eotf = |x: f32| if decode { srgb_eotf(x) } else { x };
    let bytes = read_input(path)?;
    if bytes.len() < PNG_SIGNATURE.len() || bytes[..PNG_SIGNATURE.len()] != PNG_SIGNATURE {
        return Err(bad_input(path, "not a PNG file"));
    }
    let mut reader =
        image::ImageReader::with_format(Cursor::new(&bytes[..]), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_PNG_ALLOC);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| png_read_error(path, e))?;

    let width = decoded.width() as usize;
    let height = decoded.height() as usize;
    let color = decoded.color();
    let pixels = if color.bytes_per_pixel() / color.channel_count() > 1 {
        decoded
            .to_rgb16()
            .pixels()
            .map(|p| p.0.map(|v| eotf(f32::from(v) / 65535.0)))
            .collect()
    } else {
        let table: Vec<f32> = (0..=255u8).map(|v| eotf(f32::from(v) / 255.0)).collect();
        decoded
            .to_rgb8()
            .pixels()
            .map(|p| p.0.map(|v| table[usize::from(v)]))
            .collect()
    };
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

/// Turns an error of the `image` crate while reading into an
/// [`Error::Input`].
fn png_read_error(path: &Path, err: image::ImageError) -> Error {
    use image::ImageError;
    let message = match err {
        ImageError::IoError(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
            "PNG file truncated".to_string()
        }
        ImageError::Limits(e) => format!("PNG image too large: {e}"),
        ImageError::Unsupported(e) => format!("unsupported PNG: {e}"),
        ImageError::Decoding(e) => {
            let text = e.to_string();
            if text.to_ascii_lowercase().contains("eof") || text.contains("end of") {
                format!("PNG file truncated ({text})")
            } else {
                format!("malformed PNG file: {text}")
            }
        }
        other => format!("cannot read PNG: {other}"),
    };
    bad_input(path, message)
}

// ---------------------------------------------------------------------------
// PFM

/// Writes a colour PFM: header `PF`, width and height, scale `-1`
/// (little-endian), then 32-bit floats with the rows bottom to top, as the
/// format has them. Values are stored bit for bit. The write is atomic.
pub fn write_pfm(path: &Path, image: &RgbImage) -> Result<()> {
    check_size(path, image.width, image.height, image.pixels.len(), "image")?;
    let header = format!("PF\n{} {}\n-1.0\n", image.width, image.height);
    let mut bytes = Vec::with_capacity(header.len() + image.pixels.len() * 12);
    bytes.extend_from_slice(header.as_bytes());
    for row in image.pixels.chunks_exact(image.width).rev() {
        for pixel in row {
            for v in pixel {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    atomic_write(path, |tmp| write_bytes(tmp, &bytes))
}

/// Reads a PFM: `PF` (colour) or `Pf` (grey, copied to all three channels),
/// little-endian (negative scale) or big-endian (positive scale), rows
/// bottom to top in the file and top first in the result. Where the scale's
/// magnitude is not 1 the values are multiplied by it, as pbrt does.
pub fn read_pfm(path: &Path) -> Result<RgbImage> {
    let bytes = read_input(path)?;
    let bad = |m: String| bad_input(path, m);
    let mut pos = 0;

    let magic = pfm_token(&bytes, &mut pos);
    let channels = match magic {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err(bad("not a PFM file".to_string())),
    };
    let mut dimension = |what: &str| -> Result<usize> {
        let token = pfm_token(&bytes, &mut pos);
        std::str::from_utf8(token)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|&n| n > 0)
            .ok_or_else(|| {
                bad(format!(
                    "invalid PFM {what} '{}'",
                    String::from_utf8_lossy(token)
                ))
            })
    };
    let width = dimension("width")?;
    let height = dimension("height")?;
    let token = pfm_token(&bytes, &mut pos);
    let scale = std::str::from_utf8(token)
        .ok()
        .and_then(|s| s.parse::<f32>().ok())
        .filter(|s| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            bad(format!(
                "invalid PFM scale '{}'",
                String::from_utf8_lossy(token)
            ))
        })?;
    // Exactly one whitespace byte ends the header ("\r\n" is taken as one).
    match bytes.get(pos) {
        Some(b) if b.is_ascii_whitespace() => pos += 1,
        _ => return Err(bad("PFM truncated: header not terminated".to_string())),
    }

    let expected = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels * 4))
        .ok_or_else(|| bad(format!("PFM image too large: {width}×{height}")))?;
    let mut data = &bytes[pos..];
    if bytes[pos - 1] == b'\r' && data.len() == expected + 1 && data[0] == b'\n' {
        data = &data[1..];
    }
    if data.len() < expected {
        return Err(bad(format!(
            "PFM truncated: {} of {expected} bytes",
            data.len()
        )));
    }

    let little_endian = scale < 0.0;
    let factor = scale.abs();
    let value = |chunk: &[u8]| -> f32 {
        let b = [chunk[0], chunk[1], chunk[2], chunk[3]];
        let v = if little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        if factor == 1.0 {
            v
        } else {
            v * factor
        }
    };
    let row_bytes = width * channels * 4;
    let mut pixels = Vec::with_capacity(width * height);
    for row in data[..expected].chunks_exact(row_bytes).rev() {
        for p in row.chunks_exact(channels * 4) {
            if channels == 3 {
                pixels.push([value(&p[0..4]), value(&p[4..8]), value(&p[8..12])]);
            } else {
                let v = value(p);
                pixels.push([v, v, v]);
            }
        }
    }
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

/// The next whitespace-separated token of a PFM header, leaving `pos` just
/// after it.
fn pfm_token<'a>(bytes: &'a [u8], pos: &mut usize) -> &'a [u8] {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && *pos - start < 64 {
        *pos += 1;
    }
    &bytes[start..*pos]
}

// ---------------------------------------------------------------------------
// By extension

/// Reads a linear RGB image, choosing the format by the extension (any
/// case): `.exr` takes `R`, `G`, `B` (or `Y` as grey; where the top level has
/// neither, the first layer that does), `.png` and `.pfm` as
/// [`read_png`] and [`read_pfm`]. Another extension is an [`Error::Input`].
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    match extension(path).as_deref() {
        Some("exr") => rgb_from_channels(path, &read_exr(path)?),
        Some("png") => read_png(path),
        Some("pfm") => read_pfm(path),
        Some("hdr") | Some("rgbe") | Some("pic") => read_hdr(path),
        _ => Err(unknown_format(path)),
    }
}

// ---------------------------------------------------------------------------
// Radiance HDR (RGBE)

/// Reads a Radiance `.hdr` (RGBE) image: the `#?RADIANCE`/`#?RGBE` header
/// with `FORMAT=32-bit_rle_rgbe`, a `-Y H +X W` resolution line, then flat
/// or run-length encoded scan lines (Ward, "Real Pixels", Graphics Gems II).
/// A pixel `(r, g, b, e)` is `(r, g, b) · 2^(e − 136)` (zero when `e = 0`).
/// Other orientations, truncated or malformed files are [`Error::Input`].
pub fn read_hdr(path: &Path) -> Result<RgbImage> {
    let bytes = read_input(path)?;
    let mut pos = 0usize;
    let line = |pos: &mut usize| -> Option<String> {
        let start = *pos;
        let end = bytes[start..].iter().position(|&b| b == b'\n')? + start;
        *pos = end + 1;
        Some(
            String::from_utf8_lossy(&bytes[start..end])
                .trim_end()
                .to_string(),
        )
    };
    let first = line(&mut pos).ok_or_else(|| bad_input(path, "not a Radiance HDR file"))?;
    if !first.starts_with("#?") {
        return Err(bad_input(path, "not a Radiance HDR file (no #? header)"));
    }
    loop {
        let l = line(&mut pos).ok_or_else(|| bad_input(path, "HDR header truncated"))?;
        if l.is_empty() {
            break;
        }
        if let Some(f) = l.strip_prefix("FORMAT=") {
            if f != "32-bit_rle_rgbe" {
                return Err(bad_input(path, format!("unsupported HDR format '{f}'")));
            }
        }
    }
    let res = line(&mut pos).ok_or_else(|| bad_input(path, "HDR resolution line missing"))?;
    let t: Vec<&str> = res.split_whitespace().collect();
    let (height, width) = match t.as_slice() {
        ["-Y", h, "+X", w] => (h.parse::<usize>().ok(), w.parse::<usize>().ok()),
        _ => (None, None),
    };
    let (Some(height), Some(width)) = (height, width) else {
        return Err(bad_input(
            path,
            format!("unsupported HDR resolution line '{res}' (need '-Y H +X W')"),
        ));
    };
    if width == 0 || height == 0 || width.checked_mul(height).is_none_or(|n| n > 1 << 28) {
        return Err(bad_input(path, format!("bad HDR size {width}x{height}")));
    }
    let truncated = || bad_input(path, "HDR file truncated");
    let mut rgbe = vec![[0u8; 4]; width * height];
    for y in 0..height {
        let row = &mut rgbe[y * width..(y + 1) * width];
        let head = bytes.get(pos..pos + 4).ok_or_else(truncated)?;
        let rle =
            (8..0x8000).contains(&width) && head[0] == 2 && head[1] == 2 && head[2] & 0x80 == 0;
        if rle {
            if ((head[2] as usize) << 8 | head[3] as usize) != width {
                return Err(bad_input(path, "HDR scan line width mismatch"));
            }
            pos += 4;
            for c in 0..4 {
                let mut x = 0;
                while x < width {
                    let n = *bytes.get(pos).ok_or_else(truncated)? as usize;
                    pos += 1;
                    if n > 128 {
                        let run = n - 128;
                        let v = *bytes.get(pos).ok_or_else(truncated)?;
                        pos += 1;
                        if x + run > width {
                            return Err(bad_input(path, "HDR run overflows its scan line"));
                        }
                        row[x..x + run].iter_mut().for_each(|p| p[c] = v);
                        x += run;
                    } else {
                        if n == 0 || x + n > width {
                            return Err(bad_input(path, "bad HDR run length"));
                        }
                        let src = bytes.get(pos..pos + n).ok_or_else(truncated)?;
                        row[x..x + n]
                            .iter_mut()
                            .zip(src)
                            .for_each(|(p, &v)| p[c] = v);
                        pos += n;
                        x += n;
                    }
                }
            }
        } else {
            // Flat pixels (old-style run-length records are not supported).
            for p in row.iter_mut() {
                let src = bytes.get(pos..pos + 4).ok_or_else(truncated)?;
                if src[0] == 1 && src[1] == 1 && src[2] == 1 {
                    return Err(bad_input(path, "old-style RLE HDR files are not supported"));
                }
                p.copy_from_slice(src);
                pos += 4;
            }
        }
    }
    let pixels = rgbe
        .iter()
        .map(|&[r, g, b, e]| {
            if e == 0 {
                [0.0; 3]
            } else {
                let f = 2f32.powi(e as i32 - 136);
                [r as f32 * f, g as f32 * f, b as f32 * f]
            }
        })
        .collect();
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

/// Writes a Radiance `.hdr` image with flat (not run-length encoded) scan
/// lines, atomically (for tests and tools; lossy: 8-bit mantissas).
pub fn write_hdr(path: &Path, image: &RgbImage) -> Result<()> {
    check_size(path, image.width, image.height, image.pixels.len(), "image")?;
    let mut out = format!(
        "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {} +X {}\n",
        image.height, image.width
    )
    .into_bytes();
    for p in &image.pixels {
        let m = p[0].max(p[1]).max(p[2]);
        if !(m > 1e-32) || !m.is_finite() {
            out.extend_from_slice(&[0, 0, 0, 0]);
            continue;
        }
        // m = f · 2^e with f in [0.5, 1): mantissas m / 2^e · 256.
        let e = m.log2().floor() as i32 + 1;
        let scale = 256.0 / 2f32.powi(e);
        let q = |v: f32| (v.max(0.0) * scale).min(255.0) as u8;
        out.extend_from_slice(&[q(p[0]), q(p[1]), q(p[2]), (e + 128).clamp(0, 255) as u8]);
    }
    atomic_write(path, |tmp| {
        std::fs::write(tmp, &out).map_err(|e| Error::io(tmp, e))
    })
}

/// Writes a linear RGB image, choosing the format by the extension (any
/// case): `.exr` as float `R`, `G`, `B` channels, `.png` with [`write_png`]
/// and `exposure`, `.pfm` with [`write_pfm`]. `exposure` applies to PNG
/// only: EXR and PFM keep the linear values as they are. Another extension
/// is an [`Error::Input`].
pub fn write_rgb(path: &Path, image: &RgbImage, exposure: f32) -> Result<()> {
    match extension(path).as_deref() {
        Some("exr") => {
            check_size(path, image.width, image.height, image.pixels.len(), "image")?;
            let channel = |c: usize| ChannelData::F32(image.pixels.iter().map(|p| p[c]).collect());
            let channels = ["R", "G", "B"]
                .iter()
                .enumerate()
                .map(|(c, name)| (name.to_string(), channel(c)))
                .collect();
            write_exr(
                path,
                &ChannelImage {
                    width: image.width,
                    height: image.height,
                    channels,
                },
            )
        }
        Some("png") => write_png(path, image, exposure),
        Some("pfm") => write_pfm(path, image),
        _ => Err(unknown_format(path)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 7;
    const H: usize = 5;

    /// A fresh, empty directory for one test.
    fn test_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("quasar-image-io-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The names of the files in `dir`, sorted.
    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// A 7×5 image in which every pixel differs and the top-left pixel is
    /// pure red.
    fn test_rgb() -> RgbImage {
        let mut image = RgbImage::new(W, H);
        for y in 0..H {
            for x in 0..W {
                image.pixels[y * W + x] = [
                    x as f32 / (W - 1) as f32,
                    y as f32 / (H - 1) as f32,
                    0.1 + 0.02 * (y * W + x) as f32,
                ];
            }
        }
        image.pixels[0] = [1.0, 0.0, 0.0];
        image
    }

    fn assert_input(result: Result<impl std::fmt::Debug>, path: &Path, words: &str) {
        match result {
            Err(Error::Input { location, message }) => {
                assert_eq!(location.file, path, "{message}");
                assert!(
                    message.contains(words),
                    "message '{message}' does not contain '{words}'"
                );
            }
            other => panic!("expected Error::Input about '{words}', got {other:?}"),
        }
    }

    fn assert_io(result: Result<()>, path: &Path) {
        match result {
            Err(Error::Io { path: p, message }) => assert_eq!(p, path, "{message}"),
            other => panic!("expected Error::Io, got {other:?}"),
        }
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Writes an EXR with the `exr` crate directly, for inputs this module
    /// does not write (half floats, tiles, layers).
    fn write_raw_exr(path: &Path, channels: Vec<(&str, FlatSamples)>, encoding: Encoding) {
        let list = channels
            .into_iter()
            .map(|(name, samples)| AnyChannel::new(name, samples))
            .collect();
        let layer = Layer::new(
            Vec2(W, H),
            LayerAttributes::default(),
            encoding,
            AnyChannels::sort(list),
        );
        Image::from_layer(layer).write().to_file(path).unwrap();
    }

    #[test]
    fn exr_round_trip_is_bit_exact() {
        let dir = test_dir("exr-round-trip");
        let path = dir.join("multi.exr");
        let n = W * H;
        let mut r: Vec<f32> = (0..n).map(|i| i as f32 * 0.37 - 3.0).collect();
        r[1] = f32::NAN;
        r[2] = f32::INFINITY;
        r[3] = -0.0;
        r[4] = f32::MIN_POSITIVE / 8.0; // subnormal
        r[5] = 1.0e30;
        let g: Vec<f32> = (0..n).map(|i| (i as f32).sqrt()).collect();
        let b: Vec<f32> = (0..n).map(|i| 1.0 / (i as f32 + 1.0)).collect();
        let variance: Vec<f32> = (0..n).map(|i| i as f32 * 1e-3).collect();
        let spp: Vec<u32> = (0..n).map(|i| i as u32 * 1000 + u32::MAX / 2).collect();
        let sum: Vec<f32> = (0..n).map(|i| -(i as f32)).collect();
        // Deliberately not in alphabetical order.
        let image = ChannelImage {
            width: W,
            height: H,
            channels: vec![
                ("spp".into(), ChannelData::U32(spp.clone())),
                ("R".into(), ChannelData::F32(r.clone())),
                ("variance.R".into(), ChannelData::F32(variance.clone())),
                ("G".into(), ChannelData::F32(g.clone())),
                ("B".into(), ChannelData::F32(b.clone())),
                ("sum.R.0".into(), ChannelData::F32(sum.clone())),
            ],
        };
        write_exr(&path, &image).unwrap();
        assert_eq!(dir_entries(&dir), vec!["multi.exr"]);

        let back = read_exr(&path).unwrap();
        assert_eq!((back.width, back.height), (W, H));
        let mut names: Vec<&str> = back.channels.iter().map(|(n, _)| n.as_str()).collect();
        names.sort();
        assert_eq!(names, ["B", "G", "R", "spp", "sum.R.0", "variance.R"]);
        for (name, expected) in [
            ("R", &r),
            ("G", &g),
            ("B", &b),
            ("variance.R", &variance),
            ("sum.R.0", &sum),
        ] {
            match back.channel(name) {
                Some(ChannelData::F32(v)) => assert_eq!(bits(v), bits(expected), "{name}"),
                other => panic!("channel {name}: {other:?}"),
            }
        }
        assert_eq!(back.channel("spp"), Some(&ChannelData::U32(spp)));

        // The file says float for F32 and uint for U32.
        let meta = MetaData::read_from_file(&path, true).unwrap();
        assert_eq!(meta.headers.len(), 1);
        for c in meta.headers[0].channels.list.iter() {
            let expected = if c.name.to_string() == "spp" {
                exr::prelude::SampleType::U32
            } else {
                exr::prelude::SampleType::F32
            };
            assert_eq!(c.sample_type, expected, "{}", c.name);
        }
        assert_eq!(meta.headers[0].compression, Compression::ZIP16);

        // And as RGB the top-level R, G, B are taken, top-left first.
        let rgb = read_rgb(&path).unwrap();
        assert_eq!(rgb.pixels[0][0].to_bits(), r[0].to_bits());
        assert_eq!(rgb.pixels[W * H - 1], [r[n - 1], g[n - 1], b[n - 1]]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rgb_round_trips_keep_orientation() {
        let dir = test_dir("rgb-round-trip");
        let image = test_rgb();
        for name in ["a.exr", "a.pfm", "a.png", "b.EXR"] {
            let path = dir.join(name);
            write_rgb(&path, &image, 0.0).unwrap();
            let back = read_rgb(&path).unwrap();
            assert_eq!((back.width, back.height), (W, H), "{name}");
            if name.ends_with(".png") {
                for (a, b) in back.pixels.iter().zip(&image.pixels) {
                    for c in 0..3 {
                        let d = (srgb_oetf(a[c]) - srgb_oetf(b[c])).abs();
                        assert!(d <= 0.5 / 255.0 + 1e-6, "{name}: {a:?} vs {b:?}");
                    }
                }
            } else {
                assert_eq!(back, image, "{name}");
            }
            // The top-left pixel stays top-left: pure red.
            assert_eq!(back.pixels[0], [1.0, 0.0, 0.0], "{name}");
            // The bottom-right pixel has the largest green and blue.
            let last = back.pixels[W * H - 1];
            assert!(last[1] > 0.99 && last[0] > 0.99, "{name}: {last:?}");
        }
        assert_eq!(dir_entries(&dir), vec!["a.exr", "a.pfm", "a.png", "b.EXR"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pfm_layout_follows_the_format() {
        let dir = test_dir("pfm-layout");
        let path = dir.join("layout.pfm");
        let mut image = test_rgb();
        image.pixels[1] = [f32::NAN, f32::NEG_INFINITY, -0.0];
        write_pfm(&path, &image).unwrap();
        let bytes = fs::read(&path).unwrap();
        let header = b"PF\n7 5\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + W * H * 12);
        // The first stored row is the bottom one.
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first, image.pixels[(H - 1) * W][0]);
        let back = read_pfm(&path).unwrap();
        let flat = |im: &RgbImage| -> Vec<u32> {
            im.pixels.iter().flatten().map(|v| v.to_bits()).collect()
        };
        assert_eq!(flat(&back), flat(&image));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pfm_reads_grey_big_endian_and_scale() {
        let dir = test_dir("pfm-variants");
        // Grey, big-endian, 3×2: rows bottom to top are [1 2 3], [4 5 6].
        let path = dir.join("grey.pfm");
        let mut bytes = b"Pf\n3 2\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        fs::write(&path, &bytes).unwrap();
        let image = read_pfm(&path).unwrap();
        assert_eq!((image.width, image.height), (3, 2));
        assert_eq!(image.pixels[0], [4.0; 3]);
        assert_eq!(image.pixels[2], [6.0; 3]);
        assert_eq!(image.pixels[3], [1.0; 3]);

        // Colour, little-endian, scale magnitude 2, odd header spacing.
        let path = dir.join("scaled.pfm");
        let mut bytes = b"PF 1  1\n-2.000000\n".to_vec();
        for v in [0.5f32, 1.0, 1.5] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        fs::write(&path, &bytes).unwrap();
        assert_eq!(read_pfm(&path).unwrap().pixels, vec![[1.0, 2.0, 3.0]]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn srgb_curve_matches_the_standard() {
        let oetf = |x: f64| {
            if x <= 0.0031308 {
                12.92 * x
            } else {
                1.055 * x.powf(1.0 / 2.4) - 0.055
            }
        };
        for x in [0.0f64, 0.0031308, 0.5, 1.0] {
            let got = f64::from(srgb_oetf(x as f32));
            assert!((got - oetf(x)).abs() < 1e-6, "oetf({x}) = {got}");
        }
        assert_eq!(srgb_oetf(0.0), 0.0);
        assert!((srgb_oetf(0.0031308) - 0.040449936).abs() < 1e-7);
        assert!((srgb_oetf(0.5) - 0.735_357).abs() < 1e-6);
        assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(srgb_eotf(0.0), 0.0);
        assert!((srgb_eotf(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_eotf(0.04045) - 0.04045 / 12.92).abs() < 1e-7);
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            assert!((srgb_eotf(srgb_oetf(x)) - x).abs() < 1e-5, "{x}");
        }
    }

    #[test]
    fn png_exposure_clamp_and_rounding() {
        let dir = test_dir("png-exposure");
        let path = dir.join("e.png");
        let image = RgbImage {
            width: 3,
            height: 1,
            pixels: vec![
                [0.25, 0.125, 1.0],
                [f32::NAN, -1.0, f32::INFINITY],
                [0.0031308 / 4.0, 0.5 / 4.0, 0.1],
            ],
        };
        write_png(&path, &image, 2.0).unwrap();
        let decoded = image::open(&path).unwrap().to_rgb8();
        let raw: Vec<[u8; 3]> = decoded.pixels().map(|p| p.0).collect();
        let level = |x: f32| (srgb_oetf(x) * 255.0).round() as u8;
        assert_eq!(raw[0], [255, level(0.5), 255]);
        assert_eq!(raw[1], [0, 0, 255]);
        assert_eq!(raw[2], [level(0.0031308), level(0.5), level(0.4)]);
        assert_eq!(level(0.5), 188);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_reads_grey_alpha_and_16_bit() {
        use image::{ExtendedColorType, ImageEncoder};
        let dir = test_dir("png-kinds");
        let encode = |name: &str, data: &[u8], color: ExtendedColorType| -> PathBuf {
            let path = dir.join(name);
            let file = File::create(&path).unwrap();
            image::codecs::png::PngEncoder::new(file)
                .write_image(data, 2, 1, color)
                .unwrap();
            path
        };
        let grey = encode("grey.png", &[0, 255], ExtendedColorType::L8);
        let grey = read_png(&grey).unwrap();
        assert_eq!(grey.pixels, vec![[0.0; 3], [1.0; 3]]);

        let la = encode("la.png", &[128, 0, 255, 255], ExtendedColorType::La8);
        let la = read_png(&la).unwrap();
        let mid = srgb_eotf(128.0 / 255.0);
        assert_eq!(la.pixels, vec![[mid; 3], [1.0; 3]]);

        let rgba = encode(
            "rgba.png",
            &[255, 0, 0, 7, 0, 0, 255, 255],
            ExtendedColorType::Rgba8,
        );
        let rgba = read_png(&rgba).unwrap();
        assert_eq!(rgba.pixels, vec![[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);

        // The encoder takes 16-bit samples in native byte order.
        let mut rgb16 = Vec::new();
        for v in [65535u16, 32768, 0, 1, 2, 3] {
            rgb16.extend_from_slice(&v.to_ne_bytes());
        }
        let rgb16 = encode("rgb16.png", &rgb16, ExtendedColorType::Rgb16);
        let rgb16 = read_png(&rgb16).unwrap();
        assert_eq!(rgb16.pixels[0][0], 1.0);
        assert!((rgb16.pixels[0][1] - srgb_eotf(32768.0 / 65535.0)).abs() < 1e-7);
        assert_eq!(rgb16.pixels[0][2], 0.0);
        assert!((rgb16.pixels[1][2] - 3.0 / 65535.0 / 12.92).abs() < 1e-9);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn half_float_exr_reads_as_f32() {
        use exr::prelude::f16;
        let dir = test_dir("exr-half");
        let path = dir.join("half.exr");
        let values: Vec<f16> = (0..W * H)
            .map(|i| f16::from_f32(i as f32 * 0.25 - 2.0))
            .collect();
        write_raw_exr(
            &path,
            vec![
                ("R", FlatSamples::F16(values.clone())),
                ("G", FlatSamples::F16(vec![f16::ONE; W * H])),
                ("B", FlatSamples::F16(vec![f16::from_f32(0.5); W * H])),
            ],
            Encoding::FAST_LOSSLESS,
        );
        let image = read_exr(&path).unwrap();
        let expected: Vec<f32> = values.iter().map(|v| v.to_f32()).collect();
        assert_eq!(
            image.channel("R"),
            Some(&ChannelData::F32(expected.clone()))
        );
        assert_eq!(
            image.channel("G"),
            Some(&ChannelData::F32(vec![1.0; W * H]))
        );
        let rgb = read_rgb(&path).unwrap();
        assert_eq!(rgb.pixels[0], [-2.0, 1.0, 0.5]);
        assert_eq!(rgb.pixels[W * H - 1][0], expected[W * H - 1]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn tiled_piz_and_decreasing_exr_read_back() {
        let dir = test_dir("exr-tiled");
        let r: Vec<f32> = (0..W * H).map(|i| i as f32).collect();
        let encodings = [
            Encoding {
                compression: Compression::PIZ,
                blocks: Blocks::Tiles(Vec2(4, 4)),
                line_order: LineOrder::Increasing,
            },
            Encoding {
                compression: Compression::Uncompressed,
                blocks: Blocks::ScanLines,
                line_order: LineOrder::Decreasing,
            },
            Encoding {
                compression: Compression::RLE,
                blocks: Blocks::Tiles(Vec2(2, 3)),
                line_order: LineOrder::Increasing,
            },
        ];
        for (i, encoding) in encodings.into_iter().enumerate() {
            let path = dir.join(format!("t{i}.exr"));
            write_raw_exr(
                &path,
                vec![
                    ("R", FlatSamples::F32(r.clone())),
                    ("G", FlatSamples::F32(vec![0.0; W * H])),
                    ("B", FlatSamples::F32(vec![2.0; W * H])),
                    ("A", FlatSamples::F32(vec![1.0; W * H])),
                ],
                encoding,
            );
            let rgb = read_rgb(&path).unwrap();
            assert_eq!((rgb.width, rgb.height), (W, H));
            for (j, p) in rgb.pixels.iter().enumerate() {
                assert_eq!(*p, [j as f32, 0.0, 2.0], "{i}");
            }
            assert!(read_exr(&path).unwrap().channel("A").is_some());
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exr_layers_and_grey() {
        let dir = test_dir("exr-layers");
        let n = W * H;
        let path = dir.join("layer.exr");
        write_raw_exr(
            &path,
            vec![
                ("beauty.R", FlatSamples::F32(vec![1.0; n])),
                ("beauty.G", FlatSamples::F32(vec![2.0; n])),
                ("beauty.B", FlatSamples::F32(vec![3.0; n])),
                ("depth.Z", FlatSamples::F32(vec![9.0; n])),
            ],
            Encoding::FAST_LOSSLESS,
        );
        let names: Vec<String> = read_exr(&path)
            .unwrap()
            .channels
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(names, ["beauty.B", "beauty.G", "beauty.R", "depth.Z"]);
        assert_eq!(read_rgb(&path).unwrap().pixels[0], [1.0, 2.0, 3.0]);

        let path = dir.join("grey.exr");
        let y: Vec<f32> = (0..n).map(|i| i as f32).collect();
        write_raw_exr(
            &path,
            vec![("Y", FlatSamples::F32(y))],
            Encoding::FAST_LOSSLESS,
        );
        let grey = read_rgb(&path).unwrap();
        assert_eq!(grey.pixels[0], [0.0; 3]);
        assert_eq!(grey.pixels[n - 1], [(n - 1) as f32; 3]);

        let path = dir.join("depth.exr");
        write_raw_exr(
            &path,
            vec![("Z", FlatSamples::F32(vec![0.0; n]))],
            Encoding::FAST_LOSSLESS,
        );
        assert_input(read_rgb(&path), &path, "no R, G, B or Y");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_inputs_are_input_errors() {
        let dir = test_dir("malformed");

        let missing = dir.join("missing.exr");
        assert_input(read_exr(&missing), &missing, "not found");
        let missing = dir.join("missing.png");
        assert_input(read_png(&missing), &missing, "not found");
        let missing = dir.join("missing.pfm");
        assert_input(read_pfm(&missing), &missing, "not found");
        assert_input(read_rgb(&missing), &missing, "not found");

        for name in ["empty.exr", "empty.png", "empty.pfm"] {
            let path = dir.join(name);
            fs::write(&path, b"").unwrap();
            assert_input(read_rgb(&path), &path, "empty");
        }

        let garbage = dir.join("garbage.exr");
        fs::write(&garbage, b"this is not an image at all").unwrap();
        assert_input(read_exr(&garbage), &garbage, "not an EXR file");
        let garbage = dir.join("garbage.png");
        fs::write(&garbage, b"this is not an image at all").unwrap();
        assert_input(read_png(&garbage), &garbage, "not a PNG file");
        let garbage = dir.join("garbage.pfm");
        fs::write(&garbage, b"P6\n1 1\n255\nabc").unwrap();
        assert_input(read_pfm(&garbage), &garbage, "not a PFM file");

        // EXR magic number followed by garbage.
        let bad_header = dir.join("header.exr");
        let mut bytes = EXR_MAGIC.to_vec();
        bytes.extend_from_slice(&[2, 0, 0, 0, b'x', 0, 1, 2, 3, 4, 5]);
        fs::write(&bad_header, &bytes).unwrap();
        assert!(matches!(read_exr(&bad_header), Err(Error::Input { .. })));

        // Truncated PFM.
        let truncated = dir.join("truncated.pfm");
        let mut bytes = b"PF\n256 256\n-1\n".to_vec();
        bytes.extend_from_slice(&[0; 120]);
        fs::write(&truncated, &bytes).unwrap();
        assert_input(
            read_pfm(&truncated),
            &truncated,
            "PFM truncated: 120 of 786432 bytes",
        );
        let header_only = dir.join("header-only.pfm");
        fs::write(&header_only, b"PF\n4 4").unwrap();
        assert!(matches!(read_pfm(&header_only), Err(Error::Input { .. })));
        for header in [
            "PF\n0 4\n-1\n",
            "PF\nx 4\n-1\n",
            "PF\n4 4\nnan\n",
            "PF\n4 4\n0\n",
        ] {
            let path = dir.join("bad-header.pfm");
            fs::write(&path, header).unwrap();
            assert_input(read_pfm(&path), &path, "invalid PFM");
        }

        // Truncated EXR and PNG: a valid file cut short at several points.
        let image = test_rgb();
        for ext in ["exr", "png"] {
            let whole = dir.join(format!("whole.{ext}"));
            write_rgb(&whole, &image, 0.0).unwrap();
            let bytes = fs::read(&whole).unwrap();
            for cut in [8, bytes.len() / 3, bytes.len() / 2, bytes.len() - 10] {
                let path = dir.join(format!("cut.{ext}"));
                fs::write(&path, &bytes[..cut]).unwrap();
                assert_input(read_rgb(&path), &path, "truncated");
            }
        }

        // A directory where a file is expected.
        let sub = dir.join("sub.pfm");
        fs::create_dir(&sub).unwrap();
        assert!(matches!(read_pfm(&sub), Err(Error::Input { .. })));

        let unknown = dir.join("image.tga");
        fs::write(&unknown, b"data").unwrap();
        assert_input(read_rgb(&unknown), &unknown, "unknown image format '.tga'");
        let no_ext = dir.join("image");
        assert_input(read_rgb(&no_ext), &no_ext, "no extension");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_keeps_the_old_target_on_failure() {
        let dir = test_dir("atomic-fail");
        let target = dir.join("out.exr");
        fs::write(&target, b"old contents").unwrap();

        let mut seen = None;
        let result = atomic_write(&target, |tmp| {
            let name = tmp.file_name().unwrap().to_string_lossy().into_owned();
            assert!(name.starts_with('.') && name.ends_with(".exr"), "{name}");
            assert_eq!(tmp.parent(), Some(dir.as_path()));
            seen = Some(tmp.to_path_buf());
            fs::write(tmp, b"partial").unwrap();
            Err(Error::io(tmp, "disk on fire"))
        });
        match result {
            // The error names the target, not the temporary file.
            Err(Error::Io { path, message }) => {
                assert_eq!(path, target);
                assert_eq!(message, "disk on fire");
            }
            other => panic!("{other:?}"),
        }
        assert!(!seen.unwrap().exists());
        assert_eq!(fs::read(&target).unwrap(), b"old contents");
        assert_eq!(dir_entries(&dir), vec!["out.exr"]);

        // A panicking writer leaves no temporary file either.
        let caught = panic::catch_unwind(|| {
            let _ = atomic_write(&target, |tmp| {
                fs::write(tmp, b"partial").unwrap();
                panic!("writer bug");
            });
        });
        assert!(caught.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old contents");
        assert_eq!(dir_entries(&dir), vec!["out.exr"]);

        // A failing real writer: a channel of the wrong length.
        let bad = ChannelImage {
            width: W,
            height: H,
            channels: vec![("R".into(), ChannelData::F32(vec![0.0; 3]))],
        };
        assert_io(write_exr(&target, &bad), &target);
        assert_eq!(fs::read(&target).unwrap(), b"old contents");
        assert_eq!(dir_entries(&dir), vec!["out.exr"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_replaces_the_target() {
        let dir = test_dir("atomic-ok");
        let target = dir.join("out.pfm");
        fs::write(&target, b"old contents").unwrap();
        write_pfm(&target, &test_rgb()).unwrap();
        assert_eq!(read_pfm(&target).unwrap(), test_rgb());
        assert_eq!(dir_entries(&dir), vec!["out.pfm"]);

        // No extension: the temporary name just has none either.
        let plain = dir.join("plain");
        atomic_write(&plain, |tmp| write_bytes(tmp, b"x")).unwrap();
        assert_eq!(fs::read(&plain).unwrap(), b"x");
        assert_eq!(dir_entries(&dir), vec!["out.pfm", "plain"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writing_into_a_missing_directory_is_io() {
        let dir = test_dir("missing-dir");
        let image = test_rgb();
        for name in ["a.exr", "a.png", "a.pfm"] {
            let path = dir.join("no-such-dir").join(name);
            assert_io(write_rgb(&path, &image, 0.0), &path);
        }
        let path = dir.join("no-such-dir").join("c.exr");
        let channels = ChannelImage {
            width: 1,
            height: 1,
            channels: vec![("R".into(), ChannelData::F32(vec![1.0]))],
        };
        assert_io(write_exr(&path, &channels), &path);
        assert_eq!(dir_entries(&dir), Vec::<String>::new());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn invalid_images_and_formats_are_refused() {
        let dir = test_dir("invalid-write");
        let short = RgbImage {
            width: W,
            height: H,
            pixels: vec![[0.0; 3]; 3],
        };
        for name in ["a.exr", "a.png", "a.pfm"] {
            let path = dir.join(name);
            assert_io(write_rgb(&path, &short, 0.0), &path);
        }
        let empty = RgbImage::new(0, 3);
        let path = dir.join("e.png");
        assert_io(write_png(&path, &empty, 0.0), &path);

        let twice = ChannelImage {
            width: 1,
            height: 1,
            channels: vec![
                ("R".into(), ChannelData::F32(vec![1.0])),
                ("R".into(), ChannelData::F32(vec![2.0])),
            ],
        };
        let path = dir.join("twice.exr");
        assert_io(write_exr(&path, &twice), &path);

        let path = dir.join("out.jpg");
        assert_input(
            write_rgb(&path, &test_rgb(), 0.0),
            &path,
            "unknown image format",
        );
        assert_eq!(dir_entries(&dir), Vec::<String>::new());
        fs::remove_dir_all(&dir).unwrap();
    }
}
