//! `sarnet render`: one scene file to image files.

use clap::Args;
use sarnet_renderer::gpu::{DepthRenderer, Outputs};
use sarnet_renderer::scene::{LoadedScene, RENDER_FILES};
use sarnet_renderer::staged_dir::StagedDir;
use std::path::PathBuf;

#[derive(Args)]
pub struct RenderArgs {
    /// Scene JSON file (camera, objects with mesh, category, nocs_scale,
    /// rotation, translation, up_axis; optional support plane). Relative
    /// mesh paths are relative to the scene file; `procedural:CATEGORY:SEED`
    /// names a built-in mesh.
    #[arg(long)]
    scene: PathBuf,
    /// Output directory (created): depth.exr (float32 metres, channel Z),
    /// depth.png (uint16 mm), mask.png (object k = k+1, 255 background),
    /// coord.png (NOCS map), color.png (lit, shaded RGB: two directional
    /// lights, one colour per category, a wood-coloured plane) and meta.json.
    #[arg(long)]
    out: PathBuf,
    /// Skip the NOCS coordinate map (coord.png).
    #[arg(long)]
    no_coord: bool,
    /// Skip the colour image (color.png).
    #[arg(long)]
    no_color: bool,
    #[command(flatten)]
    simplify: super::SimplifyArgs,
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let simplify = a.simplify.apply(Default::default())?;
    let loaded = LoadedScene::read_with(&a.scene, &simplify)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let mut renderer = DepthRenderer::new()?;
    let rendered =
        loaded.render(&mut renderer, Outputs { nocs: !a.no_coord, color: !a.no_color })?;
    // Staged: the folder is replaced whole, never a mix of two renders.
    let staged = StagedDir::new(&a.out, &format!("render --out {}", a.out.display()))?;
    rendered.write(staged.path())?;
    staged.publish(|name| RENDER_FILES.contains(&name))?;
    for o in &rendered.meta.objects {
        if o.visible_pixels == 0 {
            eprintln!("note: object {} ({}) is not visible in the image", o.id, o.category);
        }
    }
    let summary = serde_json::json!({
        "out": a.out,
        "adapter": renderer.context().describe(),
        "visible_pixels": rendered.meta.objects.iter().map(|o| o.visible_pixels).collect::<Vec<_>>(),
    });
    println!("{summary}");
    Ok(())
}
