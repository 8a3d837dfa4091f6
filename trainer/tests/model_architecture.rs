//! The SAR-Net network's size, shapes and model files.

mod model_common;

use burn::module::Module;
use burn::tensor::Device;
use sarnet_trainer::model::architecture::{part_params, total_params, Part};
use sarnet_trainer::model::{load_model, predict, save_model, HostInput, HostWeights};

#[test]
fn parameter_count_matches_the_reference_network() {
    assert_eq!(total_params(), 4_620_872);
    let expected = [
        (Part::PoseFeat, 177_344),
        (Part::TransFeat, 177_344),
        (Part::CategoryLocal, 8_576),
        (Part::CategoryGlobal, 140_416),
        (Part::Deformation, 1_191_506),
        (Part::Sym, 1_158_738),
        (Part::Vote, 1_158_738),
        (Part::RegSize, 608_210),
    ];
    for (part, count) in expected {
        assert_eq!(part_params(part), count, "{part:?}");
    }
    // The burn module itself, as burn counts it.
    let net = HostWeights::reference_init(0).to_model(&Device::flex());
    assert_eq!(net.num_params(), 4_620_872);
    // Trainable on an autodiff device.
    let trainable = HostWeights::reference_init(0).to_model(&Device::flex().autodiff());
    assert!(trainable.layers().iter().all(|l| l.weight.val().is_require_grad()));
}

fn random_input(batch: usize, n: usize, seed: u64) -> HostInput {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    HostInput {
        batch,
        points_per_sample: n,
        points: (0..batch * n * 3).map(|_| rng.random_range(-1.0..1.0)).collect(),
        template: (0..batch * 36 * 3).map(|_| rng.random_range(-1.0..1.0)).collect(),
        categories: (0..batch).map(|b| b % 6).collect(),
    }
}

#[test]
fn test_mode_forward_gives_the_documented_shapes_for_any_n() {
    let net = HostWeights::reference_init(1).to_model(&Device::flex());
    for n in [32, 77] {
        let input = random_input(2, n, n as u64);
        let out = predict(&net, &input);
        assert_eq!(out.sa.len(), 2 * 36 * 3);
        assert_eq!(out.sc.len(), 2 * n * 3);
        assert_eq!(out.oc.len(), 2 * 2 * n * 3);
        assert_eq!(out.os.len(), 2 * 3);
        assert!(out.oc.iter().chain(&out.sa).all(|v| v.is_finite()));
    }
}

#[test]
fn samples_are_independent_of_their_batch() {
    // InstanceNorm is per sample, so a sample's output must not depend on its neighbours.
    let net = HostWeights::reference_init(2).to_model(&Device::flex());
    let both = random_input(2, 40, 9);
    let mut first = both.clone();
    first.batch = 1;
    first.points.truncate(40 * 3);
    first.template.truncate(36 * 3);
    first.categories.truncate(1);
    let a = predict(&net, &both);
    let b = predict(&net, &first);
    let diff = model_common::max_abs_diff(&a.sc[..40 * 3], &b.sc);
    assert!(diff < 1e-5, "diff {diff}");
}

#[test]
fn model_files_round_trip_and_are_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let w = HostWeights::reference_init(3);
    let (p1, p2) = (tmp.path().join("a.safetensors"), tmp.path().join("b.safetensors"));
    save_model(&p1, &w).unwrap();
    save_model(&p2, &HostWeights::reference_init(3)).unwrap();
    assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
    assert_eq!(load_model(&p1).unwrap(), w);
    // Through the burn model and back is exact.
    let back = HostWeights::from_model(&w.to_model(&Device::flex()));
    assert_eq!(back, w);
    // No temp files are left behind.
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 2);
}

#[test]
fn bad_model_files_are_reported_with_their_name() {
    let tmp = tempfile::tempdir().unwrap();
    let truncated = tmp.path().join("truncated.safetensors");
    save_model(&truncated, &HostWeights::reference_init(4)).unwrap();
    let bytes = std::fs::read(&truncated).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let err = load_model(&truncated).unwrap_err().to_string();
    assert!(err.contains("truncated.safetensors") && err.contains("safetensors"), "{err}");

    let mut w = HostWeights::reference_init(4);
    w.layers[3].bias[5] = f32::NAN;
    let nan = tmp.path().join("nan.safetensors");
    save_model(&nan, &w).unwrap();
    let err = load_model(&nan).unwrap_err().to_string();
    assert!(
        err.contains("nan.safetensors")
            && err.contains("e_conv4.bias")
            && err.contains("non-finite"),
        "{err}"
    );
}

#[test]
fn the_halving_max_equals_max_dim_for_every_point_count() {
    use burn::tensor::{Distribution, Tensor};
    use sarnet_trainer::model::layers::{instance_norm, max_over_points};
    let device = Device::flex();
    for n in (1..=40).chain([1023, 1024, 2048]) {
        let x: Tensor<3> = Tensor::random([2, n, 5], Distribution::Uniform(-1.0, 1.0), &device);
        let tree: Vec<f32> = max_over_points(x.clone()).into_data().try_to_vec::<f32>().unwrap();
        let reference: Vec<f32> = x.max_dim(1).into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(tree, reference, "n = {n}");
    }
    // Instance norm: zero mean and unit (biased) variance per sample and channel, as
    // PyTorch's InstanceNorm1d (eps 1e-5) gives.
    let x: Tensor<3> = Tensor::random([2, 300, 4], Distribution::Normal(3.0, 2.0), &device);
    let y: Vec<f32> = instance_norm(x).into_data().try_to_vec::<f32>().unwrap();
    for b in 0..2 {
        for c in 0..4 {
            let v: Vec<f64> = (0..300).map(|i| y[(b * 300 + i) * 4 + c] as f64).collect();
            let mean = v.iter().sum::<f64>() / 300.0;
            let var = v.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / 300.0;
            assert!(mean.abs() < 1e-5, "mean {mean}");
            // (σ² / (σ² + 1e-5)) with σ ≈ 2.
            assert!((var - 1.0).abs() < 1e-5, "variance {var}");
        }
    }
}
