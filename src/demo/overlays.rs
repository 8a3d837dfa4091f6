//! The demo's overlay pictures: validation images with the predicted and
//! the true boxes.

use super::DemoOptions;
use anyhow::Context;
use nalgebra::{Matrix4, Vector3};
use sarnet_renderer::frame::MASK_BACKGROUND;
use sarnet_renderer::sensor_images::{read_depth_m, read_mask};
use sarnet_trainer::data::DatasetReader;
use sarnet_trainer::eval::{BoxStyle, InstanceResult, Picture};
use std::path::PathBuf;

/// Colour-mapped depth of the first validation images with the predicted (magenta, with
/// axes) and true (white) boxes of every instance. Returns the files relative to `out`.
pub(super) fn draw_overlays(
    a: &DemoOptions,
    val: &DatasetReader,
    instances: &[InstanceResult],
) -> anyhow::Result<Vec<String>> {
    // The camera and the image files are the set's own (its build.json).
    let camera = val.intrinsics();
    let dir = a.out.join("overlays");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = Vec::new();
    for image in 0..a.overlays.min(a.val_images) {
        let Some(stem) = val.kept_image(image) else {
            continue;
        };
        let depth_path = PathBuf::from(format!("{}_depth.png", stem.display()));
        if !depth_path.is_file() {
            continue;
        }
        let depth = read_depth_m(&depth_path, Some((camera.width, camera.height)))?;
        let mask_path = PathBuf::from(format!("{}_mask.png", stem.display()));
        let mask = read_mask(&mask_path, Some((depth.width, depth.height)))?.values;
        let mut picture =
            Picture::from_depth_masked(depth.width, depth.height, &depth.values, |i| {
                mask.get(i).is_some_and(|&m| m != u16::from(MASK_BACKGROUND))
            });
        for inst in instances.iter().filter(|i| i.image_index == image as u32) {
            let size = Vector3::from(inst.gt_extents) * inst.gt_nocs_scale;
            picture.draw_pose(&camera, &rows(&inst.gt_pose_cv), &size, BoxStyle::GroundTruth);
            picture.draw_pose(
                &camera,
                &rows(&inst.pred_pose_cv),
                &Vector3::from(inst.pred_size_m),
                BoxStyle::Prediction,
            );
        }
        let name = format!("val-{image:04}.png");
        picture
            .write_png(&dir.join(&name))
            .with_context(|| dir.join(&name).display().to_string())?;
        files.push(format!("overlays/{name}"));
    }
    Ok(files)
}

pub(super) fn rows(m: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| m[r][c])
}
