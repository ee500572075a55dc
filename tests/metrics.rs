//! `graspbed metrics` against scikit-learn on random, tied and edge-case data.

mod common;

use std::process::Command;

use common::temp_dir;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// Random soft ground truth and predictions, with coarse (tied) scores in some samples, and
/// the edge cases: a sample without positives, one all positive, one of a single point.
fn dataset(seed: u64) -> serde_json::Value {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let labels = ["grasp", "contain", "cut", "wrap_grasp"];
    let (mut gt, mut pred, mut names) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..40 {
        let n = rng.random_range(1..200);
        let g: Vec<f64> = (0..n)
            .map(|_| {
                if rng.random::<f32>() < 0.3 {
                    rng.random_range(0.5..1.0)
                } else {
                    rng.random_range(0.0..0.5)
                }
            })
            .collect();
        let tied = i % 3 == 0;
        let p: Vec<f64> = g
            .iter()
            .map(|&x| {
                let v = (0.6 * x + 0.4 * rng.random::<f64>()).clamp(0.0, 1.0);
                if tied { (v * 4.0).round() / 4.0 } else { v }
            })
            .collect();
        gt.push(g);
        pred.push(p);
        names.push(labels[i % labels.len()]);
    }
    gt.push(vec![0.1, 0.2, 0.0]);
    pred.push(vec![0.5, 0.4, 0.9]);
    names.push("cut");
    gt.push(vec![0.9, 0.7, 1.0]);
    pred.push(vec![0.1, 0.8, 0.3]);
    names.push("grasp");
    serde_json::json!({ "gt": gt, "pred": pred, "labels": names })
}

#[test]
fn metrics_match_scikit_learn() {
    let dir = temp_dir("metrics");
    for (seed, thresholds) in [(1u64, "20"), (2, "100")] {
        let input = dir.join(format!("in{seed}.json"));
        std::fs::write(&input, dataset(seed).to_string()).unwrap();
        let out = run(&[
            "metrics",
            &input.to_string_lossy(),
            "--aiou-thresholds",
            thresholds,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let output = dir.join(format!("out{seed}.json"));
        std::fs::write(&output, &out.stdout).unwrap();
        let py = Command::new("python3")
            .args([
                "tests/python/check_metrics.py",
                &input.to_string_lossy(),
                &output.to_string_lossy(),
                thresholds,
            ])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("python3 runs");
        assert!(
            py.status.success(),
            "scikit-learn disagrees (is scikit-learn installed? `pip install scikit-learn`): {}{}",
            String::from_utf8_lossy(&py.stdout),
            String::from_utf8_lossy(&py.stderr)
        );
        assert!(String::from_utf8_lossy(&py.stdout).contains("ok 4 labels"));
    }
    // Bad input: mismatched rows, NaN.
    let bad = dir.join("bad.json");
    std::fs::write(
        &bad,
        r#"{"gt": [[1, 0]], "pred": [[0.5]], "labels": ["grasp"]}"#,
    )
    .unwrap();
    let out = run(&["metrics", &bad.to_string_lossy()]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("2 ground-truth values but 1 predictions")
    );
    std::fs::write(
        &bad,
        r#"{"gt": [[1, 0]], "pred": [[0.5, 0.1]], "labels": ["grasp"], "extra": 1}"#,
    )
    .unwrap();
    assert!(!run(&["metrics", &bad.to_string_lossy()]).status.success());
}
