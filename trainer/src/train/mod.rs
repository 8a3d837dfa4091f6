//! Training of SAR-Net (spec §2.2, §3.5, §3.6): the shard reader, seeded sampling, batch
//! workers, Adam, the StepLR schedule, checkpoints, the epoch log, the training loop and the
//! benchmark.

pub mod adam;
pub mod bench;
pub mod checkpoint;
pub mod curves;
pub mod dataset;
pub mod init;
pub mod loader;
pub mod log;
pub mod memory;
pub mod run;
pub mod sampling;
pub mod schedule;
pub mod step;

pub use bench::{
    bench_train, torch_comparison, BenchOptions, BenchReport, SpeedRatio, TorchComparison,
};
pub use dataset::{Dataset, Sample};
pub use init::Init;
pub use log::{EpochRecord, LossRecord};
pub use memory::keep_freed_memory;
pub use run::{dataset_losses, train, TrainOptions, TrainSummary};
