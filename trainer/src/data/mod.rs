//! How training and evaluation read datasets: through the dataset format's
//! reader (`sarnet_renderer::dataset::format`), which verifies the manifest,
//! the shards and the templates, plus what SAR-Net needs of a sample (its
//! category and 36-point template) and the seeded draws of [`sampling`].

pub mod sampling;

pub use sarnet_renderer::dataset::format::{DatasetReader, Sample};

use std::path::Path;

use sarnet_renderer::Category;

use crate::model::architecture::TEMPLATE_POINTS;
use crate::model::error::{Error, Result};

/// A 36-point category template.
pub type Template = [[f32; 3]; TEMPLATE_POINTS];

/// Opens a dataset folder written by `sarnet dataset build` and checks that
/// its templates have the 36 points SAR-Net takes.
pub fn open(dir: &Path) -> Result<DatasetReader> {
    let set = DatasetReader::open(dir)?;
    if set.template_points() != TEMPLATE_POINTS {
        return Err(Error::format(
            dir,
            format!(
                "its templates have {} points; SAR-Net takes {TEMPLATE_POINTS} (build with \
                 --template-points {TEMPLATE_POINTS})",
                set.template_points()
            ),
        ));
    }
    Ok(set)
}

/// The template of `category` in `set`.
pub fn template(set: &DatasetReader, category: Category) -> Result<&Template> {
    let points = set.template(category).ok_or_else(|| {
        Error::format(set.dir(), format!("the manifest lists no template for `{category}`"))
    })?;
    points.try_into().map_err(|_| {
        Error::format(
            set.dir(),
            format!(
                "the `{category}` template has {} points; SAR-Net takes {TEMPLATE_POINTS}",
                points.len()
            ),
        )
    })
}

/// Sample `index` of `set` with its category and template.
pub fn read(set: &DatasetReader, index: usize) -> Result<(Sample, Category, &Template)> {
    let sample = set.sample(index)?;
    let category = Category::from_index(usize::from(sample.category)).ok_or_else(|| {
        let (shard, in_shard) = set.locate(index);
        Error::Sample {
            shard: shard.to_path_buf(),
            sample: in_shard,
            message: format!("`category` is {}; categories are 0..=5", sample.category),
        }
    })?;
    Ok((sample, category, template(set, category)?))
}

/// The rotation of a sample, row-major.
pub fn rotation_rows(sample: &Sample) -> [f32; 9] {
    let r = sample.rotation;
    [r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2]]
}
