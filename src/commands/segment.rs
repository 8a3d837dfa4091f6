//! `sarnet segment-forward`: the 3D-GCN segmenter on points from a safetensors file.

use std::path::PathBuf;

use clap::Args;
use sarnet_trainer::model::Backend;
use sarnet_trainer::segmenter;

#[derive(Args)]
pub struct SegmentForwardArgs {
    /// Segmenter file (from `sarnet import-torch` of a reference 3D-GCN checkpoint).
    #[arg(long)]
    model: PathBuf,
    /// safetensors with `points` f32 [B, N, 3] (normalised: minus the centroid, divided by the
    /// max radius; N ≥ 816), `category` int [B] (0..5, bottle … mug), and optionally
    /// `pool_index_1` int [N/4] and `pool_index_2` int [N/16], the rows each pooling keeps,
    /// shared by the batch (absent: a draw seeded by --seed).
    #[arg(long)]
    input: PathBuf,
    /// safetensors to write: `logits` f32 [B, N, 12] (labels 2c = not the object, 2c + 1 = the
    /// object of category c).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the pooling draw when the input gives no pool indices.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Compute backend of the network (cpu, or wgpu / cuda where built in).
    #[arg(long, default_value = "cpu")]
    backend: Backend,
}

pub fn forward(a: SegmentForwardArgs) -> anyhow::Result<()> {
    let device = a.backend.device()?;
    let summary = segmenter::segment_forward_file(&a.model, &a.input, &a.out, &device, a.seed)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}
