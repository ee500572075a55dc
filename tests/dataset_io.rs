//! The dataset writers, checked by the consumer that matters: Python with numpy.
//!
//! One test writes a small dataset (3 shapes, 2 partial views each, 16 points with distinct
//! values), plus a JSON sidecar of what it encoded, and runs tests/python/check_dataset.py on
//! it; the script loads every file as training code would and compares values exactly, so a
//! wrong byte order, a transposed array or a misspelt key fails. The others need no Python:
//! determinism, and errors that name the file.

mod common;

use std::path::Path;
use std::process::Command;

use common::temp_dir;
use graspbed::asset::label::{Affordance, Category};
use graspbed::sensor::PointCloud;
use graspbed::sensor::io::{
    InstructionRow, NpyArray, NpyData, NpzSample, PartialRecord, ShapeRecord, encode_array_npz,
    encode_full_shape_pkl, encode_jsonl, encode_partial_pkl, encode_sample_npz, write_array_npz,
    write_full_shape_pkl, write_jsonl, write_partial_pkl, write_sample_npz,
};
use serde_json::{Value, json};

const N: usize = 16;

/// A cloud whose every value is distinct and exactly representable (multiples of 1/2048), so
/// Python can compare for equality and any transposition or byte swap shows.
fn cloud(k: usize) -> PointCloud {
    let base = k as f32 * 32.0;
    PointCloud {
        points: (0..N)
            .map(|i| std::array::from_fn(|j| base + i as f32 * 0.5 + j as f32 * 0.125 - 3.0))
            .collect(),
        normals: (0..N)
            .map(|i| std::array::from_fn(|j| -(base + i as f32 * 0.25 + j as f32 * 0.0625)))
            .collect(),
        labels: (0..N)
            .map(|i| std::array::from_fn(|c| ((i * 18 + c) + 288 * k) as f32 / 4096.0))
            .collect(),
    }
}

struct Shape {
    id: &'static str,
    category: Category,
    full: PointCloud,
    views: Vec<(String, PointCloud)>,
}

fn shapes() -> Vec<Shape> {
    [
        ("mug_000", Category::Mug),
        ("trash_can_001", Category::TrashCan),
        ("clock_002", Category::Clock),
    ]
    .into_iter()
    .enumerate()
    .map(|(s, (id, category))| Shape {
        id,
        category,
        full: cloud(s * 3),
        views: (0..2)
            .map(|v| (v.to_string(), cloud(s * 3 + 1 + v)))
            .collect(),
    })
    .collect()
}

fn cloud_json(c: &PointCloud) -> Value {
    json!({ "points": c.points, "labels": c.labels.iter().map(|r| r.to_vec()).collect::<Vec<_>>() })
}

fn intrinsics(k: usize) -> [[f32; 3]; 3] {
    let k = k as f32;
    [
        [525.5 + k, 0.0, 319.5],
        [0.0, 524.25 + k, 239.75],
        [0.0, 0.0, 1.0],
    ]
}

/// Camera-to-world with distinct entries, so a transposed matrix fails.
fn camera_pose(k: usize) -> [[f32; 4]; 4] {
    let k = k as f32;
    [
        [0.0, -0.6, 0.8, 1.5 + k],
        [-1.0, 0.0, 0.0, 0.25],
        [0.0, -0.8, -0.6, 1.125],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn full_records(shapes: &[Shape]) -> Vec<ShapeRecord<'_>> {
    shapes
        .iter()
        .map(|s| ShapeRecord {
            shape_id: s.id,
            category: s.category,
            cloud: &s.full,
        })
        .collect()
}

fn partial_records(shapes: &[Shape]) -> Vec<PartialRecord<'_>> {
    shapes
        .iter()
        .map(|s| PartialRecord {
            shape_id: s.id,
            category: s.category,
            views: s.views.iter().map(|(v, c)| (v.clone(), c)).collect(),
        })
        .collect()
}

fn sample(s: &Shape, v: usize) -> NpzSample<'_> {
    NpzSample {
        cloud: &s.views[v].1,
        category: Some(s.category),
        intrinsics: intrinsics(v),
        camera_pose: camera_pose(v),
    }
}

/// The extra arrays of a single rendered view, one of each element type.
fn extra_arrays() -> Vec<(&'static str, NpyArray)> {
    let depth: Vec<f32> = (0..6).map(|i| 0.5 + i as f32 * 0.25).collect();
    vec![
        (
            "depth",
            NpyArray::new("depth", &[2, 3], NpyData::F32(depth)).unwrap(),
        ),
        (
            "depth_f64",
            NpyArray::new("depth_f64", &[3], NpyData::F64(vec![1.5, -2.25, 1e-3])).unwrap(),
        ),
        (
            "mask",
            NpyArray::new("mask", &[2, 2], NpyData::U8(vec![0, 1, 254, 255])).unwrap(),
        ),
        (
            "hit",
            NpyArray::new("hit", &[3], NpyData::Bool(vec![true, false, true])).unwrap(),
        ),
        (
            "ids",
            NpyArray::new("ids", &[2], NpyData::I64(vec![-1, 1 << 40])).unwrap(),
        ),
        (
            "rows",
            NpyArray::new("rows", &[2], NpyData::I32(vec![-7, 70000])).unwrap(),
        ),
        (
            "names",
            NpyArray::new(
                "names",
                &[2],
                NpyData::Str(vec!["mug".into(), "trash can".into()]),
            )
            .unwrap(),
        ),
    ]
}

fn sample_npz_spec(file: &str, s: &Shape, v: usize) -> Value {
    let c = &s.views[v].1;
    let flat3 = |rows: &[[f32; 3]]| rows.iter().flatten().copied().collect::<Vec<f32>>();
    json!({
        "file": file,
        "arrays": [
            { "name": "points", "dtype": "<f4", "shape": [N, 3], "values": flat3(&c.points) },
            { "name": "normals", "dtype": "<f4", "shape": [N, 3], "values": flat3(&c.normals) },
            { "name": "labels", "dtype": "<f4", "shape": [N, 18],
              "values": c.labels.iter().flatten().copied().collect::<Vec<f32>>() },
            { "name": "has_labels", "dtype": "|u1", "shape": [], "values": [1] },
            { "name": "category", "dtype": format!("<U{}", s.category.benchmark_name().len()),
              "shape": [], "text": s.category.benchmark_name() },
            { "name": "intrinsics", "dtype": "<f4", "shape": [3, 3],
              "values": intrinsics(v).iter().flatten().copied().collect::<Vec<f32>>() },
            { "name": "camera_pose", "dtype": "<f4", "shape": [4, 4],
              "values": camera_pose(v).iter().flatten().copied().collect::<Vec<f32>>() },
        ]
    })
}

/// Writes the dataset and its sidecar into `dir`.
fn write_dataset(dir: &Path, shapes: &[Shape]) {
    let full = full_records(shapes);
    let partial = partial_records(shapes);
    // Two shapes in train, one in val: several files, as a real split has.
    write_full_shape_pkl(&dir.join("full_shape_train_data.pkl"), &full[..2]).unwrap();
    write_full_shape_pkl(&dir.join("full_shape_val_data.pkl"), &full[2..]).unwrap();
    write_partial_pkl(&dir.join("partial_train_data.pkl"), &partial).unwrap();

    let pkl_spec = |file: &str, kind: &str, shapes: &[Shape]| {
        let records: Vec<Value> = shapes
            .iter()
            .map(|s| {
                let mut r = json!({
                    "shape_id": s.id,
                    "semantic class": s.category.benchmark_name(),
                });
                if kind == "full" {
                    r["full_shape"] = cloud_json(&s.full);
                } else {
                    let views: serde_json::Map<String, Value> = s
                        .views
                        .iter()
                        .map(|(v, c)| (v.clone(), cloud_json(c)))
                        .collect();
                    r["views"] = Value::Object(views);
                }
                r
            })
            .collect();
        json!({ "file": file, "kind": kind, "records": records })
    };

    std::fs::create_dir_all(dir.join("samples")).unwrap();
    let mut npz_specs = Vec::new();
    let mut rows = Vec::new();
    let mut row_specs = Vec::new();
    for s in shapes {
        for v in 0..s.views.len() {
            let rel = format!("samples/{}_view{v}.npz", s.id);
            write_sample_npz(&dir.join(&rel), &sample(s, v)).unwrap();
            npz_specs.push(sample_npz_spec(&rel, s, v));
            for row in InstructionRow::for_sample(s.category, &rel) {
                row_specs.push(json!({
                    "category": row.category.name(),
                    "affordance": row.affordance.name(),
                }));
                rows.push(row);
            }
        }
    }
    write_jsonl(&dir.join("instructions.jsonl"), &rows).unwrap();

    // A single view with extra arrays after the standard ones.
    let s = &shapes[1];
    let mut arrays: Vec<(&str, NpyArray)> = sample(s, 0).to_arrays().unwrap();
    arrays.extend(extra_arrays());
    write_array_npz(&dir.join("view_extra.npz"), &arrays).unwrap();
    let mut spec = sample_npz_spec("view_extra.npz", s, 0);
    let extra = json!([
        { "name": "depth", "dtype": "<f4", "shape": [2, 3], "values": [0.5, 0.75, 1.0, 1.25, 1.5, 1.75] },
        { "name": "depth_f64", "dtype": "<f8", "shape": [3], "values": [1.5, -2.25, 1e-3] },
        { "name": "mask", "dtype": "|u1", "shape": [2, 2], "values": [0, 1, 254, 255] },
        { "name": "hit", "dtype": "|b1", "shape": [3], "values": [true, false, true] },
        { "name": "ids", "dtype": "<i8", "shape": [2], "values": [-1, (1i64 << 40)] },
        { "name": "rows", "dtype": "<i4", "shape": [2], "values": [-7, 70000] },
        { "name": "names", "dtype": "<U9", "shape": [2], "values": ["mug", "trash can"] },
    ]);
    spec["arrays"]
        .as_array_mut()
        .unwrap()
        .extend(extra.as_array().unwrap().iter().cloned());
    npz_specs.push(spec);

    let sidecar = json!({
        "pkl": [
            pkl_spec("full_shape_train_data.pkl", "full", &shapes[..2]),
            pkl_spec("full_shape_val_data.pkl", "full", &shapes[2..]),
            pkl_spec("partial_train_data.pkl", "partial", shapes),
        ],
        "npz": npz_specs,
        "jsonl": [{ "file": "instructions.jsonl", "rows": row_specs }],
    });
    std::fs::write(
        dir.join("expected.json"),
        serde_json::to_vec_pretty(&sidecar).unwrap(),
    )
    .unwrap();
}

#[test]
fn python_with_numpy_loads_the_dataset() {
    let dir = temp_dir("dataset-io");
    let shapes = shapes();
    write_dataset(&dir, &shapes);

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_dataset.py");
    let output = match Command::new("python3").arg(&script).arg(&*dir).output() {
        Ok(o) => o,
        Err(e) => panic!(
            "cannot run python3 ({e}): this test needs Python 3 with numpy \
             (`pip install numpy`) to check the dataset files"
        ),
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.code() != Some(3),
        "numpy is not importable by python3: run `pip install numpy` (this test loads the \
         dataset with numpy and must not pass without it)\n{stderr}"
    );
    assert!(
        output.status.success(),
        "check_dataset.py failed on {} ({}):\n{stdout}\n{stderr}",
        dir.display(),
        output.status
    );
    eprint!("{stdout}");
}

#[test]
fn encoding_twice_gives_identical_bytes() {
    let a = shapes();
    let b = shapes();
    assert_eq!(
        encode_full_shape_pkl(&full_records(&a)).unwrap(),
        encode_full_shape_pkl(&full_records(&b)).unwrap()
    );
    assert_eq!(
        encode_partial_pkl(&partial_records(&a)).unwrap(),
        encode_partial_pkl(&partial_records(&b)).unwrap()
    );
    let npz = encode_sample_npz(&sample(&a[0], 1)).unwrap();
    // Across a clock tick too: zip entries must not carry the current time.
    std::thread::sleep(std::time::Duration::from_millis(2100));
    assert_eq!(npz, encode_sample_npz(&sample(&b[0], 1)).unwrap());
    assert_eq!(
        encode_array_npz(&extra_arrays()).unwrap(),
        encode_array_npz(&extra_arrays()).unwrap()
    );
    let rows = InstructionRow::for_sample(Category::Bottle, "samples/b.npz");
    assert_eq!(encode_jsonl(&rows), encode_jsonl(&rows.clone()));
}

#[test]
fn written_files_hold_the_encoded_bytes() {
    let dir = temp_dir("dataset-io-bytes");
    let shapes = shapes();
    let path = dir.join("partial_test_data.pkl");
    write_partial_pkl(&path, &partial_records(&shapes)).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        encode_partial_pkl(&partial_records(&shapes)).unwrap()
    );
    let path = dir.join("s.npz");
    write_sample_npz(&path, &sample(&shapes[2], 0)).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        encode_sample_npz(&sample(&shapes[2], 0)).unwrap()
    );
    // Atomic writes leave no temporary sibling behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn errors_name_the_file() {
    let dir = temp_dir("dataset-io-errors");
    let shapes = shapes();

    // A missing folder: the IO error names the file.
    let path = dir.join("no_such_folder").join("full_shape_train_data.pkl");
    let err = write_full_shape_pkl(&path, &full_records(&shapes)).unwrap_err();
    assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");

    // An unlabelled cloud: the error names the file and the shape.
    let unlabelled = PointCloud {
        labels: Vec::new(),
        ..shapes[0].full.clone()
    };
    let path = dir.join("partial_val_data.pkl");
    let err = write_partial_pkl(
        &path,
        &[PartialRecord {
            shape_id: "mug_000",
            category: Category::Mug,
            views: vec![("0".to_string(), &unlabelled)],
        }],
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(&*path.to_string_lossy()), "{msg}");
    assert!(msg.contains("mug_000") && msg.contains("view `0`"), "{msg}");
    assert!(!path.exists());

    // Repeated view ids would collapse into one dict entry in Python.
    let err = encode_partial_pkl(&[PartialRecord {
        shape_id: "mug_000",
        category: Category::Mug,
        views: vec![
            ("0".to_string(), &shapes[0].full),
            ("0".to_string(), &shapes[0].full),
        ],
    }])
    .unwrap_err();
    assert!(err.to_string().contains("appears twice"), "{err}");

    // A sample without normals cannot fill its `normals` array.
    let no_normals = PointCloud {
        normals: Vec::new(),
        ..shapes[0].full.clone()
    };
    let path = dir.join("bad.npz");
    let err = write_sample_npz(
        &path,
        &NpzSample {
            cloud: &no_normals,
            category: Some(Category::Mug),
            intrinsics: intrinsics(0),
            camera_pose: camera_pose(0),
        },
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("bad.npz") && err.to_string().contains("normals"),
        "{err}"
    );
}

#[test]
fn instruction_rows_cover_the_class_labels() {
    let rows = InstructionRow::for_sample(Category::Door, "samples/door.npz");
    let got: Vec<Affordance> = rows.iter().map(|r| r.affordance).collect();
    assert_eq!(
        got,
        vec![Affordance::Openable, Affordance::Pushable, Affordance::Pull]
    );
    assert_eq!(
        rows[0].instruction(),
        "What part of the door should we interact with in order to open it?"
    );
}
