//! Mesh loading against real fixture meshes, malformed files, dataset
//! layouts and model-id lists.
//!
//! Fixtures live outside the repository in `shared/fixtures/meshes/`
//! (beside the clone); see `shared/fixtures/README.md` for each file's frame.

mod mesh_fixtures;

use mesh_fixtures::{fixture, fixtures};
use sarnet_renderer::mesh::layout::{detect_layout, discover, Layout, LayoutError, ModelEntry};
use sarnet_renderer::mesh::lists::{list_path, read_list, split_models, write_lists, Split};
use sarnet_renderer::mesh::load::{load_mesh, load_normalized, LoadOptions, LoadedMesh};
use sarnet_renderer::mesh::{MeshError, TriMesh, UpAxis};
use sarnet_renderer::Category;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

// ---------------------------------------------------------------- helpers

const BOTTLE: &str = "ShapeNetCore.v2/02876657/ryeoryeon_bottle/models/model_normalized.obj";
const BOWL: &str = "ShapeNetCore.v2/02880940/ryeoryeon_bowl/models/model_normalized.obj";
const WATER_BOTTLE: &str = "gltf/khronos_waterbottle/WaterBottle.glb";
const EVO_BOWL: &str = "gltf/tri_evo_bowl/evo_bowl.gltf";
const LAPTOP: &str = "gltf/kenney_laptop/laptop.glb";
const MUG: &str = "obj/ycb_025_mug/textured.obj";

fn opts() -> LoadOptions {
    LoadOptions::default()
}

fn load(path: &Path) -> LoadedMesh {
    load_mesh(path, &opts()).unwrap_or_else(|e| panic!("{e}"))
}

fn extents(m: &TriMesh) -> [f32; 3] {
    m.aabb().expect("non-empty mesh").extents()
}

fn assert_close(what: &str, got: f32, want: f32, tol: f32) {
    assert!((got - want).abs() <= tol, "{what}: got {got}, want {want} ± {tol}");
}

fn assert_extents(what: &str, m: &TriMesh, want: [f32; 3], tol: f32) {
    let e = extents(m);
    for a in 0..3 {
        assert_close(&format!("{what} extent {a}"), e[a], want[a], tol);
    }
}

/// Diagonal 1 and centred bounding box, within 1e-5.
fn assert_nocs(what: &str, m: &TriMesh) {
    let b = m.aabb().unwrap();
    assert_close(&format!("{what} diagonal"), b.diagonal(), 1.0, 1e-5);
    for (a, c) in b.center().into_iter().enumerate() {
        assert_close(&format!("{what} centre {a}"), c, 0.0, 1e-5);
    }
}

/// The error of loading `path`, checked to name the file and to contain
/// every `needle`.
fn load_err(path: &Path, o: &LoadOptions, needles: &[&str]) -> MeshError {
    let e = match load_mesh(path, o) {
        Ok(m) => panic!(
            "{} loaded ({} triangles) but should fail",
            path.display(),
            m.mesh.num_triangles()
        ),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message lacks '{n}': {msg}");
    }
    e
}

/// Exactly one warning, containing every `needle`.
fn assert_one_warning(m: &LoadedMesh, needles: &[&str]) {
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    for n in needles {
        assert!(m.warnings[0].contains(n), "warning lacks '{n}': {:?}", m.warnings);
    }
}

/// Loads `path`: `triangles` triangles and exactly one warning, containing
/// every `needle`.
fn assert_loads_with_one_warning(path: &Path, triangles: usize, needles: &[&str]) {
    let m = load(path);
    assert_eq!(m.mesh.num_triangles(), triangles);
    assert_one_warning(&m, needles);
}

fn write(dir: &Path, name: &str, content: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, content).unwrap();
    p
}

const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

/// `content` as file `name` in a new temporary folder, which lives as long
/// as the returned guard.
fn temp_file(name: &str, content: impl AsRef<[u8]>) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), name, content);
    (dir, p)
}

/// (category, model id) of each discovered model.
fn ids(found: &[ModelEntry]) -> Vec<(Category, &str)> {
    found.iter().map(|e| (e.category, e.model_id.as_str())).collect()
}

// ---------------------------------------------------------------- fixtures

#[test]
fn fixture_folder_is_present() {
    for f in [BOTTLE, BOWL, WATER_BOTTLE, EVO_BOWL, LAPTOP, MUG] {
        fixture(f);
    }
}

#[test]
fn shapenet_bottle_raw_extents_match_readme() {
    let m = load(&fixture(BOTTLE));
    assert_eq!(m.mesh.num_triangles(), 1868);
    assert_eq!(m.mesh.positions.len(), 480);
    assert_eq!(m.dropped_degenerate, 0);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    assert_extents("bottle", &m.mesh, [0.219, 0.951, 0.219], 1e-3);
    // +Y up: the long axis is Y.
    let e = extents(&m.mesh);
    assert!(e[1] > 4.0 * e[0] && e[1] > 4.0 * e[2]);
}

#[test]
fn shapenet_bowl_opens_toward_plus_y() {
    let m = load(&fixture(BOWL));
    assert_eq!(m.mesh.num_triangles(), 3544);
    assert_extents("bowl", &m.mesh, [0.678, 0.282, 0.678], 1e-3);
    let b = m.mesh.aabb().unwrap();
    let h = b.extents()[1];
    let radius = |lo: f32, hi: f32| {
        m.mesh
            .positions
            .iter()
            .filter(|p| p[1] >= b.min[1] + lo * h && p[1] <= b.min[1] + hi * h)
            .map(|p| (p[0] * p[0] + p[2] * p[2]).sqrt())
            .fold(0.0f32, f32::max)
    };
    // Wide rim at the top, narrow foot at the bottom.
    assert!(
        radius(0.95, 1.0) > 1.5 * radius(0.0, 0.05),
        "{} vs {}",
        radius(0.95, 1.0),
        radius(0.0, 0.05)
    );
}

#[test]
fn glb_water_bottle_node_transforms_give_metres_with_base_at_zero() {
    // Its accessor holds a ~2-unit Z-up bottle; four nested node transforms
    // (rotations, scales 12.9 x 0.0103) make it 0.26 m tall, +Y up.
    let m = load(&fixture(WATER_BOTTLE));
    assert_eq!(m.mesh.num_triangles(), 6886);
    assert_eq!(m.parts, 1);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    let b = m.mesh.aabb().unwrap();
    assert_close("water bottle height", b.extents()[1], 0.26, 0.003);
    assert_close("water bottle base y", b.min[1], 0.0, 1e-3);
    assert_close("water bottle width x", b.extents()[0], 0.070, 0.002);
    assert_close("water bottle width z", b.extents()[2], 0.070, 0.002);
}

#[test]
fn gltf_evo_bowl_reads_its_external_buffer() {
    let m = load(&fixture(EVO_BOWL));
    assert_eq!(m.mesh.num_triangles(), 23730 / 3);
    assert_eq!(m.mesh.positions.len(), 4118);
    assert_extents("evo bowl", &m.mesh, [0.147, 0.061, 0.147], 1e-3);
}

#[test]
fn glb_laptop_is_low_poly_with_lid_toward_minus_z() {
    let m = load(&fixture(LAPTOP));
    assert_eq!(m.mesh.num_triangles(), 68);
    assert_eq!(m.parts, 3, "three primitives");
    let b = m.mesh.aabb().unwrap();
    assert_close("laptop base y", b.min[1], 0.0, 1e-6);
    // Node scale 1.276 applied: the accessor's max y is 0.3677.
    assert_close("laptop height", b.max[1], 0.3677 * 1.276, 1e-3);
    let top: Vec<_> = m.mesh.positions.iter().filter(|p| p[1] > 0.6 * b.max[1]).collect();
    assert!(!top.is_empty());
    assert!(top.iter().all(|p| p[2] < -0.25), "the top of the lid leans to -Z: {top:?}");
}

#[test]
fn ycb_mug_z_up_base_goes_to_bottom_handle_stays_plus_x() {
    let path = fixture(MUG);
    let z_up = LoadOptions { up_axis: UpAxis::Z, ..opts() };
    let raw = load_mesh(&path, &z_up).unwrap();
    assert_eq!(raw.mesh.num_triangles() + raw.dropped_degenerate, 16384);
    assert_eq!(raw.dropped_degenerate, 6, "the scan has six zero-area faces");
    assert_eq!(raw.mesh.positions.len(), 8188);
    // Raw metres, +Z up, base at z = 0; as tall as the body is wide.
    let rb = raw.mesh.aabb().unwrap();
    assert_close("mug base z", rb.min[2], 0.0, 1e-3);
    assert_extents("mug raw", &raw.mesh, [0.117, 0.0931, 0.0813], 1e-3);
    // The missing texture is a warning naming the file and the texture.
    assert_one_warning(&raw, &[&path.display().to_string(), "texture_map.png", "not found"]);

    let n = load_normalized(&path, &z_up).unwrap();
    assert_nocs("mug", &n.mesh);
    assert_eq!(n.warnings, raw.warnings);
    // Former Z is now Y: former z = 0 is the bottom.
    let argmin = |v: &[[f32; 3]], a: usize| {
        (0..v.len()).min_by(|&i, &j| v[i][a].total_cmp(&v[j][a])).unwrap()
    };
    let i = argmin(&raw.mesh.positions, 2);
    assert_eq!(argmin(&n.mesh.positions, 1), i);
    let nb = n.mesh.aabb().unwrap();
    assert_close("normalized y of the former base", n.mesh.positions[i][1], nb.min[1], 1e-6);
    let e = n.info.extents;
    assert_close("height ratio", e[1] / e[0], 0.0813 / 0.117, 0.01);
    assert_close("depth ratio", e[2] / e[0], 0.0931 / 0.117, 0.01);
    // Handle toward +X: mid-height reaches much further in +X than the
    // base ring, while the -X side is the plain body wall.
    let h = e[1];
    let slice = |lo: f32, hi: f32| {
        let s: Vec<_> = n
            .mesh
            .positions
            .iter()
            .filter(|p| p[1] >= nb.min[1] + lo * h && p[1] <= nb.min[1] + hi * h)
            .collect();
        let min = s.iter().map(|p| p[0]).fold(f32::INFINITY, f32::min);
        let max = s.iter().map(|p| p[0]).fold(f32::NEG_INFINITY, f32::max);
        (min, max)
    };
    let (base_min, base_max) = slice(0.0, 0.1);
    let (mid_min, mid_max) = slice(0.3, 0.7);
    assert!(mid_max - base_max > 0.15, "handle not at +X: mid {mid_max} vs base {base_max}");
    assert!(
        (mid_min - base_min).abs() < 0.02,
        "-X side should be the body: {mid_min} vs {base_min}"
    );

    // Without the explicit option nothing is guessed: Y stays the file's Y.
    let y_up = load_normalized(&path, &opts()).unwrap();
    assert_close(
        "unchanged axes",
        y_up.info.extents[1] / y_up.info.extents[0],
        0.0931 / 0.117,
        0.01,
    );
}

#[test]
fn every_fixture_normalizes_to_unit_diagonal_centred() {
    for (f, up) in [
        (BOTTLE, UpAxis::Y),
        (BOWL, UpAxis::Y),
        (WATER_BOTTLE, UpAxis::Y),
        (EVO_BOWL, UpAxis::Y),
        (LAPTOP, UpAxis::Y),
        (MUG, UpAxis::Z),
    ] {
        let o = LoadOptions { up_axis: up, ..opts() };
        let n = load_normalized(&fixture(f), &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(n.mesh.num_triangles() > 50, "{f}");
        assert_nocs(f, &n.mesh);
        assert_close(
            &format!("{f} info diagonal"),
            n.info.extents.iter().map(|x| x * x).sum::<f32>().sqrt(),
            1.0,
            1e-5,
        );
    }
    // The bottle keeps its proportions.
    let n = load_normalized(&fixture(BOTTLE), &opts()).unwrap();
    assert_close("bottle ratio", n.info.extents[1] / n.info.extents[0], 0.951 / 0.219, 0.01);
}

#[test]
fn extensions_are_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("BOTTLE.OBJ");
    std::fs::copy(fixture(BOTTLE), &p).unwrap();
    assert_eq!(load(&p).mesh.num_triangles(), 1868);
    let p = dir.path().join("Laptop.GLB");
    std::fs::copy(fixture(LAPTOP), &p).unwrap();
    assert_eq!(load(&p).mesh.num_triangles(), 68);
}

#[test]
fn shapenet_v2_discovery_on_fixture_root() {
    let root = fixtures().join("ShapeNetCore.v2");
    assert_eq!(detect_layout(&root), Some(Layout::ShapeNetV2));
    let found = discover(&root, &Layout::ShapeNetV2).unwrap();
    assert_eq!(
        ids(&found),
        vec![(Category::Bottle, "ryeoryeon_bottle"), (Category::Bowl, "ryeoryeon_bowl")]
    );
    assert_eq!(found[0].path, root.join("02876657/ryeoryeon_bottle/models/model_normalized.obj"));
    for e in &found {
        load(&e.path);
    }
    // The same root is not a v1 dataset.
    let e = discover(&root, &Layout::ShapeNetV1).unwrap_err();
    assert!(
        e.to_string().contains(&root.display().to_string()) && e.to_string().contains("no models"),
        "{e}"
    );
}

// ---------------------------------------------------------------- malformed OBJ

#[test]
fn missing_file_is_not_found() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["absent.obj", "absent.glb", "absent.gltf"] {
        let p = dir.path().join(name);
        let e = load_err(&p, &opts(), &["not found"]);
        assert!(matches!(e, MeshError::NotFound { .. }), "{e:?}");
        assert!(matches!(load_normalized(&p, &opts()), Err(MeshError::NotFound { .. })));
    }
    let e = load_err(&dir.path().join("mesh.ply"), &opts(), &["unsupported"]);
    assert!(matches!(e, MeshError::UnsupportedFormat { .. }));
}

#[test]
fn garbage_obj_is_malformed() {
    let (dir, text) = temp_file("prose.obj", "This is not a mesh.\nJust words.\n");
    let e = load_err(&text, &opts(), &["malformed OBJ", "line 1", "'This'"]);
    assert!(matches!(e, MeshError::Malformed { format: "OBJ", .. }));
    let bytes: Vec<u8> =
        (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    let binary = write(dir.path(), "binary.obj", &bytes);
    load_err(&binary, &opts(), &["malformed OBJ"]);
    assert_obj_errors(&[
        (
            "bad_v.obj",
            "v 0 0 0\nv 1 banana 0\nv 0 1 0\nf 1 2 3\n".to_string(),
            &["malformed OBJ", "position parse error", "line 2"],
        ),
        (
            "bad_f.obj",
            format!("{TRI}f 1 2 x\n"),
            &["malformed OBJ", "line 4", "cannot parse face index 'x'"],
        ),
        ("empty_f.obj", format!("{TRI}f\n"), &["line 4", "face without vertices"]),
    ]);
}

/// Writes each `(file name, OBJ text, needles)` case and asserts that loading it fails
/// with a message holding every needle.
fn assert_obj_errors(cases: &[(&str, String, &[&str])]) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, needles) in cases {
        load_err(&write(dir.path(), name, text), &opts(), needles);
    }
}

#[test]
fn obj_face_index_out_of_range() {
    assert_obj_errors(&[
        (
            "oob.obj",
            format!("{TRI}f 1 2 3\nf 1 2 9\n"),
            &["malformed OBJ", "line 5", "vertex index 9 is out of range", "3 vertices"],
        ),
        ("zero.obj", format!("{TRI}f 0 1 2\n"), &["line 4", "index 0"]),
        // Texture and normal indices are checked too (tobj would index with them).
        (
            "vt.obj",
            format!("{TRI}vt 0 0\nf 1/1 2/1 3/5\n"),
            &["line 5", "texture coordinate index 5 is out of range"],
        ),
    ]);
}

#[test]
fn obj_negative_index_beyond_vertex_count() {
    let dir = tempfile::tempdir().unwrap();
    let ok = write(dir.path(), "rel.obj", format!("{TRI}f -3 -2 -1\n"));
    assert_eq!(load(&ok).mesh.num_triangles(), 1);
    assert_obj_errors(&[
        (
            "neg.obj",
            format!("{TRI}f -1 -2 -9\n"),
            &["malformed OBJ", "line 4", "relative face vertex index -9 is out of range"],
        ),
        // A relative texture index before the first vt overflows tobj's index
        // arithmetic (a panic in debug builds) unless caught first.
        (
            "neg_vt.obj",
            format!("{TRI}vt 0 0\nf 1/-1 2/-1 3/-7\n"),
            &["line 5", "relative face texture coordinate index -7"],
        ),
        (
            "neg_vn.obj",
            format!("{TRI}vn 0 0 1\nf 1//-1 2//-1 3//-2\n"),
            &["line 5", "relative face normal index -2"],
        ),
        (
            "huge.obj",
            format!("{TRI}vt 0 0\nf 1/9223372036854775807 2/1 3/1\n"),
            &["line 5", "out of range"],
        ),
    ]);
}

#[test]
fn obj_nan_and_inf_vertices() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bad) in
        [("nan.obj", "NaN 0 0"), ("inf.obj", "0 inf 0"), ("overflow.obj", "0 0 1e39")]
    {
        let p = write(dir.path(), name, format!("v 0 0 0\nv 1 0 0\nv {bad}\nf 1 2 3\n"));
        let e = load_err(&p, &opts(), &["vertex 2 is not finite"]);
        assert!(matches!(e, MeshError::NonFiniteVertex { index: 2, .. }), "{e:?}");
    }
    // An unused non-finite vertex is harmless.
    let p = write(dir.path(), "unused.obj", format!("v nan nan nan\n{TRI}f 2 3 4\n"));
    assert_eq!(load(&p).mesh.num_triangles(), 1);
}

#[test]
fn obj_without_faces_has_no_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "points.obj", TRI);
    let e = load_err(&p, &opts(), &["no triangles", "3 vertices but no faces"]);
    assert!(matches!(e, MeshError::NoTriangles { .. }));
    let empty = write(dir.path(), "empty.obj", "");
    load_err(&empty, &opts(), &["no triangles", "empty"]);
    let comments = write(dir.path(), "comments.obj", "# nothing\n\n# here\n");
    load_err(&comments, &opts(), &["no triangles"]);
    // Polylines are not surfaces (tobj would triangulate `l` with 3+ points).
    let lines = write(dir.path(), "lines.obj", format!("{TRI}l 1 2 3\nl 1 2\n"));
    load_err(&lines, &opts(), &["no triangles"]);
}

#[test]
fn obj_with_only_zero_area_faces_has_no_triangles() {
    let (_dir, p) = temp_file("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 2 2 2\n");
    let e = load_err(&p, &opts(), &["no triangles", "3 faces, all of zero area"]);
    assert!(matches!(e, MeshError::NoTriangles { .. }));
}

#[test]
fn obj_zero_area_faces_are_dropped_and_counted() {
    let (_dir, p) = temp_file(
        "some_flat.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 1\nf 1 2\nf 2 3 1\n",
    );
    let m = load(&p);
    assert_eq!(m.mesh.num_triangles(), 2);
    assert_eq!(m.dropped_degenerate, 3, "two zero-area triangles and one two-vertex face");
}

#[test]
fn obj_quads_and_polygons_are_triangulated_and_groups_merged() {
    let dir = tempfile::tempdir().unwrap();
    let text = "mtllib missing.mtl\n\
                o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl red\nf 1 2 3 4\n\
                g hexagon\nv 0 0 1\nv 1 0 1\nv 2 1 1\nv 1 2 1\nv 0 2 1\nv -1 1 1\nf 5 6 7 8 9 10\n\
                usemtl blue\nf -6 -5 -4\n";
    let p = write(dir.path(), "poly.obj", text);
    let m = load(&p);
    assert_eq!(m.mesh.num_triangles(), 2 + 4 + 1);
    assert_eq!(m.parts, 2, "object and group are merged");
    assert_eq!(m.mesh.aabb().unwrap().extents(), [3.0, 2.0, 1.0]);
    // A missing .mtl is a warning naming both files, not an error.
    assert_one_warning(&m, &["poly.obj", "missing.mtl", "not found"]);
}

#[test]
fn obj_material_problems_are_warnings() {
    let dir = tempfile::tempdir().unwrap();
    // `Kd 1 1` makes tobj's MTL parser panic; it is never used.
    write(
        dir.path(),
        "mat.mtl",
        "newmtl a\nKd 1 1\nmap_Kd -s 1 1 1 tex ture.png\nmap_Bump present.png\n",
    );
    write(dir.path(), "present.png", b"");
    let p = write(dir.path(), "m.obj", format!("mtllib mat.mtl\nusemtl a\n{TRI}f 1 2 3\n"));
    assert_loads_with_one_warning(&p, 1, &["tex ture.png", "mat.mtl"]);
}

#[test]
fn obj_with_five_million_triangles_fails_fast() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.obj");
    let text = format!("{TRI}{}", "f 1 2 3\n".repeat(5_000_000));
    std::fs::write(&p, text).unwrap();
    let t = Instant::now();
    let e = load_err(&p, &opts(), &["5000000 triangles exceed the limit of 2000000"]);
    assert!(
        matches!(e, MeshError::TooManyTriangles { triangles: 5_000_000, limit: 2_000_000, .. }),
        "{e:?}"
    );
    let secs = t.elapsed().as_secs_f64();
    assert!(secs < 5.0, "the limit check took {secs:.2} s");
    // The limit is configurable and counts polygon triangles.
    let small = write(dir.path(), "small.obj", format!("{TRI}v 1 1 0\nf 1 2 3 4\n"));
    let low = LoadOptions { max_triangles: 1, ..opts() };
    load_err(&small, &low, &["2 triangles exceed the limit of 1"]);
}

// ---------------------------------------------------------------- glTF builder

/// A minimal glTF asset built in memory.
#[derive(Default)]
struct Asset {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
    meshes: Vec<serde_json::Value>,
    nodes: Vec<serde_json::Value>,
    extra: serde_json::Map<String, serde_json::Value>,
}

impl Asset {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }
    fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for q in p {
            for a in 0..3 {
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
        }
        self.accessors.push(json!({"bufferView": view, "componentType": 5126, "count": p.len(), "type": "VEC3", "min": lo, "max": hi}));
        self.accessors.len() - 1
    }
    fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5125, "count": i.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }
    /// A mesh of one primitive and a node showing it; returns the node.
    fn mesh(
        &mut self,
        positions: usize,
        indices: Option<usize>,
        mode: u32,
        node: serde_json::Value,
    ) -> usize {
        let mut prim = json!({"attributes": {"POSITION": positions}, "mode": mode});
        if let Some(i) = indices {
            prim["indices"] = json!(i);
        }
        self.meshes.push(json!({"primitives": [prim]}));
        let mut node = node;
        node["mesh"] = json!(self.meshes.len() - 1);
        self.nodes.push(node);
        self.nodes.len() - 1
    }
    fn document(&self, uri: Option<String>, roots: &[usize]) -> serde_json::Value {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
            "meshes": self.meshes,
            "nodes": self.nodes,
            "scenes": [{"nodes": roots}],
            "scene": 0,
        });
        for (k, v) in &self.extra {
            doc[k] = v.clone();
        }
        doc
    }
    /// An asset with one node showing the unit triangle (an unindexed
    /// triangle list); returns it and the node.
    fn unit_triangle() -> (Asset, usize) {
        let mut a = Asset::default();
        let pos = a.positions(&UNIT_TRI);
        let n = a.mesh(pos, None, 4, json!({}));
        (a, n)
    }
    /// The binary buffer as a base64 data URI.
    fn data_uri(&self) -> String {
        format!("data:application/octet-stream;base64,{}", base64(&self.bin))
    }
    /// `name.gltf` + `name.bin` in `dir`.
    fn write_gltf(&self, dir: &Path, name: &str, roots: &[usize]) -> PathBuf {
        write(dir, &format!("{name}.bin"), &self.bin);
        let doc = self.document(Some(format!("{name}.bin")), roots);
        write(dir, &format!("{name}.gltf"), serde_json::to_vec_pretty(&doc).unwrap())
    }
    fn glb(&self, roots: &[usize]) -> Vec<u8> {
        let mut js = serde_json::to_vec(&self.document(None, roots)).unwrap();
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + js.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

const UNIT_TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// The member of `doc` at the JSON `pointer`, created (null) if an object
/// lacks it.
fn member<'a>(doc: &'a mut serde_json::Value, pointer: &str) -> &'a mut serde_json::Value {
    pointer.split('/').skip(1).fold(doc, |v, key| match key.parse::<usize>() {
        Ok(i) if v.is_array() => &mut v[i],
        _ => &mut v[key],
    })
}

fn base64(data: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

// ---------------------------------------------------------------- glTF

#[test]
fn gltf_node_hierarchy_and_glb_blob() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = Asset::default();
    let pos = a.positions(&UNIT_TRI);
    let idx = a.indices(&[0, 1, 2]);
    // child: scale 2; parent: translate +10 in x; a mirrored sibling.
    let child = a.mesh(pos, Some(idx), 4, json!({"scale": [2.0, 2.0, 2.0]}));
    let mirrored =
        a.mesh(pos, Some(idx), 4, json!({"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]}));
    a.nodes.push(json!({"translation": [10.0, 0.0, 0.0], "children": [child]}));
    let parent = a.nodes.len() - 1;
    let glb = write(dir.path(), "scene.glb", a.glb(&[parent, mirrored]));
    let m = load(&glb);
    assert_eq!(m.mesh.num_triangles(), 2);
    assert_eq!(m.parts, 2);
    let b = m.mesh.aabb().unwrap();
    assert_eq!(b.min, [-1.0, 0.0, 0.0]);
    assert_eq!(b.max, [12.0, 2.0, 5.0]);
    assert_eq!(m.mesh.positions[1], [12.0, 0.0, 0.0]);
    // Same winding (normal +Z) for the original and the mirrored copy.
    let normal_z = |t: [u32; 3]| {
        let p = |i: u32| m.mesh.positions[i as usize];
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    assert!(normal_z(m.mesh.indices[0]) > 0.0 && normal_z(m.mesh.indices[1]) > 0.0);
}

#[test]
fn gltf_strips_fans_unindexed_and_lines() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = Asset::default();
    let quad = a.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]);
    let n0 = a.mesh(quad, None, 5, json!({})); // strip: 2 triangles
    let fan_idx = a.indices(&[0, 1, 3, 2]);
    let n1 = a.mesh(quad, Some(fan_idx), 6, json!({"translation": [0.0, 0.0, 1.0]})); // fan: 2
    let tri = a.positions(&UNIT_TRI);
    let n2 = a.mesh(tri, None, 4, json!({"translation": [0.0, 0.0, 2.0]})); // list, unindexed: 1
    let n3 = a.mesh(tri, None, 1, json!({})); // lines: skipped
    let p = a.write_gltf(dir.path(), "modes", &[n0, n1, n2, n3]);
    assert_loads_with_one_warning(&p, 5, &["modes.gltf", "Lines skipped"]);
    // Only lines: no triangles.
    let mut b = Asset::default();
    let tri = b.positions(&UNIT_TRI);
    let n = b.mesh(tri, None, 1, json!({}));
    let p = b.write_gltf(dir.path(), "lines", &[n]);
    load_err(&p, &opts(), &["no triangles"]);
}

#[test]
fn gltf_data_uri_buffer_and_missing_image_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (mut a, n) = Asset::unit_triangle();
    a.extra.insert("images".into(), json!([{"uri": "textures/missing%20tex.png"}]));
    let doc = a.document(Some(a.data_uri()), &[n]);
    let p = write(dir.path(), "embedded.gltf", serde_json::to_vec(&doc).unwrap());
    assert_loads_with_one_warning(&p, 1, &["embedded.gltf", "missing tex.png"]);
}

#[test]
fn gltf_whose_bin_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let (a, n) = Asset::unit_triangle();
    let p = a.write_gltf(dir.path(), "tri", &[n]);
    std::fs::remove_file(dir.path().join("tri.bin")).unwrap();
    let e = load_err(&p, &opts(), &["buffer 0", "tri.bin", "not found"]);
    assert!(matches!(e, MeshError::Io { .. }), "{e:?}");
    // A .bin shorter than its declared byteLength.
    std::fs::write(dir.path().join("tri.bin"), [0u8; 8]).unwrap();
    load_err(&p, &opts(), &["malformed glTF", "buffer 0 holds 8 bytes but declares byteLength 36"]);
}

#[test]
fn gltf_with_an_index_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = Asset::default();
    let pos = a.positions(&UNIT_TRI);
    let idx = a.indices(&[0, 1, 2, 0, 2, 7]);
    let n = a.mesh(pos, Some(idx), 4, json!({}));
    let p = a.write_gltf(dir.path(), "oob", &[n]);
    let e = load_err(&p, &opts(), &["face 1 references vertex 7", "3 vertices"]);
    assert!(matches!(e, MeshError::IndexOutOfRange { index: 7, count: 3, .. }), "{e:?}");
    // Out of range within the merged mesh is still caught per primitive.
    let mut b = Asset::default();
    let pos = b.positions(&UNIT_TRI);
    let bad = b.indices(&[0, 1, 3]);
    let n0 = b.mesh(pos, Some(bad), 4, json!({}));
    let n1 = b.mesh(pos, None, 4, json!({}));
    let p = b.write_gltf(dir.path(), "oob2", &[n0, n1]);
    load_err(&p, &opts(), &["references vertex 3"]);
}

#[test]
fn truncated_and_broken_glb() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read(fixture(LAPTOP)).unwrap();
    let half = write(dir.path(), "half.glb", &full[..full.len() / 2]);
    let e = load_err(
        &half,
        &opts(),
        &["malformed glTF", "truncated GLB", &format!("declares {} bytes", full.len())],
    );
    assert!(matches!(e, MeshError::Malformed { format: "glTF", .. }));
    let header = write(dir.path(), "header.glb", &full[..8]);
    load_err(&header, &opts(), &["truncated GLB"]);
    // A length field below the header size underflows inside gltf's reader.
    let mut tiny = full[..12].to_vec();
    tiny[8..12].copy_from_slice(&4u32.to_le_bytes());
    let tiny = write(dir.path(), "tiny.glb", tiny);
    load_err(&tiny, &opts(), &["malformed glTF"]);
    // JSON chunk length beyond the file.
    let mut chunk = full.clone();
    chunk[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    let chunk = write(dir.path(), "chunk.glb", chunk);
    load_err(&chunk, &opts(), &["malformed glTF", "invalid GLB"]);
}

#[test]
fn gltf_malformed_documents_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = write(dir.path(), "garbage.gltf", "{ this is not json");
    load_err(&garbage, &opts(), &["malformed glTF", "invalid JSON"]);
    let no_asset = write(dir.path(), "empty.gltf", "{}");
    load_err(&no_asset, &opts(), &["malformed glTF"]);
    let no_mesh = write(dir.path(), "nomesh.gltf", r#"{"asset": {"version": "2.0"}}"#);
    load_err(&no_mesh, &opts(), &["no triangles"]);

    let base = |f: &dyn Fn(&mut serde_json::Value)| {
        let (a, n) = Asset::unit_triangle();
        let mut doc = a.document(Some(a.data_uri()), &[n]);
        f(&mut doc);
        serde_json::to_vec(&doc).unwrap()
    };
    // Each case sets one member of the document (a JSON pointer; missing
    // object members are created) and names what the error must say.
    let cases = [
        ("count0", "/accessors/0/count", json!(0), "no triangles"),
        ("count_big", "/accessors/0/count", json!(1_000_000), "exceed"),
        ("view_past_end", "/bufferViews/0/byteOffset", json!(1000), "buffer view 0"),
        ("stride_small", "/bufferViews/0/byteStride", json!(4), "byteStride"),
        ("vec2", "/accessors/0/type", json!("VEC2"), "expected Vec3"),
        ("bad_ref", "/meshes/0/primitives/0/attributes/POSITION", json!(9), "invalid document"),
        ("cycle", "/nodes/0/children", json!([0]), "cycle"),
        (
            "draco",
            "/extensionsRequired",
            json!(["KHR_draco_mesh_compression"]),
            "KHR_draco_mesh_compression",
        ),
        ("bad_uri", "/buffers/0/uri", json!("%FF.bin"), "percent-encoding"),
        ("http", "/buffers/0/uri", json!("https://example.com/a.bin"), "unsupported URI scheme"),
        (
            "bad_base64",
            "/buffers/0/uri",
            json!("data:application/octet-stream;base64,@@@"),
            "data URI",
        ),
    ];
    for (name, pointer, value, needle) in cases {
        let doc = base(&|d| *member(d, pointer) = value.clone());
        let p = write(dir.path(), &format!("{name}.gltf"), doc);
        load_err(&p, &opts(), &[needle]);
    }
    // Required extensions that do not change geometry only warn.
    let p = write(
        dir.path(),
        "unlit.gltf",
        base(&|d| d["extensionsRequired"] = json!(["KHR_texture_basisu"])),
    );
    let m = load(&p);
    assert!(m.warnings.iter().any(|w| w.contains("KHR_texture_basisu")), "{:?}", m.warnings);
    // POSITION min/max are required by the spec but not needed here.
    let p = write(
        dir.path(),
        "nominmax.gltf",
        base(&|d| {
            let acc = d["accessors"][0].as_object_mut().unwrap();
            acc.remove("min");
            acc.remove("max");
        }),
    );
    assert_eq!(load(&p).mesh.num_triangles(), 1);
    // No default scene: all scenes' roots are used.
    let p = write(
        dir.path(),
        "noscene.gltf",
        base(&|d| drop(d.as_object_mut().unwrap().remove("scene"))),
    );
    assert_eq!(load(&p).mesh.num_triangles(), 1);
}

#[test]
fn gltf_triangle_limit_is_checked_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let (a, n) = Asset::unit_triangle();
    let p = a.write_gltf(dir.path(), "limit", &[n, n]);
    let low = LoadOptions { max_triangles: 1, ..opts() };
    // The node is listed twice in the scene but is one instance.
    assert_eq!(load_mesh(&p, &low).unwrap().mesh.num_triangles(), 1);
    let mut b = Asset::default();
    let pos = b.positions(&UNIT_TRI);
    let n0 = b.mesh(pos, None, 4, json!({}));
    let n1 = b.mesh(pos, None, 4, json!({}));
    let p = b.write_gltf(dir.path(), "limit2", &[n0, n1]);
    load_err(&p, &low, &["2 triangles exceed the limit of 1"]);
}

// ---------------------------------------------------------------- layouts

fn touch_obj(path: &Path) {
    write(
        path.parent().unwrap(),
        path.file_name().unwrap().to_str().unwrap(),
        format!("{TRI}f 1 2 3\n"),
    );
}

#[test]
fn layout_shapenet_v1() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for (synset, model) in
        [("03797390", "m2"), ("03797390", "m1"), ("02876657", "b1"), ("04379243", "table")]
    {
        touch_obj(&root.join(synset).join(model).join("model.obj"));
    }
    std::fs::create_dir_all(root.join("03797390/no_mesh")).unwrap();
    assert_eq!(detect_layout(root), Some(Layout::ShapeNetV1));
    let found = discover(root, &Layout::ShapeNetV1).unwrap();
    assert_eq!(
        ids(&found),
        vec![(Category::Bottle, "b1"), (Category::Mug, "m1"), (Category::Mug, "m2")]
    );
    assert_eq!(found[1].path, root.join("03797390/m1/model.obj"));
    assert!(matches!(discover(root, &Layout::ShapeNetV2), Err(LayoutError::NoModels { .. })));
}

#[test]
fn layout_nocs_obj_models() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for split in ["train", "val"] {
        for model in ["a", "b"] {
            touch_obj(
                &root
                    .join("obj_models")
                    .join(split)
                    .join("02880940")
                    .join(format!("{split}_{model}"))
                    .join("model.obj"),
            );
        }
    }
    assert_eq!(detect_layout(root), Some(Layout::Nocs { split: "train".into() }));
    let train = discover(root, &Layout::Nocs { split: "train".into() }).unwrap();
    assert_eq!(
        train.iter().map(|e| e.model_id.as_str()).collect::<Vec<_>>(),
        ["train_a", "train_b"]
    );
    assert!(train.iter().all(|e| e.category == Category::Bowl));
    // The obj_models folder itself as the root.
    let inner = root.join("obj_models");
    assert_eq!(detect_layout(&inner), Some(Layout::Nocs { split: "train".into() }));
    let val = discover(&inner, &Layout::Nocs { split: "val".into() }).unwrap();
    assert_eq!(val.iter().map(|e| e.model_id.as_str()).collect::<Vec<_>>(), ["val_a", "val_b"]);
    let e = discover(root, &Layout::Nocs { split: "test".into() }).unwrap_err();
    assert!(
        e.to_string().contains(&root.display().to_string())
            && e.to_string().contains("obj_models/test"),
        "{e}"
    );
}

#[test]
fn layout_plain_directory() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    touch_obj(&root.join("zeta.obj"));
    std::fs::copy(fixture(LAPTOP), root.join("alpha.GLB")).unwrap();
    touch_obj(&root.join("mug_a/textured.obj"));
    touch_obj(&root.join("mug_a/other.obj"));
    write(root, "mug_a/textured.mtl", "");
    write(root, "notes.txt", "not a mesh");
    write(root, ".hidden.obj", "");
    touch_obj(&root.join("deep/models/model.obj")); // two levels down: ignored
    let layout = Layout::Dir { category: Category::Mug };
    let found = discover(root, &layout).unwrap();
    let got: Vec<(&str, PathBuf)> =
        found.iter().map(|e| (e.model_id.as_str(), e.path.clone())).collect();
    assert_eq!(
        got,
        vec![
            ("alpha", root.join("alpha.GLB")),
            ("mug_a", root.join("mug_a/textured.obj")),
            ("zeta", root.join("zeta.obj"))
        ]
    );
    assert!(found.iter().all(|e| e.category == Category::Mug));
    assert_eq!(detect_layout(root), None, "a plain directory needs an explicit category");
}

#[test]
fn layout_errors_name_the_root() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere");
    let e = discover(&missing, &Layout::ShapeNetV2).unwrap_err();
    assert!(
        matches!(e, LayoutError::RootNotFound { .. }) && e.to_string().contains("nowhere"),
        "{e}"
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    for layout in [
        Layout::ShapeNetV2,
        Layout::ShapeNetV1,
        Layout::Nocs { split: "train".into() },
        Layout::Dir { category: Category::Can },
    ] {
        let e = discover(&empty, &layout).unwrap_err();
        assert!(matches!(e, LayoutError::NoModels { .. }), "{e:?}");
        assert!(
            e.to_string().contains(&empty.display().to_string())
                && e.to_string().contains("no models"),
            "{e}"
        );
    }
    let file = write(dir.path(), "file.txt", "x");
    assert!(matches!(discover(&file, &Layout::ShapeNetV1), Err(LayoutError::NotADirectory { .. })));
    assert_eq!(detect_layout(&missing), None);
}

// ---------------------------------------------------------------- lists

fn entries(category: Category, ids: impl IntoIterator<Item = String>) -> Vec<ModelEntry> {
    ids.into_iter()
        .map(|model_id| ModelEntry {
            category,
            path: PathBuf::from(format!("{model_id}.obj")),
            model_id,
        })
        .collect()
}

#[test]
fn split_is_deterministic_sorted_and_near_the_fraction() {
    let mut e = entries(Category::Mug, (0..400).rev().map(|i| format!("mug{i:04}")));
    e.extend(entries(Category::Can, (0..10).map(|i| format!("can{i}"))));
    let a = split_models(&e, 0.2, 7);
    e.reverse();
    let b = split_models(&e, 0.2, 7);
    assert_eq!(a, b, "input order does not matter");
    assert_eq!(
        a.keys().copied().collect::<Vec<_>>(),
        vec![
            (Category::Can, Split::Train),
            (Category::Can, Split::Val),
            (Category::Mug, Split::Train),
            (Category::Mug, Split::Val)
        ]
    );
    let val = a[&(Category::Mug, Split::Val)].len();
    assert!((50..=110).contains(&val), "{val} of 400 in val at fraction 0.2");
    assert_eq!(val + a[&(Category::Mug, Split::Train)].len(), 400);
    for ids in a.values() {
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "sorted and unique");
    }
    assert_ne!(split_models(&e, 0.2, 8), a, "the seed matters");
}

#[test]
fn adding_a_model_moves_no_other_model() {
    let ids: Vec<String> = (0..100).map(|i| format!("model_{i}")).collect();
    let before = split_models(&entries(Category::Bottle, ids.clone()), 0.25, 42);
    for extra in ["new_a", "new_b", "zzz", "000"] {
        let mut more = ids.clone();
        more.push(extra.into());
        let after = split_models(&entries(Category::Bottle, more), 0.25, 42);
        for split in Split::ALL {
            let old = &before[&(Category::Bottle, split)];
            let new: Vec<&String> =
                after[&(Category::Bottle, split)].iter().filter(|id| *id != extra).collect();
            assert_eq!(
                old.iter().collect::<Vec<_>>(),
                new,
                "adding {extra} moved models in {split}"
            );
        }
    }
}

#[test]
fn small_categories_keep_usable_splits() {
    let one = split_models(&entries(Category::Laptop, ["only".to_string()]), 0.9, 1);
    assert_eq!(one[&(Category::Laptop, Split::Train)], ["only"]);
    assert!(one[&(Category::Laptop, Split::Val)].is_empty());
    let two = split_models(&entries(Category::Laptop, ["a".to_string(), "b".to_string()]), 1e-9, 1);
    assert_eq!(two[&(Category::Laptop, Split::Val)].len(), 1);
    assert_eq!(two[&(Category::Laptop, Split::Train)].len(), 1);
    let none = split_models(&entries(Category::Laptop, ["a".to_string(), "b".to_string()]), 0.0, 1);
    assert!(none[&(Category::Laptop, Split::Val)].is_empty());
}

#[test]
fn lists_round_trip_through_files() {
    let dir = tempfile::tempdir().unwrap();
    let lists_dir = dir.path().join("shapenet_lists");
    let mut lists = BTreeMap::new();
    lists.insert(
        (Category::Mug, Split::Train),
        vec!["b".to_string(), "a".to_string(), "c".to_string()],
    );
    lists.insert((Category::Mug, Split::Val), vec![]);
    write_lists(&lists_dir, &lists).unwrap();
    let text = std::fs::read_to_string(lists_dir.join("mug_train.txt")).unwrap();
    assert_eq!(text, "a\nb\nc\n");
    assert_eq!(
        std::fs::read_to_string(list_path(&lists_dir, Category::Mug, Split::Val)).unwrap(),
        ""
    );
    assert_eq!(read_list(&lists_dir, Category::Mug, Split::Train).unwrap(), ["a", "b", "c"]);
    assert!(read_list(&lists_dir, Category::Mug, Split::Val).unwrap().is_empty());
    // Overwrite in place; no temporary files are left behind.
    lists.insert((Category::Mug, Split::Train), vec!["z".to_string()]);
    write_lists(&lists_dir, &lists).unwrap();
    assert_eq!(read_list(&lists_dir, Category::Mug, Split::Train).unwrap(), ["z"]);
    let names: Vec<String> = std::fs::read_dir(&lists_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    // A real split survives the round trip.
    let split = split_models(&entries(Category::Can, (0..30).map(|i| format!("can{i}"))), 0.3, 3);
    write_lists(&lists_dir, &split).unwrap();
    for (&(c, s), ids) in &split {
        assert_eq!(&read_list(&lists_dir, c, s).unwrap(), ids);
    }
    // Comments, blank lines and CRLF are tolerated.
    write(&lists_dir, "bowl_val.txt", "# header\r\nx1\r\n\r\n  x2  \n");
    assert_eq!(read_list(&lists_dir, Category::Bowl, Split::Val).unwrap(), ["x1", "x2"]);
}

#[test]
fn list_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let e = read_list(dir.path(), Category::Camera, Split::Val).unwrap_err();
    assert!(matches!(e, LayoutError::ListNotFound { .. }));
    assert!(e.to_string().contains("camera_val.txt") && e.to_string().contains("not found"), "{e}");
    write(dir.path(), "camera_train.txt", "ok\ntwo ids\n");
    let e = read_list(dir.path(), Category::Camera, Split::Train).unwrap_err();
    assert!(e.to_string().contains("camera_train.txt") && e.to_string().contains("line 2"), "{e}");
    assert_eq!("val".parse::<Split>().unwrap(), Split::Val);
    assert_eq!(Split::Train.name(), "train");
}

/// External files named inside a model are read only as regular files inside the model's
/// folder (#12: `/dev/zero` or a FIFO hung with unbounded memory, `/etc/passwd` was read).
#[test]
fn external_files_stay_inside_the_model_folder() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model");
    std::fs::create_dir_all(&model).unwrap();
    let (a, n) = Asset::unit_triangle();
    assert!(std::process::Command::new("mkfifo")
        .arg(model.join("fifo.bin"))
        .status()
        .unwrap()
        .success());
    let cases = [
        ("dev_zero", "/dev/zero", "absolute path"),
        ("dev_zero_up", "../../../../dev/zero", "'..'"),
        ("passwd", "/etc/passwd", "absolute path"),
        ("file_uri", "file:///etc/passwd", "absolute file URI"),
        ("up", "../other/buffer.bin", "'..'"),
        ("fifo", "fifo.bin", "a FIFO, expected a regular file"),
    ];
    for (name, uri, needle) in cases {
        let doc = a.document(Some(uri.to_string()), &[n]);
        let p = write(&model, &format!("{name}.gltf"), serde_json::to_vec(&doc).unwrap());
        let start = std::time::Instant::now();
        load_err(&p, &opts(), &["buffer 0", needle]);
        assert!(start.elapsed().as_secs_f64() < 5.0, "{name}: blocked");
    }
    // A buffer file longer than its byteLength is read up to byteLength only.
    let mut long = a.bin.clone();
    long.extend(std::iter::repeat_n(0u8, 1 << 20));
    write(&model, "long.bin", &long);
    let doc = a.document(Some("long.bin".into()), &[n]);
    let p = write(&model, "long.gltf", serde_json::to_vec(&doc).unwrap());
    assert_eq!(load(&p).mesh.num_triangles(), 1);
    // A material library outside the folder is not read; the mesh loads with a warning.
    let obj = write(&model, "shadow.obj", format!("mtllib /etc/shadow\n{TRI}f 1 2 3\n"));
    let m = load(&obj);
    assert!(
        m.warnings.iter().any(|w| w.contains("not read") && w.contains("absolute path")),
        "{:?}",
        m.warnings
    );
    let obj = write(&model, "up.obj", format!("mtllib ../../x.mtl\n{TRI}f 1 2 3\n"));
    assert!(load(&obj).warnings.iter().any(|w| w.contains("'..'")));
}
