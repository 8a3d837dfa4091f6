//! Reading shard files: a read-only memory map whose header is checked
//! once against the tensor table (names, dtypes, shapes), then samples are
//! decoded one at a time (training and evaluation) or all at once
//! (`check`, `preview`).

use super::columns::{tensor_table, Columns, PointCounts, TensorSpec};
use super::hash::hex;
use super::sample::Sample;
use super::shard::ShardMeta;
use crate::dataset::geometry::rotation_error;
use crate::dataset::DatasetError;
use crate::Category;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A shard file mapped into memory, its tensors located.
pub struct ShardFile {
    pub path: PathBuf,
    map: memmap2::Mmap,
    samples: usize,
    points: PointCounts,
    /// The shard's tensors in file order ([`tensor_table`]).
    table: Vec<TensorSpec>,
    /// Byte offset of each tensor of `table` in the map.
    offsets: Vec<usize>,
}

impl std::fmt::Debug for ShardFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShardFile")
            .field("path", &self.path)
            .field("samples", &self.samples)
            .field("points", &self.points)
            .finish()
    }
}

impl ShardFile {
    /// Maps a shard file and checks that it holds every tensor of the
    /// format with its dtype and shape (the segmentation tensors all or none).
    pub fn open(path: &Path) -> Result<ShardFile, DatasetError> {
        let file = crate::input_file::open_regular(path).map_err(|e| {
            let e = crate::atomic_file::without_path(path, e);
            DatasetError::io(path, format!("cannot open shard: {e}"))
        })?;
        // SAFETY: the map is read-only; shard files are written once under a
        // temporary name and renamed, never modified in place.
        let map = unsafe { memmap2::Mmap::map(&file) }
            .map_err(|e| DatasetError::io(path, format!("cannot map shard: {e}")))?;
        let bad = |m: String| DatasetError::invalid(path, m);
        let (samples, points, table, offsets) = {
            let st = safetensors::SafeTensors::deserialize(&map)
                .map_err(|e| bad(format!("not a safetensors file: {e}")))?;
            let shape_of = |name: &str, axis: usize| -> Result<usize, DatasetError> {
                let v = st.tensor(name).map_err(|e| bad(format!("tensor {name}: {e}")))?;
                Ok(v.shape().get(axis).copied().unwrap_or(0))
            };
            let s = shape_of("radius", 0)?;
            let segmentation = st.names().contains(&"seg_points");
            let p = PointCounts {
                sample: shape_of("points", 1)?,
                segmentation: if segmentation { shape_of("seg_points", 1)? } else { 0 },
            };
            let table = tensor_table(segmentation);
            let mut offsets = vec![0usize; table.len()];
            for (t, offset) in table.iter().zip(&mut offsets) {
                let v = st.tensor(t.name).map_err(|e| bad(format!("tensor {}: {e}", t.name)))?;
                let shape = t.shape(s, p);
                let dtype = format!("{:?}", v.dtype());
                if dtype != t.dtype.name() || v.shape() != shape.as_slice() {
                    return Err(bad(format!(
                        "tensor {} is {dtype} {:?}, expected {} {shape:?}",
                        t.name,
                        v.shape(),
                        t.dtype.name()
                    )));
                }
                *offset = v.data().as_ptr() as usize - map.as_ptr() as usize;
            }
            if st.len() != table.len() {
                let known: Vec<&str> = table.iter().map(|t| t.name).collect();
                let extra: Vec<&str> =
                    st.names().into_iter().filter(|n| !known.contains(n)).collect();
                return Err(bad(format!("unexpected tensors: {}", extra.join(", "))));
            }
            (s, p, table, offsets)
        };
        Ok(ShardFile { path: path.to_path_buf(), map, samples, points, table, offsets })
    }

    /// [`ShardFile::open`], after checking the file's SHA-256 against the
    /// one the manifest records.
    pub fn open_verified(path: &Path, sha256: &str) -> Result<ShardFile, DatasetError> {
        let shard = ShardFile::open(path)?;
        let digest = hex(&Sha256::digest(shard.bytes()));
        if !digest.eq_ignore_ascii_case(sha256.trim()) {
            return Err(DatasetError::invalid(
                path,
                format!("SHA-256 mismatch: the manifest says {sha256}, the file has {digest}"),
            ));
        }
        Ok(shard)
    }

    /// The raw bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }

    /// Samples in the file.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// Whether the file holds no sample.
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// Points stored per sample (P).
    pub fn points_per_sample(&self) -> usize {
        self.points.sample
    }

    /// Segmentation points per sample (Q); 0 when the shard has no
    /// segmentation fields.
    pub fn seg_points_per_sample(&self) -> usize {
        self.points.segmentation
    }

    /// The parsed safetensors view.
    pub fn tensors(&self) -> Result<safetensors::SafeTensors<'_>, DatasetError> {
        safetensors::SafeTensors::deserialize(&self.map)
            .map_err(|e| DatasetError::invalid(&self.path, format!("not a safetensors file: {e}")))
    }

    /// The shard's own metadata.
    pub fn meta(&self) -> Result<ShardMeta, DatasetError> {
        let (_, md) = safetensors::SafeTensors::read_metadata(&self.map).map_err(|e| {
            DatasetError::invalid(&self.path, format!("not a safetensors file: {e}"))
        })?;
        let text = md.metadata().as_ref().and_then(|m| m.get("sarnet")).ok_or_else(|| {
            DatasetError::invalid(&self.path, "no sarnet metadata: not a sarnet shard")
        })?;
        serde_json::from_str(text)
            .map_err(|e| DatasetError::invalid(&self.path, format!("bad sarnet metadata: {e}")))
    }

    /// The bytes of tensor `t` (index into the shard's table) for samples
    /// `first..first + count`.
    fn raw(&self, t: usize, first: usize, count: usize) -> &[u8] {
        let spec = &self.table[t];
        let per = spec.per_sample(self.points) * spec.dtype.width();
        let start = self.offsets[t] + first * per;
        &self.map[start..start + count * per]
    }

    /// The 4-byte values of tensor `t` for samples `first..first + count`.
    fn words<T>(&self, t: usize, first: usize, count: usize, le: fn([u8; 4]) -> T) -> Vec<T> {
        assert_eq!(self.table[t].dtype.width(), 4);
        self.raw(t, first, count).chunks_exact(4).map(|x| le([x[0], x[1], x[2], x[3]])).collect()
    }

    /// Samples `first..first + count` as columns.
    fn columns_of(&self, first: usize, count: usize) -> Columns {
        let mut c = Columns::new(self.points.sample).with_segmentation(self.points.segmentation);
        for (t, spec) in self.table.iter().enumerate() {
            let f32s = || self.words(t, first, count, f32::from_le_bytes);
            match spec.name {
                "points" => c.points = f32s(),
                "sym_points" => c.sym_points = f32s(),
                "rotation" => c.rotation = f32s(),
                "center" => c.center = f32s(),
                "size" => c.size = f32s(),
                "centroid" => c.centroid = f32s(),
                "radius" => c.radius = f32s(),
                "nocs_scale" => c.nocs_scale = f32s(),
                "extents" => c.extents = f32s(),
                "pose_cv" => c.pose_cv = f32s(),
                "num_valid" => c.num_valid = self.words(t, first, count, i32::from_le_bytes),
                "image_index" => c.image_index = self.words(t, first, count, u32::from_le_bytes),
                "category" => c.category = self.raw(t, first, count).to_vec(),
                "handle_visible" => c.handle_visible = self.raw(t, first, count).to_vec(),
                "instance_id" => c.instance_id = self.raw(t, first, count).to_vec(),
                "seg_points" => c.seg_points = f32s(),
                "seg_centroid" => c.seg_centroid = f32s(),
                "seg_radius" => c.seg_radius = f32s(),
                "seg_labels" => c.seg_labels = self.raw(t, first, count).to_vec(),
                other => unreachable!("tensor {other} has no column"),
            }
        }
        c
    }

    /// Decodes every sample.
    pub fn columns(&self) -> Result<Columns, DatasetError> {
        Ok(self.columns_of(0, self.samples))
    }

    /// Decodes sample `i`, checking that its values can be trained and
    /// evaluated on: finite numbers, a known category, a positive radius, a
    /// rotation that is orthonormal with determinant 1 (within 1e-3), and
    /// `0 < num_valid <= points`.
    /// Errors name the file, the sample and the tensor.
    pub fn sample(&self, i: usize) -> Result<Sample, DatasetError> {
        if i >= self.samples {
            return Err(DatasetError::invalid(
                &self.path,
                format!("sample {i} does not exist ({} samples)", self.samples),
            ));
        }
        let c = self.columns_of(i, 1);
        let bad =
            |message: String| DatasetError::Sample { path: self.path.clone(), sample: i, message };
        // Checked on the decoded columns, before they are regrouped into points.
        for (name, values) in c.f32_columns() {
            if let Some(j) = values.iter().position(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "`{name}` has a non-finite value ({}) at flat index {j}",
                    values[j]
                )));
            }
        }
        let s = c.sample(0);
        if Category::from_index(usize::from(s.category)).is_none() {
            return Err(bad(format!("`category` is {}; categories are 0..=5", s.category)));
        }
        if s.radius <= 0.0 {
            return Err(bad(format!("`radius` is {}; it must be positive", s.radius)));
        }
        if let Some(why) = rotation_problem(&s.rotation) {
            return Err(bad(format!("`rotation` {:?} is not a rotation: {why}", s.rotation)));
        }
        if s.num_valid <= 0 || s.num_valid as usize > self.points.sample {
            return Err(bad(format!(
                "`num_valid` is {}; it must be in 1..={} (the points a sample stores)",
                s.num_valid, self.points.sample
            )));
        }
        if let Some(g) = &s.segmentation {
            if g.radius <= 0.0 {
                return Err(bad(format!("`seg_radius` is {}; it must be positive", g.radius)));
            }
            if let Some(j) = g.labels.iter().position(|&l| l > 1) {
                return Err(bad(format!(
                    "`seg_labels[{j}]` is {}; labels are 0 or 1",
                    g.labels[j]
                )));
            }
        }
        Ok(s)
    }
}

/// Tolerance of the rotation check (stored as f32, made in f64).
const ROTATION_TOL: f64 = 1e-3;

/// Why `r` is not a rotation (R·Rᵀ = I and det R = 1 within
/// [`ROTATION_TOL`]), or None.
fn rotation_problem(r: &[[f32; 3]; 3]) -> Option<String> {
    let m = nalgebra::Matrix3::from_fn(|i, j| f64::from(r[i][j]));
    let (orthogonality, det) = rotation_error(&m);
    if orthogonality > ROTATION_TOL {
        return Some(format!("|R·Rᵀ − I| = {orthogonality:.2e}"));
    }
    (det > ROTATION_TOL).then(|| format!("determinant {:.6}, expected 1", m.determinant()))
}
