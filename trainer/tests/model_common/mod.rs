//! Helpers shared by the `model_*` integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use safetensors::SafeTensors;

/// The folder of the PyTorch parity fixture; panics with the missing path if absent.
pub fn torch_fixture_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/torch");
    for file in [
        "checkpoint.pth",
        "inputs.safetensors",
        "outputs.safetensors",
    ] {
        let path = dir.join(file);
        assert!(
            path.is_file(),
            "parity fixture missing: {} (expected the shared/ folder beside the repository)",
            path.display()
        );
    }
    dir
}

/// Reads an f32 tensor from parsed safetensors.
pub fn f32_tensor(st: &SafeTensors<'_>, name: &str) -> (Vec<usize>, Vec<f32>) {
    let view = st
        .tensor(name)
        .unwrap_or_else(|_| panic!("fixture tensor `{name}` missing"));
    assert_eq!(view.dtype(), safetensors::Dtype::F32, "{name}");
    let values = view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (view.shape().to_vec(), values)
}

/// Reads an i64 tensor.
pub fn i64_tensor(st: &SafeTensors<'_>, name: &str) -> Vec<i64> {
    let view = st
        .tensor(name)
        .unwrap_or_else(|_| panic!("fixture tensor `{name}` missing"));
    assert_eq!(view.dtype(), safetensors::Dtype::I64, "{name}");
    view.data()
        .chunks_exact(8)
        .map(|b| i64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// Largest absolute difference between two equally long slices.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Writes a synthetic dataset in the layout `train::dataset` reads: `shards` shards of
/// `per_shard` samples with `stored` points each, a manifest with SHA-256 sums, and the
/// reference templates. Samples are consistent with spec §2.3: a rotated, scaled, translated
/// template-like cloud, normalised; OC, OS and SC computed from the same pose.
pub fn write_dataset(
    dir: &std::path::Path,
    shards: usize,
    per_shard: usize,
    stored: usize,
    seed: u64,
) {
    use rand::{Rng, SeedableRng};
    use sarnet_trainer::train::dataset::{read_template_obj, sha256_file, CATEGORY_NAMES};
    std::fs::create_dir_all(dir.join("templates")).unwrap();
    let reference =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/reference/template_FPS");
    let mut templates = Vec::new();
    for name in CATEGORY_NAMES {
        let src = reference.join(format!("{name}_fps_36_normalized.obj"));
        assert!(
            src.is_file(),
            "reference template missing: {}",
            src.display()
        );
        std::fs::copy(
            &src,
            dir.join("templates")
                .join(format!("{name}_fps_36_normalized.obj")),
        )
        .unwrap();
        templates.push(read_template_obj(&src).unwrap());
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut entries = Vec::new();
    for s in 0..shards {
        let (mut pts, mut sym, mut rot, mut cen, mut siz, mut cat) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        for _ in 0..per_shard {
            let c = rng.random_range(0..6usize);
            // Random rotation from a random unit quaternion.
            let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            let [w, x, y, z] = q.map(|v| v / n);
            let r = [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ];
            let scale = rng.random_range(0.1..0.3);
            let t = [
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                -rng.random_range(0.6..1.0),
            ];
            let tpl = &templates[c];
            let apply = |p: [f64; 3]| -> [f64; 3] {
                std::array::from_fn(|i| {
                    (0..3).map(|j| r[i * 3 + j] * p[j] * scale).sum::<f64>() + t[i]
                })
            };
            let cloud: Vec<[f64; 3]> = (0..stored)
                .map(|_| {
                    let k = tpl[rng.random_range(0..36)];
                    apply(std::array::from_fn(|i| {
                        k[i] as f64 + rng.random_range(-0.05..0.05)
                    }))
                })
                .collect();
            let mean: [f64; 3] =
                std::array::from_fn(|i| cloud.iter().map(|p| p[i]).sum::<f64>() / stored as f64);
            let radius = cloud
                .iter()
                .map(|p| (0..3).map(|i| (p[i] - mean[i]).powi(2)).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let oc: [f64; 3] = std::array::from_fn(|i| (t[i] - mean[i]) / radius);
            let d = if matches!(c, 0 | 1 | 3) {
                [-1.0, 1.0, -1.0]
            } else {
                [1.0, 1.0, -1.0]
            };
            for p in &cloud {
                let pn: [f64; 3] = std::array::from_fn(|i| (p[i] - mean[i]) / radius);
                pts.extend(pn.map(|v| v as f32));
                // SC = R·D·Rᵀ·(p − OC) + OC
                let u: [f64; 3] = std::array::from_fn(|i| pn[i] - oc[i]);
                let obj: [f64; 3] = std::array::from_fn(|j| {
                    (0..3).map(|i| r[i * 3 + j] * u[i]).sum::<f64>() * d[j]
                });
                sym.extend(
                    (0..3).map(|i| {
                        ((0..3).map(|j| r[i * 3 + j] * obj[j]).sum::<f64>() + oc[i]) as f32
                    }),
                );
            }
            rot.extend(r.map(|v| v as f32));
            cen.extend(oc.map(|v| v as f32));
            let ext: [f64; 3] = std::array::from_fn(|i| {
                let (lo, hi) = tpl.iter().fold((f64::MAX, f64::MIN), |(lo, hi), k| {
                    (lo.min(k[i] as f64), hi.max(k[i] as f64))
                });
                hi - lo
            });
            siz.extend(ext.map(|e| (e * scale / radius) as f32));
            cat.push(c as u8);
        }
        let file = format!("shard-{s:05}.safetensors");
        write_shard(
            &dir.join(&file),
            per_shard,
            stored,
            &pts,
            &sym,
            &rot,
            &cen,
            &siz,
            &cat,
        );
        let sha = sha256_file(&dir.join(&file)).unwrap();
        entries.push(serde_json::json!({"file": file, "sha256": sha, "samples": per_shard}));
    }
    let manifest = serde_json::json!({"format": "sarnet-dataset", "shards": entries});
    std::fs::write(
        dir.join("manifest.json"),
        serde_json::to_string_pretty(&manifest).unwrap(),
    )
    .unwrap();
}

/// Writes one shard with the tensors the reader needs (and an extra one it must ignore).
#[allow(clippy::too_many_arguments)]
pub fn write_shard(
    path: &std::path::Path,
    samples: usize,
    stored: usize,
    points: &[f32],
    sym: &[f32],
    rot: &[f32],
    center: &[f32],
    size: &[f32],
    category: &[u8],
) {
    use safetensors::tensor::TensorView;
    use safetensors::Dtype;
    let bytes = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let data = [
        (
            "points",
            vec![samples, stored, 3],
            bytes(points),
            Dtype::F32,
        ),
        (
            "sym_points",
            vec![samples, stored, 3],
            bytes(sym),
            Dtype::F32,
        ),
        ("rotation", vec![samples, 3, 3], bytes(rot), Dtype::F32),
        ("center", vec![samples, 3], bytes(center), Dtype::F32),
        ("size", vec![samples, 3], bytes(size), Dtype::F32),
        ("category", vec![samples], category.to_vec(), Dtype::U8),
        (
            "scale",
            vec![samples],
            bytes(&vec![1.0; samples]),
            Dtype::F32,
        ),
    ];
    let views: Vec<(String, TensorView<'_>)> = data
        .iter()
        .map(|(n, s, b, d)| (n.to_string(), TensorView::new(*d, s.clone(), b).unwrap()))
        .collect();
    std::fs::write(path, safetensors::serialize(views, None).unwrap()).unwrap();
}
