//! Writing a TriMesh as a Wavefront OBJ file (atomically).

use super::TriMesh;
use crate::atomic_file::write_atomic;
use std::io::{self, Write};
use std::path::Path;

/// Writes `mesh` as an OBJ file: `# header_comment` lines (one per line of
/// the comment, none if it is empty), then `v x y z` lines (f32 `Display`,
/// which round-trips exactly) and `f a b c` lines (1-based indices).
///
/// The file appears atomically: it is written to a temporary file in the
/// same directory, synced to disk and renamed over `path`, so a crash
/// never leaves a partial file under the final name. Errors name the path.
pub fn write_obj(path: &Path, mesh: &TriMesh, header_comment: &str) -> io::Result<()> {
    write_atomic(path, |w| {
        for line in header_comment.lines() {
            writeln!(w, "# {line}")?;
        }
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p[0], p[1], p[2])?;
        }
        for t in &mesh.indices {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses the `v` and `f` lines written by [`write_obj`].
    fn parse(text: &str) -> TriMesh {
        let mut m = TriMesh::default();
        for line in text.lines() {
            let mut it = line.split_whitespace();
            match it.next() {
                Some("v") => {
                    m.positions.push(std::array::from_fn(|_| it.next().unwrap().parse().unwrap()))
                }
                Some("f") => m
                    .indices
                    .push(std::array::from_fn(|_| it.next().unwrap().parse::<u32>().unwrap() - 1)),
                _ => {}
            }
        }
        m
    }

    #[test]
    fn write_obj_round_trips_exactly_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        let awkward =
            [0.1f32, 1.0 / 3.0, -1.0e-8, f32::MAX, -f32::MIN_POSITIVE, 123_456.79, 0.0, -0.5];
        let mesh = TriMesh::new(
            vec![
                [awkward[0], awkward[1], awkward[2]],
                [awkward[3], awkward[4], awkward[5]],
                [awkward[6], awkward[7], 1.0],
            ],
            vec![[0, 1, 2], [2, 1, 0]],
        );
        write_obj(&path, &mesh, "first line\nseed 42").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("# first line\n# seed 42\nv "), "{text}");
        let back = parse(&text);
        assert_eq!(back.indices, mesh.indices);
        let bits =
            |m: &TriMesh| m.positions.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&mesh));
        // Overwriting replaces the file in place; no temporary is left.
        write_obj(&path, &TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]), "").unwrap();
        assert_eq!(parse(&std::fs::read_to_string(&path).unwrap()).positions.len(), 3);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(write_obj(&dir.path().join("missing/m.obj"), &mesh, "").is_err());
    }
}
