//! Training of SAR-Net (spec §2.2, §3.5, §3.6): batch workers, Adam, the StepLR schedule,
//! checkpoints, the epoch log, validation, the training loop and the benchmark. Datasets are
//! read through [`crate::data`].

pub mod adam;
pub mod bench;
pub mod checkpoint;
pub mod curves;
pub mod init;
pub mod loader;
pub mod log;
pub mod memory;
pub mod options;
pub mod resume;
pub mod run;
pub mod run_folder;
pub mod schedule;
pub mod step;
pub mod validation;

pub use bench::{
    bench_train, torch_comparison, BenchOptions, BenchReport, SpeedRatio, TorchComparison,
};
pub use init::Init;
pub use log::{EpochRecord, LossRecord};
pub use memory::{keep_freed_memory, malloc_env};
pub use options::TrainOptions;
pub use run::{train, TrainSummary};
pub use validation::dataset_losses;
