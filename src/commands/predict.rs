//! `sarnet predict`: pose and size of one instance of a depth image and its mask.

use anyhow::{bail, Context};
use clap::Args;
use sarnet_renderer::camera::Intrinsics;
use sarnet_renderer::image_io::{read_depth_exr, read_png};
use sarnet_trainer::eval::{
    predict_depth_instance, BoxStyle, DepthAndMask, Picture, PinholeCamera,
};
use sarnet_trainer::model::{load_model, Backend};
use sarnet_trainer::train::dataset::{read_templates, CATEGORY_NAMES};
use std::path::{Path, PathBuf};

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
    category: String,
    /// Intrinsics: camera, real, d435, fx,fy,cx,cy or width,height,fx,fy,cx,cy.
    #[arg(long, default_value = "camera")]
    intrinsics: String,
    /// Colour image (PNG, same size) to draw the overlay on; default the depth image in gray
    /// with the instance's pixels colour-mapped.
    #[arg(long)]
    color: Option<PathBuf>,
    /// Category templates: a dataset folder (DIR/templates/) or a folder of
    /// `{category}_fps_36_normalized.obj`; default the model's run folder.
    #[arg(long)]
    templates: Option<PathBuf>,
    /// Points fed to the network (the reference resamples every instance to 2048).
    #[arg(long, default_value_t = 2048)]
    points: usize,
    /// Seed of the point subset and RANSAC.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output JSON: pose_cv (object → OpenCV camera, metres), size_m, bbox, pixel count.
    #[arg(long)]
    out: PathBuf,
    /// Also draw the predicted box and axes into this PNG.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Backend: cpu, wgpu or cuda.
    #[arg(long, default_value = "cpu")]
    backend: String,
}

/// Depth in metres from an EXR or PNG.
pub fn read_depth_m(path: &Path) -> anyhow::Result<(u32, u32, Vec<f32>)> {
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if is_exr {
        let d = read_depth_exr(path)?;
        return Ok((d.width, d.height, d.depth));
    }
    let img = read_png(path)?;
    let depth = match img.channels {
        1 if is_16_bit(path)? => img.samples.iter().map(|&mm| mm as f32 / 1000.0).collect(),
        3 | 4 => img
            .samples
            .chunks_exact(img.channels as usize)
            .map(|p| {
                let mm = 256 * p[1] as u32 + p[0] as u32;
                if mm == 32001 { 0.0 } else { mm as f32 / 1000.0 }
            })
            .collect(),
        c => bail!(
            "{}: depth PNG must be 16-bit gray (millimetres) or 8-bit RGB (NOCS CAMERA), not {c}-channel 8-bit",
            path.display()
        ),
    };
    Ok((img.width, img.height, depth))
}

fn is_16_bit(path: &Path) -> anyhow::Result<bool> {
    let file = std::fs::File::open(path).with_context(|| path.display().to_string())?;
    let info = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(info.info().bit_depth == png::BitDepth::Sixteen)
}

/// Instance ids from a mask PNG.
pub fn read_mask(path: &Path) -> anyhow::Result<(u32, u32, Vec<u16>)> {
    let img = read_png(path)?;
    // Gray (+alpha): the gray value; RGB(A): the red channel.
    let ids = img
        .samples
        .chunks_exact(img.channels as usize)
        .map(|p| p[0])
        .collect();
    Ok((img.width, img.height, ids))
}

/// RGB8 of a colour PNG (gray expanded).
fn read_color(path: &Path) -> anyhow::Result<(u32, u32, Vec<u8>)> {
    let img = read_png(path)?;
    let c = img.channels as usize;
    let wide = is_16_bit(path)?;
    let scale = |v: u16| if wide { (v >> 8) as u8 } else { v as u8 };
    let rgb = img
        .samples
        .chunks_exact(c)
        .flat_map(|p| {
            if c >= 3 {
                [scale(p[0]), scale(p[1]), scale(p[2])]
            } else {
                [scale(p[0]); 3]
            }
        })
        .collect();
    Ok((img.width, img.height, rgb))
}

pub fn category_index(name: &str) -> anyhow::Result<usize> {
    CATEGORY_NAMES
        .iter()
        .position(|c| c.eq_ignore_ascii_case(name.trim()))
        .with_context(|| {
            format!(
                "unknown category `{name}` (expected one of {})",
                CATEGORY_NAMES.join(", ")
            )
        })
}

pub fn run(a: PredictArgs) -> anyhow::Result<()> {
    let category = category_index(&a.category)?;
    let k = Intrinsics::parse(&a.intrinsics).map_err(anyhow::Error::msg)?;
    let camera = PinholeCamera {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
    };
    if a.points < 32 {
        bail!("--points must be at least 32");
    }
    let (w, h, depth) = read_depth_m(&a.depth)?;
    let (mw, mh, mask) = read_mask(&a.mask)?;
    if (mw, mh) != (w, h) {
        bail!(
            "{}: mask is {mw}x{mh}, the depth image {} is {w}x{h}",
            a.mask.display(),
            a.depth.display()
        );
    }
    if (k.width, k.height) != (w, h) {
        bail!(
            "{}: depth image is {w}x{h}, the intrinsics `{}` are for {}x{} (give width,height,fx,fy,cx,cy)",
            a.depth.display(),
            a.intrinsics,
            k.width,
            k.height
        );
    }
    let template_dir = match &a.templates {
        Some(d) => d.clone(),
        None => a.model.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let templates = read_templates(&template_dir)
        .context("reading templates (pass --templates with the training set's folder)")?;
    let model = load_model(&a.model)?.to_model(&a.backend.parse::<Backend>()?.device()?);
    let image = DepthAndMask {
        width: w as usize,
        height: h as usize,
        depth_m: &depth,
        mask: &mask,
    };
    let (prediction, estimate) = predict_depth_instance(
        &model,
        &templates[category],
        category,
        &image,
        a.instance,
        &camera,
        a.points,
        a.seed,
    )
    .with_context(|| format!("{} / {}", a.depth.display(), a.mask.display()))?;
    let json = serde_json::to_string_pretty(&prediction)?;
    sarnet_trainer::atomic_file::write_atomic(&a.out, json.as_bytes())
        .with_context(|| a.out.display().to_string())?;
    println!("{json}");
    if let Some(path) = &a.overlay {
        let mut picture = match &a.color {
            Some(c) => {
                let (cw, ch, rgb) = read_color(c)?;
                if (cw, ch) != (w, h) {
                    bail!(
                        "{}: colour image is {cw}x{ch}, the depth image is {w}x{h}",
                        c.display()
                    );
                }
                Picture {
                    width: w,
                    height: h,
                    rgb,
                }
            }
            None => Picture::from_depth_masked(w, h, &depth, |i| mask[i] == a.instance),
        };
        picture.draw_pose(
            &camera,
            &estimate.pose_cv(),
            &estimate.size_m,
            BoxStyle::Prediction,
        );
        picture
            .write_png(path)
            .with_context(|| path.display().to_string())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
