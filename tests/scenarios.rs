//! The closed loop on the shipped scenario files: every scenario meets its [expect] block;
//! the oracle-guided affordance policy beats plain antipodal grasping on the mug handle and
//! the knife handle by a margin the Wilson intervals support; whole runs are bit-identical for
//! any thread count; a model that crashes mid-run leaves a complete report; the CLI writes its
//! report folder, JUnit XML and exit status.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::{repo, temp_dir};
use graspbed::testbed::compare::{CompareOptions, Comparison, clearly_better, run_comparison};
use graspbed::testbed::runner::{RunOptions, run_scenarios};
use graspbed::testbed::scenario::scenario_files;

fn graspbed(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("graspbed runs")
}

/// The report without its timings, the only fields that differ between runs.
fn without_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| k != "timings" && !k.ends_with("_ms"));
            m.values_mut().for_each(without_timings);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(without_timings),
        _ => {}
    }
}

#[test]
fn every_shipped_scenario_meets_its_expectations() {
    let files = scenario_files(&[repo("scenarios")]).unwrap();
    assert!(files.len() >= 12, "{} scenario files", files.len());
    let report = run_scenarios(&files, &RunOptions::default(), &graspbed::progress::Silent)
        .unwrap()
        .report;
    let failed: Vec<String> = report
        .scenarios
        .iter()
        .filter(|s| !s.passed())
        .map(|s| format!("{}: {}", s.name, s.unmet.join("; ")))
        .collect();
    assert!(failed.is_empty(), "{failed:#?}\n{}", report.table());
    // The shipped set covers every gripper and the hard cases the scenarios promise.
    let grippers: std::collections::BTreeSet<&str> = report
        .scenarios
        .iter()
        .map(|s| s.gripper.rsplit('/').next().unwrap_or(""))
        .collect();
    assert_eq!(grippers.len(), 3, "{grippers:?}");

    // The friction ladder reruns each executed grasp at every coefficient; more friction
    // never holds fewer of them.
    let ladder = report
        .scenarios
        .iter()
        .find(|s| s.name == "bottle_friction_ladder")
        .expect("the ladder scenario");
    let executed: Vec<_> = ladder.cells[0]
        .trials
        .iter()
        .filter_map(|t| t.executed.as_ref())
        .collect();
    assert!(!executed.is_empty());
    let held_at = |k: usize| {
        executed
            .iter()
            .filter(|e| e.friction_ladder[k].held)
            .count()
    };
    assert!(executed.iter().all(|e| e.friction_ladder.len() == 6));
    assert!(
        held_at(5) >= held_at(0),
        "{} at 1.2 vs {} at 0.2",
        held_at(5),
        held_at(0)
    );
}

/// The oracle-guided `affordance` policy beats plain `antipodal` on task success in
/// `scenario`, with disjoint Wilson intervals over `trials` paired trials per policy.
fn assert_affordance_beats_antipodal(scenario: &str, trials: usize) {
    let part = run_comparison(
        &CompareOptions {
            scenarios: vec![repo(scenario)],
            policies: vec!["affordance".into(), "antipodal".into()],
            models: vec!["oracle".into()],
            trials,
            shard: None,
        },
        &graspbed::progress::Silent,
    )
    .unwrap();
    let c = Comparison::of(&part);
    let row = |p: &str| {
        &c.rows
            .iter()
            .find(|r| r.key.policy == p)
            .expect("a row per policy")
            .summary
    };
    assert!(
        clearly_better(row("affordance"), row("antipodal")),
        "{}",
        c.table()
    );
    assert!(row("affordance").affordance_hit_rate > 0.8, "{}", c.table());
}

#[test]
fn oracle_affordance_beats_antipodal_on_the_mug_handle() {
    assert_affordance_beats_antipodal("scenarios/mug_handle.toml", 40);
}

/// The knife lying flat, drawn over positions and yaws: an instruction-blind planner lands on
/// the handle too, or spends its candidates on pairs at the bolster and the blade that it
/// cannot reach or hold (task success 0.57 against 0.76 here; 0.60-0.67 against 0.78-0.85 over
/// 150 trials with two other seeds). 200 trials per policy: over 75 the intervals of a 0.18
/// gap still touch.
#[test]
fn oracle_affordance_beats_antipodal_on_the_knife_handle() {
    assert_affordance_beats_antipodal("scenarios/knife_handle.toml", 200);
}

#[test]
fn runs_are_bit_identical_for_any_thread_count() {
    let files = vec![repo("scenarios/clutter_5.toml")];
    let options = RunOptions {
        trials: Some(4),
        ..RunOptions::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let report = pool.install(|| {
            run_scenarios(&files, &options, &graspbed::progress::Silent)
                .unwrap()
                .report
        });
        let mut v = serde_json::to_value(&report).unwrap();
        without_timings(&mut v);
        v
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(1), "and from one run to the next");
}

#[test]
fn a_model_that_crashes_mid_run_leaves_a_complete_report() {
    let out = temp_dir("crash");
    let model = format!(
        "external:python3 {} --crash-after 2",
        repo("examples/reference_server.py").display()
    );
    let o = graspbed(&[
        "run",
        "scenarios/bottle_wrap.toml",
        "--trials",
        "6",
        "--model",
        &model,
        "--policy",
        "antipodal",
        "--out",
        out.to_str().unwrap(),
        "--no-pictures",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let trials = report["scenarios"][0]["cells"][0]["trials"]
        .as_array()
        .unwrap();
    assert_eq!(trials.len(), 6, "every trial is in the report");
    let errors: Vec<&serde_json::Value> = trials
        .iter()
        .filter(|t| t["score"]["failure"] == "ModelError")
        .collect();
    assert!(!errors.is_empty(), "the crash is recorded");
    assert!(
        errors.iter().all(|t| t["error"]
            .as_str()
            .is_some_and(|e| e.contains("server") || e.contains("request"))),
        "with its cause: {errors:?}"
    );
    assert!(
        trials.iter().any(|t| t["executed"].is_object()),
        "the restarted server answers the other trials"
    );
}

#[test]
fn run_writes_its_report_folder_and_junit_and_fails_on_unmet_expectations() {
    let dir = temp_dir("run");
    let junit = dir.join("junit.xml");
    let o = graspbed(&[
        "run",
        "scenarios/impossible_sit_on_mug.toml",
        "--out",
        dir.join("report").to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("impossible_sit_on_mug") && stdout.contains("PASS"),
        "{stdout}"
    );
    for f in ["report/report.json", "report/summary.md"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(
        xml.contains("<testcase") && xml.contains("failures=\"0\""),
        "{xml}"
    );

    // The same task expected to succeed fails, with a non-zero exit and a JUnit failure.
    let text = std::fs::read_to_string(repo("scenarios/impossible_sit_on_mug.toml"))
        .unwrap()
        .replace("max_task_success_rate = 0.0", "min_task_success_rate = 0.5");
    let scenario = dir.join("expects_the_impossible.toml");
    std::fs::write(&scenario, text).unwrap();
    let o = graspbed(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        dir.join("report2").to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
        "--no-pictures",
    ]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("failed their expectations"), "{stderr}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(
        xml.contains("<failure") && xml.contains("task-success rate"),
        "{xml}"
    );
}

#[test]
fn a_typo_in_a_scenario_names_the_file_line_and_field() {
    let dir = temp_dir("typo");
    let text = std::fs::read_to_string(repo("scenarios/mug_handle.toml")).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("elevation_deg"))
        .unwrap()
        + 1;
    let bad = dir.join("typo.toml");
    std::fs::write(&bad, text.replacen("elevation_deg", "elevaton_deg", 1)).unwrap();
    let o = graspbed(&["run", bad.to_str().unwrap(), "--no-pictures"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("typo.toml")
            && stderr.contains(&format!("line {line}"))
            && stderr.contains("elevaton_deg"),
        "{stderr}"
    );
    // A model that cannot start is reported at the scenario's line for it.
    let bad_model = dir.join("bad_model.toml");
    std::fs::write(
        &bad_model,
        text.replace("model = \"oracle\"", "model = \"onnx-typo:x\""),
    )
    .unwrap();
    let o = graspbed(&["run", bad_model.to_str().unwrap(), "--no-pictures"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && stderr.contains("bad_model.toml:8: field `model`"),
        "{stderr}"
    );
}

#[test]
fn a_sharded_comparison_merges_into_the_unsharded_one() {
    let dir = temp_dir("shards");
    let base = [
        "compare",
        "scenarios/impossible_sit_on_mug.toml",
        "scenarios/bottle_wrap.toml",
        "--policies",
        "affordance,centroid",
        "--trials",
        "3",
    ];
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        let o = graspbed(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let whole = dir.join("whole");
    let shards = dir.join("shards");
    run(&["--out", whole.to_str().unwrap()]);
    for i in 0..3 {
        run(&[
            "--out",
            shards.to_str().unwrap(),
            "--shard",
            &format!("{i}/3"),
        ]);
    }
    let merged = dir.join("merged");
    let o = graspbed(&[
        "compare-merge",
        shards.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |d: &PathBuf| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("compare.json")).unwrap()).unwrap();
        without_timings(&mut v);
        v
    };
    assert_eq!(read(&whole), read(&merged));
    let csv = std::fs::read_to_string(whole.join("compare.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "scenario",
        "policy",
        "model",
        "trials",
        "success_rate",
        "success_lo",
        "success_hi",
        "task_success_rate",
        "task_success_lo",
        "task_success_hi",
        "affordance_hit_rate",
        "mean_plan_ms",
        "mean_trial_ms",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} in {header}");
    }
    // 2 scenarios x 2 policies, plus 2 overall rows.
    assert_eq!(csv.lines().count(), 1 + 4 + 2, "{csv}");
    // A missing shard is an error, not a smaller table.
    std::fs::remove_file(shards.join("shard-1-of-3.json")).unwrap();
    let o = graspbed(&["compare-merge", shards.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("shard 1 of 3 is missing"));
}

/// A 4 cm box's visible faces (top and four sides) as a cloud with outward normals, standing
/// on the table: plain geometry, no labels anywhere.
fn box_cloud() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    let h = 0.02f32;
    for i in 0..12 {
        for j in 0..12 {
            let (u, v) = (
                -h + 2.0 * h * i as f32 / 11.0,
                -h + 2.0 * h * j as f32 / 11.0,
            );
            let z = h + v;
            for (p, n) in [
                ([u, v, 2.0 * h], [0.0, 0.0, 1.0]),
                ([h, u, z], [1.0, 0.0, 0.0]),
                ([-h, u, z], [-1.0, 0.0, 0.0]),
                ([u, h, z], [0.0, 1.0, 0.0]),
                ([u, -h, z], [0.0, -1.0, 0.0]),
            ] {
                points.push(p);
                normals.push(n);
            }
        }
    }
    (points, normals)
}

#[test]
fn policies_plan_on_a_cloud_without_labels() {
    use graspbed::grasp::policy::{POLICY_NAMES, policy_by_name};
    use graspbed::grasp::{GripperGeometry, Observation, PolicyError};
    assert!(policy_by_name("antipodall").err().is_some_and(|e| {
        e.to_string()
            .contains("centroid, random, antipodal, affordance")
    }));
    use rand::SeedableRng;

    let gripper = GripperGeometry::of(&common::gripper("franka_like"), 0.1);
    let (points, normals) = box_cloud();
    let ones = vec![1.0f32; points.len()];
    for name in POLICY_NAMES {
        let policy = policy_by_name(name).unwrap();
        let observation = Observation {
            scores: policy.uses_scores().then_some(ones.as_slice()),
            ..Observation::of_cloud(&points, &normals)
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let grasps = policy.propose(&observation, &gripper, &mut rng).unwrap();
        assert!(!grasps.is_empty(), "{name} plans on a bare box");
        for g in &grasps {
            let w = g.grasp.width.unwrap();
            assert!(
                w > 0.0 && w <= gripper.max_opening + 1e-6,
                "{name}: width {w}"
            );
        }
        if name == "antipodal" || name == "affordance" {
            // Antipodal contacts on a box sit on opposite faces, 4 cm apart.
            let [a, b] = grasps[0].contacts.unwrap();
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            assert!((d - 0.04).abs() < 0.003, "{name}: contacts {d} m apart");
        }
    }
    // Without scores the affordance policy says what it lacks.
    let policy = policy_by_name("affordance").unwrap();
    let observation = Observation::of_cloud(&points, &normals);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    assert_eq!(
        policy.propose(&observation, &gripper, &mut rng),
        Err(PolicyError::NeedsScores("affordance"))
    );
    // Scores that put nothing in the region leave nothing to grasp.
    let zeros = vec![0.0f32; points.len()];
    let observation = Observation {
        scores: Some(&zeros),
        ..observation
    };
    assert!(
        policy
            .propose(&observation, &gripper, &mut rng)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn fixed_props_need_a_pose_cannot_be_the_target_and_run() {
    let dir = temp_dir("fixed");
    let text = std::fs::read_to_string(repo("scenarios/mug_handle.toml")).unwrap();
    let lines = text.lines().count();
    let write = |name: &str, prop: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!("{text}\n[[object]]\npath = \"objects/bowl_000\"\n{prop}"),
        )
        .unwrap();
        path
    };
    let cases = [
        (
            "no_pose.toml",
            "fixed = true\n",
            "a fixed object needs an exact `pose`",
        ),
        (
            "target.toml",
            "fixed = true\ntarget = true\npose = { xyz = [0.3, 0.0, 0.0] }\n",
            "the target cannot be fixed",
        ),
    ];
    for (name, prop, says) in cases {
        let o = graspbed(&["run", write(name, prop).to_str().unwrap(), "--no-pictures"]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{stderr}");
        assert!(
            stderr.contains(&format!("{name}:{}", lines + 4)) && stderr.contains(says),
            "{stderr}"
        );
    }
    // A bowl fixed beside the mug is one more obstacle; the task still runs and holds.
    let ok = write(
        "prop.toml",
        "fixed = true\npose = { xyz = [0.0, 0.25, 0.0] }\n",
    );
    let out = dir.join("out");
    let o = graspbed(&[
        "run",
        ok.to_str().unwrap(),
        "--no-pictures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A policy that panics on every other trial (when the observed cloud's first point lies
/// above its mean height) and otherwise grasps like `antipodal`: a bug inside a trial.
struct PanicsSometimes(Box<dyn graspbed::grasp::policy::GraspPolicy>);

impl graspbed::grasp::policy::GraspPolicy for PanicsSometimes {
    fn name(&self) -> &'static str {
        "panics_sometimes"
    }

    fn plan(
        &self,
        observation: &graspbed::grasp::policy::Observation,
        gripper: &graspbed::grasp::geometry::GripperGeometry,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Result<Vec<graspbed::grasp::policy::PlannedGrasp>, graspbed::grasp::policy::PolicyError>
    {
        let p = observation.points;
        let mean = p.iter().map(|q| q[2]).sum::<f32>() / p.len() as f32;
        if p[0][2] > mean {
            panic!("a bug in the planner");
        }
        self.0.plan(observation, gripper, rng)
    }
}

#[test]
fn a_trial_that_panics_is_recorded_as_crashed_and_the_run_goes_on() {
    use graspbed::testbed::episode::ScenarioAssets;
    use graspbed::testbed::runner::{Cell, CellKey, Pool, RunPlan, run_cells};
    let scenario =
        graspbed::testbed::scenario::Scenario::load(&repo("scenarios/mug_handle.toml")).unwrap();
    let assets = ScenarioAssets::load(scenario).unwrap();
    let antipodal = graspbed::grasp::policy::policy_by_name("antipodal").unwrap();
    let cell = Cell {
        key: CellKey {
            scenario: "mug_handle".into(),
            policy: "panics_sometimes".into(),
            model: "oracle".into(),
        },
        policy: std::sync::Arc::new(PanicsSometimes(antipodal)),
        model: Pool::default().get("oracle").unwrap(),
    };
    let cells = [cell];
    let plan = RunPlan {
        assets: &assets,
        cells: &cells,
        trials: 8,
        owns: &|_| true,
    };
    let result = run_cells(&plan, &graspbed::progress::Silent)
        .unwrap()
        .remove(0);
    assert_eq!(result.trials.len(), 8, "every trial has its record");
    let crashed = result
        .trials
        .iter()
        .filter(|t| t.score.failure == Some(graspbed::grasp::TaskFailure::Crashed))
        .count();
    let held = result.trials.iter().filter(|t| t.score.held).count();
    assert!(crashed >= 1 && held >= 1, "{crashed} crashed, {held} held");
    for t in &result.trials {
        if t.score.failure == Some(graspbed::grasp::TaskFailure::Crashed) {
            let error = t.error.as_deref().unwrap_or_default();
            assert!(error.contains("a bug in the planner"), "{error}");
        }
    }
    assert_eq!(
        result.summary.failures.get("Crashed").copied(),
        Some(crashed)
    );
}

/// A progress that counts trials and cancels once `after` are done.
struct CancelAfter {
    after: usize,
    done: std::sync::atomic::AtomicUsize,
    started: std::sync::Mutex<Vec<(String, usize)>>,
}

impl graspbed::progress::Progress for CancelAfter {
    fn start(&self, label: &str, total: usize) {
        self.started.lock().unwrap().push((label.into(), total));
    }

    fn advance(&self, n: usize) {
        self.done.fetch_add(n, std::sync::atomic::Ordering::SeqCst);
    }

    fn cancelled(&self) -> bool {
        self.done.load(std::sync::atomic::Ordering::SeqCst) >= self.after
    }
}

#[test]
fn a_cancelled_run_stops_early_and_says_so() {
    use graspbed::testbed::runner::RunError;
    let files = vec![repo("scenarios/mug_handle.toml")];
    let options = RunOptions {
        trials: Some(40),
        ..RunOptions::default()
    };
    let progress = CancelAfter {
        after: 3,
        done: Default::default(),
        started: Default::default(),
    };
    let r = run_scenarios(&files, &options, &progress);
    assert!(matches!(r, Err(RunError::Cancelled(_))), "not cancelled");
    let done = progress.done.load(std::sync::atomic::Ordering::SeqCst);
    // Trials under way when the flag went up finish; no new one starts.
    assert!((3..40).contains(&done), "{done} trials ran");
    assert_eq!(
        progress.started.lock().unwrap().as_slice(),
        &[("mug_handle".to_string(), 40)]
    );
    // A progress that never cancels hears of every trial.
    let all = CancelAfter {
        after: usize::MAX,
        done: Default::default(),
        started: Default::default(),
    };
    let options = RunOptions {
        trials: Some(4),
        ..RunOptions::default()
    };
    run_scenarios(&files, &options, &all).unwrap();
    assert_eq!(all.done.load(std::sync::atomic::Ordering::SeqCst), 4);
}

#[test]
fn a_scenario_built_in_code_runs_with_a_model_written_in_code() {
    use graspbed::prelude::*;
    use std::sync::Arc;
    struct Everywhere;
    impl AffordanceModel for Everywhere {
        fn metadata(&self) -> ModelMetadata {
            ModelMetadata {
                name: "everywhere".into(),
                version: "1".into(),
            }
        }
        fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
            Ok(vec![1.0; input.points.len()])
        }
    }
    let scenario = ScenarioBuilder::new(
        "built_mug",
        "robots/franka_like",
        "Which part of the mug should I hold?",
    )
    .object(ObjectSpec::new("objects/mug_000"))
    .camera(CameraSpec {
        azimuth_deg: 45.0,
        elevation_deg: 35.0,
        ..CameraSpec::default()
    })
    .trials(3)
    .seed(5)
    .build()
    .unwrap();
    let assets = ScenarioAssets::load(scenario).unwrap();
    let cell = Cell::custom(
        &assets.scenario,
        policy_by_name("antipodal").unwrap(),
        Model::Blind(Arc::new(Everywhere)),
    );
    let result = run_cell(&assets, &cell, &Silent).unwrap();
    assert_eq!(result.key.model, "everywhere");
    assert_eq!(result.key.policy, "antipodal");
    assert_eq!(result.trials.len(), 3);
    assert!(
        result.trials.iter().all(|t| t.executed.is_some()),
        "no grasp executed"
    );
    // Deterministic: the same cell gives the same records.
    let again = run_cell(&assets, &cell, &Silent).unwrap();
    let outcomes = |r: &CellResult| -> Vec<_> {
        r.trials
            .iter()
            .map(|t| (t.seed, t.score.held, t.score.task_success))
            .collect()
    };
    assert_eq!(outcomes(&result), outcomes(&again));
}

#[test]
fn an_unlabelled_mesh_may_be_a_distractor_but_not_the_target() {
    use graspbed::prelude::*;
    let base = || {
        ScenarioBuilder::new(
            "mug_and_scan",
            "robots/franka_like",
            "Which part of the mug should I hold?",
        )
        .camera(CameraSpec {
            azimuth_deg: 45.0,
            elevation_deg: 35.0,
            ..CameraSpec::default()
        })
        .trials(2)
    };
    let scan = repo("tests/fixtures/meshes/box_5cm.obj");
    let scenario = base()
        .object(ObjectSpec::new("objects/mug_000").target())
        .object(
            ObjectSpec::new(scan.to_str().unwrap())
                .x(graspbed::testbed::scenario::Sampled::Fixed(0.15)),
        )
        .build()
        .unwrap();
    let assets = ScenarioAssets::load(scenario).unwrap();
    assert!(assets.objects[1].labels.is_none());
    let cell = Cell::custom(
        &assets.scenario,
        policy_by_name("affordance").unwrap(),
        Model::from_spec("oracle").unwrap(),
    );
    let result = run_cell(&assets, &cell, &Silent).unwrap();
    assert_eq!(result.trials.len(), 2);
    assert!(
        result
            .trials
            .iter()
            .all(|t| t.error.is_none() || t.executed.is_none())
    );
    // As the target, the same mesh has nothing to score contacts against.
    let scenario = base()
        .object(ObjectSpec::new(scan.to_str().unwrap()))
        .build()
        .unwrap();
    let e = ScenarioAssets::load(scenario).err().unwrap().to_string();
    assert!(e.contains("no affordance labels"), "{e}");
}
