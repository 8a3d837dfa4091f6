//! Gradients and one Adam step of the imported reference network against PyTorch autograd.
//!
//! The expected numbers come from `scripts/bench_torch_reference.py`'s network (which
//! reproduces the fixture's outputs exactly) with the fixture checkpoint and inputs: the
//! gradient norms of the total training loss, and the five losses after one
//! `torch.optim.Adam(lr = 1e-3)` step.

mod model_common;

use burn::tensor::Device;
use model_common::{f32_tensor, torch_fixture_dir};
use safetensors::SafeTensors;
use sarnet_trainer::model::{losses, CoarseShape, HostInput, Targets, LAYERS};
use sarnet_trainer::torch_import::read_torch_checkpoint;
use sarnet_trainer::train::adam::{Adam, AdamConfig};

/// ‖∂L_total/∂θ‖ from PyTorch.
const TORCH_GRAD_NORMS: [(&str, f64); 10] = [
    ("encoder_decoder.posefeat.e_conv1.weight", 1.845186997e-02),
    ("encoder_decoder.transfeat.e_conv5.weight", 4.179921665e-01),
    ("encoder_decoder.category_global.2.weight", 1.204000516e-04),
    ("encoder_decoder.deformation.0.weight", 6.720181556e-03),
    ("encoder_decoder.sym.0.weight", 1.397588889e-02),
    ("encoder_decoder.vote.0.weight", 5.654025377e-02),
    ("encoder_decoder.vote.8.weight", 8.225761891e-02),
    ("encoder_decoder.vote.8.bias", 3.040712594e-01),
    ("encoder_decoder.reg_size.0.weight", 1.024169167e+00),
    ("encoder_decoder.reg_size.6.bias", 1.000000030e+00),
];

/// `[total, sa, sc, oc, os]` after one Adam step (lr 1e-3) in PyTorch.
const TORCH_LOSSES_AFTER_STEP: [f64; 5] =
    [4.060116768, 0.5546557307, 0.2028260529, 0.6211533546, 2.681481361];

#[test]
fn gradients_and_an_adam_step_match_pytorch() {
    let dir = torch_fixture_dir();
    let (weights, _) = read_torch_checkpoint(&dir.join("checkpoint.pth")).unwrap();
    let device = Device::flex().autodiff();
    let model = weights.to_model(&device);
    let input = HostInput::read(&dir.join("inputs.safetensors")).unwrap();
    let bytes = std::fs::read(dir.join("inputs.safetensors")).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let t = |n| f32_tensor(&st, n).1;
    let targets = || {
        Targets::from_host(
            3,
            1024,
            t("sa_targets"),
            t("sym_points"),
            t("center"),
            t("size"),
            &device,
        )
    };
    let run = |model: &sarnet_trainer::model::SarNet| {
        let tg = targets();
        let out =
            model.forward(&input.to_device(0, 3, &device), CoarseShape::GroundTruth(tg.sc.clone()));
        losses(&out, &tg)
    };

    let loss = run(&model);
    let grads = loss.total.backward();
    for (name, expected) in TORCH_GRAD_NORMS {
        let (layer, part) = name.rsplit_once('.').unwrap();
        let index = LAYERS.iter().position(|s| s.key == layer).unwrap();
        let linear = model.layers()[index];
        let grad = match part {
            "weight" => linear.weight.val().grad(&grads).unwrap().powi_scalar(2).sum(),
            _ => linear.bias.as_ref().unwrap().val().grad(&grads).unwrap().powi_scalar(2).sum(),
        };
        let norm = (grad.into_scalar::<f32>() as f64).sqrt();
        let rel = (norm - expected).abs() / expected;
        eprintln!("{name}: {norm:.6e} vs {expected:.6e} (rel {rel:.1e})");
        assert!(rel < 1e-3, "{name}: gradient norm {norm} vs PyTorch {expected}");
    }

    let mut adam = Adam::new(AdamConfig::default(), &device);
    let stepped = adam.step(model, &grads, 1e-3);
    let after = run(&stepped).values();
    for (i, expected) in TORCH_LOSSES_AFTER_STEP.iter().enumerate() {
        let rel = (after[i] as f64 - expected).abs() / expected;
        eprintln!("loss {i} after one step: {} vs {expected} (rel {rel:.1e})", after[i]);
        assert!(rel < 5e-4, "loss {i} after one Adam step: {} vs PyTorch {expected}", after[i]);
    }
    assert_eq!(adam.steps(), 1);
}
