//! The one verification path of a dataset folder (#12): the manifest's structure and the
//! files it names, the per-sample invariants behind a valid SHA-256, and the templates. Each
//! case is an edit a user or a broken tool could make; `DatasetReader::open` (what `train`
//! and `eval` use) and `dataset check` must refuse it by name.

mod dataset_common;

use dataset_common::synthetic_set;
use sarnet_renderer::dataset::check::check;
use sarnet_renderer::dataset::format::hash::sha256_file;
use sarnet_renderer::dataset::format::{DatasetReader, Sample};
use serde_json::{json, Value};
use std::path::Path;

/// A finished set of 6 samples in 3 shards into `dir`, of bottles and bowls.
fn dataset(dir: &Path, edit: impl Fn(&mut Sample)) {
    synthetic_set(dir, 6, 2, 2, edit);
}

/// A named edit and what the error must say.
type Case<T> = (&'static str, Box<dyn Fn(&mut T)>, &'static str);

fn open_err(dir: &Path) -> String {
    DatasetReader::open(dir)
        .and_then(|r| (0..r.len()).try_for_each(|i| r.sample(i).map(|_| ())))
        .map(|()| panic!("{} was accepted", dir.display()))
        .unwrap_err()
        .to_string()
}

fn edit_manifest(dir: &Path, f: impl Fn(&mut Value)) {
    let path = dir.join("manifest.json");
    let mut m: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    f(&mut m);
    std::fs::write(&path, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
}

#[test]
fn manifest_edits_are_refused_by_every_reader() {
    let root = tempfile::tempdir().unwrap();
    let good = root.path().join("good");
    dataset(&good, |_| {});
    DatasetReader::open(&good).unwrap();
    // (Its samples are not geometrically consistent, so `check` lists problems; it runs.)
    assert!(check(&good).is_ok());
    let cases: Vec<Case<Value>> = vec![
        ("dev_zero", Box::new(|m| m["shards"][0]["file"] = json!("/dev/zero")), "'/dev/zero'"),
        (
            "outside",
            Box::new(|m| m["shards"][1]["file"] = json!("../other/shard-00001.safetensors")),
            "shard entry 1",
        ),
        ("passwd", Box::new(|m| m["shards"][2]["sidecar"] = json!("/etc/passwd")), "'/etc/passwd'"),
        (
            "dropped",
            Box::new(|m| drop(m["shards"].as_array_mut().unwrap().remove(1))),
            "lists 2 shards",
        ),
        (
            "twice",
            Box::new(|m| {
                let first = m["shards"][0].clone();
                m["shards"][1] = first;
            }),
            "each shard listed once",
        ),
        ("total", Box::new(|m| m["samples"] = json!(7)), "'samples' is 7"),
        ("counts", Box::new(|m| m["category_counts"]["bottle"] = json!(9)), "category counts"),
        (
            "template_elsewhere",
            Box::new(|m| m["templates"]["bottle"]["file"] = json!("/etc/hostname")),
            "template of bottle",
        ),
    ];
    for (name, edit, needle) in cases {
        let dir = root.path().join(name);
        dataset(&dir, |_| {});
        edit_manifest(&dir, edit);
        let e = open_err(&dir);
        assert!(e.contains("manifest.json") && e.contains(needle), "{name}: {e}");
        let e = check(&dir).unwrap_err().to_string();
        assert!(e.contains(needle), "{name} (check): {e}");
    }
    // An edited template fails its SHA-256.
    let dir = root.path().join("template_edited");
    dataset(&dir, |_| {});
    std::fs::write(dir.join("templates/bowl_fps_2_normalized.obj"), "v 0 1 0\nv 0 -1 0\n").unwrap();
    let e = open_err(&dir);
    assert!(e.contains("bowl_fps_2_normalized.obj") && e.contains("SHA-256"), "{e}");
    let problems = check(&dir).unwrap().problems;
    assert!(
        problems.iter().any(|p| p.contains("bowl_fps_2_normalized.obj") && p.contains("SHA-256")),
        "{problems:?}"
    );
}

/// Samples that break an invariant behind a valid checksum (the writer does not check
/// them; a converter or an edit could make them): R = 2I, radius 0, num_valid 0 or 10⁶.
#[test]
fn samples_that_break_an_invariant_are_refused_with_shard_and_sample() {
    let root = tempfile::tempdir().unwrap();
    let cases: Vec<Case<Sample>> = vec![
        (
            "rotation",
            Box::new(|s| s.rotation = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]),
            "`rotation`",
        ),
        (
            "reflection",
            Box::new(|s| s.rotation = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            "determinant",
        ),
        ("radius", Box::new(|s| s.radius = 0.0), "`radius` is 0"),
        ("no_points", Box::new(|s| s.num_valid = 0), "`num_valid` is 0"),
        ("too_many", Box::new(|s| s.num_valid = 1_000_000), "`num_valid` is 1000000"),
    ];
    for (name, edit, needle) in cases {
        let dir = root.path().join(name);
        dataset(&dir, edit);
        let shard = dir.join("shard-00001.safetensors");
        // The checksums agree with the file: only the value is wrong.
        let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
        assert!(manifest.contains(&sha256_file(&shard).unwrap()));
        let e = open_err(&dir);
        assert!(
            e.contains("shard-00001.safetensors") && e.contains("sample 1") && e.contains(needle),
            "{name}: {e}"
        );
    }
}
