//! Every file below a folder, for byte and hash comparisons. Standard library
//! only: the root crate's `tests/common` includes this file as well.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file below `dir`: (path relative to `dir`, full path), unordered.
pub fn files(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, p));
            }
        }
    }
    out
}

/// Every file under `dir` (relative path → bytes), for byte comparisons.
pub fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    files(dir).into_iter().map(|(rel, p)| (rel, std::fs::read(&p).unwrap())).collect()
}
