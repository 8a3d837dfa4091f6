//! A finished build's scenes recovered from its `build.json`: the same
//! catalogue, the same model choice and placement of every image (they come
//! from the seeded streams alone), and the meshes as they were rendered.
//! Exports read every per-image ground truth from here, including the
//! instances that gave no training sample.

use crate::dataset::build::plan::Plan;
use crate::dataset::build::BuildOptions;
use crate::dataset::extract::InstanceSpec;
use crate::dataset::format::manifest::{read_manifest, BuildParams, Manifest};
use crate::dataset::format::TEMPLATE_DIR;
use crate::dataset::scene_plan::{place, ImagePlan, ModelKey};
use crate::dataset::source::{ModelRef, SourceSpec};
use crate::dataset::DatasetError;
use crate::mesh::TriMesh;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A finished build, its plan recovered and its meshes loaded.
pub struct RebuiltSet {
    pub dir: PathBuf,
    pub manifest: Manifest,
    plan: Plan,
    opts: BuildOptions,
    meshes: BTreeMap<ModelKey, TriMesh>,
}

/// The options a build with these parameters ran with (`lists`: the model-id lists folder,
/// recovered from the recorded selection, else `shapenet_lists`).
fn options_of(dir: &Path, p: &BuildParams) -> Result<BuildOptions, DatasetError> {
    let bad = |m: String| DatasetError::invalid(&dir.join("build.json"), m);
    let source: SourceSpec = p.source.parse().map_err(bad)?;
    let mut opts = BuildOptions::new(source, p.split, dir.to_path_buf(), p.images, p.seed);
    opts.objects_per_image = (p.objects_per_image[0], p.objects_per_image[1]);
    opts.images_per_file = Some(p.images_per_file);
    opts.template_points = p.template_points;
    opts.keep_images = p.keep_images;
    opts.noise = p.noise;
    opts.segmentation = p.segmentation;
    opts.config = p.config.clone();
    opts.up_axis = p.up_axis;
    opts.command_line = p.command_line.clone();
    if let Some(list) = p.model_selection.values().find_map(|s| s.strip_prefix("list ")) {
        if let Some(parent) = Path::new(list).parent() {
            opts.lists = parent.to_path_buf();
        }
    }
    // The build keeps the templates it used: read those instead of sampling or finding
    // them again (the recorded origin differs, which `open` allows).
    opts.templates = Some(dir.join(TEMPLATE_DIR));
    Ok(opts)
}

impl RebuiltSet {
    /// Opens the finished build in `dir` and recovers its plan; the recovered catalogue must
    /// be the one the build recorded (same source, lists and counts).
    pub fn open(dir: &Path) -> Result<RebuiltSet, DatasetError> {
        let manifest = read_manifest(dir)?;
        let p = &manifest.build;
        let opts = options_of(dir, p)?;
        let plan = Plan::new(&opts)?;
        let (again, _) = plan.params(&opts);
        let differences: Vec<String> =
            again.differences(p).into_iter().filter(|d| !d.starts_with("templates")).collect();
        if !differences.is_empty() {
            return Err(DatasetError::invalid(
                &dir.join("build.json"),
                format!(
                    "the build cannot be recovered here (is its source at the recorded path?): {}",
                    differences.join("; ")
                ),
            ));
        }
        Ok(RebuiltSet { dir: dir.to_path_buf(), manifest, plan, opts, meshes: BTreeMap::new() })
    }

    /// The options the build ran with, as recovered.
    pub fn build_options(&self) -> &BuildOptions {
        &self.opts
    }

    /// Number of images of the build.
    pub fn images(&self) -> u64 {
        self.opts.images
    }

    pub fn params(&self) -> &BuildParams {
        &self.manifest.build
    }

    /// Loads every mesh the images `images` show (in parallel), once.
    pub fn load_meshes(&mut self, images: impl Iterator<Item = u64>) -> Result<(), DatasetError> {
        let used: BTreeSet<ModelKey> =
            images.flat_map(|i| self.plan.choose(&self.opts, i)).collect();
        let todo: Vec<ModelKey> =
            used.into_iter().filter(|k| !self.meshes.contains_key(k)).collect();
        let up = self.opts.up_axis;
        let loaded: Vec<TriMesh> = todo
            .par_iter()
            .map(|k| {
                // As the build drew it: simplified where the build's config simplified it.
                let simplify = self.opts.config.simplify_for(k.category);
                self.plan.model(k).load_simplified(up, false, simplify)
            })
            .collect::<Result<_, _>>()?;
        self.meshes.extend(todo.into_iter().zip(loaded));
        Ok(())
    }

    /// The mesh of `key` as it was rendered (NOCS canonical frame); loaded by `load_meshes`.
    pub fn mesh(&self, key: &ModelKey) -> Option<&TriMesh> {
        self.meshes.get(key)
    }

    /// The meshes loaded so far.
    pub fn meshes(&self) -> impl Iterator<Item = (&ModelKey, &TriMesh)> {
        self.meshes.iter()
    }

    pub fn model(&self, key: &ModelKey) -> &ModelRef {
        self.plan.model(key)
    }

    /// The objects of image `image` as they were placed and rendered (their meshes must be
    /// loaded).
    pub fn instances(&self, image: u64) -> Result<Vec<InstanceSpec>, DatasetError> {
        let chosen = self.plan.choose(&self.opts, image);
        let mut extents = Vec::with_capacity(chosen.len());
        for key in &chosen {
            let mesh = self.meshes.get(key).ok_or_else(|| {
                DatasetError::Options(format!("image {image}: mesh of {key:?} not loaded"))
            })?;
            extents.push(mesh.aabb().map(|b| b.extents()).unwrap_or_default().map(f64::from));
        }
        let placed: ImagePlan =
            place(self.opts.seed, image, &chosen, |slot| extents[slot], &self.opts.config);
        Ok(placed.instances(&chosen, |slot| extents[slot]))
    }
}
