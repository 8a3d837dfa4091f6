//! The training benchmark: a quick run that checks the report, the `--vs-torch` ratios, and
//! (ignored) the full `sarnet bench train` measurement, printed as JSON:
//! `cargo test -p sarnet-trainer --release --test model_bench -- --ignored --nocapture`.

use sarnet_trainer::model::Backend;
use sarnet_trainer::train::{bench_train, torch_comparison, BenchOptions};

#[test]
fn bench_reports_positive_rates_for_a_small_run() {
    let report = bench_train(&BenchOptions {
        backend: Backend::Cpu,
        batch: 2,
        points: 64,
        warmup: 1,
        steps: 1,
        infer_runs: 1,
        micro_batch: Some(1),
        ..BenchOptions::default()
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
fn torch_comparison_puts_ratios_above_one_where_ours_is_faster() {
    let ours = bench_train(&BenchOptions {
        backend: Backend::Cpu,
        batch: 1,
        points: 32,
        warmup: 0,
        steps: 1,
        infer_runs: 1,
        micro_batch: Some(1),
        ..BenchOptions::default()
    })
    .unwrap();
    let torch = serde_json::json!({
        "implementation": "pytorch",
        "train_samples_per_second": ours.train_samples_per_second / 2.0,
        "infer_ms_per_instance": ours.infer_ms_per_instance * 4.0,
    });
    let cmp = torch_comparison(&ours, torch.clone()).unwrap();
    assert!((cmp.ratio.train_samples_per_second - 2.0).abs() < 1e-9);
    assert!((cmp.ratio.infer_ms_per_instance - 4.0).abs() < 1e-9);
    let json = serde_json::to_value(&cmp).unwrap();
    assert_eq!(json["torch"], torch);
    assert_eq!(json["sarnet"]["implementation"], "burn");
    assert!(json["ratio"]["train_samples_per_second"].is_number());

    let err = torch_comparison(&ours, serde_json::json!({"train_samples_per_second": 1.0}))
        .unwrap_err()
        .to_string();
    assert!(err.contains("infer_ms_per_instance"), "{err}");
}

#[test]
#[ignore = "measurement: batch 32, N = 1024; run with --release --ignored"]
fn bench_train_cpu_full_size() {
    let backend = std::env::var("SARNET_BENCH_BACKEND").unwrap_or_else(|_| "cpu".into());
    let steps = std::env::var("SARNET_BENCH_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let micro = std::env::var("SARNET_BENCH_MICRO")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(sarnet_trainer::train::step::DEFAULT_MICRO_BATCH);
    let report = bench_train(&BenchOptions {
        backend: backend.parse().unwrap(),
        steps,
        micro_batch: Some(micro),
        ..BenchOptions::default()
    })
    .unwrap();
    println!("{}", serde_json::to_string(&report).unwrap());
}
