//! Data-parallel training steps (`--devices`): micro-batches spread over several devices give
//! the one-device step. On the CPU both "devices" are burn-flex, which computes alike, so the
//! weights and losses agree bit for bit; with `--features wgpu` two wgpu devices give the
//! one-device gradients within 1e-4 of their scale (on a machine without a GPU both are Mesa's
//! lavapipe, each its own wgpu device, so gradients really cross devices):
//! `cargo test -p sarnet-trainer --features wgpu --test model_data_parallel -- --nocapture`.

use burn::tensor::Device;
use sarnet_trainer::model::{Backend, DeviceSelection, HostWeights};
use sarnet_trainer::train::adam::{Adam, AdamConfig};
use sarnet_trainer::train::bench::synthetic_batch;
use sarnet_trainer::train::step::train_step;

/// The error of selecting the devices `ids` of `backend`.
fn selection_error(backend: Backend, ids: &[usize]) -> String {
    backend.devices(&DeviceSelection::Ids(ids.to_vec())).unwrap_err().to_string()
}

/// Two steps on `devices` from the same start; returns the weights and both steps' losses.
fn two_steps(devices: &[Device], micro: usize) -> (HostWeights, Vec<[f32; 5]>) {
    let main = &devices[0];
    let mut model = HostWeights::reference_init(3).to_model(main);
    let mut adam = Adam::new(AdamConfig::default(), main);
    let mut losses = Vec::new();
    for step in 0..2 {
        let batch = synthetic_batch(7, 48, 10 + step);
        let (next, values) = train_step(model, &mut adam, &batch, micro, 1e-3, devices);
        model = next;
        losses.push(values);
    }
    (HostWeights::from_model(&model), losses)
}

#[test]
fn two_cpu_devices_give_the_one_device_step_bit_for_bit() {
    let cpu = Backend::Cpu.training_device().unwrap();
    // Batch 7 in micro-batches of 2: chunks 0 and 2 run on the first device, 1 and 3 on the
    // second (the last holds one sample).
    let (one_w, one_l) = two_steps(std::slice::from_ref(&cpu), 2);
    let (two_w, two_l) = two_steps(&[cpu.clone(), cpu.clone()], 2);
    let (three_w, three_l) = two_steps(&[cpu.clone(), cpu.clone(), cpu], 2);
    assert_eq!(one_l, two_l);
    assert_eq!(one_l, three_l);
    assert!(one_w == two_w, "weights after two steps differ between one and two devices");
    assert!(one_w == three_w, "weights after two steps differ between one and three devices");
    // The steps did something: the second step's loss differs from the first.
    assert_ne!(one_l[0], one_l[1]);
}

#[test]
fn device_lists_parse_and_the_cpu_backend_is_one_device() {
    assert_eq!("0,1, 3".parse::<DeviceSelection>().unwrap(), DeviceSelection::Ids(vec![0, 1, 3]));
    assert_eq!("all".parse::<DeviceSelection>().unwrap(), DeviceSelection::All);
    let twice = "0,1,0".parse::<DeviceSelection>().unwrap_err().to_string();
    assert!(twice.contains("device 0 is listed twice"), "{twice}");
    let bad = "0;1".parse::<DeviceSelection>().unwrap_err().to_string();
    assert!(bad.contains("`0;1`") && bad.contains("comma-separated"), "{bad}");

    assert_eq!(Backend::Cpu.devices(&DeviceSelection::Ids(vec![0])).unwrap().len(), 1);
    assert_eq!(Backend::Cpu.devices(&DeviceSelection::All).unwrap().len(), 1);
    let cpu = selection_error(Backend::Cpu, &[0, 1]);
    assert!(cpu.contains("--devices 0,1") && cpu.contains("one device"), "{cpu}");
}

/// The batch's gradients and losses on `devices`, flattened on the host.
#[cfg(feature = "wgpu")]
fn gradients_on(devices: &[Device]) -> (Vec<f32>, [f32; 5]) {
    use sarnet_trainer::model::weights::tensor_values;
    use sarnet_trainer::train::step::batch_gradients;
    let model = HostWeights::reference_init(3).to_model(&devices[0]);
    let (grads, losses) = batch_gradients(&model, &synthetic_batch(7, 48, 10), 2, devices);
    let flat = grads
        .into_iter()
        .flat_map(|g| tensor_values(g.weight).into_iter().chain(tensor_values(g.bias)))
        .collect();
    (flat, losses)
}

/// Gradients, not weights after Adam, are compared: Adam's first steps move each weight by
/// about ±lr whatever the gradient's size, so a near-zero gradient whose sign differs in the
/// last bits (each wgpu device autotunes its own matmul kernels) moves a weight by 2·lr.
#[cfg(feature = "wgpu")]
#[test]
fn two_wgpu_devices_give_the_one_device_gradients_within_1e4() {
    use burn::tensor::DeviceKind;
    let a = Device::wgpu(DeviceKind::DefaultDevice).autodiff();
    let b = Device::wgpu(DeviceKind::Cpu).autodiff();
    let (one_g, one_l) = gradients_on(std::slice::from_ref(&a));
    let (two_g, two_l) = gradients_on(&[a, b]);
    for (p, q) in one_l.iter().zip(&two_l) {
        assert!((p - q).abs() <= 1e-5 * p.abs().max(1.0), "losses {one_l:?} vs {two_l:?}");
    }
    let scale = one_g.iter().fold(0.0f32, |m, g| m.max(g.abs()));
    let worst = one_g.iter().zip(&two_g).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
    eprintln!("wgpu, one vs two devices: gradients max |Δ| = {worst:.2e} (max |g| = {scale:.2e})");
    assert!(scale > 0.0);
    assert!(worst <= 1e-4 * scale, "gradients differ by {worst} (max |g| {scale})");
}

#[cfg(feature = "wgpu")]
#[test]
fn wgpu_device_lists_index_the_devices_burn_enumerates() {
    let all = Backend::Wgpu.devices(&DeviceSelection::All).unwrap();
    eprintln!("wgpu devices: {all:?}");
    assert!(!all.is_empty());
    let first = Backend::Wgpu.devices(&DeviceSelection::Ids(vec![0])).unwrap();
    assert_eq!(first, all[..1]);
    let err = selection_error(Backend::Wgpu, &[0, 99]);
    assert!(err.contains("there is no device 99") && err.contains("wgpu device(s)"), "{err}");
}
