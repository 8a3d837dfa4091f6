//! A small synthetic dataset written in the real format (no rendering): samples with
//! valid invariants, and two-point templates.

use sarnet_renderer::dataset::format::sample_set::write_sample_set;
use sarnet_renderer::dataset::format::Sample;
use sarnet_renderer::Category;
use std::collections::BTreeMap;
use std::path::Path;

/// Points a synthetic sample stores.
pub const POINTS: usize = 8;

/// Synthetic sample `i` (image `i`, category `i % categories`).
pub fn synthetic_sample(i: u32, categories: u8) -> Sample {
    Sample {
        points: (0..POINTS).map(|j| [0.1 * j as f32, -0.05 * i as f32, 0.2]).collect(),
        sym_points: (0..POINTS).map(|j| [-0.1 * j as f32, 0.05, 0.2]).collect(),
        rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        center: [0.1, 0.2, 0.3],
        size: [0.5, 0.6, 0.7],
        centroid: [0.0, 0.0, -1.0],
        radius: 0.05,
        category: (i % u32::from(categories)) as u8,
        nocs_scale: 0.15,
        extents: [0.5, 0.6, 0.62],
        pose_cv: [[1.0, 0.0, 0.0, 0.1], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0; 4]],
        handle_visible: 1,
        num_valid: POINTS as i32,
        image_index: i,
        instance_id: 1,
        segmentation: None,
    }
}

/// A finished set in `dir` of `n` synthetic samples of the first `categories` categories,
/// `per_file` a shard, with a two-point template for each; `edit` changes sample 3.
pub fn synthetic_set(
    dir: &Path,
    n: u32,
    categories: u8,
    per_file: usize,
    edit: impl Fn(&mut Sample),
) {
    let t: Vec<[f32; 3]> = vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]];
    let templates: BTreeMap<Category, Vec<[f32; 3]>> =
        Category::ALL[..usize::from(categories)].iter().map(|c| (*c, t.clone())).collect();
    let samples: Vec<Sample> = (0..n)
        .map(|i| {
            let mut s = synthetic_sample(i, categories);
            if i == 3 {
                edit(&mut s);
            }
            s
        })
        .collect();
    write_sample_set(dir, "synthetic-test", &samples, per_file, &templates).unwrap();
}
