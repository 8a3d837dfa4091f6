//! Checkpoint reading and key/shape checking for [`import_torch`].

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use pytorch_reader::{DType, PytorchReader, Tensor as TorchTensor};

use crate::model::architecture::LAYERS;
use crate::model::error::{Error, Result};
use crate::model::file::save_model;
use crate::model::weights::{HostLayer, HostWeights};
use crate::segmenter::architecture::params as seg_params;
use crate::segmenter::{save_segmenter, SegWeights};
use sarnet_renderer::Category;

/// Prefix of every state-dict key of a `DataParallel` save, stripped when present.
const KEY_PREFIX_DATA_PARALLEL: &str = "module.";

/// The reference network a checkpoint holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Network {
    /// SAR-Net (`net_respo/net_sarnet.py`): written as a model file.
    SarNet,
    /// The 3D-GCN segmenter (`net_respo/net_seg3d.py`): written as a segmenter file.
    Segmenter,
}

/// What [`import_torch`] read.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ImportReport {
    /// Which network the checkpoint held.
    pub network: Network,
    /// Tensors read (68 for SAR-Net, 19 for the segmenter).
    pub tensors: usize,
    /// Parameters read (4,620,872 for SAR-Net, 1,687,564 for the segmenter).
    pub parameters: usize,
    /// The key prefix that was stripped (`"net."` for a training checkpoint, `""` for a bare
    /// state dict).
    pub stripped_prefix: String,
}

/// A reference checkpoint's state dict: its tensors with the `net.` / `module.` prefixes
/// stripped, the prefix that was stripped, and the file it came from (named by every error).
struct StateDict<'a> {
    path: &'a Path,
    tensors: HashMap<String, TorchTensor>,
    stripped: String,
}

/// Reads the state dict of the checkpoint at `path`.
fn read_state_dict(path: &Path) -> Result<StateDict<'_>> {
    // A training checkpoint keeps the weights under `net` (next to e.g. `epoch` or an
    // optimizer state, which are not read); otherwise the file is the state dict itself.
    let (reader, mut stripped) = match PytorchReader::with_top_level_key(path, "net") {
        Ok(reader) if !reader.is_empty() => (reader, "net.".to_string()),
        _ => (
            PytorchReader::new(path).map_err(|e| {
                Error::format(path, format!("not a readable PyTorch checkpoint: {e}"))
            })?,
            String::new(),
        ),
    };
    let mut tensors: HashMap<String, TorchTensor> = reader.into_tensors();
    // A `DataParallel` model prefixes every key with `module.`.
    let prefix = KEY_PREFIX_DATA_PARALLEL;
    if !tensors.is_empty() && tensors.keys().all(|k| k.starts_with(prefix)) {
        tensors = tensors.into_iter().map(|(k, v)| (k[prefix.len()..].to_string(), v)).collect();
        stripped.push_str(prefix);
    }
    Ok(StateDict { path, tensors, stripped })
}

/// Refuses tensors outside `expected`, naming them and the network they were checked against.
fn refuse_unexpected(
    dict: &StateDict<'_>,
    expected: &BTreeSet<String>,
    network: &str,
) -> Result<()> {
    let mut names: Vec<&str> =
        dict.tensors.keys().filter(|k| !expected.contains(*k)).map(String::as_str).collect();
    if names.is_empty() {
        return Ok(());
    }
    names.sort_unstable();
    Err(Error::format(
        dict.path,
        format!("unexpected tensors (not a {network} state dict?): {}", names.join(", ")),
    ))
}

/// Which reference network a state dict holds, told apart by its keys: the 3D-GCN's
/// `conv_0.directions` and `conv1d_block.*` never occur in SAR-Net (`encoder_decoder.*`).
pub fn is_segmenter_state_dict<V>(tensors: &HashMap<String, V>) -> bool {
    tensors.keys().any(|k| k == "conv_0.directions" || k.starts_with("conv1d_block."))
}

/// Reads a reference SAR-Net checkpoint into host weights, checking that every key of spec
/// §3.4 is present with its exact shape, that no other tensor is present, and that all values
/// are finite. Float64, float16 and bfloat16 storages are converted to f32; other dtypes are
/// refused by name.
pub fn read_torch_checkpoint(path: &Path) -> Result<(HostWeights, ImportReport)> {
    let dict = read_state_dict(path)?;
    if is_segmenter_state_dict(&dict.tensors) {
        return Err(Error::format(
            path,
            "this is a 3D-GCN segmenter checkpoint, not SAR-Net (`sarnet import-torch` converts \
             it to a segmenter file)",
        ));
    }
    read_sarnet(dict)
}

fn read_sarnet(dict: StateDict<'_>) -> Result<(HostWeights, ImportReport)> {
    // Non-tensor entries (e.g. `epoch`) never appear as tensors; anything left that is not a
    // known key means a different network.
    let expected: BTreeSet<String> = LAYERS
        .iter()
        .flat_map(|s| [format!("{}.weight", s.key), format!("{}.bias", s.key)])
        .collect();
    refuse_unexpected(&dict, &expected, "SAR-Net")?;
    let mut layers = Vec::with_capacity(LAYERS.len());
    let mut count = 0;
    for spec in &LAYERS {
        let weight = take(&dict, &format!("{}.weight", spec.key), &spec.torch_weight_shape())?;
        let bias = take(&dict, &format!("{}.bias", spec.key), &[spec.d_out])?;
        count += weight.len() + bias.len();
        layers.push(HostLayer { weight, bias });
    }
    let report = ImportReport {
        network: Network::SarNet,
        tensors: 2 * LAYERS.len(),
        parameters: count,
        stripped_prefix: dict.stripped,
    };
    Ok((HostWeights { layers }, report))
}

/// Reads one tensor as f32, checking its presence, shape and values.
fn take(dict: &StateDict<'_>, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
    let (tensors, path) = (&dict.tensors, dict.path);
    let tensor =
        tensors.get(name).ok_or_else(|| Error::format(path, format!("missing tensor `{name}`")))?;
    if tensor.shape() != shape {
        return Err(Error::format(
            path,
            format!("tensor `{name}` has shape {:?}, expected {shape:?}", tensor.shape()),
        ));
    }
    let bytes = tensor
        .read()
        .map_err(|e| Error::format(path, format!("cannot read tensor `{name}`: {e}")))?;
    let values: Vec<f32> = match tensor.dtype() {
        DType::F32 => {
            bytes.chunks_exact(4).map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]])).collect()
        }
        DType::F64 => bytes
            .chunks_exact(8)
            .map(|b| f64::from_ne_bytes(b.try_into().expect("8 bytes")) as f32)
            .collect(),
        DType::F16 => {
            bytes.chunks_exact(2).map(|b| half::f16::from_ne_bytes([b[0], b[1]]).to_f32()).collect()
        }
        DType::BF16 => bytes
            .chunks_exact(2)
            .map(|b| half::bf16::from_ne_bytes([b[0], b[1]]).to_f32())
            .collect(),
        other => {
            return Err(Error::format(
                path,
                format!(
                    "tensor `{name}` is stored as {other:?}; weights must be float32, float64, \
                     float16 or bfloat16 (converted to float32)"
                ),
            ))
        }
    };
    if values.len() != tensor.num_elements() {
        return Err(Error::format(
            path,
            format!(
                "tensor `{name}`: {} values read, its shape {shape:?} needs {}",
                values.len(),
                tensor.num_elements()
            ),
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::format(
            path,
            format!("tensor `{name}` has a non-finite value at flat index {i}"),
        ));
    }
    Ok(values)
}

/// Reads a reference 3D-GCN checkpoint (`GCN3D(12, 6, 1, 50)`) into segmenter weights,
/// with the same checks as [`read_torch_checkpoint`].
pub fn read_torch_segmenter(path: &Path) -> Result<(SegWeights, ImportReport)> {
    read_segmenter(read_state_dict(path)?)
}

fn read_segmenter(dict: StateDict<'_>) -> Result<(SegWeights, ImportReport)> {
    let specs = seg_params();
    let expected: BTreeSet<String> = specs.iter().map(|s| s.key.clone()).collect();
    refuse_unexpected(&dict, &expected, "3D-GCN")?;
    let mut values = Vec::with_capacity(specs.len());
    for spec in &specs {
        values.push(take(&dict, &spec.key, &spec.torch_shape)?);
    }
    let weights = SegWeights { tensors: values };
    let report = ImportReport {
        network: Network::Segmenter,
        tensors: specs.len(),
        parameters: weights.num_params(),
        stripped_prefix: dict.stripped,
    };
    Ok((weights, report))
}

/// `sarnet import-torch --checkpoint FILE --out MODEL`: converts a reference checkpoint to a
/// model file (SAR-Net) or a segmenter file (3D-GCN, trained on all six categories), telling
/// the two apart by their keys; written atomically.
pub fn import_torch(checkpoint: &Path, out: &Path) -> Result<ImportReport> {
    let dict = read_state_dict(checkpoint)?;
    if is_segmenter_state_dict(&dict.tensors) {
        let (weights, report) = read_segmenter(dict)?;
        save_segmenter(out, &weights, &Category::ALL)?;
        Ok(report)
    } else {
        let (weights, report) = read_sarnet(dict)?;
        save_model(out, &weights)?;
        Ok(report)
    }
}
