//! Outside grasp planners, against the real reference planner in examples/ started as a
//! subprocess and as an HTTP server: its grasps run in physics; one grasp written in each
//! convention (and frame, and pose form) gives the same trial; a planner that crashes, hangs,
//! answers NaN, a skewed rotation, a width the hand cannot open to or a convention graspbed
//! does not know fails that trial as `PlannerError` with the reason, and the next request
//! succeeds.

mod common;

use std::time::Duration;

use graspbed::grasp::policy::{ExternalPolicy, HttpPolicy, Observation, PolicyError, RemotePolicy};
use graspbed::grasp::{GraspPolicy, GripperGeometry, TaskFailure};
use graspbed::rpc::{Channel, HttpOptions};
use graspbed::testbed::episode::{ScenarioAssets, TrialRecord};
use graspbed::testbed::scenario::Scenario;
use rand::SeedableRng;
use rapier3d::math::Vector;

use common::repo;

const PLANNER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reference_policy.py");

fn spec(flags: &str) -> String {
    format!("external:python3 {PLANNER} {flags}")
}

fn planner(flags: &[&str], timeout: Duration) -> ExternalPolicy {
    let mut argv = vec!["python3".to_string(), PLANNER.to_string()];
    argv.extend(flags.iter().map(|s| s.to_string()));
    RemotePolicy::start(argv, timeout).expect("the reference planner starts")
}

/// A 4 cm box standing on the table: a top-down pinch fits it.
fn box_cloud() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    let h = 0.02f32;
    for i in 0..10 {
        for j in 0..10 {
            let (u, v) = (-h + 2.0 * h * i as f32 / 9.0, -h + 2.0 * h * j as f32 / 9.0);
            points.push([u, v, 2.0 * h]);
            normals.push([0.0, 0.0, 1.0]);
            points.push([h, u, h + v]);
            normals.push([1.0, 0.0, 0.0]);
        }
    }
    (points, normals)
}

fn ask(policy: &dyn GraspPolicy) -> Result<Vec<graspbed::grasp::PlannedGrasp>, PolicyError> {
    let gripper = GripperGeometry::of(&common::gripper("franka_like"), 0.1);
    let (points, normals) = box_cloud();
    let observation = Observation {
        opening_range: [0.0, gripper.max_opening],
        instruction: "Pick it up",
        ..Observation::of_cloud(&points, &normals)
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    policy.propose(&observation, &gripper, &mut rng)
}

fn planner_error(r: Result<Vec<graspbed::grasp::PlannedGrasp>, PolicyError>, says: &str) {
    match r {
        Err(PolicyError::Planner(m)) => assert!(m.contains(says), "`{m}` lacks `{says}`"),
        other => panic!("expected a planner error with `{says}`, got {other:?}"),
    }
}

#[test]
fn the_reference_planner_plans_a_box_and_misbehaviour_is_a_planner_error() {
    let good = planner(&[], Duration::from_secs(20));
    assert_eq!(good.name(), "reference_policy");
    let grasps = ask(&good).unwrap();
    assert!(!grasps.is_empty());
    let best = &grasps[0];
    // Top down, closing across the box, inside the opening.
    let approach = best.grasp.tcp.rotation * Vector::Z;
    assert!(approach.z < -0.99, "{approach:?}");
    assert!(best.grasp.width.unwrap() <= 0.081);
    assert!(
        grasps
            .windows(2)
            .all(|w| w[0].rank_score >= w[1].rank_score)
    );

    let t = Duration::from_secs(20);
    planner_error(ask(&planner(&["--skew"], t)), "not orthonormal");
    planner_error(
        ask(&planner(&["--too-wide"], t)),
        "outside the gripper's opening",
    );
    planner_error(ask(&planner(&["--nan"], t)), "bad JSON");
    planner_error(
        ask(&planner(&["--unknown-convention"], t)),
        "unknown grasp convention `dexnet`",
    );
    planner_error(ask(&planner(&["--refuse"], t)), "refusing to plan");
    assert_eq!(ask(&planner(&["--empty"], t)), Ok(Vec::new()));

    // A crash fails its request; the next one starts a fresh planner.
    let crash = planner(&["--crash-after", "1"], t);
    assert!(ask(&crash).is_ok());
    planner_error(ask(&crash), "closed its output");
    assert!(ask(&crash).is_ok());
    // A hang is a timeout, then a fresh planner.
    let hang = planner(&["--hang-on", "2"], Duration::from_secs(2));
    assert!(ask(&hang).is_ok());
    planner_error(ask(&hang), "within 2.0 s");
    assert!(ask(&hang).is_ok());
    // A program that does not exist, or a SPEC that is no policy, is a clear error.
    assert!(RemotePolicy::start(vec!["/no/such/planner".into()], t).is_err());
    let e = graspbed::grasp::policy::policy_from_spec("extrenal:python3 p.py", t)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unknown policy") && e.contains("external:"),
        "{e}"
    );
}

fn knife(trials: usize) -> ScenarioAssets {
    let mut s = Scenario::load(&repo("scenarios/knife_handle.toml")).unwrap();
    s.trials = trials;
    ScenarioAssets::load(s).unwrap()
}

fn records(assets: &ScenarioAssets, policy: &str, trials: usize) -> Vec<TrialRecord> {
    common::cell_trials(assets, policy, "oracle", trials)
}

#[test]
fn one_grasp_written_in_each_convention_gives_the_same_trial() {
    let assets = knife(2);
    let reference = records(&assets, &spec(""), 2);
    assert!(
        reference.iter().any(|r| r.score.held),
        "the reference planner holds the knife at least once: {reference:?}"
    );
    for flags in [
        "--quat",
        "--convention graspnet",
        "--convention contact_graspnet",
        "--frame cam0",
        "--convention graspnet --frame cam1",
        "--convention contact_graspnet --frame cam0",
        "--binary --depth",
    ] {
        let other = records(&assets, &spec(flags), 2);
        for (a, b) in reference.iter().zip(&other) {
            let (ga, gb) = (
                &a.executed.as_ref().unwrap().planned.grasp,
                &b.executed.as_ref().unwrap().planned.grasp,
            );
            let moved = (ga.tcp.translation - gb.tcp.translation).length();
            // The largest move of the TCP's axes (acos near 1 is too ill-conditioned in f32
            // to compare nearly equal rotations by their angle).
            let turned = [Vector::X, Vector::Y, Vector::Z]
                .map(|v| (ga.tcp.rotation * v - gb.tcp.rotation * v).length())
                .into_iter()
                .fold(0.0f32, f32::max);
            assert!(
                moved < 1e-4 && turned < 1e-3,
                "{flags}: {moved} m, {turned} rad"
            );
            assert!(
                (ga.width.unwrap() - gb.width.unwrap()).abs() < 1e-5,
                "{flags}"
            );
            assert_eq!(a.score.held, b.score.held, "{flags}: trial {}", a.trial);
            assert_eq!(a.score.task_success, b.score.task_success, "{flags}");
        }
    }
}

#[test]
fn a_bad_planner_fails_its_trials_as_planner_errors_and_the_run_goes_on() {
    let assets = knife(3);
    for flag in ["--skew", "--too-wide", "--unknown-convention"] {
        let recs = records(&assets, &spec(flag), 3);
        assert_eq!(recs.len(), 3);
        for r in &recs {
            assert_eq!(r.score.failure, Some(TaskFailure::PlannerError), "{flag}");
            assert!(r.error.as_deref().is_some_and(|e| !e.is_empty()), "{flag}");
        }
    }
    let empty = records(&assets, &spec("--empty"), 1);
    assert_eq!(empty[0].score.failure, Some(TaskFailure::NoGraspFound));
}

#[test]
fn scenario_files_and_the_command_line_take_planner_specs() {
    let dir = common::temp_dir("policy_spec");
    let text = std::fs::read_to_string(repo("scenarios/knife_handle.toml")).unwrap();
    let with = |policy: &str| {
        let mut out = String::new();
        for line in text.lines() {
            if line.starts_with("policy") {
                continue;
            }
            out.push_str(line);
            out.push('\n');
            if line.starts_with("name") {
                out.push_str(&format!("policy = {policy:?}\n"));
            }
        }
        out
    };
    let good = dir.join("planner.toml");
    std::fs::write(&good, with(&spec(""))).unwrap();
    let s = Scenario::load(&good).unwrap();
    assert!(s.policy.value.starts_with("external:"));
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, with("extrenal:python3 p.py")).unwrap();
    let e = Scenario::load(&typo).unwrap_err().to_string();
    assert!(e.contains("typo.toml:2") && e.contains("extrenal"), "{e}");

    // compare --policy takes SPECs whole (commas and all) besides --policies.
    let out = dir.join("cmp");
    let o = common::graspbed(
        &[
            "compare",
            good.to_str().unwrap(),
            "--policies",
            "antipodal",
            "--policy",
            &spec("--frame cam0"),
            "--trials",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert!(
        csv.contains("antipodal") && csv.contains("reference_policy.py --frame cam0"),
        "{csv}"
    );
}

#[test]
fn the_reference_planner_answers_over_http_as_over_stdio() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    struct Server(std::process::Child);
    impl Drop for Server {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let _server = Server(
        std::process::Command::new("python3")
            .args([PLANNER, "--http", &port.to_string()])
            .spawn()
            .unwrap(),
    );
    let url = format!("http://127.0.0.1:{port}/plan");
    let options = HttpOptions {
        timeout: Duration::from_secs(10),
        retries: 8,
        token: None,
        ca_file: None,
    };
    let http: HttpPolicy = RemotePolicy::connect(&url, &options).expect("the server comes up");
    let stdio = planner(&[], Duration::from_secs(20));
    assert_eq!(ask(&http).unwrap(), ask(&stdio).unwrap());
    let handshake: serde_json::Value = serde_json::from_str(
        graspbed::rpc::Http::connect(&url, &options)
            .unwrap()
            .handshake(),
    )
    .unwrap();
    assert_eq!(handshake["protocol"], 1);
}

#[test]
fn a_batch_planner_gets_concurrent_trials_together_and_answers_as_alone() {
    let dir = common::temp_dir("policy_batch");
    let log = dir.join("batches.txt");
    let log_arg = log.to_str().unwrap().to_string();
    let batched = planner(
        &["--batch", "--batch-log", &log_arg],
        Duration::from_secs(20),
    )
    .batching(8, Duration::from_millis(500));
    assert!(batched.info().batch);
    let alone = ask(&planner(&[], Duration::from_secs(20))).unwrap();
    // Four trials planning at once: one request carries several of them.
    let answers: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(|| ask(&batched))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for a in answers {
        assert_eq!(a.unwrap(), alone);
    }
    let sizes: Vec<usize> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(sizes.iter().sum::<usize>(), 4, "{sizes:?}");
    assert!(sizes.iter().any(|&n| n > 1), "no batch gathered: {sizes:?}");
    // In the loop, on two threads, the records are those of the planner asked one by one.
    let assets = knife(4);
    let strip = |r: &TrialRecord| {
        let mut v = serde_json::to_value(r).unwrap();
        v.as_object_mut().unwrap().remove("timings");
        v
    };
    let one: Vec<_> = records(&assets, &spec(""), 4).iter().map(strip).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let many: Vec<_> = pool.install(|| {
        records(&assets, &spec("--batch"), 4)
            .iter()
            .map(strip)
            .collect()
    });
    assert_eq!(one, many);
}
