//! The Python unit tests of the Blender side (scripts/blender/tests: the
//! camera mapping, EXR/PNG files, scene parsing, mesh import), run with the
//! Blender Python.

mod crosscheck_common;

use crosscheck_common::blender_python;
use std::path::Path;
use std::process::Command;

#[test]
fn blender_side_python_unit_tests_pass() {
    let Some(python) = blender_python() else {
        return;
    };
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/blender");
    let o = Command::new(&python)
        .args(["-m", "unittest", "discover", "-s", "tests", "-t", "."])
        .current_dir(&dir)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", python.display()));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "Python unit tests failed in {}:\n{err}", dir.display());
    assert!(err.contains("Ran ") && err.contains("OK"), "{err}");
}
