//! Samples gathered column by column, as a shard stores them, and the
//! table of the shard's tensors (names, dtypes, shapes, file order) that
//! the writer and the reader share.

use super::sample::{Sample, SegmentationSample};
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

/// The point axis of a tensor, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointAxis {
    /// `[S, tail…]`.
    None,
    /// `[S, P, tail…]`: the sample's P points.
    Sample,
    /// `[S, Q, tail…]`: the Q segmentation points.
    Segmentation,
}

/// The point counts of a shard: P per sample, Q segmentation points (0 when
/// the set has no segmentation fields).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointCounts {
    pub sample: usize,
    pub segmentation: usize,
}

/// One tensor of a shard.
#[derive(Debug, Clone, Copy)]
pub struct TensorSpec {
    pub name: &'static str,
    pub dtype: Dtype,
    pub axis: PointAxis,
    pub tail: &'static [usize],
}

impl TensorSpec {
    /// The shape for `s` samples.
    pub fn shape(&self, s: usize, p: PointCounts) -> Vec<usize> {
        let mut shape = vec![s];
        match self.axis {
            PointAxis::None => {}
            PointAxis::Sample => shape.push(p.sample),
            PointAxis::Segmentation => shape.push(p.segmentation),
        }
        shape.extend_from_slice(self.tail);
        shape
    }

    /// Bytes the tensor takes in a file of `s` samples.
    pub fn byte_len(&self, s: usize, p: PointCounts) -> usize {
        self.shape(s, p).iter().product::<usize>() * self.dtype.width()
    }

    /// Elements per sample.
    pub fn per_sample(&self, p: PointCounts) -> usize {
        self.shape(1, p).iter().product()
    }
}

const fn spec(
    name: &'static str,
    dtype: Dtype,
    axis: PointAxis,
    tail: &'static [usize],
) -> TensorSpec {
    TensorSpec { name, dtype, axis, tail }
}

/// The tensors of every shard (see [`tensor_table`] for the file order).
pub const TENSORS: [TensorSpec; 15] = [
    spec("points", Dtype::F32, PointAxis::Sample, &[3]),
    spec("sym_points", Dtype::F32, PointAxis::Sample, &[3]),
    spec("rotation", Dtype::F32, PointAxis::None, &[3, 3]),
    spec("center", Dtype::F32, PointAxis::None, &[3]),
    spec("size", Dtype::F32, PointAxis::None, &[3]),
    spec("centroid", Dtype::F32, PointAxis::None, &[3]),
    spec("radius", Dtype::F32, PointAxis::None, &[]),
    spec("nocs_scale", Dtype::F32, PointAxis::None, &[]),
    spec("extents", Dtype::F32, PointAxis::None, &[3]),
    spec("pose_cv", Dtype::F32, PointAxis::None, &[4, 4]),
    spec("num_valid", Dtype::I32, PointAxis::None, &[]),
    spec("image_index", Dtype::U32, PointAxis::None, &[]),
    spec("category", Dtype::U8, PointAxis::None, &[]),
    spec("handle_visible", Dtype::U8, PointAxis::None, &[]),
    spec("instance_id", Dtype::U8, PointAxis::None, &[]),
];

/// The tensors a `--segmentation` set adds.
pub const SEGMENTATION_TENSORS: [TensorSpec; 4] = [
    spec("seg_points", Dtype::F32, PointAxis::Segmentation, &[3]),
    spec("seg_centroid", Dtype::F32, PointAxis::None, &[3]),
    spec("seg_radius", Dtype::F32, PointAxis::None, &[]),
    spec("seg_labels", Dtype::U8, PointAxis::Segmentation, &[]),
];

/// The tensors of a shard in file order: four-byte types first, so every
/// tensor stays 4-byte aligned; with `segmentation` its F32 tensors after
/// the others' and `seg_labels` last. Without it the order is [`TENSORS`].
pub fn tensor_table(segmentation: bool) -> Vec<TensorSpec> {
    if !segmentation {
        return TENSORS.to_vec();
    }
    let four = |t: &&TensorSpec| t.dtype.width() == 4;
    let mut out: Vec<TensorSpec> =
        TENSORS.iter().filter(|t| t.dtype == Dtype::F32).copied().collect();
    out.extend(SEGMENTATION_TENSORS.iter().filter(four).copied());
    out.extend(TENSORS.iter().filter(|t| t.dtype != Dtype::F32).copied());
    out.extend(SEGMENTATION_TENSORS.iter().filter(|t| !four(t)).copied());
    out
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
    /// Segmentation points per sample (Q); 0 without segmentation fields.
    pub seg_points_per_sample: usize,
    pub seg_points: Vec<f32>,
    pub seg_labels: Vec<u8>,
    pub seg_centroid: Vec<f32>,
    pub seg_radius: Vec<f32>,
}

impl Columns {
    /// P and Q of these columns.
    pub fn point_counts(&self) -> PointCounts {
        PointCounts { sample: self.points_per_sample, segmentation: self.seg_points_per_sample }
    }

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
            ..Default::default()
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

    /// Columns that also hold segmentation fields of `seg_points` points.
    pub fn with_segmentation(mut self, seg_points: usize) -> Columns {
        self.seg_points_per_sample = seg_points;
        self
    }

    /// Appends a sample (its point count must be `points_per_sample`, and it
    /// has segmentation fields of `seg_points_per_sample` points exactly when
    /// that is not 0).
    pub fn push(&mut self, s: &Sample) {
        assert_eq!(s.points.len(), self.points_per_sample, "sample point count");
        match &s.segmentation {
            Some(g) => {
                assert_eq!(g.points.len(), self.seg_points_per_sample, "segmentation points");
                assert_eq!(g.labels.len(), g.points.len(), "segmentation labels");
                self.seg_points.extend(g.points.iter().flatten());
                self.seg_labels.extend(&g.labels);
                self.seg_centroid.extend(g.centroid);
                self.seg_radius.push(g.radius);
            }
            None => assert_eq!(self.seg_points_per_sample, 0, "segmentation fields missing"),
        }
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
            segmentation: (self.seg_points_per_sample > 0).then(|| {
                let q = self.seg_points_per_sample;
                SegmentationSample {
                    points: (0..q).map(|j| v3(&self.seg_points[3 * q * i..], j)).collect(),
                    labels: self.seg_labels[q * i..q * (i + 1)].to_vec(),
                    centroid: v3(&self.seg_centroid, i),
                    radius: self.seg_radius[i],
                }
            }),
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
            "seg_points" => ColumnData::F32(&self.seg_points),
            "seg_labels" => ColumnData::U8(&self.seg_labels),
            "seg_centroid" => ColumnData::F32(&self.seg_centroid),
            "seg_radius" => ColumnData::F32(&self.seg_radius),
            other => panic!("no shard tensor named {other}"),
        }
    }

    /// Every f32 column with its tensor name, in [`TENSORS`] then [`SEGMENTATION_TENSORS`]
    /// order (the segmentation columns are empty in a set without them).
    pub fn f32_columns(&self) -> impl Iterator<Item = (&'static str, &[f32])> {
        TENSORS.iter().chain(&SEGMENTATION_TENSORS).filter_map(|t| match self.column(t.name) {
            ColumnData::F32(values) => Some((t.name, values)),
            _ => None,
        })
    }
}
