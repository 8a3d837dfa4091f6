//! The parameter table of the 3D-GCN segmenter (spec appendix): every learnable tensor with
//! its PyTorch state-dict name and shape, the labels and the neighbourhood sizes. Like
//! `model::architecture` for SAR-Net, it is the single source of truth for building the
//! network, counting parameters, importing reference checkpoints and model files.

use crate::model::layers::CATEGORIES;

/// Trainable parameters of `GCN3D(class_num = 12, cat_num = 6, support_num = 1,
/// neighbor_num = 50)`.
pub const PARAMETER_COUNT: usize = 1_687_564;

/// Output labels: two per category (`2c` not the object, `2c + 1` the object).
pub const CLASSES: usize = 2 * CATEGORIES;

/// Neighbours of each vertex in the convolutions (the vertex itself excluded).
pub const NEIGHBOURS: usize = 50;

/// Each pooling keeps one vertex in this many.
pub const POOL_RATE: usize = 4;

/// Neighbours a pooling takes the maximum over (the vertex itself excluded).
pub const POOL_NEIGHBOURS: usize = 4;

/// Kernels of the surface convolution `conv_0`.
pub const SURFACE_KERNELS: usize = 128;

/// The graph convolutions `conv_1` … `conv_4` as (input, output) channels; `support_num` is 1,
/// so each has `weights` `(in, 2·out)`, `bias` `(2·out,)` and `directions` `(3, out)`.
pub const GRAPH_CONVS: [(usize, usize); 4] = [(128, 128), (128, 256), (256, 256), (256, 512)];

/// Per-point channels of the fused feature: fm_0, fm_1 and the upsampled fm_2, fm_3, fm_4.
pub const FUSED_POINT_CHANNELS: usize = 128 + 128 + 256 + 256 + 512;

/// Per-sample channels of the fused feature: the global max of fm_4 and the category one-hot.
pub const FUSED_SAMPLE_CHANNELS: usize = 512 + CATEGORIES;

/// The `conv1d_block` layers as (state-dict prefix, input, output): 1,798 → 512 → 512 → 12,
/// ReLU after the first two.
pub const HEAD: [(&str, usize, usize); 3] = [
    ("conv1d_block.0", FUSED_POINT_CHANNELS + FUSED_SAMPLE_CHANNELS, 512),
    ("conv1d_block.2", 512, 512),
    ("conv1d_block.4", 512, CLASSES),
];

/// Fewest input points: the coarsest level (N/16 after two poolings) needs
/// [`NEIGHBOURS`] + 1 vertices for its neighbourhoods.
pub const MIN_POINTS: usize = (NEIGHBOURS + 1) * POOL_RATE * POOL_RATE;

/// The label of "the object" for category `c` (0-based); `2c` is "not the object".
pub const fn object_label(category: usize) -> usize {
    2 * category + 1
}

/// Vertices left after a pooling of `n` (the reference's `int(n / 4)`).
pub const fn pooled(n: usize) -> usize {
    n / POOL_RATE
}

/// One learnable tensor: state-dict name and model-file shape. Conv1d weights drop their
/// trailing kernel axis of 1 (`(out, in)`; the reference stores `(out, in, 1)`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamSpec {
    /// State-dict key, without the `module.` prefix of a `DataParallel` save.
    pub key: String,
    /// Shape in the model file.
    pub shape: Vec<usize>,
    /// Shape in a reference checkpoint.
    pub torch_shape: Vec<usize>,
}

impl ParamSpec {
    fn new(key: String, shape: Vec<usize>) -> Self {
        ParamSpec { key, torch_shape: shape.clone(), shape }
    }

    /// Values in the tensor.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the tensor holds no value (never, for this table).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Every learnable tensor in a fixed order: `conv_0.directions`; per graph convolution
/// `weights`, `bias`, `directions`; per head layer `weight`, `bias`.
pub fn params() -> Vec<ParamSpec> {
    let mut out = vec![ParamSpec::new("conv_0.directions".into(), vec![3, SURFACE_KERNELS])];
    for (i, &(d_in, d_out)) in GRAPH_CONVS.iter().enumerate() {
        let name = |t: &str| format!("conv_{}.{t}", i + 1);
        out.push(ParamSpec::new(name("weights"), vec![d_in, 2 * d_out]));
        out.push(ParamSpec::new(name("bias"), vec![2 * d_out]));
        out.push(ParamSpec::new(name("directions"), vec![3, d_out]));
    }
    for (key, d_in, d_out) in HEAD {
        out.push(ParamSpec {
            key: format!("{key}.weight"),
            shape: vec![d_out, d_in],
            torch_shape: vec![d_out, d_in, 1],
        });
        out.push(ParamSpec::new(format!("{key}.bias"), vec![d_out]));
    }
    out
}

/// Total trainable parameters according to [`params`].
pub fn total_params() -> usize {
    params().iter().map(ParamSpec::len).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_the_reference_parameter_count_and_fused_width() {
        assert_eq!(total_params(), PARAMETER_COUNT);
        assert_eq!(total_params(), 1_687_564);
        assert_eq!(HEAD[0].1, 1798);
        assert_eq!(params().len(), 1 + 3 * 4 + 2 * 3);
        assert_eq!(MIN_POINTS, 816);
        assert_eq!((object_label(0), object_label(5)), (1, 11));
    }
}
