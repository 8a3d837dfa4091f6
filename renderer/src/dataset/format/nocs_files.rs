//! `--keep-images`: per image, the files of a NOCS CAMERA scene folder
//! (SARNET_SPEC.md §6), so the PyTorch tools of the field read our data:
//!
//! - `XXXX_depth.png`: 3-channel 8-bit PNG of millimetres; OpenCV's BGR
//!   array decodes as `256·ch[1] + ch[2]`, i.e. the file's green channel is
//!   the high byte, red the low byte, blue 0. Depth is what the sensor
//!   model shows (noisy with `--noise`).
//! - `XXXX_mask.png`: 8-bit gray instance ids (object k = k + 1, 255
//!   background); OpenCV's `[:, :, 2]` reads it.
//! - `XXXX_coord.png`: the NOCS map, RGB = canonical (x, y, z) + 0.5 with
//!   blue flipped (255 − b), which the NOCS loader undoes with `z = 1 − z`;
//!   background pixels are 0.
//! - `XXXX_color.png`: the lit, shaded colour render (RGB8), when the frame
//!   has one (`dataset::appearance`).
//! - `XXXX_meta.txt`: one `inst_id cls_id synset model_id` line per object
//!   (cls_id = category index + 1).

use crate::dataset::error::write_error;
use crate::dataset::DatasetError;
use crate::frame::{Frame, MASK_BACKGROUND};
use crate::image_io::{depth_to_mm, write_png_gray8, write_png_rgb8};
use crate::Category;
use std::path::Path;

/// One object line of `_meta.txt`.
pub struct MetaLine<'a> {
    pub instance_id: u8,
    pub category: Category,
    pub model_id: &'a str,
}

/// The CAMERA-style depth encoding: RGB8 with R = low byte, G = high byte.
pub fn encode_depth_rgb(depth_m: &[f32]) -> Vec<u8> {
    depth_to_mm(depth_m).iter().flat_map(|&mm| [(mm & 0xff) as u8, (mm >> 8) as u8, 0]).collect()
}

/// The CAMERA depth value that means "no depth" (NOCS writes it for
/// background pixels of some scenes).
pub const DEPTH_RGB_INVALID_MM: u32 = 32001;

/// Decodes the CAMERA-style depth of RGB(A) samples (`channels` per pixel)
/// to metres: mm = 256·G + R; 0 and [`DEPTH_RGB_INVALID_MM`] are no depth.
pub fn decode_depth_rgb(samples: &[u16], channels: usize) -> Vec<f32> {
    samples
        .chunks_exact(channels)
        .map(|p| {
            let mm = 256 * u32::from(p[1]) + u32::from(p[0]);
            if mm == DEPTH_RGB_INVALID_MM {
                0.0
            } else {
                mm as f32 / 1000.0
            }
        })
        .collect()
}

/// The NOCS coord map with blue flipped on object pixels.
pub fn encode_coord(frame: &Frame) -> Option<Vec<u8>> {
    let nocs = frame.nocs.as_ref()?;
    let mut out = vec![0u8; nocs.len()];
    for (i, &m) in frame.mask.iter().enumerate() {
        if m != MASK_BACKGROUND {
            out[3 * i] = nocs[3 * i];
            out[3 * i + 1] = nocs[3 * i + 1];
            out[3 * i + 2] = 255 - nocs[3 * i + 2];
        }
    }
    Some(out)
}

/// Writes `{stem}_color.png` (when the frame has a colour image), `_depth.png`,
/// `_mask.png`, `_coord.png` (when it has a NOCS map) and `_meta.txt` into `dir`
/// (created); `_meta.txt` last, so an image whose meta file exists is complete.
pub fn write_image_files(
    dir: &Path,
    stem: &str,
    frame: &Frame,
    sensor_depth: &[f32],
    objects: &[MetaLine],
) -> Result<(), DatasetError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| DatasetError::io(dir, format!("cannot create: {e}")))?;
    let (w, h) = (frame.width, frame.height);
    if let Some(color) = &frame.color {
        let p = dir.join(format!("{stem}_color.png"));
        write_png_rgb8(&p, w, h, color).map_err(|e| write_error(&p, e))?;
    }
    let p = dir.join(format!("{stem}_depth.png"));
    write_png_rgb8(&p, w, h, &encode_depth_rgb(sensor_depth)).map_err(|e| write_error(&p, e))?;
    let p = dir.join(format!("{stem}_mask.png"));
    write_png_gray8(&p, w, h, &frame.mask).map_err(|e| write_error(&p, e))?;
    if let Some(coord) = encode_coord(frame) {
        let p = dir.join(format!("{stem}_coord.png"));
        write_png_rgb8(&p, w, h, &coord).map_err(|e| write_error(&p, e))?;
    }
    let meta: String = objects
        .iter()
        .map(|o| {
            format!(
                "{} {} {} {}\n",
                o.instance_id,
                o.category.index() + 1,
                o.category.synset(),
                o.model_id
            )
        })
        .collect();
    let p = dir.join(format!("{stem}_meta.txt"));
    crate::atomic_file::write_bytes_atomic(&p, meta.as_bytes()).map_err(|e| write_error(&p, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::read_png;

    #[test]
    fn files_decode_the_way_the_nocs_loader_reads_them() {
        let dir = tempfile::tempdir().unwrap();
        let frame = Frame {
            width: 2,
            height: 1,
            depth: vec![1.2345, 0.0],
            mask: vec![1, MASK_BACKGROUND],
            nocs: Some(vec![10, 20, 30, 40, 50, 60]),
            color: None,
        };
        let objects = [MetaLine { instance_id: 1, category: Category::Mug, model_id: "abc" }];
        write_image_files(dir.path(), "0003", &frame, &frame.depth, &objects).unwrap();
        let d = read_png(&dir.path().join("0003_depth.png"), None).unwrap();
        assert_eq!(d.channels, 3);
        // OpenCV BGR: ch[1] = G, ch[2] = R; 256·G + R = 1235 mm.
        let (r, g) = (d.samples[0], d.samples[1]);
        assert_eq!(256 * g + r, 1235);
        assert_eq!(decode_depth_rgb(&d.samples, 3), vec![1.235, 0.0]);
        assert_eq!(&d.samples[3..6], &[0, 0, 0]);
        let m = read_png(&dir.path().join("0003_mask.png"), None).unwrap();
        assert_eq!(m.samples, vec![1, 255]);
        let c = read_png(&dir.path().join("0003_coord.png"), None).unwrap();
        assert_eq!(c.samples, vec![10, 20, 225, 0, 0, 0]);
        let meta = std::fs::read_to_string(dir.path().join("0003_meta.txt")).unwrap();
        assert_eq!(meta, "1 6 03797390 abc\n");
    }
}
