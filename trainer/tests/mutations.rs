//! Mutation tests of the trainer's readers: model files, training checkpoints and
//! `results.json`. Seeded bit flips, truncations and length-field edits of valid files must
//! each end in a correct result or an error naming the file, never a panic, within seconds;
//! a checkpoint changed anywhere fails its content checksum.
//!
//! `SARNET_MUTATION_CASES=N` sets the cases of the text reader (default 300); the 18 MB
//! model and 55 MB checkpoint readers run N / 10 cases (at least 12).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarnet_trainer::metrics::load_records;
use sarnet_trainer::model::{load_model, save_model};
use sarnet_trainer::train::adam::{AdamConfig, AdamHostState};
use sarnet_trainer::train::checkpoint::{
    Checkpoint, CheckpointMeta, RngState, RunIdentity, CHECKPOINT_FORMAT, CHECKPOINT_VERSION,
};
use sarnet_trainer::train::schedule::StepLr;
use sarnet_trainer::train::Init;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};

fn cases() -> usize {
    std::env::var("SARNET_MUTATION_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(300)
}

/// One seeded corruption: bit flips anywhere or in the header, a truncation, or an extreme
/// integer over 8 bytes of the header (where lengths and offsets are).
fn mutate(orig: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = orig.to_vec();
    let header = b.len().min(4096);
    match rng.random_range(0..4) {
        0 => {
            let i = rng.random_range(0..b.len());
            b[i] ^= 1 << rng.random_range(0..8);
        }
        1 => {
            let i = rng.random_range(0..header);
            b[i] ^= 1 << rng.random_range(0..8);
        }
        2 => b.truncate(rng.random_range(0..b.len())),
        _ => {
            let at = rng.random_range(0..header - 8);
            let v = [0u64, 1 << 40, u64::MAX, 0x7fff_ffff][rng.random_range(0..4)];
            b[at..at + 8].copy_from_slice(&v.to_le_bytes());
        }
    }
    b
}

fn run_cases(
    reader: &str,
    seed: u64,
    n: usize,
    orig: &[u8],
    target: &Path,
    read: impl Fn() -> Result<(), String>,
) -> usize {
    let name = target.file_name().unwrap().to_string_lossy().into_owned();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut refused = 0;
    for case in 0..n {
        let mut bytes = mutate(orig, &mut rng);
        while bytes == orig {
            bytes = mutate(orig, &mut rng);
        }
        std::fs::write(target, &bytes).unwrap();
        let start = Instant::now();
        match catch_unwind(AssertUnwindSafe(&read)) {
            Err(_) => panic!("{reader} case {case}: the reader panicked"),
            Ok(Ok(())) => {}
            Ok(Err(m)) => {
                assert!(m.contains(&name), "{reader} case {case}: does not name {name}: {m}");
                refused += 1;
            }
        }
        assert!(start.elapsed() < Duration::from_secs(10), "{reader} case {case}: too slow");
    }
    std::fs::write(target, orig).unwrap();
    assert!(read().is_ok(), "{reader}: the valid file no longer reads");
    eprintln!("{reader}: {n} cases, {refused} refused by name");
    refused
}

fn checkpoint() -> Checkpoint {
    Checkpoint {
        meta: CheckpointMeta {
            format: CHECKPOINT_FORMAT.into(),
            version: CHECKPOINT_VERSION,
            epochs_done: 2,
            adam_step: 10,
            adam: AdamConfig::default(),
            scheduler: StepLr::reference(8, None),
            rng: RngState { seed: 3, next_epoch: 2 },
            run: RunIdentity {
                batch: 8,
                points: 64,
                seed: 3,
                resample: false,
                micro_batch: 8,
                train_samples: 40,
                init: Init::Kaiming,
            },
            content_sha256: None,
        },
        model: Init::Kaiming.weights(1),
        adam: AdamHostState { step: 10, m: Init::Kaiming.weights(2), v: Init::Kaiming.weights(3) },
    }
}

/// A checkpoint changed in any byte is refused: the content checksum covers the metadata
/// and every tensor (#12: `train --resume` after a flipped byte resumed silently).
#[test]
fn checkpoint_mutations_are_all_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("epoch-0002.safetensors");
    let ck = checkpoint();
    ck.save(&path).unwrap();
    let back = Checkpoint::load(&path).unwrap();
    assert_eq!((back.model, back.adam), (ck.model, ck.adam));
    assert!(back.meta.content_sha256.is_some());
    let orig = std::fs::read(&path).unwrap();
    // One flipped bit in the middle of Adam's second moments.
    let mut flipped = orig.clone();
    let mid = flipped.len() - 1000;
    flipped[mid] ^= 4;
    std::fs::write(&path, &flipped).unwrap();
    let e = Checkpoint::load(&path).unwrap_err().to_string();
    assert!(e.contains("epoch-0002.safetensors") && e.contains("checksum mismatch"), "{e}");
    // A change is either refused or means the same (a bit flip of `e` to `E` in an exponent
    // of the metadata): what loads is exactly the saved checkpoint.
    std::fs::write(&path, &orig).unwrap();
    let saved = Checkpoint::load(&path).unwrap();
    let n = (cases() / 10).max(12);
    run_cases("checkpoint", 21, n, &orig, &path, || {
        let got = Checkpoint::load(&path).map_err(|e| e.to_string())?;
        assert!(got == saved, "a changed checkpoint loaded with other content");
        Ok(())
    });
}

#[test]
fn model_file_mutations() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    save_model(&path, &Init::Kaiming.weights(5)).unwrap();
    let orig = std::fs::read(&path).unwrap();
    run_cases("model", 22, (cases() / 10).max(12), &orig, &path, || {
        load_model(&path).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn results_json_mutations() {
    let id = "[[1,0,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]";
    let scaled = "[[0.2,0,0,0.1],[0,0.2,0,0],[0,0,0.2,0.6],[0,0,0,1]]";
    let record = format!(
        r#"{{"gt_class_ids":[6,1],"gt_RTs":[{scaled},{scaled}],"gt_scales":[[0.5,0.6,0.62],[0.3,0.9,0.3]],
        "gt_handle_visibility":[1,1],"pred_class_ids":[6,1],"pred_RTs":[{id},{id}],
        "pred_scales":[[0.1,0.12,0.12],[0.06,0.18,0.06]],"pred_scores":[0.9,0.8]}}"#
    );
    let text = format!("[{record},\n{record}]\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.json");
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut refused = 0;
    for case in 0..cases() {
        // Text edits: a number made extreme, a byte dropped or a bracket doubled.
        let mut b = text.clone().into_bytes();
        let at = rng.random_range(0..b.len());
        match rng.random_range(0..3) {
            0 => {
                let w = ["1e308", "-1", "nan", "0", "[]", "\"x\""][rng.random_range(0..6)];
                b.splice(at..at + 1, w.bytes());
            }
            1 => {
                b.remove(at);
            }
            _ => b.insert(at, b'['),
        }
        std::fs::write(&path, &b).unwrap();
        match catch_unwind(AssertUnwindSafe(|| load_records(&path))) {
            Err(_) => panic!("results.json case {case}: panicked"),
            Ok(Ok(_)) => {}
            Ok(Err(e)) => {
                let m = e.to_string();
                assert!(m.contains("results.json: "), "case {case}: {m}");
                refused += 1;
            }
        }
    }
    eprintln!("results.json: {} cases, {refused} refused", cases());
    std::fs::write(&path, &text).unwrap();
    assert_eq!(load_records(&path).unwrap().len(), 2);
}
