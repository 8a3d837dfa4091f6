//! How a mesh's own file colours it: texture coordinates and a material
//! per vertex, materials with a base colour and an optional base-colour
//! texture. Only the colour image reads it; depth, masks, NOCS maps and
//! ground truth never do.
//!
//! Loaders fill it when asked ([`super::load::LoadOptions::appearance`]).
//! Vertices carry one texture coordinate and one material each, so a
//! loader splits a position that the file gives several of (texture seams,
//! material borders); the triangles stay where they were.

use std::path::Path;
use std::sync::Arc;

/// The largest texture accepted, in pixels per side.
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// A decoded texture: RGBA8 rows from the top, the file's own (gamma-encoded) values.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Texture {
    /// Decodes a PNG or JPEG (`what` names it in errors, e.g. the file).
    pub fn decode(bytes: &[u8], what: &str) -> Result<Texture, String> {
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("{what}: {e}"))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIDE);
        limits.max_image_height = Some(MAX_TEXTURE_SIDE);
        limits.max_alloc = Some(512 << 20);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| format!("{what}: {e}"))?.into_rgba8();
        let (width, height) = img.dimensions();
        Ok(Texture { width, height, rgba: img.into_raw() })
    }

    /// Reads and decodes an image file; the error names the file.
    pub fn read(path: &Path) -> Result<Texture, String> {
        let bytes = crate::input_file::read_regular(path, 1 << 30)
            .map_err(|e| format!("cannot read texture {}: {e}", path.display()))?;
        Texture::decode(&bytes, &path.display().to_string())
    }
}

/// A material of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMaterial {
    /// Base colour factor (gamma-encoded RGB, as files state it); `None`
    /// leaves the colour to the renderer's per-instance albedo.
    pub color: Option<[f32; 3]>,
    /// Index into [`Surface::textures`] of the base-colour texture.
    pub texture: Option<usize>,
}

/// Per-vertex texture coordinates and materials of a mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface {
    /// One per vertex; (0, 0) is the image's top-left corner (glTF's
    /// convention; OBJ's v is flipped on load). Repeats outside [0, 1].
    pub uvs: Vec<[f32; 2]>,
    /// One per vertex: an index into `materials`.
    pub vertex_material: Vec<u32>,
    pub materials: Vec<SurfaceMaterial>,
    pub textures: Vec<Arc<Texture>>,
}

impl Surface {
    /// A surface for `vertices` vertices of one material that gives nothing (the
    /// instance albedo, untextured), for the parts of a merged mesh without one.
    pub(super) fn plain(vertices: usize) -> Surface {
        Surface {
            uvs: vec![[0.0; 2]; vertices],
            vertex_material: vec![0; vertices],
            materials: vec![SurfaceMaterial { color: None, texture: None }],
            textures: Vec::new(),
        }
    }

    /// Whether any material has its own colour or texture.
    pub fn is_visible(&self) -> bool {
        self.materials.iter().any(|m| m.color.is_some() || m.texture.is_some())
    }

    /// Appends `other` (for `other_vertices` vertices, `None` = plain) after
    /// this surface's vertices.
    pub(super) fn append(&mut self, other: Option<&Surface>, other_vertices: usize) {
        let plain;
        let other = match other {
            Some(s) => s,
            None => {
                plain = Surface::plain(other_vertices);
                &plain
            }
        };
        let material_base = self.materials.len() as u32;
        let texture_base = self.textures.len();
        self.uvs.extend_from_slice(&other.uvs);
        self.vertex_material.extend(other.vertex_material.iter().map(|m| m + material_base));
        self.materials.extend(other.materials.iter().map(|m| SurfaceMaterial {
            color: m.color,
            texture: m.texture.map(|t| t + texture_base),
        }));
        self.textures.extend(other.textures.iter().cloned());
    }
}
