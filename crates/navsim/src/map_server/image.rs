//! Occupancy images: PGM (`P5`/`P2`) and, with the `png` feature (on by default), PNG.
//!
//! The PGM decoder is navsim's own, not the `image` crate's. ROS classifies a pixel by
//! `(maxval − v) / maxval` with the file's own `maxval` (any value up to 65535; some map tools
//! write 100 or 1000) against thresholds such as `p > 0.65` that are exact comparisons. The
//! `image` crate's PNM decoder (checked in 0.24.9's `codecs/pnm/decoder.rs`) returns the samples
//! as 8- or 16-bit pixels without `maxval` (a `maxval 100` file would read as 0–100 out of 255,
//! i.e. almost black) and without rejecting samples above it; we rely on the raw samples and
//! their `maxval`, so we read them ourselves (a small, fuzzed reader). PNG has fixed depths and
//! no such issue, so it goes through the `png` crate.

use super::{image_err, MAX_SIDE};
use crate::error::Result;

/// The format an image was decoded from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// PGM, `P2` (ASCII samples).
    PgmAscii,
    /// PGM, `P5` (binary samples).
    PgmBinary,
    /// PNG.
    Png,
}

/// A decoded occupancy image: per pixel the sum of its colour channels (alpha excluded) and
/// whether it is fully opaque. Row 0 is the top row.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage {
    pub(super) width: usize,
    pub(super) height: usize,
    /// Largest sample value (255 or 65535 for PNGs, the header's for PGMs).
    pub(super) maxval: u32,
    /// Colour channels summed per pixel (1 or 3).
    pub(super) channels: u32,
    pub(super) sums: Vec<u32>,
    /// `None` when the image has no alpha channel (everything is opaque).
    pub(super) opaque: Option<Vec<bool>>,
    pub(super) format: ImageFormat,
}

impl DecodedImage {
    /// Pixels per row.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The format it was decoded from.
    pub fn format(&self) -> ImageFormat {
        self.format
    }
    /// The pixel's mean colour channel in `[0, 1]` (0 black, 1 white); `row` 0 is the top.
    /// Panics outside the image.
    pub fn shade(&self, x: usize, row: usize) -> f64 {
        f64::from(self.sums[row * self.width + x]) / f64::from(self.maxval * self.channels)
    }
    /// Whether the pixel is fully opaque (always, without an alpha channel). Panics outside the image.
    pub fn is_opaque(&self, x: usize, row: usize) -> bool {
        self.opaque.as_ref().is_none_or(|o| o[row * self.width + x])
    }

    /// Occupancy probability as ROS computes it: `(max − mean) / max`, or `mean / max` when
    /// negated, with a single rounding.
    pub(super) fn occupancy(&self, i: usize, negate: bool) -> f64 {
        let full = self.maxval * self.channels;
        let numerator = if negate { self.sums[i] } else { full - self.sums[i] };
        f64::from(numerator) / f64::from(full)
    }
}

fn check_dimensions(file: &str, width: u64, height: u64) -> Result<()> {
    for (field, v) in [("width", width), ("height", height)] {
        if v == 0 {
            return Err(image_err(file, field, "must be at least 1 pixel"));
        }
        if v > MAX_SIDE as u64 {
            return Err(image_err(file, field, format!("{v} pixels exceeds the limit of {MAX_SIDE}")));
        }
    }
    Ok(())
}

/// Decodes a PGM (`P5`/`P2`) or PNG occupancy image, told apart by their magic bytes; `origin`
/// names it in errors ([`Error::MapImage`](crate::Error::MapImage): bad magic, header, dimensions, truncated or corrupt
/// data). Never panics, whatever the bytes; images over [`MAX_SIDE`] pixels a side are refused
/// before anything is allocated for them.
pub fn decode_image(bytes: &[u8], origin: &str) -> Result<DecodedImage> {
    match bytes {
        [b'P', b'5', ..] => decode_pgm(bytes, origin, true),
        [b'P', b'2', ..] => decode_pgm(bytes, origin, false),
        [0x89, b'P', b'N', b'G', ..] => decode_png(bytes, origin),
        [b'P', d @ (b'1' | b'3' | b'4' | b'6' | b'7'), ..] => Err(image_err(
            origin,
            "magic",
            format!("`P{}` is a PBM/PPM/PAM image; map_server maps here must be PGM (P2/P5) or PNG", *d as char),
        )),
        _ => {
            let head: String = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ");
            Err(image_err(origin, "magic", format!("not a PGM (P2/P5) or PNG file (starts with [{head}])")))
        }
    }
}

/// A byte cursor over a netpbm header.
struct PgmReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    file: &'a str,
}

impl PgmReader<'_> {
    /// Skips whitespace and `#` comments (which run to the end of the line).
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'#' {
                while self.bytes.get(self.pos).is_some_and(|&b| b != b'\n' && b != b'\r') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() || b == 0x0b {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// A decimal number after optional whitespace; `field` names it in errors.
    fn number(&mut self, field: &'static str) -> Result<u32> {
        self.skip_space();
        let start = self.pos;
        let mut v: u64 = 0;
        while let Some(&b) = self.bytes.get(self.pos).filter(|b| b.is_ascii_digit()) {
            v = v * 10 + u64::from(b - b'0');
            if v > u64::from(u32::MAX) {
                return Err(image_err(self.file, field, "number too large"));
            }
            self.pos += 1;
        }
        if self.pos == start {
            return Err(match self.bytes.get(self.pos) {
                None => image_err(self.file, field, "truncated: the file ends before it"),
                Some(&b) => image_err(self.file, field, format!("expected a decimal number, got byte 0x{b:02x} at offset {}", self.pos)),
            });
        }
        Ok(v as u32)
    }
}

fn decode_pgm(bytes: &[u8], file: &str, binary: bool) -> Result<DecodedImage> {
    let mut r = PgmReader { bytes, pos: 2, file };
    if !r.bytes.get(2).is_some_and(|b| b.is_ascii_whitespace() || *b == b'#') {
        return Err(image_err(file, "magic", "expected whitespace after `P5`/`P2`"));
    }
    let width = r.number("width")?;
    let height = r.number("height")?;
    check_dimensions(file, width.into(), height.into())?;
    let maxval = r.number("maxval")?;
    if maxval == 0 || maxval > 65535 {
        return Err(image_err(file, "maxval", format!("must be between 1 and 65535, got {maxval}")));
    }
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let mut sums = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates the header from the raster.
        if !r.bytes.get(r.pos).is_some_and(|b| b.is_ascii_whitespace()) {
            return Err(match r.bytes.get(r.pos) {
                None => image_err(file, "raster", format!("truncated: no pixel data for {w}×{h} pixels")),
                Some(_) => image_err(file, "maxval", "expected one whitespace byte after maxval"),
            });
        }
        let raster = &bytes[r.pos + 1..];
        let bps = if maxval > 255 { 2 } else { 1 };
        let need = n * bps;
        if raster.len() < need {
            return Err(image_err(file, "raster", format!("truncated: {w}×{h} pixels need {need} bytes, the file has {}", raster.len())));
        }
        for i in 0..n {
            let v = if bps == 2 { u32::from(u16::from_be_bytes([raster[2 * i], raster[2 * i + 1]])) } else { u32::from(raster[i]) };
            if v > maxval {
                return Err(image_err(file, "raster", format!("pixel ({}, {}) is {v}, above maxval {maxval}", i % w, i / w)));
            }
            sums.push(v);
        }
    } else {
        for i in 0..n {
            let v = match r.number("raster") {
                Ok(v) => v,
                Err(_) if r.pos >= r.bytes.len() || r.bytes[r.pos..].iter().all(|b| b.is_ascii_whitespace()) => {
                    return Err(image_err(file, "raster", format!("truncated: {w}×{h} pixels need {n} samples, the file has {i}")));
                }
                Err(e) => return Err(e),
            };
            if v > maxval {
                return Err(image_err(file, "raster", format!("pixel ({}, {}) is {v}, above maxval {maxval}", i % w, i / w)));
            }
            sums.push(v);
        }
    }
    Ok(DecodedImage {
        width: w,
        height: h,
        maxval,
        channels: 1,
        sums,
        opaque: None,
        format: if binary { ImageFormat::PgmBinary } else { ImageFormat::PgmAscii },
    })
}

#[cfg(not(feature = "png"))]
fn decode_png(_bytes: &[u8], file: &str) -> Result<DecodedImage> {
    Err(image_err(
        file,
        "png",
        "this build of navsim has no PNG support (its `png` feature is off): enable it, or convert the image to PGM",
    ))
}

#[cfg(feature = "png")]
fn decode_png(bytes: &[u8], file: &str) -> Result<DecodedImage> {
    let png_err = |e: png::DecodingError| image_err(file, "png", e.to_string());
    // The decoder's own allocations stay bounded too (a 4096² RGBA 16-bit frame is 128 MiB).
    let limits = png::Limits { bytes: MAX_SIDE * MAX_SIDE * 8 + (1 << 20) };
    let mut decoder = png::Decoder::new_with_limits(std::io::Cursor::new(bytes), limits);
    // Palette → RGB(A), 1/2/4-bit gray → 8-bit, tRNS → alpha; 16-bit samples are kept.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(png_err)?;
    let (width, height) = reader.info().size();
    check_dimensions(file, width.into(), height.into())?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(png_err)?;
    if (frame.width, frame.height) != (width, height) {
        return Err(image_err(file, "png", "the first frame does not cover the image (animated PNG?)"));
    }
    let (color, depth) = (frame.color_type, frame.bit_depth);
    let (channels, alpha) = match color {
        png::ColorType::Grayscale => (1, false),
        png::ColorType::GrayscaleAlpha => (1, true),
        png::ColorType::Rgb => (3, false),
        png::ColorType::Rgba => (3, true),
        png::ColorType::Indexed => return Err(image_err(file, "png", "palette image was not expanded")),
    };
    let (bps, maxval) = match depth {
        png::BitDepth::Eight => (1, 255),
        png::BitDepth::Sixteen => (2, 65535),
        other => return Err(image_err(file, "png", format!("unexpected bit depth {other:?} after expansion"))),
    };
    let (w, h) = (width as usize, height as usize);
    let samples_per_pixel = channels + usize::from(alpha);
    let row_bytes = w * samples_per_pixel * bps;
    if frame.line_size < row_bytes || buf.len() < frame.line_size * (h - 1) + row_bytes {
        return Err(image_err(file, "png", "decoded frame is smaller than the image"));
    }
    let sample = |row: &[u8], k: usize| -> u32 {
        if bps == 2 {
            u32::from(u16::from_be_bytes([row[2 * k], row[2 * k + 1]]))
        } else {
            u32::from(row[k])
        }
    };
    let mut sums = Vec::with_capacity(w * h);
    let mut opaque = alpha.then(|| Vec::with_capacity(w * h));
    for y in 0..h {
        let row = &buf[y * frame.line_size..y * frame.line_size + row_bytes];
        for x in 0..w {
            let k = x * samples_per_pixel;
            sums.push((0..channels).map(|c| sample(row, k + c)).sum());
            if let Some(o) = opaque.as_mut() {
                o.push(sample(row, k + channels) == maxval);
            }
        }
    }
    Ok(DecodedImage { width: w, height: h, maxval, channels: channels as u32, sums, opaque, format: ImageFormat::Png })
}
