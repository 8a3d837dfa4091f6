//! End-to-end tests of `sarnet import-torch`, `sarnet forward` and
//! `sarnet bench train` on the reference PyTorch fixture.

use std::path::PathBuf;
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/torch").join(name);
    assert!(p.exists(), "fixture missing: {}", p.display());
    p
}

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_sarnet")).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "sarnet {:?} failed:\n{}",
        args,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn imported_reference_weights_reproduce_the_reference_size_head() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.safetensors");
    let pred = dir.path().join("pred.safetensors");
    run(&[
        "import-torch".as_ref(),
        "--checkpoint".as_ref(),
        fixture("checkpoint.pth").as_os_str(),
        "--out".as_ref(),
        model.as_os_str(),
    ]);
    run(&[
        "forward".as_ref(),
        "--model".as_ref(),
        model.as_os_str(),
        "--input".as_ref(),
        fixture("inputs.safetensors").as_os_str(),
        "--out".as_ref(),
        pred.as_os_str(),
    ]);
    let ours = std::fs::read(&pred).unwrap();
    let ours = safetensors::SafeTensors::deserialize(&ours).unwrap();
    let reference = std::fs::read(fixture("outputs.safetensors")).unwrap();
    let reference = safetensors::SafeTensors::deserialize(&reference).unwrap();
    let (b, n) = (3usize, 1024usize);
    for (name, shape) in [
        ("pred_sa", vec![b, 36, 3]),
        ("pred_sc", vec![b, n, 3]),
        ("pred_oc", vec![b, 2 * n, 3]),
        ("pred_os", vec![b, 3]),
    ] {
        assert_eq!(ours.tensor(name).unwrap().shape(), shape.as_slice(), "{name}");
    }
    // The size head's output has no layout ambiguity: compare it value by value.
    let f32s = |t: safetensors::tensor::TensorView| -> Vec<f32> {
        t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    };
    let (a, r) =
        (f32s(ours.tensor("pred_os").unwrap()), f32s(reference.tensor("pred_os").unwrap()));
    let worst = a.iter().zip(&r).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
    assert!(worst < 1e-4, "pred_os differs from the reference by {worst}");
}

#[test]
fn import_of_a_bad_checkpoint_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.pth");
    std::fs::write(&bad, b"not a zip").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sarnet"))
        .args(["import-torch", "--checkpoint"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("m.safetensors"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.pth") && !err.contains("panicked"), "{err}");
}

#[test]
fn device_lists_the_cpu_backend_cannot_serve_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let fail = |args: &[&str]| -> String {
        let out = Command::new(env!("CARGO_BIN_EXE_sarnet"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(!out.status.success(), "sarnet {args:?} succeeded");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // The data folder does not exist: the device check comes first and nothing is written.
    let train =
        |devices: &str| fail(&["train", "--data", "missing", "--out", "run", "--devices", devices]);
    let err = train("0,1");
    assert!(err.contains("--devices 0,1") && err.contains("cpu backend is one device"), "{err}");
    let err = train("1,1");
    assert!(err.contains("device 1 is listed twice"), "{err}");
    assert!(!dir.path().join("run").exists());
    let err = fail(&["bench", "train", "--devices", "2"]);
    assert!(err.contains("--devices 2") && err.contains("one device"), "{err}");
}

/// `bench train --vs-torch` gives the PyTorch run the malloc settings sarnet trains with
/// (`MALLOC_*`), or glibc's defaults with `--torch-default-malloc`, and says which. A shell
/// script stands in for Python and reports what it was given.
#[test]
fn the_pytorch_baseline_runs_with_sarnets_malloc_settings() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let python = tmp.path().join("python");
    std::fs::write(
        &python,
        "#!/bin/sh\necho \"{\\\"train_samples_per_second\\\": 1.0, \\\"infer_ms_per_instance\\\": 1.0, \
         \\\"arena\\\": \\\"${MALLOC_ARENA_MAX:-unset}\\\", \\\"mmap\\\": \\\"${MALLOC_MMAP_THRESHOLD_:-unset}\\\"}\"\n",
    )
    .unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    let bench = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["bench", "train", "--batch", "2", "--points", "64", "--steps", "1"];
        args.extend(["--infer-runs", "1", "--vs-torch", "--torch-python"]);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_sarnet"));
        cmd.args(&args).arg(&python).args(extra);
        for name in ["GLIBC_TUNABLES", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"] {
            cmd.env_remove(name);
        }
        let out = cmd.env_remove("MALLOC_ARENA_MAX").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let tuned = bench(&[]);
    assert_eq!(tuned["torch"]["arena"], "1");
    assert_eq!(tuned["torch"]["mmap"], "1073741824");
    assert_eq!(tuned["torch_malloc"]["MALLOC_ARENA_MAX"], "1");
    let plain = bench(&["--torch-default-malloc"]);
    assert_eq!(plain["torch"]["arena"], "unset");
    assert_eq!(plain["torch"]["mmap"], "unset");
    assert!(plain["torch_malloc"].as_str().unwrap().contains("glibc's defaults"));
}
