//! Data-parallel training steps (`--devices`): micro-batches spread over several devices give
//! the one-device step. On the CPU both "devices" are burn-flex, which computes alike, so the
//! weights and losses agree bit for bit; with `--features wgpu` the same holds for two wgpu
//! devices (on a machine without a GPU both are Mesa's lavapipe, each its own wgpu device, so
//! gradients really cross devices).

use burn::tensor::Device;
use sarnet_trainer::model::{Backend, DeviceSelection, HostWeights};
use sarnet_trainer::train::adam::{Adam, AdamConfig};
use sarnet_trainer::train::bench::synthetic_batch;
use sarnet_trainer::train::step::train_step;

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
    let cpu = Backend::Cpu
        .devices(&DeviceSelection::Ids(vec![0, 1]))
        .unwrap_err()
        .to_string();
    assert!(cpu.contains("--devices 0,1") && cpu.contains("one device"), "{cpu}");
}

#[cfg(feature = "wgpu")]
#[test]
fn two_wgpu_devices_match_one_within_1e5() {
    use burn::tensor::DeviceKind;
    let a = Device::wgpu(DeviceKind::DefaultDevice).autodiff();
    let b = Device::wgpu(DeviceKind::Cpu).autodiff();
    let (one_w, one_l) = two_steps(&[a.clone()], 2);
    let (two_w, two_l) = two_steps(&[a, b], 2);
    for (x, y) in one_l.iter().zip(&two_l) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 1e-5 * p.abs().max(1.0), "losses {x:?} vs {y:?}");
        }
    }
    let worst = one_w
        .layers
        .iter()
        .zip(&two_w.layers)
        .flat_map(|(l, m)| l.weight.iter().zip(&m.weight).chain(l.bias.iter().zip(&m.bias)))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0f32, f32::max);
    eprintln!("wgpu, one vs two devices: weights max |Δ| = {worst:.2e}");
    assert!(worst <= 1e-5, "weights differ by {worst}");
}
