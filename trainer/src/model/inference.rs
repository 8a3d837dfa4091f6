//! Test-mode inference on tensors from a safetensors file (`sarnet forward`).
//!
//! Input: `points` f32 `[B, N, 3]` (N ≥ 32), `template` f32 `[B, 36, 3]`, `category` integer
//! `[B]` (0..6). Output: `pred_sa` `[B, 36, 3]`, `pred_sc` `[B, N, 3]`, `pred_oc`
//! `[B, 2N, 3]`, `pred_os` `[B, 3]`.

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};

use super::architecture::{MIN_POINTS, TEMPLATE_POINTS};
use super::error::{Error, Result};
use super::file::load_model;
use super::network::{CoarseShape, SarNet, SarNetInput, SarNetOutput};
use super::storage::{
    read_categories, read_f32, read_points_file, safetensors_bytes, write_atomic,
};
use super::weights::tensor_values;

/// Samples run through the network at once by [`forward_file`] (bounds memory; results do
/// not depend on it because every sample is normalised on its own).
pub const FORWARD_CHUNK: usize = 16;

/// A batch of network inputs on the host.
#[derive(Debug, Clone, PartialEq)]
pub struct HostInput {
    /// Samples.
    pub batch: usize,
    /// Points per sample.
    pub points_per_sample: usize,
    /// `[B, N, 3]` row-major.
    pub points: Vec<f32>,
    /// `[B, 36, 3]` row-major.
    pub template: Vec<f32>,
    /// `[B]`, each `< 6`.
    pub categories: Vec<usize>,
}

/// Network outputs on the host, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct HostOutput {
    /// `[B, 36, 3]`.
    pub sa: Vec<f32>,
    /// `[B, N, 3]`.
    pub sc: Vec<f32>,
    /// `[B, 2N, 3]`.
    pub oc: Vec<f32>,
    /// `[B, 3]`.
    pub os: Vec<f32>,
}

impl HostInput {
    /// Reads and validates `points`, `template` and `category` from a safetensors file.
    pub fn read(path: &Path) -> Result<Self> {
        read_points_file(path, |st, batch, n, points| {
            if n < MIN_POINTS {
                return Err(Error::format(
                    path,
                    format!("`points` has {n} points per sample; at least {MIN_POINTS} are needed"),
                ));
            }
            let (_, template) =
                read_f32(st, "template", &[Some(batch), Some(TEMPLATE_POINTS), Some(3)], path)?;
            let categories = read_categories(st, batch, path)?;
            for (name, values) in [("points", &points), ("template", &template)] {
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    return Err(Error::format(
                        path,
                        format!(
                            "tensor `{name}` has a non-finite value in sample {}",
                            i / (values.len() / batch)
                        ),
                    ));
                }
            }
            Ok(HostInput { batch, points_per_sample: n, points, template, categories })
        })
    }

    /// Samples `start..end` as network input on `device`.
    pub fn to_device(&self, start: usize, end: usize, device: &Device) -> SarNetInput {
        let n = self.points_per_sample;
        let b = end - start;
        SarNetInput {
            points: Tensor::from_data(
                TensorData::new(self.points[start * n * 3..end * n * 3].to_vec(), [b, n, 3]),
                device,
            ),
            template: Tensor::from_data(
                TensorData::new(
                    self.template[start * TEMPLATE_POINTS * 3..end * TEMPLATE_POINTS * 3].to_vec(),
                    [b, TEMPLATE_POINTS, 3],
                ),
                device,
            ),
            categories: self.categories[start..end].to_vec(),
        }
    }
}

impl HostOutput {
    /// Copies network outputs to the host.
    pub fn from_output(out: SarNetOutput) -> Self {
        HostOutput {
            sa: tensor_values(out.sa.without_autodiff()),
            sc: tensor_values(out.sc.without_autodiff()),
            oc: tensor_values(out.oc.without_autodiff()),
            os: tensor_values(out.os.without_autodiff()),
        }
    }

    fn extend(&mut self, other: HostOutput) {
        self.sa.extend(other.sa);
        self.sc.extend(other.sc);
        self.oc.extend(other.oc);
        self.os.extend(other.os);
    }
}

/// Runs the network in test mode (predicted symmetric cloud) on every sample of `input`,
/// [`FORWARD_CHUNK`] samples at a time.
pub fn predict(model: &SarNet, input: &HostInput) -> HostOutput {
    let device = model.device();
    let mut all = HostOutput { sa: Vec::new(), sc: Vec::new(), oc: Vec::new(), os: Vec::new() };
    let mut start = 0;
    while start < input.batch {
        let end = (start + FORWARD_CHUNK).min(input.batch);
        let batch = input.to_device(start, end, &device);
        all.extend(HostOutput::from_output(model.forward(&batch, CoarseShape::Predicted)));
        start = end;
    }
    all
}

/// Summary of a [`forward_file`] run.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ForwardSummary {
    /// Samples processed.
    pub batch: usize,
    /// Points per sample.
    pub points: usize,
}

/// `sarnet forward --model MODEL --input IN --out OUT`: loads a model file, runs test-mode
/// inference on `device` and writes `pred_sa`, `pred_sc`, `pred_oc`, `pred_os` atomically.
pub fn forward_file(
    model: &Path,
    input: &Path,
    out: &Path,
    device: &Device,
) -> Result<ForwardSummary> {
    let weights = load_model(model)?;
    let input = HostInput::read(input)?;
    let net = weights.to_model(device);
    let pred = predict(&net, &input);
    let (b, n) = (input.batch, input.points_per_sample);
    let tensors = vec![
        ("pred_sa".to_string(), vec![b, TEMPLATE_POINTS, 3], pred.sa),
        ("pred_sc".to_string(), vec![b, n, 3], pred.sc),
        ("pred_oc".to_string(), vec![b, 2 * n, 3], pred.oc),
        ("pred_os".to_string(), vec![b, 3], pred.os),
    ];
    let bytes = safetensors_bytes(&tensors, r#"{"format":"sarnet-forward","version":1}"#, out)?;
    write_atomic(out, &bytes)?;
    Ok(ForwardSummary { batch: b, points: n })
}
