//! Segmenter inference: logits of a batch on the host, the object points of one cloud, and
//! `sarnet segment-forward` (file to file).
//!
//! Input file: `points` f32 `[B, N, 3]` (normalised: minus the centroid, divided by the max
//! radius), `category` integer `[B]` (0..6), optionally `pool_index_1` `[N/4]` and
//! `pool_index_2` `[N/16]` (shared by the batch; absent = the seeded draw). Output: `logits`
//! f32 `[B, N, 12]`.

use std::path::Path;

use burn::tensor::Device;
use safetensors::SafeTensors;

use super::architecture::{object_label, CLASSES};
use super::file::load_segmenter;
use super::graph::{check_point_count, PoolDraws, SampleGraph};
use super::network::{Gcn3d, SegInput};
use crate::model::error::{Error, Result};
use crate::model::storage::{
    read_categories, read_ints, read_points_file, safetensors_bytes, write_atomic,
};
use crate::model::weights::tensor_values;

/// Samples run through the network at once (its activations at 2,048 points are about
/// 150 MB per sample); results do not depend on it.
pub const SEGMENT_CHUNK: usize = 4;

/// Largest coordinate magnitude accepted in segmenter input (normalised clouds lie within 1).
pub const MAX_COORDINATE: f32 = 1e4;

/// The logits `[B, N, 12]` of `points` (`[B, N, 3]` row-major, N checked by
/// [`check_point_count`]) with the pooling rows `draws` (checked by [`PoolDraws::check`]).
pub fn logits(
    model: &Gcn3d,
    points: &[f32],
    n: usize,
    categories: &[usize],
    draws: &PoolDraws,
) -> Vec<f32> {
    let device = model.device();
    let mut out = Vec::with_capacity(categories.len() * n * CLASSES);
    for (chunk, cats) in points.chunks(SEGMENT_CHUNK * n * 3).zip(categories.chunks(SEGMENT_CHUNK))
    {
        let graphs: Vec<SampleGraph> = chunk
            .chunks_exact(n * 3)
            .map(|s| {
                let p: Vec<[f32; 3]> = s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
                SampleGraph::new(&p, draws)
            })
            .collect();
        let input = SegInput::new(&graphs, cats, [&draws.first, &draws.second], &device);
        out.extend(tensor_values(model.forward(&input)));
    }
    out
}

/// Whether each point of one cloud's logits (`[N, 12]`) is labelled "the object" of
/// `category`: the other categories' logits are masked (set to the minimum, as the reference
/// does) before the argmax, so a point is the object when logit `2c + 1` exceeds logit `2c`
/// (an equal pair resolves to the lower label, as an argmax does).
pub fn object_mask(logits: &[f32], category: usize) -> Vec<bool> {
    let (bg, obj) = (object_label(category) - 1, object_label(category));
    logits.chunks_exact(CLASSES).map(|l| l[obj] > l[bg]).collect()
}

/// Input of [`segment_forward_file`].
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFileInput {
    /// Samples.
    pub batch: usize,
    /// Points per sample.
    pub points_per_sample: usize,
    /// `[B, N, 3]` row-major.
    pub points: Vec<f32>,
    /// `[B]`, each `< 6`.
    pub categories: Vec<usize>,
    /// Given pooling rows, if any.
    pub draws: Option<PoolDraws>,
}

impl SegmentFileInput {
    /// Reads and validates a `segment-forward` input file.
    pub fn read(path: &Path) -> Result<Self> {
        read_points_file(path, |st, batch, n, points| {
            check_point_count(n).map_err(|m| Error::format(path, format!("`points`: {m}")))?;
            if let Some(i) = points.iter().position(|v| !v.is_finite() || v.abs() > MAX_COORDINATE)
            {
                return Err(Error::format(
                    path,
                    format!(
                        "`points` of sample {} holds {} (values must be finite and within \
                         ±{MAX_COORDINATE}; normalised clouds lie within 1)",
                        i / (n * 3),
                        points[i]
                    ),
                ));
            }
            let categories = read_categories(st, batch, path)?;
            let draws = pool_draws(st, n, path)?;
            Ok(SegmentFileInput { batch, points_per_sample: n, points, categories, draws })
        })
    }
}

/// The pooling rows `pool_index_1` and `pool_index_2` of an input file of `n` points per
/// sample, if it gives them (both or neither).
fn pool_draws(st: &SafeTensors<'_>, n: usize, path: &Path) -> Result<Option<PoolDraws>> {
    let names = st.names();
    let has = |n: &str| names.contains(&n);
    match (has("pool_index_1"), has("pool_index_2")) {
        (false, false) => Ok(None),
        (true, true) => {
            let rows = |name: &str| -> Result<Vec<usize>> {
                let (shape, v) = read_ints(st, name, path)?;
                if shape.len() != 1 || v.iter().any(|&r| r < 0) {
                    return Err(Error::format(
                        path,
                        format!("`{name}` must be one row of non-negative indices"),
                    ));
                }
                Ok(v.into_iter().map(|r| r as usize).collect())
            };
            let d = PoolDraws { first: rows("pool_index_1")?, second: rows("pool_index_2")? };
            d.check(n).map_err(|m| Error::format(path, m))?;
            Ok(Some(d))
        }
        _ => Err(Error::format(
            path,
            "give both `pool_index_1` and `pool_index_2`, or neither (the seeded draw)",
        )),
    }
}

/// Summary of a [`segment_forward_file`] run.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SegmentSummary {
    /// Samples processed.
    pub batch: usize,
    /// Points per sample.
    pub points: usize,
    /// Whether the pooling rows came from the input file (else the seeded draw).
    pub given_pool_indices: bool,
}

/// `sarnet segment-forward --model M --input IN --out OUT`: loads a segmenter file, runs it on
/// `device` and writes `logits` `[B, N, 12]` atomically. Without pool indices in the input the
/// draw is seeded by `seed`.
pub fn segment_forward_file(
    model: &Path,
    input: &Path,
    out: &Path,
    device: &Device,
    seed: u64,
) -> Result<SegmentSummary> {
    let file = load_segmenter(model)?;
    let input = SegmentFileInput::read(input)?;
    let n = input.points_per_sample;
    let given = input.draws.is_some();
    let draws = input.draws.clone().unwrap_or_else(|| PoolDraws::seeded(n, seed));
    let net = file.weights.to_model(device);
    let values = logits(&net, &input.points, n, &input.categories, &draws);
    let tensors = vec![("logits".to_string(), vec![input.batch, n, CLASSES], values)];
    let meta = r#"{"format":"sarnet-segment-forward","version":1}"#;
    write_atomic(out, &safetensors_bytes(&tensors, meta, out)?)?;
    Ok(SegmentSummary { batch: input.batch, points: n, given_pool_indices: given })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_object_is_where_its_label_beats_the_other_label_of_its_category() {
        let mut l = vec![0.0f32; 2 * CLASSES];
        l[2 * 3 + 1] = 1.0; // point 0: can object
        l[CLASSES + 2 * 3] = 1.0; // point 1: can background
        l[CLASSES + 1] = 9.0; // another category's "object" logit is ignored
        assert_eq!(object_mask(&l, 3), vec![true, false]);
        assert_eq!(object_mask(&l, 0), vec![false, true]);
    }
}
