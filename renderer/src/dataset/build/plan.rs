//! The fixed facts of a build: the catalogue of models, the shard unit, the
//! templates, and the `build.json` they make.

use super::options::BuildOptions;
use crate::dataset::format::hash::sha256_bytes;
use crate::dataset::format::manifest::{BuildParams, TemplateEntry};
use crate::dataset::format::template::{
    read_template, template_file_name, template_obj_text, template_path,
};
use crate::dataset::format::{FORMAT_VERSION, GENERATOR_VERSION, TEMPLATE_DIR};
use crate::dataset::scene_plan::{choose_models, ModelKey};
use crate::dataset::source::{template_model, Catalogue, ModelRef};
use crate::dataset::template_sampling::template_from_mesh;
use crate::dataset::DatasetError;
use crate::Category;
use std::collections::BTreeMap;

/// The fixed facts of a build: catalogue, shard unit and templates.
pub(crate) struct Plan {
    pub(crate) catalogue: Catalogue,
    /// (category, weight, models) for `choose_models`, in category order.
    pools: Vec<(Category, f64, usize)>,
    images: u64,
    pub(crate) images_per_file: u64,
    pub(crate) files: usize,
    templates: BTreeMap<Category, (Vec<u8>, String)>,
}

impl Plan {
    pub(crate) fn new(opts: &BuildOptions) -> Result<Plan, DatasetError> {
        let images_per_file = opts.images_per_file()?;
        let files = opts.images.div_ceil(images_per_file) as usize;
        let wanted: Vec<Category> = opts
            .config
            .categories
            .iter()
            .filter(|(_, c)| c.weight > 0.0)
            .map(|(k, _)| *k)
            .collect();
        let catalogue = Catalogue::new(
            &opts.source,
            opts.split,
            &wanted,
            opts.config.procedural.pool_size,
            &opts.lists,
        )?;
        let pools = catalogue
            .by_category
            .iter()
            .map(|(c, models)| (*c, opts.config.categories[c].weight, models.len()))
            .collect();
        let mut templates = BTreeMap::new();
        for c in catalogue.categories() {
            templates.insert(c, Self::template(opts, c)?);
        }
        Ok(Plan { catalogue, pools, images: opts.images, images_per_file, files, templates })
    }

    /// The template file's bytes and where they came from.
    fn template(opts: &BuildOptions, c: Category) -> Result<(Vec<u8>, String), DatasetError> {
        let n = opts.template_points;
        if let Some(dir) = &opts.templates {
            let path = template_path(dir, c, n);
            read_template(&path, n)?;
            let bytes = std::fs::read(&path).map_err(|e| DatasetError::io(&path, e))?;
            return Ok((bytes, path.display().to_string()));
        }
        let model = template_model(&opts.source, c, opts.config.procedural.pool_size, &opts.lists)?;
        let mesh = model.load(opts.up_axis, false)?;
        let t = &opts.config.templates;
        let points = template_from_mesh(&mesh, c, n, t.surface_samples, t.sampling_seed);
        Ok((template_obj_text(&points).into_bytes(), model.mesh))
    }

    pub(crate) fn params(&self, opts: &BuildOptions) -> (BuildParams, Vec<(String, Vec<u8>)>) {
        let mut entries = BTreeMap::new();
        let mut files = Vec::new();
        for (c, (bytes, from)) in &self.templates {
            let name = template_file_name(*c, opts.template_points);
            entries.insert(
                *c,
                TemplateEntry {
                    file: format!("{TEMPLATE_DIR}/{name}"),
                    from: from.clone(),
                    sha256: sha256_bytes(bytes),
                },
            );
            files.push((name, bytes.clone()));
        }
        let params = BuildParams {
            format_version: FORMAT_VERSION,
            generator_version: GENERATOR_VERSION,
            command_line: opts.command_line.clone(),
            seed: opts.seed,
            source: opts.source.to_string(),
            split: opts.split,
            images: opts.images,
            objects_per_image: [opts.objects_per_image.0, opts.objects_per_image.1],
            images_per_file: self.images_per_file,
            files: self.files,
            noise: opts.noise,
            keep_images: opts.keep_images,
            up_axis: opts.up_axis,
            models: self.catalogue.by_category.iter().map(|(c, m)| (*c, m.len())).collect(),
            model_selection: self.catalogue.selection.clone(),
            template_points: opts.template_points,
            templates: entries,
            config: opts.config.clone(),
            segmentation: opts.segmentation,
        };
        (params, files)
    }

    /// The images of file k: [k·M, min((k+1)·M, images)).
    pub(super) fn images_of(&self, k: usize) -> std::ops::Range<u64> {
        let first = k as u64 * self.images_per_file;
        first..(first + self.images_per_file).min(self.images)
    }

    pub(crate) fn model(&self, key: &ModelKey) -> &ModelRef {
        &self.catalogue.by_category[&key.category][key.index]
    }

    pub(crate) fn choose(&self, opts: &BuildOptions, image: u64) -> Vec<ModelKey> {
        choose_models(opts.seed, image, opts.objects_per_image, &self.pools)
    }
}
