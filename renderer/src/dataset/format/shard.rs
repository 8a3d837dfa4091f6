//! Shard files: at most 4096 samples as one safetensors file plus a
//! JSON-lines sidecar with the model of each sample; this module writes
//! them (`shard_file` reads them back).
//!
//! Tensors (S samples, P points a sample, little-endian, C order):
//! `points` f32 [S,P,3], `sym_points` f32 [S,P,3], `rotation` f32 [S,3,3],
//! `center` f32 [S,3], `size` f32 [S,3], `centroid` f32 [S,3], `radius`
//! f32 [S], `nocs_scale` f32 [S], `extents` f32 [S,3], `pose_cv` f32
//! [S,4,4], `num_valid` i32 [S], `image_index` u32 [S], `category` u8 [S],
//! `handle_visible` u8 [S], `instance_id` u8 [S] (the table is
//! [`TENSORS`](super::columns::TENSORS)); sets built with `--segmentation` add `seg_points` f32
//! [S,Q,3], `seg_centroid` f32 [S,3], `seg_radius` f32 [S] and
//! `seg_labels` u8 [S,Q] (Q segmentation points a sample, file order in
//! [`tensor_table`]). The header's `__metadata__` has one key, `sarnet`,
//! holding [`ShardMeta`] as JSON. The writer is this module's own (the
//! format is a u64 header length, a JSON header padded with spaces to a
//! multiple of 8, then the data), so the bytes are fully determined by the
//! samples.

use super::columns::{tensor_table, Columns};
use super::hash::{hex, sha256_bytes, sha256_file};
use super::sample::SkipCounts;
use super::{checksum_file_name, shard_file_name, sidecar_file_name, FORMAT_VERSION};
use crate::atomic_file::{write_atomic, write_bytes_atomic};
use crate::dataset::error::write_error;
use crate::dataset::DatasetError;
use crate::Category;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::Path;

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
    /// [`BuildParams::build_id`](super::manifest::BuildParams::build_id) of
    /// the build that wrote the file (empty in files of generator version 1).
    #[serde(default)]
    pub build_id: String,
}

/// What a shard file records besides its samples and its sidecar.
#[derive(Debug, Clone)]
pub struct ShardInfo {
    pub file_index: usize,
    pub first_image: u64,
    pub images: u64,
    pub skipped: SkipCounts,
    pub build_id: String,
}

/// Writes shard file `k` of `dir` whole: the sidecar, then the shard file,
/// then its checksum record `shard-NNNNN.sha256` (`sha256sum` format), each
/// atomically. A shard counts as finished only when its record exists and
/// matches, so an interrupted write is redone. Returns the shard's SHA-256.
pub fn write_shard_files(
    dir: &Path,
    info: ShardInfo,
    columns: &Columns,
    lines: &[SidecarLine],
) -> Result<String, DatasetError> {
    let k = info.file_index;
    let sidecar = sidecar_text(lines);
    let sidecar_path = dir.join(sidecar_file_name(k));
    write_bytes_atomic(&sidecar_path, sidecar.as_bytes())
        .map_err(|e| write_error(&sidecar_path, e))?;
    let meta = ShardMeta {
        format_version: FORMAT_VERSION,
        file_index: k,
        first_image: info.first_image,
        images: info.images,
        samples: columns.len(),
        skipped: info.skipped,
        sidecar_sha256: sha256_bytes(sidecar.as_bytes()),
        build_id: info.build_id,
    };
    let sha = write_shard(&dir.join(shard_file_name(k)), columns, &meta)?;
    let record = dir.join(checksum_file_name(k));
    write_bytes_atomic(&record, format!("{sha}  {}\n", shard_file_name(k)).as_bytes())
        .map_err(|e| write_error(&record, e))?;
    Ok(sha)
}

/// The SHA-256 recorded when shard `k` of `dir` was written, or None when
/// there is no (readable, well-formed) record: the shard is unfinished.
pub fn recorded_checksum(dir: &Path, k: usize) -> Option<String> {
    let text = crate::input_file::read_text(&dir.join(checksum_file_name(k))).ok()?;
    let (sha, name) = text.trim_end().split_once("  ")?;
    (name == shard_file_name(k) && sha.len() == 64 && sha.bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| sha.to_string())
}

/// Checks a finished shard `k` of `dir` against its checksum record and
/// `build_id`: what a resumed build or a merge does before counting it as
/// done. Returns its SHA-256, or what is wrong.
pub fn verify_finished_shard(dir: &Path, k: usize, build_id: &str) -> Result<String, String> {
    let path = dir.join(shard_file_name(k));
    let recorded = recorded_checksum(dir, k)
        .ok_or_else(|| format!("{} has no checksum record", path.display()))?;
    let sha = sha256_file(&path).map_err(|e| e.to_string())?;
    if sha != recorded {
        return Err(format!(
            "{}: SHA-256 {sha} differs from the {recorded} recorded when it was written",
            path.display()
        ));
    }
    let meta = super::shard_file::ShardFile::open(&path).and_then(|f| f.meta());
    let meta = meta.map_err(|e| e.to_string())?;
    if meta.build_id != build_id {
        return Err(format!(
            "{}: written by another build (build id {}, this folder's build.json gives {build_id})",
            path.display(),
            if meta.build_id.is_empty() { "none" } else { &meta.build_id }
        ));
    }
    Ok(sha)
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

/// The safetensors header for these tensors and metadata, padded.
fn header(columns: &Columns, meta: &ShardMeta) -> Vec<u8> {
    let mut map = serde_json::Map::new();
    let meta_json = serde_json::to_string(meta).expect("metadata serializes");
    map.insert("__metadata__".into(), serde_json::json!({ "sarnet": meta_json }));
    let (s, p) = (columns.len(), columns.point_counts());
    let mut offset = 0;
    for t in &tensor_table(columns.seg_points_per_sample > 0) {
        let end = offset + t.byte_len(s, p);
        map.insert(
            t.name.into(),
            serde_json::json!({ "dtype": t.dtype.name(), "shape": t.shape(s, p), "data_offsets": [offset, end] }),
        );
        offset = end;
    }
    let mut bytes = serde_json::to_vec(&serde_json::Value::Object(map)).expect("header serializes");
    bytes.resize(bytes.len().next_multiple_of(8), b' ');
    bytes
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
    let header = header(columns, meta);
    let mut digest = String::new();
    write_atomic(path, |w| {
        let mut h = Hashing { inner: w, hash: Sha256::new() };
        h.write_all(&(header.len() as u64).to_le_bytes())?;
        h.write_all(&header)?;
        for t in &tensor_table(columns.seg_points_per_sample > 0) {
            columns.column(t.name).write(&mut h)?;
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

/// Reads a sidecar file.
pub fn read_sidecar(path: &Path) -> Result<Vec<SidecarLine>, DatasetError> {
    let text = crate::input_file::read_text(path).map_err(|e| {
        let e = crate::atomic_file::without_path(path, e);
        DatasetError::io(path, format!("cannot read sidecar: {e}"))
    })?;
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
    use super::super::sample::{empty_skip_counts, Sample};
    use super::super::shard_file::ShardFile;
    use super::super::{hash::sha256_file, shard_file_name};
    use super::*;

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
            segmentation: None,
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
            build_id: "cd".into(),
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
        assert_eq!(format!("{:?}", st.tensor("image_index").unwrap().dtype()), "U32");
        // Same samples, same bytes.
        let again = dir.path().join("again.safetensors");
        assert_eq!(write_shard(&again, &c, &meta).unwrap(), sha);
        // An empty shard is still valid.
        let empty = dir.path().join("empty.safetensors");
        write_shard(&empty, &Columns::new(4), &ShardMeta { samples: 0, ..meta }).unwrap();
        assert_eq!(ShardFile::open(&empty).unwrap().columns().unwrap().len(), 0);
        // Garbage is named.
        std::fs::write(dir.path().join("bad.safetensors"), b"12345678junk").unwrap();
        let e = ShardFile::open(&dir.path().join("bad.safetensors")).unwrap_err().to_string();
        assert!(e.contains("bad.safetensors") && e.contains("not a safetensors file"), "{e}");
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
