//! `dataset export --format sarnet-reference`: what the SAR-Net reference
//! trainer (hetolin/SAR-Net `dataset.py`, `generate_json.py`,
//! `train_sarnet.py`) reads, one sample at a time:
//!
//! - `ROOT/camera_{split}_processed/<category>/<model_id>/<k>_obsv.obj`:
//!   all stored points (frame P), `v x y z` lines; `_SC.obj` the symmetric
//!   points in the same order (the loader draws 1,024 indices and applies
//!   them to both); `_SA.obj` the template rotated by R (R·K, as the loader
//!   recomputes it); `_rot.txt` R (object to the GL camera), 3×3;
//!   `_sOC.txt` OC then the normalisation radius s (the loader drops the
//!   last number); `_OS.txt` the three sizes. `<k>` is the sample's global
//!   index; numbers are written in Rust's shortest exact form, so every f32
//!   reads back bit for bit.
//! - `ROOT/template_FPS/<category>_fps_<n>_normalized.obj`: the build's templates.
//! - `ROOT/camera_{split}.json`: `[obsv, SA, SC, sOC, OS, rot, category_id]` per sample
//!   with absolute paths, unshuffled, in shard order (entry k is sample k), the list
//!   `generate_json.py` writes.
//!
//! `_rot.txt` is written last: a sample whose `_rot.txt` exists is complete.

use super::kept_image::kept_file as with;
use super::{ExportOptions, ExportSummary};
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::build::progress::progress_bar;
use crate::dataset::error::write_error;
use crate::dataset::format::manifest::to_json_text;
use crate::dataset::format::shard::read_sidecar;
use crate::dataset::format::template::template_file_name;
use crate::dataset::{DatasetError, DatasetReader};
use crate::Category;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The six files of a sample, in the order of `camera_train.json`'s entries.
const FILES: [&str; 6] = ["obsv.obj", "SA.obj", "SC.obj", "sOC.txt", "OS.txt", "rot.txt"];

fn points_obj(points: impl Iterator<Item = [f32; 3]>) -> String {
    let mut s = String::new();
    for p in points {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    s
}

fn write(path: &Path, text: &str) -> Result<(), DatasetError> {
    write_bytes_atomic(path, text.as_bytes()).map_err(|e| write_error(path, e))
}

/// The stem `ROOT/camera_{split}_processed/<category>/<model_id>/<k>_` of sample `k`.
fn sample_stem(root: &Path, split: &str, category: Category, model_id: &str, k: usize) -> PathBuf {
    root.join(format!("camera_{split}_processed"))
        .join(category.name())
        .join(model_id)
        .join(format!("{k}_"))
}

pub(super) fn export_reference(opts: &ExportOptions) -> Result<ExportSummary, DatasetError> {
    let reader = DatasetReader::open(&opts.data)?;
    let build = &reader.manifest().build;
    let split = build.split.name();
    let (index, count) = opts.shard;
    let root = std::fs::canonicalize(&opts.out).unwrap_or_else(|_| opts.out.clone());
    // Templates.
    let tdir = root.join("template_FPS");
    std::fs::create_dir_all(&tdir).map_err(|e| DatasetError::io(&tdir, e))?;
    for (c, points) in reader.templates() {
        let name = template_file_name(*c, reader.template_points());
        write(&tdir.join(name), &points_obj(points.iter().copied()))?;
    }
    // Model ids of every sample, from the sidecars (the json lists them all).
    let mut lines = Vec::with_capacity(reader.len());
    for e in &reader.manifest().shards {
        lines.extend(read_sidecar(&reader.dir().join(&e.sidecar))?);
    }
    if lines.len() != reader.len() {
        return Err(DatasetError::invalid(
            &reader.dir().join("manifest.json"),
            format!("the sidecars list {} samples, the shards hold {}", lines.len(), reader.len()),
        ));
    }
    let stems: Vec<PathBuf> = lines
        .iter()
        .enumerate()
        .map(|(k, l)| sample_stem(&root, split, l.category, &l.model_id, k))
        .collect();
    let mine: Vec<usize> =
        (0..reader.len()).filter(|k| k % count as usize == index as usize).collect();
    let bar = progress_bar(opts.progress, mine.len() as u64, "samples exported");
    let written = AtomicU64::new(0);
    mine.par_iter().try_for_each(|&k| {
        let stem = &stems[k];
        if with(stem, "rot.txt").is_file() {
            bar.inc(1);
            return Ok(());
        }
        let s = reader.sample(k)?;
        if s.category != lines[k].category.index() as u8 {
            return Err(DatasetError::Sample {
                path: reader.locate(k).0.to_path_buf(),
                sample: reader.locate(k).1,
                message: format!(
                    "category {} but its sidecar line says {}",
                    s.category, lines[k].category
                ),
            });
        }
        let template = reader.template(lines[k].category).ok_or_else(|| {
            DatasetError::Options(format!("no template for {}", lines[k].category))
        })?;
        let dir = stem.parent().expect("a stem has a folder");
        std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
        let r = s.rotation;
        let rotate =
            |p: &[f32; 3]| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]);
        write(&with(stem, "obsv.obj"), &points_obj(s.points.iter().copied()))?;
        write(&with(stem, "SA.obj"), &points_obj(template.iter().map(rotate)))?;
        write(&with(stem, "SC.obj"), &points_obj(s.sym_points.iter().copied()))?;
        let (c, z) = (s.center, s.size);
        write(&with(stem, "sOC.txt"), &format!("{} {} {} {}\n", c[0], c[1], c[2], s.radius))?;
        write(&with(stem, "OS.txt"), &format!("{} {} {}\n", z[0], z[1], z[2]))?;
        let rot: String =
            r.iter().map(|row| format!("{} {} {}\n", row[0], row[1], row[2])).collect();
        write(&with(stem, "rot.txt"), &rot)?;
        written.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    // The list, the same from every share.
    let entries: Vec<serde_json::Value> = stems
        .iter()
        .zip(&lines)
        .map(|(stem, l)| {
            let mut e: Vec<serde_json::Value> =
                FILES.iter().map(|f| with(stem, f).display().to_string().into()).collect();
            e.push(l.category.index().into());
            serde_json::Value::Array(e)
        })
        .collect();
    let json = root.join(format!("camera_{split}.json"));
    write(&json, &to_json_text(&entries))?;
    Ok(ExportSummary::counts(reader.len() as u64, mine.len() as u64, written.into_inner(), 0))
}
