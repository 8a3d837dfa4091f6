//! Error-bounded simplification of heavy file meshes at load (meshoptimizer's
//! edge-collapse simplifier through the `meshopt` crate).
//!
//! A mesh with more triangles than a budget is simplified as far as it goes
//! while its surface stays within a bound of the original. The bound is given
//! in millimetres on the object as it is drawn (the normalized mesh scaled by
//! the largest NOCS scale it is drawn at), so it is a bound on the depth
//! difference of every view; it is tightest in pixels at the nearest camera
//! distance the config allows, where a millimetre covers the most pixels
//! (0.05 mm at 0.4 m is 0.07 px at f = 577.5).
//!
//! Simplification runs after normalization, so the NOCS frame, the extents
//! and every ground-truth figure are those of the original mesh; it only
//! replaces the face list (the kept vertices are original vertices, unmoved,
//! so per-vertex attributes stay valid). Meshes at or below the budget, which
//! includes every built-in procedural mesh, are left exactly as they are.
//!
//! File meshes are drawn two-sided, so a face stored twice (ShapeNet models store
//! many once per side, with the corners in reverse order) draws nothing its twin does
//! not. A mesh that is simplified loses the second face of each such pair first: the
//! simplifier then sees one surface instead of two on the same corners, and the drawn
//! mesh has half the faces there. Depth moves by the rasterizer's rounding only (the
//! two faces of a pair interpolate in a different corner order: below 0.002 mm on the
//! ShapeNet fixtures), and the bound is still measured against every original face.

use super::TriMesh;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};

/// Default bound: 0.05 mm, far below a depth sensor's noise (about 1 mm at 0.4 m).
pub const DEFAULT_ERROR_MM: f64 = 0.05;
/// Default budget: meshes with more triangles are simplified. Above every built-in
/// procedural mesh (about 20k-28k triangles) and the fixture meshes.
pub const DEFAULT_ABOVE_TRIANGLES: usize = 60_000;

/// The simplification settings of a config or command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplifyConfig {
    /// Largest deviation of the simplified surface from the original, millimetres on
    /// the object at its largest NOCS scale; 0 turns simplification off.
    pub error_mm: f64,
    /// Only meshes with more triangles than this are simplified.
    pub above_triangles: usize,
}

impl Default for SimplifyConfig {
    fn default() -> Self {
        SimplifyConfig { error_mm: DEFAULT_ERROR_MM, above_triangles: DEFAULT_ABOVE_TRIANGLES }
    }
}

impl SimplifyConfig {
    /// Whether these are the built-in settings (configs then leave the key out).
    pub fn is_default(&self) -> bool {
        *self == SimplifyConfig::default()
    }

    /// Checks the values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.error_mm.is_finite() && (0.0..=100.0).contains(&self.error_mm)) {
            return Err(format!(
                "simplify.error_mm must be between 0 (off) and 100 mm (got {})",
                self.error_mm
            ));
        }
        Ok(())
    }

    /// The settings for a normalized mesh (bounding-box diagonal 1) drawn at most
    /// `scale_m` metres across; None when simplification is off.
    pub fn for_scale(&self, scale_m: f64) -> Option<Simplify> {
        (self.error_mm > 0.0 && scale_m > 0.0).then(|| Simplify {
            above_triangles: self.above_triangles,
            max_error: (self.error_mm / 1000.0 / scale_m) as f32,
            scale_m,
        })
    }
}

/// Simplification of one normalized mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simplify {
    /// Only meshes with more triangles than this are simplified.
    pub above_triangles: usize,
    /// The bound in the mesh's own (normalized) units.
    pub max_error: f32,
    /// Metres per mesh unit the bound was converted with.
    pub scale_m: f64,
}

/// What [`simplify`] did to a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimplifyReport {
    pub triangles_before: usize,
    pub triangles_after: usize,
    /// Faces dropped because another face has the same three corner positions (a face
    /// stored once per side, or twice the same way).
    pub twin_faces_dropped: usize,
    /// The largest distance of an original vertex from the simplified surface,
    /// millimetres at the scale the bound was given for (measured).
    pub error_mm: f64,
    /// The bound, millimetres.
    pub bound_mm: f64,
}

/// Tries of [`simplify`]: the simplifier's own error estimate is a weighted mean over
/// the faces merged into a vertex, so it can pass a result whose largest deviation is
/// several times the bound; each try locks the vertices the measured deviation fails.
const TRIES: usize = 12;

/// The share of the bound the measured vertex deviation may use.
const VERTEX_SHARE: f64 = 0.25;

/// Simplifies `mesh` in place when it has more triangles than the budget; returns
/// what was done, or None when the mesh was left as it is (under the budget, or no
/// try kept every vertex within the bound).
///
/// The bound is checked, not assumed: every vertex of the original faces must lie
/// within `s.max_error` of the simplified surface (exact point-to-triangle distances);
/// vertices that do not are locked in place and the mesh simplified again.
pub fn simplify(mesh: &mut TriMesh, s: &Simplify) -> Option<SimplifyReport> {
    let before = mesh.num_triangles();
    if before <= s.above_triangles {
        return None;
    }
    let corner = first_at_position(&mesh.positions);
    let single = without_twins(mesh, &corner);
    let twin_faces_dropped = before - single.len();
    // The simplifier gets only the vertices the kept faces use: one left unused beside a
    // used one at the same position would read to it as a seam and hold that vertex.
    let mut local_of = vec![u32::MAX; mesh.positions.len()];
    let mut original_of = Vec::new();
    let flat: Vec<u32> = single
        .iter()
        .flatten()
        .map(|&i| {
            if local_of[i as usize] == u32::MAX {
                local_of[i as usize] = original_of.len() as u32;
                original_of.push(i);
            }
            local_of[i as usize]
        })
        .collect();
    let positions: Vec<[f32; 3]> =
        original_of.iter().map(|&i| mesh.positions[i as usize]).collect();
    // Locks are kept per position, so a failing vertex holds every vertex at its place.
    let mut locked_at = vec![false; mesh.positions.len()];
    let mut locked = vec![false; positions.len()];
    // Original vertices are kept within a quarter of the bound of the simplified
    // surface: the depth difference is a surface distance divided by the cosine of
    // the viewing angle, and the simplified faces between the measured vertices
    // stray a little further than the vertices do.
    let limit = VERTEX_SHARE * f64::from(s.max_error);
    let target = limit as f32;
    for _ in 0..TRIES {
        let kept = meshopt::simplify_with_locks_decoder(
            &flat,
            &positions,
            &locked,
            0,
            target,
            meshopt::SimplifyOptions::ErrorAbsolute,
            None,
        );
        let kept = kept.iter().map(|&l| original_of[l as usize]).collect::<Vec<_>>();
        let mut out =
            TriMesh::new(Vec::new(), kept.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect());
        std::mem::swap(&mut out.positions, &mut mesh.positions);
        // Faces whose corners are distinct vertices at one position (seams) have no area.
        out.drop_degenerate();
        std::mem::swap(&mut out.positions, &mut mesh.positions);
        if out.indices.is_empty() {
            return None;
        }
        let (worst, over) = deviation(&mesh.positions, &mesh.indices, &out.indices, limit);
        if over.is_empty() {
            mesh.indices = out.indices;
            let mm = |e: f64| e * s.scale_m * 1000.0;
            return Some(SimplifyReport {
                triangles_before: before,
                triangles_after: mesh.num_triangles(),
                twin_faces_dropped,
                error_mm: mm(worst),
                bound_mm: mm(f64::from(s.max_error)),
            });
        }
        // A vertex still off although locked lost its faces to collapses around it (the
        // simplifier may do that at a non-manifold edge): its neighbours are locked too.
        let held: Vec<u32> =
            over.iter().copied().filter(|&i| locked_at[corner[i as usize] as usize]).collect();
        if !held.is_empty() {
            for t in mesh.indices.iter().filter(|t| t.iter().any(|i| held.contains(i))) {
                t.iter().for_each(|&i| locked_at[corner[i as usize] as usize] = true);
            }
        }
        over.into_iter().for_each(|i| locked_at[corner[i as usize] as usize] = true);
        for (l, &i) in original_of.iter().enumerate() {
            locked[l] = locked_at[corner[i as usize] as usize];
        }
    }
    None
}

/// Per vertex, the first vertex at the same position.
fn first_at_position(positions: &[[f32; 3]]) -> Vec<u32> {
    let mut first: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    (0..positions.len() as u32)
        .map(|i| *first.entry(positions[i as usize].map(f32::to_bits)).or_insert(i))
        .collect()
}

/// The faces of `mesh` but the second and later of each set with the same three corner
/// positions (`corner`: [`first_at_position`]), in their order. Corners at one position
/// count as one, so vertices split at a seam or per side do not hide a twin.
fn without_twins(mesh: &TriMesh, corner: &[u32]) -> Vec<[u32; 3]> {
    let mut seen = HashSet::with_capacity(mesh.indices.len());
    mesh.indices
        .iter()
        .filter(|t| {
            let mut key = t.map(|i| corner[i as usize]);
            key.sort_unstable();
            seen.insert(key)
        })
        .copied()
        .collect()
}

type P = [f64; 3];

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: P, b: P) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance from `p` to the triangle (a, b, c).
fn point_triangle_distance(p: P, a: P, b: P, c: P) -> f64 {
    let v = nalgebra::Vector3::from;
    (super::closest_on_triangle(v(p), v(a), v(b), v(c)) - v(p)).norm()
}

/// The largest distance, up to `limit`, from a vertex of the `original` faces to the
/// surface of the `kept` faces, and the vertices farther than `limit`. The kept faces
/// are put in a uniform grid by their boxes grown by `limit`, so a vertex needs only
/// its own cell.
fn deviation(
    positions: &[[f32; 3]],
    original: &[[u32; 3]],
    kept: &[[u32; 3]],
    limit: f64,
) -> (f64, Vec<u32>) {
    let p = |i: u32| positions[i as usize].map(f64::from);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in original.iter().flatten() {
        for a in 0..3 {
            lo[a] = lo[a].min(p(i)[a]);
            hi[a] = hi[a].max(p(i)[a]);
        }
    }
    let diag = dot(sub(hi, lo), sub(hi, lo)).sqrt();
    let cell = (diag / 128.0).max(4.0 * limit).max(f64::MIN_POSITIVE);
    let at = |x: P| -> [i64; 3] { std::array::from_fn(|a| ((x[a] - lo[a]) / cell).floor() as i64) };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (f, t) in kept.iter().enumerate() {
        let [a, b, c] = t.map(p);
        let min: P = std::array::from_fn(|k| a[k].min(b[k]).min(c[k]) - limit);
        let max: P = std::array::from_fn(|k| a[k].max(b[k]).max(c[k]) + limit);
        let (l, h) = (at(min), at(max));
        for x in l[0]..=h[0] {
            for y in l[1]..=h[1] {
                for z in l[2]..=h[2] {
                    grid.entry([x, y, z]).or_default().push(f as u32);
                }
            }
        }
    }
    let mut seen = vec![false; positions.len()];
    let mut worst = 0.0f64;
    let mut over = Vec::new();
    for &i in original.iter().flatten() {
        if std::mem::replace(&mut seen[i as usize], true) {
            continue;
        }
        let q = p(i);
        let d = grid
            .get(&at(q))
            .into_iter()
            .flatten()
            .map(|&f| {
                let [a, b, c] = kept[f as usize].map(p);
                point_triangle_distance(q, a, b, c)
            })
            .fold(f64::INFINITY, f64::min);
        if d > limit {
            over.push(i);
        } else {
            worst = worst.max(d);
        }
    }
    (worst, over)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{procedural, Category};

    /// A grid of 2·n² triangles over the unit square, flat (z = 0) but for a smooth
    /// bump of height `bump` and radius 0.1 in the middle.
    fn grid(n: u32, bump: f32) -> TriMesh {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
                let r2 = (x - 0.5).powi(2) + (y - 0.5).powi(2);
                let z = if r2 < 0.01 { bump * (1.0 - r2 / 0.01).powi(2) } else { 0.0 };
                positions.push([x, y, z]);
            }
        }
        let v = |i: u32, j: u32| j * (n + 1) + i;
        let mut indices = Vec::new();
        for j in 0..n {
            for i in 0..n {
                indices.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                indices.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        TriMesh::new(positions, indices)
    }

    #[test]
    fn only_meshes_over_the_budget_are_simplified_within_the_bound() {
        let cfg = SimplifyConfig::default();
        let s = cfg.for_scale(0.2).unwrap();
        assert!((s.max_error - 0.05e-3 / 0.2).abs() < 1e-9);
        // The flat part collapses; the bump keeps its height.
        let mut bumpy = grid(200, 0.01);
        let report = simplify(&mut bumpy, &s).unwrap();
        assert_eq!(report.triangles_before, 80_000);
        assert!(report.triangles_after < 8_000, "{report:?}");
        assert!(report.error_mm <= report.bound_mm, "{report:?}");
        let top = bumpy.indices.iter().flatten().map(|&k| bumpy.positions[k as usize][2]);
        assert!(top.fold(0.0, f32::max) >= 0.01 - s.max_error);
        assert_eq!(report.twin_faces_dropped, 0);
        // Every face stored again with its corners reversed, on vertices of their own (as
        // a file that stores each side with its own normals is loaded): the twins go first,
        // so the simplified mesh is the single-sided one's.
        let single = grid(200, 0.01);
        let n = single.positions.len() as u32;
        let mut doubled = single.clone();
        doubled.positions.extend_from_within(..);
        doubled.indices.extend(single.indices.iter().map(|&[a, b, c]| [a + n, c + n, b + n]));
        let twice = simplify(&mut doubled, &s).unwrap();
        assert_eq!((twice.triangles_before, twice.twin_faces_dropped), (160_000, 80_000));
        assert_eq!(twice.triangles_after, report.triangles_after, "{twice:?}");
        assert_eq!(doubled.indices, bumpy.indices);
        // At or below the budget, and procedural meshes: untouched.
        let mut small = grid(100, 0.01);
        assert!(simplify(&mut small, &s).is_none());
        assert_eq!(small, grid(100, 0.01));
        for c in Category::ALL {
            let m = procedural::generate(c, 0).mesh;
            assert!(m.num_triangles() <= DEFAULT_ABOVE_TRIANGLES, "{c}");
        }
        // Off, and bad values named.
        assert!(SimplifyConfig { error_mm: 0.0, ..cfg }.for_scale(0.2).is_none());
        let e = SimplifyConfig { error_mm: f64::NAN, ..cfg }.validate().unwrap_err();
        assert!(e.contains("simplify.error_mm"), "{e}");
    }
}
