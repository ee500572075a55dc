//! The command line as a user runs it: real processes, real files, exit codes.

mod common;

use std::process::Command;

use common::temp_dir;

fn graspbed(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the graspbed binary runs")
}

#[test]
fn trial_json_reports_success_lift_and_contacts() {
    let out = graspbed(&[
        "trial",
        "--gripper",
        "robots/franka_like",
        "--object",
        "tests/fixtures/meshes/cylinder_r25_h80.ply",
        "--xyz",
        "0,0,0.04",
        "--rpy",
        "3.14159265,0,0",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["success"], true, "{v}");
    assert!(v["cause"].is_null());
    assert!(v["lift_m"].as_f64().unwrap() > 0.09);
    assert!(!v["contacts"].as_array().unwrap().is_empty());
}

#[test]
fn a_failed_trial_still_exits_zero_with_its_cause() {
    let out = graspbed(&[
        "trial",
        "--gripper",
        "robots/parallel_jaw",
        "--object",
        "tests/fixtures/meshes/box_5cm.obj",
        "--xyz",
        "0.2,0,0.025",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["success"], false);
    assert_eq!(v["cause"], "NoContact");
}

#[test]
fn bad_input_exits_non_zero_with_a_message() {
    let out = graspbed(&[
        "trial",
        "--gripper",
        "tests/fixtures/bad/no_toml",
        "--object",
        "tests/fixtures/meshes/box_5cm.obj",
        "--xyz",
        "0,0,0.02",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("gripper.toml"), "{err}");
    let out = graspbed(&[
        "trial",
        "--gripper",
        "robots/franka_like",
        "--object",
        "tests/fixtures/meshes/box_5cm.obj",
        "--xyz",
        "0,zero,0.02",
    ]);
    assert!(!out.status.success());
}

#[test]
fn check_describes_grippers_and_meshes() {
    let out = graspbed(&["check", "robots/linkage_2f"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("mimic of finger_joint"), "{text}");
    assert!(text.contains("opening"));
    let out = graspbed(&["check", "tests/fixtures/meshes/open_box.obj", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mesh"]["watertight"], false);
    let out = graspbed(&["check", "tests/fixtures/bad/zero_mass.urdf"]);
    assert!(out.status.success(), "a bare URDF is parsed and summarised");
    let out = graspbed(&["check", "tests/fixtures/bad/mimic_unknown.urdf"]);
    assert!(
        !out.status.success(),
        "a bare URDF with a dangling mimic is refused"
    );
}

#[test]
fn the_demo_runs_the_loop_and_writes_its_comparison() {
    let dir = temp_dir("demo");
    let out = graspbed(&[
        "demo",
        "--trials",
        "6",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["comparison"]["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        4,
        "affordance and antipodal x oracle and geometric"
    );
    let oracle = rows
        .iter()
        .find(|r| r["policy"] == "affordance" && r["model"] == "oracle")
        .unwrap();
    assert_eq!(oracle["trials"], 6);
    assert!(
        oracle["affordance_hit_rate"].as_f64().unwrap() >= 0.5,
        "{oracle}"
    );
    for f in ["compare.csv", "compare.json", "compare.md"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // The charts and the best and worst trials' pictures are real PNGs.
    let pictures: Vec<String> = v["pictures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert!(!pictures.is_empty(), "{v}");
    for f in pictures
        .iter()
        .map(String::as_str)
        .chain(["task_success.png", "success.png"])
    {
        let img = image::open(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(img.width() >= 320 && img.height() >= 240, "{f}");
    }
}
