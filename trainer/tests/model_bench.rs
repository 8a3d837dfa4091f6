//! The training benchmark: a quick run that checks the report, and (ignored) the full
//! `sarnet bench train` measurement, printed as JSON:
//! `cargo test -p sarnet-trainer --release --test model_bench -- --ignored --nocapture`.

use sarnet_trainer::model::Backend;
use sarnet_trainer::train::{bench_train, BenchOptions};

#[test]
fn bench_reports_positive_rates_for_a_small_run() {
    let report = bench_train(&BenchOptions {
        backend: Backend::Cpu,
        batch: 2,
        points: 64,
        warmup: 1,
        steps: 1,
        infer_runs: 1,
        micro_batch: 1,
    })
    .unwrap();
    assert!(report.train_samples_per_second.is_finite() && report.train_samples_per_second > 0.0);
    assert!(report.infer_ms_per_instance.is_finite() && report.infer_ms_per_instance > 0.0);
    let json = serde_json::to_value(&report).unwrap();
    assert!(
        json.get("train_samples_per_second").is_some()
            && json.get("infer_ms_per_instance").is_some()
    );
}

#[test]
#[ignore = "measurement: batch 32, N = 1024; run with --release --ignored"]
fn bench_train_cpu_full_size() {
    let backend = std::env::var("SARNET_BENCH_BACKEND").unwrap_or_else(|_| "cpu".into());
    let steps = std::env::var("SARNET_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let micro = std::env::var("SARNET_BENCH_MICRO")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let report = bench_train(&BenchOptions {
        backend: backend.parse().unwrap(),
        steps,
        micro_batch: micro,
        ..BenchOptions::default()
    })
    .unwrap();
    println!("{}", serde_json::to_string(&report).unwrap());
}
