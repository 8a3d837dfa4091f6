//! Image files in sarnet's conventions: `depth.exr` (one float32 channel
//! `Z`, metres, 0 = no hit), `depth.png` (uint16 millimetres, as NOCS),
//! `mask.png` (uint8 ids, 255 background), `coord.png` (RGB8 NOCS map).
//! All writes are atomic.

use crate::atomic_file::{write_atomic, write_bytes_atomic};
use crate::input_file::open_regular;
use std::io;
use std::path::Path;

/// The longest image side a reader accepts where no size is expected.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The most bytes the decoded samples of one image file may take.
pub const MAX_DECODED_BYTES: u64 = 1 << 30;

/// Checks the size an image file's header declares before anything is
/// decoded: exactly `expected` (e.g. the camera's image size) when given,
/// else both sides at most [`MAX_IMAGE_SIDE`]; and `decoded_bytes` at most
/// [`MAX_DECODED_BYTES`].
pub fn check_image_size(
    path: &Path,
    width: u64,
    height: u64,
    decoded_bytes: u64,
    expected: Option<(u32, u32)>,
) -> io::Result<()> {
    match expected {
        Some((w, h)) if (width, height) != (u64::from(w), u64::from(h)) => {
            return Err(invalid(path, format!("the image is {width}x{height}, expected {w}x{h}")))
        }
        None if width > u64::from(MAX_IMAGE_SIDE) || height > u64::from(MAX_IMAGE_SIDE) => {
            return Err(invalid(
                path,
                format!(
                    "the header declares a {width}x{height} image; sides above \
                     {MAX_IMAGE_SIDE} pixels are refused"
                ),
            ))
        }
        _ => {}
    }
    if decoded_bytes > MAX_DECODED_BYTES {
        return Err(invalid(
            path,
            format!(
                "decoding would take {decoded_bytes} bytes, more than the {MAX_DECODED_BYTES} \
                 allowed for one image"
            ),
        ));
    }
    Ok(())
}

/// The EXR channel that holds depth.
pub const DEPTH_CHANNEL: &str = "Z";

fn invalid(path: &Path, msg: impl std::fmt::Display) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, format!("{}: {msg}", path.display()))
}

/// Writes a depth map as a single-channel float32 EXR (channel `Z`).
pub fn write_depth_exr(path: &Path, width: u32, height: u32, depth: &[f32]) -> io::Result<()> {
    use exr::prelude::*;
    let (w, h) = (width as usize, height as usize);
    if depth.len() != w * h {
        return Err(invalid(
            path,
            format!("{} depth values for a {width}x{height} image", depth.len()),
        ));
    }
    let channel = AnyChannel::new(DEPTH_CHANNEL, FlatSamples::F32(depth.to_vec()));
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        encoding,
        AnyChannels::sort(smallvec::smallvec![channel]),
    );
    let image = Image::from_layer(layer);
    let mut bytes = io::Cursor::new(Vec::new());
    image.write().non_parallel().to_buffered(&mut bytes).map_err(|e| invalid(path, e))?;
    write_bytes_atomic(path, bytes.get_ref())
}

/// A depth map read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    /// Metres; 0 (or non-finite in files of other tools) where invalid.
    pub depth: Vec<f32>,
}

/// Reads depth from an EXR: the channel named `Z` (also `*.Z`, `*.Depth.Z`
/// or `Depth`, as other renderers name it) of any part/layer. The headers
/// are read and checked first ([`check_image_size`]: every part `expected`
/// or at most [`MAX_IMAGE_SIDE`], all parts together at most
/// [`MAX_DECODED_BYTES`]); only then are pixels decoded.
pub fn read_depth_exr(path: &Path, expected: Option<(u32, u32)>) -> io::Result<DepthImage> {
    use exr::prelude::*;
    let cannot = |e: exr::error::Error| invalid(path, format!("cannot read EXR: {e}"));
    use std::io::Seek;
    let mut file = io::BufReader::new(open_regular(path)?);
    let meta = exr::meta::MetaData::read_from_buffered(&mut file, false).map_err(cannot)?;
    let mut decoded = 0u64;
    for header in meta.headers.iter() {
        let (w, h) = (header.layer_size.width() as u64, header.layer_size.height() as u64);
        let per_pixel: u64 =
            header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u64).sum();
        decoded = decoded.saturating_add(w.saturating_mul(h).saturating_mul(per_pixel + 4));
        check_image_size(path, w, h, decoded, expected)?;
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered({
            // The headers again, then the pixels, from the same open file.
            file.rewind().map_err(|e| invalid(path, e))?;
            file
        })
        .map_err(cannot)?;
    let mut names = Vec::new();
    for layer in &image.layer_data {
        for ch in &layer.channel_data.list {
            let name = ch.name.to_string();
            let layer_name =
                layer.attributes.layer_name.as_ref().map(|n| n.to_string()).unwrap_or_default();
            let full =
                if layer_name.is_empty() { name.clone() } else { format!("{layer_name}.{name}") };
            let is_depth =
                name == "Z" || name == "Depth" || full.ends_with(".Z") || full.ends_with("Depth.Z");
            if is_depth {
                let size = layer.size;
                let depth: Vec<f32> = ch.sample_data.values_as_f32().collect();
                return Ok(DepthImage { width: size.0 as u32, height: size.1 as u32, depth });
            }
            names.push(full);
        }
    }
    Err(invalid(path, format!("no depth channel 'Z' (channels: {})", names.join(", "))))
}

fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> io::Result<()> {
    write_png_with(path, (width, height), color, depth, data, png::Compression::Balanced)
}

/// How hard an exported PNG is compressed: `Fast` (fdeflate) writes several times faster
/// than the default, with files a little larger.
fn write_png_with(
    path: &Path,
    (width, height): (u32, u32),
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
    compression: png::Compression,
) -> io::Result<()> {
    write_atomic(path, |w| {
        let mut enc = png::Encoder::new(w, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
        enc.set_compression(compression);
        let mut writer = enc.write_header().map_err(io::Error::other)?;
        writer.write_image_data(data).map_err(io::Error::other)?;
        writer.finish().map_err(io::Error::other)
    })
}

/// Depth in metres to uint16 millimetres (rounded; 0 stays 0; clamped to 65535).
pub fn depth_to_mm(depth: &[f32]) -> Vec<u16> {
    depth
        .iter()
        .map(|&d| {
            if d > 0.0 && d.is_finite() {
                (f64::from(d) * 1000.0).round().min(65535.0) as u16
            } else {
                0
            }
        })
        .collect()
}

/// Writes a uint16 single-channel PNG (e.g. depth in millimetres).
pub fn write_png_u16(path: &Path, width: u32, height: u32, values: &[u16]) -> io::Result<()> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    write_png(path, width, height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &bytes)
}

/// [`write_png_u16`] with fast compression (exports, where speed matters more than size).
pub fn write_png_u16_fast(path: &Path, width: u32, height: u32, values: &[u16]) -> io::Result<()> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    let (c, d) = (png::ColorType::Grayscale, png::BitDepth::Sixteen);
    write_png_with(path, (width, height), c, d, &bytes, png::Compression::Fast)
}

/// [`write_png_rgb8`] with fast compression.
pub fn write_png_rgb8_fast(path: &Path, width: u32, height: u32, rgb: &[u8]) -> io::Result<()> {
    let (c, d) = (png::ColorType::Rgb, png::BitDepth::Eight);
    write_png_with(path, (width, height), c, d, rgb, png::Compression::Fast)
}

/// Writes a uint8 single-channel PNG (e.g. an instance mask).
pub fn write_png_gray8(path: &Path, width: u32, height: u32, values: &[u8]) -> io::Result<()> {
    write_png(path, width, height, png::ColorType::Grayscale, png::BitDepth::Eight, values)
}

/// Writes an RGB8 PNG.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> io::Result<()> {
    write_png(path, width, height, png::ColorType::Rgb, png::BitDepth::Eight, rgb)
}

/// A decoded PNG: size, channels and samples (16-bit samples widened).
#[derive(Debug, Clone, PartialEq)]
pub struct PngImage {
    pub width: u32,
    pub height: u32,
    pub channels: u32,
    /// 8 or 16 bits per sample in the file.
    pub bit_depth: u8,
    pub samples: Vec<u16>,
}

/// Reads an 8- or 16-bit PNG of any colour type (palettes expanded). The
/// header's size is checked ([`check_image_size`] against `expected`)
/// before any pixel is decoded.
pub fn read_png(path: &Path, expected: Option<(u32, u32)>) -> io::Result<PngImage> {
    let file = open_regular(path)?;
    let mut dec = png::Decoder::new(io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| invalid(path, format!("not a PNG: {e}")))?;
    let (w, h) = (u64::from(reader.info().width), u64::from(reader.info().height));
    let size = reader.output_buffer_size().ok_or_else(|| invalid(path, "image too large"))?;
    // The buffer, then the samples widened to u16.
    check_image_size(path, w, h, size as u64 * 3, expected)?;
    let mut buf = vec![0; size];
    let info =
        reader.next_frame(&mut buf).map_err(|e| invalid(path, format!("corrupt PNG: {e}")))?;
    let channels = info.color_type.samples() as u32;
    let n = (info.width * info.height * channels) as usize;
    let bit_depth = if info.bit_depth == png::BitDepth::Sixteen { 16 } else { 8 };
    let samples = match info.bit_depth {
        png::BitDepth::Sixteen => {
            buf[..n * 2].chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()
        }
        png::BitDepth::Eight => buf[..n].iter().map(|&b| u16::from(b)).collect(),
        other => return Err(invalid(path, format!("unsupported PNG bit depth {other:?}"))),
    };
    Ok(PngImage { width: info.width, height: info.height, channels, bit_depth, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_and_png_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let depth: Vec<f32> =
            (0..12).map(|i| if i % 5 == 0 { 0.0 } else { 0.3 + i as f32 * 0.123_456_7 }).collect();
        let p = dir.path().join("depth.exr");
        write_depth_exr(&p, 4, 3, &depth).unwrap();
        let back = read_depth_exr(&p, Some((4, 3))).unwrap();
        assert_eq!((back.width, back.height), (4, 3));
        assert_eq!(back.depth, depth);
        let mm = depth_to_mm(&depth);
        assert_eq!(mm[1], 423);
        let q = dir.path().join("depth.png");
        write_png_u16(&q, 4, 3, &mm).unwrap();
        let png = read_png(&q, None).unwrap();
        assert_eq!(png.channels, 1);
        assert_eq!(png.samples, mm.to_vec());
        assert!(read_depth_exr(&q, None).unwrap_err().to_string().contains("depth.png"));
        let e = read_png(&q, Some((3, 4))).unwrap_err().to_string();
        assert!(e.contains("depth.png: the image is 4x3, expected 3x4"), "{e}");
        let e = read_depth_exr(&p, Some((640, 480))).unwrap_err().to_string();
        assert!(e.contains("depth.exr: the image is 4x3, expected 640x480"), "{e}");
    }

    /// An EXR of a few hundred bytes whose header declares 1e6 x 1e6 pixels is refused
    /// from its header, naming the file (#12: it aborted allocating 4 TB).
    #[test]
    fn an_exr_header_declaring_a_huge_image_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("huge.exr");
        write_depth_exr(&p, 4, 3, &[0.5; 12]).unwrap();
        let mut bytes = std::fs::read(&p).unwrap();
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        for (i, v) in [0i32, 0, 999_999, 999_999].iter().enumerate() {
            bytes[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
        std::fs::write(&p, &bytes).unwrap();
        let e = read_depth_exr(&p, None).unwrap_err().to_string();
        assert!(e.contains("huge.exr") && e.contains("1000000x1000000"), "{e}");
    }

    /// A 20000 x 20000 PNG (a few hundred kB: one flat colour) is refused
    /// from its header, before 1.6 GB of pixels would be decoded.
    #[test]
    fn oversized_headers_are_refused_before_decoding() {
        let dir = tempfile::tempdir().unwrap();
        let q = dir.path().join("big.png");
        let side = 20_000u32;
        write_png_gray8(&q, side, side, &vec![7u8; (side * side) as usize]).unwrap();
        let t = std::time::Instant::now();
        let e = read_png(&q, None).unwrap_err().to_string();
        assert!(e.contains("big.png: the header declares a 20000x20000 image"), "{e}");
        let e = read_png(&q, Some((640, 480))).unwrap_err().to_string();
        assert!(e.contains("the image is 20000x20000, expected 640x480"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 2.0, "decoded before refusing");
    }
}
