//! The simplification bound on rendered depth: every fixture mesh and the heavy
//! (Loop-subdivided) meshes rendered with and without error-bounded simplification
//! at the nearest camera distance and the largest NOCS scale the built-in config
//! allows, compared as `crosscheck` compares (pixels inside both masks after a
//! one-pixel erosion): p99 of |Δdepth| at most twice the bound, mask IoU at least
//! 0.999. A control whose surface is ten times the bound off must miss them.
//!
//! Fixtures live outside the repository in `shared/fixtures/meshes/`.

mod mesh_fixtures;
mod render_common;

use mesh_fixtures::fixture;
use rand::SeedableRng;
use render_common::{render_one, renderer};
use sarnet_renderer::bench::random_rotation;
use sarnet_renderer::bench_meshes::{heavy_mesh, FIXTURE_MESHES, HEAVY_FIXTURES};
use sarnet_renderer::crosscheck::{compare, DepthMap, DepthReport, Thresholds};
use sarnet_renderer::dataset::DatasetConfig;
use sarnet_renderer::gpu::DepthRenderer;
use sarnet_renderer::mesh::load::{load_normalized, LoadOptions};
use sarnet_renderer::mesh::simplify::{simplify, SimplifyConfig};
use sarnet_renderer::mesh::TriMesh;
use sarnet_renderer::scene::model_matrix;
use sarnet_renderer::Intrinsics;

const BOUND_MM: f64 = 0.05;
const POSES: usize = 6;

/// Worst p99 |Δdepth| (mm) and worst mask IoU of `a` against `b` over seeded poses at
/// `distance` metres, the object `scale` metres across.
fn worst(r: &mut DepthRenderer, a: &TriMesh, b: &TriMesh, scale: f64, distance: f64) -> (f64, f64) {
    let k = Intrinsics::preset("camera").unwrap();
    let (ga, gb) = (r.upload(a), r.upload(b));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let limits = Thresholds { min_iou: 0.999, max_median_mm: BOUND_MM, max_p99_mm: 2.0 * BOUND_MM };
    let (mut p99, mut iou) = (0.0f64, 1.0f64);
    for _ in 0..POSES {
        let model = model_matrix(&random_rotation(&mut rng, 3.0), scale, &[0.0, 0.0, distance]);
        let map = |f: sarnet_renderer::frame::Frame| DepthMap {
            width: f.width,
            height: f.height,
            depth: f.depth,
            mask: Some(f.mask),
        };
        let fa = map(render_one(r, k, &ga, model, 1, false));
        let fb = map(render_one(r, k, &gb, model, 1, false));
        let report: DepthReport = compare(&fa, &fb, limits).unwrap().report;
        assert!(report.compared_pixels > 1000, "{} pixels compared", report.compared_pixels);
        p99 = p99.max(report.abs_diff_mm.unwrap().p99);
        iou = iou.min(report.mask_iou);
    }
    (p99, iou)
}

#[test]
fn simplified_meshes_render_within_the_bound() {
    let config = DatasetConfig::builtin();
    let nearest = config.scene.distance_m[0];
    let mut r = renderer();
    let mut rows = Vec::new();
    let mut check = |name: String, original: TriMesh, category, every_mesh: bool| {
        let cfg = SimplifyConfig {
            error_mm: BOUND_MM,
            above_triangles: if every_mesh { 0 } else { 60_000 },
        };
        let s = config.simplify_for(category).unwrap();
        let mut simplified = original.clone();
        let report = simplify(&mut simplified, &cfg.for_scale(s.scale_m).unwrap());
        let report = report.unwrap_or_else(|| panic!("{name}: not simplified"));
        let (p99, iou) = worst(&mut r, &original, &simplified, s.scale_m, nearest);
        eprintln!(
            "{name}: {} -> {} triangles, p99 |Δdepth| {p99:.4} mm, IoU {iou:.5}",
            report.triangles_before, report.triangles_after
        );
        rows.push((name, report, p99, iou));
    };
    for (rel, category, up_axis) in FIXTURE_MESHES {
        let path = fixture(rel);
        let opts = LoadOptions { up_axis, ..Default::default() };
        let mesh = load_normalized(&path, &opts).unwrap_or_else(|e| panic!("{e}")).mesh;
        // Light meshes are under the budget, so the bound is checked with none.
        check(rel.to_string(), mesh, category, true);
    }
    for i in HEAVY_FIXTURES {
        let (rel, category, up_axis) = FIXTURE_MESHES[i];
        let heavy = heavy_mesh(&fixture(rel), up_axis).unwrap();
        assert!(heavy.num_triangles() >= 100_000);
        check(format!("heavy {rel}"), heavy, category, false);
    }
    for (name, report, p99, iou) in &rows {
        assert!(*p99 <= 2.0 * BOUND_MM, "{name}: p99 {p99} mm over twice the bound");
        assert!(*iou >= 0.999, "{name}: mask IoU {iou}");
        assert!(report.triangles_after <= report.triangles_before, "{name}");
        // The ShapeNet meshes store every face once per side: the second of each pair goes.
        // The others have a few (the YCB mug three pairs, 48 once subdivided).
        let dropped = report.twin_faces_dropped;
        match name.contains("ShapeNetCore") {
            true => assert_eq!(2 * dropped, report.triangles_before, "{name}"),
            false => assert!(100 * dropped < report.triangles_before, "{name}: {report:?}"),
        }
        if name.starts_with("heavy") {
            // The heavy meshes lose at least a fifth of their faces (else the test shows nothing).
            assert!(report.triangles_after * 5 < report.triangles_before * 4, "{name}: {report:?}");
        }
    }
}

/// The check can fail: the heavy mug grown by 0.5 % about its centre (a surface up to
/// about 0.5 mm off, ten times the bound) misses the limits; and loading through
/// `LoadOptions::simplify` keeps the original normalization and vertices.
#[test]
fn a_surface_off_by_more_than_the_bound_misses_the_limits() {
    let config = DatasetConfig::builtin();
    let (rel, category, up_axis) = FIXTURE_MESHES[HEAVY_FIXTURES[0]];
    let heavy = heavy_mesh(&fixture(rel), up_axis).unwrap();
    let scale = config.simplify_for(category).unwrap().scale_m;
    let mut grown = heavy.clone();
    grown.map_positions(|p| p.map(|c| c * 1.005));
    let mut r = renderer();
    let (p99, iou) = worst(&mut r, &heavy, &grown, scale, config.scene.distance_m[0]);
    eprintln!("grown 0.5 %: p99 {p99:.4} mm, IoU {iou:.5}");
    assert!(p99 > 2.0 * BOUND_MM, "p99 {p99}, IoU {iou}");

    // Loading with simplification: the same NOCS normalization as the original.
    let path = fixture(rel);
    let plain = load_normalized(&path, &LoadOptions { up_axis, ..Default::default() }).unwrap();
    let every = SimplifyConfig { error_mm: BOUND_MM, above_triangles: 0 }.for_scale(scale);
    let opts = LoadOptions { up_axis, simplify: every, ..Default::default() };
    let simplified = load_normalized(&path, &opts).unwrap();
    assert_eq!(simplified.info, plain.info);
    let report = simplified.simplified.unwrap();
    assert_eq!(report.triangles_before, plain.mesh.num_triangles());
    assert!(simplified.mesh.num_triangles() < plain.mesh.num_triangles());
    assert_eq!(simplified.mesh.positions, plain.mesh.positions);
}
