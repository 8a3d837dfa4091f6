//! glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) via the
//! gltf crate's document model.
//!
//! `gltf::import` is not used: it fails on a missing texture, and its GLB
//! reader and URI decoding can panic on malformed input (a GLB length field
//! below 12, bad percent-encoding). Buffers are read here, accessors by
//! [`super::accessor`], and images are only checked for existence.

use super::gltf_surface::GltfAppearance;
use super::{accessor, finish, malformed, LoadOptions, LoadedMesh};
use crate::mesh::{MeshError, TriMesh};
use ::gltf::accessor::Dimensions;
use ::gltf::json;
use ::gltf::mesh::Mode;
use ::gltf::{Document, Semantic};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const FORMAT: &str = "glTF";

/// Required extensions that change geometry and cannot be decoded here.
const GEOMETRY_EXTENSIONS: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    "EXT_mesh_gpu_instancing",
];

/// Node visits allowed while flattening the scene graph.
const MAX_NODE_VISITS: usize = 1_000_000;
/// Deepest node hierarchy accepted.
const MAX_DEPTH: usize = 512;

type Mat4 = [[f64; 4]; 4];
const IDENTITY: Mat4 =
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

/// Loads a glTF or GLB file (`bytes` is the whole file).
pub(super) fn load(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    let mut warnings = Vec::new();
    let (json_bytes, blob) = split_container(path, bytes)?;
    let root: json::Root = json::deserialize::from_slice(&json_bytes)
        .map_err(|e| bad(format!("invalid JSON: {e}")))?;
    validate(path, &root, &mut warnings)?;
    let doc = Document::from_json_without_validation(root);
    let buffers = load_buffers(path, &doc, blob)?;
    image_warnings(path, &doc, &mut warnings);
    let instances = instances(path, &doc, &mut warnings)?;

    // Count before reading anything large.
    let mut triangles = 0usize;
    for (mesh, _) in &instances {
        for prim in doc.meshes().nth(*mesh).into_iter().flat_map(|m| m.primitives()) {
            triangles = triangles.saturating_add(primitive_triangles(&prim));
        }
    }
    if triangles > opts.max_triangles {
        return Err(MeshError::TooManyTriangles {
            path: path.to_path_buf(),
            triangles,
            limit: opts.max_triangles,
        });
    }

    let max_elements = opts.max_triangles.saturating_mul(3).saturating_add(2);
    let appearance =
        opts.appearance.then(|| GltfAppearance::new(path, &doc, &buffers, &mut warnings));
    let (mut uvs, mut vertex_material) = (Vec::new(), Vec::new());
    let mut decoded: HashMap<usize, Vec<Primitive>> = HashMap::new();
    let mut merged = TriMesh::default();
    let mut parts = 0;
    for (mesh_index, matrix) in &instances {
        if !decoded.contains_key(mesh_index) {
            let mesh = doc
                .meshes()
                .nth(*mesh_index)
                .ok_or_else(|| bad(format!("mesh {mesh_index} does not exist")))?;
            let prims = decode_mesh(
                path,
                &mesh,
                &buffers,
                max_elements,
                merged.num_triangles(),
                appearance.as_ref(),
                &mut warnings,
            )?;
            decoded.insert(*mesh_index, prims);
        }
        for prim in &decoded[mesh_index] {
            merged.append(&transformed(&prim.mesh, matrix));
            uvs.extend_from_slice(&prim.uvs);
            vertex_material.extend(std::iter::repeat_n(prim.material, prim.uvs.len()));
            parts += 1;
        }
    }
    merged.surface = appearance.and_then(|a| a.finish(uvs, vertex_material));
    if merged.num_triangles() == 0 {
        let detail = if doc.meshes().len() == 0 {
            " (the file has no meshes)".to_owned()
        } else {
            " (no triangle primitives in the scene)".to_owned()
        };
        return Err(MeshError::NoTriangles { path: path.to_path_buf(), detail });
    }
    finish(path, FORMAT, merged, warnings, parts, 0, opts)
}

/// The JSON text and the BIN chunk of a GLB, or the JSON of a `.gltf`.
fn split_container(path: &Path, bytes: &[u8]) -> Result<(Vec<u8>, Option<Vec<u8>>), MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes.to_vec(), None));
    }
    let word = |i: usize| {
        bytes.get(i..i + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(bad(format!(
            "truncated GLB: {} bytes, shorter than the 12-byte header",
            bytes.len()
        )));
    };
    if version != 2 {
        return Err(bad(format!("unsupported GLB version {version} (expected 2)")));
    }
    if length < 20 {
        return Err(bad(format!(
            "GLB header declares {length} bytes, less than a header and one chunk"
        )));
    }
    if length > bytes.len() {
        return Err(bad(format!(
            "truncated GLB: the header declares {length} bytes but the file has {}",
            bytes.len()
        )));
    }
    let glb =
        ::gltf::Glb::from_slice(&bytes[..length]).map_err(|e| bad(format!("invalid GLB: {e}")))?;
    Ok((glb.json.into_owned(), glb.bin.map(|b| b.into_owned())))
}

/// Runs the gltf crate's validation. Required extensions the crate does
/// not know are accepted with a warning unless they change geometry.
fn validate(path: &Path, root: &json::Root, warnings: &mut Vec<String>) -> Result<(), MeshError> {
    use json::validation::{Checked, Error, Validate};
    // gltf-json's own validation indexes `accessors` with the POSITION
    // attribute unchecked (a panic), so check that reference first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(a) = prim.attributes.get(&Checked::Valid(json::mesh::Semantic::Positions)) {
                if a.value() >= root.accessors.len() {
                    return Err(malformed(path, FORMAT, format!(
                        "invalid document: meshes[{m}].primitives[{p}] POSITION refers to accessor {} but there are {}",
                        a.value(),
                        root.accessors.len()
                    )));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, json::Path::new, &mut |p: &dyn Fn() -> json::Path, e: Error| {
        errors.push((p(), e))
    });
    for ext in &root.extensions_required {
        if json::extensions::ENABLED_EXTENSIONS.contains(&ext.as_str()) {
            continue;
        }
        if GEOMETRY_EXTENSIONS.contains(&ext.as_str()) {
            return Err(malformed(path, FORMAT, format!("requires extension {ext}, which cannot be decoded (re-export the file without it)")));
        }
        if ext != "KHR_mesh_quantization" {
            warnings.push(format!(
                "{}: ignoring required extension {ext} (it does not change geometry)",
                path.display()
            ));
        }
    }
    // Unknown required extensions were handled above; POSITION min/max are
    // mandatory in the spec but often missing, and not needed here.
    errors.retain(|(p, e)| {
        let p = p.as_str();
        let position_bounds =
            p.contains("POSITION") && (p.ends_with(".min") || p.ends_with(".max"));
        !(position_bounds || (*e == Error::Unsupported && p.starts_with("extensionsRequired")))
    });
    if errors.is_empty() {
        return Ok(());
    }
    let shown: Vec<String> = errors.iter().take(5).map(|(p, e)| format!("{p}: {e}")).collect();
    let more =
        if errors.len() > 5 { format!(" (and {} more)", errors.len() - 5) } else { String::new() };
    Err(malformed(path, FORMAT, format!("invalid document: {}{more}", shown.join("; "))))
}

/// Resolves a non-data URI relative to the file's folder. Err for a URI
/// that cannot be a local file.
pub(super) fn local_uri(path: &Path, uri: &str) -> Result<PathBuf, String> {
    let rest = if uri.starts_with("file://") {
        return Err(format!(
            "'{uri}' is an absolute file URI; external files are read only from the model's folder"
        ));
    } else if let Some(r) = uri.strip_prefix("file:") {
        r
    } else if uri.contains(':') {
        return Err(format!("unsupported URI scheme in '{uri}'"));
    } else {
        uri
    };
    let decoded =
        percent_decode(rest).ok_or_else(|| format!("invalid percent-encoding in '{uri}'"))?;
    crate::input_file::confined(path.parent().unwrap_or(Path::new("")), &decoded)
}

/// Decodes `%XX` escapes; None if one is malformed or the result is not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Reads every buffer: the GLB BIN chunk, data URIs or external files.
fn load_buffers(
    path: &Path,
    doc: &Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            ::gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                bad(format!("buffer {i} has no uri and there is no (unused) GLB BIN chunk"))
            })?,
            ::gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                ::gltf::buffer::Data::from_source(::gltf::buffer::Source::Uri(uri), None)
                    .map_err(|e| bad(format!("buffer {i}: invalid data URI: {e}")))?
                    .0
            }
            ::gltf::buffer::Source::Uri(uri) => {
                let file = local_uri(path, uri).map_err(|m| bad(format!("buffer {i}: {m}")))?;
                // Never more than the declared length: a device or a huge
                // file beside the model costs nothing.
                crate::input_file::read_regular_prefix(&file, buffer.length() as u64).map_err(
                    |e| MeshError::Io {
                        path: path.to_path_buf(),
                        message: if e.kind() == std::io::ErrorKind::NotFound {
                            format!("buffer {i} file {} (uri '{uri}') not found", file.display())
                        } else {
                            format!("buffer {i} (uri '{uri}'): {e}")
                        },
                    },
                )?
            }
        };
        if data.len() < buffer.length() {
            return Err(bad(format!(
                "buffer {i} holds {} bytes but declares byteLength {}",
                data.len(),
                buffer.length()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

/// Warns about external images that do not exist (never an error).
fn image_warnings(path: &Path, doc: &Document, warnings: &mut Vec<String>) {
    for image in doc.images() {
        if let ::gltf::image::Source::Uri { uri, .. } = image.source() {
            if uri.starts_with("data:") {
                continue;
            }
            match local_uri(path, uri) {
                Ok(file) if !file.is_file() => warnings.push(format!(
                    "{}: image {} {} not found; textures are not needed for depth",
                    path.display(),
                    image.index(),
                    file.display()
                )),
                Ok(_) => {}
                Err(m) => {
                    warnings.push(format!("{}: image {}: {m}", path.display(), image.index()))
                }
            }
        }
    }
}

/// (mesh index, world matrix) for every mesh instance of the default scene,
/// or of all scenes when none is the default.
fn instances(
    path: &Path,
    doc: &Document,
    warnings: &mut Vec<String>,
) -> Result<Vec<(usize, Mat4)>, MeshError> {
    let mut roots: Vec<usize> = match doc.default_scene() {
        Some(scene) => scene.nodes().map(|n| n.index()).collect(),
        None => {
            doc.scenes().flat_map(|s| s.nodes().map(|n| n.index()).collect::<Vec<_>>()).collect()
        }
    };
    if doc.scenes().len() == 0 {
        let mut is_child = vec![false; doc.nodes().len()];
        doc.nodes().flat_map(|n| n.children()).for_each(|c| is_child[c.index()] = true);
        roots = (0..is_child.len()).filter(|&i| !is_child[i]).collect();
        if doc.meshes().len() > 0 {
            warnings.push(format!("{}: no scene; using all root nodes", path.display()));
        }
    }
    let mut seen = vec![false; doc.nodes().len()];
    roots.retain(|&r| !std::mem::replace(&mut seen[r], true));

    let nodes: Vec<::gltf::Node> = doc.nodes().collect();
    let mut walk =
        Walk { nodes: &nodes, on_path: vec![false; nodes.len()], visits: 0, out: Vec::new() };
    for r in roots {
        walk.visit(r, &IDENTITY, 0).map_err(|m| malformed(path, FORMAT, m))?;
    }
    Ok(walk.out)
}

/// Depth-first flattening of the node hierarchy.
struct Walk<'a, 'd> {
    nodes: &'a [::gltf::Node<'d>],
    on_path: Vec<bool>,
    visits: usize,
    out: Vec<(usize, Mat4)>,
}

impl Walk<'_, '_> {
    fn visit(&mut self, index: usize, parent: &Mat4, depth: usize) -> Result<(), String> {
        self.visits += 1;
        if self.visits > MAX_NODE_VISITS || depth > MAX_DEPTH {
            return Err(format!("node hierarchy is too large or too deep (at node {index})"));
        }
        if self.on_path[index] {
            return Err(format!("node hierarchy has a cycle through node {index}"));
        }
        let node = &self.nodes[index];
        let world = mul(parent, &local_matrix(node.transform()));
        if let Some(mesh) = node.mesh() {
            self.out.push((mesh.index(), world));
        }
        self.on_path[index] = true;
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        for c in children {
            self.visit(c, &world, depth + 1)?;
        }
        self.on_path[index] = false;
        Ok(())
    }
}

/// A node's local matrix in f64 (column-major, like glTF).
fn local_matrix(t: ::gltf::scene::Transform) -> Mat4 {
    match t {
        ::gltf::scene::Transform::Matrix { matrix } => matrix.map(|c| c.map(f64::from)),
        ::gltf::scene::Transform::Decomposed { translation: t, rotation: r, scale: s } => {
            let [x, y, z, w] = r.map(f64::from);
            let n = (x * x + y * y + z * z + w * w).sqrt();
            let (x, y, z, w) =
                if n > 0.0 { (x / n, y / n, z / n, w / n) } else { (0.0, 0.0, 0.0, 1.0) };
            let r = [
                [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w)],
                [2.0 * (x * y - z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + x * w)],
                [2.0 * (x * z + y * w), 2.0 * (y * z - x * w), 1.0 - 2.0 * (x * x + y * y)],
            ];
            let s = s.map(f64::from);
            let mut m = IDENTITY;
            for c in 0..3 {
                for row in 0..3 {
                    m[c][row] = r[c][row] * s[c];
                }
            }
            m[3] = [f64::from(t[0]), f64::from(t[1]), f64::from(t[2]), 1.0];
            m
        }
    }
}

/// a · b for column-major matrices.
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

/// The primitive transformed to world space; winding is reversed when the
/// matrix mirrors (negative determinant), as glTF requires.
fn transformed(prim: &TriMesh, m: &Mat4) -> TriMesh {
    let positions = prim
        .positions
        .iter()
        .map(|p| {
            let p = p.map(f64::from);
            std::array::from_fn(|r| {
                (m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r]) as f32
            })
        })
        .collect();
    let det = m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
    let indices = if det < 0.0 {
        prim.indices.iter().map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        prim.indices.clone()
    };
    TriMesh::new(positions, indices)
}

/// Triangles a primitive will produce (0 for points and lines).
fn primitive_triangles(prim: &::gltf::Primitive) -> usize {
    let n = match prim.indices() {
        Some(a) => a.count(),
        None => prim.get(&Semantic::Positions).map_or(0, |a| a.count()),
    };
    match prim.mode() {
        Mode::Triangles => n / 3,
        Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
        _ => 0,
    }
}

/// A decoded triangle primitive: its mesh in its own space and, when the
/// appearance is read, its material and per-vertex texture coordinates.
struct Primitive {
    mesh: TriMesh,
    material: u32,
    uvs: Vec<[f32; 2]>,
}

/// Decodes the triangle primitives of one mesh in its own space, checking
/// indices against each primitive's vertex count. `first_face` numbers
/// faces in errors.
fn decode_mesh(
    path: &Path,
    mesh: &::gltf::Mesh,
    buffers: &[Vec<u8>],
    max_elements: usize,
    first_face: usize,
    appearance: Option<&GltfAppearance>,
    warnings: &mut Vec<String>,
) -> Result<Vec<Primitive>, MeshError> {
    let mut out = Vec::new();
    for prim in mesh.primitives() {
        let name = match mesh.name() {
            Some(n) => format!("mesh {} ('{n}') primitive {}", mesh.index(), prim.index()),
            None => format!("mesh {} primitive {}", mesh.index(), prim.index()),
        };
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            warnings.push(format!(
                "{}: {name}: {mode:?} skipped (only triangles are used)",
                path.display()
            ));
            continue;
        }
        let Some(pos) = prim.get(&Semantic::Positions) else {
            warnings.push(format!("{}: {name}: no POSITION attribute, skipped", path.display()));
            continue;
        };
        let bad = |what: &str, i: usize, m: String| {
            malformed(path, FORMAT, format!("{name}: {what} accessor {i} {m}"))
        };
        let positions = accessor::read_floats(&pos, buffers, max_elements, Dimensions::Vec3)
            .map_err(|m| bad("POSITION", pos.index(), m))?;
        let indices = match prim.indices() {
            Some(a) => accessor::read_indices(&a, buffers, max_elements)
                .map_err(|m| bad("index", a.index(), m))?,
            None => (0..positions.len() as u32).collect(),
        };
        let faces =
            first_face + out.iter().map(|p: &Primitive| p.mesh.num_triangles()).sum::<usize>();
        if let Some(k) = indices.iter().position(|&i| i as usize >= positions.len()) {
            let face = faces + k / if mode == Mode::Triangles { 3 } else { 1 };
            return Err(MeshError::IndexOutOfRange {
                path: path.to_path_buf(),
                face,
                index: indices[k],
                count: positions.len(),
            });
        }
        if mode == Mode::Triangles && indices.len() % 3 != 0 {
            warnings.push(format!(
                "{}: {name}: {} indices are not a multiple of 3; the last ones are ignored",
                path.display(),
                indices.len()
            ));
        }
        let (material, uvs) = match appearance {
            Some(a) => a
                .primitive(&prim, buffers, positions.len(), max_elements)
                .map_err(|m| malformed(path, FORMAT, format!("{name}: {m}")))?,
            None => (0, Vec::new()),
        };
        out.push(Primitive {
            mesh: TriMesh::new(positions, assemble(mode, &indices)),
            material,
            uvs,
        });
    }
    Ok(out)
}

/// Triangles of a triangle list, strip or fan (glTF 2.0 §3.7.2.1).
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => {
            (0..idx.len().saturating_sub(2)).map(|i| [idx[i + 1], idx[i + 2], idx[0]]).collect()
        }
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_follow_the_spec() {
        assert_eq!(assemble(Mode::TriangleStrip, &[0, 1, 2, 3]), vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(assemble(Mode::TriangleFan, &[0, 1, 2, 3]), vec![[1, 2, 0], [2, 3, 0]]);
        assert_eq!(assemble(Mode::Triangles, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
        assert!(assemble(Mode::TriangleFan, &[0, 1]).is_empty());
    }

    #[test]
    fn decomposed_transform_matches_trs() {
        // 90° about +Y, scale 2, translate (1, 0, 0): x → -z.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let m = local_matrix(::gltf::scene::Transform::Decomposed {
            translation: [1.0, 0.0, 0.0],
            rotation: [0.0, h, 0.0, h],
            scale: [2.0; 3],
        });
        let t = transformed(&TriMesh::new(vec![[1.0, 0.0, 0.0]], vec![]), &m);
        let p = t.positions[0];
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && p[1].abs() < 1e-6 && (p[2] + 2.0).abs() < 1e-6,
            "{p:?}"
        );
        let both = mul(&m, &IDENTITY);
        assert_eq!(both, m);
    }

    #[test]
    fn percent_decoding_is_safe() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("%FF"), None);
        assert_eq!(percent_decode("%2"), None);
        assert_eq!(percent_decode("%zz"), None);
    }
}
