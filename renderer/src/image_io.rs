//! Image files in sarnet's conventions: `depth.exr` (one float32 channel
//! `Z`, metres, 0 = no hit), `depth.png` (uint16 millimetres, as NOCS),
//! `mask.png` (uint8 ids, 255 background), `coord.png` (RGB8 NOCS map).
//! All writes are atomic.

use crate::atomic_file::{write_atomic, write_bytes_atomic};
use std::io;
use std::path::Path;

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
/// or `Depth`, as other renderers name it) of any part/layer.
pub fn read_depth_exr(path: &Path) -> io::Result<DepthImage> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| invalid(path, format!("cannot read EXR: {e}")))?;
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
    write_atomic(path, |w| {
        let mut enc = png::Encoder::new(w, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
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

/// Reads an 8- or 16-bit PNG of any colour type (palettes expanded).
pub fn read_png(path: &Path) -> io::Result<PngImage> {
    let file = std::fs::File::open(path).map_err(|e| invalid(path, e))?;
    let mut dec = png::Decoder::new(io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| invalid(path, format!("not a PNG: {e}")))?;
    let size = reader.output_buffer_size().ok_or_else(|| invalid(path, "image too large"))?;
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
        let back = read_depth_exr(&p).unwrap();
        assert_eq!((back.width, back.height), (4, 3));
        assert_eq!(back.depth, depth);
        let mm = depth_to_mm(&depth);
        assert_eq!(mm[1], 423);
        let q = dir.path().join("depth.png");
        write_png_u16(&q, 4, 3, &mm).unwrap();
        let png = read_png(&q).unwrap();
        assert_eq!(png.channels, 1);
        assert_eq!(png.samples, mm.to_vec());
        assert!(read_depth_exr(&q).unwrap_err().to_string().contains("depth.png"));
    }
}
