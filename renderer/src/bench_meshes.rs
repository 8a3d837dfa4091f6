//! The real meshes of the benchmarks and the simplification test: the fixture meshes
//! (`../shared/fixtures/meshes/`, beside the clone) and heavy meshes at ShapeNet-like
//! triangle counts made from them by Loop subdivision ([`crate::mesh::subdivide`]).

use crate::mesh::load::{load_normalized, LoadOptions};
use crate::mesh::subdivide::subdivide_to;
use crate::mesh::{normalize_nocs, MeshError, TriMesh, UpAxis};
use crate::Category;
use std::path::Path;

/// The fixture folder, relative to the repository root.
pub const FIXTURE_DIR: &str = "../shared/fixtures/meshes";

/// Each fixture mesh: its path under [`FIXTURE_DIR`], category and up axis.
pub const FIXTURE_MESHES: [(&str, Category, UpAxis); 6] = [
    (
        "ShapeNetCore.v2/02876657/ryeoryeon_bottle/models/model_normalized.obj",
        Category::Bottle,
        UpAxis::Y,
    ),
    (
        "ShapeNetCore.v2/02880940/ryeoryeon_bowl/models/model_normalized.obj",
        Category::Bowl,
        UpAxis::Y,
    ),
    ("gltf/khronos_waterbottle/WaterBottle.glb", Category::Bottle, UpAxis::Y),
    ("gltf/tri_evo_bowl/evo_bowl.gltf", Category::Bowl, UpAxis::Y),
    ("gltf/kenney_laptop/laptop.glb", Category::Laptop, UpAxis::Y),
    ("obj/ycb_025_mug/textured.obj", Category::Mug, UpAxis::Z),
];

/// The fixtures made heavy (indices into [`FIXTURE_MESHES`]): the scanned mug (16k
/// triangles, 262k after two steps), the water bottle (110k) and the ShapeNet bowl (227k).
pub const HEAVY_FIXTURES: [usize; 3] = [5, 2, 1];

/// Heavy meshes have at least this many triangles.
pub const HEAVY_MIN_TRIANGLES: usize = 100_000;

/// A fixture mesh Loop-subdivided until it has at least [`HEAVY_MIN_TRIANGLES`]
/// faces, in the NOCS frame (+Y up, diagonal 1; subdivision shrinks a mesh a little,
/// so it is normalized again). Every face is kept: no simplification.
pub fn heavy_mesh(path: &Path, up_axis: UpAxis) -> Result<TriMesh, MeshError> {
    let light = load_normalized(path, &LoadOptions { up_axis, ..Default::default() })?.mesh;
    let (mut heavy, _) = subdivide_to(&light, HEAVY_MIN_TRIANGLES, 8);
    normalize_nocs(&mut heavy, UpAxis::Y).ok_or_else(|| MeshError::Degenerate {
        path: path.to_path_buf(),
        message: "its subdivided mesh has a zero-size bounding box".into(),
    })?;
    Ok(heavy)
}
