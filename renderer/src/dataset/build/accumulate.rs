//! What images and shard files give, and the samples of one file folded
//! in image order.

use super::plan::Plan;
use crate::dataset::format::sample::{empty_skip_counts, Sample, SkipCounts, SkipReason};
use crate::dataset::format::shard::SidecarLine;
use crate::dataset::format::Columns;
use crate::dataset::scene_plan::ModelKey;

/// What one image gave.
#[derive(Default)]
pub(super) struct ImageOutput {
    pub(super) samples: Vec<(Sample, ModelKey)>,
    /// Skips indexed by `SkipReason as usize`.
    pub(super) skipped: [u64; 4],
}

/// What one shard file got.
pub(super) struct FileOutcome {
    pub(super) images: u64,
    pub(super) samples: u64,
    pub(super) skipped: SkipCounts,
}

/// Samples of one file, gathered in image order.
pub(super) struct Accumulator {
    pub(super) columns: Columns,
    pub(super) sidecar: Vec<SidecarLine>,
    pub(super) skipped: SkipCounts,
}

impl Accumulator {
    /// Room for `most` samples up front: no reallocation copies (untouched
    /// capacity costs no resident memory).
    /// `seg_points` is 0 without segmentation fields.
    pub(super) fn new(points: usize, seg_points: usize, most: usize) -> Accumulator {
        Accumulator {
            columns: Columns::with_capacity(points, most).with_segmentation(seg_points),
            sidecar: Vec::with_capacity(most),
            skipped: empty_skip_counts(),
        }
    }

    pub(super) fn add(&mut self, plan: &Plan, out: ImageOutput) {
        for (s, key) in &out.samples {
            self.columns.push(s);
            let m = plan.model(key);
            self.sidecar.push(SidecarLine {
                image_index: s.image_index,
                instance_id: s.instance_id,
                category: m.category,
                model_id: m.model_id.clone(),
                mesh: m.mesh.clone(),
            });
        }
        for (reason, n) in SkipReason::ALL.iter().zip(out.skipped) {
            *self.skipped.entry(reason.name().to_string()).or_default() += n;
        }
    }
}
