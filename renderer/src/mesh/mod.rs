//! Triangle meshes: the in-memory type, validation, normalization into the
//! NOCS canonical frame, loaders for OBJ and glTF files, dataset layouts
//! (ShapeNet, NOCS, plain directories) and an OBJ writer.

mod error;
mod normalize;
mod surface;
mod trimesh;

pub mod closed;
pub mod layout;
pub mod lists;
pub mod load;
pub mod simplify;
pub mod subdivide;
pub mod write;

pub use closed::is_closed_outward;
pub use error::MeshError;
pub use normalize::{normalize_nocs, NormalizeInfo, UpAxis};
pub use surface::{Surface, SurfaceMaterial, Texture, MAX_TEXTURE_SIDE};
pub use trimesh::{Aabb, TriMesh};
