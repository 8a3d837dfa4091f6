//! The SAR-Net network (spec §3): encoders, template branch, heads and the forward pass with
//! teacher forcing.

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor};

use super::architecture::{Part, LAYERS};
use super::encoders::{PointEncoder, TemplateBranch};
use super::heads::{PointHead, SizeHead};
use super::host_epilogue::runs_on_host;
use super::layers::category_one_hot;

/// The SAR-Net network (4,620,872 parameters).
#[derive(Module, Debug)]
pub struct SarNet {
    /// Encoder of the observed cloud P.
    pub posefeat: PointEncoder,
    /// Encoder of the centralised coarse cloud G.
    pub transfeat: PointEncoder,
    /// Template branch (`category_local`, `category_global`).
    pub template: TemplateBranch,
    /// Shape-alignment head: template deformation offsets.
    pub deformation: PointHead,
    /// Symmetric-cloud head: absolute symmetric points.
    pub sym: PointHead,
    /// Object-centre vote head: offsets from the coarse-cloud points.
    pub vote: PointHead,
    /// Size head.
    pub reg_size: SizeHead,
}

/// The network's inputs for one batch.
#[derive(Debug, Clone)]
pub struct SarNetInput {
    /// Observed cloud in frame P, `[B, N, 3]`, N ≥ 32.
    pub points: Tensor<3>,
    /// Category template, `[B, 36, 3]`.
    pub template: Tensor<3>,
    /// Category index (0..6) of each sample.
    pub categories: Vec<usize>,
}

/// What the network predicts.
#[derive(Debug, Clone)]
pub struct SarNetOutput {
    /// Deformed template `K + Δ`, `[B, 36, 3]`.
    pub sa: Tensor<3>,
    /// Symmetric cloud, `[B, N, 3]`.
    pub sc: Tensor<3>,
    /// Object-centre votes in frame P, `[B, 2N, 3]`: offsets added to `[points ; coarse]`.
    pub oc: Tensor<3>,
    /// Normalised object size, `[B, 3]`.
    pub os: Tensor<2>,
}

/// Which symmetric cloud forms the coarse shape `G' = [P ; SC]` (spec §3.3 step 4).
// One value per forward pass, moved in: boxing the tensor would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum CoarseShape {
    /// Test mode: the predicted symmetric cloud.
    Predicted,
    /// Training mode (teacher forcing): the ground-truth symmetric cloud `[B, N, 3]`.
    GroundTruth(Tensor<3>),
}

impl SarNet {
    /// Assembles the network from its 34 layers in [`LAYERS`] order.
    ///
    /// # Panics
    /// If `layers` does not have one layer per [`LAYERS`] entry; callers build the list from
    /// that table.
    pub fn from_layers(layers: Vec<Linear>) -> Self {
        assert_eq!(layers.len(), LAYERS.len(), "one layer per LAYERS entry");
        let mut iter = layers.into_iter();
        let mut take =
            |part: Part| -> Vec<Linear> { iter.by_ref().take(part.range().len()).collect() };
        let posefeat = PointEncoder { layers: take(Part::PoseFeat) };
        let transfeat = PointEncoder { layers: take(Part::TransFeat) };
        let local = take(Part::CategoryLocal);
        let global = take(Part::CategoryGlobal);
        let deformation = PointHead { layers: take(Part::Deformation) };
        let sym = PointHead { layers: take(Part::Sym) };
        let vote = PointHead { layers: take(Part::Vote) };
        let reg_size = SizeHead { layers: take(Part::RegSize) };
        SarNet {
            posefeat,
            transfeat,
            template: TemplateBranch { local, global },
            deformation,
            sym,
            vote,
            reg_size,
        }
    }

    /// The 34 layers in [`LAYERS`] order.
    pub fn layers(&self) -> Vec<&Linear> {
        let mut out = Vec::with_capacity(LAYERS.len());
        out.extend(&self.posefeat.layers);
        out.extend(&self.transfeat.layers);
        out.extend(&self.template.local);
        out.extend(&self.template.global);
        out.extend(&self.deformation.layers);
        out.extend(&self.sym.layers);
        out.extend(&self.vote.layers);
        out.extend(&self.reg_size.layers);
        out
    }

    /// Takes the network apart into its 34 layers in [`LAYERS`] order (the inverse of
    /// [`SarNet::from_layers`]).
    pub fn into_layers(self) -> Vec<Linear> {
        let mut out = Vec::with_capacity(LAYERS.len());
        out.extend(self.posefeat.layers);
        out.extend(self.transfeat.layers);
        out.extend(self.template.local);
        out.extend(self.template.global);
        out.extend(self.deformation.layers);
        out.extend(self.sym.layers);
        out.extend(self.vote.layers);
        out.extend(self.reg_size.layers);
        out
    }

    /// The device the weights live on.
    pub fn device(&self) -> Device {
        self.posefeat.layers[0].weight.val().device()
    }

    /// Runs the network (spec §3.3, forward order 1–7).
    ///
    /// Categories must be `< 6`; shapes must agree (`template` has 36 points; `GroundTruth`
    /// has the shape of `points`). Validate untrusted input before calling.
    pub fn forward(&self, input: &SarNetInput, coarse: CoarseShape) -> SarNetOutput {
        if runs_on_host(&input.points.device()) {
            // On one of rayon's workers, the matrix products and host epilogues split their
            // work with the calling thread instead of waking the pool and sleeping on it.
            return rayon::scope(|_| self.forward_here(input, coarse));
        }
        self.forward_here(input, coarse)
    }

    fn forward_here(&self, input: &SarNetInput, coarse: CoarseShape) -> SarNetOutput {
        let device = input.points.device();
        let one_hot = category_one_hot(&input.categories, &device);

        // 1–2: instance feature of P and the template features.
        let f_p = self.posefeat.forward(input.points.clone());
        let template = self.template.forward(input.template.clone());

        // 3: deformation offsets and the symmetric cloud.
        let head_global = Tensor::cat(vec![template.global.clone(), f_p], 1);
        let deform_point = Tensor::cat(vec![input.template.clone(), template.local], 2);
        let delta = self.deformation.forward(deform_point, head_global.clone(), one_hot.clone());
        let sa = input.template.clone() + delta;
        let sc = self.sym.forward(input.points.clone(), head_global, one_hot.clone());

        // 4–5: the coarse shape G' = [P ; SC_used] and its centralised copy G.
        let sc_used = match coarse {
            CoarseShape::Predicted => sc.clone(),
            CoarseShape::GroundTruth(gt) => gt,
        };
        let coarse_raw = Tensor::cat(vec![input.points.clone(), sc_used], 1);
        let centred = coarse_raw.clone() - coarse_raw.clone().mean_dim(1);

        // 6–7: coarse-shape feature, votes and size.
        let f_g = self.transfeat.forward(centred.clone());
        let vote_global = Tensor::cat(vec![template.global, f_g.clone()], 1);
        let oc = self.vote.forward(centred, vote_global, one_hot.clone()) + coarse_raw;
        let os = self.reg_size.forward(f_g, one_hot);
        SarNetOutput { sa, sc, oc, os }
    }
}
