//! Open-vocabulary labels (issue 18): objects carrying labels outside the 18 (`hang`, `sip`)
//! through the PLY reader and writer, `graspbed annotate`, `graspbed render` (.npz and .ply),
//! the oracle, the metrics and a scenario's trials; models of the 18 refuse them with a
//! ModelError per trial while the run goes on; an external model gets the instruction.
//!
//! The free-label mug is written by [`free_label_mug`] from the shipped mug_000: its mesh and
//! 18 labels as they are, plus `hang` (the handle: mug_000's `grasp` region, where a mug hangs
//! on a hook) and `sip` (the rim: the top 8 % of its height).

mod common;

use std::path::{Path, PathBuf};

use common::{graspbed, repo, temp_dir};
use graspbed::affordance::metrics::{IouThresholds, Sample, evaluate};
use graspbed::asset::ply::{PlyMesh, read_ply, write_binary_ply};
use graspbed::asset::{Affordance, ObjectAsset, TaskLabel};
use graspbed::grasp::TaskFailure;
use graspbed::testbed::episode::{ScenarioAssets, TrialRecord};
use graspbed::testbed::scenario::Scenario;

/// Writes the free-label mug into `dir` (mesh.ply + object.toml) and returns its folder.
fn free_label_mug(dir: &Path) -> PathBuf {
    let mut mesh = read_ply(&repo("objects/mug_000/mesh.ply")).unwrap();
    let grasp = mesh.property("grasp").unwrap().to_vec();
    let top = mesh.vertices.iter().map(|v| v[2]).fold(f32::MIN, f32::max);
    let bottom = mesh.vertices.iter().map(|v| v[2]).fold(f32::MAX, f32::min);
    let rim = top - 0.08 * (top - bottom);
    let sip = mesh
        .vertices
        .iter()
        .map(|v| if v[2] >= rim { 1.0 } else { 0.0 })
        .collect();
    mesh.vertex_properties.push(("hang".into(), grasp));
    mesh.vertex_properties.push(("sip".into(), sip));
    let folder = dir.join("free_label_mug");
    std::fs::create_dir_all(&folder).unwrap();
    write_binary_ply(&folder.join("mesh.ply"), &mesh).unwrap();
    std::fs::write(
        folder.join("object.toml"),
        "name = \"free_label_mug\"\ncategory = \"mug\"\nmesh = \"mesh.ply\"\nmass = 0.267\nfriction = 0.71\n",
    )
    .unwrap();
    folder
}

/// mug_handle.toml on the free-label mug, `trials` trials, with `affordance` and `model`.
fn scenario_file(
    dir: &Path,
    object: &Path,
    affordance: &str,
    model: &str,
    instruction: &str,
) -> PathBuf {
    let text = std::fs::read_to_string(repo("scenarios/mug_handle.toml"))
        .unwrap()
        .replace("trials = 20", "trials = 3")
        .replace(
            "instruction = \"Which part of the mug should I hold?\"",
            &format!("instruction = \"{instruction}\""),
        )
        .replace(
            "affordance = \"grasp\"",
            &format!("affordance = \"{affordance}\""),
        )
        .replace("model = \"oracle\"", &format!("model = \"{model}\""))
        .replace(
            "path = \"objects/mug_000\"",
            &format!("path = \"{}\"", object.display()),
        )
        .replace(
            "gripper = \"robots/franka_like\"",
            &format!("gripper = \"{}\"", repo("robots/franka_like").display()),
        );
    let path = dir.join(format!("free_{affordance}_{}.toml", model.len()));
    std::fs::write(&path, text).unwrap();
    path
}

/// The trials of one (affordance policy, `model`) cell of the scenario at `file`.
fn trials(file: &Path, model: &str) -> Vec<TrialRecord> {
    let assets = ScenarioAssets::load(Scenario::load(file).unwrap()).unwrap();
    common::cell_trials(&assets, "affordance", model, assets.scenario.trials)
}

#[test]
fn free_labels_round_trip_through_ply_and_load_beside_the_18() {
    let dir = temp_dir("open-vocab-ply");
    let folder = free_label_mug(&dir);
    let mesh = read_ply(&folder.join("mesh.ply")).unwrap();
    let names: Vec<&str> = mesh
        .vertex_properties
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names.last().copied(), Some("sip"));
    let object = ObjectAsset::load(&folder).unwrap();
    let labels = object.labels.as_ref().unwrap();
    let shipped = ObjectAsset::load(&repo("objects/mug_000")).unwrap();
    // The 18 channels are exactly mug_000's; the free labels sit beside them, in file order.
    assert_eq!(labels.scores, shipped.labels.as_ref().unwrap().scores);
    assert_eq!(labels.present, shipped.labels.as_ref().unwrap().present);
    assert_eq!(labels.free.names, vec!["hang", "sip"]);
    assert_eq!(labels.free.column("hang"), mesh.property("hang"));
    assert!(labels.carries(&TaskLabel::Free("sip".into())));
    assert!(!labels.carries(&TaskLabel::Free("hook".into())));
    let hang = TaskLabel::Free("hang".into());
    let grasp = TaskLabel::Known(Affordance::Grasp);
    for v in [0usize, 100, 500] {
        let p = object.mesh.vertices[v];
        assert_eq!(object.label_at(p, &hang), object.label_at(p, &grasp));
    }
    // A free label out of [0, 1] is refused naming the file, as one of the 18 is.
    let mut bad: PlyMesh = mesh.clone();
    bad.vertex_properties.last_mut().unwrap().1[3] = 2.0;
    write_binary_ply(&folder.join("mesh.ply"), &bad).unwrap();
    let e = ObjectAsset::load(&folder).unwrap_err().to_string();
    assert!(
        e.contains("mesh.ply") && e.contains("'sip'") && e.contains("outside [0, 1]"),
        "{e}"
    );
}

#[test]
fn annotate_writes_a_free_label_region_that_reads_back() {
    let dir = temp_dir("open-vocab-annotate");
    let out = dir.join("painted");
    let o = graspbed(
        &[
            "annotate",
            "objects/mug_000",
            "--out",
            out.to_str().unwrap(),
            "--region",
            "grasp:sphere:0,0,0.04,0.03",
            "--region",
            "hang:box:-1,-1,-1,1,1,1",
        ],
        1,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("region hang:") && text.contains("grasp, hang"),
        "{text}"
    );
    let object = ObjectAsset::load(&out).unwrap();
    let labels = object.labels.as_ref().unwrap();
    assert_eq!(labels.present, vec![Affordance::Grasp]);
    assert_eq!(labels.free.names, vec!["hang"]);
    assert!(
        labels
            .free
            .column("hang")
            .unwrap()
            .iter()
            .all(|&s| s == 1.0)
    );
    let bad = graspbed(
        &[
            "annotate",
            "objects/mug_000",
            "--out",
            out.to_str().unwrap(),
            "--region",
            "Hang:box:0,0,0,1,1,1",
        ],
        1,
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("not a label name"));
}

/// The arrays of an .npz, by name, with their shapes, via the crate's reader.
fn npz_f32(path: &Path, name: &str, width: usize) -> Option<Vec<f32>> {
    graspbed::sensor::io::npz::NpzReader::open(path)
        .unwrap()
        .f32_rows(name, width)
        .unwrap()
}

#[test]
fn render_writes_free_labels_as_separate_named_arrays() {
    let dir = temp_dir("open-vocab-render");
    let folder = free_label_mug(&dir);
    let (free_npz, plain_npz) = (dir.join("free.npz"), dir.join("plain.npz"));
    for (object, out) in [(&folder, &free_npz), (&repo("objects/mug_000"), &plain_npz)] {
        let o = graspbed(
            &[
                "render",
                "--object",
                object.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--points",
                "512",
            ],
            1,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // The 18-channel arrays are byte for byte those of the same mesh without free labels.
    let labels = npz_f32(&free_npz, "labels", 18).unwrap();
    assert_eq!(Some(labels.clone()), npz_f32(&plain_npz, "labels", 18));
    assert_eq!(
        npz_f32(&free_npz, "points", 3),
        npz_f32(&plain_npz, "points", 3)
    );
    let free = npz_f32(&free_npz, "free_labels", 2).unwrap();
    assert_eq!(free.len(), 512 * 2);
    assert!(npz_f32(&plain_npz, "free_labels", 2).is_none());
    // `hang` is the handle, mug_000's grasp: the same interpolated truth at every point.
    let grasp = Affordance::Grasp.channel();
    for i in 0..512 {
        assert_eq!(free[2 * i], labels[18 * i + grasp], "point {i}");
    }
    // Names and dtypes, as NumPy sees them.
    let bytes = std::fs::read(&free_npz).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("free_label_names.npy") && text.contains("'descr': '<U4'"));
    assert!(text.contains("'shape': (512, 2, )") && text.contains("'shape': (2, )"));
    // The .ply carries them as properties after the 18.
    let ply = dir.join("free.ply");
    let o = graspbed(
        &[
            "render",
            "--object",
            folder.to_str().unwrap(),
            "--out",
            ply.to_str().unwrap(),
            "--points",
            "512",
        ],
        1,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cloud = read_ply(&ply).unwrap();
    let names: Vec<&str> = cloud
        .vertex_properties
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names[names.len() - 3..], ["stab", "hang", "sip"]);
}

#[test]
fn the_oracle_scores_a_free_label_and_metrics_report_it_by_name() {
    use graspbed::affordance::model::{GroundTruth, Model, ModelInput};
    let dir = temp_dir("open-vocab-oracle");
    let folder = free_label_mug(&dir);
    let object = std::sync::Arc::new(ObjectAsset::load(&folder).unwrap());
    let frame = graspbed::data::render::object_view(&object, &Default::default()).unwrap();
    let (cloud, free) = graspbed::data::render::partial_cloud_with_free(&frame, &object, 1024, 0);
    let sip = TaskLabel::Free("sip".into());
    let input = ModelInput {
        points: &cloud.points,
        normals: Some(&cloud.normals),
        instruction: "Where do I drink from?",
        label: Some(&sip),
    };
    let truth = GroundTruth {
        labels: &cloud.labels,
        free: Some(&free),
    };
    let scores = Model::from_spec("oracle")
        .unwrap()
        .predict(&input, &truth)
        .unwrap();
    assert_eq!(scores, free.column("sip").unwrap());
    assert!(scores.iter().any(|&s| s >= 0.5) && scores.iter().any(|&s| s < 0.5));
    let gt: Vec<f64> = scores.iter().map(|&s| s as f64).collect();
    let uniform = vec![0.5; gt.len()];
    let grasp_gt: Vec<f64> = cloud.labels.iter().map(|r| r[0] as f64).collect();
    let report = evaluate(
        &[
            Sample {
                label: "sip",
                gt: &gt,
                pred: &gt,
            },
            Sample {
                label: "grasp",
                gt: &grasp_gt,
                pred: &uniform,
            },
        ],
        IouThresholds::Code20,
    )
    .unwrap();
    assert_eq!(report.per_label["sip"].AP, Some(1.0));
    assert_eq!(report.per_label["sip"].n_samples, 1);
    assert!(report.per_label.contains_key("grasp"));
}

#[test]
fn a_scenario_on_a_free_label_runs_with_the_oracle_and_scores_its_region() {
    let dir = temp_dir("open-vocab-scenario");
    let folder = free_label_mug(&dir);
    let file = scenario_file(&dir, &folder, "hang", "oracle", "Hang the mug on the hook");
    let records = trials(&file, "oracle");
    assert_eq!(records.len(), 3);
    assert!(
        records.iter().any(|r| r.score.task_success),
        "the oracle's handle grasps land on `hang`: {records:#?}"
    );
    // The task is scored on `hang`: hits are the contacts' fraction in that region.
    assert!(records.iter().all(|r| r.error.is_none()), "{records:#?}");
}

#[test]
fn a_label_the_target_lacks_is_an_error_naming_file_line_and_its_labels() {
    let dir = temp_dir("open-vocab-missing");
    let folder = free_label_mug(&dir);
    let file = scenario_file(&dir, &folder, "hook", "oracle", "Hang the mug on the hook");
    let scenario = Scenario::load(&file).unwrap();
    let e = ScenarioAssets::load(scenario).err().unwrap().to_string();
    let line = std::fs::read_to_string(&file)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("affordance"))
        .unwrap()
        + 1;
    assert!(e.contains(&format!("{}:{line}", file.display())), "{e}");
    assert!(e.contains("`hook`"), "{e}");
    // The labels it carries: its 18 in channel order, then its free ones in file order.
    assert!(
        e.contains("grasp, contain, wrap_grasp, pourable, hang, sip"),
        "{e}"
    );
}

#[test]
fn models_of_the_18_fail_each_trial_on_a_free_label_and_the_run_completes() {
    let dir = temp_dir("open-vocab-closed");
    let folder = free_label_mug(&dir);
    let onnx = format!(
        "onnx:{}",
        repo("tests/fixtures/models/tiny_affordance.onnx").display()
    );
    let mut closed = vec![("geometric", "geometric"), ("learned", "learned")];
    // A build without the `onnx` feature has no ONNX model to ask.
    if cfg!(feature = "onnx") {
        closed.push((onnx.as_str(), "model "));
    }
    for (model, name) in closed {
        let file = scenario_file(&dir, &folder, "hang", model, "Hang the mug on the hook");
        let records = trials(&file, model);
        assert_eq!(records.len(), 3, "{model}");
        for r in &records {
            assert_eq!(
                r.score.failure,
                Some(TaskFailure::ModelError),
                "{model}: {r:?}"
            );
            let e = r.error.as_deref().unwrap_or_default();
            assert!(
                e.contains("knows only the 18 3D AffordanceNet labels; 'hang' is not one of them")
                    && e.contains(name),
                "{model}: {e}"
            );
        }
    }
}

#[test]
fn an_external_model_receives_the_instruction_of_a_free_label_task() {
    let dir = temp_dir("open-vocab-external");
    let folder = free_label_mug(&dir);
    let server = format!(
        "external:python3 {} --fail-on hook",
        repo("examples/reference_server.py").display()
    );
    // The server refuses instructions with `hook` in them, quoting the instruction back: it
    // got the scenario's text, and the free label did not stop it being asked.
    let file = scenario_file(&dir, &folder, "hang", &server, "Hang the mug on the hook");
    for r in trials(&file, &server) {
        assert_eq!(r.score.failure, Some(TaskFailure::ModelError), "{r:?}");
        assert!(r.error.unwrap().contains("Hang the mug on the hook"));
    }
    let file = scenario_file(&dir, &folder, "hang", &server, "Hang the mug up");
    for r in trials(&file, &server) {
        assert_ne!(r.score.failure, Some(TaskFailure::ModelError), "{r:?}");
    }
}
