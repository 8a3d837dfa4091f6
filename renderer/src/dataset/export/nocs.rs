//! `dataset export --format nocs`: a finished build as the NOCS CAMERA
//! release lays it out, so SPD's and DPDN's preprocessing and the loaders
//! of the methods built on them read it unchanged. The images are the
//! build's kept ones (`--keep-images`), or the export renders them first
//! (`super::rendered_images`).
//!
//! - `CAMERA/{split}/{05d}/{04d}_{color,depth,mask,coord}.png`, `_meta.txt`:
//!   exactly 10 consecutive images a folder, numbered from 0 without gaps
//!   over the images SPD keeps (no object box over 600×440, at least one
//!   instance with 64 pixels of depth; the others are left out, and
//!   `sarnet_export.json` says which build image each exported one is).
//!   `_depth.png` holds the objects only (0 elsewhere, as CAMERA's) in the
//!   3-channel encoding; colour, mask, coord and meta are the kept files.
//! - `camera_full_depths/{split}/{05d}/{04d}_composed.png`: the whole kept
//!   depth image (support plane and background too), uint16 millimetres.
//! - `obj_models/{split}/{synset}/{model_id}/model.obj`, `bbox.txt`
//!   (`obj_models`), every synset folder present.
//! - `camera` → `CAMERA` and `real` → `Real` (symlinks, the DPDN family's
//!   spelling), empty `Real/{train,test}` and `obj_models/{real_train,real_test}`,
//!   which SPD's and DPDN's scripts list.
//! - val builds: `results/nocs_results/val/results_val_{05d}_{04d}.pkl`
//!   with `gt_class_ids`, `gt_bboxes` (y1, x1, y2, x2), `gt_RTs` (sRT: the
//!   NOCS-frame coordinate minus 0.5 to the OpenCV camera, metres) and
//!   `gt_handle_visibility`, written by `scripts/nocs_results_pkl.py`.
//!
//! Per image, the meta file is written last, so an image whose `_meta.txt`
//! exists is complete and a rerun skips it.

use super::kept_image::{kept_file, InstanceBox};
use super::obj_models::write_model;
use super::rebuild::RebuiltSet;
use super::ExportedImage;
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::error::write_error;
use crate::dataset::format::kept_image;
use crate::dataset::format::nocs_files::encode_depth_rgb;
use crate::dataset::DatasetError;
use crate::frame::MASK_BACKGROUND;
use crate::image_io::{write_png_rgb8_fast, write_png_u16_fast};
use crate::Category;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The model SPD drops by name (an improper CAMERA mug).
pub const SPD_DROPPED_MODEL: &str = "b9be7cfe653740eb7633a2dd89cec754";

/// `ROOT/CAMERA/{split}/{05d}/{04d}` of exported image `n` (append `_color.png`, …).
pub fn exported_stem(root: &Path, split: &str, n: u64) -> PathBuf {
    root.join("CAMERA").join(split).join(format!("{:05}", n / 10)).join(format!("{:04}", n % 10))
}

/// The `name` of exported image `n` in `sarnet_export.json`: `train/00000/0000`.
pub fn exported_name(split: &str, n: u64) -> String {
    format!("{split}/{:05}/{:04}", n / 10, n % 10)
}

fn copy(from: &Path, to: &Path) -> Result<(), DatasetError> {
    let bytes = std::fs::read(from).map_err(|e| DatasetError::io(from, e))?;
    write_bytes_atomic(to, &bytes).map_err(|e| write_error(to, e))
}

/// The folders and links every NOCS export root has.
pub fn prepare_root(root: &Path, split: &str) -> Result<(), DatasetError> {
    for dir in ["Real/train", "Real/test", "obj_models/real_train", "obj_models/real_test"] {
        let d = root.join(dir);
        std::fs::create_dir_all(&d).map_err(|e| DatasetError::io(&d, e))?;
    }
    for c in Category::ALL {
        let d = root.join("obj_models").join(split).join(c.synset());
        std::fs::create_dir_all(&d).map_err(|e| DatasetError::io(&d, e))?;
    }
    let d = root.join("CAMERA").join(split);
    std::fs::create_dir_all(&d).map_err(|e| DatasetError::io(&d, e))?;
    // The DPDN family spells both folders lower-case.
    for (link, target) in [("camera", "CAMERA"), ("real", "Real")] {
        let link = root.join(link);
        if std::fs::symlink_metadata(&link).is_err() {
            #[cfg(unix)]
            std::os::unix::fs::symlink(target, &link).map_err(|e| DatasetError::io(&link, e))?;
        }
    }
    Ok(())
}

/// Writes exported image `image.number` from kept image `image.image_index` of the
/// build's image folders under `images` (the build's own, or the export's render of
/// them); false when a previous run finished it (its `_meta.txt` exists).
pub fn write_image(
    set: &RebuiltSet,
    images: &Path,
    root: &Path,
    split: &str,
    image: &ExportedImage,
) -> Result<bool, DatasetError> {
    let dst = exported_stem(root, split, image.number);
    if kept_file(&dst, "_meta.txt").is_file() {
        return Ok(false);
    }
    let p = set.params();
    let src = kept_image(images, p.images_per_file, image.image_index);
    let dir = dst.parent().expect("a stem has a folder");
    std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
    let color = kept_file(&src, "_color.png");
    if !color.is_file() {
        return Err(DatasetError::invalid(
            &color,
            "missing: the build has no colour images (built before sarnet wrote them); build it again with --keep-images",
        ));
    }
    copy(&color, &kept_file(&dst, "_color.png"))?;
    for suffix in ["_mask.png", "_coord.png"] {
        copy(&kept_file(&src, suffix), &kept_file(&dst, suffix))?;
    }
    let (mask, depth_mm) = super::kept_image::read_mask_and_depth(&src)?;
    let (w, h) = (mask.width, mask.height);
    // Objects only, as CAMERA's depth files: metres back from millimetres are exact.
    let objects: Vec<f32> = depth_mm
        .iter()
        .zip(&mask.samples)
        .map(|(&mm, &m)| if m as u8 == MASK_BACKGROUND { 0.0 } else { f32::from(mm) / 1000.0 })
        .collect();
    let path = kept_file(&dst, "_depth.png");
    write_png_rgb8_fast(&path, w, h, &encode_depth_rgb(&objects))
        .map_err(|e| write_error(&path, e))?;
    let full =
        root.join("camera_full_depths").join(split).join(format!("{:05}", image.number / 10));
    std::fs::create_dir_all(&full).map_err(|e| DatasetError::io(&full, e))?;
    let path = full.join(format!("{:04}_composed.png", image.number % 10));
    write_png_u16_fast(&path, w, h, &depth_mm).map_err(|e| write_error(&path, e))?;
    let meta = kept_file(&src, "_meta.txt");
    let text = std::fs::read_to_string(&meta).map_err(|e| DatasetError::io(&meta, e))?;
    if let Some(line) = text.lines().find(|l| l.split(' ').nth(3) == Some(SPD_DROPPED_MODEL)) {
        return Err(DatasetError::invalid(
            &meta,
            format!("shows model {SPD_DROPPED_MODEL} ({line}), which SPD drops by name; leave it out of the model lists and build again"),
        ));
    }
    copy(&meta, &kept_file(&dst, "_meta.txt"))?;
    Ok(true)
}

/// Writes the `obj_models` of every mesh the set's images show (already loaded).
pub fn write_obj_models(set: &RebuiltSet, root: &Path, split: &str) -> Result<(), DatasetError> {
    for (key, mesh) in set.meshes() {
        let model = set.model(key);
        let dir =
            root.join("obj_models").join(split).join(key.category.synset()).join(&model.model_id);
        write_model(&dir, mesh)?;
    }
    Ok(())
}

/// One image's record of NOCS's ground-truth result file.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GtRecord {
    /// Where the `.pkl` goes.
    pub path: PathBuf,
    pub gt_class_ids: Vec<u32>,
    pub gt_bboxes: Vec<[u32; 4]>,
    #[serde(rename = "gt_RTs")]
    pub gt_rts: Vec<[[f64; 4]; 4]>,
    pub gt_handle_visibility: Vec<u8>,
}

/// The ground-truth record of exported image `image` with the instances `boxes` (from its
/// mask); `handles` maps (image, instance id) to the stored handle visibility.
pub fn gt_record(
    set: &RebuiltSet,
    root: &Path,
    image: &ExportedImage,
    boxes: &[InstanceBox],
    handles: &BTreeMap<(u64, u8), u8>,
) -> Result<GtRecord, DatasetError> {
    let placed = set.instances(image.image_index)?;
    let mut rec = GtRecord {
        path: root.join("results/nocs_results/val").join(format!(
            "results_val_{:05}_{:04}.pkl",
            image.number / 10,
            image.number % 10
        )),
        gt_class_ids: Vec::new(),
        gt_bboxes: Vec::new(),
        gt_rts: Vec::new(),
        gt_handle_visibility: Vec::new(),
    };
    for b in boxes {
        let Some(o) = placed.iter().find(|o| o.instance_id == b.instance_id) else {
            return Err(DatasetError::Options(format!(
                "image {}: mask id {} is not an object the build placed",
                image.image_index, b.instance_id
            )));
        };
        let mut rt = [[0.0; 4]; 4];
        for r in 0..3 {
            for c in 0..3 {
                rt[r][c] = o.nocs_scale * o.rot_cv[(r, c)];
            }
            rt[r][3] = o.t_cv[r];
        }
        rt[3][3] = 1.0;
        rec.gt_class_ids.push(o.category.index() as u32 + 1);
        rec.gt_bboxes.push(b.bbox);
        rec.gt_rts.push(rt);
        rec.gt_handle_visibility
            .push(handles.get(&(image.image_index, b.instance_id)).copied().unwrap_or(1));
    }
    Ok(rec)
}
