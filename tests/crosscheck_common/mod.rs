//! Helpers shared by the `crosscheck_*` integration tests: the sarnet
//! binary, the Blender Python, the fixture meshes, scene JSON and rotations.
#![allow(dead_code)]

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The sarnet binary built for these tests.
pub fn sarnet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sarnet"))
}

/// Runs sarnet with `args`; returns the output.
pub fn run(args: &[&str]) -> Output {
    sarnet().args(args).output().expect("cannot start the sarnet binary")
}

/// `sarnet crosscheck` of the `scenes` into `out`, with `python` as the
/// Blender Python; returns the output.
pub fn crosscheck(python: &Path, scenes: &[PathBuf], out: &Path) -> Output {
    let mut c = sarnet();
    c.arg("crosscheck");
    for scene in scenes {
        c.arg("--scene").arg(scene);
    }
    c.arg("--out")
        .arg(out)
        .env("SARNET_BLENDER_PYTHON", python)
        .output()
        .expect("cannot start the sarnet binary")
}

/// stdout and stderr of an output, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The Python with bpy the cross-check uses ($SARNET_BLENDER_PYTHON, else
/// .venv/bin/python of this checkout). Missing: a test failure saying how
/// to install it, or None (skip) when SARNET_SKIP_BLENDER_TESTS=1.
pub fn blender_python() -> Option<PathBuf> {
    let p = match std::env::var_os("SARNET_BLENDER_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
    };
    if p.is_file() {
        return Some(p);
    }
    if std::env::var("SARNET_SKIP_BLENDER_TESTS").as_deref() == Ok("1") {
        eprintln!("skipping: no Blender Python at {} (SARNET_SKIP_BLENDER_TESTS=1)", p.display());
        return None;
    }
    panic!(
        "no Blender Python at {}: run scripts/setup_blender.sh (installs bpy 5.0.1 into .venv), \
         set SARNET_BLENDER_PYTHON, or set SARNET_SKIP_BLENDER_TESTS=1 to skip the Blender tests",
        p.display()
    );
}

/// A fixture mesh under ../shared/fixtures/meshes; panics naming it if absent.
pub fn fixture(rel: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/meshes").join(rel);
    assert!(
        p.is_file(),
        "fixture mesh missing: {} (expected the shared/ folder beside the repository)",
        p.display()
    );
    p
}

/// Rotation by `angle` radians about `axis` (Rodrigues), row-major.
pub fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|a| a / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

/// Product of two rotations.
pub fn mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// One scene object as JSON.
pub fn object(
    mesh: &str,
    category: &str,
    up_axis: &str,
    scale: f64,
    r: [[f64; 3]; 3],
    t: [f64; 3],
) -> Value {
    json!({"mesh": mesh, "category": category, "nocs_scale": scale, "rotation": r, "translation": t, "up_axis": up_axis})
}

/// Writes a scene file.
pub fn write_scene(path: &Path, camera: Value, objects: Vec<Value>, plane: Option<Value>) {
    let mut scene = json!({"camera": camera, "objects": objects});
    if let Some(p) = plane {
        scene["plane"] = p;
    }
    std::fs::write(path, serde_json::to_string_pretty(&scene).unwrap()).unwrap();
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
