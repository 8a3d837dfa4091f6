//! `sarnet predict`: pose and size of one instance of a depth image and its mask.

use clap::Args;
use sarnet_renderer::camera::Intrinsics;
use sarnet_renderer::Category;
use sarnet_trainer::eval::{predict_files, PredictRequest};
use sarnet_trainer::model::Backend;
use std::path::PathBuf;

#[derive(Args)]
pub struct PredictArgs {
    /// Model file (from `sarnet train` or `sarnet import-torch`).
    #[arg(long)]
    model: PathBuf,
    /// Depth image: EXR (metres, channel Z), 16-bit PNG (millimetres, as Real275 and
    /// RealSense) or the NOCS CAMERA 3-channel 8-bit PNG (mm = 256·G + R). 0 = no depth.
    #[arg(long)]
    depth: PathBuf,
    /// Instance mask PNG of the same size: 8- or 16-bit gray ids (for colour PNGs the red
    /// channel, which is what NOCS tools read as BGR channel 2).
    #[arg(long)]
    mask: PathBuf,
    /// Id of the instance in the mask.
    #[arg(long)]
    instance: u16,
    /// Category: bottle, bowl, camera, can, laptop or mug.
    #[arg(long)]
    category: Category,
    /// Intrinsics: camera, real, d435, fx,fy,cx,cy or width,height,fx,fy,cx,cy.
    #[arg(long, default_value = "camera", value_parser = Intrinsics::parse)]
    intrinsics: Intrinsics,
    /// Colour image (PNG, same size) to draw the overlay on; default the depth image in gray
    /// with the instance's pixels colour-mapped.
    #[arg(long)]
    color: Option<PathBuf>,
    /// Category templates: a dataset folder (DIR/templates/) or a folder of
    /// `{category}_fps_36_normalized.obj`; default the model's run folder.
    #[arg(long)]
    templates: Option<PathBuf>,
    /// Points back-projected from the mask (the reference resamples every instance to 2048;
    /// 32 to 65,536; at least 816 with --segmenter). The purification stages then drop some;
    /// what is left is the network input.
    #[arg(long, default_value_t = 2048)]
    points: usize,
    /// 3D-GCN segmenter file (from `sarnet import-torch` of a reference 3D-GCN checkpoint):
    /// keeps the points it labels as the object, dropping the table and background pixels a
    /// detector's mask lets in (spec §4 step 5).
    #[arg(long)]
    segmenter: Option<PathBuf>,
    /// Skip the statistical outlier filter (open3d's rule: 50 neighbours, 1 standard
    /// deviation), which runs by default because predict works on real sensor data.
    #[arg(long)]
    no_outlier_filter: bool,
    /// With --segmenter, skip the gap cut: by default the points the segmenter keeps beyond
    /// the first empty shell around the cloud (a shell half as wide as the points' median
    /// distance from their median) are dropped. The paper's pipeline has no such stage.
    #[arg(long)]
    no_gap_cut: bool,
    /// Seed of the point subset and RANSAC.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output JSON: pose_cv (object → OpenCV camera, metres), size_m, bbox, pixel count,
    /// points_kept by each stage (mask, segmenter, gap_cut, outlier_filter).
    #[arg(long)]
    out: PathBuf,
    /// Also draw the predicted box and axes into this PNG.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Backend: cpu, wgpu or cuda.
    #[arg(long, default_value = "cpu")]
    backend: Backend,
}

pub fn run(a: PredictArgs) -> anyhow::Result<()> {
    let request = PredictRequest {
        model: a.model,
        depth: a.depth,
        mask: a.mask,
        instance: a.instance,
        category: a.category,
        intrinsics: a.intrinsics,
        color: a.color,
        templates: a.templates,
        points: a.points,
        seed: a.seed,
        segmenter: a.segmenter,
        gap_cut: !a.no_gap_cut,
        outlier_filter: !a.no_outlier_filter,
        out: a.out,
        overlay: a.overlay,
        backend: a.backend,
    };
    let prediction = predict_files(&request)?;
    super::print_json(&prediction)?;
    if let Some(path) = &request.overlay {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
