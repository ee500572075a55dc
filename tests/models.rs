//! The built-in affordance models on shipped objects: the oracle is perfect, the geometric
//! baseline beats chance where its rules apply, and every response is validated.

use std::path::PathBuf;

use graspbed::affordance::instruction::template_question;
use graspbed::affordance::metrics::{IouThresholds, Sample, evaluate};
use graspbed::affordance::model::{GroundTruth, Model, ModelInput};
use graspbed::asset::{Affordance, ObjectAsset};
use graspbed::sensor::sampling::sample_surface;

/// Mean AP of `spec` for `label` over the full shapes of `objects`.
fn map_of(spec: &str, objects: &[&str], label: Affordance) -> f64 {
    let model = Model::from_spec(spec).unwrap();
    let mut rows = Vec::new();
    for name in objects {
        let o = ObjectAsset::load(
            &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("objects")
                .join(name),
        )
        .unwrap();
        let (cloud, _) = sample_surface(&o, 1024, 3).normalized();
        let instruction = template_question(o.category.unwrap(), label);
        let input = ModelInput {
            points: &cloud.points,
            normals: Some(&cloud.normals),
            instruction: &instruction,
            label: None,
        };
        let truth = GroundTruth {
            labels: &cloud.labels,
            free: None,
        };
        let pred: Vec<f64> = model
            .predict(&input, &truth)
            .unwrap()
            .into_iter()
            .map(f64::from)
            .collect();
        let gt: Vec<f64> = cloud
            .labels
            .iter()
            .map(|l| l[label.channel()] as f64)
            .collect();
        rows.push((gt, pred));
    }
    let samples: Vec<Sample> = rows
        .iter()
        .map(|(g, p)| Sample {
            label: label.name(),
            gt: g,
            pred: p,
        })
        .collect();
    evaluate(&samples, IouThresholds::Code20)
        .unwrap()
        .mAP
        .unwrap()
}

#[test]
fn the_oracle_is_perfect_and_the_geometric_baseline_beats_chance_on_handles_and_blades() {
    let mugs = ["mug_000", "mug_001", "mug_002"];
    let knives = ["knife_000", "knife_001", "knife_002"];
    assert!((map_of("oracle", &mugs, Affordance::Grasp) - 1.0).abs() < 1e-9);
    for (objects, label) in [
        (&mugs, Affordance::Grasp),
        (&knives, Affordance::Grasp),
        (&knives, Affordance::Cut),
    ] {
        let geometric = map_of("geometric", objects, label);
        let random = map_of("random", objects, label);
        let uniform = map_of("uniform", objects, label);
        assert!(
            geometric > random + 0.1 && geometric > uniform + 0.1,
            "{label}: geometric {geometric:.3}, random {random:.3}, uniform {uniform:.3}"
        );
    }
}
