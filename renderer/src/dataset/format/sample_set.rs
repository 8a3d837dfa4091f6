//! Writing a complete dataset folder from samples made elsewhere (a
//! converter from another tool's data, a synthetic test set): one image a
//! sample, the given templates, and a `build.json` that records where the
//! samples came from. The folder reads like a built one.

use super::columns::Columns;
use super::hash::sha256_bytes;
use super::manifest::{claim_build_dir, finalize, BuildParams, Manifest, TemplateEntry};
use super::sample::{empty_skip_counts, Sample};
use super::shard::{write_shard_files, ShardInfo, SidecarLine};
use super::template::{template_file_name, template_obj_text};
use super::{FORMAT_VERSION, GENERATOR_VERSION, TEMPLATE_DIR};
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::config::DatasetConfig;
use crate::dataset::error::write_error;
use crate::dataset::noise::NoiseKind;
use crate::dataset::DatasetError;
use crate::mesh::lists::Split;
use crate::mesh::UpAxis;
use crate::Category;
use std::collections::BTreeMap;
use std::path::Path;

/// Writes `samples` into `dir` as shard files of `per_file` samples, with
/// `templates` (all of one point count), and finalizes the manifest.
/// Sample i is image i (its `image_index` must be i).
pub fn write_sample_set(
    dir: &Path,
    source: &str,
    samples: &[Sample],
    per_file: usize,
    templates: &BTreeMap<Category, Vec<[f32; 3]>>,
) -> Result<Manifest, DatasetError> {
    let bad = |m: String| Err(DatasetError::Options(m));
    if samples.is_empty() || per_file == 0 {
        return bad("a sample set needs samples and at least one sample a file".into());
    }
    if let Some((i, _)) = samples.iter().enumerate().find(|(i, s)| s.image_index as usize != *i) {
        return bad(format!("sample {i} has image_index {}", samples[i].image_index));
    }
    let template_points = templates.values().next().map_or(0, Vec::len);
    let points = samples[0].points.len();
    std::fs::create_dir_all(dir.join(TEMPLATE_DIR)).map_err(|e| DatasetError::io(dir, e))?;
    let mut entries = BTreeMap::new();
    for (c, t) in templates {
        let name = template_file_name(*c, t.len());
        let text = template_obj_text(t);
        let path = dir.join(TEMPLATE_DIR).join(&name);
        write_bytes_atomic(&path, text.as_bytes()).map_err(|e| write_error(&path, e))?;
        entries.insert(
            *c,
            TemplateEntry {
                file: format!("{TEMPLATE_DIR}/{name}"),
                from: source.to_string(),
                sha256: sha256_bytes(text.as_bytes()),
            },
        );
    }
    let files = samples.len().div_ceil(per_file);
    // Segmentation fields when the samples have them (all or none).
    let seg = samples.first().and_then(|s| s.segmentation.as_ref()).map_or(0, |g| g.points.len());
    let params = BuildParams {
        format_version: FORMAT_VERSION,
        generator_version: GENERATOR_VERSION,
        command_line: Vec::new(),
        seed: 0,
        source: source.to_string(),
        split: Split::Train,
        images: samples.len() as u64,
        objects_per_image: [1, 1],
        images_per_file: per_file as u64,
        files,
        noise: NoiseKind::None,
        keep_images: false,
        up_axis: UpAxis::Y,
        models: templates.keys().map(|c| (*c, 1)).collect(),
        model_selection: templates.keys().map(|c| (*c, source.to_string())).collect(),
        template_points,
        templates: entries,
        config: DatasetConfig::builtin(),
        segmentation: seg > 0,
    };
    claim_build_dir(dir, &params)?;
    for (k, chunk) in samples.chunks(per_file).enumerate() {
        let mut columns = Columns::with_capacity(points, chunk.len()).with_segmentation(seg);
        let mut lines = Vec::with_capacity(chunk.len());
        for s in chunk {
            columns.push(s);
            let category = Category::from_index(usize::from(s.category)).ok_or_else(|| {
                DatasetError::Options(format!("sample {}: category {}", s.image_index, s.category))
            })?;
            lines.push(SidecarLine {
                image_index: s.image_index,
                instance_id: s.instance_id,
                category,
                model_id: format!("{source}-{}", s.image_index),
                mesh: source.to_string(),
            });
        }
        let info = ShardInfo {
            file_index: k,
            first_image: (k * per_file) as u64,
            images: chunk.len() as u64,
            skipped: empty_skip_counts(),
            build_id: params.build_id(),
        };
        write_shard_files(dir, info, &columns, &lines)?;
    }
    finalize(dir)
}
