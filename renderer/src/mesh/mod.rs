//! Triangle meshes: the in-memory type, validation, normalization into the
//! NOCS canonical frame, loaders for OBJ and glTF files, dataset layouts
//! (ShapeNet, NOCS, plain directories) and an OBJ writer.

mod error;
mod normalize;
mod surface;
mod triangle;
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
pub use triangle::closest_on_triangle;
pub use trimesh::{Aabb, TriMesh};

/// Small meshes the unit tests of several mesh modules share.
#[cfg(test)]
pub(crate) mod test_meshes {
    use super::TriMesh;

    /// A closed tetrahedron wound counter-clockwise seen from outside.
    pub fn tetrahedron() -> TriMesh {
        TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
    }
}
