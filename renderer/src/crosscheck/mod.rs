//! Cross-checking sarnet's renders against Blender Cycles, an independent
//! renderer: the same scene file (`scene::Scene`) rendered by both, then
//! depth and masks compared.
//!
//! * [`compare`]: mask IoU, pixels valid in only one, and |Δdepth|
//!   statistics over the interior of both masks (one-pixel erosion);
//! * [`report`] and [`diffmap`]: `report.json` and `diff.png`;
//! * [`blender`]: finding the Python with bpy and running
//!   `scripts/blender/render_scene.py` on many scenes in one process;
//! * [`prepare`]: procedural meshes written as OBJ for Blender;
//! * [`run`]: the whole cross-check of scene files;
//! * [`bench`]: images per second of both renderers on the same scenes.

pub mod bench;
pub mod blender;
pub mod compare;
pub mod diffmap;
pub mod erode;
pub mod prepare;
pub mod report;
pub mod run;
pub mod stats;

pub use blender::{Blender, BlenderError};
pub use compare::{compare, CompareError, Comparison, DepthMap, DepthReport, Thresholds};
pub use run::{crosscheck, CrosscheckError, CrosscheckOptions, Summary};
