//! Bounds-checked reading of glTF accessors (positions and indices).
//!
//! The gltf crate's own reader is not used: it computes
//! `stride * (count - 1)` unchecked (an underflow panic for `count: 0`) and
//! has `debug_assert`s on the element size and stride that fire on
//! malformed or quantized data. Here every range is checked against the
//! buffer and all component types are accepted (KHR_mesh_quantization).

use ::gltf::accessor::{sparse::IndexType, DataType, Dimensions};
use ::gltf::Accessor;

/// Reads an accessor of `D` components (type `dims`: Vec3 for POSITION, Vec2 for
/// TEXCOORD_n) as f32 vectors, any component type converted by the glTF normalization
/// rules (integers as they are, normalized ones mapped to [0, 1] or [-1, 1]).
pub(super) fn read_floats<const D: usize>(
    acc: &Accessor,
    buffers: &[Vec<u8>],
    max_elements: usize,
    dims: Dimensions,
) -> Result<Vec<[f32; D]>, String> {
    if acc.dimensions() != dims {
        return Err(format!("has type {:?}, expected {dims:?}", acc.dimensions()));
    }
    let (ty, norm) = (acc.data_type(), acc.normalized());
    let s = ty.size();
    read(acc, buffers, max_elements, [0.0; D], &|b| {
        std::array::from_fn(|i| component(ty, norm, &b[i * s..(i + 1) * s]))
    })
}

/// Reads a SCALAR unsigned-integer accessor as u32 indices.
pub(super) fn read_indices(
    acc: &Accessor,
    buffers: &[Vec<u8>],
    max_elements: usize,
) -> Result<Vec<u32>, String> {
    let ty = acc.data_type();
    if acc.dimensions() != Dimensions::Scalar
        || !matches!(ty, DataType::U8 | DataType::U16 | DataType::U32)
    {
        return Err(format!(
            "has type {:?} of {:?}, expected a scalar of u8, u16 or u32",
            acc.dimensions(),
            ty
        ));
    }
    read(acc, buffers, max_elements, 0, &|b| unsigned(b))
}

/// A little-endian unsigned integer of 1, 2 or 4 bytes.
fn unsigned(b: &[u8]) -> u32 {
    match *b {
        [a] => u32::from(a),
        [a, b] => u32::from(u16::from_le_bytes([a, b])),
        [a, b, c, d, ..] => u32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

/// One component as f32, following the glTF normalization rules.
fn component(ty: DataType, normalized: bool, b: &[u8]) -> f32 {
    match ty {
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        DataType::U8 if normalized => f32::from(b[0]) / 255.0,
        DataType::U8 => f32::from(b[0]),
        DataType::I8 if normalized => (f32::from(b[0] as i8) / 127.0).max(-1.0),
        DataType::I8 => f32::from(b[0] as i8),
        DataType::U16 if normalized => f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
        DataType::U16 => f32::from(u16::from_le_bytes([b[0], b[1]])),
        DataType::I16 if normalized => {
            (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0)
        }
        DataType::I16 => f32::from(i16::from_le_bytes([b[0], b[1]])),
        DataType::U32 if normalized => (f64::from(unsigned(b)) / f64::from(u32::MAX)) as f32,
        DataType::U32 => unsigned(b) as f32,
    }
}

/// The bytes of a buffer view (of an accessor or an embedded image),
/// checked against its buffer.
pub(super) fn view_bytes<'b>(
    view: &::gltf::buffer::View,
    buffers: &'b [Vec<u8>],
) -> Result<&'b [u8], String> {
    let buffer = view.buffer().index();
    let data = buffers.get(buffer).ok_or_else(|| format!("buffer {buffer} is not loaded"))?;
    let (start, len) = (view.offset(), view.length());
    start.checked_add(len).and_then(|end| data.get(start..end)).ok_or_else(|| {
        format!(
            "buffer view {} spans bytes {start}..{start}+{len} but buffer {buffer} has {} bytes",
            view.index(),
            data.len()
        )
    })
}

/// The byte range of `count` elements of `size` bytes every `stride` bytes
/// from `offset` in `data`.
fn elements(
    data: &[u8],
    offset: usize,
    stride: usize,
    size: usize,
    count: usize,
) -> Result<&[u8], String> {
    if count == 0 {
        return Ok(&[]);
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(size))
        .and_then(|n| n.checked_add(offset));
    end.and_then(|end| data.get(offset..end)).ok_or_else(|| {
        format!("{count} elements of {size} bytes (stride {stride}) from offset {offset} exceed the {} bytes of its buffer view", data.len())
    })
}

/// Reads `acc` element by element with `elem` (which gets exactly
/// `acc.size()` bytes), including sparse substitution. Accessors without a
/// buffer view (all zeros) may not exceed `max_elements`.
fn read<T: Clone>(
    acc: &Accessor,
    buffers: &[Vec<u8>],
    max_elements: usize,
    zero: T,
    elem: &dyn Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let (count, size) = (acc.count(), acc.size());
    let mut out = match acc.view() {
        Some(view) => {
            let stride = view.stride().unwrap_or(size);
            if stride < size {
                return Err(format!(
                    "byteStride {stride} is smaller than its {size}-byte elements"
                ));
            }
            let data = elements(view_bytes(&view, buffers)?, acc.offset(), stride, size, count)?;
            (0..count).map(|i| elem(&data[i * stride..i * stride + size])).collect()
        }
        None if count > max_elements => {
            return Err(format!(
            "declares {count} elements without a buffer view, more than the limit {max_elements}"
        ))
        }
        None => vec![zero; count],
    };
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let (indices, values) = (sparse.indices(), sparse.values());
        let isize_ = match indices.index_type() {
            IndexType::U8 => 1,
            IndexType::U16 => 2,
            IndexType::U32 => 4,
        };
        let istride = indices.view().stride().unwrap_or(isize_).max(isize_);
        let vstride = values.view().stride().unwrap_or(size).max(size);
        let idata =
            elements(view_bytes(&indices.view(), buffers)?, indices.offset(), istride, isize_, n)
                .map_err(|e| format!("sparse indices: {e}"))?;
        let vdata =
            elements(view_bytes(&values.view(), buffers)?, values.offset(), vstride, size, n)
                .map_err(|e| format!("sparse values: {e}"))?;
        for k in 0..n {
            let i = unsigned(&idata[k * istride..k * istride + isize_]) as usize;
            let slot = out
                .get_mut(i)
                .ok_or_else(|| format!("sparse index {i} is out of range ({count} elements)"))?;
            *slot = elem(&vdata[k * vstride..k * vstride + size]);
        }
    }
    Ok(out)
}
