//! Imports a reference 3D-GCN checkpoint (made by `scripts/make_segmenter_fixture.py` from
//! hetolin/SAR-Net's `GCN3D(12, 6, 1, 50)`, saved from `nn.DataParallel`) and checks that
//! `segment-forward` reproduces the reference logits within 1e-4 at 2,048 points and at the
//! smallest point count the network takes (816), given the same pooling rows.

mod model_common;

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use model_common::{f32_tensor, max_abs_diff};
use safetensors::SafeTensors;
use sarnet_trainer::segmenter::{load_segmenter, segment_forward_file, PARAMETER_COUNT};
use sarnet_trainer::torch_import::{import_torch, read_torch_checkpoint, Network};

fn fixture(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/segmenter").join(name);
    assert!(p.is_file(), "segmenter fixture missing: {}", p.display());
    p
}

fn logits(path: &Path) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    f32_tensor(&SafeTensors::deserialize(&bytes).unwrap(), "logits")
}

#[test]
fn imported_reference_segmenter_matches_pytorch_logits() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("segmenter.safetensors");
    let report = import_torch(&fixture("checkpoint.pth"), &model).unwrap();
    assert_eq!(report.network, Network::Segmenter);
    assert_eq!(report.parameters, PARAMETER_COUNT);
    assert_eq!(report.parameters, 1_687_564);
    assert_eq!((report.tensors, report.stripped_prefix.as_str()), (19, "net.module."));
    assert_eq!(load_segmenter(&model).unwrap().categories.len(), 6);

    let device = Device::flex();
    // Plain burn-flex runs the fused host kernels of inference; with autodiff, as in
    // training, the network runs on burn's tensor operations: both must match.
    for (path, device) in [("fused", device.clone()), ("burn ops", device.clone().autodiff())] {
        for n in [2048, 816] {
            let out = tmp.path().join(format!("logits_{n}.safetensors"));
            let input = fixture(&format!("inputs_{n}.safetensors"));
            let s = segment_forward_file(&model, &input, &out, &device, 0).unwrap();
            assert!(s.given_pool_indices);
            let (shape, ours) = logits(&out);
            let (ref_shape, theirs) = logits(&fixture(&format!("outputs_{n}.safetensors")));
            assert_eq!(shape, vec![3, n, 12]);
            assert_eq!(shape, ref_shape);
            let diff = max_abs_diff(&ours, &theirs);
            let scale = theirs.iter().fold(0f32, |m, v| m.max(v.abs()));
            println!("{path}, N = {n}: max |Δlogit| = {diff:.2e} (max |logit| {scale:.3})");
            assert!(diff <= 1e-4, "{path}, N = {n}: max |Δlogit| {diff}");
        }
    }

    // The pooling rows matter: without the reference's rows (a seeded draw instead) the
    // logits move far beyond the tolerance, so the check above can fail.
    let stripped = tmp.path().join("no_pool.safetensors");
    let bytes = std::fs::read(fixture("inputs_816.safetensors")).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> =
        ["points", "category"].iter().map(|n| (n.to_string(), st.tensor(n).unwrap())).collect();
    std::fs::write(&stripped, safetensors::serialize(views, None).unwrap()).unwrap();
    let out = tmp.path().join("seeded.safetensors");
    assert!(!segment_forward_file(&model, &stripped, &out, &device, 0).unwrap().given_pool_indices);
    let diff = max_abs_diff(&logits(&out).1, &logits(&fixture("outputs_816.safetensors")).1);
    assert!(diff > 1e-3, "a different pooling draw moved the logits by only {diff}");
}

#[test]
fn the_two_reference_networks_are_told_apart() {
    let e = read_torch_checkpoint(&fixture("checkpoint.pth")).unwrap_err().to_string();
    assert!(e.contains("checkpoint.pth") && e.contains("3D-GCN segmenter"), "{e}");
}
