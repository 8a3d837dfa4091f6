//! A segmentation set's samples as network batches: the point subsets, the per-point labels
//! `2c` / `2c + 1`, the seeded pooling draw of each batch, and the graphs of a micro-batch.

use std::path::Path;

use burn::tensor::Device;

use sarnet_renderer::dataset::format::DatasetReader;

use crate::data::sampling::point_subset;
use crate::model::error::{Error, Result};
use crate::segmenter::graph::{PoolDraws, SampleGraph};
use crate::segmenter::network::SegInput;

/// The points, labels and category of samples, as the network and the loss take them.
pub(super) struct Batch {
    pub(super) points: Vec<f32>,
    pub(super) targets: Vec<usize>,
    pub(super) categories: Vec<usize>,
}

/// A set with segmentation fields, and its stored point count.
pub(super) fn open_set(dir: &Path, points: usize) -> Result<(DatasetReader, usize)> {
    let set = DatasetReader::open(dir)?;
    let q = set.sample(0)?.segmentation.map(|g| g.points.len()).ok_or_else(|| {
        Error::format(
            dir,
            "its samples have no segmentation fields: build it with `sarnet dataset build \
             --segmentation`",
        )
    })?;
    if points > q {
        return Err(Error::Invalid(format!(
            "--points {points}: {} stores {q} segmentation points per sample",
            dir.display()
        )));
    }
    Ok((set, q))
}

/// Samples `indices` of `set` with `points` of their `q` points (a subset fixed per sample
/// and `subset_epoch`).
pub(super) fn batch_of(
    set: &DatasetReader,
    indices: &[usize],
    q: usize,
    points: usize,
    seed: u64,
    subset_epoch: u64,
) -> Result<Batch> {
    let mut b = Batch { points: Vec::new(), targets: Vec::new(), categories: Vec::new() };
    for &i in indices {
        let s = set.sample(i)?;
        let g = s.segmentation.ok_or_else(|| {
            let (shard, k) = set.locate(i);
            Error::Sample {
                shard: shard.into(),
                sample: k,
                message: "no segmentation fields".into(),
            }
        })?;
        let c = usize::from(s.category);
        let rows: Vec<usize> = if points == q {
            (0..q).collect()
        } else {
            point_subset(seed, subset_epoch, i, q, points, true)
        };
        for r in rows {
            b.points.extend(g.points[r]);
            b.targets.push(2 * c + usize::from(g.labels[r]));
        }
        b.categories.push(c);
    }
    Ok(b)
}

/// The pooling draw of batch `k` of epoch `epoch`.
pub(super) fn draws(seed: u64, epoch: u64, k: usize, n: usize) -> PoolDraws {
    let key = seed
        ^ epoch.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (k as u64).wrapping_mul(0xd1b5_4a32_d192_ed03);
    PoolDraws::seeded(n, key)
}

/// Graphs and device input of `b`'s samples `range`.
pub(super) fn input(
    b: &Batch,
    range: std::ops::Range<usize>,
    n: usize,
    d: &PoolDraws,
    dev: &Device,
) -> SegInput {
    let graphs: Vec<SampleGraph> = range
        .clone()
        .map(|s| {
            let p: Vec<[f32; 3]> = b.points[s * n * 3..(s + 1) * n * 3]
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            SampleGraph::new(&p, d)
        })
        .collect();
    SegInput::new(&graphs, &b.categories[range], [&d.first, &d.second], dev)
}
