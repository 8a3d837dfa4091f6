//! Helpers shared by the CLI integration tests: the sarnet binary, running it,
//! the arguments of a small procedural `dataset build`, and every file of a folder.
#![allow(dead_code)]

#[path = "../../renderer/tests/dataset_common/file_tree.rs"]
mod file_tree;

#[allow(unused_imports)]
pub use file_tree::{files, tree};

use std::path::Path;
use std::process::{Command, Output};

/// The sarnet binary built for these tests, without an inherited WGPU_BACKEND.
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sarnet"));
    c.env_remove("WGPU_BACKEND");
    c
}

/// [`command`] run in `cwd`.
pub fn sarnet(cwd: &Path) -> Command {
    let mut c = command();
    c.current_dir(cwd);
    c
}

/// Runs `cmd`; panics unless it starts.
pub fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("sarnet runs")
}

/// Runs `cmd`; panics with its stderr unless it succeeds.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "sarnet failed: {}\ncommand: {cmd:?}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs `cmd`; panics unless it fails cleanly (no panic); returns its stderr.
pub fn run_err(cmd: &mut Command) -> String {
    let out = run(cmd);
    assert!(!out.status.success(), "expected failure: {cmd:?}");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "panic: {err}");
    err
}

/// `dataset build` of `images` procedural images of `split` into `ds` with `seed`,
/// then `rest`.
pub fn procedural_build(split: &str, images: &str, seed: &str, rest: &[&str]) -> Vec<String> {
    let head = [
        "dataset",
        "build",
        "--source",
        "procedural",
        "--split",
        split,
        "--out",
        "ds",
        "--images",
        images,
        "--seed",
        seed,
    ];
    head.iter().chain(rest).map(|s| s.to_string()).collect()
}

/// `COMMAND --data ds --out run --epochs 1` (one epoch on the set [`procedural_build`]
/// writes, into `run`), then `rest`.
pub fn one_epoch_on_ds(command: &str, rest: &[&str]) -> Vec<String> {
    let head = [command, "--data", "ds", "--out", "run", "--epochs", "1"];
    head.iter().chain(rest).map(|s| s.to_string()).collect()
}
