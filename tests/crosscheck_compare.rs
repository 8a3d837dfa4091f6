//! `sarnet compare-depth` on synthetic depth maps with known differences,
//! and the errors of `sarnet crosscheck` that need no Blender.

mod crosscheck_common;

use crosscheck_common::{crosscheck, read_json, run, text, write_scene};
use sarnet_renderer::image_io::{read_png, write_depth_exr, write_png_gray8};
use serde_json::json;
use std::path::Path;
use std::process::Output;

const W: u32 = 40;
const H: u32 = 30;

/// A temporary folder with depth maps a.exr, b.exr and masks a.png, b.png.
/// A: a wall at 0.7 m, rows 0..5 empty, object 1 in rows 10..20, columns
/// 10..20. B: row 5 empty as well, object 1 one column wider, and 0.2 mm
/// deeper in rows 10..15, columns 10..15.
fn write_pair() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let depth_a: Vec<f32> = (0..W * H).map(|i| if i / W < 5 { 0.0 } else { 0.7 }).collect();
    let depth_b: Vec<f32> = (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            match (x, y) {
                (_, y) if y < 6 => 0.0,
                (10..15, 10..15) => 0.7002,
                _ => 0.7,
            }
        })
        .collect();
    let mask = |width: u32| -> Vec<u8> {
        (0..W * H)
            .map(|i| {
                if (10..20).contains(&(i / W)) && (10..10 + width).contains(&(i % W)) {
                    1
                } else {
                    255
                }
            })
            .collect()
    };
    write_depth_exr(&d.join("a.exr"), W, H, &depth_a).unwrap();
    write_depth_exr(&d.join("b.exr"), W, H, &depth_b).unwrap();
    write_png_gray8(&d.join("a.png"), W, H, &mask(10)).unwrap();
    write_png_gray8(&d.join("b.png"), W, H, &mask(11)).unwrap();
    dir
}

/// Exit status 1 with every `needle` in stderr.
fn assert_fails_saying(o: &Output, needles: &[&str]) {
    assert_eq!(o.status.code(), Some(1), "{}", text(o));
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "stderr lacks '{n}': {}", text(o));
    }
}

#[test]
fn compare_depth_reports_the_known_differences() {
    let dir = write_pair();
    let d = dir.path();
    let p = |n: &str| d.join(n).display().to_string();
    let out = d.join("report");
    let args = [
        "compare-depth",
        &p("a.exr"),
        &p("b.exr"),
        "--mask-a",
        &p("a.png"),
        "--mask-b",
        &p("b.png"),
        "--out",
        &out.display().to_string(),
    ];
    // IoU 100/110 misses the default 0.995: exit status 1, report written.
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("IoU"), "{}", text(&o));
    let r = read_json(&out.join("report.json"));
    assert!((r["mask_iou"].as_f64().unwrap() - 100.0 / 110.0).abs() < 1e-12, "{r}");
    assert!((r["valid_only_a"].as_f64().unwrap() - 40.0 / 1200.0).abs() < 1e-12);
    assert_eq!(r["valid_only_b"].as_f64(), Some(0.0));
    // Object interiors: rows 11..=18 and columns 11..=18 in both.
    assert_eq!(r["compared_pixels"].as_u64(), Some(64));
    let s = &r["abs_diff_mm"];
    // 16 of 64 pixels are 0.2 mm deeper in B (f32 depths: within 1e-4 mm).
    assert!((s["max"].as_f64().unwrap() - 0.2).abs() < 1e-4, "{s}");
    assert!((s["mean"].as_f64().unwrap() - 0.05).abs() < 1e-4, "{s}");
    assert!((s["p99"].as_f64().unwrap() - 0.2).abs() < 1e-4, "{s}");
    assert_eq!(s["median"].as_f64(), Some(0.0));
    assert!(r["signed_mean_mm"].as_f64().unwrap() > 0.0);
    assert_eq!(r["pass"], json!(false));
    let png = read_png(&out.join("diff.png"), None).unwrap();
    assert_eq!((png.width, png.height, png.channels), (W, H, 3));
    let px =
        |x: u32, y: u32| &png.samples[((y * W + x) * 3) as usize..((y * W + x) * 3 + 3) as usize];
    assert_eq!(px(12, 12), [255, 204, 204]); // 0.2 of the 1 mm scale, B deeper
    assert_eq!(px(30, 25), [255, 255, 255]); // equal
    assert_eq!(px(3, 5), [0, 200, 0]); // depth only in A
    assert_eq!(px(3, 2), [0, 0, 0]); // neither
    assert_eq!(px(20, 15), [128, 128, 128]); // object boundary

    // With a looser IoU limit the same pair passes.
    let mut loose = args.to_vec();
    loose.extend(["--min-iou", "0.9"]);
    let o = run(&loose);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read_json(&out.join("report.json"))["pass"], json!(true));

    // Without masks the IoU is that of the valid-depth sets: 960 / 1000.
    let o = run(&["compare-depth", &p("a.exr"), &p("b.exr"), "--min-iou", "0.9"]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((r["mask_iou"].as_f64().unwrap() - 0.96).abs() < 1e-12, "{r}");
    assert_eq!(r["masks"], json!(false));
}

#[test]
fn compare_depth_errors_name_the_file() {
    let dir = write_pair();
    let d = dir.path();
    let p = |n: &str| d.join(n).display().to_string();
    let o = run(&["compare-depth", &p("a.exr"), &p("missing.exr")]);
    assert_fails_saying(&o, &["missing.exr"]);
    write_png_gray8(&d.join("small.png"), 4, 4, &[1; 16]).unwrap();
    let o = run(&[
        "compare-depth",
        &p("a.exr"),
        &p("b.exr"),
        "--mask-a",
        &p("small.png"),
        "--mask-b",
        &p("b.png"),
    ]);
    assert_fails_saying(&o, &["small.png", "4x4"]);
    // A mask for one side only is a usage error.
    let o = run(&["compare-depth", &p("a.exr"), &p("b.exr"), "--mask-a", &p("a.png")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn crosscheck_errors_are_clear_without_blender() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.json");
    let r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let obj = crosscheck_common::object("missing/model.obj", "mug", "y", 0.2, r, [0.0, 0.0, 0.7]);
    write_scene(&scene, json!({"preset": "real"}), vec![obj], None);
    let out = dir.path().join("o");
    let scenes = [scene];
    let o = crosscheck(Path::new("/nonexistent/python"), &scenes, &out);
    assert_fails_saying(&o, &["/nonexistent/python", "setup_blender.sh"]);
    // With a Python that exists, the missing mesh is reported before Blender runs.
    let o = crosscheck(Path::new(env!("CARGO_BIN_EXE_sarnet")), &scenes, &out);
    assert_fails_saying(&o, &["missing/model.obj"]);
}
