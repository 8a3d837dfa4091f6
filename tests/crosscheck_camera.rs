//! The camera mapping and the depth pass of the Blender side, against
//! closed-form answers: `sarnet crosscheck` renders, for three cameras
//! (the off-centre, non-square "real" preset; fy > fx with an off-centre
//! principal point; a centred square one), a tilted plane and in front of
//! it a fronto-parallel rectangle whose edges sit 0.3 pixel from pixel
//! centres. Both renderers must give
//! * exactly the rectangle's pixels in the mask (pixel-centre convention,
//!   row 0 at the top), and
//! * the plane's planar depth z = (n·p) / (n·K⁻¹[u, v, 1]) at every pixel
//!   centre, within the depth change of 0.01 pixel of sample offset; a
//!   radial (Mist-like) pass would be off by centimetres at the corners, a
//!   half-pixel convention error by 100 times the bound.

mod crosscheck_common;

use crosscheck_common::{blender_python, crosscheck, object, read_json, text, write_scene};
use sarnet_renderer::image_io::{read_depth_exr, read_png};
use serde_json::json;
use std::path::{Path, PathBuf};

/// One test camera and the rectangle's pixel span: columns c0+1..=c1 and
/// rows r0+1..=r1 (edges at c0 + 0.3, c1 + 0.7, r0 + 0.3, r1 + 0.7).
struct Case {
    name: &'static str,
    k: [f64; 6], // width, height, fx, fy, cx, cy
    cols: (u32, u32),
    rows: (u32, u32),
}

const CASES: [Case; 3] = [
    Case {
        name: "real",
        k: [640.0, 480.0, 591.0125, 590.16775, 322.525, 244.11084],
        cols: (200, 260),
        rows: (100, 140),
    },
    Case {
        name: "tall_pixels",
        k: [320.0, 240.0, 300.0, 340.0, 150.3, 130.7],
        cols: (40, 90),
        rows: (30, 60),
    },
    Case {
        name: "centred",
        k: [200.0, 150.0, 250.0, 250.0, 99.5, 74.5],
        cols: (120, 170),
        rows: (90, 130),
    },
];

const PLANE_POINT: [f64; 3] = [0.0, 0.0, 1.2];
const PLANE_NORMAL: [f64; 3] = [0.35, -0.25, -1.0];
const RECT_Z: f64 = 0.8;

/// Planar depth of the plane through pixel centre (u, v).
fn plane_depth(k: &[f64; 6], u: f64, v: f64) -> f64 {
    let n = PLANE_NORMAL;
    let c = n[0] * PLANE_POINT[0] + n[1] * PLANE_POINT[1] + n[2] * PLANE_POINT[2];
    c / (n[0] * (u - k[4]) / k[2] + n[1] * (v - k[5]) / k[3] + n[2])
}

/// Writes the rectangle OBJ (a planar quad) and the scene of a case.
fn write_case(dir: &Path, c: &Case) {
    let k = &c.k;
    let x = |u: f64| (u - k[4]) * RECT_Z / k[2];
    let y = |v: f64| (v - k[5]) * RECT_Z / k[3];
    let (x0, x1) = (x(f64::from(c.cols.0) + 0.3), x(f64::from(c.cols.1) + 0.7));
    let (y0, y1) = (y(f64::from(c.rows.0) + 0.3), y(f64::from(c.rows.1) + 0.7));
    // The file's rectangle is offset and of the right size; normalization
    // centres it and nocs_scale (its diagonal) restores the size.
    let obj = format!(
        "v {a} {b} 0\nv {c} {b} 0\nv {c} {d} 0\nv {a} {d} 0\nf 1 2 3 4\n",
        a = 5.0,
        b = 7.0,
        c = 5.0 + (x1 - x0),
        d = 7.0 + (y1 - y0)
    );
    let mesh = dir.join(format!("rect_{}.obj", c.name));
    std::fs::write(&mesh, obj).unwrap();
    let diag = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let rect = object(
        mesh.to_str().unwrap(),
        "laptop",
        "y",
        diag,
        identity,
        [(x0 + x1) / 2.0, (y0 + y1) / 2.0, RECT_Z],
    );
    let camera = json!({"width": k[0] as u32, "height": k[1] as u32, "fx": k[2], "fy": k[3], "cx": k[4], "cy": k[5]});
    let plane = json!({"point": PLANE_POINT, "normal": PLANE_NORMAL, "size": 20.0});
    write_scene(&dir.join(format!("{}.json", c.name)), camera, vec![rect], Some(plane));
}

/// Checks one renderer's output of a case; returns the largest plane depth
/// error in mm and in units of the bound.
fn check(dir: &Path, c: &Case, who: &str) -> (f64, f64) {
    let depth = read_depth_exr(&dir.join("depth.exr"), None).unwrap();
    let mask = read_png(&dir.join("mask.png"), None).unwrap();
    let (w, h) = (c.k[0] as u32, c.k[1] as u32);
    assert_eq!(
        (depth.width, depth.height, mask.width, mask.height),
        (w, h, w, h),
        "{who} {}",
        c.name
    );
    let inside = |u: u32, v: u32| u > c.cols.0 && u <= c.cols.1 && v > c.rows.0 && v <= c.rows.1;
    let (mut worst_mm, mut worst_ratio) = (0.0f64, 0.0f64);
    for v in 0..h {
        for u in 0..w {
            let i = (v * w + u) as usize;
            let (m, d) = (mask.samples[i], f64::from(depth.depth[i]));
            if inside(u, v) {
                assert_eq!(m, 1, "{who} {}: pixel ({u}, {v}) should show the rectangle", c.name);
                assert!(
                    (d - RECT_Z).abs() < 2e-6,
                    "{who} {}: rectangle depth {d} at ({u}, {v})",
                    c.name
                );
                continue;
            }
            assert_eq!(m, 255, "{who} {}: pixel ({u}, {v}) should be background", c.name);
            let (uf, vf) = (f64::from(u), f64::from(v));
            let z = plane_depth(&c.k, uf, vf);
            // Depth change for a 0.01-pixel sample offset in u and v, plus
            // float32 rounding.
            let gu = (plane_depth(&c.k, uf + 0.5, vf) - plane_depth(&c.k, uf - 0.5, vf)).abs();
            let gv = (plane_depth(&c.k, uf, vf + 0.5) - plane_depth(&c.k, uf, vf - 0.5)).abs();
            let bound = 0.01 * (gu + gv) + 2e-6;
            let err = (d - z).abs();
            assert!(
                err <= bound,
                "{who} {}: plane depth {d} at ({u}, {v}), expected {z} (error {:.4} mm > bound {:.4} mm)",
                c.name,
                err * 1e3,
                bound * 1e3
            );
            worst_mm = worst_mm.max(err * 1e3);
            worst_ratio = worst_ratio.max(err / bound);
        }
    }
    (worst_mm, worst_ratio)
}

#[test]
fn blender_camera_and_depth_pass_match_the_pinhole_model() {
    let Some(python) = blender_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scenes: Vec<PathBuf> = CASES
        .iter()
        .map(|c| {
            write_case(dir.path(), c);
            dir.path().join(format!("{}.json", c.name))
        })
        .collect();
    let out = dir.path().join("out");
    let o = crosscheck(&python, &scenes, &out);
    assert!(o.status.success(), "{}", text(&o));
    for c in &CASES {
        let scene_dir = out.join(c.name);
        let (b_mm, b_ratio) = check(&scene_dir.join("blender"), c, "blender");
        let (s_mm, s_ratio) = check(&scene_dir.join("sarnet"), c, "sarnet");
        let cam = &read_json(&scene_dir.join("blender/blender.json"))["blender_camera"];
        eprintln!(
            "{:12} plane |error| max: blender {b_mm:.4} mm ({:.0}% of bound), sarnet {s_mm:.4} mm ({:.0}%); \
             Blender lens {:.4} mm, shift ({:.6}, {:.6}), pixel aspect ({:.6}, {:.6})",
            c.name,
            100.0 * b_ratio,
            100.0 * s_ratio,
            cam["lens"].as_f64().unwrap(),
            cam["shift_x"].as_f64().unwrap(),
            cam["shift_y"].as_f64().unwrap(),
            cam["pixel_aspect_x"].as_f64().unwrap(),
            cam["pixel_aspect_y"].as_f64().unwrap()
        );
        let report = read_json(&scene_dir.join("report.json"));
        assert_eq!(report["mask_iou"].as_f64(), Some(1.0), "{report}");
        assert_eq!(report["pass"], json!(true), "{report}");
    }
}
