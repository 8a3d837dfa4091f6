//! File helpers shared by model files, checkpoints and forward outputs: atomic writes and
//! checked reads of f32 tensors from safetensors.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use serde::de::DeserializeOwned;

use super::error::{Error, Result};

/// Writes `bytes` to `path` atomically (see `crate::atomic_file`).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    sarnet_renderer::atomic_file::write_bytes_atomic(path, bytes).map_err(Error::write(path))
}

/// One f32 tensor to write: name, shape, values (row-major).
pub type NamedF32 = (String, Vec<usize>, Vec<f32>);

/// Serialises f32 tensors and one metadata entry (`sarnet` → `metadata_json`) to safetensors
/// bytes. Only one metadata key is used so the bytes do not depend on hash-map order; the
/// tensor order in the file is fixed by the safetensors writer (sorted), so equal inputs give
/// equal bytes.
pub fn safetensors_bytes(
    tensors: &[NamedF32],
    metadata_json: &str,
    path: &Path,
) -> Result<Vec<u8>> {
    let mut views = Vec::with_capacity(tensors.len());
    for (name, shape, values) in tensors {
        let view = TensorView::new(Dtype::F32, shape.clone(), f32_bytes(values))
            .map_err(|e| Error::format(path, format!("tensor `{name}`: {e}")))?;
        views.push((name.clone(), view));
    }
    let metadata = HashMap::from([("sarnet".to_string(), metadata_json.to_string())]);
    safetensors::serialize(views, Some(metadata))
        .map_err(|e| Error::format(path, format!("cannot serialise: {e}")))
}

/// Views f32 values as little-endian bytes (the crate targets little-endian machines; this
/// is checked at compile time below).
pub fn f32_bytes(values: &[f32]) -> &[u8] {
    // SAFETY: f32 has no padding and any byte pattern is a valid u8; the slice length is
    // exact and the lifetime is tied to `values`.
    unsafe {
        std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), std::mem::size_of_val(values))
    }
}

#[cfg(not(target_endian = "little"))]
compile_error!("sarnet-trainer reads and writes little-endian tensor files only");

/// Reads a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    use sarnet_renderer::{atomic_file::without_path, input_file};
    input_file::read_regular(path, input_file::MAX_BINARY_FILE_BYTES)
        .map_err(|e| Error::io(path)(without_path(path, e)))
}

/// Reads a sarnet safetensors file with its `sarnet` metadata entry parsed as `M`: the file's
/// bytes (for its tensors) and the metadata. `missing` is the error for a file without the
/// entry; a malformed entry is `bad {what} metadata: …`.
pub fn read_with_metadata<M: DeserializeOwned>(
    path: &Path,
    missing: &str,
    what: &str,
) -> Result<(Vec<u8>, M)> {
    let bytes = read_file(path)?;
    let json = metadata_entry(&bytes, path)?.ok_or_else(|| Error::format(path, missing))?;
    let meta = serde_json::from_str(&json)
        .map_err(|e| Error::format(path, format!("bad {what} metadata: {e}")))?;
    Ok((bytes, meta))
}

/// Parses safetensors bytes, naming `path` in the error.
pub fn parse<'a>(bytes: &'a [u8], path: &Path) -> Result<SafeTensors<'a>> {
    SafeTensors::deserialize(bytes)
        .map_err(|e| Error::format(path, format!("not a valid safetensors file: {e}")))
}

/// The `sarnet` metadata entry of a safetensors file, if any.
pub fn metadata_entry(bytes: &[u8], path: &Path) -> Result<Option<String>> {
    let (_, meta) = SafeTensors::read_metadata(bytes)
        .map_err(|e| Error::format(path, format!("not a valid safetensors file: {e}")))?;
    Ok(meta.metadata().as_ref().and_then(|m| m.get("sarnet").cloned()))
}

/// Reads tensor `name` as f32 values, checking that it exists, is F32 and has `shape`
/// (`None` in `shape` accepts any extent on that axis). Returns the shape and the values.
pub fn read_f32(
    st: &SafeTensors<'_>,
    name: &str,
    shape: &[Option<usize>],
    path: &Path,
) -> Result<(Vec<usize>, Vec<f32>)> {
    let view =
        st.tensor(name).map_err(|_| Error::format(path, format!("missing tensor `{name}`")))?;
    if view.dtype() != Dtype::F32 {
        return Err(Error::format(
            path,
            format!("tensor `{name}` has dtype {:?}, expected F32", view.dtype()),
        ));
    }
    check_shape(view.shape(), shape, name, path)?;
    let values =
        view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    Ok((view.shape().to_vec(), values))
}

/// Checks a shape against a pattern (`None` = any extent).
pub fn check_shape(
    actual: &[usize],
    expected: &[Option<usize>],
    name: &str,
    path: &Path,
) -> Result<()> {
    let ok = actual.len() == expected.len()
        && actual.iter().zip(expected).all(|(a, e)| e.is_none_or(|e| e == *a));
    if ok {
        Ok(())
    } else {
        let want: Vec<String> =
            expected.iter().map(|e| e.map_or("*".to_string(), |e| e.to_string())).collect();
        Err(Error::format(
            path,
            format!("tensor `{name}` has shape {actual:?}, expected [{}]", want.join(", ")),
        ))
    }
}

/// Reads an integer tensor (I64, I32, U8 or ...) as `i64` values with its shape.
pub fn read_ints(st: &SafeTensors<'_>, name: &str, path: &Path) -> Result<(Vec<usize>, Vec<i64>)> {
    let view =
        st.tensor(name).map_err(|_| Error::format(path, format!("missing tensor `{name}`")))?;
    let data = view.data();
    fn ints<const N: usize>(data: &[u8], le: fn([u8; N]) -> i64) -> Vec<i64> {
        data.chunks_exact(N).map(|b| le(b.try_into().expect("N bytes"))).collect()
    }
    let values: Vec<i64> = match view.dtype() {
        Dtype::I64 => ints(data, i64::from_le_bytes),
        Dtype::I32 => ints(data, |b| i64::from(i32::from_le_bytes(b))),
        Dtype::U32 => ints(data, |b| i64::from(u32::from_le_bytes(b))),
        Dtype::I16 => ints(data, |b| i64::from(i16::from_le_bytes(b))),
        Dtype::U16 => ints(data, |b| i64::from(u16::from_le_bytes(b))),
        Dtype::U8 => data.iter().map(|&b| b as i64).collect(),
        Dtype::I8 => data.iter().map(|&b| b as i8 as i64).collect(),
        other => {
            return Err(Error::format(
                path,
                format!("tensor `{name}` has dtype {other:?}, expected an integer type"),
            ))
        }
    };
    Ok((view.shape().to_vec(), values))
}

/// Reads an input file of f32 `points` `[B, N, 3]` (B ≥ 1, as `sarnet forward` and
/// `sarnet segment-forward` take) and hands its tensors, B, N and the points to `rest`,
/// which reads and checks the file's other tensors.
pub fn read_points_file<T>(
    path: &Path,
    rest: impl FnOnce(&SafeTensors<'_>, usize, usize, Vec<f32>) -> Result<T>,
) -> Result<T> {
    let bytes = read_file(path)?;
    let st = parse(&bytes, path)?;
    let (shape, points) = read_f32(&st, "points", &[None, None, Some(3)], path)?;
    if shape[0] == 0 {
        return Err(Error::format(path, "`points` has an empty batch"));
    }
    rest(&st, shape[0], shape[1], points)
}

/// Reads the integer tensor `category` `[batch]` of an input file, each a category index
/// `0..=5` (bottle … mug).
pub fn read_categories(st: &SafeTensors<'_>, batch: usize, path: &Path) -> Result<Vec<usize>> {
    let (shape, cats) = read_ints(st, "category", path)?;
    if shape != [batch] {
        return Err(Error::format(
            path,
            format!("tensor `category` has shape {shape:?}, expected [{batch}]"),
        ));
    }
    let count = sarnet_renderer::Category::ALL.len() as i64;
    cats.iter()
        .enumerate()
        .map(|(b, &c)| {
            if (0..count).contains(&c) {
                Ok(c as usize)
            } else {
                Err(Error::format(
                    path,
                    format!("`category[{b}]` is {c}; categories are 0..=5 (bottle … mug)"),
                ))
            }
        })
        .collect()
}
