//! The meshes a run draws: loaded in parallel, uploaded once.

use super::options::BuildOptions;
use super::plan::Plan;
use super::progress::progress_bar;
use crate::dataset::scene_plan::ModelKey;
use crate::dataset::DatasetError;
use crate::gpu::{DepthRenderer, GpuMesh};
use crate::mesh::TriMesh;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};

/// Meshes loaded at once before uploading.
const LOAD_CHUNK: usize = 32;

/// The meshes a run uses, on the GPU.
pub(super) struct Models {
    index: BTreeMap<ModelKey, usize>,
    pub(super) meshes: Vec<GpuMesh>,
    pub(super) extents: Vec<[f64; 3]>,
}

impl Models {
    pub(super) fn get(&self, key: &ModelKey) -> usize {
        self.index[key]
    }
}

/// Loads and uploads every model the pending files show.
pub(super) fn load_models(
    plan: &Plan,
    opts: &BuildOptions,
    pending: &[usize],
    renderer: &mut DepthRenderer,
) -> Result<Models, DatasetError> {
    let images: Vec<u64> = pending.iter().flat_map(|&k| plan.images_of(k)).collect();
    let used: BTreeSet<ModelKey> = images
        .par_iter()
        .map(|&i| plan.choose(opts, i))
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    let used: Vec<ModelKey> = used.into_iter().collect();
    let bar = progress_bar(opts.progress, used.len() as u64, "meshes");
    let mut models = Models {
        index: BTreeMap::new(),
        meshes: Vec::with_capacity(used.len()),
        extents: Vec::with_capacity(used.len()),
    };
    for chunk in used.chunks(LOAD_CHUNK) {
        let meshes: Vec<TriMesh> = chunk
            .par_iter()
            .map(|key| {
                let model = plan.model(key);
                let simplify = opts.config.simplify_for(model.category);
                model.load_simplified(opts.up_axis, opts.keep_images, simplify)
            })
            .collect::<Result<_, _>>()?;
        for (key, mesh) in chunk.iter().zip(meshes) {
            let e = mesh.aabb().map(|b| b.extents()).unwrap_or_default();
            models.index.insert(*key, models.meshes.len());
            models.extents.push(e.map(f64::from));
            let gpu = if plan.model(key).is_closed() || crate::mesh::is_closed_outward(&mesh) {
                renderer.upload_closed(&mesh)
            } else {
                renderer.upload(&mesh)
            };
            models.meshes.push(gpu);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(models)
}
