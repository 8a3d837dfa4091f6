//! Imports the PyTorch reference checkpoint of `shared/fixtures/torch` and checks that the
//! burn network reproduces the reference outputs (test mode) within 1e-4 and the five losses
//! (training mode, teacher forcing) within 1e-5 relative.

mod model_common;

use burn::tensor::{Device, Tensor, TensorData};
use model_common::{f32_tensor, i64_tensor, max_abs_diff, torch_fixture_dir};
use safetensors::SafeTensors;
use sarnet_trainer::model::{load_model, losses, sa_targets, CoarseShape, HostInput, Targets};
use sarnet_trainer::torch_import::{import_torch, read_torch_checkpoint};
use std::path::{Path, PathBuf};

struct Fixture {
    input: HostInput,
    sym_points: Vec<f32>,
    rotation: Vec<f32>,
    center: Vec<f32>,
    size: Vec<f32>,
    sa_targets: Vec<f32>,
    outputs: Vec<u8>,
}

/// The reference checkpoint imported as `name` in a new temporary folder, which lives as
/// long as the returned guard.
fn imported_model(name: &str) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join(name);
    import_torch(&torch_fixture_dir().join("checkpoint.pth"), &model).unwrap();
    (tmp, model)
}

fn fixture() -> Fixture {
    let dir = torch_fixture_dir();
    let input = HostInput::read(&dir.join("inputs.safetensors")).expect("fixture inputs read");
    let bytes = std::fs::read(dir.join("inputs.safetensors")).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(i64_tensor(&st, "category"), vec![0, 3, 5]);
    Fixture {
        input,
        sym_points: f32_tensor(&st, "sym_points").1,
        rotation: f32_tensor(&st, "rotation").1,
        center: f32_tensor(&st, "center").1,
        size: f32_tensor(&st, "size").1,
        sa_targets: f32_tensor(&st, "sa_targets").1,
        outputs: std::fs::read(dir.join("outputs.safetensors")).unwrap(),
    }
}

/// Reorders a `[B, 3, M]` row-major buffer to `[B, M, 3]`.
fn channels_first_to_points_major(values: &[f32], b: usize, m: usize) -> Vec<f32> {
    let mut out = vec![0.0; values.len()];
    for s in 0..b {
        for c in 0..3 {
            for i in 0..m {
                out[(s * m + i) * 3 + c] = values[(s * 3 + c) * m + i];
            }
        }
    }
    out
}

#[test]
fn reference_checkpoint_imports_with_all_parameters() {
    let dir = torch_fixture_dir();
    let (weights, report) = read_torch_checkpoint(&dir.join("checkpoint.pth")).unwrap();
    assert_eq!(report.tensors, 68);
    assert_eq!(report.parameters, 4_620_872);
    assert_eq!(report.stripped_prefix, "net.");
    assert_eq!(weights.num_params(), 4_620_872);
}

#[test]
fn imported_network_matches_reference_outputs_and_losses() {
    let (_tmp, model_path) = imported_model("reference.safetensors");
    let fx = fixture();
    let (b, n) = (fx.input.batch, fx.input.points_per_sample);
    assert_eq!((b, n), (3, 1024));
    let out_st = SafeTensors::deserialize(&fx.outputs).unwrap();
    // Plain burn-flex runs the host epilogues of inference; with autodiff, as in training,
    // the network runs on burn's tensor operations: both must match the reference.
    let flex = Device::flex();
    for (path, device) in [("host epilogues", flex.clone()), ("burn ops", flex.autodiff())] {
        let net = load_model(&model_path).unwrap().to_model(&device);

        // Test mode: predicted symmetric cloud feeds the coarse shape.
        let pred = sarnet_trainer::model::predict(&net, &fx.input);
        let mut report = Vec::new();
        for (name, ours, m) in [
            ("pred_sa", &pred.sa, 36),
            ("pred_sc", &pred.sc, n),
            ("pred_oc", &pred.oc, 2 * n),
            ("pred_os", &pred.os, 1),
        ] {
            let (shape, theirs) = f32_tensor(&out_st, name);
            assert_eq!(shape.iter().product::<usize>(), b * m * 3, "{name} shape {shape:?}");
            // The fixture's header says [B, M, 3], but its per-point outputs hold the
            // reference network's channels-first [B, 3, M] buffer (reshaped, not transposed).
            // Accept the documented layout or that one, and say which matched.
            let points_major = max_abs_diff(ours, &theirs);
            let channels_first = max_abs_diff(ours, &channels_first_to_points_major(&theirs, b, m));
            let (diff, layout) = if points_major <= channels_first {
                (points_major, "[B, M, 3]")
            } else {
                (channels_first, "[B, 3, M] buffer")
            };
            report.push(format!("{path}: {name}: max |diff| = {diff:.3e} (layout {layout})"));
            assert!(diff <= 1e-4, "{path}: {name}: max |diff| {diff} > 1e-4");
        }
        eprintln!("{}", report.join("\n"));

        // Training mode: teacher forcing with the GT symmetric cloud, losses against targets.
        let batch = fx.input.to_device(0, b, &device);
        let gt_sc = Tensor::from_data(TensorData::new(fx.sym_points.clone(), [b, n, 3]), &device);
        let out = net.forward(&batch, CoarseShape::GroundTruth(gt_sc));
        let targets = Targets::from_host(
            b,
            n,
            fx.sa_targets.clone(),
            fx.sym_points.clone(),
            fx.center.clone(),
            fx.size.clone(),
            &device,
        );
        let ours = losses(&out, &targets).values();
        let (_, theirs) = f32_tensor(&out_st, "loss");
        for (i, name) in ["total", "sa", "sc", "oc", "os"].iter().enumerate() {
            let rel = ((ours[i] - theirs[i]) / theirs[i]).abs();
            eprintln!(
                "{path}: loss {name}: ours {} reference {} rel {rel:.3e}",
                ours[i], theirs[i]
            );
            assert!(
                rel <= 1e-5,
                "{path}: loss {name}: ours {} vs {} (rel {rel})",
                ours[i],
                theirs[i]
            );
        }
    }
}

#[test]
fn shape_alignment_targets_follow_the_spec() {
    // The fixture's `sa_targets` hold R·K in all 12 slots for every sample, including the
    // bottle and the can (spec §2.2 rotates those by k·30° about y). Slot 0 is R·K in both,
    // so it is checked against the fixture; the rotated slots are checked against the spec.
    let fx = fixture();
    let per_sample = 12 * 36 * 3;
    for b in 0..fx.input.batch {
        let rot: [f32; 9] = fx.rotation[b * 9..b * 9 + 9].try_into().unwrap();
        let template: Vec<[f32; 3]> = fx.input.template[b * 108..b * 108 + 108]
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        let category = fx.input.categories[b];
        let ours = sa_targets(&rot, &template, category);
        let theirs = &fx.sa_targets[b * per_sample..(b + 1) * per_sample];
        let diff = max_abs_diff(&ours[..108], &theirs[..108]);
        assert!(diff <= 1e-5, "sample {b}: SA target k = 0 differs by {diff}");
        for k in 1..12 {
            let slot = &ours[k * 108..(k + 1) * 108];
            let theta = k as f64 * std::f64::consts::PI / 6.0;
            for (i, p) in template.iter().enumerate() {
                // Undo R (orthonormal): Rᵀ·SA_k must be Ry(kθ)·K, or K for the others.
                let q: Vec<f64> = (0..3)
                    .map(|c| (0..3).map(|r| rot[r * 3 + c] as f64 * slot[i * 3 + r] as f64).sum())
                    .collect();
                let want = if matches!(category, 0 | 1 | 3) {
                    let (s, c) = theta.sin_cos();
                    [
                        c * p[0] as f64 + s * p[2] as f64,
                        p[1] as f64,
                        -s * p[0] as f64 + c * p[2] as f64,
                    ]
                } else {
                    [p[0] as f64, p[1] as f64, p[2] as f64]
                };
                for a in 0..3 {
                    assert!(
                        (q[a] - want[a]).abs() < 1e-5,
                        "sample {b} k {k} point {i}: {q:?} vs {want:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn import_errors_name_the_file_and_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out.safetensors");
    let import_err = |checkpoint: &Path| import_torch(checkpoint, &out).unwrap_err().to_string();
    let bogus = tmp.path().join("bogus.pth");
    std::fs::write(&bogus, b"this is not a checkpoint").unwrap();
    let err = import_err(&bogus);
    assert!(err.contains("bogus.pth"), "{err}");
    let err = import_err(&tmp.path().join("missing.pth"));
    assert!(err.contains("missing.pth"), "{err}");
    assert!(!out.exists());
}

#[test]
fn forward_file_writes_the_reference_outputs() {
    let dir = torch_fixture_dir();
    let (tmp, model) = imported_model("model.safetensors");
    let out = tmp.path().join("out.safetensors");
    let summary = sarnet_trainer::model::forward_file(
        &model,
        &dir.join("inputs.safetensors"),
        &out,
        &Device::flex(),
    )
    .unwrap();
    assert_eq!((summary.batch, summary.points), (3, 1024));
    let bytes = std::fs::read(&out).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let reference = fixture().outputs;
    let ref_st = SafeTensors::deserialize(&reference).unwrap();
    for (name, shape) in [
        ("pred_sa", vec![3, 36, 3]),
        ("pred_sc", vec![3, 1024, 3]),
        ("pred_oc", vec![3, 2048, 3]),
        ("pred_os", vec![3, 3]),
    ] {
        let (s, ours) = f32_tensor(&st, name);
        assert_eq!(s, shape, "{name}");
        let (_, theirs) = f32_tensor(&ref_st, name);
        let m = shape[1];
        let theirs =
            if name == "pred_os" { theirs } else { channels_first_to_points_major(&theirs, 3, m) };
        let diff = max_abs_diff(&ours, &theirs);
        assert!(diff <= 1e-4, "{name}: {diff}");
    }
}

#[test]
fn forward_file_rejects_bad_inputs_with_the_file_name() {
    use safetensors::tensor::TensorView;
    let (tmp, model) = imported_model("model.safetensors");
    let write = |name: &str, n: usize, category: i64| {
        let pts: Vec<u8> = vec![0u8; n * 3 * 4];
        let tpl: Vec<u8> = vec![0u8; 36 * 3 * 4];
        let cat = category.to_le_bytes().to_vec();
        let views = vec![
            ("points", TensorView::new(safetensors::Dtype::F32, vec![1, n, 3], &pts).unwrap()),
            ("template", TensorView::new(safetensors::Dtype::F32, vec![1, 36, 3], &tpl).unwrap()),
            ("category", TensorView::new(safetensors::Dtype::I64, vec![1], &cat).unwrap()),
        ];
        let path = tmp.path().join(name);
        std::fs::write(&path, safetensors::serialize(views, None).unwrap()).unwrap();
        path
    };
    let out = tmp.path().join("out.safetensors");
    let forward =
        |input: &Path| sarnet_trainer::model::forward_file(&model, input, &out, &Device::flex());
    for (name, n, category, needle) in
        [("few.safetensors", 31, 0, "at least 32"), ("cat.safetensors", 40, 6, "category")]
    {
        let err = forward(&write(name, n, category)).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(needle), "{err}");
    }
    assert!(!out.exists());
    forward(&write("ok.safetensors", 32, 5)).unwrap();
    assert!(out.exists());
}

/// The fixture checkpoint with every storage rewritten as `storage` (a PyTorch storage class
/// such as `DoubleStorage`), each f32 value re-encoded by `encode`, written to `out`.
fn checkpoint_stored_as(storage: &str, encode: impl Fn(f32) -> Vec<u8>, out: &Path) {
    use std::io::{Read, Write};
    let file = std::fs::File::open(torch_fixture_dir().join("checkpoint.pth")).unwrap();
    let mut zip = zip::ZipArchive::new(file).unwrap();
    let mut writer = zip::ZipWriter::new(std::fs::File::create(out).unwrap());
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .with_alignment(64);
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        let name = entry.name().unwrap().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        let bytes = if name.ends_with("data.pkl") {
            // One GLOBAL opcode names the class; every storage refers to it through the memo.
            let from = b"ctorch\nFloatStorage\n".as_slice();
            let at = bytes.windows(from.len()).position(|w| w == from).expect("FloatStorage");
            let mut b = bytes[..at].to_vec();
            b.extend_from_slice(format!("ctorch\n{storage}\n").as_bytes());
            b.extend_from_slice(&bytes[at + from.len()..]);
            b
        } else if name.contains("/data/") {
            bytes
                .chunks_exact(4)
                .flat_map(|c| encode(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
                .collect()
        } else {
            bytes
        };
        writer.start_file(name, options).unwrap();
        writer.write_all(&bytes).unwrap();
    }
    writer.finish().unwrap();
}

/// How a test writes one f32 weight in another storage dtype.
type Encode = fn(f32) -> Vec<u8>;

/// float64, float16 and bfloat16 storages are converted to f32 (exactly, or within the
/// type's rounding); an integer storage is refused by name.
#[test]
fn import_converts_every_float_storage_dtype_and_refuses_others() {
    let tmp = tempfile::tempdir().unwrap();
    let (reference, _) =
        read_torch_checkpoint(&torch_fixture_dir().join("checkpoint.pth")).unwrap();
    let flat = |w: &sarnet_trainer::model::HostWeights| -> Vec<f32> {
        w.layers.iter().flat_map(|l| l.weight.iter().chain(&l.bias).copied()).collect()
    };
    let want = flat(&reference);
    let cases: [(&str, Encode, f32); 3] = [
        ("DoubleStorage", |v| f64::from(v).to_le_bytes().to_vec(), 0.0),
        ("HalfStorage", |v| half::f16::from_f32(v).to_le_bytes().to_vec(), 1.0 / 1024.0),
        ("BFloat16Storage", |v| half::bf16::from_f32(v).to_le_bytes().to_vec(), 1.0 / 128.0),
    ];
    for (storage, encode, rel) in cases {
        let path = tmp.path().join(format!("{storage}.pth"));
        checkpoint_stored_as(storage, encode, &path);
        let (weights, report) = read_torch_checkpoint(&path).unwrap();
        assert_eq!(report.parameters, 4_620_872);
        let got = flat(&weights);
        let worst = want
            .iter()
            .zip(&got)
            .map(|(a, b)| (a - b).abs() - rel * a.abs())
            .fold(f32::MIN, f32::max);
        assert!(worst <= 1e-7, "{storage}: worst excess error {worst}");
    }
    let path = tmp.path().join("long.pth");
    checkpoint_stored_as("LongStorage", |v| (v as i64).to_le_bytes().to_vec(), &path);
    let err = read_torch_checkpoint(&path).unwrap_err().to_string();
    assert!(err.contains("long.pth") && err.contains("is stored as I64"), "{err}");
}
