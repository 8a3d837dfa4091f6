//! Golden outputs: the SHA-256 of every file a fixed-seed `dataset build` writes
//! (with `--keep-images` and `--noise realsense`; and of a second one with
//! `--segmentation`, the simulated detector masks), of a model trained for a fixed
//! few steps on it, and of `eval`'s files for that model. A refactor must leave
//! them unchanged; a change that alters an output on purpose regenerates
//! `tests/golden/outputs.json` in the same commit (run this test with
//! `SARNET_UPDATE_GOLDEN=1`) and says why in the commit message.
//!
//! The trained model and its evaluation go through burn-flex's matrix kernels,
//! which pick AVX-512 or AVX2 code at run time; the golden file records which
//! one made it, and those hashes are compared on a CPU of the same class only
//! (the dataset's hashes always are).

mod common;

use common::{files, one_epoch_on_ds, procedural_build, run_ok, sarnet};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const GOLDEN: &str = "tests/golden/outputs.json";

/// Relative path → SHA-256 of every file below `dir`.
fn hash_tree(dir: &Path, prefix: &str, out: &mut BTreeMap<String, String>) {
    for (rel, p) in files(dir) {
        let rel = rel.replace('\\', "/");
        out.insert(format!("{prefix}{rel}"), hash_file(&p));
    }
}

fn hash_file(p: &Path) -> String {
    Sha256::digest(std::fs::read(p).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

/// The CPU class that decides burn-flex's matrix kernels.
fn kernel_class() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "x86_64-avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return "x86_64-avx2";
        }
    }
    std::env::consts::ARCH
}

#[test]
fn fixed_seed_outputs_match_the_golden_hashes() {
    let tmp = tempfile::tempdir().unwrap();
    let cwd = tmp.path();
    run_ok(sarnet(cwd).args(procedural_build(
        "train",
        "10",
        "17",
        &["--images-per-file", "4", "--keep-images", "--noise", "realsense", "--quiet"],
    )));
    // A second, smaller build with the segmentation fields (simulated detector masks),
    // which the training set above does not carry.
    let seg_cwd = cwd.join("seg");
    std::fs::create_dir_all(&seg_cwd).unwrap();
    run_ok(sarnet(&seg_cwd).args(procedural_build(
        "train",
        "6",
        "23",
        &["--segmentation", "--noise", "realsense", "--quiet"],
    )));
    run_ok(sarnet(cwd).args(one_epoch_on_ds(
        "train",
        &[
            "--batch",
            "4",
            "--points",
            "64",
            "--seed",
            "5",
            "--init",
            "kaiming",
            "--lr",
            "1e-3",
            "--workers",
            "1",
        ],
    )));
    run_ok(sarnet(cwd).args([
        "eval",
        "--model",
        "run/model.safetensors",
        "--data",
        "ds",
        "--out",
        "eval",
        "--points",
        "128",
        "--seed",
        "2",
        "--quiet",
    ]));
    let mut data = BTreeMap::new();
    hash_tree(&cwd.join("ds"), "ds/", &mut data);
    hash_tree(&seg_cwd.join("ds"), "segmentation/", &mut data);
    let mut model = BTreeMap::new();
    hash_tree(&cwd.join("run"), "run/", &mut model);
    hash_tree(&cwd.join("eval"), "eval/", &mut model);
    // The log and its plot hold wall-clock throughput.
    for f in ["run/log.jsonl", "run/curves.png"] {
        assert!(model.remove(f).is_some(), "{f} missing");
    }
    let got =
        serde_json::json!({ "dataset": data, "model_kernels": kernel_class(), "model": model });
    let golden_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("SARNET_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_path.parent().unwrap()).unwrap();
        std::fs::write(&golden_path, serde_json::to_string_pretty(&got).unwrap() + "\n").unwrap();
        eprintln!("wrote {}", golden_path.display());
        return;
    }
    let want: serde_json::Value = serde_json::from_slice(
        &std::fs::read(&golden_path)
            .expect("tests/golden/outputs.json (SARNET_UPDATE_GOLDEN=1 writes it)"),
    )
    .unwrap();
    let differ = |section: &str| -> Vec<String> {
        let (g, w) = (&got[section], &want[section]);
        let keys: std::collections::BTreeSet<&String> =
            g.as_object().unwrap().keys().chain(w.as_object().unwrap().keys()).collect();
        keys.into_iter().filter(|k| g.get(k.as_str()) != w.get(k.as_str())).cloned().collect()
    };
    let data_diff = differ("dataset");
    assert!(data_diff.is_empty(), "dataset files differ from {GOLDEN}: {data_diff:?}");
    if want["model_kernels"] == got["model_kernels"] {
        let model_diff = differ("model");
        assert!(model_diff.is_empty(), "model/eval files differ from {GOLDEN}: {model_diff:?}");
    } else {
        eprintln!(
            "model hashes not compared: recorded with {} kernels, this CPU uses {}",
            want["model_kernels"], got["model_kernels"]
        );
    }
}
