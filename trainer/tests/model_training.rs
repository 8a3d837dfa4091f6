//! Training end to end on small synthetic datasets written in the shard layout: overfitting,
//! determinism, checkpoints and resume, `curves.png`, and data errors.

mod model_common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::tensor::Device;
use model_common::write_dataset;
use sarnet_trainer::model::HostWeights;
use sarnet_trainer::train::checkpoint::{latest_checkpoint, Checkpoint};
use sarnet_trainer::train::curves::CURVES_SIZE;
use sarnet_trainer::train::log::read_log;
use sarnet_trainer::train::{dataset_losses, train, Init, TrainOptions};
use tempfile::TempDir;

/// A temporary folder with a synthetic dataset (`write_dataset`) in its `data`.
fn temp_dataset(shards: usize, per_shard: usize, stored: usize, seed: u64) -> (TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data, shards, per_shard, stored, seed);
    (tmp, data)
}

fn options(data: &Path, out: &Path, epochs: u64, batch: usize, points: usize) -> TrainOptions {
    let mut o = TrainOptions::new(data, Some(data.to_path_buf()), out);
    o.epochs = epochs;
    o.batch = batch;
    o.points = points;
    o.checkpoint_every = 2;
    o
}

/// Overfits 64 samples (32 of 128 stored points each) on the CPU: the total loss falls at
/// least tenfold, and every loss falls.
///
/// The samples are points drawn around a template posed by the stored rotation, centre and
/// size, so every target is a function of the input. With the reference initialisation
/// N(0, 0.02) the per-point heads (shape alignment, symmetric cloud, votes) stay on a plateau
/// for thousands of steps (sa ≈ 0.33, sc ≈ 0.33, oc ≈ 0.99 after 400 steps at lr 1e-3, the
/// PyTorch network of `scripts/bench_torch_reference.py` alike): a head's output depends on
/// a point's coordinates with a gain near 4e-4 at first. `Init::Kaiming` (He weights, zero
/// weights in each head's output layer, so the initial losses are the reference's: checked)
/// leaves it within a few hundred steps. lr 3e-4, ×0.75 once after 160 epochs: at 1e-3 the
/// vote head stalls again; batch 16: at batch 4 the symmetric-cloud and vote heads stayed
/// constant. Measured: total 5.31 → 0.48 (11.0×; sa 7.2×, sc 1.5×, oc 6.2×, os 80×) in
/// 880 steps, 374 s wall and 324 s CPU with other work on the 2 cores.
#[test]
fn overfits_64_samples() {
    const EPOCHS: u64 = 220;
    let (tmp, data) = temp_dataset(2, 32, 128, 11);
    let points = 32;
    let mut opts = options(&data, &tmp.path().join("run"), EPOCHS, 16, points);
    opts.val = None;
    opts.init = Init::Kaiming;
    opts.lr = Some(3e-4);
    opts.lr_step_epochs = 160;
    opts.checkpoint_every = 1000;

    let set = Arc::new(sarnet_trainer::data::open(&data).unwrap());
    assert_eq!(set.len(), 64);
    let device = Device::flex();
    let initial = dataset_losses(
        &Init::Kaiming.weights(0).to_model(&device),
        &set,
        points,
        16,
        0,
        2,
        &device,
    )
    .unwrap();
    let reference = dataset_losses(
        &HostWeights::reference_init(0).to_model(&device),
        &set,
        points,
        16,
        0,
        2,
        &device,
    )
    .unwrap();

    let start = std::time::Instant::now();
    let summary = train(&opts, |r| {
        if r.epoch % 10 == 9 {
            eprintln!(
                "epoch {} lr {:.1e} {:?} ({:.1} samples/s)",
                r.epoch, r.lr, r.train, r.throughput.samples_per_second
            )
        }
    })
    .unwrap();
    let trained = sarnet_trainer::model::load_model(&summary.model).unwrap().to_model(&device);
    let last = dataset_losses(&trained, &set, points, 16, 0, 2, &device).unwrap();
    eprintln!(
        "initial   {initial:?}\nreference {reference:?}\nfinal     {last:?}\n\
         total fell {:.1}x (sa {:.1}x, sc {:.1}x, oc {:.1}x, os {:.1}x) in {} steps, {:.0} s",
        initial.total / last.total,
        initial.sa / last.sa,
        initial.sc / last.sc,
        initial.oc / last.oc,
        initial.os / last.os,
        EPOCHS * 4,
        start.elapsed().as_secs_f64()
    );
    // The initial losses are the reference initialisation's (outputs start at the biases).
    assert!(
        (initial.total / reference.total - 1.0).abs() < 0.05,
        "initial total {} differs from the reference init's {}",
        initial.total,
        reference.total
    );
    assert!(
        last.total * 10.0 <= initial.total,
        "total loss fell from {} to {} only",
        initial.total,
        last.total
    );
    for (name, before, after) in [
        ("sa", initial.sa, last.sa),
        ("sc", initial.sc, last.sc),
        ("oc", initial.oc, last.oc),
        ("os", initial.os, last.os),
    ] {
        assert!(after < before, "{name} did not fall: {before} -> {after}");
    }
    assert_eq!(read_log(&opts.out.join("log.jsonl")).unwrap().len() as u64, EPOCHS);
}

#[test]
fn resume_reproduces_the_uninterrupted_run_bit_for_bit() {
    let (tmp, data) = temp_dataset(2, 8, 64, 3);
    let full = tmp.path().join("full");
    let again = tmp.path().join("again");
    let split = tmp.path().join("split");

    train(&options(&data, &full, 4, 6, 32), |_| {}).unwrap();
    train(&options(&data, &again, 4, 6, 32), |_| {}).unwrap();
    // Interrupted after 3 epochs (checkpoints after 2 and 3), then resumed from 3... but
    // first drop the last checkpoint to resume from epoch 2, redoing a logged epoch.
    train(&options(&data, &split, 3, 6, 32), |_| {}).unwrap();
    std::fs::remove_file(split.join("checkpoints/epoch-0003.safetensors")).unwrap();
    assert_eq!(read_log(&split.join("log.jsonl")).unwrap().len(), 3);
    let curves = split.join("curves.png");
    assert_eq!(png_size(&curves), CURVES_SIZE);
    // A stale file in its place must be redrawn by the resumed run.
    std::fs::write(&curves, b"stale").unwrap();
    let mut resumed = options(&data, &split, 4, 6, 32);
    resumed.resume = true;
    let summary = train(&resumed, |_| {}).unwrap();
    assert_eq!(summary.start_epoch, 2);
    assert_eq!(png_size(&curves), CURVES_SIZE, "curves.png not redrawn on resume");
    assert_eq!(png_size(&full.join("curves.png")), CURVES_SIZE);

    let losses = |run: &Path| -> Vec<(f64, f64, Option<f64>)> {
        read_log(&run.join("log.jsonl"))
            .unwrap()
            .iter()
            .map(|r| (r.lr, r.train.total, r.val.map(|v| v.total)))
            .collect()
    };
    let reference = losses(&full);
    assert_eq!(reference.len(), 4);
    assert_eq!(losses(&again), reference, "same seed, same losses");
    assert_eq!(losses(&split), reference, "resumed run differs");
    assert!((reference[0].0 - 1e-4 * 6.0 / 8.0).abs() < 1e-12, "lr0 = 1e-4 * batch / 8");
    for run in [&again, &split] {
        assert_eq!(
            std::fs::read(full.join("model.safetensors")).unwrap(),
            std::fs::read(run.join("model.safetensors")).unwrap(),
            "model bytes differ for {}",
            run.display()
        );
        assert_eq!(
            std::fs::read(full.join("checkpoints/epoch-0004.safetensors")).unwrap(),
            std::fs::read(run.join("checkpoints/epoch-0004.safetensors")).unwrap()
        );
    }
    let (epochs, path) = latest_checkpoint(&full).unwrap().unwrap();
    assert_eq!(epochs, 4);
    let ck = Checkpoint::load(&path).unwrap();
    assert_eq!(ck.meta.epochs_done, 4);
    assert_eq!(ck.meta.adam_step, 12, "3 batches (6, 6, 4 of 16 samples) per epoch");
    assert_eq!(ck.meta.rng.next_epoch, 4);
}

#[test]
fn a_run_folder_with_checkpoints_needs_resume() {
    let (tmp, data) = temp_dataset(1, 4, 40, 5);
    let run = tmp.path().join("run");
    train(&options(&data, &run, 1, 4, 32), |_| {}).unwrap();
    let err = train(&options(&data, &run, 2, 4, 32), |_| {}).unwrap_err().to_string();
    assert!(err.contains("--resume"), "{err}");
    let mut other = options(&data, &run, 2, 2, 32);
    other.resume = true;
    let err = train(&other, |_| {}).unwrap_err().to_string();
    assert!(err.contains("epoch-0001.safetensors") && err.contains("same options"), "{err}");
    // The options that differ are named, not dumped (#12: a raw `RunIdentity { … }`).
    assert!(err.contains("--batch: 4 in the checkpoint, 2 now"), "{err}");
    assert!(!err.contains("RunIdentity"), "{err}");
    // A resume removes what a killed run left half-written (#12: kill -9 left a 55 MB
    // temporary checkpoint forever), and nothing else.
    let stale = run.join("checkpoints/.epoch-0002.safetensors.tmp4242-0");
    std::fs::write(&stale, b"half a checkpoint").unwrap();
    let mut resumed = options(&data, &run, 2, 4, 32);
    resumed.resume = true;
    train(&resumed, |_| {}).unwrap();
    assert!(!stale.exists());
    assert!(run.join("checkpoints/epoch-0001.safetensors").is_file());
    assert!(run.join("checkpoints/epoch-0002.safetensors").is_file());
    // --resume of a folder whose checkpoints are gone is an error, not a fresh start.
    let log = std::fs::read(run.join("log.jsonl")).unwrap();
    std::fs::remove_dir_all(run.join("checkpoints")).unwrap();
    let err = train(&resumed, |_| {}).unwrap_err().to_string();
    assert!(err.contains("holds no checkpoint"), "{err}");
    assert_eq!(std::fs::read(run.join("log.jsonl")).unwrap(), log, "the run was touched");
}

fn expect_error(data: &Path, out: &Path, needles: &[&str]) {
    let err = train(&options(data, out, 1, 4, 32), |_| {}).unwrap_err().to_string();
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn data_errors_name_the_shard_and_the_sample() {
    let (tmp, data) = temp_dataset(2, 4, 40, 7);
    let shard = data.join("shard-00001.safetensors");
    let original = std::fs::read(&shard).unwrap();

    // A bad checksum.
    let mut flipped = original.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 1;
    std::fs::write(&shard, &flipped).unwrap();
    expect_error(&data, &tmp.path().join("r1"), &["shard-00001.safetensors", "SHA-256"]);

    // A NaN in sample 2 of the second shard (checksum updated so only the NaN is wrong).
    let st = safetensors::SafeTensors::deserialize(&original).unwrap();
    let view = st.tensor("points").unwrap();
    let offset = view.data().as_ptr() as usize - original.as_ptr() as usize;
    let mut nan = original.clone();
    let at = offset + (2 * 40 * 3 + 5) * 4;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&shard, &nan).unwrap();
    let manifest = std::fs::read_to_string(data.join("manifest.json")).unwrap();
    let old_sha = sarnet_renderer::dataset::format::hash::hex(&sha2_digest(&original));
    let new_sha = sarnet_renderer::dataset::format::hash::sha256_file(&shard).unwrap();
    std::fs::write(data.join("manifest.json"), manifest.replace(&old_sha, &new_sha)).unwrap();
    expect_error(
        &data,
        &tmp.path().join("r2"),
        &["shard-00001.safetensors", "sample 2", "points", "non-finite"],
    );

    // A missing shard.
    std::fs::remove_file(&shard).unwrap();
    expect_error(&data, &tmp.path().join("r3"), &["shard-00001.safetensors", "cannot open shard"]);
}

/// Width and height of a PNG file; panics unless it decodes.
fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    (info.width, info.height)
}

fn sha2_digest(bytes: &[u8]) -> Vec<u8> {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).to_vec()
}

/// A second `train` into a folder another run is writing stops at once and names the holder
/// (#12: both runs exited 0 and run A's files were gone); an `--out` that is a file is named.
#[test]
fn a_run_folder_has_one_writer() {
    let (tmp, data) = temp_dataset(1, 4, 40, 5);
    let run = tmp.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let held = sarnet_renderer::output_lock::OutputLock::acquire(&run, None, "train (test holder)")
        .unwrap();
    let err = train(&options(&data, &run, 1, 4, 32), |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("another sarnet run is writing here")
            && err.contains("train (test holder)")
            && err.contains(&format!("PID {}", std::process::id())),
        "{err}"
    );
    assert!(!run.join("checkpoints").exists(), "the held folder was written");
    drop(held);
    train(&options(&data, &run, 1, 4, 32), |_| {}).unwrap();
    let file = tmp.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let err = train(&options(&data, &file, 1, 4, 32), |_| {}).unwrap_err().to_string();
    assert!(err.contains("exists and is not a folder"), "{err}");
}
