//! Finding and running the Blender side: `scripts/blender/render_scene.py`
//! under a Python that has `bpy` (installed by `scripts/setup_blender.sh`).
//!
//! The Python is, in order: an explicit path (a command-line option), the
//! environment variable `SARNET_BLENDER_PYTHON`, or `.venv/bin/python` of
//! the sarnet checkout. The checkout is found from the running executable
//! (the first ancestor directory holding `scripts/blender/render_scene.py`,
//! which covers `target/debug/sarnet` and `target/release/sarnet`), else it
//! is the source tree this crate was built from (`CARGO_MANIFEST_DIR/..`).
//! `SARNET_BLENDER_SCRIPT` overrides the script path.

use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// Environment variable naming the Python that has bpy.
pub const PYTHON_ENV: &str = "SARNET_BLENDER_PYTHON";
/// Environment variable naming `render_scene.py`.
pub const SCRIPT_ENV: &str = "SARNET_BLENDER_SCRIPT";
/// The script, relative to the checkout.
pub const SCRIPT_IN_REPO: &str = "scripts/blender/render_scene.py";
/// The default Python, relative to the checkout.
pub const VENV_PYTHON_IN_REPO: &str = ".venv/bin/python";
/// The pinned bpy version (what `scripts/setup_blender.sh` installs).
pub const BPY_VERSION: &str = "5.0.1";

/// Errors of the Blender side; each names the file or command involved.
#[derive(Debug, thiserror::Error)]
pub enum BlenderError {
    #[error(
        "no Python with Blender's bpy at {path} (from {source_of}): run scripts/setup_blender.sh, \
         which installs bpy {BPY_VERSION} into .venv, or set {PYTHON_ENV} to a Python that has bpy"
    )]
    NoPython { path: PathBuf, source_of: String },
    #[error(
        "the Blender script {path} is missing (set {SCRIPT_ENV} or run sarnet from its checkout)"
    )]
    NoScript { path: PathBuf },
    #[error("{python}: cannot start it: {message}")]
    Spawn { python: PathBuf, message: String },
    #[error("Blender failed (exit status {status}): {message}\n(full output in {log})")]
    Failed { status: String, message: String, log: PathBuf },
    #[error("{path}: {message}")]
    Output { path: PathBuf, message: String },
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// One scene for Blender to render into a directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlenderJob {
    pub scene: PathBuf,
    pub out: PathBuf,
}

/// Seconds spent on one scene by `render_scene.py`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlenderSeconds {
    /// Reading the scene, importing meshes (first use), building objects.
    pub build: f64,
    /// `bpy.ops.render.render`: Cycles plus its EXR write.
    pub render: f64,
    /// Converting the passes and writing depth.exr and mask.png.
    pub write: f64,
    pub total: f64,
}

/// What `render_scene.py` reports for one scene (`blender.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlenderRecord {
    pub scene: PathBuf,
    pub out: PathBuf,
    pub blender: String,
    pub triangles: u64,
    pub visible_pixels: Vec<u64>,
    /// The Blender camera values used (lens, shift, pixel aspect, …).
    pub blender_camera: serde_json::Value,
    pub seconds: BlenderSeconds,
}

/// The summary of one Blender run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlenderSummary {
    pub blender: String,
    /// Seconds from `import bpy` done to the first scene (settings, camera).
    pub startup_s: f64,
    pub jobs: Vec<BlenderRecord>,
    /// Wall time of the whole process, Python start-up included (set by
    /// the Rust side).
    #[serde(default)]
    pub process_s: f64,
}

/// The Python and script that render scenes with Blender.
#[derive(Debug, Clone, PartialEq)]
pub struct Blender {
    pub python: PathBuf,
    pub script: PathBuf,
}

/// The sarnet checkout: the first ancestor of the running executable that
/// holds the Blender script, else the source tree of this crate.
pub fn repo_root() -> PathBuf {
    if let Ok(exe) = std::env::current_exe() {
        if let Some(root) = exe.ancestors().skip(1).find(|d| d.join(SCRIPT_IN_REPO).is_file()) {
            return root.to_path_buf();
        }
    }
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

impl Blender {
    /// Finds the Python (explicit path, `SARNET_BLENDER_PYTHON`, or the
    /// checkout's `.venv/bin/python`) and the script; errors say how to fix.
    pub fn locate(python: Option<&Path>) -> Result<Blender, BlenderError> {
        let root = repo_root();
        let (python, source_of) = match (python, std::env::var_os(PYTHON_ENV)) {
            (Some(p), _) => (p.to_path_buf(), "the command line".to_string()),
            (None, Some(p)) if !p.is_empty() => (PathBuf::from(p), PYTHON_ENV.to_string()),
            _ => (
                root.join(VENV_PYTHON_IN_REPO),
                format!("the default, {VENV_PYTHON_IN_REPO} of {}", root.display()),
            ),
        };
        if !python.is_file() {
            return Err(BlenderError::NoPython { path: python, source_of });
        }
        let script = match std::env::var_os(SCRIPT_ENV) {
            Some(s) if !s.is_empty() => PathBuf::from(s),
            _ => root.join(SCRIPT_IN_REPO),
        };
        if !script.is_file() {
            return Err(BlenderError::NoScript { path: script });
        }
        Ok(Blender { python, script })
    }

    /// Renders `jobs` in one Blender process (one start-up). Writes
    /// `blender_jobs.json`, `blender_summary.json` and `blender.log` (all
    /// of Blender's output) into `work_dir`. `threads` 0 = all cores.
    pub fn render(
        &self,
        jobs: &[BlenderJob],
        work_dir: &Path,
        threads: usize,
    ) -> Result<BlenderSummary, BlenderError> {
        std::fs::create_dir_all(work_dir)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", work_dir.display())))?;
        let jobs_file = work_dir.join("blender_jobs.json");
        let summary_file = work_dir.join("blender_summary.json");
        let log_file = work_dir.join("blender.log");
        let mut json = serde_json::to_string_pretty(&serde_json::json!({ "jobs": jobs }))
            .map_err(io::Error::other)?;
        json.push('\n');
        crate::atomic_file::write_bytes_atomic(&jobs_file, json.as_bytes())?;
        let _ = std::fs::remove_file(&summary_file);
        let log = std::fs::File::create(&log_file)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", log_file.display())))?;
        let start = Instant::now();
        let status = Command::new(&self.python)
            .arg(&self.script)
            .arg("--jobs")
            .arg(&jobs_file)
            .arg("--summary")
            .arg(&summary_file)
            .arg("--threads")
            .arg(threads.to_string())
            // Keep the checkout clean: no __pycache__ under scripts/blender.
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .status()
            .map_err(|e| BlenderError::Spawn {
                python: self.python.clone(),
                message: e.to_string(),
            })?;
        let process_s = start.elapsed().as_secs_f64();
        if !status.success() {
            let text = std::fs::read_to_string(&log_file).unwrap_or_default();
            return Err(BlenderError::Failed {
                status: status
                    .code()
                    .map_or_else(|| "killed by a signal".to_string(), |c| c.to_string()),
                message: failure_message(&text),
                log: log_file,
            });
        }
        let text = std::fs::read_to_string(&summary_file).map_err(|e| BlenderError::Output {
            path: summary_file.clone(),
            message: format!("Blender exited successfully but wrote no summary: {e}"),
        })?;
        let mut summary: BlenderSummary =
            serde_json::from_str(&text).map_err(|e| BlenderError::Output {
                path: summary_file.clone(),
                message: format!("unreadable summary: {e}"),
            })?;
        if summary.jobs.len() != jobs.len() {
            return Err(BlenderError::Output {
                path: summary_file,
                message: format!("{} scenes rendered of {}", summary.jobs.len(), jobs.len()),
            });
        }
        summary.process_s = process_s;
        Ok(summary)
    }
}

/// The script's `error:` lines, or else the last lines of the output.
fn failure_message(log: &str) -> String {
    let errors: Vec<&str> = log.lines().filter(|l| l.starts_with("error:")).collect();
    if !errors.is_empty() {
        return errors.join("\n");
    }
    let lines: Vec<&str> = log.lines().collect();
    lines[lines.len().saturating_sub(15)..].join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failure_message_prefers_error_lines() {
        assert_eq!(failure_message("noise\nerror: a.json: bad\nmore"), "error: a.json: bad");
        let many: String = (0..30).map(|i| format!("line {i}\n")).collect();
        let m = failure_message(&many);
        assert!(m.starts_with("line 15") && m.ends_with("line 29"), "{m}");
    }

    #[test]
    fn a_missing_python_is_a_clear_error() {
        let e = Blender::locate(Some(Path::new("/nonexistent/python"))).unwrap_err().to_string();
        assert!(
            e.contains("/nonexistent/python")
                && e.contains("setup_blender.sh")
                && e.contains(PYTHON_ENV),
            "{e}"
        );
    }
}
