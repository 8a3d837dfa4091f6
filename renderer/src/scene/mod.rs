//! Scenes: the JSON description shared with other tools (the Blender
//! script renders the very same file), loading the meshes it names, and
//! rendering it to depth, mask, NOCS map and meta files.

mod file;
mod load;
#[cfg(feature = "gpu")]
mod render;

pub use file::{CameraSpec, Plane, Scene, SceneError, SceneObject};
pub use load::{model_matrix, parse_procedural, plane_mesh};
pub use load::{LoadedObject, LoadedScene};
#[cfg(feature = "gpu")]
pub use render::{
    render_scene_to_dir, ObjectMeta, RenderSceneError, RenderedScene, SceneMeta, RENDER_FILES,
};
