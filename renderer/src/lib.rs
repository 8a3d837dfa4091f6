//! sarnet-renderer: the contracts every part of sarnet shares, and the
//! headless wgpu renderer with what renders (behind the `gpu` feature).
//!
//! Contracts (no wgpu in their build; the trainer imports them):
//! * [`category`]: the six NOCS categories (names, synsets, class ids, symmetries);
//! * [`camera`]: pinhole intrinsics and their presets;
//! * [`frames`]: the OpenCV and SAR-Net (GL) camera frames, back-projection;
//! * [`normalisation`]: the centroid / max-radius frame of a cloud;
//! * [`crop_window`]: the reference crop window of a mask's box;
//! * [`bbox`]: the NOCS box corners and edges;
//! * [`atomic_file`]: how every file is written;
//! * [`output_lock`]: one writer per output folder;
//! * [`staged_dir`]: multi-file outputs published whole;
//! * [`input_file`]: how every file is opened for reading (regular files, bounded, confined);
//! * [`dataset::format`]: the dataset folder (samples, shards, manifest,
//!   templates, NOCS image files) and its reader;
//! * [`sensor_images`]: depth, mask and colour images read for prediction.
//!
//! Rendering and data making: [`mesh`], [`procedural`], [`scene`], [`frame`],
//! [`image_io`], [`dataset`]; with `gpu`: [`gpu`], [`bench`], [`crosscheck`],
//! `dataset::build`.

pub mod atomic_file;
pub mod bbox;
#[cfg(feature = "gpu")]
pub mod bench;
pub mod bench_meshes;
pub mod camera;
pub mod category;
pub mod crop_window;
#[cfg(feature = "gpu")]
pub mod crosscheck;
pub mod dataset;
pub mod frame;
pub mod frames;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod image_io;
pub mod input_file;
pub mod mesh;
pub mod normalisation;
pub mod output_lock;
pub mod point_filter;
pub mod procedural;
pub mod scene;
pub mod sensor_images;
pub mod staged_dir;

pub use camera::Intrinsics;
pub use category::Category;
pub use mesh::{MeshError, TriMesh};
