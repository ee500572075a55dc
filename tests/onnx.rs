//! ONNX models (`onnx:PATH`) run by tract, on the fixtures examples/make_onnx_model.py wrote:
//! the numpy forward pass is matched, batches agree with single predictions, graphs that break
//! the contract and files that are no ONNX at all are clear errors, and `eval-affordance`
//! runs the model on a generated dataset.
#![cfg(feature = "onnx")]

mod common;

use std::path::PathBuf;

use graspbed::affordance::instruction::Resolver;
use graspbed::affordance::model::{
    AffordanceModel, GroundTruth, MAX_BATCH, Model, ModelError, ModelInput, SpecError,
};
use graspbed::affordance::onnx::OnnxModel;
use graspbed::asset::Affordance;
use serde::Deserialize;
use sha2::{Digest, Sha256};

use common::{graspbed, repo, temp_dir};

#[derive(Deserialize)]
struct Expected {
    points: Vec<[f32; 3]>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    label: String,
    channel: usize,
    instruction: String,
    scores: Vec<f32>,
}

fn fixture(name: &str) -> PathBuf {
    repo("tests/fixtures/models").join(name)
}

fn expected() -> Expected {
    serde_json::from_slice(&std::fs::read(fixture("tiny_affordance.expected.json")).unwrap())
        .unwrap()
}

fn input<'a>(points: &'a [[f32; 3]], instruction: &'a str) -> ModelInput<'a> {
    ModelInput {
        points,
        normals: None,
        instruction,
        label: None,
    }
}

fn assert_close(got: &[f32], want: &[f32], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 1e-5, "{what}: point {i}: {g} vs {w}");
    }
}

#[test]
fn inference_matches_the_numpy_forward_pass_singly_and_in_batches() {
    let path = fixture("tiny_affordance.onnx");
    let model = OnnxModel::load(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let sha: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        model.metadata().name,
        "tiny-affordance-mlp",
        "the doc string"
    );
    assert_eq!(model.metadata().version, sha[..12]);

    let exp = expected();
    let resolver = Resolver::new();
    let mut singles = Vec::new();
    for case in &exp.cases {
        // The fixture's label is the one graspbed resolves its instruction to.
        let label = resolver.resolve(&case.instruction).label.unwrap();
        assert_eq!(
            (label.name(), label.channel()),
            (case.label.as_str(), case.channel)
        );
        let scores = model
            .predict(&input(&exp.points, &case.instruction))
            .unwrap();
        assert_close(&scores, &case.scores, &case.label);
        singles.push(scores);
    }
    assert_ne!(singles[0], singles[1], "the label changes the scores");

    // One run over both labels gives the same scores as one run each.
    let inputs: Vec<ModelInput> = exp
        .cases
        .iter()
        .map(|c| input(&exp.points, &c.instruction))
        .collect();
    let batch = model.predict_batch(&inputs);
    for (b, s) in batch.iter().zip(&singles) {
        assert_close(b.as_ref().unwrap(), s, "batch vs single");
    }

    // Mixed sizes are grouped, an instruction without a label fails alone, order is kept;
    // the network is per point, so a cloud's first points score as they do in the full cloud.
    let (grasp, cut) = (&exp.cases[0].instruction, &exp.cases[1].instruction);
    let mixed = model.predict_batch(&[
        input(&exp.points[..10], cut),
        input(&exp.points, grasp),
        input(&exp.points, "Hi"),
        input(&[], grasp),
        input(&exp.points[..10], grasp),
    ]);
    assert_close(
        mixed[0].as_ref().unwrap(),
        &singles[1][..10],
        "10 points, cut",
    );
    assert_close(mixed[1].as_ref().unwrap(), &singles[0], "64 points, grasp");
    assert!(
        matches!(&mixed[2], Err(ModelError::Failed(m)) if m.contains("`Hi` resolves to no affordance label")),
        "{:?}",
        mixed[2]
    );
    assert_eq!(
        mixed[3],
        Ok(Vec::new()),
        "an empty cloud has nothing to score"
    );
    assert_close(
        mixed[4].as_ref().unwrap(),
        &singles[0][..10],
        "10 points, grasp",
    );

    // More clouds than one run takes: split into runs, same answers.
    let many = vec![input(&exp.points, cut); MAX_BATCH + 3];
    for r in model.predict_batch(&many) {
        assert_close(&r.unwrap(), &singles[1], "a batch of many");
    }

    // Through the SPEC, with validation, as eval-affordance uses it.
    let spec = Model::from_spec(&format!("onnx:{}", path.display())).unwrap();
    let rows = vec![[0.0f32; 18]; exp.points.len()];
    let truth = GroundTruth {
        labels: &rows,
        free: None,
    };
    assert_close(
        &spec.predict(&inputs[0], &truth).unwrap(),
        &singles[0],
        "Model::predict",
    );
    let validated = spec.predict_batch(&inputs, &[truth, truth]);
    assert_close(
        validated[1].as_ref().unwrap(),
        &singles[1],
        "Model::predict_batch",
    );
}

#[test]
fn a_graph_with_fixed_shapes_takes_only_those() {
    let model = OnnxModel::load(fixture("tiny_affordance_static.onnx")).unwrap();
    assert_eq!(
        model.metadata().name,
        "tiny_affordance_static",
        "no doc string: the file stem"
    );
    let exp = expected();
    let (grasp, cut) = (&exp.cases[0], &exp.cases[1]);
    // B is fixed to 1: a batch of three runs one cloud at a time.
    let batch = model.predict_batch(&[
        input(&exp.points, &grasp.instruction),
        input(&exp.points, &cut.instruction),
        input(&exp.points[..10], &cut.instruction),
    ]);
    assert_close(batch[0].as_ref().unwrap(), &grasp.scores, "static, grasp");
    assert_close(batch[1].as_ref().unwrap(), &cut.scores, "static, cut");
    assert!(
        matches!(&batch[2], Err(ModelError::Failed(m)) if m.contains("exactly 64 points, this one has 10")),
        "{:?}",
        batch[2]
    );
}

#[test]
fn files_that_break_the_contract_are_clear_errors_naming_the_path() {
    let load_err = |path: &PathBuf| match OnnxModel::load(path) {
        Err(ModelError::Failed(m)) => {
            assert!(
                m.contains(&path.display().to_string()),
                "`{m}` names the path"
            );
            m
        }
        Err(e) => panic!("{e:?} is not a load failure"),
        Ok(_) => panic!("{} loaded", path.display()),
    };
    let dir = temp_dir("onnx-bad");
    let missing = dir.join("missing.onnx");
    assert!(load_err(&missing).contains("cannot read"));
    let text = dir.join("notes.onnx");
    std::fs::write(&text, "these are my notes, not a model\n").unwrap();
    assert!(load_err(&text).contains("not an ONNX model"));
    let good = std::fs::read(fixture("tiny_affordance.onnx")).unwrap();
    for cut in [good.len() / 2, good.len() - 7, 3] {
        let truncated = dir.join(format!("truncated_{cut}.onnx"));
        std::fs::write(&truncated, &good[..cut]).unwrap();
        let m = load_err(&truncated);
        assert!(m.contains("not an ONNX model"), "{cut} bytes: {m}");
    }
    for (name, says) in [
        ("wrong_input_name.onnx", "inputs [`xyz`, `label`]"),
        ("wrong_label_width.onnx", "`label` has shape [B, 17]"),
        ("wrong_output_name.onnx", "outputs [`logits`]"),
    ] {
        let m = load_err(&fixture(&format!("bad/{name}")));
        assert!(m.contains(says), "{name}: `{m}` should say `{says}`");
        assert!(
            m.contains("expected inputs `points` f32 [B, N, 3] and `label` f32 [B, 18]"),
            "{m}"
        );
    }
    // Through the SPEC, the same message as a start error.
    let spec = format!("onnx:{}", text.display());
    assert!(
        matches!(Model::from_spec(&spec), Err(SpecError::Start(s, m)) if s == spec && m.contains("not an ONNX model"))
    );
}

#[test]
fn eval_affordance_runs_an_onnx_model_on_a_generated_dataset() {
    let data = temp_dir("onnx-eval");
    let data_s = data.to_string_lossy().into_owned();
    let o = graspbed(
        &[
            "gen",
            "--objects",
            "objects/mug_000",
            "objects/knife_000",
            "--out",
            &data_s,
            "--views",
            "2",
            "--poses",
            "1",
            "--points",
            "256",
            "--seed",
            "3",
            "--split",
            "unseen",
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = data.join("eval.json");
    let o = graspbed(
        &[
            "eval-affordance",
            "--model",
            "onnx:tests/fixtures/models/tiny_affordance.onnx",
            "--data",
            &data_s,
            "--out",
            &report.to_string_lossy(),
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("model `tiny-affordance-mlp`"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["model"], "tiny-affordance-mlp");
    assert_eq!(v["errors"], 0, "every instruction resolves to a label");
    for setting in ["full", "partial"] {
        let map = v[setting]["mAP"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&map), "{setting}: {map}");
    }
    // The mug's labels include grasp: scored, so present in the per-label table.
    assert!(
        v["full"]["per_label"][Affordance::Grasp.name()].is_object(),
        "{v}"
    );
    // A model that breaks the contract stops the command before any work, saying why.
    let o = graspbed(
        &[
            "eval-affordance",
            "--model",
            "onnx:tests/fixtures/models/bad/wrong_label_width.onnx",
            "--data",
            &data_s,
        ],
        1,
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("wrong_label_width.onnx") && err.contains("[B, 17]"),
        "{err}"
    );
}
