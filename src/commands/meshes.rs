//! `sarnet meshes …`: procedural meshes, mesh inspection, model-id lists.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use sarnet_renderer::dataset::config::DatasetConfig;
use sarnet_renderer::mesh::layout::{self, Layout};
use sarnet_renderer::mesh::lists;
use sarnet_renderer::mesh::load::{load_normalized, LoadOptions};
use sarnet_renderer::mesh::{write::write_obj, UpAxis};
use sarnet_renderer::{procedural, Category};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum MeshesCommand {
    /// Write built-in procedural meshes as OBJ files:
    /// OUT/<category>/<name>.obj, plus OUT/procedural.json with the shape
    /// parameters of each.
    Procedural(ProceduralArgs),
    /// Load a mesh file as the renderer would and print its facts as JSON
    /// (triangles in the file and drawn after simplification, extents before
    /// and after normalization, whether the drawn mesh is closed and outward
    /// facing, so drawn with back faces culled, warnings).
    Info(InfoArgs),
    /// Write model-id lists (shapenet_lists/<category>_<split>.txt) from a
    /// ShapeNet or NOCS root with a deterministic train/val split.
    Lists(ListsArgs),
}

#[derive(Args)]
pub struct ProceduralArgs {
    /// Output directory (created).
    #[arg(long)]
    out: PathBuf,
    /// Meshes per category.
    #[arg(long, default_value_t = 4)]
    per_category: u64,
    /// Seed of the first mesh; mesh i of a category uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Categories to write (comma-separated; default all six).
    #[arg(long, value_delimiter = ',')]
    categories: Vec<Category>,
}

#[derive(Args)]
pub struct InfoArgs {
    /// An .obj, .gltf or .glb file.
    file: PathBuf,
    /// Up axis of the file: y (keep axes) or z (turn +Z into +Y).
    #[arg(long, default_value = "y")]
    up_axis: UpAxis,
    /// Refuse meshes with more triangles than this.
    #[arg(long, default_value_t = sarnet_renderer::mesh::load::DEFAULT_MAX_TRIANGLES)]
    max_triangles: usize,
    /// Metres across (bounding-box diagonal) the object is drawn at most; the
    /// simplification bound holds at this scale. [default: the largest nocs_scale_m
    /// of the built-in config, 0.6]
    #[arg(long, value_name = "M")]
    scale_m: Option<f64>,
    #[command(flatten)]
    simplify: super::SimplifyArgs,
}

#[derive(Args)]
pub struct ListsArgs {
    /// Dataset root.
    #[arg(long)]
    root: PathBuf,
    /// Layout of the root: shapenet-v2, shapenet-v1, nocs:<split> or auto.
    #[arg(long, default_value = "auto")]
    layout: String,
    /// Output directory of the lists.
    #[arg(long, default_value = "shapenet_lists")]
    out: PathBuf,
    /// Share of each category's models that go to the val split.
    #[arg(long, default_value_t = 0.1)]
    val_fraction: f64,
    /// Seed of the split (the split of a model depends only on the seed and its id).
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(c: MeshesCommand) -> anyhow::Result<()> {
    match c {
        MeshesCommand::Procedural(a) => procedural_meshes(a),
        MeshesCommand::Info(a) => info(a),
        MeshesCommand::Lists(a) => write_lists(a),
    }
}

fn procedural_meshes(a: ProceduralArgs) -> anyhow::Result<()> {
    let cats = if a.categories.is_empty() { Category::ALL.to_vec() } else { a.categories.clone() };
    let mut index = Vec::new();
    for c in cats {
        let dir = a.out.join(c.name());
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        for i in 0..a.per_category {
            let seed = a.seed + i;
            let m = procedural::generate(c, seed);
            let path = dir.join(format!("{}.obj", m.name));
            write_obj(&path, &m.mesh, &format!("sarnet procedural {} seed {seed}", c.name()))?;
            index.push(serde_json::json!({
                "category": c, "seed": seed, "name": m.name, "path": path.strip_prefix(&a.out).unwrap_or(&path),
                "triangles": m.mesh.num_triangles(), "params": m.params,
            }));
        }
    }
    let json = serde_json::to_string_pretty(&index)? + "\n";
    sarnet_renderer::atomic_file::write_bytes_atomic(
        &a.out.join("procedural.json"),
        json.as_bytes(),
    )?;
    println!("{}", serde_json::json!({"out": a.out, "meshes": index.len()}));
    Ok(())
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    let config = DatasetConfig::builtin();
    let largest = config.categories.values().map(|c| c.nocs_scale_m[1]).fold(0.0, f64::max);
    let scale = a.scale_m.unwrap_or(largest);
    if !(scale.is_finite() && scale > 0.0) {
        bail!("--scale-m must be a positive number of metres (got {scale})");
    }
    let simplify = a.simplify.apply(config.simplify)?;
    let opts = LoadOptions {
        up_axis: a.up_axis,
        max_triangles: a.max_triangles,
        simplify: simplify.for_scale(scale),
        appearance: true,
    };
    let n = load_normalized(&a.file, &opts)?;
    let src = n.info.source_aabb;
    let drawn = n.mesh.num_triangles();
    // The bound in pixels at the nearest camera distance the built-in config allows.
    let nearest = config.scene.distance_m[0];
    let fx = config.camera.intrinsics().map_err(anyhow::Error::msg)?.fx;
    let out = serde_json::json!({
        "file": a.file,
        "triangles": n.simplified.map_or(drawn, |s| s.triangles_before),
        "triangles_drawn": drawn,
        "simplify": {
            "applied": n.simplified.is_some(),
            "above_triangles": simplify.above_triangles,
            "bound_mm": simplify.error_mm,
            "scale_m": scale,
            "estimated_error_mm": n.simplified.map(|s| s.error_mm),
            "bound_px_at_nearest": simplify.error_mm / 1000.0 * fx / nearest,
            "nearest_distance_m": nearest,
        },
        "vertices": n.mesh.positions.len(),
        "dropped_degenerate_faces": n.dropped_degenerate,
        "source_extents": src.extents(),
        "source_center": src.center(),
        "normalized_extents": n.info.extents,
        "normalize_scale": n.info.scale,
        // Closed and outward facing: rendered with back faces culled, else two-sided.
        "closed_outward": sarnet_renderer::mesh::is_closed_outward(&n.mesh),
        // What the colour image uses of the file's materials (null: none).
        "appearance": n.mesh.surface.as_ref().map(|s| serde_json::json!({
            "materials": s.materials.len(),
            "coloured_materials": s.materials.iter().filter(|m| m.color.is_some()).count(),
            "textures": s.textures.iter().map(|t| format!("{}x{}", t.width, t.height)).collect::<Vec<_>>(),
        })),
        "warnings": n.warnings,
    });
    super::print_json(&out)
}

fn write_lists(a: ListsArgs) -> anyhow::Result<()> {
    let layout = match a.layout.as_str() {
        "auto" => layout::detect_layout(&a.root).with_context(|| {
            format!("{}: cannot tell the layout; pass --layout", a.root.display())
        })?,
        "shapenet-v2" => Layout::ShapeNetV2,
        "shapenet-v1" => Layout::ShapeNetV1,
        s if s.starts_with("nocs:") => Layout::Nocs { split: s["nocs:".len()..].to_string() },
        s => bail!("unknown layout '{s}' (shapenet-v2, shapenet-v1, nocs:<split>, auto)"),
    };
    if !(0.0..=1.0).contains(&a.val_fraction) {
        bail!("--val-fraction must be between 0 and 1");
    }
    let entries = layout::discover(&a.root, &layout)?;
    let split = lists::split_models(&entries, a.val_fraction, a.seed);
    lists::write_lists(&a.out, &split)
        .with_context(|| format!("writing lists to {}", a.out.display()))?;
    let counts: serde_json::Map<String, serde_json::Value> = split
        .iter()
        .map(|((c, s), ids)| (format!("{}_{}", c.name(), s.name()), ids.len().into()))
        .collect();
    println!("{}", serde_json::json!({"out": a.out, "models": entries.len(), "lists": counts}));
    Ok(())
}
