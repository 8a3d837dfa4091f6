//! The ground truth of built samples against independent geometry, on
//! procedural meshes that are exactly symmetric (SARNET_SPEC.md §2.3):
//!
//! - every SC point (and every observed point) lies on the mesh surface
//!   within 1 mm in metric units;
//! - the template rotated by the stored R equals the template mapped by
//!   the GT pose (after the same normalization);
//! - OC and OS rebuild the GT box, and the box holds the observed points;
//! - observed points go back through GL → OpenCV to pixel centres;
//! - mug handle visibility from the handle side vs the opposite side;
//! - the thread count does not change a byte; noise keeps the invariants.

mod dataset_common;
mod render_common;

use dataset_common::{
    closest_on_triangle, procedural_seed, run, samples, small_build, tree, v3, SurfaceIndex,
};
use nalgebra::{Matrix3, Vector3};
use render_common::{render_one, renderer};
use sarnet_renderer::bbox::box_corners;
use sarnet_renderer::dataset::check;
use sarnet_renderer::dataset::config::DatasetConfig;
use sarnet_renderer::dataset::extract::{handle_visible, InstanceSpec};
use sarnet_renderer::dataset::format::manifest::read_manifest;
use sarnet_renderer::dataset::format::shard::SidecarLine;
use sarnet_renderer::dataset::format::template::read_template;
use sarnet_renderer::dataset::format::Sample;
use sarnet_renderer::dataset::template_sampling::{
    farthest_point_sampling, normalize_cloud, sample_surface,
};
use sarnet_renderer::dataset::NoiseKind;
use sarnet_renderer::frames::flip;
use sarnet_renderer::scene::model_matrix;
use sarnet_renderer::{procedural, Category, Intrinsics};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One small build shared by the tests of this file (built once).
fn shared() -> &'static (PathBuf, Vec<(Sample, SidecarLine)>) {
    static DATA: OnceLock<(PathBuf, Vec<(Sample, SidecarLine)>)> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dataset_targets_shared");
        let _ = std::fs::remove_dir_all(&dir);
        run(&small_build(&dir, 12, 11));
        let s = samples(&dir);
        let cats: std::collections::BTreeSet<u8> = s.iter().map(|(x, _)| x.category).collect();
        assert_eq!(cats.len(), 6, "the shared build should show every category: {cats:?}");
        (dir, s)
    })
}

fn rotation(s: &Sample) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| f64::from(s.rotation[i][j]))
}

fn pose(s: &Sample) -> (Matrix3<f64>, Vector3<f64>) {
    (
        Matrix3::from_fn(|i, j| f64::from(s.pose_cv[i][j])),
        Vector3::new(
            f64::from(s.pose_cv[0][3]),
            f64::from(s.pose_cv[1][3]),
            f64::from(s.pose_cv[2][3]),
        ),
    )
}

#[test]
fn sc_points_lie_on_the_mesh_surface() {
    let (_, data) = shared();
    let mut meshes: HashMap<String, SurfaceIndex> = HashMap::new();
    let (mut worst_sc, mut worst_obs) = (0.0f64, 0.0f64);
    for (s, line) in data {
        let index = meshes.entry(line.mesh.clone()).or_insert_with(|| {
            SurfaceIndex::new(
                &procedural::generate(line.category, procedural_seed(&line.mesh)).mesh,
                0.01,
            )
        });
        let r = rotation(s);
        let (oc, radius, scale) = (v3(s.center), f64::from(s.radius), f64::from(s.nocs_scale));
        // Frame P to the normalized object frame: Rᵀ(x − OC)·s/scale.
        let to_object = |x: [f32; 3]| r.transpose() * (v3(x) - oc) * (radius / scale);
        // D really moves the points (SC is not the observed cloud again).
        let n = s.num_valid as usize;
        let moved =
            (0..n).map(|i| (v3(s.sym_points[i]) - v3(s.points[i])).norm()).sum::<f64>() / n as f64;
        assert!(moved > 0.05, "{}: SC is only {moved} from the observed points", line.model_id);
        for i in (0..n).step_by(3) {
            let d_sc = index.distance(to_object(s.sym_points[i])) * scale;
            let d_obs = index.distance(to_object(s.points[i])) * scale;
            assert!(
                d_sc < 1e-3,
                "{}: SC point {i} is {:.3} mm off the surface",
                line.model_id,
                d_sc * 1e3
            );
            worst_sc = worst_sc.max(d_sc);
            worst_obs = worst_obs.max(d_obs);
        }
    }
    // Observed points are exact ray hits; SC points inherit that accuracy.
    assert!(worst_obs < 2e-5, "observed point {:.4} mm off the surface", worst_obs * 1e3);
    assert!(worst_sc < 2e-5, "SC point {:.4} mm off the surface", worst_sc * 1e3);
    eprintln!("worst distance to the surface: observed {:.2e} m, SC {:.2e} m", worst_obs, worst_sc);
}

#[test]
fn rotated_template_equals_the_template_under_the_gt_pose() {
    let (dir, data) = shared();
    let manifest = read_manifest(dir).unwrap();
    let cfg = &manifest.build.config.templates;
    for cat in Category::ALL {
        let entry = &manifest.build.templates[&cat];
        assert_eq!(entry.from, format!("procedural:{cat}:0"));
        let k_file = read_template(&dir.join(&entry.file), 36).unwrap();
        // The same FPS points, independently, in the NOCS frame (not normalized).
        let mesh = procedural::generate(cat, 0).mesh;
        let cloud = sample_surface(&mesh, cfg.surface_samples, cfg.sampling_seed, cat);
        let fps: Vec<Vector3<f64>> = farthest_point_sampling(&cloud, 36)
            .into_iter()
            .map(|i| Vector3::from(cloud[i]))
            .collect();
        for (s, _) in data.iter().filter(|(s, _)| usize::from(s.category) == cat.index()) {
            let (r_cv, t_cv) = pose(s);
            let scale = f64::from(s.nocs_scale);
            let posed: Vec<[f64; 3]> =
                fps.iter().map(|k| (flip() * (r_cv * (k * scale) + t_cv)).into()).collect();
            let want = normalize_cloud(&posed);
            let r = rotation(s);
            for (k, w) in k_file.iter().zip(&want) {
                let got = r * v3(*k);
                assert!(
                    (got - Vector3::from(*w)).norm() < 2e-5,
                    "{cat}: R·K {got:?} vs posed template {w:?}"
                );
            }
        }
    }
}

#[test]
fn center_and_size_rebuild_the_gt_box() {
    let (_, data) = shared();
    for (s, line) in data {
        let r = rotation(s);
        let (oc, os, c, radius) = (v3(s.center), v3(s.size), v3(s.centroid), f64::from(s.radius));
        let (r_cv, t_cv) = pose(s);
        let gt = box_corners(&(v3(s.extents) * f64::from(s.nocs_scale)));
        for (k, corner) in box_corners(&os).iter().enumerate() {
            // From the targets: frame P → GL metres → OpenCV.
            let rebuilt = flip() * (c + (oc + r * corner) * radius);
            let truth = r_cv * gt[k] + t_cv;
            assert!(
                (rebuilt - truth).norm() < 1e-5,
                "{}: corner {k} {rebuilt:?} vs {truth:?}",
                line.model_id
            );
        }
        // The observed points lie inside the box (on the object's surface).
        for p in &s.points[..s.num_valid as usize] {
            let o = r.transpose() * (v3(*p) - oc);
            assert!(
                (0..3).all(|a| o[a].abs() <= 0.5 * os[a] + 1e-4),
                "{}: point {o:?} outside ±{os:?}/2",
                line.model_id
            );
        }
    }
}

#[test]
fn observed_points_go_back_to_pixel_centres_through_gl_and_opencv() {
    let (_, data) = shared();
    let k = DatasetConfig::builtin().intrinsics();
    for (s, _) in data {
        let (c, radius) = (v3(s.centroid), f64::from(s.radius));
        for p in &s.points {
            let q_cv = flip() * (c + v3(*p) * radius);
            let uv = k.project([q_cv.x, q_cv.y, q_cv.z]).expect("in front of the camera");
            for x in uv {
                assert!((x - x.round()).abs() < 2e-3, "pixel coordinate {x} is not a pixel centre");
            }
            let (u, v) = (uv[0].round(), uv[1].round());
            assert!(
                (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v),
                "pixel ({u}, {v}) outside the image"
            );
        }
    }
}

/// Object-to-camera rotation that turns the mug's +x (its handle) along
/// the given camera direction, its +y up (camera −y).
fn facing(handle_dir: Vector3<f64>) -> Matrix3<f64> {
    let x = handle_dir.normalize();
    let y = Vector3::new(0.0, -1.0, 0.0);
    Matrix3::from_columns(&[x, y, x.cross(&y)])
}

#[test]
fn mug_handle_is_visible_from_its_side_and_hidden_from_the_opposite_side() {
    let mut renderer = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    let margin = DatasetConfig::builtin().instance.handle_margin;
    for seed in 0..4 {
        let mug = procedural::generate(Category::Mug, seed).mesh;
        let e = mug.aabb().unwrap().extents().map(f64::from);
        let gpu = renderer.upload(&mug);
        let t = Vector3::new(0.0, 0.0, 0.5);
        // Toward the camera (−z), away (+z), sideways (+x in the image).
        for (dir, expected) in [
            (Vector3::new(0.0, 0.0, -1.0), true),
            (Vector3::new(0.0, 0.0, 1.0), false),
            (Vector3::new(1.0, 0.0, 0.0), true),
        ] {
            let rot = facing(dir);
            assert!((rot.determinant() - 1.0).abs() < 1e-12);
            let rows = [
                [rot[(0, 0)], rot[(0, 1)], rot[(0, 2)]],
                [rot[(1, 0)], rot[(1, 1)], rot[(1, 2)]],
                [rot[(2, 0)], rot[(2, 1)], rot[(2, 2)]],
            ];
            let model = model_matrix(&rows, 0.15, &[t.x, t.y, t.z]);
            let frame = render_one(&mut renderer, k, &gpu, model, 1, false);
            let pixels: Vec<u32> =
                (0..frame.mask.len() as u32).filter(|&i| frame.mask[i as usize] == 1).collect();
            assert!(pixels.len() > 1000, "mug {seed} barely visible");
            let spec = InstanceSpec {
                instance_id: 1,
                category: Category::Mug,
                nocs_scale: 0.15,
                extents: e,
                rot_cv: rot,
                t_cv: t,
            };
            assert_eq!(
                handle_visible(&frame, &k, &spec, &pixels, margin),
                expected,
                "mug {seed}, handle toward {dir:?}"
            );
        }
    }
}

#[test]
fn thread_count_does_not_change_a_byte() {
    let root = tempfile::tempdir().unwrap();
    let mut trees = Vec::new();
    for threads in [1, 3] {
        let dir = root.path().join(format!("t{threads}"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&small_build(&dir, 6, 4)));
        trees.push(tree(&dir));
    }
    assert!(trees[0].keys().any(|k| k.ends_with(".safetensors")));
    assert_eq!(trees[0].keys().collect::<Vec<_>>(), trees[1].keys().collect::<Vec<_>>());
    for (name, bytes) in &trees[0] {
        assert!(bytes == &trees[1][name], "{name} differs between 1 and 3 threads");
    }
}

#[test]
fn kinect_noise_quantizes_depth_and_keeps_every_invariant() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("noisy");
    let mut o = small_build(&dir, 4, 2);
    o.noise = NoiseKind::Kinect;
    run(&o);
    let report = check(&dir).unwrap();
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    assert!(report.samples > 0);
    for (s, _) in samples(&dir) {
        let (c, radius) = (v3(s.centroid), f64::from(s.radius));
        for p in &s.points {
            let z_mm = -(c + v3(*p) * radius).z * 1000.0;
            assert!((z_mm - z_mm.round()).abs() < 0.02, "depth {z_mm} mm not on the 1 mm grid");
        }
    }
}

#[test]
fn closest_point_on_triangle_covers_every_region() {
    let (a, b, c) =
        (Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0));
    let cases = [
        (Vector3::new(0.2, 0.2, 0.5), Vector3::new(0.2, 0.2, 0.0)),
        (Vector3::new(-1.0, -1.0, 0.0), a),
        (Vector3::new(2.0, -0.1, 0.0), b),
        (Vector3::new(-0.1, 3.0, 1.0), c),
        (Vector3::new(0.5, -1.0, 0.0), Vector3::new(0.5, 0.0, 0.0)),
        (Vector3::new(-1.0, 0.5, 0.0), Vector3::new(0.0, 0.5, 0.0)),
        (Vector3::new(1.0, 1.0, 0.0), Vector3::new(0.5, 0.5, 0.0)),
    ];
    for (p, want) in cases {
        assert!((closest_on_triangle(p, a, b, c) - want).norm() < 1e-12, "{p:?}");
    }
}
