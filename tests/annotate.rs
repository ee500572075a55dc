//! `graspbed annotate`: labels for a mesh that has none, from a labelled cloud of the same
//! shape, from simple volumes, or from a model.

mod common;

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

/// `gen` writes a full-shape sample of the shipped object `name`; its bare mesh is then
/// annotated from that sample (with `extra` arguments). Returns the original, the result and
/// what annotate printed.
fn annotate_from_its_full_shape(name: &str, extra: &[&str]) -> (ObjectAsset, ObjectAsset, String) {
    let dir = temp_dir("annotate-cloud");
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
    let full = std::fs::read_dir(data.join("samples"))
        .unwrap()
        .flat_map(|part| std::fs::read_dir(part.unwrap().path().join(name)).unwrap())
        .map(|e| e.unwrap().path())
        .find(|p| p.file_name().is_some_and(|n| n == "full.npz"))
        .expect("gen wrote the full shape");
    let original = ObjectAsset::load(&repo(&objects)).unwrap();
    let bare = dir.join("bare.ply");
    bare_mesh(&original, &bare);
    let out = dir.join("annotated");
    let mut args = vec![
        "annotate",
        bare.to_str().unwrap(),
        "--from-cloud",
        full.to_str().unwrap(),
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
    (original, annotated, said)
}

#[test]
fn labels_come_back_from_a_full_shape_sample_that_gen_wrote() {
    let (original, annotated, said) =
        annotate_from_its_full_shape("mug_000", &["--category", "mug"]);
    assert!(said.contains("covered"), "{said}");
    assert_eq!(annotated.category, original.category);
    let a = agreement(&original, &annotated);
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
