//! `obj_models/{split}/{synset}/{model_id}/model.obj` and `bbox.txt` of a NOCS export: each
//! mesh as it was rendered, in the NOCS model convention. NOCS model files are mirrored in z
//! against the coord maps (SPD multiplies loaded model points by (1, 1, −1)), so the
//! canonical vertices are stored as (x, y, −z), with every face re-wound to keep its
//! outward side. `bbox.txt` holds two rows, the max corner then the min corner of the
//! stored vertices' box (DPDN takes row 0 − row 1 as the size).

use crate::atomic_file::write_bytes_atomic;
use crate::dataset::error::write_error;
use crate::dataset::DatasetError;
use crate::mesh::TriMesh;
use std::fmt::Write as _;
use std::path::Path;

/// The OBJ text of `mesh` mirrored in z, faces re-wound.
pub fn mirrored_obj_text(mesh: &TriMesh) -> String {
    let mut s = String::with_capacity(mesh.positions.len() * 40 + mesh.indices.len() * 24);
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], -p[2]);
    }
    for f in &mesh.indices {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[2] + 1, f[1] + 1);
    }
    s
}

/// The `bbox.txt` text of the mirrored mesh: max corner, then min corner.
pub fn bbox_text(mesh: &TriMesh) -> String {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in &mesh.positions {
        let q = [p[0], p[1], -p[2]];
        for a in 0..3 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    }
    format!("{} {} {}\n{} {} {}\n", hi[0], hi[1], hi[2], lo[0], lo[1], lo[2])
}

/// Writes `dir/model.obj` and `dir/bbox.txt` (created) unless `model.obj` is there already
/// (a resumed export); `bbox.txt` first, so a present `model.obj` means both are.
pub fn write_model(dir: &Path, mesh: &TriMesh) -> Result<(), DatasetError> {
    let obj = dir.join("model.obj");
    if obj.is_file() {
        return Ok(());
    }
    std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
    let bbox = dir.join("bbox.txt");
    write_bytes_atomic(&bbox, bbox_text(mesh).as_bytes()).map_err(|e| write_error(&bbox, e))?;
    write_bytes_atomic(&obj, mirrored_obj_text(mesh).as_bytes()).map_err(|e| write_error(&obj, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_is_mirrored_in_z_with_faces_rewound() {
        let mesh = TriMesh::new(
            vec![[0.0, 0.0, 0.1], [0.5, 0.0, 0.2], [0.0, 0.25, -0.3]],
            vec![[0, 1, 2]],
        );
        let obj = mirrored_obj_text(&mesh);
        assert_eq!(obj, "v 0 0 -0.1\nv 0.5 0 -0.2\nv 0 0.25 0.3\nf 1 3 2\n");
        assert_eq!(bbox_text(&mesh), "0.5 0.25 0.3\n0 0 -0.2\n");
    }
}
