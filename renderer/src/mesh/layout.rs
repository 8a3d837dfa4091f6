//! Dataset layouts (ShapeNetCore v1/v2, NOCS obj_models, plain directories):
//! finding the model files of the six categories under a root folder.

use super::load::MeshFormat;
use crate::Category;
use std::fmt;
use std::path::{Path, PathBuf};

/// How model files are arranged under a dataset root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Layout {
    /// `<root>/<synset>/<model>/models/model_normalized.obj`
    ShapeNetV2,
    /// `<root>/<synset>/<model>/model.obj`
    ShapeNetV1,
    /// `<root>/obj_models/<split>/<synset>/<model>/model.obj`; the root may
    /// also be the `obj_models` folder itself.
    Nocs { split: String },
    /// Every `.obj`/`.gltf`/`.glb` file directly in the root (model id = file
    /// stem) or in one level of subfolders (model id = subfolder name), all
    /// of one category.
    Dir { category: Category },
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Layout::ShapeNetV2 => {
                f.write_str("ShapeNetCore v2 (<synset>/<model>/models/model_normalized.obj)")
            }
            Layout::ShapeNetV1 => f.write_str("ShapeNetCore v1 (<synset>/<model>/model.obj)"),
            Layout::Nocs { split } => {
                write!(f, "NOCS (obj_models/{split}/<synset>/<model>/model.obj)")
            }
            Layout::Dir { category } => write!(
                f,
                "directory of {category} meshes (*.obj, *.gltf, *.glb, or one per subfolder)"
            ),
        }
    }
}

/// One model found by [`discover`].
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct ModelEntry {
    pub category: Category,
    /// The model folder name (ShapeNet, NOCS, Dir subfolders) or file stem.
    pub model_id: String,
    /// The mesh file.
    pub path: PathBuf,
}

/// Problems with a dataset root or a model-id list. Each names the path.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The root does not exist.
    #[error("{root}: dataset root not found")]
    RootNotFound { root: PathBuf },
    /// The root is a file.
    #[error("{root}: dataset root is not a directory")]
    NotADirectory { root: PathBuf },
    /// Nothing matching the layout (described in `layout`) under the root.
    #[error("{root}: no models found for layout {layout}")]
    NoModels { root: PathBuf, layout: String },
    /// A folder or list file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io { path: PathBuf, message: String },
    /// A model-id list file does not exist.
    #[error("{path}: model list not found")]
    ListNotFound { path: PathBuf },
    /// A line of a model-id list is not one id.
    #[error("{path}: line {line}: {message}")]
    ListMalformed { path: PathBuf, line: usize, message: String },
}

/// Finds the models of the six categories under `root`, sorted by
/// (category, model id). Synset folders of other categories are ignored,
/// as are model folders without the expected mesh file.
///
/// Errors name `root`: it does not exist, is not a directory, cannot be
/// read, or holds no models.
pub fn discover(root: &Path, layout: &Layout) -> Result<Vec<ModelEntry>, LayoutError> {
    if !root.exists() {
        return Err(LayoutError::RootNotFound { root: root.to_path_buf() });
    }
    if !root.is_dir() {
        return Err(LayoutError::NotADirectory { root: root.to_path_buf() });
    }
    let mut entries = match layout {
        Layout::ShapeNetV2 => synset_models(root, &["models", "model_normalized.obj"])?,
        Layout::ShapeNetV1 => synset_models(root, &["model.obj"])?,
        Layout::Nocs { split } => synset_models(&nocs_split_dir(root, split), &["model.obj"])?,
        Layout::Dir { category } => dir_models(root, *category)?,
    };
    if entries.is_empty() {
        return Err(LayoutError::NoModels { root: root.to_path_buf(), layout: layout.to_string() });
    }
    entries.sort();
    Ok(entries)
}

/// Guesses the layout of `root` from its folders: NOCS if it has (or is)
/// `obj_models` with split folders of synsets (preferring the split
/// `train`), else ShapeNet v2 or v1 by the first model folder that holds
/// `models/model_normalized.obj` or `model.obj`. None if nothing matches.
pub fn detect_layout(root: &Path) -> Option<Layout> {
    let nocs_root =
        if root.join("obj_models").is_dir() { root.join("obj_models") } else { root.to_path_buf() };
    let splits: Vec<String> = sorted_dirs(&nocs_root)
        .ok()?
        .into_iter()
        .filter(|(name, dir)| Category::from_synset(name).is_none() && has_synset_dir(dir))
        .map(|(name, _)| name)
        .collect();
    if !splits.is_empty() {
        let split = if splits.iter().any(|s| s == "train") {
            "train".to_owned()
        } else {
            splits[0].clone()
        };
        return Some(Layout::Nocs { split });
    }
    for (name, synset_dir) in sorted_dirs(root).ok()? {
        if Category::from_synset(&name).is_none() {
            continue;
        }
        for (_, model) in sorted_dirs(&synset_dir).unwrap_or_default() {
            if model.join("models").join("model_normalized.obj").is_file() {
                return Some(Layout::ShapeNetV2);
            }
            if model.join("model.obj").is_file() {
                return Some(Layout::ShapeNetV1);
            }
        }
    }
    None
}

/// The split folder of a NOCS root (`<root>/obj_models/<split>`, or
/// `<root>/<split>` when the root is `obj_models` itself).
fn nocs_split_dir(root: &Path, split: &str) -> PathBuf {
    let nested = root.join("obj_models").join(split);
    if nested.is_dir() {
        nested
    } else {
        root.join(split)
    }
}

/// Whether `dir` has a subfolder named after one of the six synsets.
fn has_synset_dir(dir: &Path) -> bool {
    sorted_dirs(dir).is_ok_and(|d| d.iter().any(|(n, _)| Category::from_synset(n).is_some()))
}

/// Subfolders (name, path) of `dir`, sorted by name, hidden ones skipped.
fn sorted_dirs(dir: &Path) -> Result<Vec<(String, PathBuf)>, LayoutError> {
    Ok(sorted_children(dir)?.into_iter().filter(|(_, p)| p.is_dir()).collect())
}

/// Entries (name, path) of `dir`, sorted by name; hidden and non-UTF-8
/// names are skipped.
fn sorted_children(dir: &Path) -> Result<Vec<(String, PathBuf)>, LayoutError> {
    let io =
        |e: std::io::Error| LayoutError::Io { path: dir.to_path_buf(), message: e.to_string() };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        if let Some(name) = entry.file_name().to_str() {
            if !name.starts_with('.') {
                out.push((name.to_owned(), entry.path()));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Models of `<dir>/<synset>/<model>/<mesh...>`.
fn synset_models(dir: &Path, mesh: &[&str]) -> Result<Vec<ModelEntry>, LayoutError> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for (synset, synset_dir) in sorted_dirs(dir)? {
        let Some(category) = Category::from_synset(&synset) else {
            continue;
        };
        for (model_id, model_dir) in sorted_dirs(&synset_dir)? {
            let path = mesh.iter().fold(model_dir, |p, part| p.join(part));
            if path.is_file() {
                out.push(ModelEntry { category, model_id, path });
            }
        }
    }
    Ok(out)
}

/// Whether a file is a mesh [`crate::mesh::load::load_mesh`] can read.
fn is_mesh_file(path: &Path) -> bool {
    path.is_file() && MeshFormat::from_path(path).is_some()
}

/// Preference among several meshes with one model id: common model file
/// names first, then OBJ over GLB over glTF, then by path.
fn preference(path: &Path) -> (usize, usize, PathBuf) {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_ascii_lowercase();
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("").to_ascii_lowercase();
    let by_name =
        ["model_normalized", "model", "textured"].iter().position(|n| *n == stem).unwrap_or(3);
    let by_ext = ["obj", "glb", "gltf"].iter().position(|e| *e == ext).unwrap_or(3);
    (by_name, by_ext, path.to_path_buf())
}

/// Models of a [`Layout::Dir`] root.
fn dir_models(root: &Path, category: Category) -> Result<Vec<ModelEntry>, LayoutError> {
    let mut found: Vec<(String, PathBuf)> = Vec::new();
    for (name, path) in sorted_children(root)? {
        if is_mesh_file(&path) {
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or(&name).to_owned();
            found.push((stem, path));
        } else if path.is_dir() {
            for (_, file) in sorted_children(&path)? {
                if is_mesh_file(&file) {
                    found.push((name.clone(), file));
                }
            }
        }
    }
    found.sort_by(|a, b| (&a.0, preference(&a.1)).cmp(&(&b.0, preference(&b.1))));
    let mut out: Vec<ModelEntry> = Vec::new();
    for (model_id, path) in found {
        match out.last() {
            Some(last) if last.model_id == model_id => {
                log::warn!(
                    "{}: ignored; model '{model_id}' already uses {}",
                    path.display(),
                    last.path.display()
                );
            }
            _ => out.push(ModelEntry { category, model_id, path }),
        }
    }
    Ok(out)
}
