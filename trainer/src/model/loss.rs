//! Training targets and the four losses of spec §3.5 (unit weights).

use burn::tensor::{Device, Tensor, TensorData};
use sarnet_renderer::Category;

use super::architecture::TEMPLATE_POINTS;
use super::network::SarNetOutput;

/// Candidate rotations of the shape-alignment target (spec §2.2 step 4).
pub const SA_CANDIDATES: usize = 12;

/// Whether category index `category` is symmetric about its y axis
/// ([`Category::is_y_symmetric`]: bottle, bowl, can).
pub fn is_y_symmetric(category: usize) -> bool {
    Category::from_index(category).is_some_and(Category::is_y_symmetric)
}

/// The 12 shape-alignment targets of one sample, `[12, 36, 3]` row-major (spec §2.2 step 4):
/// `SA_k = R · Ry(k·30°) · K` for bottle, bowl and can, and `R · K` repeated otherwise.
/// `rotation` is `R_GL` row-major, `template` the 36 points of K.
pub fn sa_targets(rotation: &[f32; 9], template: &[[f32; 3]], category: usize) -> Vec<f32> {
    let r: Vec<f64> = rotation.iter().map(|&v| v as f64).collect();
    let mut out = Vec::with_capacity(SA_CANDIDATES * template.len() * 3);
    for k in 0..SA_CANDIDATES {
        let theta =
            if is_y_symmetric(category) { (k as f64) * std::f64::consts::PI / 6.0 } else { 0.0 };
        let (s, c) = theta.sin_cos();
        for p in template {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            // Ry(θ) = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
            let q = [c * x + s * z, y, -s * x + c * z];
            for row in 0..3 {
                let v = r[row * 3] * q[0] + r[row * 3 + 1] * q[1] + r[row * 3 + 2] * q[2];
                out.push(v as f32);
            }
        }
    }
    out
}

/// Targets of one batch.
#[derive(Debug, Clone)]
pub struct Targets {
    /// Shape-alignment candidates `[B, 12, 36, 3]`.
    pub sa: Tensor<4>,
    /// Symmetric cloud `[B, N, 3]`.
    pub sc: Tensor<3>,
    /// Object centre `[B, 3]`.
    pub oc: Tensor<2>,
    /// Object size `[B, 3]`.
    pub os: Tensor<2>,
}

impl Targets {
    /// Builds targets from host data: `sa` `[B, 12, 36, 3]`, `sc` `[B, N, 3]`, `oc` and
    /// `os` `[B, 3]`, all row-major.
    pub fn from_host(
        batch: usize,
        points: usize,
        sa: Vec<f32>,
        sc: Vec<f32>,
        oc: Vec<f32>,
        os: Vec<f32>,
        device: &Device,
    ) -> Self {
        Targets {
            sa: Tensor::from_data(
                TensorData::new(sa, [batch, SA_CANDIDATES, TEMPLATE_POINTS, 3]),
                device,
            ),
            sc: Tensor::from_data(TensorData::new(sc, [batch, points, 3]), device),
            oc: Tensor::from_data(TensorData::new(oc, [batch, 3]), device),
            os: Tensor::from_data(TensorData::new(os, [batch, 3]), device),
        }
    }
}

/// The losses of one batch, each a one-element tensor.
#[derive(Debug, Clone)]
pub struct Losses {
    /// `sa + sc + oc + os`.
    pub total: Tensor<1>,
    /// Shape alignment: per sample the min over the 12 candidates of the mean |Δ|.
    pub sa: Tensor<1>,
    /// Symmetric cloud: mean |Δ|.
    pub sc: Tensor<1>,
    /// Centre votes: sum over axes of the per-axis mean |Δ| (3 × the mean).
    pub oc: Tensor<1>,
    /// Size: sum over axes of the per-axis mean |Δ| (3 × the mean).
    pub os: Tensor<1>,
}

impl Losses {
    /// The five values `[total, sa, sc, oc, os]` on the host.
    pub fn values(&self) -> [f32; 5] {
        let all = Tensor::cat(
            vec![
                self.total.clone(),
                self.sa.clone(),
                self.sc.clone(),
                self.oc.clone(),
                self.os.clone(),
            ],
            0,
        );
        let v = super::weights::tensor_values(all.without_autodiff());
        [v[0], v[1], v[2], v[3], v[4]]
    }
}

/// The losses of spec §3.5.
pub fn losses(out: &SarNetOutput, targets: &Targets) -> Losses {
    let sa = (out.sa.clone().unsqueeze_dim::<4>(1) - targets.sa.clone())
        .abs()
        .mean_dims(&[2, 3])
        .min_dim(1)
        .mean();
    let sc = (out.sc.clone() - targets.sc.clone()).abs().mean();
    let oc =
        (out.oc.clone() - targets.oc.clone().unsqueeze_dim::<3>(1)).abs().mean().mul_scalar(3.0);
    let os = (out.os.clone() - targets.os.clone()).abs().mean().mul_scalar(3.0);
    let total = sa.clone() + sc.clone() + oc.clone() + os.clone();
    Losses { total, sa, sc, oc, os }
}
