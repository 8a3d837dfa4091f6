//! Reading the images a pose is predicted from, as sensors and other tools
//! write them: depth as EXR (metres, channel `Z`), 16-bit PNG (millimetres,
//! as Real275 and RealSense) or the NOCS CAMERA 3-channel PNG; instance
//! masks as 8- or 16-bit gray ids (or the red channel of a colour PNG,
//! which NOCS tools read as BGR channel 2); colour images as RGB8.

use crate::dataset::format::nocs_files::decode_depth_rgb;
use crate::image_io::{read_depth_exr, read_png};
use std::io;
use std::path::Path;

/// An image's size and its values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane<T> {
    pub width: u32,
    pub height: u32,
    pub values: Vec<T>,
}

fn invalid(path: &Path, message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, format!("{}: {message}", path.display()))
}

/// Depth in metres (0 = no depth) from an EXR or PNG file. Every reader
/// here takes the size the image must have (the camera's), or None for any
/// size up to [`crate::image_io::MAX_IMAGE_SIDE`], checked from the header
/// before decoding.
pub fn read_depth_m(path: &Path, expected: Option<(u32, u32)>) -> io::Result<Plane<f32>> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        let d = read_depth_exr(path, expected)?;
        return Ok(Plane { width: d.width, height: d.height, values: d.depth });
    }
    let img = read_png(path, expected)?;
    let values = match (img.channels, img.bit_depth) {
        (1, 16) => img.samples.iter().map(|&mm| f32::from(mm) / 1000.0).collect(),
        (3 | 4, 8) => decode_depth_rgb(&img.samples, img.channels as usize),
        (c, bits) => {
            return Err(invalid(
                path,
                format!(
                    "depth PNG must be 16-bit gray (millimetres) or 8-bit RGB (NOCS CAMERA), \
                     not {c}-channel {bits}-bit"
                ),
            ))
        }
    };
    Ok(Plane { width: img.width, height: img.height, values })
}

/// Instance ids from a mask PNG: the gray value, or the red channel of RGB(A).
pub fn read_mask(path: &Path, expected: Option<(u32, u32)>) -> io::Result<Plane<u16>> {
    let img = read_png(path, expected)?;
    let values = img.samples.chunks_exact(img.channels as usize).map(|p| p[0]).collect();
    Ok(Plane { width: img.width, height: img.height, values })
}

/// RGB8 of a colour PNG (gray expanded, 16-bit reduced to the high byte).
pub fn read_color(path: &Path, expected: Option<(u32, u32)>) -> io::Result<Plane<u8>> {
    let img = read_png(path, expected)?;
    let c = img.channels as usize;
    let scale = |v: u16| {
        if img.bit_depth == 16 {
            (v >> 8) as u8
        } else {
            v as u8
        }
    };
    let values =
        img.samples
            .chunks_exact(c)
            .flat_map(|p| {
                if c >= 3 {
                    [scale(p[0]), scale(p[1]), scale(p[2])]
                } else {
                    [scale(p[0]); 3]
                }
            })
            .collect();
    Ok(Plane { width: img.width, height: img.height, values })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::{write_png_gray8, write_png_rgb8, write_png_u16};

    #[test]
    fn depth_in_every_encoding_reads_in_metres() {
        let dir = tempfile::tempdir().unwrap();
        let p16 = dir.path().join("d16.png");
        write_png_u16(&p16, 2, 1, &[1234, 0]).unwrap();
        assert_eq!(read_depth_m(&p16, None).unwrap().values, vec![1.234, 0.0]);
        let prgb = dir.path().join("drgb.png");
        write_png_rgb8(&prgb, 2, 1, &[0xd2, 0x04, 0, 0x01, 0x7d, 0]).unwrap();
        // 256·4 + 210 = 1234 mm; 256·125 + 1 = 32001 is no depth.
        assert_eq!(read_depth_m(&prgb, None).unwrap().values, vec![1.234, 0.0]);
        let p8 = dir.path().join("d8.png");
        write_png_gray8(&p8, 2, 1, &[1, 2]).unwrap();
        let e = read_depth_m(&p8, None).unwrap_err().to_string();
        assert!(e.contains("d8.png") && e.contains("not 1-channel 8-bit"), "{e}");
        assert_eq!(read_mask(&p8, None).unwrap().values, vec![1, 2]);
        assert_eq!(read_color(&p8, None).unwrap().values, vec![1, 1, 1, 2, 2, 2]);
    }
}
