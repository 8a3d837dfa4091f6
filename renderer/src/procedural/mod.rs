//! Seeded generator of watertight meshes for the six NOCS categories: the
//! built-in data source when no ShapeNet is around.
//!
//! [`generate`] draws a handful of shape parameters from a ChaCha8 stream
//! seeded by (category, seed) and builds the object from closed parts
//! (surfaces of revolution, rounded boxes, swept tubes). Parts may
//! interpenetrate (the mug handle sinks into the wall) but each one is a
//! closed, outward oriented 2-manifold without degenerate faces. The result
//! is normalised into the NOCS canonical frame (+Y up, tight bounding box
//! centred at the origin, diagonal 1) with the per-category conventions of
//! SARNET_SPEC.md §1.1, and has the exact symmetry the SC targets rely on:
//! bottle, bowl and can map onto themselves under the half turn about y,
//! (x, y, z) → (−x, y, −z); mug, laptop and camera under z → −z.
//!
//! Everything is computed with deterministic arithmetic (no platform libm,
//! no threads), so a (category, seed) pair gives a bit-identical mesh
//! everywhere. Shape parameters are drawn in metres (real object sizes);
//! normalisation removes the absolute scale.

mod bottle;
mod bowl;
mod camera;
mod can;
mod detmath;
mod draw;
mod laptop;
mod mesh64;
mod mug;
mod primitives;
mod profile;
mod revolve;
mod rings;

#[cfg(test)]
pub(crate) mod check;
#[cfg(test)]
mod tests;

use crate::mesh::{normalize_nocs, UpAxis};
use crate::{Category, TriMesh};
use draw::Draw;

/// One generated object.
#[derive(Debug, Clone, PartialEq)]
pub struct ProceduralMesh {
    /// The category it was generated for.
    pub category: Category,
    /// The seed it was generated from.
    pub seed: u64,
    /// A stable name derived from category and seed, e.g. `proc_mug_0000002a`.
    pub name: String,
    /// The mesh, already in the NOCS canonical frame.
    pub mesh: TriMesh,
    /// The drawn shape parameters by name (a JSON object of numbers;
    /// lengths in metres before normalisation, angles in degrees).
    pub params: serde_json::Value,
}

/// Tessellation density.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Detail {
    /// Vertices around every revolution axis (bottle, bowl, can and mug
    /// bodies, camera lens). Rounded up to a multiple of 4, at least 8.
    pub segments: u32,
    /// Pieces per profile section (curves, walls); fillets, rounded box
    /// edges and the mug handle's centre line scale with it. At least 4.
    pub profile: u32,
    /// Vertices around the mug handle tube. Rounded up to a multiple of 4,
    /// at least 8.
    pub tube: u32,
}

impl Default for Detail {
    /// 128 segments, 16 pieces per profile section, 32 around the handle:
    /// about 20,000 triangles for a mug.
    fn default() -> Self {
        Detail { segments: 128, profile: 16, tube: 32 }
    }
}

impl Detail {
    /// `frac` of the profile pieces, at least 1.
    pub(crate) fn n(&self, frac: f64) -> usize {
        ((self.profile.max(4) as f64 * frac).round() as usize).max(1)
    }
    /// Ring size around revolution axes (multiple of 4).
    pub(crate) fn ring(&self) -> usize {
        rings::ring_size(self.segments)
    }
    /// Ring size around tubes (multiple of 4).
    pub(crate) fn tube_ring(&self) -> usize {
        rings::ring_size(self.tube)
    }
}

/// The stable object name for (category, seed): `proc_{category}_{seed as
/// at least 8 hex digits}`.
pub fn mesh_name(category: Category, seed: u64) -> String {
    format!("proc_{}_{:08x}", category.name(), seed)
}

/// Generates the object for (category, seed) at the default [`Detail`].
/// The same pair always gives a bit-identical mesh.
pub fn generate(category: Category, seed: u64) -> ProceduralMesh {
    generate_with(category, seed, Detail::default())
}

/// Generates the object for (category, seed) at the given detail. The
/// shape parameters depend only on (category, seed), not on the detail.
pub fn generate_with(category: Category, seed: u64, detail: Detail) -> ProceduralMesh {
    let mut draw = Draw::new(category, seed);
    let part = match category {
        Category::Bottle => bottle::build(&mut draw, &detail),
        Category::Bowl => bowl::build(&mut draw, &detail),
        Category::Camera => camera::build(&mut draw, &detail),
        Category::Can => can::build(&mut draw, &detail),
        Category::Laptop => laptop::build(&mut draw, &detail),
        Category::Mug => mug::build(&mut draw, &detail),
    };
    let mut mesh = part.to_trimesh();
    normalize_nocs(&mut mesh, UpAxis::Y).expect("procedural meshes are never empty");
    ProceduralMesh {
        category,
        seed,
        name: mesh_name(category, seed),
        mesh,
        params: draw.into_params(),
    }
}
