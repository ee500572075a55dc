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

/// The binary copied out of the build tree and run from an empty folder, with its own cache:
/// every asset it uses comes from the copy embedded in it.
fn installed(dir: &std::path::Path) -> impl Fn(&std::path::Path, &[&str]) -> std::process::Output {
    let bin = dir.join("bin").join("graspbed");
    std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_graspbed"), &bin).unwrap();
    let cache = dir.join("cache");
    move |cwd: &std::path::Path, args: &[&str]| {
        Command::new(&bin)
            .args(args)
            .current_dir(cwd)
            .env("GRASPBED_CACHE_DIR", &cache)
            .env_remove("GRASPBED_HOME")
            .env_remove("GRASPBED_LEARNED_WEIGHTS")
            .output()
            .expect("the copied binary runs")
    }
}

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_copied_binary_runs_the_shipped_scenarios_from_an_empty_folder() {
    let dir = temp_dir("installed");
    let run = installed(&dir);
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let list = ok(&run(&empty, &["assets", "list"]));
    for name in [
        "robots/franka_like",
        "objects/mug_000",
        "scenarios/mug_handle.toml",
    ] {
        assert!(list.contains(name), "{list}");
    }
    let text = ok(&run(
        &empty,
        &[
            "run",
            "scenarios/mug_handle.toml",
            "--trials",
            "2",
            "--model",
            "learned",
            "--no-pictures",
        ],
    ));
    assert!(
        text.contains("mug_handle") && text.contains("learned"),
        "{text}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(empty.join("graspbed-report/report.json")).unwrap())
            .unwrap();
    let cell = &report["scenarios"][0]["cells"][0];
    assert_eq!(cell["summary"]["trials"], 2, "{cell}");
    assert_eq!(cell["model_metadata"]["name"], "learned", "{cell}");
    // The embedded copy was unpacked into the cache, not read from the source tree.
    let gripper = report["scenarios"][0]["gripper"].as_str().unwrap();
    assert!(
        gripper.starts_with(dir.join("cache").to_str().unwrap()),
        "{gripper}"
    );
    // An unknown name lists the places it tried, the embedded copy last.
    let out = run(&empty, &["check", "robots/no_such_hand"]);
    assert!(!out.status.success());
    // A local folder of the same name wins over the embedded copy.
    let exported = ok(&run(
        &empty,
        &["assets", "export", "mine", "robots/parallel_jaw"],
    ));
    assert!(exported.contains("wrote"), "{exported}");
    assert!(
        empty
            .join("mine/robots/parallel_jaw/gripper.toml")
            .is_file()
    );
    let check = ok(&run(
        &empty,
        &["--assets", "mine", "check", "robots/parallel_jaw"],
    ));
    assert!(check.contains("parallel"), "{check}");
}

#[test]
fn init_writes_a_starter_project_that_runs() {
    let dir = temp_dir("init");
    let run = installed(&dir);
    let said = ok(&run(&dir, &["init", "proj"]));
    assert!(said.contains("my_first_scenario.toml"), "{said}");
    let proj = dir.join("proj");
    for f in [
        "robots/franka_like/gripper.toml",
        "objects/mug_000/object.toml",
        "scenarios/my_first_scenario.toml",
        "README.md",
    ] {
        assert!(proj.join(f).is_file(), "{f} missing");
    }
    assert_eq!(
        std::fs::read_to_string(proj.join("README.md"))
            .unwrap()
            .lines()
            .count(),
        3
    );
    let text = ok(&run(
        &proj,
        &[
            "run",
            "scenarios/my_first_scenario.toml",
            "--trials",
            "3",
            "--no-pictures",
        ],
    ));
    assert!(text.contains("my_first_scenario"), "{text}");
    // The project's own files are used, not the embedded ones.
    let report = std::fs::read_to_string(proj.join("graspbed-report/report.json")).unwrap();
    assert!(
        report.contains("\"gripper\": \"robots/franka_like\""),
        "{report}"
    );
    // A second init into the same folder refuses to overwrite it.
    let again = run(&dir, &["init", "proj"]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("not empty"));
}

#[test]
fn an_object_without_labels_or_class_renders_to_npz() {
    let dir = temp_dir("unlabelled-npz");
    let out = dir.join("scan.npz");
    let text = ok(&graspbed(&[
        "render",
        "--object",
        "tests/fixtures/meshes/box_5cm.obj",
        "--points",
        "256",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(text.contains("256 points"), "{text}");
    let check = "import numpy, sys\n\
        z = numpy.load(sys.argv[1])\n\
        assert 'labels' not in z.files, z.files\n\
        assert int(z['has_labels']) == 0\n\
        assert str(z['category']) == 'unknown', str(z['category'])\n\
        assert z['points'].shape == (256, 3) and z['points'].dtype == numpy.float32\n\
        assert z['normals'].shape == (256, 3)\n\
        print('ok')\n";
    let py = Command::new("python3")
        .args(["-c", check, out.to_str().unwrap()])
        .output()
        .expect("python3 runs");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    // A labelled object's sample says so.
    let labelled = dir.join("mug.npz");
    ok(&graspbed(&[
        "render",
        "--object",
        "objects/mug_000",
        "--points",
        "128",
        "--out",
        labelled.to_str().unwrap(),
    ]));
    let py = Command::new("python3")
        .args([
            "-c",
            "import numpy, sys; z = numpy.load(sys.argv[1]); assert int(z['has_labels']) == 1 and z['labels'].shape == (128, 18) and str(z['category']) == 'Mug', (z.files, str(z['category']))",
            labelled.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
}
