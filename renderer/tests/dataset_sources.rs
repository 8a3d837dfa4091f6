//! Builds from mesh files: a ShapeNetCore v2 folder (with and without
//! model-id lists) and a plain folder of one category with a +Z-up scan,
//! using the fixture meshes in ../shared/fixtures/meshes/.

mod dataset_common;
mod mesh_fixtures;

use dataset_common::{run, samples};
use mesh_fixtures::fixture_path;
use sarnet_renderer::dataset::format::manifest::read_manifest;
use sarnet_renderer::dataset::{build, check, BuildOptions, SourceSpec};
use sarnet_renderer::mesh::lists::Split;
use sarnet_renderer::mesh::UpAxis;
use sarnet_renderer::Category;
use std::path::Path;

fn options(source: SourceSpec, out: &Path, lists: &Path) -> BuildOptions {
    let mut o = BuildOptions::new(source, Split::Train, out.to_path_buf(), 4, 3);
    o.objects_per_image = (1, 2);
    o.lists = lists.to_path_buf();
    o.command_line = vec!["test".into()];
    o
}

#[test]
fn shapenet_folders_build_with_all_models_or_the_listed_ones() {
    let root = fixture_path("ShapeNetCore.v2");
    let tmp = tempfile::tempdir().unwrap();
    let lists = tmp.path().join("lists");
    std::fs::create_dir_all(&lists).unwrap();
    let out = tmp.path().join("all");
    run(&options(SourceSpec::ShapeNet(root.clone()), &out, &lists));
    let m = read_manifest(&out).unwrap();
    assert_eq!(
        m.build.models.keys().copied().collect::<Vec<_>>(),
        vec![Category::Bottle, Category::Bowl]
    );
    assert_eq!(m.build.model_selection[&Category::Bottle], "all models");
    assert_eq!(
        m.build.templates[&Category::Bowl].from,
        "02880940/ryeoryeon_bowl/models/model_normalized.obj"
    );
    let report = check(&out).unwrap();
    assert!(report.problems.is_empty() && report.samples > 0, "{:?}", report.problems);
    for (s, line) in samples(&out) {
        assert!(s.category == 0 || s.category == 1);
        assert!(
            line.mesh.ends_with("models/model_normalized.obj") && !line.mesh.starts_with('/'),
            "{}",
            line.mesh
        );
    }
    // A list selects models; a list naming a model that is not there fails.
    std::fs::write(lists.join("bottle_train.txt"), "ryeoryeon_bottle\n").unwrap();
    let listed = tmp.path().join("listed");
    run(&options(SourceSpec::ShapeNet(root.clone()), &listed, &lists));
    assert!(read_manifest(&listed).unwrap().build.model_selection[&Category::Bottle]
        .contains("bottle_train.txt"));
    std::fs::write(lists.join("bowl_train.txt"), "not_there\n").unwrap();
    let e = build(&options(SourceSpec::ShapeNet(root), &tmp.path().join("bad"), &lists))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bowl_train.txt") && e.contains("'not_there'"), "{e}");
}

#[test]
fn a_folder_of_z_up_mug_scans_builds_with_the_up_axis_option() {
    let root = fixture_path("obj/ycb_025_mug");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mugs");
    let mut o = options(SourceSpec::Dir { root, category: Category::Mug }, &out, tmp.path());
    o.up_axis = UpAxis::Z;
    o.objects_per_image = (1, 1);
    o.images = 6;
    run(&o);
    let all = samples(&out);
    assert!(!all.is_empty());
    for (s, line) in &all {
        assert_eq!((s.category, line.model_id.as_str()), (Category::Mug.index() as u8, "textured"));
        // Upright (+Z turned into +Y): the normalized mug is taller than wide in y.
        assert!(s.extents[1] > 0.5 * s.extents[2], "{:?}", s.extents);
    }
    let report = check(&out).unwrap();
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    // The YCB mug's handle points to +X: some of six random views see it.
    assert!(all.iter().any(|(s, _)| s.handle_visible == 1));
}
