//! Shard files: at most 4096 samples as one safetensors file (read back
//! through a memory map) plus a JSON-lines sidecar with the model of each
//! sample.
//!
//! Tensors (S samples, P points a sample, little-endian, C order):
//! `points` f32 [S,P,3], `sym_points` f32 [S,P,3], `rotation` f32 [S,3,3],
//! `center` f32 [S,3], `size` f32 [S,3], `centroid` f32 [S,3], `radius`
//! f32 [S], `nocs_scale` f32 [S], `extents` f32 [S,3], `pose_cv` f32
//! [S,4,4], `num_valid` i32 [S], `image_index` u32 [S], `category` u8 [S],
//! `handle_visible` u8 [S], `instance_id` u8 [S]. The header's
//! `__metadata__` has one key, `sarnet`, holding [`ShardMeta`] as JSON.
//! The writer is this module's own (the format is a u64 header length, a
//! JSON header padded with spaces to a multiple of 8, then the data), so
//! the bytes are fully determined by the samples.

use super::error::write_error;
use super::extract::{Sample, SkipCounts};
use super::DatasetError;
use crate::atomic_file::write_atomic;
use crate::Category;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Most samples one shard file holds.
pub const MAX_SAMPLES_PER_SHARD: usize = 4096;

/// Version of the shard and manifest format.
pub const FORMAT_VERSION: u32 = 1;

/// File name of shard file `k`: `shard-00000.safetensors`.
pub fn shard_file_name(k: usize) -> String {
    format!("shard-{k:05}.safetensors")
}

/// File name of the sidecar of shard file `k`: `shard-00000.jsonl`.
pub fn sidecar_file_name(k: usize) -> String {
    format!("shard-{k:05}.jsonl")
}

/// What a shard file says about itself (`__metadata__.sarnet`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardMeta {
    pub format_version: u32,
    /// Index k of the file; it covers images [first_image, first_image + images).
    pub file_index: usize,
    pub first_image: u64,
    pub images: u64,
    pub samples: usize,
    /// Instances of these images that gave no sample, by reason.
    pub skipped: SkipCounts,
    /// SHA-256 (hex) of the sidecar file.
    pub sidecar_sha256: String,
}

/// One sidecar line: the model behind a sample.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SidecarLine {
    pub image_index: u32,
    pub instance_id: u8,
    pub category: Category,
    pub model_id: String,
    /// `procedural:CATEGORY:SEED` or the mesh path relative to the source root.
    pub mesh: String,
}

/// Samples gathered column by column, in shard order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Columns {
    pub points_per_sample: usize,
    pub points: Vec<f32>,
    pub sym_points: Vec<f32>,
    pub rotation: Vec<f32>,
    pub center: Vec<f32>,
    pub size: Vec<f32>,
    pub centroid: Vec<f32>,
    pub radius: Vec<f32>,
    pub nocs_scale: Vec<f32>,
    pub extents: Vec<f32>,
    pub pose_cv: Vec<f32>,
    pub num_valid: Vec<i32>,
    pub image_index: Vec<u32>,
    pub category: Vec<u8>,
    pub handle_visible: Vec<u8>,
    pub instance_id: Vec<u8>,
}

impl Columns {
    /// Empty columns for samples of `points_per_sample` points.
    pub fn new(points_per_sample: usize) -> Columns {
        Columns {
            points_per_sample,
            ..Default::default()
        }
    }

    /// Empty columns with room for `samples` samples.
    pub fn with_capacity(points_per_sample: usize, samples: usize) -> Columns {
        let n = samples;
        Columns {
            points_per_sample,
            points: Vec::with_capacity(n * points_per_sample * 3),
            sym_points: Vec::with_capacity(n * points_per_sample * 3),
            rotation: Vec::with_capacity(n * 9),
            center: Vec::with_capacity(n * 3),
            size: Vec::with_capacity(n * 3),
            centroid: Vec::with_capacity(n * 3),
            radius: Vec::with_capacity(n),
            nocs_scale: Vec::with_capacity(n),
            extents: Vec::with_capacity(n * 3),
            pose_cv: Vec::with_capacity(n * 16),
            num_valid: Vec::with_capacity(n),
            image_index: Vec::with_capacity(n),
            category: Vec::with_capacity(n),
            handle_visible: Vec::with_capacity(n),
            instance_id: Vec::with_capacity(n),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.radius.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    /// Appends a sample (its point count must be `points_per_sample`).
    pub fn push(&mut self, s: &Sample) {
        assert_eq!(s.points.len(), self.points_per_sample, "sample point count");
        self.points.extend(s.points.iter().flatten());
        self.sym_points.extend(s.sym_points.iter().flatten());
        self.rotation.extend(s.rotation.iter().flatten());
        self.center.extend(s.center);
        self.size.extend(s.size);
        self.centroid.extend(s.centroid);
        self.radius.push(s.radius);
        self.nocs_scale.push(s.nocs_scale);
        self.extents.extend(s.extents);
        self.pose_cv.extend(s.pose_cv.iter().flatten());
        self.num_valid.push(s.num_valid);
        self.image_index.push(s.image_index);
        self.category.push(s.category);
        self.handle_visible.push(s.handle_visible);
        self.instance_id.push(s.instance_id);
    }

    /// Sample `i` back as a [`Sample`].
    pub fn sample(&self, i: usize) -> Sample {
        let p = self.points_per_sample;
        let v3 = |v: &[f32], j: usize| -> [f32; 3] { [v[3 * j], v[3 * j + 1], v[3 * j + 2]] };
        Sample {
            points: (0..p).map(|j| v3(&self.points[3 * p * i..], j)).collect(),
            sym_points: (0..p)
                .map(|j| v3(&self.sym_points[3 * p * i..], j))
                .collect(),
            rotation: std::array::from_fn(|r| v3(&self.rotation[9 * i..], r)),
            center: v3(&self.center, i),
            size: v3(&self.size, i),
            centroid: v3(&self.centroid, i),
            radius: self.radius[i],
            category: self.category[i],
            nocs_scale: self.nocs_scale[i],
            extents: v3(&self.extents, i),
            pose_cv: std::array::from_fn(|r| {
                std::array::from_fn(|c| self.pose_cv[16 * i + 4 * r + c])
            }),
            handle_visible: self.handle_visible[i],
            num_valid: self.num_valid[i],
            image_index: self.image_index[i],
            instance_id: self.instance_id[i],
        }
    }
}

/// A tensor's dtype, shape and little-endian bytes (borrowed or produced).
struct TensorOut<'a> {
    name: &'static str,
    dtype: &'static str,
    shape: Vec<usize>,
    data: Data<'a>,
}

enum Data<'a> {
    F32(&'a [f32]),
    I32(&'a [i32]),
    U32(&'a [u32]),
    U8(&'a [u8]),
}

impl Data<'_> {
    fn byte_len(&self) -> usize {
        match self {
            Data::F32(v) => 4 * v.len(),
            Data::I32(v) => 4 * v.len(),
            Data::U32(v) => 4 * v.len(),
            Data::U8(v) => v.len(),
        }
    }

    /// Writes the values little-endian, in blocks.
    fn write(&self, w: &mut impl Write) -> std::io::Result<()> {
        fn blocks<T: Copy, const N: usize>(
            v: &[T],
            le: impl Fn(T) -> [u8; N],
            w: &mut impl Write,
        ) -> std::io::Result<()> {
            let mut buf = Vec::with_capacity(64 * 1024);
            for chunk in v.chunks(16 * 1024) {
                buf.clear();
                chunk.iter().for_each(|&x| buf.extend_from_slice(&le(x)));
                w.write_all(&buf)?;
            }
            Ok(())
        }
        match self {
            Data::F32(v) => blocks(v, f32::to_le_bytes, w),
            Data::I32(v) => blocks(v, i32::to_le_bytes, w),
            Data::U32(v) => blocks(v, u32::to_le_bytes, w),
            Data::U8(v) => w.write_all(v),
        }
    }
}

fn tensors(c: &Columns) -> Vec<TensorOut<'_>> {
    let s = c.len();
    let p = c.points_per_sample;
    let t = |name, dtype, shape: &[usize], data| TensorOut {
        name,
        dtype,
        shape: shape.to_vec(),
        data,
    };
    // Four-byte types first so every tensor stays 4-byte aligned.
    vec![
        t("points", "F32", &[s, p, 3], Data::F32(&c.points)),
        t("sym_points", "F32", &[s, p, 3], Data::F32(&c.sym_points)),
        t("rotation", "F32", &[s, 3, 3], Data::F32(&c.rotation)),
        t("center", "F32", &[s, 3], Data::F32(&c.center)),
        t("size", "F32", &[s, 3], Data::F32(&c.size)),
        t("centroid", "F32", &[s, 3], Data::F32(&c.centroid)),
        t("radius", "F32", &[s], Data::F32(&c.radius)),
        t("nocs_scale", "F32", &[s], Data::F32(&c.nocs_scale)),
        t("extents", "F32", &[s, 3], Data::F32(&c.extents)),
        t("pose_cv", "F32", &[s, 4, 4], Data::F32(&c.pose_cv)),
        t("num_valid", "I32", &[s], Data::I32(&c.num_valid)),
        t("image_index", "U32", &[s], Data::U32(&c.image_index)),
        t("category", "U8", &[s], Data::U8(&c.category)),
        t("handle_visible", "U8", &[s], Data::U8(&c.handle_visible)),
        t("instance_id", "U8", &[s], Data::U8(&c.instance_id)),
    ]
}

/// The safetensors header for these tensors and metadata, padded.
fn header(tensors: &[TensorOut], meta: &ShardMeta) -> Vec<u8> {
    let mut map = serde_json::Map::new();
    let meta_json = serde_json::to_string(meta).expect("metadata serializes");
    map.insert(
        "__metadata__".into(),
        serde_json::json!({ "sarnet": meta_json }),
    );
    let mut offset = 0;
    for t in tensors {
        let end = offset + t.data.byte_len();
        map.insert(t.name.into(), serde_json::json!({ "dtype": t.dtype, "shape": t.shape, "data_offsets": [offset, end] }));
        offset = end;
    }
    let mut bytes = serde_json::to_vec(&serde_json::Value::Object(map)).expect("header serializes");
    bytes.resize(bytes.len().next_multiple_of(8), b' ');
    bytes
}

/// Hex of a SHA-256 digest.
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 (hex) of a file, read in blocks.
pub fn sha256_file(path: &Path) -> Result<String, DatasetError> {
    let mut f = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h).map_err(|e| DatasetError::io(path, e))?;
    Ok(hex(&h.finalize()))
}

/// A writer that hashes what passes through it.
struct Hashing<'w, W: Write> {
    inner: &'w mut W,
    hash: Sha256,
}

impl<W: Write> Write for Hashing<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes a shard file atomically; returns the SHA-256 (hex) of its bytes.
pub fn write_shard(
    path: &Path,
    columns: &Columns,
    meta: &ShardMeta,
) -> Result<String, DatasetError> {
    let tensors = tensors(columns);
    let header = header(&tensors, meta);
    let mut digest = String::new();
    write_atomic(path, |w| {
        let mut h = Hashing {
            inner: w,
            hash: Sha256::new(),
        };
        h.write_all(&(header.len() as u64).to_le_bytes())?;
        h.write_all(&header)?;
        for t in &tensors {
            t.data.write(&mut h)?;
        }
        digest = hex(&h.hash.finalize());
        Ok(())
    })
    .map_err(|e| write_error(path, e))?;
    Ok(digest)
}

/// The sidecar text of a shard (one JSON object a line).
pub fn sidecar_text(lines: &[SidecarLine]) -> String {
    lines
        .iter()
        .map(|l| serde_json::to_string(l).expect("sidecar line serializes") + "\n")
        .collect()
}

/// SHA-256 (hex) of bytes.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// A shard file mapped into memory.
pub struct ShardFile {
    pub path: PathBuf,
    map: memmap2::Mmap,
}

impl ShardFile {
    /// Maps a shard file.
    pub fn open(path: &Path) -> Result<ShardFile, DatasetError> {
        let file = std::fs::File::open(path)
            .map_err(|e| DatasetError::io(path, format!("cannot open shard: {e}")))?;
        // SAFETY: the map is read-only; shard files are written once under a
        // temporary name and renamed, never modified in place.
        let map = unsafe { memmap2::Mmap::map(&file) }
            .map_err(|e| DatasetError::io(path, format!("cannot map shard: {e}")))?;
        Ok(ShardFile {
            path: path.to_path_buf(),
            map,
        })
    }

    /// The raw bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.map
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
        let text = md
            .metadata()
            .as_ref()
            .and_then(|m| m.get("sarnet"))
            .ok_or_else(|| {
                DatasetError::invalid(&self.path, "no sarnet metadata: not a sarnet shard")
            })?;
        serde_json::from_str(text)
            .map_err(|e| DatasetError::invalid(&self.path, format!("bad sarnet metadata: {e}")))
    }

    /// Decodes every tensor, checking names, dtypes and shapes.
    pub fn columns(&self) -> Result<Columns, DatasetError> {
        let st = self.tensors()?;
        let radius = st
            .tensor("radius")
            .map_err(|e| DatasetError::invalid(&self.path, format!("tensor radius: {e}")))?;
        let s = radius.shape().first().copied().unwrap_or(0);
        let points = st
            .tensor("points")
            .map_err(|e| DatasetError::invalid(&self.path, format!("tensor points: {e}")))?;
        let p = points.shape().get(1).copied().unwrap_or(0);
        let mut c = Columns::new(p);
        let empty = Columns::new(p);
        for t in tensors(&empty) {
            let v = st.tensor(t.name).map_err(|e| {
                DatasetError::invalid(&self.path, format!("tensor {}: {e}", t.name))
            })?;
            let mut shape = t.shape.clone();
            shape[0] = s;
            let dtype = format!("{:?}", v.dtype());
            if dtype != t.dtype || v.shape() != shape.as_slice() {
                return Err(DatasetError::invalid(
                    &self.path,
                    format!(
                        "tensor {} is {dtype} {:?}, expected {} {shape:?}",
                        t.name,
                        v.shape(),
                        t.dtype
                    ),
                ));
            }
            let b = v.data();
            let f32s = || {
                b.chunks_exact(4)
                    .map(|x| f32::from_le_bytes([x[0], x[1], x[2], x[3]]))
                    .collect::<Vec<f32>>()
            };
            match t.name {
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
                "num_valid" => {
                    c.num_valid = b
                        .chunks_exact(4)
                        .map(|x| i32::from_le_bytes([x[0], x[1], x[2], x[3]]))
                        .collect()
                }
                "image_index" => {
                    c.image_index = b
                        .chunks_exact(4)
                        .map(|x| u32::from_le_bytes([x[0], x[1], x[2], x[3]]))
                        .collect()
                }
                "category" => c.category = b.to_vec(),
                "handle_visible" => c.handle_visible = b.to_vec(),
                "instance_id" => c.instance_id = b.to_vec(),
                _ => unreachable!(),
            }
        }
        Ok(c)
    }
}

/// Reads a sidecar file.
pub fn read_sidecar(path: &Path) -> Result<Vec<SidecarLine>, DatasetError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DatasetError::io(path, format!("cannot read sidecar: {e}")))?;
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| DatasetError::invalid(path, format!("line {}: {e}", i + 1)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::extract::empty_skip_counts;

    fn sample(i: u32, p: usize) -> Sample {
        let f = i as f32;
        Sample {
            points: (0..p).map(|j| [f, j as f32, -1.0]).collect(),
            sym_points: (0..p).map(|j| [-f, j as f32, 1.0]).collect(),
            rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            center: [0.1, 0.2, f],
            size: [0.5, 0.6, 0.7],
            centroid: [0.0, 0.0, -1.0],
            radius: 0.05 + f,
            category: (i % 6) as u8,
            nocs_scale: 0.15,
            extents: [0.5, 0.6, 0.62],
            pose_cv: [
                [1.0, 0.0, 0.0, 0.1],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 1.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
            handle_visible: 1,
            num_valid: p as i32 - 1,
            image_index: 10 + i,
            instance_id: 1 + i as u8,
        }
    }

    #[test]
    fn shards_round_trip_and_hash_their_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = Columns::new(4);
        for i in 0..3 {
            c.push(&sample(i, 4));
        }
        let meta = ShardMeta {
            format_version: 1,
            file_index: 2,
            first_image: 10,
            images: 5,
            samples: 3,
            skipped: empty_skip_counts(),
            sidecar_sha256: "ab".into(),
        };
        let path = dir.path().join(shard_file_name(2));
        let sha = write_shard(&path, &c, &meta).unwrap();
        assert_eq!(sha, sha256_file(&path).unwrap());
        let f = ShardFile::open(&path).unwrap();
        assert_eq!(f.meta().unwrap(), meta);
        let back = f.columns().unwrap();
        assert_eq!(back, c);
        assert_eq!(back.sample(1), sample(1, 4));
        // The safetensors crate agrees on names, dtypes and shapes.
        let st = f.tensors().unwrap();
        assert_eq!(st.len(), 15);
        assert_eq!(st.tensor("pose_cv").unwrap().shape(), &[3, 4, 4]);
        assert_eq!(
            format!("{:?}", st.tensor("image_index").unwrap().dtype()),
            "U32"
        );
        // Same samples, same bytes.
        let again = dir.path().join("again.safetensors");
        assert_eq!(write_shard(&again, &c, &meta).unwrap(), sha);
        // An empty shard is still valid.
        let empty = dir.path().join("empty.safetensors");
        write_shard(&empty, &Columns::new(4), &ShardMeta { samples: 0, ..meta }).unwrap();
        assert_eq!(ShardFile::open(&empty).unwrap().columns().unwrap().len(), 0);
        // Garbage is named.
        std::fs::write(dir.path().join("bad.safetensors"), b"12345678junk").unwrap();
        let e = ShardFile::open(&dir.path().join("bad.safetensors"))
            .unwrap()
            .columns()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.safetensors") && e.contains("not a safetensors file"),
            "{e}"
        );
    }

    #[test]
    fn sidecars_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let lines = vec![SidecarLine {
            image_index: 3,
            instance_id: 2,
            category: Category::Mug,
            model_id: "proc_mug_00000004".into(),
            mesh: "procedural:mug:4".into(),
        }];
        let p = dir.path().join("s.jsonl");
        std::fs::write(&p, sidecar_text(&lines)).unwrap();
        assert_eq!(read_sidecar(&p).unwrap(), lines);
        assert!(sidecar_text(&lines)
            .starts_with("{\"image_index\":3,\"instance_id\":2,\"category\":\"mug\""));
    }
}
