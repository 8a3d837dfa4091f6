//! Batched rendering: frames come back in order, equal to one-by-one
//! renders, across tiles and passes; a failing sink leaves the renderer
//! usable.

mod render_common;

use render_common::{render_one, renderer};
use sarnet_renderer::gpu::{DrawItem, FrameRequest, Outputs, RenderError};
use sarnet_renderer::scene::model_matrix;
use sarnet_renderer::{procedural, Category, Intrinsics};

const I: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

#[test]
fn batches_match_single_renders_in_order_and_survive_sink_errors() {
    let mut r = renderer();
    let k = Intrinsics { width: 160, height: 120, fx: 150.0, fy: 150.0, cx: 79.5, cy: 59.5 };
    let mug = r.upload(&procedural::generate(Category::Mug, 2).mesh);
    // 40 frames: more than one pass of tiles. The mug moves right frame by frame.
    let requests: Vec<FrameRequest> = (0..40)
        .map(|i| FrameRequest {
            intrinsics: k,
            items: vec![DrawItem {
                mesh: &mug,
                model: model_matrix(&I, 0.15, &[-0.2 + 0.01 * f64::from(i), 0.0, 0.6]),
                mask_id: 1,
                nocs: true,
            }],
            shading: None,
        })
        .collect();
    let mut frames = Vec::new();
    let stats = r
        .render_batch(&requests, Outputs { nocs: true, color: false }, |i, f| {
            frames.push((i, f));
            Ok::<(), RenderError>(())
        })
        .unwrap();
    assert!(stats.batches >= 2, "{stats:?}");
    assert_eq!(frames.iter().map(|(i, _)| *i).collect::<Vec<_>>(), (0..40).collect::<Vec<_>>());
    // Mask centroids move right monotonically.
    let cx: Vec<f64> = frames
        .iter()
        .map(|(_, f)| {
            let (mut s, mut n) = (0.0, 0.0);
            for (p, m) in f.mask.iter().enumerate() {
                if *m == 1 {
                    s += (p % 160) as f64;
                    n += 1.0;
                }
            }
            s / n
        })
        .collect();
    assert!(cx.windows(2).all(|w| w[1] > w[0]), "{cx:?}");
    for i in [0usize, 17, 39] {
        // The same frame index gives the same tile, so the same bits.
        let mut single = None;
        r.render_indexed(
            i as u64,
            &requests[i..=i],
            Outputs { nocs: true, color: false },
            |_, f| {
                single = Some(f);
                Ok::<(), RenderError>(())
            },
        )
        .unwrap();
        assert!(
            single.unwrap() == frames[i].1,
            "frame {i} differs between batch and single render"
        );
        // In another tile it may differ only in the last bits.
        let tile0 = r.render(&requests[i], Outputs { nocs: true, color: false }).unwrap();
        let (a, b) = (&tile0, &frames[i].1);
        let flips = a.mask.iter().zip(&b.mask).filter(|(x, y)| x != y).count();
        let object = a.count_mask(1);
        assert!(
            flips * 200 <= object,
            "frame {i}: {flips} of {object} mask pixels differ between tiles"
        );
        let worst = a
            .depth
            .iter()
            .zip(&b.depth)
            .filter(|(x, y)| **x > 0.0 && **y > 0.0)
            .map(|(x, y)| (x - y).abs())
            .fold(0f32, f32::max);
        assert!(worst < 1e-5, "frame {i}: depth differs by {worst} m between tiles");
    }
    // A sink that fails stops the batch with its error ...
    let err =
        r.render_batch(
            &requests,
            Outputs::default(),
            |i, _| {
                if i == 20 {
                    Err(Stop)
                } else {
                    Ok(())
                }
            },
        );
    assert_eq!(err.unwrap_err(), Stop);
    // ... and the renderer still works afterwards.
    let mut again = Vec::new();
    r.render_indexed(5, &requests[5..7], Outputs { nocs: true, color: false }, |_, f| {
        again.push(f);
        Ok::<(), RenderError>(())
    })
    .unwrap();
    assert!(again[0] == frames[5].1 && again[1] == frames[6].1);
}

#[derive(Debug, PartialEq)]
struct Stop;

impl From<RenderError> for Stop {
    fn from(e: RenderError) -> Self {
        panic!("unexpected render error {e}")
    }
}

#[test]
fn culling_back_faces_of_closed_meshes_changes_nothing_visible() {
    let mut r = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    for c in Category::ALL {
        let mesh = procedural::generate(c, 11).mesh;
        let (open, closed) = (r.upload(&mesh), r.upload_closed(&mesh));
        assert!(closed.closed() && !open.closed());
        // A tilted view from above and one from below.
        for rot in [
            [[1.0, 0.0, 0.0], [0.0, 0.6, -0.8], [0.0, 0.8, 0.6]],
            [[0.0, 0.0, 1.0], [0.8, 0.6, 0.0], [-0.6, 0.8, 0.0]],
        ] {
            let model = model_matrix(&rot, 0.25, &[0.01, -0.02, 0.5]);
            let mut frame = |m| render_one(&mut r, k, m, model, 1, true);
            let (a, b) = (frame(&open), frame(&closed));
            assert_eq!(a.mask, b.mask, "{c}: masks differ");
            let worst =
                a.depth.iter().zip(&b.depth).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
            assert!(worst < 1e-4, "{c}: depth differs by {worst} m with culling");
        }
    }
}

/// Back-face culling of a file mesh found closed and outward facing changes no mask or NOCS
/// pixel and depth only by microns at single silhouette pixels (#15: culling detected, not
/// assumed), from many viewpoints.
#[test]
fn culling_a_detected_closed_mesh_changes_nothing_but_microns_at_silhouettes() {
    use sarnet_renderer::mesh::is_closed_outward;
    use sarnet_renderer::mesh::load::{load_normalized, LoadOptions};
    let root =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/meshes");
    let mut r = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    for rel in ["gltf/tri_evo_bowl/evo_bowl.gltf", "gltf/kenney_laptop/laptop.glb"] {
        let mesh = load_normalized(&root.join(rel), &LoadOptions::default()).unwrap().mesh;
        assert!(is_closed_outward(&mesh), "{rel}");
        let (two_sided, culled) = (r.upload(&mesh), r.upload_closed(&mesh));
        for view in 0..12 {
            let a = view as f64 * 0.55;
            let rot = nalgebra::Rotation3::from_euler_angles(a, 2.0 * a, 0.3 * a);
            let rows: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| rot[(i, j)]));
            let model = model_matrix(&rows, 0.2, &[0.02, -0.01, 0.6]);
            let mut frame = |mesh: &sarnet_renderer::gpu::GpuMesh| {
                let item = DrawItem { mesh, model, mask_id: 1, nocs: true };
                let req = FrameRequest { intrinsics: k, items: vec![item], shading: None };
                r.render(&req, Outputs { nocs: true, color: false }).unwrap()
            };
            let (f2, f1) = (frame(&two_sided), frame(&culled));
            assert!(f1.count_mask(1) > 1000, "{rel} view {view}: object not in view");
            // Masks and NOCS maps agree exactly. Depth may differ at single silhouette pixels
            // where a back face met the front face within float rounding and won the depth
            // test: by microns (seen: at most one pixel, 6 µm).
            assert_eq!(f1.mask, f2.mask, "{rel} view {view}: masks differ");
            assert_eq!(f1.nocs, f2.nocs, "{rel} view {view}: NOCS maps differ");
            let diff: Vec<f32> = f1
                .depth
                .iter()
                .zip(&f2.depth)
                .filter(|(a, b)| a != b)
                .map(|(a, b)| (a - b).abs())
                .collect();
            let worst = diff.iter().copied().fold(0.0f32, f32::max);
            assert!(
                diff.len() <= 2 && worst < 1e-5,
                "{rel} view {view}: {} depth pixels differ, by up to {worst} m",
                diff.len()
            );
        }
    }
}
