//! Reader of the training dataset: memory-mapped safetensors shards listed in `manifest.json`,
//! plus the six 36-point category templates.
//!
//! Layout of a dataset folder `DIR`:
//!
//! * `DIR/manifest.json`: `{"shards": [{"file": "shard-00000.safetensors", "sha256": "…",
//!   "samples": 1000}, …], …}`. `file` (alias `path`) is relative to `DIR`; `samples`
//!   (alias `count`) is optional and checked when given; other keys are ignored.
//! * each shard holds, for its S samples: `points` f32 `[S, P, 3]` (P ≥ the points drawn per
//!   sample, 2048 from the builder), `sym_points` f32 `[S, P, 3]`, `rotation` f32 `[S, 3, 3]`
//!   (R_GL), `center` f32 `[S, 3]` (OC), `size` f32 `[S, 3]` (OS) and `category` integer
//!   `[S]` (0..=5); other tensors are ignored.
//! * templates: `DIR/templates/{category}_fps_36_normalized.obj`, `DIR/templates/{category}.obj`
//!   or `DIR/{category}_fps_36_normalized.obj` (first found), 36 `v x y z` lines each.
//!
//! Shards are checked against their SHA-256 when opened. Samples are checked (finite values,
//! category in range) when read; every error names the shard and the sample.

use std::path::{Path, PathBuf};

use memmap2::Mmap;
use safetensors::{Dtype, SafeTensors};
use serde::Deserialize;
use sha2::{Digest, Sha256};

use crate::model::architecture::TEMPLATE_POINTS;
use crate::model::error::{Error, Result};
use crate::model::layers::CATEGORIES;

/// Category names in index order (spec §1.2).
pub const CATEGORY_NAMES: [&str; CATEGORIES] = ["bottle", "bowl", "camera", "can", "laptop", "mug"];

#[derive(Debug, Deserialize)]
struct Manifest {
    shards: Vec<ManifestShard>,
}

#[derive(Debug, Deserialize)]
struct ManifestShard {
    #[serde(alias = "path")]
    file: String,
    sha256: String,
    #[serde(default, alias = "count")]
    samples: Option<usize>,
}

/// Where one tensor's bytes lie in a shard.
#[derive(Debug, Clone, Copy)]
struct Slot {
    start: usize,
    dtype: Dtype,
}

/// One memory-mapped shard.
#[derive(Debug)]
struct Shard {
    path: PathBuf,
    map: Mmap,
    samples: usize,
    stored_points: usize,
    points: Slot,
    sym_points: Slot,
    rotation: Slot,
    center: Slot,
    size: Slot,
    category: Slot,
}

/// One training sample, copied out of its shard.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `[P, 3]` observed cloud in frame P.
    pub points: Vec<f32>,
    /// `[P, 3]` ground-truth symmetric cloud.
    pub sym_points: Vec<f32>,
    /// R_GL, row-major.
    pub rotation: [f32; 9],
    /// Object centre OC.
    pub center: [f32; 3],
    /// Object size OS.
    pub size: [f32; 3],
    /// Category index 0..=5.
    pub category: usize,
}

/// What evaluation needs of a sample beyond the training targets: the normalisation frame
/// of its cloud and the ground-truth pose, size and image it came from (tensors `centroid`,
/// `radius`, `pose_cv`, `nocs_scale`, `extents`, `handle_visible`, `image_index`,
/// `instance_id` of the builder's shards).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// Centroid `c` of the observed cloud, GL metres.
    pub centroid: [f32; 3],
    /// Max radius `s` of the observed cloud about `c`, metres.
    pub radius: f32,
    /// Object to OpenCV camera, unit-scale rotation and metres, row-major 4x4.
    pub pose_cv: [f32; 16],
    /// Metric NOCS scale (bounding-box diagonal), metres.
    pub nocs_scale: f32,
    /// Extents of the NOCS-normalised model along the object axes.
    pub extents: [f32; 3],
    /// Whether a mug's handle is visible (always true for other categories).
    pub handle_visible: bool,
    /// Image the instance was rendered in.
    pub image_index: u32,
    /// Instance id in that image's mask.
    pub instance_id: u8,
}

/// An opened dataset: shards, templates and the global sample index.
#[derive(Debug)]
pub struct Dataset {
    dir: PathBuf,
    shards: Vec<Shard>,
    /// Cumulative sample counts: shard `i` holds global samples `starts[i]..starts[i + 1]`.
    starts: Vec<usize>,
    templates: [[[f32; 3]; TEMPLATE_POINTS]; CATEGORIES],
    stored_points: usize,
}

impl Dataset {
    /// Opens `dir`: reads the manifest, verifies and maps every shard, checks tensor names,
    /// dtypes and shapes, and reads the templates.
    pub fn open(dir: &Path) -> Result<Self> {
        let manifest_path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&manifest_path).map_err(Error::io(&manifest_path))?;
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::format(&manifest_path, format!("invalid manifest: {e}")))?;
        if manifest.shards.is_empty() {
            return Err(Error::format(
                &manifest_path,
                "the manifest lists no shards",
            ));
        }
        let mut shards = Vec::with_capacity(manifest.shards.len());
        let mut starts = vec![0];
        for entry in &manifest.shards {
            let shard = Shard::open(&dir.join(&entry.file), entry)?;
            starts.push(starts.last().unwrap() + shard.samples);
            shards.push(shard);
        }
        let stored_points = shards[0].stored_points;
        if let Some(s) = shards.iter().find(|s| s.stored_points != stored_points) {
            return Err(Error::format(
                &s.path,
                format!(
                    "stores {} points per sample; the first shard stores {stored_points}",
                    s.stored_points
                ),
            ));
        }
        let templates = read_templates(dir)?;
        Ok(Dataset {
            dir: dir.to_path_buf(),
            shards,
            starts,
            templates,
            stored_points,
        })
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        *self.starts.last().unwrap()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Points stored per sample (P).
    pub fn stored_points(&self) -> usize {
        self.stored_points
    }

    /// The template of a category.
    pub fn template(&self, category: usize) -> &[[f32; 3]; TEMPLATE_POINTS] {
        &self.templates[category]
    }

    /// The shard file and in-shard index of global sample `index` (clamped to the last
    /// sample).
    pub fn locate(&self, index: usize) -> (&Path, usize) {
        let index = index.min(self.len().saturating_sub(1));
        let shard = (self.starts.partition_point(|&s| s <= index) - 1).min(self.shards.len() - 1);
        (&self.shards[shard].path, index - self.starts[shard])
    }

    /// Reads global sample `index`, checking its values.
    pub fn sample(&self, index: usize) -> Result<Sample> {
        let (shard, in_shard) = self.shard_of(index)?;
        shard.sample(in_shard)
    }

    /// The shard holding global sample `index` and the index inside it.
    fn shard_of(&self, index: usize) -> Result<(&Shard, usize)> {
        if index >= self.len() {
            return Err(Error::Invalid(format!(
                "{}: sample {index} does not exist ({} samples)",
                self.dir.display(),
                self.len()
            )));
        }
        let shard_index = self.starts.partition_point(|&s| s <= index) - 1;
        Ok((&self.shards[shard_index], index - self.starts[shard_index]))
    }

    /// Reads the evaluation ground truth of global sample `index`. Fails with a message
    /// naming the shard when it lacks the tensors (a dataset not made by `sarnet dataset
    /// build`) or holds non-finite values.
    pub fn ground_truth(&self, index: usize) -> Result<GroundTruth> {
        let (shard, in_shard) = self.shard_of(index)?;
        shard.ground_truth(in_shard)
    }
}

impl Shard {
    fn open(path: &Path, entry: &ManifestShard) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            message: format!("shard listed in the manifest cannot be opened: {e}"),
        })?;
        // SAFETY: the shard is opened read-only; the dataset is not modified while training
        // (a changed file is caught by the checksum at the next open).
        let map = unsafe { Mmap::map(&file) }.map_err(Error::io(path))?;
        let digest = hex(&Sha256::digest(&map[..]));
        if !digest.eq_ignore_ascii_case(entry.sha256.trim()) {
            return Err(Error::format(
                path,
                format!(
                    "SHA-256 mismatch: manifest says {}, file has {digest}",
                    entry.sha256
                ),
            ));
        }
        let st = SafeTensors::deserialize(&map)
            .map_err(|e| Error::format(path, format!("not a valid safetensors shard: {e}")))?;
        let slot = |name: &str,
                    dtypes: &[Dtype],
                    shape_tail: &[Option<usize>]|
         -> Result<(Slot, Vec<usize>)> {
            let view = st
                .tensor(name)
                .map_err(|_| Error::format(path, format!("missing tensor `{name}`")))?;
            if !dtypes.contains(&view.dtype()) {
                return Err(Error::format(
                    path,
                    format!(
                        "tensor `{name}` has dtype {:?}, expected one of {dtypes:?}",
                        view.dtype()
                    ),
                ));
            }
            let shape = view.shape().to_vec();
            let ok = shape.len() == 1 + shape_tail.len()
                && shape[1..]
                    .iter()
                    .zip(shape_tail)
                    .all(|(a, e)| e.is_none_or(|e| e == *a));
            if !ok {
                return Err(Error::format(
                    path,
                    format!("tensor `{name}` has shape {shape:?}, expected [S, {shape_tail:?}]"),
                ));
            }
            let start = view.data().as_ptr() as usize - map.as_ptr() as usize;
            Ok((
                Slot {
                    start,
                    dtype: view.dtype(),
                },
                shape,
            ))
        };
        let f32_only = [Dtype::F32];
        let (points, p_shape) = slot("points", &f32_only, &[None, Some(3)])?;
        let samples = p_shape[0];
        let stored_points = p_shape[1];
        let (sym_points, _) = slot("sym_points", &f32_only, &[Some(stored_points), Some(3)])?;
        let (rotation, _) = slot("rotation", &f32_only, &[Some(3), Some(3)])?;
        let (center, _) = slot("center", &f32_only, &[Some(3)])?;
        let (size, _) = slot("size", &f32_only, &[Some(3)])?;
        let (category, _) = slot(
            "category",
            &[
                Dtype::U8,
                Dtype::I8,
                Dtype::I16,
                Dtype::U16,
                Dtype::I32,
                Dtype::U32,
                Dtype::I64,
            ],
            &[],
        )?;
        for name in ["sym_points", "rotation", "center", "size", "category"] {
            let n = st.tensor(name).expect("checked above").shape()[0];
            if n != samples {
                return Err(Error::format(
                    path,
                    format!("tensor `{name}` has {n} samples, `points` has {samples}"),
                ));
            }
        }
        if let Some(expected) = entry.samples {
            if expected != samples {
                return Err(Error::format(
                    path,
                    format!("holds {samples} samples, the manifest says {expected}"),
                ));
            }
        }
        Ok(Shard {
            path: path.to_path_buf(),
            map,
            samples,
            stored_points,
            points,
            sym_points,
            rotation,
            center,
            size,
            category,
        })
    }

    fn f32s(&self, slot: Slot, sample: usize, per_sample: usize) -> Vec<f32> {
        let start = slot.start + sample * per_sample * 4;
        self.map[start..start + per_sample * 4]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    }

    fn category(&self, sample: usize) -> i64 {
        let size = self.category.dtype.bitsize() / 8;
        let start = self.category.start + sample * size;
        let b = &self.map[start..start + size];
        match self.category.dtype {
            Dtype::U8 => b[0] as i64,
            Dtype::I8 => b[0] as i8 as i64,
            Dtype::I16 => i16::from_le_bytes([b[0], b[1]]) as i64,
            Dtype::U16 => u16::from_le_bytes([b[0], b[1]]) as i64,
            Dtype::I32 => i32::from_le_bytes(b.try_into().expect("4 bytes")) as i64,
            Dtype::U32 => u32::from_le_bytes(b.try_into().expect("4 bytes")) as i64,
            _ => i64::from_le_bytes(b.try_into().expect("8 bytes")),
        }
    }

    fn ground_truth(&self, sample: usize) -> Result<GroundTruth> {
        let st = SafeTensors::deserialize(&self.map).map_err(|e| {
            Error::format(&self.path, format!("not a valid safetensors shard: {e}"))
        })?;
        let read = |name: &str, per_sample: usize| -> Result<Vec<f64>> {
            let view = st.tensor(name).map_err(|_| {
                Error::format(
                    &self.path,
                    format!(
                        "missing tensor `{name}`: evaluation needs the ground truth that \
                         `sarnet dataset build` stores"
                    ),
                )
            })?;
            let width = match view.dtype() {
                Dtype::F32 | Dtype::I32 | Dtype::U32 => 4,
                Dtype::U8 => 1,
                other => {
                    return Err(Error::format(
                        &self.path,
                        format!("tensor `{name}` has unsupported dtype {other:?}"),
                    ))
                }
            };
            let data = view.data();
            if view.shape().first() != Some(&self.samples)
                || data.len() != self.samples * per_sample * width
            {
                return Err(Error::format(
                    &self.path,
                    format!(
                        "tensor `{name}` has shape {:?}, expected [{}, {per_sample}]",
                        view.shape(),
                        self.samples
                    ),
                ));
            }
            let bytes = &data[sample * per_sample * width..(sample + 1) * per_sample * width];
            Ok(match view.dtype() {
                Dtype::U8 => bytes.iter().map(|&b| b as f64).collect(),
                dtype => bytes
                    .chunks_exact(4)
                    .map(|b| {
                        let b = [b[0], b[1], b[2], b[3]];
                        match dtype {
                            Dtype::F32 => f32::from_le_bytes(b) as f64,
                            Dtype::I32 => i32::from_le_bytes(b) as f64,
                            _ => u32::from_le_bytes(b) as f64,
                        }
                    })
                    .collect(),
            })
        };
        let f32s = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect::<Vec<f32>>();
        let centroid = f32s(read("centroid", 3)?);
        let radius = read("radius", 1)?[0] as f32;
        let pose_cv = f32s(read("pose_cv", 16)?);
        let nocs_scale = read("nocs_scale", 1)?[0] as f32;
        let extents = f32s(read("extents", 3)?);
        let handle_visible = read("handle_visible", 1)?[0] != 0.0;
        let image_index = read("image_index", 1)?[0] as u32;
        let instance_id = read("instance_id", 1)?[0] as u8;
        let finite = centroid
            .iter()
            .chain(&pose_cv)
            .chain(&extents)
            .chain([&radius, &nocs_scale])
            .all(|v| v.is_finite());
        if !finite || radius <= 0.0 {
            return Err(Error::Sample {
                shard: self.path.clone(),
                sample,
                message: "non-finite or non-positive ground truth (centroid, radius, pose_cv, \
                          nocs_scale or extents)"
                    .into(),
            });
        }
        Ok(GroundTruth {
            centroid: centroid.try_into().expect("3 values"),
            radius,
            pose_cv: pose_cv.try_into().expect("16 values"),
            nocs_scale,
            extents: extents.try_into().expect("3 values"),
            handle_visible,
            image_index,
            instance_id,
        })
    }

    fn sample(&self, sample: usize) -> Result<Sample> {
        let bad = |message: String| Error::Sample {
            shard: self.path.clone(),
            sample,
            message,
        };
        let p = self.stored_points * 3;
        let points = self.f32s(self.points, sample, p);
        let sym_points = self.f32s(self.sym_points, sample, p);
        let rotation = self.f32s(self.rotation, sample, 9);
        let center = self.f32s(self.center, sample, 3);
        let size = self.f32s(self.size, sample, 3);
        for (name, values) in [
            ("points", &points),
            ("sym_points", &sym_points),
            ("rotation", &rotation),
            ("center", &center),
            ("size", &size),
        ] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "`{name}` has a non-finite value ({}) at flat index {i}",
                    values[i]
                )));
            }
        }
        let category = self.category(sample);
        if !(0..CATEGORIES as i64).contains(&category) {
            return Err(bad(format!(
                "`category` is {category}; categories are 0..=5"
            )));
        }
        Ok(Sample {
            points,
            sym_points,
            rotation: rotation.try_into().expect("9 values"),
            center: center.try_into().expect("3 values"),
            size: size.try_into().expect("3 values"),
            category: category as usize,
        })
    }
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of a file, as lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(Error::io(path))?;
    Ok(hex(&Sha256::digest(&bytes)))
}

/// Reads the six templates of a dataset folder (`DIR/templates/…`) or of a folder of
/// `{category}_fps_36_normalized.obj` files.
pub fn read_templates(dir: &Path) -> Result<[[[f32; 3]; TEMPLATE_POINTS]; CATEGORIES]> {
    let mut out = [[[0.0f32; 3]; TEMPLATE_POINTS]; CATEGORIES];
    for (c, name) in CATEGORY_NAMES.iter().enumerate() {
        let candidates = [
            dir.join("templates")
                .join(format!("{name}_fps_36_normalized.obj")),
            dir.join("templates").join(format!("{name}.obj")),
            dir.join(format!("{name}_fps_36_normalized.obj")),
        ];
        let path = candidates.iter().find(|p| p.is_file()).ok_or_else(|| {
            Error::format(
                dir,
                format!(
                    "no template for `{name}`: looked for {}",
                    candidates
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        out[c] = read_template_obj(path)?;
    }
    Ok(out)
}

/// Reads a 36-point template: the `v x y z` lines of an OBJ file (other lines ignored).
pub fn read_template_obj(path: &Path) -> Result<[[f32; 3]; TEMPLATE_POINTS]> {
    let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
    let mut points = Vec::with_capacity(TEMPLATE_POINTS);
    for (line_no, line) in text.lines().enumerate() {
        let mut fields = line.split_whitespace();
        if fields.next() != Some("v") {
            continue;
        }
        let xyz: Vec<f32> = fields
            .take(3)
            .map(|f| f.parse::<f32>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::format(path, format!("line {}: bad vertex: {e}", line_no + 1)))?;
        if xyz.len() != 3 || xyz.iter().any(|v| !v.is_finite()) {
            return Err(Error::format(
                path,
                format!("line {}: a vertex needs 3 finite numbers", line_no + 1),
            ));
        }
        points.push([xyz[0], xyz[1], xyz[2]]);
    }
    points.try_into().map_err(|p: Vec<[f32; 3]>| {
        Error::format(
            path,
            format!("has {} vertices; a template has {TEMPLATE_POINTS}", p.len()),
        )
    })
}
