//! The appearance of a glTF document for the colour image: each
//! material's base colour factor and base-colour texture (embedded in a
//! buffer view, a data URI or a file beside the model), and each
//! primitive's texture coordinates. Problems are warnings: the geometry
//! loads whatever the textures hold.

use super::{accessor, gltf_container::local_uri};
use crate::mesh::{Surface, SurfaceMaterial, Texture};
use ::gltf::accessor::Dimensions;
use ::gltf::{Document, Semantic};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The document's materials (with one for primitives that name none, last)
/// and the textures they use, decoded once each.
pub(super) struct GltfAppearance {
    materials: Vec<SurfaceMaterial>,
    textures: Vec<Arc<Texture>>,
    /// Which TEXCOORD_n set each material's base-colour texture reads.
    tex_coord: Vec<u32>,
}

impl GltfAppearance {
    pub(super) fn new(
        path: &Path,
        doc: &Document,
        buffers: &[Vec<u8>],
        warnings: &mut Vec<String>,
    ) -> Self {
        let mut textures = Vec::new();
        let mut by_image: HashMap<usize, Option<usize>> = HashMap::new();
        let mut materials = Vec::new();
        let mut tex_coord = Vec::new();
        for m in doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let f = pbr.base_color_factor();
            let info = pbr.base_color_texture();
            let texture = info.as_ref().and_then(|info| {
                let image = info.texture().source();
                *by_image.entry(image.index()).or_insert_with(|| {
                    match decode_image(path, &image, buffers) {
                        Ok(t) => {
                            textures.push(Arc::new(t));
                            Some(textures.len() - 1)
                        }
                        Err(e) => {
                            warnings.push(format!(
                                "{}: image {} not used as a texture: {e}",
                                path.display(),
                                image.index()
                            ));
                            None
                        }
                    }
                })
            });
            tex_coord.push(info.map_or(0, |i| i.tex_coord()));
            materials.push(SurfaceMaterial { color: Some([f[0], f[1], f[2]]), texture });
        }
        // Primitives without a material get the instance albedo (glTF's
        // default material would be plain white).
        materials.push(SurfaceMaterial { color: None, texture: None });
        tex_coord.push(0);
        GltfAppearance { materials, textures, tex_coord }
    }

    /// The material index and per-vertex texture coordinates of a
    /// primitive with `vertices` vertices (zeros where it has none).
    pub(super) fn primitive(
        &self,
        prim: &::gltf::Primitive,
        buffers: &[Vec<u8>],
        vertices: usize,
        max_elements: usize,
    ) -> Result<(u32, Vec<[f32; 2]>), String> {
        let default = self.materials.len() - 1;
        let material = prim.material().index().filter(|&m| m < default).unwrap_or(default);
        let set = self.tex_coord[material];
        let uvs = match prim.get(&Semantic::TexCoords(set)) {
            Some(acc) => {
                let uvs = accessor::read_floats(&acc, buffers, max_elements, Dimensions::Vec2)
                    .map_err(|m| format!("TEXCOORD_{set} accessor {} {m}", acc.index()))?;
                if uvs.len() != vertices {
                    return Err(format!(
                        "TEXCOORD_{set} accessor {} has {} elements for {vertices} vertices",
                        acc.index(),
                        uvs.len()
                    ));
                }
                uvs
            }
            None => vec![[0.0; 2]; vertices],
        };
        Ok((material as u32, uvs))
    }

    /// The surface of a merged mesh from its per-vertex parts, or `None`
    /// when no material colours anything.
    pub(super) fn finish(self, uvs: Vec<[f32; 2]>, vertex_material: Vec<u32>) -> Option<Surface> {
        let surface =
            Surface { uvs, vertex_material, materials: self.materials, textures: self.textures };
        surface.is_visible().then_some(surface)
    }
}

/// The pixels of one image of the document.
fn decode_image(
    path: &Path,
    image: &::gltf::image::Image,
    buffers: &[Vec<u8>],
) -> Result<Texture, String> {
    use ::gltf::image::Source;
    match image.source() {
        Source::View { view, .. } => {
            Texture::decode(accessor::view_bytes(&view, buffers)?, "the embedded image")
        }
        Source::Uri { uri, .. } if uri.starts_with("data:") => {
            let bytes = ::gltf::buffer::Data::from_source(::gltf::buffer::Source::Uri(uri), None)
                .map_err(|e| format!("invalid data URI: {e}"))?;
            Texture::decode(&bytes.0, "the data URI")
        }
        Source::Uri { uri, .. } => Texture::read(&local_uri(path, uri)?),
    }
}
