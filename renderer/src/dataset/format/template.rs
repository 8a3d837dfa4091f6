//! Template files (SARNET_SPEC.md §1.2): `{category}_fps_{n}_normalized.obj`
//! with one `v x y z` line a point, normalized to centroid 0 and max
//! radius 1. A dataset keeps its templates in `templates/`; a run folder
//! (`sarnet train`) and a `--templates` folder hold the same files.
//! (`dataset::template_sampling` makes them from meshes.)

use crate::dataset::DatasetError;
use crate::normalisation::Normalisation;
use crate::Category;
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Template sizes the builder accepts.
pub const TEMPLATE_SIZES: [usize; 3] = [16, 36, 128];

/// File name of a template: `{category}_fps_{n}_normalized.obj`.
pub fn template_file_name(category: Category, n: usize) -> String {
    format!("{}_fps_{n}_normalized.obj", category.name())
}

/// Text of a template file: one `v x y z` line a point.
pub fn template_obj_text(points: &[[f32; 3]]) -> String {
    points.iter().map(|p| format!("v {} {} {}\n", p[0], p[1], p[2])).collect()
}

/// Reads a template file (`v x y z` lines; other lines ignored) and checks
/// it has `n` points, centroid 0 and max radius 1 (within 1e-3).
pub fn read_template(path: &Path, n: usize) -> Result<Vec<[f32; 3]>, DatasetError> {
    let text = crate::input_file::read_text(path).map_err(|e| {
        let e = crate::atomic_file::without_path(path, e);
        DatasetError::io(path, format!("cannot read template: {e}"))
    })?;
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut f = line.split_whitespace();
        if f.next() != Some("v") {
            continue;
        }
        let xyz: Vec<f32> = f.take(3).filter_map(|s| s.parse().ok()).collect();
        if xyz.len() != 3 || !xyz.iter().all(|v| v.is_finite()) {
            return Err(DatasetError::invalid(path, format!("line {}: expected 'v x y z'", i + 1)));
        }
        points.push([xyz[0], xyz[1], xyz[2]]);
    }
    if points.len() != n {
        return Err(DatasetError::invalid(path, format!("{} points, expected {n}", points.len())));
    }
    let cloud: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::from(p.map(f64::from))).collect();
    // A cloud with no frame (its points coincide) has max radius 0.
    let (c, r): ([f64; 3], f64) =
        Normalisation::fit(&cloud).map_or(([0.0; 3], 0.0), |f| (f.centre.into(), f.scale));
    if c.iter().any(|v| v.abs() > 1e-3) || (r - 1.0).abs() > 1e-3 {
        return Err(DatasetError::invalid(
            path,
            format!("not normalized: centroid {c:?}, max radius {r}"),
        ));
    }
    Ok(points)
}

/// The template file of `category` in a `--templates` folder.
pub fn template_path(dir: &Path, category: Category, n: usize) -> PathBuf {
    dir.join(template_file_name(category, n))
}

/// The templates of `n` points in a folder: `DIR/templates/` when the
/// folder has one (a dataset or run folder), else `DIR` itself. Every
/// category whose file is present is read; categories without one are
/// left out, and a folder with none at all is an error naming the files
/// looked for.
pub fn read_template_folder(
    dir: &Path,
    n: usize,
) -> Result<BTreeMap<Category, Vec<[f32; 3]>>, DatasetError> {
    let sub = dir.join(super::TEMPLATE_DIR);
    let folder = if sub.is_dir() { sub } else { dir.to_path_buf() };
    let mut out = BTreeMap::new();
    for c in Category::ALL {
        let path = template_path(&folder, c, n);
        if path.is_file() {
            out.insert(c, read_template(&path, n)?);
        }
    }
    if out.is_empty() {
        return Err(DatasetError::invalid(
            dir,
            format!(
                "no templates: looked for {}",
                template_path(&folder, Category::Bottle, n)
                    .display()
                    .to_string()
                    .replace("bottle", "{category}")
            ),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_templates_read_and_bad_files_are_named() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/reference/template_FPS");
        let mug = template_path(&dir, Category::Mug, 36);
        assert!(mug.is_file(), "reference template missing: {}", mug.display());
        let k = read_template(&mug, 36).unwrap();
        // The mug template's handle reaches x = +0.94 (SARNET_SPEC.md §1.2).
        let xmax = k.iter().map(|p| p[0]).fold(f32::MIN, f32::max);
        assert!((xmax - 0.9444).abs() < 1e-3, "{xmax}");
        let e = read_template(&mug, 16).unwrap_err().to_string();
        assert!(
            e.contains("mug_fps_36_normalized.obj") && e.contains("36 points, expected 16"),
            "{e}"
        );
        let tmp = tempfile::tempdir().unwrap();
        let bad = tmp.path().join("x.obj");
        std::fs::write(&bad, "v 1 2\n").unwrap();
        assert!(read_template(&bad, 1).unwrap_err().to_string().contains("line 1"));
        std::fs::write(&bad, template_obj_text(&[[2.0, 0.0, 0.0], [4.0, 0.0, 0.0]])).unwrap();
        assert!(read_template(&bad, 2).unwrap_err().to_string().contains("not normalized"));
    }
}
