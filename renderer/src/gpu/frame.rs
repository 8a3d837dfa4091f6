//! What a frame request holds (the rendered [`Frame`] is `crate::frame`).

use super::GpuMesh;
use crate::camera::Intrinsics;

/// One mesh drawn in a frame.
#[derive(Clone, Copy)]
pub struct DrawItem<'a> {
    pub mesh: &'a GpuMesh,
    /// Mesh vertices (NOCS frame) to OpenCV camera, metres, including the
    /// NOCS scale: p_cam = model · [p, 1]. Row-major.
    pub model: [[f64; 4]; 4],
    /// Mask value written by this mesh: object k has k + 1;
    /// MASK_BACKGROUND for scenery such as the support plane.
    pub mask_id: u8,
    /// Whether the NOCS map shows this mesh (false for scenery).
    pub nocs: bool,
}

impl<'a> DrawItem<'a> {
    /// Scenery whose vertices are camera coordinates already (a support plane): the identity
    /// model, the background's mask value, not in the NOCS map.
    pub fn scenery(mesh: &'a GpuMesh) -> Self {
        let mut model = [[0.0; 4]; 4];
        for (i, row) in model.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        DrawItem { mesh, model, mask_id: crate::frame::MASK_BACKGROUND, nocs: false }
    }
}

/// One image to render.
#[derive(Clone)]
pub struct FrameRequest<'a> {
    pub intrinsics: Intrinsics,
    pub items: Vec<DrawItem<'a>>,
    /// Lights and colours of the colour image; `None` draws it with [`Shading::neutral`].
    pub shading: Option<Shading>,
}

/// Which images to produce besides depth and mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outputs {
    /// The NOCS coordinate map (canonical xyz + 0.5 as RGB8).
    pub nocs: bool,
    /// The lit, shaded colour image (RGB8, gamma-encoded).
    pub color: bool,
}

/// A directional light: the unit direction towards it in the OpenCV camera frame and
/// its intensity (0 = off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    pub towards: [f32; 3],
    pub intensity: f32,
}

/// How one item looks: linear RGB albedo and the strength of its specular highlight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub albedo: [f32; 3],
    pub specular: f32,
}

/// Lights and materials of a colour image (render.wgsl's shading model).
#[derive(Debug, Clone, PartialEq)]
pub struct Shading {
    pub lights: [Light; 2],
    pub ambient: f32,
    /// Blinn-Phong exponent.
    pub shininess: f32,
    /// One per draw item, in order (items past the end use the last, or grey).
    pub materials: Vec<Material>,
    /// Colour of pixels where nothing was drawn, RGB8.
    pub background: [u8; 3],
}

impl Shading {
    /// Grey materials, a key light from the upper left behind the camera and a weaker fill
    /// light from the right, a mid-grey background.
    pub fn neutral() -> Shading {
        let unit = |v: [f32; 3]| {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        Shading {
            lights: [
                Light { towards: unit([-0.4, -0.7, -0.6]), intensity: 0.8 },
                Light { towards: unit([0.7, -0.2, -0.7]), intensity: 0.3 },
            ],
            ambient: 0.15,
            shininess: 32.0,
            materials: Vec::new(),
            background: [128, 128, 128],
        }
    }

    /// The material of item `i`.
    pub fn material(&self, i: usize) -> Material {
        self.materials
            .get(i)
            .or(self.materials.last())
            .copied()
            .unwrap_or(Material { albedo: [0.6, 0.6, 0.6], specular: 0.2 })
    }
}
