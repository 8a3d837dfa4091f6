//! Samples gathered column by column, as a shard stores them, and the
//! table of the shard's tensors (names, dtypes, shapes, file order) that
//! the writer and the reader share.

use super::sample::Sample;
use std::io::Write;

/// A tensor's element type in a shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    F32,
    I32,
    U32,
    U8,
}

impl Dtype {
    /// The safetensors name of the type.
    pub fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "F32",
            Dtype::I32 => "I32",
            Dtype::U32 => "U32",
            Dtype::U8 => "U8",
        }
    }

    /// Bytes per element.
    pub fn width(self) -> usize {
        match self {
            Dtype::U8 => 1,
            _ => 4,
        }
    }
}

/// One tensor of a shard: `[S, P, tail…]` when `per_point`, else `[S, tail…]`.
#[derive(Debug, Clone, Copy)]
pub struct TensorSpec {
    pub name: &'static str,
    pub dtype: Dtype,
    pub per_point: bool,
    pub tail: &'static [usize],
}

impl TensorSpec {
    /// The shape for `s` samples of `p` points.
    pub fn shape(&self, s: usize, p: usize) -> Vec<usize> {
        let mut shape = vec![s];
        if self.per_point {
            shape.push(p);
        }
        shape.extend_from_slice(self.tail);
        shape
    }

    /// Bytes the tensor takes in a file of `s` samples of `p` points.
    pub fn byte_len(&self, s: usize, p: usize) -> usize {
        self.shape(s, p).iter().product::<usize>() * self.dtype.width()
    }

    /// Elements per sample.
    pub fn per_sample(&self, p: usize) -> usize {
        self.shape(1, p).iter().product()
    }
}

const fn spec(
    name: &'static str,
    dtype: Dtype,
    per_point: bool,
    tail: &'static [usize],
) -> TensorSpec {
    TensorSpec { name, dtype, per_point, tail }
}

/// The tensors of a shard in file order (four-byte types first, so every
/// tensor stays 4-byte aligned).
pub const TENSORS: [TensorSpec; 15] = [
    spec("points", Dtype::F32, true, &[3]),
    spec("sym_points", Dtype::F32, true, &[3]),
    spec("rotation", Dtype::F32, false, &[3, 3]),
    spec("center", Dtype::F32, false, &[3]),
    spec("size", Dtype::F32, false, &[3]),
    spec("centroid", Dtype::F32, false, &[3]),
    spec("radius", Dtype::F32, false, &[]),
    spec("nocs_scale", Dtype::F32, false, &[]),
    spec("extents", Dtype::F32, false, &[3]),
    spec("pose_cv", Dtype::F32, false, &[4, 4]),
    spec("num_valid", Dtype::I32, false, &[]),
    spec("image_index", Dtype::U32, false, &[]),
    spec("category", Dtype::U8, false, &[]),
    spec("handle_visible", Dtype::U8, false, &[]),
    spec("instance_id", Dtype::U8, false, &[]),
];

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
        Columns { points_per_sample, ..Default::default() }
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
            sym_points: (0..p).map(|j| v3(&self.sym_points[3 * p * i..], j)).collect(),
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

/// The values of one column.
pub enum ColumnData<'a> {
    F32(&'a [f32]),
    I32(&'a [i32]),
    U32(&'a [u32]),
    U8(&'a [u8]),
}

impl ColumnData<'_> {
    /// Writes the values little-endian, in blocks.
    pub fn write(&self, w: &mut impl Write) -> std::io::Result<()> {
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
            ColumnData::F32(v) => blocks(v, f32::to_le_bytes, w),
            ColumnData::I32(v) => blocks(v, i32::to_le_bytes, w),
            ColumnData::U32(v) => blocks(v, u32::to_le_bytes, w),
            ColumnData::U8(v) => w.write_all(v),
        }
    }
}

impl Columns {
    /// The column of tensor `name` (one of [`TENSORS`]).
    pub fn column(&self, name: &str) -> ColumnData<'_> {
        match name {
            "points" => ColumnData::F32(&self.points),
            "sym_points" => ColumnData::F32(&self.sym_points),
            "rotation" => ColumnData::F32(&self.rotation),
            "center" => ColumnData::F32(&self.center),
            "size" => ColumnData::F32(&self.size),
            "centroid" => ColumnData::F32(&self.centroid),
            "radius" => ColumnData::F32(&self.radius),
            "nocs_scale" => ColumnData::F32(&self.nocs_scale),
            "extents" => ColumnData::F32(&self.extents),
            "pose_cv" => ColumnData::F32(&self.pose_cv),
            "num_valid" => ColumnData::I32(&self.num_valid),
            "image_index" => ColumnData::U32(&self.image_index),
            "category" => ColumnData::U8(&self.category),
            "handle_visible" => ColumnData::U8(&self.handle_visible),
            "instance_id" => ColumnData::U8(&self.instance_id),
            other => panic!("no shard tensor named {other}"),
        }
    }
}
