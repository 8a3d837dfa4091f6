//! Wavefront OBJ files via tobj, guarded by [`super::obj_scan`].

use super::{finish, malformed, mtl, obj_scan, LoadOptions, LoadedMesh};
use crate::mesh::{MeshError, Surface, SurfaceMaterial, Texture, TriMesh};
use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;
use std::sync::Arc;

/// Loads OBJ text (`bytes` is the whole file) into one merged mesh.
pub(super) fn load(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let text = String::from_utf8_lossy(bytes);
    let mut warnings = Vec::new();
    let not_utf8 = matches!(text, Cow::Owned(_));
    let scan = obj_scan::scan(path, &text)?;

    if scan.vertices == 0 && scan.faces == 0 {
        if let Some((line, keyword)) = &scan.first_unknown {
            let what = if not_utf8 { " (and it is not UTF-8 text)" } else { "" };
            return Err(malformed(
                path,
                "OBJ",
                format!("no vertex or face statements; line {line} starts with '{keyword}', which is not OBJ{what}"),
            ));
        }
    }
    if not_utf8 {
        warnings.push(format!("{}: not valid UTF-8; invalid bytes were replaced", path.display()));
    }
    if scan.triangles > opts.max_triangles {
        return Err(MeshError::TooManyTriangles {
            path: path.to_path_buf(),
            triangles: scan.triangles,
            limit: opts.max_triangles,
        });
    }

    let source = hide_lines(&text, &scan.lines_to_hide);
    let tobj_opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        single_index: false,
    };
    // tobj's own MTL parser is not used (see `mtl`): without the appearance
    // every `mtllib` is an empty library, with it `mtl` reads the materials.
    let (models, materials) =
        tobj::load_obj_buf(&mut Cursor::new(source.as_bytes()), &tobj_opts, |lib| {
            let found = if opts.appearance { mtl::read_materials(path, lib) } else { Vec::new() };
            let names = found.iter().enumerate().map(|(i, m)| (m.name.clone(), i)).collect();
            Ok((found.into_iter().map(tobj_material).collect(), names))
        })
        .map_err(|e| malformed(path, "OBJ", describe_tobj_error(e, &text)))?;
    let mut appearance = opts.appearance.then(|| {
        let materials = materials.unwrap_or_default();
        ObjAppearance::new(path, &materials, &mut warnings)
    });

    if scan.triangles == 0 {
        let detail = match (scan.vertices, scan.faces) {
            (0, 0) if text.trim().is_empty() => " (the file is empty)".to_owned(),
            (0, 0) => " (no vertices or faces)".to_owned(),
            (v, 0) => format!(" ({v} vertices but no faces)"),
            (_, f) => format!(" ({f} faces, all with fewer than three vertices)"),
        };
        return Err(MeshError::NoTriangles { path: path.to_path_buf(), detail });
    }

    let mut mesh = TriMesh::default();
    let mut parts = 0;
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(malformed(
                path,
                "OBJ",
                format!("object '{}' did not triangulate", model.name),
            ));
        }
        let part = match appearance.as_mut() {
            Some(a) => a.part(m),
            None => TriMesh::new(
                m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
                m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
            ),
        };
        if part.num_triangles() > 0 {
            parts += 1;
            mesh.append(&part);
        }
    }
    if let Some(a) = appearance {
        mesh.surface = a.finish();
    }
    warnings.extend(mtl::material_warnings(path, &scan.mtllibs));
    finish(path, "OBJ", mesh, warnings, parts, scan.degenerate_faces, opts).map_err(|e| match e {
        MeshError::NonFiniteVertex { path, index, value } => {
            // tobj renumbers vertices; report the file's own vertex.
            let index = find_non_finite_vertex(&text, value).unwrap_or(index);
            MeshError::NonFiniteVertex { path, index, value }
        }
        e => e,
    })
}

/// A material as tobj carries it between `mtllib` and the models.
fn tobj_material(m: mtl::MtlMaterial) -> tobj::Material {
    tobj::Material {
        name: m.name,
        diffuse: m.diffuse,
        diffuse_texture: m.texture.map(|t| t.to_string_lossy().into_owned()),
        ..Default::default()
    }
}

/// The surface of an OBJ being assembled: its materials, decoded textures
/// (each file once), and per-vertex coordinates and materials of the parts
/// so far.
struct ObjAppearance {
    surface: Surface,
}

impl ObjAppearance {
    fn new(path: &Path, materials: &[tobj::Material], warnings: &mut Vec<String>) -> Self {
        let mut surface = Surface::default();
        let mut loaded: HashMap<String, usize> = HashMap::new();
        for m in materials {
            let texture = m.diffuse_texture.as_ref().and_then(|file| {
                if let Some(&i) = loaded.get(file) {
                    return Some(i);
                }
                // Missing files were already warned about by `mtl`.
                if !Path::new(file).is_file() {
                    return None;
                }
                match Texture::read(Path::new(file)) {
                    Ok(t) => {
                        surface.textures.push(Arc::new(t));
                        loaded.insert(file.clone(), surface.textures.len() - 1);
                        Some(surface.textures.len() - 1)
                    }
                    Err(e) => {
                        warnings.push(format!("{}: texture not used: {e}", path.display()));
                        None
                    }
                }
            });
            surface.materials.push(SurfaceMaterial { color: m.diffuse, texture });
        }
        // Faces without a material use the instance albedo.
        surface.materials.push(SurfaceMaterial { color: None, texture: None });
        ObjAppearance { surface }
    }

    /// One tobj model as a part whose vertices are the file's distinct
    /// (position, texture coordinate) pairs, with the model's material.
    fn part(&mut self, m: &tobj::Mesh) -> TriMesh {
        let material = m.material_id.unwrap_or(self.surface.materials.len() - 1) as u32;
        let material = material.min(self.surface.materials.len() as u32 - 1);
        let has_uv = m.texcoord_indices.len() == m.indices.len() && !m.texcoords.is_empty();
        let mut ids: HashMap<(u32, u32), u32> = HashMap::new();
        let mut positions = Vec::new();
        let mut corners = Vec::with_capacity(m.indices.len());
        for (k, &p) in m.indices.iter().enumerate() {
            let t = if has_uv { m.texcoord_indices[k] } else { 0 };
            let next = positions.len() as u32;
            let id = *ids.entry((p, t)).or_insert_with(|| {
                let i = p as usize * 3;
                positions.push([m.positions[i], m.positions[i + 1], m.positions[i + 2]]);
                let uv = if has_uv {
                    let j = t as usize * 2;
                    let (u, v) = (m.texcoords.get(j), m.texcoords.get(j + 1));
                    // OBJ's v points up the image; the surface's down.
                    [u.copied().unwrap_or(0.0), 1.0 - v.copied().unwrap_or(0.0)]
                } else {
                    [0.0; 2]
                };
                self.surface.uvs.push(uv);
                self.surface.vertex_material.push(material);
                next
            });
            corners.push(id);
        }
        TriMesh::new(positions, corners.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect())
    }

    /// The surface, or `None` when no material gives a colour or texture.
    fn finish(self) -> Option<Surface> {
        self.surface.is_visible().then_some(self.surface)
    }
}

/// The text with the given 1-based lines blanked (borrowed when none).
fn hide_lines<'a>(text: &'a str, lines: &[usize]) -> Cow<'a, str> {
    if lines.is_empty() {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut hidden = lines.iter().peekable();
    for (i, line) in text.lines().enumerate() {
        if hidden.peek() == Some(&&(i + 1)) {
            hidden.next();
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    Cow::Owned(out)
}

/// 0-based index (in file order) of the first `v` statement whose
/// coordinates equal the non-finite `value` (NaN matching NaN).
fn find_non_finite_vertex(text: &str, value: [f32; 3]) -> Option<usize> {
    let same = |a: f32, b: f32| a == b || (a.is_nan() && b.is_nan());
    text.lines().filter(|l| l.split_whitespace().next() == Some("v")).position(|l| {
        let c: Vec<f32> =
            l.split_whitespace().skip(1).take(3).filter_map(|w| w.parse().ok()).collect();
        c.len() == 3 && c.iter().zip(value).all(|(&a, b)| same(a, b))
    })
}

/// tobj's error with the first line that explains it, when one is found.
fn describe_tobj_error(e: tobj::LoadError, text: &str) -> String {
    use tobj::LoadError as E;
    let (keyword, floats) = match e {
        E::PositionParseError | E::ScalingByZeroError | E::ColorParseError => ("v", 3),
        E::TexcoordParseError => ("vt", 2),
        E::NormalParseError => ("vn", 3),
        _ => return e.to_string(),
    };
    let bad = text.lines().enumerate().find(|(_, l)| {
        let mut w = l.split_whitespace();
        if w.next() != Some(keyword) {
            return false;
        }
        let nums: Vec<&str> = w.collect();
        let parses = |s: &[&str]| s.iter().all(|x| x.parse::<f32>().is_ok());
        if nums.len() < floats || !parses(&nums[..floats]) {
            return true;
        }
        // tobj accepts `v x y z`, `v x y z w` (w ≠ 0) and `v x y z r g b`.
        let w = nums.get(3).and_then(|w| w.parse::<f32>().ok());
        keyword == "v"
            && !(nums.len() == 3
                || nums.len() == 6
                || (nums.len() == 4 && w.is_some_and(|w| w != 0.0)))
    });
    match bad {
        Some((i, line)) => {
            let shown: String = line.trim().chars().take(80).collect();
            format!("{e} at line {}: '{shown}'", i + 1)
        }
        None => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hides_only_listed_lines() {
        assert_eq!(hide_lines("a\nb\nc", &[2]), "a\n\nc\n");
        assert!(matches!(hide_lines("a", &[]), Cow::Borrowed("a")));
    }

    #[test]
    fn locates_parse_errors() {
        let m = describe_tobj_error(tobj::LoadError::PositionParseError, "v 0 0 0\nv 1 x 0\n");
        assert!(m.contains("line 2") && m.contains("v 1 x 0"), "{m}");
        let m = describe_tobj_error(tobj::LoadError::ScalingByZeroError, "v 0 0 0 0\n");
        assert!(m.contains("line 1"), "{m}");
    }

    #[test]
    fn finds_file_vertex_of_nan() {
        let t = "v 0 0 0\nvn 0 0 1\nv 1 inf 0\nv NaN 0 0\n";
        assert_eq!(find_non_finite_vertex(t, [f32::NAN, 0.0, 0.0]), Some(2));
        assert_eq!(find_non_finite_vertex(t, [1.0, f32::INFINITY, 0.0]), Some(1));
    }
}
