//! The 3D-GCN segmenter in burn (spec appendix): a surface convolution, four graph
//! convolutions with two poolings, nearest-neighbour upsampling, and the per-point Conv1d head
//! over the fused 1,798 channels.
//!
//! Activations are points-major `[B, V, C]`. The graph (neighbour rows, directions, pooled
//! and upsampling rows) comes from the host ([`super::graph`]) as row indices into the
//! batch's flattened `[B·V, C]` activations, so each gather is one `select`.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::module::linear;
use burn::tensor::{Device, Int, Tensor, TensorData};

use std::sync::Arc;

use super::architecture::{FUSED_POINT_CHANNELS, NEIGHBOURS, POOL_NEIGHBOURS};
use super::graph::SampleGraph;
use super::host_conv;
use crate::model::host_epilogue::runs_on_host;
use crate::model::layers::CATEGORIES;
use crate::model::weights::tensor_values;

/// A graph convolution with `support_num` = 1.
#[derive(Module, Debug)]
pub struct GraphConv {
    /// `(in, 2·out)`: the centre part, then the support part.
    pub weights: Param<Tensor<2>>,
    /// `(2·out,)`.
    pub bias: Param<Tensor<1>>,
    /// `(3, out)` support directions (normalised per column before use).
    pub directions: Param<Tensor<2>>,
}

/// The segmenter network (1,687,564 parameters).
#[derive(Module, Debug)]
pub struct Gcn3d {
    /// `conv_0` directions `(3, 128)`.
    pub surface: Param<Tensor<2>>,
    /// `conv_1` … `conv_4`.
    pub convs: Vec<GraphConv>,
    /// `conv1d_block`: 1,798 → 512 → 512 → 12 (burn weights `[in, out]`).
    pub head: Vec<Linear>,
}

/// One level of a batch's graph on the device.
#[derive(Debug, Clone)]
struct LevelTensors {
    /// Vertices per sample.
    vertices: usize,
    /// `[B, V, K, 3]` unit directions to the neighbours.
    directions: Tensor<4>,
    /// `B·V·K` rows of the flattened `[B·V, C]` activation.
    neighbours: Tensor<1, Int>,
    /// The same directions and rows on the host, for the fused CPU inference step
    /// ([`super::host_conv`]).
    host_directions: Arc<[f32]>,
    host_neighbours: Arc<[u32]>,
}

/// A batch's graph and categories on the device.
#[derive(Debug, Clone)]
pub struct SegInput {
    batch: usize,
    levels: [LevelTensors; 3],
    /// For pooling 1 and 2: `B·V'·4` rows of the finer level, the neighbours of each kept row.
    pool_rows: [Tensor<1, Int>; 2],
    /// `B·N` rows of level 1 and of level 2: each input point's nearest pooled vertex.
    nearest: [Tensor<1, Int>; 2],
    /// `[B, 6]` category one-hot.
    one_hot: Tensor<2>,
}

fn rows(values: Vec<i64>, device: &Device) -> Tensor<1, Int> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// Flattens per-sample local rows into rows of the batch's `[B·V, C]` activation.
fn batch_rows<'a>(per_sample: impl Iterator<Item = &'a [u32]>, vertices: usize) -> Vec<i64> {
    per_sample
        .enumerate()
        .flat_map(|(b, r)| r.iter().map(move |&j| (b * vertices) as i64 + j as i64))
        .collect()
}

impl SegInput {
    /// Moves the graphs of a batch (all with the same point count and pooling draws, as
    /// [`SampleGraph::new`] builds them for one batch) and their categories (`< 6`) to
    /// `device`, with the pooling rows `kept` (`[first, second]` of the draws).
    pub fn new(
        graphs: &[SampleGraph],
        categories: &[usize],
        kept: [&[usize]; 2],
        device: &Device,
    ) -> Self {
        let batch = graphs.len();
        assert_eq!(batch, categories.len(), "one category per sample");
        let levels = std::array::from_fn(|l| {
            let vertices = graphs[0].levels[l].points.len();
            let directions: Vec<f32> =
                graphs.iter().flat_map(|g| g.levels[l].directions.iter().copied()).collect();
            let neighbours =
                batch_rows(graphs.iter().map(|g| g.levels[l].neighbours.as_slice()), vertices);
            let host_neighbours = neighbours.iter().map(|&r| r as u32).collect();
            LevelTensors {
                vertices,
                host_directions: directions.as_slice().into(),
                host_neighbours,
                directions: Tensor::from_data(
                    TensorData::new(directions, [batch, vertices, NEIGHBOURS, 3]),
                    device,
                ),
                neighbours: rows(neighbours, device),
            }
        });
        let pool_rows = std::array::from_fn(|p| {
            let vertices = graphs[0].levels[p].points.len();
            let local: Vec<Vec<u32>> = graphs
                .iter()
                .map(|g| {
                    let nb = &g.pool_neighbours[p];
                    kept[p]
                        .iter()
                        .flat_map(|&r| nb[r * POOL_NEIGHBOURS..(r + 1) * POOL_NEIGHBOURS].to_vec())
                        .collect()
                })
                .collect();
            rows(batch_rows(local.iter().map(Vec::as_slice), vertices), device)
        });
        let nearest = std::array::from_fn(|p| {
            let vertices = graphs[0].levels[p + 1].points.len();
            rows(batch_rows(graphs.iter().map(|g| g.nearest[p].as_slice()), vertices), device)
        });
        let mut hot = vec![0.0f32; batch * CATEGORIES];
        for (b, &c) in categories.iter().enumerate() {
            hot[b * CATEGORIES + c] = 1.0;
        }
        let one_hot = Tensor::from_data(TensorData::new(hot, [batch, CATEGORIES]), device);
        SegInput { batch, levels, pool_rows, nearest, one_hot }
    }

    /// Input points per sample.
    pub fn points(&self) -> usize {
        self.levels[0].vertices
    }
}

/// `F.normalize(d, dim = 0)`: each column divided by max(its length, 1e-12).
fn unit_columns(d: Tensor<2>) -> Tensor<2> {
    let norm = (d.clone() * d.clone()).sum_dim(0).sqrt().clamp_min(1e-12);
    d / norm
}

/// [`host_conv::neighbourhood_max`] of a level: `relu(directions · unit kernels)`, times the
/// neighbours' features of `support` (`[B, V, C]`, columns `offset..offset + out`) when given,
/// maximised over the neighbours; `[B, V, out]`.
fn host_neighbourhood_max(
    level: &LevelTensors,
    batch: usize,
    directions: Tensor<2>,
    support: Option<(Tensor<3>, usize)>,
) -> Tensor<3> {
    let device = directions.device();
    let out = directions.dims()[1];
    let unit = tensor_values(unit_columns(directions));
    let values = support.map(|(x, offset)| (x.dims()[2], offset, tensor_values(x)));
    let support = values.as_ref().map(|(stride, offset, values)| host_conv::Support {
        values,
        stride: *stride,
        offset: *offset,
    });
    let max = host_conv::neighbourhood_max(
        &level.host_directions,
        &unit,
        &level.host_neighbours,
        support.as_ref(),
        NEIGHBOURS,
        out,
    );
    Tensor::from_data(TensorData::new(max, [batch, level.vertices, out]), &device)
}

/// `relu(directions · unit support directions)`, `[B, V, K, out]`.
fn theta(level: &LevelTensors, batch: usize, directions: Tensor<2>) -> Tensor<4> {
    let out = directions.dims()[1];
    let (v, k) = (level.vertices, NEIGHBOURS);
    let flat = level.directions.clone().reshape([batch * v * k, 3]);
    relu(flat.matmul(unit_columns(directions))).reshape([batch, v, k, out])
}

/// Gathers `rows` of a `[B, V, C]` activation flattened to `[B·V, C]`, as `[B, M, k, C]`.
fn gather(x: Tensor<3>, rows: Tensor<1, Int>, m: usize, k: usize) -> Tensor<4> {
    let [b, v, c] = x.dims();
    x.reshape([b * v, c]).select(0, rows).reshape([b, m, k, c])
}

impl GraphConv {
    fn forward(&self, level: &LevelTensors, batch: usize, x: Tensor<3>) -> Tensor<3> {
        let directions = self.directions.val();
        let out = directions.dims()[1];
        let v = level.vertices;
        let host = runs_on_host(&x.device());
        let fused = linear(x, self.weights.val(), Some(self.bias.val()));
        let centre = fused.clone().slice([0..batch, 0..v, 0..out]);
        if host {
            return centre + host_neighbourhood_max(level, batch, directions, Some((fused, out)));
        }
        let support = fused.slice([0..batch, 0..v, out..2 * out]);
        let theta = theta(level, batch, directions);
        let support = gather(support, level.neighbours.clone(), v, NEIGHBOURS);
        centre + (theta * support).max_dim(2).reshape([batch, v, out])
    }
}

impl Gcn3d {
    /// The device the weights live on.
    pub fn device(&self) -> Device {
        self.surface.val().device()
    }

    /// Per-point logits `[B, N, 12]`.
    pub fn forward(&self, input: &SegInput) -> Tensor<3> {
        let b = input.batch;
        let [l0, l1, l2] = &input.levels;
        let (n, v1, v2) = (l0.vertices, l1.vertices, l2.vertices);
        let fm0 = if runs_on_host(&self.device()) {
            host_neighbourhood_max(l0, b, self.surface.val(), None)
        } else {
            let surface = theta(l0, b, self.surface.val());
            let kernels = surface.dims()[3];
            relu(surface.max_dim(2).reshape([b, n, kernels]))
        };
        let fm1 = relu(self.convs[0].forward(l0, b, fm0.clone()));
        let pool1 = pool(fm1.clone(), input.pool_rows[0].clone(), v1);
        let fm2 = relu(self.convs[1].forward(l1, b, pool1));
        let fm3 = relu(self.convs[2].forward(l1, b, fm2.clone()));
        let pool2 = pool(fm3.clone(), input.pool_rows[1].clone(), v2);
        let fm4 = self.convs[3].forward(l2, b, pool2);
        let global = fm4.clone().max_dim(1).reshape([b, fm4.dims()[2]]);
        let per_sample = Tensor::cat(vec![global, input.one_hot.clone()], 1);
        let up = |x: Tensor<3>, p: usize| -> Tensor<3> {
            let c = x.dims()[2];
            gather(x, input.nearest[p].clone(), n, 1).reshape([b, n, c])
        };
        // The head's first layer over [fm0, fm1, up(fm2), up(fm3), up(fm4) ; per-sample], in
        // blocks of its weight rows: upsampling copies rows, so it commutes with a per-row
        // product, and fm2, fm3 (N/4 vertices) and fm4 (N/16) are multiplied before they are
        // upsampled, the per-sample part once per sample (as `split_first_layer`). The same
        // sum as the reference's concatenation, in about a third of the arithmetic.
        let first = &self.head[0];
        let weight = first.weight.val();
        let d_out = weight.dims()[1];
        let block = |x: Tensor<3>, rows: std::ops::Range<usize>| {
            linear(x, weight.clone().slice([rows, 0..d_out]), None)
        };
        let [c0, c1, c2, c3] = [fm0.dims()[2], fm1.dims()[2], fm2.dims()[2], fm3.dims()[2]];
        let (r1, r3, r4) = (c0 + c1, c0 + c1 + c2 + c3, FUSED_POINT_CHANNELS);
        let fine = block(Tensor::cat(vec![fm0, fm1], 2), 0..r1);
        let middle = up(block(Tensor::cat(vec![fm2, fm3], 2), r1..r3), 0);
        let coarse = up(block(fm4, r3..r4), 1);
        let bias = first.bias.as_ref().map(|b| b.val());
        let sample =
            linear(per_sample, weight.clone().slice([r4..weight.dims()[0], 0..d_out]), bias);
        let x = relu(fine + middle + coarse + sample.unsqueeze_dim::<3>(1));
        let x = relu(self.head[1].forward(x));
        self.head[2].forward(x)
    }
}

/// A pooling: for each kept vertex the maximum over its 4 neighbours' features, `[B, V', C]`.
fn pool(x: Tensor<3>, rows: Tensor<1, Int>, kept: usize) -> Tensor<3> {
    let [b, _, c] = x.dims();
    gather(x, rows, kept, POOL_NEIGHBOURS).max_dim(2).reshape([b, kept, c])
}
