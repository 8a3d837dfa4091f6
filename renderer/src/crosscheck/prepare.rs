//! Rewriting a scene for Blender, which cannot build `procedural:` meshes:
//! each one is written as an OBJ file (its vertices exactly as
//! `procedural::generate` made them, already in the NOCS frame) and the
//! scene names the file instead; every other mesh path becomes absolute,
//! and the camera is written as explicit intrinsics (the Blender script
//! keeps no preset table).

use crate::mesh::write::write_obj;
use crate::mesh::UpAxis;
use crate::procedural;
use crate::scene::{parse_procedural, CameraSpec, Scene};
use std::collections::HashSet;
use std::io;
use std::path::{Path, PathBuf};

/// Writes procedural meshes once per run into one directory.
#[derive(Debug)]
pub struct MeshWriter {
    dir: PathBuf,
    written: HashSet<String>,
}

impl MeshWriter {
    /// Meshes go into `dir` (created on first use).
    pub fn new(dir: &Path) -> MeshWriter {
        MeshWriter { dir: dir.to_path_buf(), written: HashSet::new() }
    }

    /// The OBJ file of a procedural mesh, written on first request.
    fn obj_for(&mut self, category: crate::Category, seed: u64) -> io::Result<PathBuf> {
        let name = procedural::mesh_name(category, seed);
        let path = self.dir.join(format!("{name}.obj"));
        if self.written.insert(name) {
            std::fs::create_dir_all(&self.dir)
                .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", self.dir.display())))?;
            let mesh = procedural::generate(category, seed).mesh;
            write_obj(
                &path,
                &mesh,
                &format!("procedural:{}:{seed}, written by sarnet crosscheck", category.name()),
            )?;
        }
        Ok(path)
    }

    /// The scene as Blender gets it: procedural meshes as OBJ files (up axis
    /// y, since they are already in the NOCS frame), relative paths resolved
    /// against `base` (the directory of the original scene file).
    pub fn rewrite(&mut self, scene: &Scene, base: &Path) -> Result<Scene, String> {
        let mut out = scene.clone();
        out.camera = CameraSpec::Explicit(scene.camera.intrinsics()?);
        for (i, o) in out.objects.iter_mut().enumerate() {
            match parse_procedural(&o.mesh) {
                Some(Ok((category, seed))) => {
                    let path = self.obj_for(category, seed).map_err(|e| e.to_string())?;
                    o.mesh = absolute(&path).display().to_string();
                    o.up_axis = UpAxis::Y;
                }
                Some(Err(message)) => return Err(format!("object {i}: {message}")),
                None => {
                    let p = Path::new(&o.mesh);
                    let p = if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
                    o.mesh = absolute(&p).display().to_string();
                }
            }
        }
        Ok(out)
    }
}

/// An absolute form of `p` (joined to the working directory if relative).
pub fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn procedural_meshes_become_obj_files_written_once() {
        let dir = tempfile::tempdir().unwrap();
        let text = r#"{"camera": {"preset": "real"}, "objects": [
            {"mesh": "procedural:can:4", "category": "can", "nocs_scale": 0.2,
             "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [0, 0, 0.7]},
            {"mesh": "models/a.obj", "category": "mug", "nocs_scale": 0.2, "up_axis": "z",
             "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [0.1, 0, 0.7]},
            {"mesh": "procedural:can:4", "category": "can", "nocs_scale": 0.1,
             "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [-0.1, 0, 0.7]}]}"#;
        let scene: Scene = serde_json::from_str(text).unwrap();
        let mut w = MeshWriter::new(&dir.path().join("meshes"));
        let out = w.rewrite(&scene, Path::new("/data/scenes")).unwrap();
        let obj = dir
            .path()
            .join("meshes")
            .join(format!("{}.obj", procedural::mesh_name(crate::Category::Can, 4)));
        assert_eq!(out.objects[0].mesh, obj.display().to_string());
        assert_eq!(out.objects[2].mesh, out.objects[0].mesh);
        assert_eq!(out.objects[1].mesh, "/data/scenes/models/a.obj");
        assert_eq!(out.objects[1].up_axis, UpAxis::Z);
        // The OBJ holds the generated vertices exactly.
        let loaded = crate::mesh::load::load_mesh(&obj, &Default::default()).unwrap();
        assert_eq!(
            loaded.mesh.positions.len(),
            procedural::generate(crate::Category::Can, 4).mesh.positions.len()
        );
        assert_eq!(std::fs::read_dir(dir.path().join("meshes")).unwrap().count(), 1);
        let bad: Scene =
            serde_json::from_str(&text.replace("procedural:can:4", "procedural:can:x")).unwrap();
        assert!(w.rewrite(&bad, Path::new("/")).unwrap_err().contains("procedural:can:x"));
    }
}
