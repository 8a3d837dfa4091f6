//! Rendering a loaded scene and writing its files.

use super::load::{model_matrix, plane_mesh};
use super::{LoadedObject, LoadedScene, SceneError, SceneObject};
use crate::camera::Intrinsics;
use crate::frame::{Frame, MASK_BACKGROUND};
use crate::gpu::{
    DepthRenderer, DrawItem, FrameRequest, GpuMesh, Material, Outputs, RenderError, Shading,
};
use crate::image_io;
use crate::Category;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Per-object entry of `meta.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectMeta {
    /// Mask value (object k of the scene has k + 1).
    pub id: u8,
    pub category: Category,
    pub mesh: String,
    /// The scene's [`SceneObject::rotation`](super::SceneObject::rotation).
    pub rotation: [[f64; 3]; 3],
    /// The scene's [`SceneObject::translation`](super::SceneObject::translation).
    pub translation: [f64; 3],
    /// The scene's [`SceneObject::nocs_scale`](super::SceneObject::nocs_scale).
    pub nocs_scale: f64,
    /// Extents of the normalized mesh (diagonal 1), object axes.
    pub extents: [f32; 3],
    /// Pixels of the image that show this object.
    pub visible_pixels: usize,
}

/// `meta.json`: intrinsics and per-object ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneMeta {
    pub camera: Intrinsics,
    pub depth_unit: String,
    pub mask_background: u8,
    pub objects: Vec<ObjectMeta>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<super::Plane>,
}

/// A rendered scene: the frame and its meta.
pub struct RenderedScene {
    pub frame: Frame,
    pub meta: SceneMeta,
}

impl LoadedScene {
    /// Each object with its mask id (object k has k + 1) and what loading it gave.
    fn masked_objects(&self) -> impl Iterator<Item = (u8, &SceneObject, &LoadedObject)> {
        self.scene
            .objects
            .iter()
            .zip(&self.objects)
            .enumerate()
            .map(|(k, (o, l))| ((k + 1) as u8, o, l))
    }

    /// The draw list of the scene: object k with mask id k + 1 (and in the
    /// NOCS map when `nocs`), then the support plane as scenery. `meshes`
    /// are the scene's meshes uploaded in order, `plane` its plane's.
    pub fn frame_request<'a>(
        &self,
        meshes: &'a [GpuMesh],
        plane: Option<&'a GpuMesh>,
        nocs: bool,
    ) -> FrameRequest<'a> {
        let mut items: Vec<DrawItem> = self
            .masked_objects()
            .map(|(mask_id, o, l)| DrawItem {
                mesh: &meshes[l.mesh_index],
                model: model_matrix(&o.rotation, o.nocs_scale, &o.translation),
                mask_id,
                nocs,
            })
            .collect();
        if let Some(p) = plane {
            items.push(DrawItem::scenery(p));
        }
        let mut shading = Shading::neutral();
        shading.materials = self
            .masked_objects()
            .map(|(_, o, _)| Material { albedo: category_albedo(o.category), specular: 0.3 })
            .collect();
        shading.materials.push(Material { albedo: PLANE_ALBEDO, specular: 0.0 });
        FrameRequest { intrinsics: self.intrinsics, items, shading: Some(shading) }
    }

    /// Renders the scene (depth, mask and, if asked, the NOCS map).
    pub fn render(
        &self,
        renderer: &mut DepthRenderer,
        outputs: Outputs,
    ) -> Result<RenderedScene, RenderError> {
        let gpu: Vec<_> = self
            .meshes
            .iter()
            .zip(&self.closed)
            .map(|(m, &closed)| if closed { renderer.upload_closed(m) } else { renderer.upload(m) })
            .collect();
        let plane = self
            .scene
            .plane
            .as_ref()
            .map(|p| renderer.upload(&plane_mesh(p.point, p.normal, p.size)));
        let frame = renderer.render(&self.frame_request(&gpu, plane.as_ref(), true), outputs)?;
        let objects = self
            .masked_objects()
            .map(|(id, o, l)| ObjectMeta {
                id,
                category: o.category,
                mesh: o.mesh.clone(),
                rotation: o.rotation,
                translation: o.translation,
                nocs_scale: o.nocs_scale,
                extents: l.extents,
                visible_pixels: frame.count_mask(id),
            })
            .collect();
        let meta = SceneMeta {
            camera: self.intrinsics,
            depth_unit: "metres".into(),
            mask_background: MASK_BACKGROUND,
            objects,
            plane: self.scene.plane.clone(),
        };
        Ok(RenderedScene { frame, meta })
    }
}

/// Linear albedo of the support plane in `sarnet render`'s colour image (a light wood).
const PLANE_ALBEDO: [f32; 3] = [0.45, 0.33, 0.2];

/// Linear albedo of each category's objects in `sarnet render`'s colour image, one
/// distinct colour per category.
fn category_albedo(c: Category) -> [f32; 3] {
    match c {
        Category::Bottle => [0.1, 0.45, 0.15],
        Category::Bowl => [0.7, 0.7, 0.65],
        Category::Camera => [0.08, 0.08, 0.09],
        Category::Can => [0.65, 0.08, 0.06],
        Category::Laptop => [0.35, 0.36, 0.4],
        Category::Mug => [0.1, 0.2, 0.6],
    }
}

/// Errors of `render_scene_to_dir`.
#[derive(Debug, thiserror::Error)]
pub enum RenderSceneError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Every file [`RenderedScene::write`] may write.
pub const RENDER_FILES: [&str; 6] =
    ["depth.exr", "depth.png", "mask.png", "coord.png", "color.png", "meta.json"];

impl RenderedScene {
    /// Writes `depth.exr`, `depth.png`, `mask.png`, `coord.png` (when the
    /// NOCS map was rendered), `color.png` (when the colour image was) and
    /// `meta.json` into `dir` (created).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
        let f = &self.frame;
        image_io::write_depth_exr(&dir.join("depth.exr"), f.width, f.height, &f.depth)?;
        image_io::write_png_u16(
            &dir.join("depth.png"),
            f.width,
            f.height,
            &image_io::depth_to_mm(&f.depth),
        )?;
        image_io::write_png_gray8(&dir.join("mask.png"), f.width, f.height, &f.mask)?;
        if let Some(nocs) = &f.nocs {
            image_io::write_png_rgb8(&dir.join("coord.png"), f.width, f.height, nocs)?;
        }
        if let Some(color) = &f.color {
            image_io::write_png_rgb8(&dir.join("color.png"), f.width, f.height, color)?;
        }
        let mut json = serde_json::to_string_pretty(&self.meta).map_err(std::io::Error::other)?;
        json.push('\n');
        crate::atomic_file::write_bytes_atomic(&dir.join("meta.json"), json.as_bytes())
    }
}

/// Reads a scene file, renders it with all outputs and writes the files.
pub fn render_scene_to_dir(
    renderer: &mut DepthRenderer,
    scene: &Path,
    out: &Path,
) -> Result<(LoadedScene, RenderedScene), RenderSceneError> {
    let loaded = LoadedScene::read(scene)?;
    let rendered = loaded.render(renderer, Outputs { nocs: true, color: false })?;
    rendered.write(out)?;
    Ok((loaded, rendered))
}
