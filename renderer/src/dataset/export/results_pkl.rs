//! The NOCS ground-truth result pickles of a val export, written by
//! `scripts/nocs_results_pkl.py` (numpy pickles are numpy's format, so
//! numpy writes them): the records go to a JSON-lines file, the script
//! turns each into `results_val_{05d}_{04d}.pkl`, and the lines file is
//! removed. The Python is `$SARNET_PYTHON`, else `.venv/bin/python` (what
//! `scripts/setup.sh` makes), else `python3`; it needs numpy.

use super::nocs::GtRecord;
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::error::write_error;
use crate::dataset::DatasetError;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The helper script, built in so an installed binary needs no checkout.
const SCRIPT: &str = include_str!("../../../../scripts/nocs_results_pkl.py");

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("SARNET_PYTHON") {
        return p.into();
    }
    let venv = PathBuf::from(".venv/bin/python");
    if venv.is_file() {
        return venv;
    }
    "python3".into()
}

/// Writes one pickle per record; `tag` names this run's lines file.
pub fn write(root: &Path, tag: &str, records: &[GtRecord]) -> Result<(), DatasetError> {
    let dir = root.join("results/nocs_results/val");
    std::fs::create_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
    let lines_path = dir.join(format!(".sarnet-gt-{tag}.jsonl"));
    let mut text = String::new();
    for r in records {
        text.push_str(&serde_json::to_string(r).map_err(|e| DatasetError::Options(e.to_string()))?);
        text.push('\n');
    }
    write_bytes_atomic(&lines_path, text.as_bytes()).map_err(|e| write_error(&lines_path, e))?;
    let py = python();
    let fail = |m: String| {
        DatasetError::Options(format!(
            "writing the NOCS result pickles with {} failed: {m}; the records are in {} (run `{} scripts/nocs_results_pkl.py {}` where numpy is installed, or set SARNET_PYTHON)",
            py.display(),
            lines_path.display(),
            py.display(),
            lines_path.display()
        ))
    };
    let mut child = Command::new(&py)
        .arg("-")
        .arg(&lines_path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| fail(e.to_string()))?;
    child
        .stdin
        .take()
        .ok_or_else(|| fail("no stdin".into()))?
        .write_all(SCRIPT.as_bytes())
        .map_err(|e| fail(e.to_string()))?;
    let out = child.wait_with_output().map_err(|e| fail(e.to_string()))?;
    if !out.status.success() {
        return Err(fail(String::from_utf8_lossy(&out.stderr).trim().to_string()));
    }
    let written: usize = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap_or(usize::MAX);
    if written != records.len() {
        return Err(fail(format!("wrote {written} of {} pickles", records.len())));
    }
    std::fs::remove_file(&lines_path).map_err(|e| DatasetError::io(&lines_path, e))
}
