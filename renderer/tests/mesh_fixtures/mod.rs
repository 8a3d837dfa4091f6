//! The fixture meshes, which live outside the repository in
//! `shared/fixtures/meshes/` (beside the clone); see
//! `shared/fixtures/README.md` for each file's frame.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The fixture folder; fails naming the missing path.
pub fn fixtures() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/meshes");
    assert!(
        dir.is_dir(),
        "fixture folder {} is missing (shared/ must sit beside the repository clone)",
        dir.display()
    );
    dir
}

/// One fixture file; fails naming the missing path.
pub fn fixture(rel: &str) -> PathBuf {
    let p = fixtures().join(rel);
    assert!(p.is_file(), "fixture {} is missing", p.display());
    p
}

/// One fixture file or folder; fails naming the missing path.
pub fn fixture_path(rel: &str) -> PathBuf {
    let p = fixtures().join(rel);
    assert!(p.exists(), "fixture {} is missing", p.display());
    p
}
