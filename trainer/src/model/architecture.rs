//! The layer table of SAR-Net (spec §3.1–3.4): every learnable layer with its PyTorch
//! state-dict prefix and sizes. It is the single source of truth for building the network,
//! counting parameters, importing reference weights and reading/writing model files.

/// Points in a category template (spec §1.2).
pub const TEMPLATE_POINTS: usize = 36;

/// Smallest observed-cloud size the network accepts (spec §4 step 1 skips smaller ones).
pub const MIN_POINTS: usize = 32;

/// Width of a point encoder's global feature: max-pooled layers 3, 4, 5 (128 + 256 + 512).
pub const ENCODER_GLOBAL: usize = 896;

/// Width of the template's global feature (mean-pooled `category_global`).
pub const TEMPLATE_GLOBAL: usize = 1024;

/// Width of the template's per-point local feature (`category_local`).
pub const TEMPLATE_LOCAL: usize = 64;

/// Trainable parameters of the reference network (spec §3.4).
pub const PARAMETER_COUNT: usize = 4_620_872;

/// One learnable layer: a `Conv1d(d_in, d_out, 1)` or a `Linear(d_in, d_out)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerSpec {
    /// PyTorch state-dict prefix; the tensors are `{key}.weight` and `{key}.bias`.
    pub key: &'static str,
    /// Input channels.
    pub d_in: usize,
    /// Output channels.
    pub d_out: usize,
    /// `true` for a `Conv1d` (PyTorch weight shape `(d_out, d_in, 1)`), `false` for a
    /// `Linear` (`(d_out, d_in)`).
    pub conv: bool,
}

impl LayerSpec {
    /// Weights plus biases.
    pub const fn params(&self) -> usize {
        self.d_in * self.d_out + self.d_out
    }

    /// The PyTorch shape of the weight.
    pub fn torch_weight_shape(&self) -> Vec<usize> {
        if self.conv {
            vec![self.d_out, self.d_in, 1]
        } else {
            vec![self.d_out, self.d_in]
        }
    }
}

const fn conv(key: &'static str, d_in: usize, d_out: usize) -> LayerSpec {
    LayerSpec { key, d_in, d_out, conv: true }
}

const fn fc(key: &'static str, d_in: usize, d_out: usize) -> LayerSpec {
    LayerSpec { key, d_in, d_out, conv: false }
}

/// Per-point input of the deformation head: template xyz, template local feature.
pub const DEFORMATION_POINT_IN: usize = 3 + TEMPLATE_LOCAL;
/// Per-point input of the sym and vote heads: xyz only.
pub const XYZ_IN: usize = 3;
/// Per-sample input shared by the three point heads: template global, instance global.
pub const HEAD_GLOBAL_IN: usize = TEMPLATE_GLOBAL + ENCODER_GLOBAL;

/// Every layer in network order. Index ranges of the sub-networks are in [`Part`].
pub const LAYERS: [LayerSpec; 34] = [
    conv("encoder_decoder.posefeat.e_conv1", 3, 64),
    conv("encoder_decoder.posefeat.e_conv2", 64, 64),
    conv("encoder_decoder.posefeat.e_conv3", 64, 128),
    conv("encoder_decoder.posefeat.e_conv4", 128, 256),
    conv("encoder_decoder.posefeat.e_conv5", 256, 512),
    conv("encoder_decoder.transfeat.e_conv1", 3, 64),
    conv("encoder_decoder.transfeat.e_conv2", 64, 64),
    conv("encoder_decoder.transfeat.e_conv3", 64, 128),
    conv("encoder_decoder.transfeat.e_conv4", 128, 256),
    conv("encoder_decoder.transfeat.e_conv5", 256, 512),
    conv("encoder_decoder.category_local.0", 3, 64),
    conv("encoder_decoder.category_local.2", 64, 64),
    conv("encoder_decoder.category_local.4", 64, 64),
    conv("encoder_decoder.category_global.0", 64, 128),
    conv("encoder_decoder.category_global.2", 128, 1024),
    conv("encoder_decoder.deformation.0", DEFORMATION_POINT_IN + HEAD_GLOBAL_IN, 512),
    conv("encoder_decoder.deformation.2", 512, 256),
    conv("encoder_decoder.deformation.4", 256, 128),
    conv("encoder_decoder.deformation.6", 128, 64),
    conv("encoder_decoder.deformation.8", 64, 18),
    conv("encoder_decoder.sym.0", XYZ_IN + HEAD_GLOBAL_IN, 512),
    conv("encoder_decoder.sym.2", 512, 256),
    conv("encoder_decoder.sym.4", 256, 128),
    conv("encoder_decoder.sym.6", 128, 64),
    conv("encoder_decoder.sym.8", 64, 18),
    conv("encoder_decoder.vote.0", XYZ_IN + HEAD_GLOBAL_IN, 512),
    conv("encoder_decoder.vote.2", 512, 256),
    conv("encoder_decoder.vote.4", 256, 128),
    conv("encoder_decoder.vote.6", 128, 64),
    conv("encoder_decoder.vote.8", 64, 18),
    fc("encoder_decoder.reg_size.0", ENCODER_GLOBAL, 512),
    fc("encoder_decoder.reg_size.2", 512, 256),
    fc("encoder_decoder.reg_size.4", 256, 64),
    fc("encoder_decoder.reg_size.6", 64, 18),
];

/// The sub-networks, each a contiguous range of [`LAYERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Point encoder on the observed cloud P.
    PoseFeat,
    /// Point encoder on the centralised coarse cloud G.
    TransFeat,
    /// Template per-point MLP.
    CategoryLocal,
    /// Template global MLP (mean-pooled).
    CategoryGlobal,
    /// Shape-alignment (template deformation) head.
    Deformation,
    /// Symmetric-cloud head.
    Sym,
    /// Object-centre vote head.
    Vote,
    /// Size regression MLP.
    RegSize,
}

impl Part {
    /// All parts in [`LAYERS`] order.
    pub const ALL: [Part; 8] = [
        Part::PoseFeat,
        Part::TransFeat,
        Part::CategoryLocal,
        Part::CategoryGlobal,
        Part::Deformation,
        Part::Sym,
        Part::Vote,
        Part::RegSize,
    ];

    /// The part's layers as a range of [`LAYERS`].
    pub const fn range(self) -> std::ops::Range<usize> {
        match self {
            Part::PoseFeat => 0..5,
            Part::TransFeat => 5..10,
            Part::CategoryLocal => 10..13,
            Part::CategoryGlobal => 13..15,
            Part::Deformation => 15..20,
            Part::Sym => 20..25,
            Part::Vote => 25..30,
            Part::RegSize => 30..34,
        }
    }
}

/// Parameters per part, as in the table of spec §3.4.
pub fn part_params(part: Part) -> usize {
    LAYERS[part.range()].iter().map(LayerSpec::params).sum()
}

/// Total trainable parameters according to [`LAYERS`].
pub fn total_params() -> usize {
    LAYERS.iter().map(LayerSpec::params).sum()
}
