//! The same weights give the same outputs on every backend built in (within 1e-4): the
//! reference checkpoint's fixture inputs through burn-flex and through burn's wgpu backend
//! (`cargo test -p sarnet-trainer --features wgpu --test model_backends`; on a machine without
//! a GPU it runs on Mesa's lavapipe) and CUDA (`--features cuda`).

mod model_common;

#[cfg(any(feature = "wgpu", feature = "cuda"))]
use model_common::max_abs_diff;
use model_common::torch_fixture_dir;
use sarnet_trainer::model::{predict, Backend, HostInput, HostOutput};
use sarnet_trainer::torch_import::read_torch_checkpoint;

fn outputs_on(backend: Backend, input: &HostInput) -> HostOutput {
    let (weights, _) = read_torch_checkpoint(&torch_fixture_dir().join("checkpoint.pth")).unwrap();
    let device = backend.device().unwrap();
    predict(&weights.to_model(&device), input)
}

#[cfg(any(feature = "wgpu", feature = "cuda"))]
fn compare(backend: Backend) {
    let input = HostInput::read(&torch_fixture_dir().join("inputs.safetensors")).unwrap();
    let cpu = outputs_on(Backend::Cpu, &input);
    let other = outputs_on(backend, &input);
    for (name, a, b) in [
        ("pred_sa", &cpu.sa, &other.sa),
        ("pred_sc", &cpu.sc, &other.sc),
        ("pred_oc", &cpu.oc, &other.oc),
        ("pred_os", &cpu.os, &other.os),
    ] {
        let d = max_abs_diff(a, b);
        eprintln!("{backend} vs cpu: {name} max |Δ| = {d:.2e}");
        assert!(d <= 1e-4, "{name} differs by {d} between cpu and {backend}");
    }
}

#[test]
fn cpu_backend_is_deterministic() {
    let input = HostInput::read(&torch_fixture_dir().join("inputs.safetensors")).unwrap();
    assert_eq!(outputs_on(Backend::Cpu, &input), outputs_on(Backend::Cpu, &input));
}

#[cfg(feature = "wgpu")]
#[test]
fn wgpu_matches_cpu_within_1e4() {
    compare(Backend::Wgpu);
}

#[cfg(feature = "cuda")]
#[test]
fn cuda_matches_cpu_within_1e4() {
    compare(Backend::Cuda);
}
