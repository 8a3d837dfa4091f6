//! Helpers shared by the `model_*` integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use safetensors::SafeTensors;

/// The folder of the PyTorch parity fixture; panics with the missing path if absent.
pub fn torch_fixture_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/torch");
    for file in ["checkpoint.pth", "inputs.safetensors", "outputs.safetensors"] {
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
    let view = st.tensor(name).unwrap_or_else(|_| panic!("fixture tensor `{name}` missing"));
    assert_eq!(view.dtype(), safetensors::Dtype::F32, "{name}");
    let values =
        view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    (view.shape().to_vec(), values)
}

/// Reads an i64 tensor.
pub fn i64_tensor(st: &SafeTensors<'_>, name: &str) -> Vec<i64> {
    let view = st.tensor(name).unwrap_or_else(|_| panic!("fixture tensor `{name}` missing"));
    assert_eq!(view.dtype(), safetensors::Dtype::I64, "{name}");
    view.data().chunks_exact(8).map(|b| i64::from_le_bytes(b.try_into().unwrap())).collect()
}

/// Largest absolute difference between two equally long slices.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Writes a synthetic dataset in the dataset format (`write_sample_set`): `shards` shards of
/// `per_shard` samples with `stored` points each, and the reference templates. Samples are consistent with spec §2.3: a rotated, scaled, translated
/// template-like cloud, normalised; OC, OS and SC computed from the same pose.
pub fn write_dataset(
    dir: &std::path::Path,
    shards: usize,
    per_shard: usize,
    stored: usize,
    seed: u64,
) {
    use rand::{Rng, SeedableRng};
    use sarnet_renderer::dataset::format::sample_set::write_sample_set;
    use sarnet_renderer::dataset::format::template::read_template_folder;
    use sarnet_renderer::dataset::format::Sample;
    use sarnet_renderer::Category;
    let reference =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/reference/template_FPS");
    let by_category = read_template_folder(&reference, 36).unwrap();
    assert_eq!(by_category.len(), 6, "reference templates in {}", reference.display());
    let templates: Vec<&Vec<[f32; 3]>> = Category::ALL.iter().map(|c| &by_category[c]).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut samples = Vec::new();
    for _ in 0..shards {
        for _ in 0..per_shard {
            let (mut pts, mut sym) = (Vec::new(), Vec::new());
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
                    apply(std::array::from_fn(|i| k[i] as f64 + rng.random_range(-0.05..0.05)))
                })
                .collect();
            let mean: [f64; 3] =
                std::array::from_fn(|i| cloud.iter().map(|p| p[i]).sum::<f64>() / stored as f64);
            let radius = cloud
                .iter()
                .map(|p| (0..3).map(|i| (p[i] - mean[i]).powi(2)).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let oc: [f64; 3] = std::array::from_fn(|i| (t[i] - mean[i]) / radius);
            let d = if matches!(c, 0 | 1 | 3) { [-1.0, 1.0, -1.0] } else { [1.0, 1.0, -1.0] };
            for p in &cloud {
                let pn: [f64; 3] = std::array::from_fn(|i| (p[i] - mean[i]) / radius);
                pts.push(pn.map(|v| v as f32));
                // SC = R·D·Rᵀ·(p − OC) + OC
                let u: [f64; 3] = std::array::from_fn(|i| pn[i] - oc[i]);
                let obj: [f64; 3] = std::array::from_fn(|j| {
                    (0..3).map(|i| r[i * 3 + j] * u[i]).sum::<f64>() * d[j]
                });
                sym.push(std::array::from_fn(|i| {
                    ((0..3).map(|j| r[i * 3 + j] * obj[j]).sum::<f64>() + oc[i]) as f32
                }));
            }
            let ext: [f64; 3] = std::array::from_fn(|i| {
                let (lo, hi) = tpl.iter().fold((f64::MAX, f64::MIN), |(lo, hi), k| {
                    (lo.min(k[i] as f64), hi.max(k[i] as f64))
                });
                hi - lo
            });
            // The pose in the OpenCV frame: F·[R | t] with F = diag(1, −1, −1).
            let f = [1.0, -1.0, -1.0];
            let pose_cv: [[f32; 4]; 4] = std::array::from_fn(|i| {
                if i == 3 {
                    [0.0, 0.0, 0.0, 1.0]
                } else {
                    std::array::from_fn(|j| (f[i] * if j < 3 { r[i * 3 + j] } else { t[i] }) as f32)
                }
            });
            let image_index = samples.len() as u32;
            samples.push(Sample {
                points: pts,
                sym_points: sym,
                rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[i * 3 + j] as f32)),
                center: oc.map(|v| v as f32),
                size: ext.map(|e| (e * scale / radius) as f32),
                centroid: mean.map(|v| v as f32),
                radius: radius as f32,
                category: c as u8,
                nocs_scale: scale as f32,
                extents: ext.map(|e| e as f32),
                pose_cv,
                handle_visible: 1,
                num_valid: stored as i32,
                image_index,
                instance_id: 1,
                segmentation: None,
            });
        }
    }
    write_sample_set(dir, "synthetic-test", &samples, per_shard, &by_category).unwrap();
}
