//! `graspbed gen --format laso|openad` and `gen-merge --format`: each layout loaded the way
//! that project's loader loads it (tests/python/check_formats.py mirrors LASO's `AffordQ` and
//! OpenAD's `AffordNetDataset`), read back by graspbed's own unpickler, and bit-identical
//! whether the samples were rendered in one run or in shards.

mod common;

use std::path::Path;
use std::process::Command;

use common::{files, graspbed, temp_dir};
use graspbed::sensor::io::unpickle::unpickle;

const OBJECTS: [&str; 3] = ["objects/mug_000", "objects/knife_000", "objects/bowl_001"];
const POINTS: usize = 256;

fn run(args: &[&str]) {
    let o = graspbed(args, 2);
    assert!(
        o.status.success(),
        "graspbed {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `gen` of the three objects into `out`, with `extra` flags (`--format`, `--shard`).
fn generate(out: &Path, extra: &[&str]) {
    let out_s = out.to_string_lossy().into_owned();
    let points = POINTS.to_string();
    let mut args = vec!["gen", "--objects"];
    args.extend(OBJECTS);
    args.extend([
        "--out", &out_s, "--views", "2", "--poses", "1", "--points", &points, "--noise", "kinect",
        "--seed", "5", "--split", "unseen", "--width", "160", "--height", "120",
    ]);
    args.extend(extra);
    run(&args);
}

/// Runs check_formats.py on `dir` as `kind`'s loader.
fn python_check(kind: &str, dir: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_formats.py");
    let output = Command::new("python3")
        .arg(&script)
        .args([kind, &dir.to_string_lossy(), &POINTS.to_string()])
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): this test needs numpy"));
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.code() != Some(3),
        "numpy is not importable by python3 (scripts/test.sh sets up target/test-venv)"
    );
    assert!(
        output.status.success(),
        "{kind}'s loader failed on {}:\n{stdout}\n{stderr}",
        dir.display()
    );
    eprint!("{stdout}");
}

#[test]
fn laso_and_openad_layouts_load_as_their_loaders_do_and_shard_identically() {
    // Unsharded: rendered and laid out for LASO, then the same folder re-merged for OpenAD
    // (a rerun renders nothing: every sample is there).
    let whole = temp_dir("formats-whole");
    generate(&whole, &["--format", "laso"]);
    for name in [
        "anno_test.pkl",
        "objects_test.pkl",
        "Affordance-Question.csv",
    ] {
        assert!(whole.join(name).is_file(), "{name}");
    }
    assert!(
        !whole.join("partial_test_data.pkl").exists(),
        "laso writes only LASO's files"
    );
    python_check("laso", &whole);
    generate(&whole, &["--format", "openad"]);
    python_check("openad", &whole);

    // Two shards, merged per format, are the same files bit for bit.
    let s0 = temp_dir("formats-s0");
    let s1 = temp_dir("formats-s1");
    generate(&s0, &["--shard", "0/2"]);
    generate(&s1, &["--shard", "1/2"]);
    let merged = temp_dir("formats-merged");
    for format in ["laso", "openad"] {
        run(&[
            "gen-merge",
            &s0.to_string_lossy(),
            &s1.to_string_lossy(),
            "--out",
            &merged.to_string_lossy(),
            "--format",
            format,
            "--seed",
            "5",
        ]);
    }
    let (a, b) = (files(&whole), files(&merged));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (name, bytes) in &a {
        assert!(
            bytes == &b[name],
            "{name} differs between sharded and unsharded runs"
        );
    }

    // graspbed's own unpickler reads them back: LASO's records and OpenAD's integer labels.
    let bytes = std::fs::read(whole.join("anno_test.pkl")).unwrap();
    let anno = unpickle(&bytes).unwrap();
    let items = anno.root().items().unwrap();
    assert!(!items.is_empty());
    let mug_grasp = items
        .iter()
        .find(|r| {
            r.get("shape_id").and_then(|s| s.as_str()) == Some("mug_000")
                && r.get("affordance").and_then(|s| s.as_str()) == Some("grasp")
        })
        .expect("mug_000 has a grasp annotation in test (unseen split)");
    assert_eq!(mug_grasp.get("class").and_then(|s| s.as_str()), Some("mug"));
    let mask = mug_grasp.get("mask").unwrap().to_f32_array().unwrap();
    assert_eq!(mask.shape, vec![POINTS]);
    assert!(mask.values.iter().any(|&v| v > 0.0));
    let bytes = std::fs::read(whole.join("objects_test.pkl")).unwrap();
    let objects = unpickle(&bytes).unwrap();
    let entries = objects.root().entries().unwrap();
    let (key, points) = &entries[0];
    assert!(key.as_str().is_some());
    assert_eq!(points.to_f32_array().unwrap().shape, vec![POINTS, 3]);

    let bytes = std::fs::read(whole.join("partial_view_test_data.pkl")).unwrap();
    let partial = unpickle(&bytes).unwrap();
    let records = partial.root().items().unwrap();
    let views = records[0].get("partial").unwrap().entries().unwrap();
    assert_eq!(views.len(), 2, "two views of one pose");
    let label = views[0].1.get("label").unwrap().to_f32_array().unwrap();
    assert_eq!(label.shape, vec![POINTS]);
    assert!(
        label
            .values
            .iter()
            .all(|&c| (0.0..=18.0).contains(&c) && c.fract() == 0.0)
    );
}

#[test]
fn an_unknown_format_is_refused_with_the_known_ones() {
    let out = temp_dir("formats-bad");
    for verb in [
        vec!["gen", "--objects", "objects/mug_000"],
        vec!["gen-merge", "unused"],
    ] {
        let out_s = out.to_string_lossy().into_owned();
        let mut args = verb.clone();
        args.extend(["--out", &out_s, "--format", "pavlm"]);
        let o = graspbed(&args, 1);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("`pavlm` is not a dataset format (affordancenet, laso, openad)"),
            "{verb:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(
        std::fs::read_dir(&*out).unwrap().next().is_none(),
        "nothing written"
    );
}
