//! `sarnet bench dataset`: end-to-end throughput of a procedural build
//! (mesh generation, rendering, extraction, writing) in instances per
//! second, with peak memory.

use super::build::{build, BuildOptions};
use super::source::SourceSpec;
use super::DatasetError;
use crate::bench::peak_rss_mb;
use crate::mesh::lists::Split;
use serde::Serialize;
use std::path::PathBuf;

/// The figures printed as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetBench {
    pub adapter: Option<String>,
    pub images: u64,
    pub instances: u64,
    pub objects_per_image: [u32; 2],
    pub noise: String,
    /// Wall time of the whole build, setup included.
    pub seconds: f64,
    /// Instances written per second of `seconds` (end to end).
    pub instances_per_second: f64,
    pub images_per_second: f64,
    /// Catalogue, templates, procedural meshes, GPU start-up.
    pub setup_seconds: f64,
    /// Instances per second after setup.
    pub steady_instances_per_second: f64,
    /// Minutes a 60,000-instance SAR-Net(small) set takes at these rates.
    pub minutes_for_60k_instances: f64,
    /// Minutes the paper-scale 623,143-instance SAR-Net(small) set takes at these rates.
    pub minutes_for_paper_set: f64,
    /// Whether the segmenter's fields were written.
    pub segmentation: bool,
    pub peak_rss_mb: f64,
}

/// Instances of the paper's SAR-Net(small) training set.
pub const PAPER_SET_INSTANCES: f64 = 623_143.0;

/// A build with the sensor model or segmentation fields and, in the same run, the plain
/// build (no noise, no segmentation) it is compared with.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetBenchVsPlain {
    #[serde(flatten)]
    pub this: DatasetBench,
    /// The plain build of the same images, when `this` is not plain itself.
    pub plain: Option<DatasetBench>,
    /// `this` over `plain`, steady instances per second.
    pub ratio_to_plain: Option<f64>,
}

/// Runs `plain` first (unless `opts` is the plain build), then `opts`.
pub fn bench_dataset_vs_plain(
    opts: BuildOptions,
    plain: BuildOptions,
    out: Option<PathBuf>,
) -> Result<DatasetBenchVsPlain, DatasetError> {
    let is_plain = opts.noise == plain.noise && opts.segmentation == plain.segmentation;
    let base = if is_plain { None } else { Some(bench_dataset(plain, None)?) };
    let this = bench_dataset(opts, out)?;
    let ratio = base
        .as_ref()
        .map(|b| this.steady_instances_per_second / b.steady_instances_per_second.max(1e-9));
    Ok(DatasetBenchVsPlain { this, plain: base, ratio_to_plain: ratio })
}

/// Builds `images` procedural images into `out` (a fresh temporary folder
/// when None, removed afterwards) and reports the throughput.
pub fn bench_dataset(
    mut opts: BuildOptions,
    out: Option<PathBuf>,
) -> Result<DatasetBench, DatasetError> {
    opts.source = SourceSpec::Procedural;
    opts.split = Split::Train;
    let temporary = out.is_none();
    let dir = out.unwrap_or_else(|| {
        std::env::temp_dir().join(format!("sarnet-bench-dataset-{}", std::process::id()))
    });
    if temporary && dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
    }
    opts.out = dir.clone();
    let result = build(&opts);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let s = result?;
    let steady = (s.total_seconds - s.setup_seconds).max(1e-9);
    let rate = s.samples_written as f64 / s.total_seconds.max(1e-9);
    let steady_rate = s.samples_written as f64 / steady;
    Ok(DatasetBench {
        adapter: s.adapter,
        images: s.images_rendered,
        instances: s.samples_written,
        objects_per_image: [opts.objects_per_image.0, opts.objects_per_image.1],
        noise: opts.noise.to_string(),
        seconds: s.total_seconds,
        instances_per_second: rate,
        images_per_second: s.images_rendered as f64 / s.total_seconds.max(1e-9),
        setup_seconds: s.setup_seconds,
        steady_instances_per_second: steady_rate,
        minutes_for_60k_instances: (s.setup_seconds + 60_000.0 / steady_rate.max(1e-9)) / 60.0,
        minutes_for_paper_set: (s.setup_seconds + PAPER_SET_INSTANCES / steady_rate.max(1e-9))
            / 60.0,
        segmentation: opts.segmentation,
        peak_rss_mb: peak_rss_mb(),
    })
}
