//! sarnet-renderer: meshes (OBJ, glTF, procedural), scenes, and the headless
//! wgpu renderer of metric depth, instance masks and NOCS coordinate maps.

pub mod atomic_file;
pub mod bench;
pub mod camera;
pub mod category;
pub mod crosscheck;
pub mod dataset;
pub mod gpu;
pub mod image_io;
pub mod mesh;
pub mod procedural;
pub mod scene;

pub use camera::Intrinsics;
pub use category::Category;
pub use mesh::{MeshError, TriMesh};
