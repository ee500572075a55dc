//! PAVLM-lite, the built-in learned model: a short training run learns, the shipped weights
//! reproduce their recorded metrics on a small regenerated set, and bad weight files give
//! clear errors naming the file. No full training here: CI's budget allows a few steps only.
#![cfg(feature = "learned")]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::temp_dir;
use graspbed::affordance::learned::train::{TrainCloud, TrainEvent, TrainOptions, train, validate};
use graspbed::affordance::learned::weights::WeightsError;
use graspbed::affordance::learned::{Learned, shipped_weights_path};
use graspbed::affordance::model::{Model, SpecError};
use graspbed::data::dataset::{GenOptions, Part, Split, generate};
use graspbed::data::train::training_clouds;
use graspbed::progress::Silent;
use graspbed::sensor::DepthNoise;

/// candle's spinning thread pool makes small steps several times slower on a loaded 2-core
/// machine (CI's): one thread. Set once, before any test reaches candle or rayon.
fn one_thread() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("RAYON_NUM_THREADS").is_none() {
            // SAFETY: every test calls this first and waits on the Once, so no other thread of
            // this process reads the environment while it is written.
            unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
        }
    });
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn gen_set(out: &Path, objects: &[&str], views: usize, points: usize, seed: u64) {
    let options = GenOptions {
        objects: objects.iter().map(|o| repo(o)).collect(),
        out: out.to_path_buf(),
        views,
        poses: 1,
        points,
        noise: DepthNoise::preset("kinect").unwrap(),
        seed,
        split: Split::Seen,
        ..GenOptions::default()
    };
    generate(&options, &Silent).unwrap();
}

fn all_clouds(dir: &Path) -> Vec<TrainCloud> {
    [Part::Train, Part::Val, Part::Test]
        .into_iter()
        .flat_map(|p| training_clouds(dir, p).unwrap())
        .collect()
}

#[test]
fn a_short_training_run_lowers_the_loss_and_is_deterministic() {
    one_thread();
    let dir = temp_dir("learned-tiny");
    gen_set(
        &dir.join("data"),
        &["objects/mug_000", "objects/knife_000"],
        2,
        512,
        3,
    );
    let clouds = all_clouds(&dir.join("data"));
    assert_eq!(clouds.len(), 6, "2 objects x (full shape + 2 views)");
    let options = |out: &str, steps: usize| TrainOptions {
        epochs: 100,
        batch: 6,
        points: 256,
        learning_rate: 3e-3,
        max_steps: Some(steps),
        out: dir.join(out),
        ..TrainOptions::default()
    };
    let report = train(
        &clouds,
        &clouds[..2],
        &options("a.safetensors", 60),
        &Silent,
        &mut |_| {},
    )
    .unwrap();
    let l = &report.step_losses;
    assert_eq!(l.len(), 60);
    let first: f32 = l[..5].iter().sum::<f32>() / 5.0;
    let last: f32 = l[55..].iter().sum::<f32>() / 5.0;
    assert!(
        last < 0.8 * first,
        "the loss did not fall: first steps {first:.3}, last steps {last:.3}"
    );
    // The checkpoint loads and predicts; the same seed and data give the same bytes.
    let model = Learned::load(&dir.join("a.safetensors")).unwrap();
    assert_eq!(model.info().seed, 0);
    train(
        &clouds,
        &clouds[..2],
        &options("b.safetensors", 3),
        &Silent,
        &mut |_| {},
    )
    .unwrap();
    train(
        &clouds,
        &clouds[..2],
        &options("c.safetensors", 3),
        &Silent,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(
        std::fs::read(dir.join("b.safetensors")).unwrap(),
        std::fs::read(dir.join("c.safetensors")).unwrap(),
        "two runs from the same seed differ"
    );
    let other = TrainOptions {
        seed: 1,
        ..options("d.safetensors", 3)
    };
    train(&clouds, &clouds[..2], &other, &Silent, &mut |_| {}).unwrap();
    assert_ne!(
        std::fs::read(dir.join("b.safetensors")).unwrap(),
        std::fs::read(dir.join("d.safetensors")).unwrap(),
        "the seed has no effect"
    );
    // Full shapes repeated 4 times: an epoch visits 4 x 2 full shapes and 4 views.
    let steps_per_epoch = |full_repeats: usize| {
        let mut steps = 0;
        let repeated = TrainOptions {
            full_repeats,
            batch: 1,
            ..options("e.safetensors", 1)
        };
        train(&clouds, &[], &repeated, &Silent, &mut |p| {
            if let TrainEvent::Start {
                steps_per_epoch, ..
            } = p
            {
                steps = steps_per_epoch;
            }
        })
        .unwrap();
        steps
    };
    assert_eq!(steps_per_epoch(1), 6);
    assert_eq!(steps_per_epoch(4), 12);
    let zero = TrainOptions {
        full_repeats: 0,
        ..options("f.safetensors", 1)
    };
    assert!(train(&clouds, &[], &zero, &Silent, &mut |_| {}).is_err());
    // Tilted full shapes: other weights than upright ones, the same for the same seed, and
    // tilts beyond 180 degrees (or NaN) are refused.
    let tilt = |name: &str, full_tilt: f32| TrainOptions {
        full_tilt,
        ..options(name, 3)
    };
    train(
        &clouds,
        &clouds[..2],
        &tilt("g.safetensors", 2.0),
        &Silent,
        &mut |_| {},
    )
    .unwrap();
    train(
        &clouds,
        &clouds[..2],
        &tilt("h.safetensors", 2.0),
        &Silent,
        &mut |_| {},
    )
    .unwrap();
    let g = std::fs::read(dir.join("g.safetensors")).unwrap();
    assert_eq!(g, std::fs::read(dir.join("h.safetensors")).unwrap());
    assert_ne!(g, std::fs::read(dir.join("b.safetensors")).unwrap());
    for bad in [-0.1, 3.2, f32::NAN] {
        let e = train(
            &clouds,
            &[],
            &tilt("i.safetensors", bad),
            &Silent,
            &mut |_| {},
        )
        .unwrap_err();
        assert!(e.to_string().contains("180 degrees"), "{e}");
    }
}

/// The small regenerated set of `shipped_weights_reproduce_their_recorded_metrics` and the
/// metrics recorded for it in tests/data/learned_small.json (fractions).
const SMALL_SET: [&str; 4] = [
    "objects/mug_001",
    "objects/knife_002",
    "objects/bottle_000",
    "objects/bowl_000",
];
const TOLERANCE: f64 = 0.01;

#[test]
fn shipped_weights_reproduce_their_recorded_metrics() {
    one_thread();
    let dir = temp_dir("learned-small");
    gen_set(&dir, &SMALL_SET, 3, 2048, 21);
    let model = Learned::load(&shipped_weights_path()).unwrap();
    let clouds = all_clouds(&dir);
    assert_eq!(clouds.len(), 16);
    let (partial, full) = validate(model.network(), &clouds).unwrap();
    let measured: BTreeMap<String, f64> = [
        ("partial_mAP", partial.mAP),
        ("partial_AUC", partial.AUC),
        ("partial_aIoU", partial.aIoU),
        ("full_mAP", full.mAP),
        ("full_AUC", full.AUC),
        ("full_aIoU", full.aIoU),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.unwrap()))
    .collect();
    let record = repo("tests/data/learned_small.json");
    if std::env::var_os("GRASPBED_RECORD").is_some() {
        std::fs::write(&record, serde_json::to_string_pretty(&measured).unwrap()).unwrap();
    }
    let recorded: BTreeMap<String, f64> =
        serde_json::from_slice(&std::fs::read(&record).unwrap()).unwrap();
    assert_eq!(
        recorded.keys().collect::<Vec<_>>(),
        measured.keys().collect::<Vec<_>>()
    );
    for (k, v) in &measured {
        assert!(
            (v - recorded[k]).abs() <= TOLERANCE,
            "{k}: measured {v:.4}, recorded {:.4} (tolerance {TOLERANCE})",
            recorded[k]
        );
    }
    // And the model beats chance there by a clear margin (uniform's AUC is 0.5).
    assert!(measured["partial_AUC"] > 0.6, "{measured:?}");
}

#[test]
fn the_learned_spec_loads_the_shipped_weights_and_predicts() {
    one_thread();
    let model = Model::from_spec("learned").unwrap();
    assert_eq!(model.metadata().name, "learned");
    let path = shipped_weights_path();
    let spec = format!("learned:{}", path.display());
    assert!(Model::from_spec(&spec).is_ok());
    assert!(std::fs::metadata(&path).unwrap().len() < 10 * 1024 * 1024);
    let info = Learned::load(&path).unwrap().info().clone();
    assert!(info.notes.contains_key("command"), "{:?}", info.notes);
}

fn load_err(bytes: &[u8], name: &str) -> String {
    let dir = temp_dir(&format!("learned-{name}"));
    let path = dir.join(format!("{name}.safetensors"));
    std::fs::write(&path, bytes).unwrap();
    let err: WeightsError = match Learned::load(&path) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    // The same error through the model SPEC, never a panic.
    match Model::from_spec(&format!("learned:{}", path.display())) {
        Err(SpecError::Start(_, m)) => assert!(m.contains(name), "{m}"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("{name}: loaded through the SPEC"),
    }
    msg
}

/// Rewrites the shipped file with `edit` applied to its tensors (name -> (shape, f32 values)).
fn rewritten(edit: impl FnOnce(&mut BTreeMap<String, (Vec<usize>, Vec<u8>)>)) -> Vec<u8> {
    let bytes = std::fs::read(shipped_weights_path()).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors: BTreeMap<String, (Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, v)| (n, (v.shape().to_vec(), v.data().to_vec())))
        .collect();
    edit(&mut tensors);
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(n, (s, d))| {
            (
                n.clone(),
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), d)
                    .unwrap(),
            )
        })
        .collect();
    safetensors::tensor::serialize(views, header.metadata().clone()).unwrap()
}

#[test]
fn bad_weight_files_give_clear_errors() {
    one_thread();
    let good = std::fs::read(shipped_weights_path()).unwrap();
    assert!(good.len() > 1000);
    let m = load_err(&good[..good.len() / 2], "truncated");
    assert!(m.contains("truncated"), "{m}");
    let m = load_err(b"not a weights file at all", "garbage");
    assert!(m.contains("safetensors"), "{m}");
    let m = load_err(
        &rewritten(|t| {
            let (shape, data) = t.get_mut("patch.fc1.weight").unwrap();
            shape[0] /= 2;
            data.truncate(data.len() / 2);
        }),
        "wrongshape",
    );
    assert!(m.contains("patch.fc1.weight") && m.contains("shape"), "{m}");
    let m = load_err(
        &rewritten(|t| {
            t.remove("decoder.conv2.bias");
        }),
        "missing",
    );
    assert!(
        m.contains("decoder.conv2.bias") && m.contains("missing"),
        "{m}"
    );
    let m = load_err(
        &rewritten(|t| {
            let (_, data) = t.get_mut("decoder.conv2.bias").unwrap();
            data.copy_from_slice(&f32::NAN.to_le_bytes());
        }),
        "nan",
    );
    assert!(m.contains("NaN"), "{m}");
    let missing = repo("models/no_such_file.safetensors");
    let err = Learned::load(&missing).err().unwrap().to_string();
    assert!(err.contains("no_such_file.safetensors"), "{err}");
}

/// The budget: inference <= 30 ms per 2048-point cloud on one core. A measurement, so
/// not run by default (a loaded CI machine would make it flaky); BENCHMARKS.md gives the
/// command: `RAYON_NUM_THREADS=1 cargo test --release --test learned -- --ignored --nocapture`.
#[test]
#[ignore]
fn inference_takes_at_most_30_ms_per_2048_point_cloud() {
    one_thread();
    let model = Learned::load(&shipped_weights_path()).unwrap();
    // A Fibonacci sphere: content does not change the cost, only the point count does.
    let n = 2048;
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).sqrt();
            let t = i as f32 * 2.399_963;
            [r * t.cos(), r * t.sin(), z]
        })
        .collect();
    let label = graspbed::asset::Affordance::Grasp;
    for _ in 0..3 {
        model.predict_label(&points, label).unwrap();
    }
    let mut ms: Vec<f64> = (0..30)
        .map(|_| {
            let t = std::time::Instant::now();
            let s = model.predict_label(&points, label).unwrap();
            assert_eq!(s.len(), n);
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "inference per 2048-point cloud: median {:.1} ms, min {:.1} ms, max {:.1} ms",
        ms[15], ms[0], ms[29]
    );
    assert!(ms[15] <= 30.0, "median {:.1} ms", ms[15]);
}
