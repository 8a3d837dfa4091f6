//! The model file: a safetensors file holding the 68 weight and bias tensors under their
//! PyTorch state-dict names (`encoder_decoder.posefeat.e_conv1.weight`, ...), f32, weights as
//! `[d_out, d_in]` (a Conv1d's kernel axis of 1 dropped), and the metadata entry
//! `sarnet = {"format":"sarnet-model","version":1,...}`.

use std::path::Path;

use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};

use super::architecture::{total_params, LAYERS};
use super::error::{Error, Result};
use super::storage::{
    parse, read_f32, read_with_metadata, safetensors_bytes, write_atomic, NamedF32,
};
use super::weights::{HostLayer, HostWeights};

/// `format` value of a model file's metadata.
pub const MODEL_FORMAT: &str = "sarnet-model";
/// `format` value of a 3D-GCN segmenter file (`crate::segmenter::file`); named here so each
/// loader can tell a user who swapped the two files what they gave.
pub const SEGMENTER_FORMAT: &str = "sarnet-segmenter";
/// Current model file version.
pub const MODEL_VERSION: u32 = 1;

/// The metadata entry of a model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMetadata {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// [`MODEL_VERSION`].
    pub version: u32,
    /// Trainable parameters (4,620,872).
    pub parameters: usize,
}

/// The weight tensors of `weights` named `{prefix}{key}.weight` / `.bias`, weights `[d_out, d_in]`.
pub fn named_tensors(weights: &HostWeights, prefix: &str) -> Vec<NamedF32> {
    let mut out = Vec::with_capacity(2 * LAYERS.len());
    for (spec, layer) in weights.iter() {
        out.push((
            format!("{prefix}{}.weight", spec.key),
            vec![spec.d_out, spec.d_in],
            layer.weight.clone(),
        ));
        out.push((format!("{prefix}{}.bias", spec.key), vec![spec.d_out], layer.bias.clone()));
    }
    out
}

/// Reads the tensors written by [`named_tensors`] with the same `prefix`, checking names,
/// shapes and that every value is finite.
pub fn weights_from_safetensors(
    st: &SafeTensors<'_>,
    prefix: &str,
    path: &Path,
) -> Result<HostWeights> {
    let mut layers = Vec::with_capacity(LAYERS.len());
    for spec in &LAYERS {
        let w_name = format!("{prefix}{}.weight", spec.key);
        let b_name = format!("{prefix}{}.bias", spec.key);
        let (_, weight) = read_f32(st, &w_name, &[Some(spec.d_out), Some(spec.d_in)], path)?;
        let (_, bias) = read_f32(st, &b_name, &[Some(spec.d_out)], path)?;
        for (name, values) in [(&w_name, &weight), (&b_name, &bias)] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(Error::format(
                    path,
                    format!("tensor `{name}` has a non-finite value at flat index {i}"),
                ));
            }
        }
        layers.push(HostLayer { weight, bias });
    }
    Ok(HostWeights { layers })
}

/// Writes a model file atomically. Equal weights give equal bytes.
pub fn save_model(path: &Path, weights: &HostWeights) -> Result<()> {
    let meta = ModelMetadata {
        format: MODEL_FORMAT.to_string(),
        version: MODEL_VERSION,
        parameters: weights.num_params(),
    };
    let json = serde_json::to_string(&meta).expect("metadata serialises");
    let bytes = safetensors_bytes(&named_tensors(weights, ""), &json, path)?;
    write_atomic(path, &bytes)
}

/// Reads a model file written by [`save_model`], checking its metadata, every tensor's name,
/// dtype and shape, and that no unexpected tensor is present.
pub fn load_model(path: &Path) -> Result<HostWeights> {
    let missing = "not a sarnet model file (no `sarnet` metadata)";
    let (bytes, meta): (_, ModelMetadata) = read_with_metadata(path, missing, "`sarnet`")?;
    if meta.format == SEGMENTER_FORMAT {
        return Err(Error::format(
            path,
            "this is a 3D-GCN segmenter, not a SAR-Net pose model (give it as --segmenter)",
        ));
    }
    if meta.format != MODEL_FORMAT {
        return Err(Error::format(
            path,
            format!("format is `{}`, expected `{MODEL_FORMAT}`", meta.format),
        ));
    }
    if meta.version != MODEL_VERSION {
        return Err(Error::format(
            path,
            format!(
                "model file version {} is not supported (expected {MODEL_VERSION})",
                meta.version
            ),
        ));
    }
    let st = parse(&bytes, path)?;
    let expected = 2 * LAYERS.len();
    if st.len() != expected {
        let known: std::collections::HashSet<String> =
            named_tensors_names("").into_iter().collect();
        let extra: Vec<&str> = st.names().into_iter().filter(|n| !known.contains(*n)).collect();
        if !extra.is_empty() {
            return Err(Error::format(path, format!("unexpected tensors: {}", extra.join(", "))));
        }
    }
    let weights = weights_from_safetensors(&st, "", path)?;
    debug_assert_eq!(weights.num_params(), total_params());
    Ok(weights)
}

/// The 68 tensor names of a model file with `prefix`.
pub fn named_tensors_names(prefix: &str) -> Vec<String> {
    LAYERS
        .iter()
        .flat_map(|s| [format!("{prefix}{}.weight", s.key), format!("{prefix}{}.bias", s.key)])
        .collect()
}
