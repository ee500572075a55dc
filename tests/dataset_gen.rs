//! `graspbed render`, `gen` and `gen-merge` as a user runs them: real objects, real files,
//! Python reading the pickles, determinism across threads and shards, resume.

mod common;

use std::path::Path;
use std::process::Command;

use common::{files, graspbed, temp_dir};

const OBJECTS: [&str; 4] = [
    "objects/mug_000",
    "objects/knife_000",
    "objects/bowl_001",
    "objects/bottle_002",
];

fn generate(out: &Path, threads: usize, extra: &[&str]) {
    let out_s = out.to_string_lossy().into_owned();
    let mut args = vec!["gen", "--objects"];
    args.extend(OBJECTS);
    args.extend([
        "--out", &out_s, "--views", "3", "--poses", "2", "--points", "256", "--noise", "kinect",
        "--seed", "5", "--split", "unseen",
    ]);
    args.extend(extra);
    let o = graspbed(&args, threads);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn datasets_are_identical_for_any_thread_count_and_sharding_and_resume() {
    let one = temp_dir("gen-one");
    generate(&one, 1, &[]);
    let two = temp_dir("gen-two");
    generate(&two, 2, &[]);
    let a = files(&one);
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        files(&two).keys().collect::<Vec<_>>()
    );
    assert!(a == files(&two), "1 and 2 threads give the same bytes");
    for part in ["train", "val", "test"] {
        assert!(
            a.contains_key(&format!("full_shape_{part}_data.pkl"))
                && a.contains_key(&format!("partial_{part}_data.pkl"))
        );
    }
    // The unseen split puts the mug and the knife in test.
    assert!(
        a.keys()
            .any(|k| k.starts_with("samples/test/mug_000/view_"))
    );
    assert!(a.keys().any(|k| k.starts_with("samples/test/knife_000/")));
    assert!(!a.keys().any(|k| k.starts_with("samples/test/bowl_001/")));

    // Two shards, merged, give the same dataset.
    let (s0, s1) = (temp_dir("gen-s0"), temp_dir("gen-s1"));
    generate(&s0, 2, &["--shard", "0/2"]);
    generate(&s1, 2, &["--shard", "1/2"]);
    let merged = temp_dir("gen-merged");
    let o = graspbed(
        &[
            "gen-merge",
            &s0.to_string_lossy(),
            &s1.to_string_lossy(),
            "--out",
            &merged.to_string_lossy(),
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = files(&merged);
    for (k, v) in &a {
        assert_eq!(m.get(k), Some(v), "{k} differs after a sharded run");
    }

    // Resume: remove half the samples and a pickle, rerun: the same bytes come back.
    let victims: Vec<String> = a
        .keys()
        .filter(|k| k.ends_with(".npz"))
        .step_by(2)
        .cloned()
        .collect();
    for v in &victims {
        std::fs::remove_file(one.join(v)).unwrap();
    }
    std::fs::remove_file(one.join("partial_train_data.pkl")).unwrap();
    let o = graspbed(
        &[
            "gen",
            "--objects",
            OBJECTS[0],
            OBJECTS[1],
            OBJECTS[2],
            OBJECTS[3],
            "--out",
            &one.to_string_lossy(),
            "--views",
            "3",
            "--poses",
            "2",
            "--points",
            "256",
            "--noise",
            "kinect",
            "--seed",
            "5",
            "--split",
            "unseen",
        ],
        2,
    );
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&format!("{} samples written", victims.len())),
        "{text}"
    );
    assert!(files(&one) == a, "a resumed run completes the same dataset");

    // The pickles load in Python with the benchmark's keys, dtypes and shapes.
    let script = r#"
import pickle, sys, numpy as np
d = sys.argv[1]
n_full = n_views = 0
for part in ("train", "val", "test"):
    for kind in ("full_shape", "partial"):
        with open(f"{d}/{kind}_{part}_data.pkl", "rb") as f:
            records = pickle.load(f)
        for r in records:
            assert set(r) == {"shape_id", "semantic class", "affordance", kind}, r.keys()
            assert len(r["affordance"]) == 18 and "displaY" in r["affordance"]
            clouds = [r[kind]] if kind == "full_shape" else list(r[kind].values())
            for c in clouds:
                assert c["coordinate"].dtype == np.float32 and c["coordinate"].shape == (256, 3)
                assert np.abs(np.linalg.norm(c["coordinate"], axis=1).max() - 1) < 1e-4
                assert set(c["label"]) == set(r["affordance"])
                for v in c["label"].values():
                    assert v.dtype == np.float32 and v.shape == (256, 1) and v.min() >= 0 and v.max() <= 1
            if kind == "full_shape":
                n_full += 1
            else:
                n_views += len(clouds)
assert n_full == 4 and n_views == 4 * 2 * 3, (n_full, n_views)
mug = [r for r in pickle.load(open(f"{d}/full_shape_test_data.pkl", "rb")) if r["shape_id"] == "mug_000"][0]
assert mug["semantic class"] == "Mug"
assert mug["full_shape"]["label"]["grasp"].max() == 1.0
print("ok")
"#;
    let py = Command::new("python3")
        .args(["-c", script, &one.to_string_lossy()])
        .output()
        .expect("python3 runs");
    assert!(
        py.status.success(),
        "{}{}",
        String::from_utf8_lossy(&py.stdout),
        String::from_utf8_lossy(&py.stderr)
    );
    // The oracle reads the ground truth: a perfect mAP, even on kinect-noised views.
    let report = one.join("eval.json");
    let o = graspbed(
        &[
            "eval-affordance",
            "--model",
            "oracle",
            "--data",
            &one.to_string_lossy(),
            "--split",
            "test",
            "--out",
            &report.to_string_lossy(),
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("full shape"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["full"]["mAP"], 1.0);
    assert_eq!(v["partial"]["mAP"], 1.0);
    assert_eq!(v["errors"], 0);
    let o = graspbed(
        &[
            "eval-affordance",
            "--model",
            "geometric",
            "--data",
            &one.to_string_lossy(),
            "--out",
            &report.to_string_lossy(),
        ],
        2,
    );
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let map = v["partial"]["mAP"].as_f64().unwrap();
    assert!(map > 0.0 && map < 1.0, "{map}");
}

#[test]
fn render_writes_every_format_and_refuses_bad_arguments() {
    let dir = temp_dir("gen-render");
    for name in ["v.ply", "v.npz", "v.png", "v.depth.png"] {
        let out = dir.join(name);
        let o = graspbed(
            &[
                "render",
                "--object",
                "objects/mug_001",
                "--width",
                "160",
                "--height",
                "120",
                "--points",
                "512",
                "--out",
                &out.to_string_lossy(),
            ],
            2,
        );
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(std::fs::metadata(&out).unwrap().len() > 100);
    }
    let bad = |args: &[&str], expect: &str| {
        let o = graspbed(args, 1);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "`{err}` should mention `{expect}`");
    };
    let out = dir.join("x.png").to_string_lossy().into_owned();
    bad(
        &[
            "render",
            "--object",
            "objects/mug_001",
            "--width",
            "0",
            "--out",
            &out,
        ],
        "at least 1x1",
    );
    // The bottles are solid: an eye in the middle of one is inside it.
    bad(
        &[
            "render",
            "--object",
            "objects/bottle_002",
            "--eye",
            "0,0,0.05",
            "--target",
            "1,0,0",
            "--out",
            &out,
        ],
        "inside object",
    );
    bad(
        &[
            "render",
            "--object",
            "objects/mug_001",
            "--out",
            &dir.join("x.txt").to_string_lossy(),
        ],
        "unknown output format",
    );
    bad(
        &[
            "gen",
            "--objects",
            &dir.to_string_lossy(),
            "--out",
            &dir.join("ds").to_string_lossy(),
        ],
        "no object folders",
    );
}

/// Panics in the second pose of the knife: the job a crash in physics or rendering would be.
fn crash_one_pose(shape_id: &str, pose: usize) {
    if shape_id == "knife_000" && pose == 1 {
        panic!("injected crash in {shape_id} pose {pose}");
    }
}

#[test]
fn a_crashing_job_is_reported_and_the_rest_of_the_dataset_is_written() {
    use graspbed::data::dataset::{GenOptions, Split, generate};
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let options = |out: &Path, hook: Option<fn(&str, usize)>| GenOptions {
        objects: OBJECTS[..2].iter().map(|o| repo.join(o)).collect(),
        out: out.to_path_buf(),
        views: 2,
        poses: 2,
        points: 256,
        seed: 5,
        split: Split::Unseen,
        on_pose_job: hook,
        ..GenOptions::default()
    };
    let crashed = temp_dir("gen-crash");
    let report = generate(
        &options(&crashed, Some(crash_one_pose)),
        &graspbed::progress::Silent,
    )
    .unwrap();
    assert_eq!(report.failed.len(), 1, "{:?}", report.failed);
    let f = &report.failed[0];
    assert_eq!(
        (f.shape_id.as_str(), f.job.as_str()),
        ("knife_000", "pose 1")
    );
    assert_eq!(f.missing, 2);
    assert!(f.message.contains("injected crash"), "{}", f.message);
    // 2 instances x (full shape + 2 poses x 2 views) = 10 samples, less the crashed pose's 2.
    assert_eq!(report.written + report.dropped_views, 8);
    let written = files(&crashed);
    assert!(
        written.contains_key("partial_test_data.pkl"),
        "merged anyway"
    );
    assert!(!written.keys().any(|k| k.contains("knife_000/view_1_")));
    assert!(written.keys().any(|k| k.contains("knife_000/view_0_")));

    // Rerun without the crash: only the missing samples are rendered, and the folder is
    // byte-identical to a run that never crashed.
    let again = generate(&options(&crashed, None), &graspbed::progress::Silent).unwrap();
    assert!(again.failed.is_empty());
    assert_eq!(again.written + again.dropped_views, 2);
    let clean = temp_dir("gen-clean");
    generate(&options(&clean, None), &graspbed::progress::Silent).unwrap();
    assert!(files(&crashed) == files(&clean));
}
