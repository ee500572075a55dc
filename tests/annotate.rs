//! `graspbed annotate`: labels for a mesh that has none, from a labelled cloud of the same
//! shape, from simple volumes, or from a model.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{repo, temp_dir};
use graspbed::asset::ply::{PlyMesh, write_binary_ply};
use graspbed::asset::{Affordance, ObjectAsset};

fn graspbed(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the graspbed binary runs");
    assert!(
        out.status.success(),
        "graspbed {args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The shipped object's mesh without its labels, vertex for vertex.
fn bare_mesh(object: &ObjectAsset, path: &std::path::Path) {
    write_binary_ply(
        path,
        &PlyMesh {
            vertices: object.mesh.vertices.iter().map(|v| v.to_array()).collect(),
            triangles: object.mesh.triangles.clone(),
            vertex_properties: vec![],
        },
    )
    .unwrap();
}

/// The fraction of vertices whose binarised labels (score >= 0.5, every label of the
/// original) are the same in both.
fn agreement(a: &ObjectAsset, b: &ObjectAsset) -> f64 {
    let (la, lb) = (a.labels.as_ref().unwrap(), b.labels.as_ref().unwrap());
    assert_eq!(la.scores.len(), lb.scores.len());
    let same = la
        .scores
        .iter()
        .zip(&lb.scores)
        .filter(|(x, y)| {
            la.present
                .iter()
                .all(|l| (x[l.channel()] >= 0.5) == (y[l.channel()] >= 0.5))
        })
        .count();
    same as f64 / la.scores.len() as f64
}

/// `gen` writes a full-shape sample of the shipped object `name` into `dir/data`; returns
/// the sample's path.
fn gen_full_shape(name: &str, dir: &Path) -> PathBuf {
    let data = dir.join("data");
    let objects = format!("objects/{name}");
    graspbed(&[
        "gen",
        "--objects",
        &objects,
        "--out",
        data.to_str().unwrap(),
        "--views",
        "1",
        "--poses",
        "1",
        "--width",
        "64",
        "--height",
        "48",
    ]);
    std::fs::read_dir(data.join("samples"))
        .unwrap()
        .flat_map(|part| std::fs::read_dir(part.unwrap().path().join(name)).unwrap())
        .map(|e| e.unwrap().path())
        .find(|p| p.file_name().is_some_and(|n| n == "full.npz"))
        .expect("gen wrote the full shape")
}

/// The bare mesh of `original` (written into `dir`) annotated from `cloud` with `extra`
/// arguments into `dir/out`; returns the result and what annotate printed.
fn annotate_bare(
    original: &ObjectAsset,
    dir: &Path,
    cloud: &Path,
    out: &str,
    extra: &[&str],
) -> (ObjectAsset, String) {
    let bare = dir.join("bare.ply");
    bare_mesh(original, &bare);
    let out = dir.join(out);
    let mut args = vec![
        "annotate",
        bare.to_str().unwrap(),
        "--from-cloud",
        cloud.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let said = graspbed(&args);
    let annotated = ObjectAsset::load(&out).unwrap();
    for l in &annotated.labels.as_ref().unwrap().present {
        assert!(
            out.join(format!("heat_{}.png", l.name())).is_file(),
            "no heat map for {l}"
        );
    }
    (annotated, said)
}

/// `gen` writes a full-shape sample of the shipped object `name`; its bare mesh is then
/// annotated from that sample (with `extra` arguments). Returns the original, the result and
/// what annotate printed.
fn annotate_from_its_full_shape(name: &str, extra: &[&str]) -> (ObjectAsset, ObjectAsset, String) {
    let dir = temp_dir("annotate-cloud");
    let full = gen_full_shape(name, &dir);
    let original = ObjectAsset::load(&repo(&format!("objects/{name}"))).unwrap();
    let (annotated, said) = annotate_bare(&original, &dir, &full, "annotated", extra);
    (original, annotated, said)
}

#[test]
fn labels_come_back_from_a_full_shape_sample_that_gen_wrote() {
    let (original, annotated, said) =
        annotate_from_its_full_shape("mug_000", &["--category", "mug"]);
    assert!(said.contains("covered"), "{said}");
    assert_eq!(annotated.category, original.category);
    let a = agreement(&original, &annotated);
    eprintln!(
        "from_npz: {:.2} % of the vertices kept their labels",
        100.0 * a
    );
    assert!(
        a >= 0.95,
        "{:.1} % of the vertices kept their labels",
        100.0 * a
    );
}

#[test]
fn regions_paint_volumes_and_a_model_gives_a_starting_point() {
    let dir = temp_dir("annotate-region");
    let original = ObjectAsset::load(&repo("objects/mug_000")).unwrap();
    let bare = dir.join("mug.ply");
    bare_mesh(&original, &bare);
    let out = dir.join("painted");
    let said = graspbed(&[
        "annotate",
        bare.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--region",
        "grasp:box:0.03,-0.1,-0.1,0.2,0.1,0.2",
        "--region",
        "contain:cylinder:0,0,0.005,0,0,0.2,0.03",
    ]);
    assert!(
        said.contains("region grasp:") && said.contains("vertices painted"),
        "{said}"
    );
    let painted = ObjectAsset::load(&out).unwrap();
    let labels = painted.labels.as_ref().unwrap();
    assert_eq!(labels.present, vec![Affordance::Grasp, Affordance::Contain]);
    for (v, row) in painted.mesh.vertices.iter().zip(&labels.scores) {
        let inside = v.x >= 0.03;
        assert_eq!(row[Affordance::Grasp.channel()] == 1.0, inside, "{v:?}");
    }
    let model = dir.join("from_model");
    let said = graspbed(&[
        "annotate",
        bare.to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
        "--from-model",
        "geometric",
        "--category",
        "mug",
    ]);
    assert!(said.contains("geometric"), "{said}");
    let scored = ObjectAsset::load(&model).unwrap();
    let l = scored.labels.as_ref().unwrap();
    assert!(l.present.contains(&Affordance::Grasp) && l.present.contains(&Affordance::Contain));
    assert!(
        l.scores
            .iter()
            .any(|r| r[Affordance::Grasp.channel()] > 0.5)
    );
    // Bad input: a clear message, never a panic.
    for (args, expect) in [
        (
            vec!["annotate", bare.to_str().unwrap(), "--out", "x"],
            "say where the labels come from",
        ),
        (
            vec![
                "annotate",
                bare.to_str().unwrap(),
                "--out",
                "x",
                "--region",
                "grasp:cone:1",
            ],
            "cone",
        ),
        (
            vec![
                "annotate",
                bare.to_str().unwrap(),
                "--out",
                "x",
                "--from-model",
                "geometric",
            ],
            "--category",
        ),
        (
            vec![
                "annotate",
                bare.to_str().unwrap(),
                "--out",
                "x",
                "--from-cloud",
                "nope.npz",
            ],
            "nope.npz",
        ),
        (
            vec![
                "annotate",
                bare.to_str().unwrap(),
                "--out",
                "x",
                "--from-model",
                "oracle",
                "--category",
                "mug",
            ],
            "oracle",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_graspbed"))
            .args(&args)
            .current_dir(&*dir)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && e.contains(expect) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
}

/// Objects that were not used while choosing how labels are carried (same-side nearest
/// points, blended by inverse distance): the transfer's quality measured apart from its
/// tuning set (mug_000, knife_000, bottle_001, bag_000, hat_002, scissors_001).
const HELD_OUT: [&str; 12] = [
    "mug_001",
    "mug_002",
    "knife_001",
    "bottle_000",
    "bag_001",
    "bowl_000",
    "faucet_000",
    "vase_000",
    "earphone_000",
    "trash_can_000",
    "scissors_002",
    "hat_000",
];

#[test]
fn labels_transfer_on_objects_held_out_of_the_tuning() {
    let mut kept: Vec<(f64, &str)> = HELD_OUT
        .iter()
        .map(|name| {
            let (original, annotated, _) = annotate_from_its_full_shape(name, &[]);
            (agreement(&original, &annotated), *name)
        })
        .collect();
    kept.sort_by(|a, b| a.0.total_cmp(&b.0));
    eprintln!("held-out agreement: {kept:?}");
    // Measured when the transfer was settled: 88.9 % (bag_001) to 98.8 % (faucet_000),
    // median 95.7 %.
    assert!(kept[0].0 >= 0.85, "{kept:?}");
    assert!(kept[kept.len() / 2].0 >= 0.94, "{kept:?}");
}

/// Runs tests/python/make_affordancenet_pkl.py (Python's pickle and NumPy) with `args`.
fn make_pkl(args: &[&str]) {
    let script = repo("tests/python/make_affordancenet_pkl.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .expect("python3 runs (scripts/test.sh provides one with numpy)");
    assert!(
        out.status.success(),
        "make_affordancenet_pkl.py {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// graspbed annotate with `args` from `dir`, expected to fail; returns its stderr.
fn annotate_fails(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .arg("annotate")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !o.status.success() && !e.contains("panicked"),
        "{args:?}: {e}"
    );
    e
}

#[test]
fn labels_come_back_from_a_3d_affordancenet_pickle_of_the_full_shape() {
    let dir = temp_dir("annotate-pkl");
    let full = gen_full_shape("mug_000", &dir);
    let original = ObjectAsset::load(&repo("objects/mug_000")).unwrap();
    // The benchmark's layout as NumPy 2 pickles it (protocol 4, Python's default), the
    // shape among others; then as NumPy 1 spells it, protocol 2, float64 coordinates and
    // flat label arrays.
    let pkl = dir.join("full_shape_train_data.pkl");
    let old = dir.join("old_numpy.pkl");
    let npz = format!("mug_000={}", full.display());
    make_pkl(&[pkl.to_str().unwrap(), "--synthetic", "2", "--npz", &npz]);
    make_pkl(&[
        old.to_str().unwrap(),
        "--npz",
        &npz,
        "--synthetic",
        "1",
        "--protocol",
        "2",
        "--numpy-module",
        "core",
        "--coordinate-dtype",
        "float64",
        "--label-shape",
        "flat",
        "--labels",
        "nonzero",
    ]);
    for (file, out) in [(&pkl, "from_pkl"), (&old, "from_old_pkl")] {
        // No --category: the entry's `semantic class` gives it.
        let (annotated, said) =
            annotate_bare(&original, &dir, file, out, &["--shape-id", "mug_000"]);
        assert!(said.contains("covered"), "{said}");
        assert_eq!(annotated.category, original.category, "{out}");
        assert_eq!(
            annotated.labels.as_ref().unwrap().present,
            original.labels.as_ref().unwrap().present,
            "{out}"
        );
        let a = agreement(&original, &annotated);
        eprintln!(
            "{out}: {:.2} % of the vertices kept their labels",
            100.0 * a
        );
        assert!(a >= 0.95, "{out}: {:.1} % kept their labels", 100.0 * a);
    }
    // graspbed's own dataset pickle of the same shape reads the same way.
    let own = dir.join("data/full_shape_train_data.pkl");
    let (annotated, _) = annotate_bare(&original, &dir, &own, "from_gen_pkl", &[]);
    assert!(agreement(&original, &annotated) >= 0.95);

    // Bad input names the file and what is wrong, never a panic.
    let bare = dir.join("bare.ply");
    let bare = bare.to_str().unwrap();
    let bytes = std::fs::read(&pkl).unwrap();
    let cut = dir.join("cut.pkl");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let evil = dir.join("ordered.pkl");
    make_pkl(&[
        evil.to_str().unwrap(),
        "--synthetic",
        "1",
        "--unsupported-global",
    ]);
    let rotate = dir.join("rotate_val_data.pkl");
    make_pkl(&[
        rotate.to_str().unwrap(),
        "--synthetic",
        "1",
        "--layout",
        "rotate",
    ]);
    let partial = dir.join("partial_train_data.pkl");
    make_pkl(&[
        partial.to_str().unwrap(),
        "--synthetic",
        "1",
        "--layout",
        "partial",
    ]);
    let unknown = dir.join("unknown_label.pkl");
    make_pkl(&[
        unknown.to_str().unwrap(),
        "--synthetic",
        "1",
        "--extra-label",
        "hold",
    ]);
    for (args, expect) in [
        (
            vec!["--from-cloud", "cut.pkl", "--shape-id", "mug_000"],
            vec!["cut.pkl", "truncated"],
        ),
        (
            vec![
                "--from-cloud",
                "full_shape_train_data.pkl",
                "--shape-id",
                "mug_001",
            ],
            vec![
                "full_shape_train_data.pkl",
                "mug_001",
                "3 entries",
                "`synthetic_0`",
            ],
        ),
        (
            vec!["--from-cloud", "full_shape_train_data.pkl"],
            vec!["full_shape_train_data.pkl", "3 entries", "--shape-id"],
        ),
        (
            vec!["--from-cloud", "ordered.pkl"],
            vec!["ordered.pkl", "`collections.OrderedDict`", "not supported"],
        ),
        (
            vec!["--from-cloud", "rotate_val_data.pkl"],
            vec!["rotate_val_data.pkl", "rotation matrices", "full_shape"],
        ),
        (
            vec!["--from-cloud", "partial_train_data.pkl"],
            vec!["partial_train_data.pkl", "2 partial views", "--view", "`0`"],
        ),
        (
            vec!["--from-cloud", "partial_train_data.pkl", "--view", "7"],
            vec!["partial_train_data.pkl", "no view `7`"],
        ),
        (
            vec!["--from-cloud", "unknown_label.pkl"],
            vec![
                "unknown_label.pkl",
                "label `hold`",
                "unknown affordance label",
            ],
        ),
    ] {
        let mut all = vec![bare, "--out", "x"];
        all.extend(args.iter().copied());
        let e = annotate_fails(&dir, &all);
        for want in &expect {
            assert!(e.contains(want), "{args:?}: `{want}` not in: {e}");
        }
    }
    // One view of a partial-view entry is a cloud like any other: view 1 holds points 1 to 3
    // of the synthetic shape, which score grasp and contain but not display (point 0 only).
    let said = graspbed(&[
        "annotate",
        dir.join("bare.ply").to_str().unwrap(),
        "--from-cloud",
        partial.to_str().unwrap(),
        "--view",
        "1",
        "--out",
        dir.join("from_view").to_str().unwrap(),
    ]);
    assert!(
        said.contains("transferred grasp, contain from") && !said.contains("display"),
        "{said}"
    );
}
