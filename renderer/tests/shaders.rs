//! Every WGSL shader in `shaders/` parses and validates with naga, and
//! has the entry points the renderer uses.

use std::path::PathBuf;

fn shader_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

#[test]
fn all_shaders_parse_and_validate() {
    let mut count = 0;
    for entry in std::fs::read_dir(shader_dir()).expect("shaders/ missing") {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: invalid: {e:?}", path.display()));
        count += 1;
    }
    assert!(count >= 1, "no .wgsl files in {}", shader_dir().display());
}

#[test]
fn render_shader_has_the_entry_points_the_pipelines_use() {
    let module = naga::front::wgsl::parse_str(sarnet_renderer::gpu::RENDER_WGSL).unwrap();
    let names: Vec<&str> = module.entry_points.iter().map(|e| e.name.as_str()).collect();
    for want in ["vs_depth_mask", "fs_depth_mask", "vs_full", "fs_full"] {
        assert!(names.contains(&want), "render.wgsl lacks {want}: {names:?}");
    }
}
