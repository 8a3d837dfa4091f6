//! `sarnet dataset check`: verifies a finished dataset against its
//! manifest (checksums, counts, sidecars) and every sample against the
//! invariants of SARNET_SPEC.md §2.3: R orthonormal with det 1 and equal
//! to F·R_cv, SC_i = R·D·Rᵀ·(p_i − OC) + OC, OC and OS consistent with
//! the pose, the scale and the normalization, positive sizes, normalized
//! and wrap-padded points, no NaN; and the templates (SHA-256, points,
//! normalisation). Problems name the shard and sample.

use super::format::hash::sha256_file;
use super::format::manifest::{read_manifest, Manifest, ShardEntry};
use super::format::reader::read_manifest_templates;
use super::format::shard::read_sidecar;
use super::format::{Columns, ShardFile};
use super::geometry::{rotation_error, sym_point};
use super::DatasetError;
use crate::frames::flip;
use crate::Category;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::path::Path;

/// Tolerance of the relations between stored f32 values.
const TOL: f64 = 1e-4;
/// Problems listed per shard at most.
const MAX_PROBLEMS_PER_SHARD: usize = 10;

/// What `check` found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckReport {
    pub shards: usize,
    pub samples: u64,
    /// One line per problem, naming the file (and sample); empty if all is well.
    pub problems: Vec<String>,
}

/// Checks the dataset in `dir`. Fails only when the manifest cannot be
/// read; everything else is reported in [`CheckReport::problems`].
pub fn check(dir: &Path) -> Result<CheckReport, DatasetError> {
    let manifest = read_manifest(dir)?;
    let per_shard: Vec<(u64, Vec<String>)> =
        manifest.shards.par_iter().map(|e| check_shard(dir, &manifest, e)).collect();
    let mut problems = Vec::new();
    let mut samples = 0;
    for (n, p) in per_shard {
        samples += n;
        problems.extend(p);
    }
    if let Err(e) = read_manifest_templates(dir, &manifest) {
        problems.push(e.to_string());
    }
    if samples != manifest.samples {
        problems.push(format!(
            "{}: {} samples in the shards, the manifest says {}",
            dir.join("manifest.json").display(),
            samples,
            manifest.samples
        ));
    }
    Ok(CheckReport { shards: manifest.shards.len(), samples, problems })
}

fn check_shard(dir: &Path, manifest: &Manifest, entry: &ShardEntry) -> (u64, Vec<String>) {
    let path = dir.join(&entry.file);
    let mut problems = Vec::new();
    let fail = |e: DatasetError| (0, vec![e.to_string()]);
    match sha256_file(&path) {
        Ok(sha) if sha != entry.sha256 => problems.push(format!(
            "{}: SHA-256 {sha} differs from the manifest's {}",
            path.display(),
            entry.sha256
        )),
        Ok(_) => {}
        Err(e) => return fail(e),
    }
    let sidecar_path = dir.join(&entry.sidecar);
    match sha256_file(&sidecar_path) {
        Ok(sha) if sha != entry.sidecar_sha256 => problems
            .push(format!("{}: SHA-256 differs from the manifest's", sidecar_path.display())),
        Ok(_) => {}
        Err(e) => return fail(e),
    }
    let file = match ShardFile::open(&path) {
        Ok(f) => f,
        Err(e) => return fail(e),
    };
    let columns = match file.columns() {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    if columns.len() != entry.samples {
        problems.push(format!(
            "{}: {} samples, the manifest says {}",
            path.display(),
            columns.len(),
            entry.samples
        ));
    }
    if columns.points_per_sample != manifest.build.config.instance.points && !columns.is_empty() {
        problems.push(format!(
            "{}: {} points a sample, the config says {}",
            path.display(),
            columns.points_per_sample,
            manifest.build.config.instance.points
        ));
    }
    match read_sidecar(&sidecar_path) {
        Ok(lines) if lines.len() != columns.len() => problems.push(format!(
            "{}: {} lines for {} samples",
            sidecar_path.display(),
            lines.len(),
            columns.len()
        )),
        Ok(lines) => {
            for (i, l) in lines.iter().enumerate() {
                let cat = columns.category[i];
                if l.image_index != columns.image_index[i]
                    || l.instance_id != columns.instance_id[i]
                    || l.category.index() != usize::from(cat)
                {
                    problems.push(format!(
                        "{}: line {} does not match sample {i} of {}",
                        sidecar_path.display(),
                        i + 1,
                        path.display()
                    ));
                    break;
                }
            }
        }
        Err(e) => problems.push(e.to_string()),
    }
    let range = entry.first_image..entry.first_image + entry.images;
    let mut previous: Option<(u32, u8)> = None;
    for i in 0..columns.len() {
        if problems.len() >= MAX_PROBLEMS_PER_SHARD {
            problems.push(format!("{}: more problems not listed", path.display()));
            break;
        }
        let key = (columns.image_index[i], columns.instance_id[i]);
        if !range.contains(&u64::from(key.0)) {
            problems.push(sample_problem(
                &path,
                i,
                format!("image index {} outside the shard's images {range:?}", key.0),
            ));
        }
        if previous.is_some_and(|p| p >= key) {
            problems.push(sample_problem(
                &path,
                i,
                "samples are not in (image, instance) order".into(),
            ));
        }
        previous = Some(key);
        if let Err(m) = check_sample(&columns, i, manifest) {
            problems.push(sample_problem(&path, i, m));
        }
    }
    (columns.len() as u64, problems)
}

fn sample_problem(path: &Path, sample: usize, message: String) -> String {
    DatasetError::Sample { path: path.to_path_buf(), sample, message }.to_string()
}

/// The invariants of one sample.
pub fn check_sample(c: &Columns, i: usize, manifest: &Manifest) -> Result<(), String> {
    let s = c.sample(i);
    let all_floats = s
        .points
        .iter()
        .chain(&s.sym_points)
        .flatten()
        .chain(s.rotation.iter().flatten())
        .chain(s.pose_cv.iter().flatten())
        .chain(&s.center)
        .chain(&s.size)
        .chain(&s.centroid)
        .chain(&s.extents)
        .chain([&s.radius, &s.nocs_scale]);
    if let Some(v) = all_floats.into_iter().find(|v| !v.is_finite()) {
        return Err(format!("non-finite value {v}"));
    }
    let cat = Category::from_index(usize::from(s.category))
        .ok_or(format!("category index {} out of range", s.category))?;
    let cat_config = manifest
        .build
        .config
        .categories
        .get(&cat)
        .ok_or(format!("category {cat} is not in the config"))?;
    let v = |a: [f32; 3]| Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
    let r = Matrix3::from_fn(|a, b| f64::from(s.rotation[a][b]));
    let (orth, det) = rotation_error(&r);
    if orth > TOL || det > TOL {
        return Err(format!(
            "rotation is not a rotation (|R·Rᵀ − I| = {orth:.2e}, |det − 1| = {det:.2e})"
        ));
    }
    if s.pose_cv[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!("pose_cv bottom row is {:?}", s.pose_cv[3]));
    }
    let r_cv = Matrix3::from_fn(|a, b| f64::from(s.pose_cv[a][b]));
    let t_cv = Vector3::new(
        f64::from(s.pose_cv[0][3]),
        f64::from(s.pose_cv[1][3]),
        f64::from(s.pose_cv[2][3]),
    );
    if (flip() * r_cv - r).abs().max() > TOL {
        return Err("rotation differs from F·R_cv of pose_cv".into());
    }
    if !(s.radius > 0.0 && s.nocs_scale > 0.0)
        || s.size.iter().chain(&s.extents).any(|&x| !(x > 0.0))
    {
        return Err(format!(
            "sizes must be positive (radius {}, nocs_scale {}, size {:?}, extents {:?})",
            s.radius, s.nocs_scale, s.size, s.extents
        ));
    }
    let ext = v(s.extents);
    if (ext.norm() - 1.0).abs() > 1e-3 {
        return Err(format!("extents {:?} do not have diagonal 1", s.extents));
    }
    let (radius, oc, centroid) = (f64::from(s.radius), v(s.center), v(s.centroid));
    let t_gl = flip() * t_cv;
    if (centroid + oc * radius - t_gl).norm() > TOL * (1.0 + t_gl.norm()) {
        return Err(
            "center OC does not give back the pose's translation (c + s·OC ≠ F·t_cv)".into()
        );
    }
    let os = ext * (f64::from(s.nocs_scale) / radius);
    if (v(s.size) - os).norm() > TOL * (1.0 + os.norm()) {
        return Err(format!("size {:?} differs from nocs_scale·extents/radius {os:?}", s.size));
    }
    let p = c.points_per_sample;
    let nv = s.num_valid;
    if nv < 1 || nv as usize > p {
        return Err(format!("num_valid {nv} outside 1..={p}"));
    }
    let nv = nv as usize;
    let min_valid = manifest.build.config.instance.min_pixels.min(p);
    if nv < min_valid {
        return Err(format!("num_valid {nv} below instance.min_pixels {min_valid}"));
    }
    let pts: Vec<Vector3<f64>> = s.points.iter().map(|a| v(*a)).collect();
    let mean = pts[..nv].iter().sum::<Vector3<f64>>() / nv as f64;
    let rmax = pts[..nv].iter().map(|q| q.norm()).fold(0.0, f64::max);
    if mean.norm() > TOL || (rmax - 1.0).abs() > TOL {
        return Err(format!(
            "points are not normalized (mean {:.2e}, max radius {rmax})",
            mean.norm()
        ));
    }
    if let Some(j) = (nv..p).find(|&j| s.points[j] != s.points[j % nv]) {
        return Err(format!("point {j} breaks the wrap padding of {nv} distinct points"));
    }
    let d = cat_config.sym_matrix();
    for (j, (q, sc)) in pts.iter().zip(&s.sym_points).enumerate() {
        let want = sym_point(q, &r, &d, &oc);
        if (v(*sc) - want).norm() > TOL * (1.0 + want.norm()) {
            return Err(format!(
                "sym point {j} breaks SC = R·D·Rᵀ·(p − OC) + OC (off by {:.2e})",
                (v(*sc) - want).norm()
            ));
        }
    }
    if s.handle_visible > 1 || (cat != Category::Mug && s.handle_visible != 1) {
        return Err(format!("handle_visible {} for a {cat}", s.handle_visible));
    }
    if s.instance_id == 0 || u32::from(s.instance_id) > manifest.build.objects_per_image[1] {
        return Err(format!(
            "instance id {} outside 1..={}",
            s.instance_id, manifest.build.objects_per_image[1]
        ));
    }
    Ok(())
}
