//! The mug-handle scenario run from code with an affordance model written here: it scores the
//! points far from the cloud's vertical axis (a mug's handle sticks out). Run it with
//! `cargo run --release --example closed_loop`.

use std::sync::Arc;

use graspbed::prelude::*;

/// Scores each point by its horizontal distance from the cloud's centre, scaled to [0, 1].
struct OutermostPoints;

impl AffordanceModel for OutermostPoints {
    fn metadata(&self) -> ModelMetadata {
        ModelMetadata {
            name: "outermost".into(),
            version: "1".into(),
        }
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let radius = |p: &[f32; 3]| p[0].hypot(p[1]);
        let max = input.points.iter().map(radius).fold(f32::EPSILON, f32::max);
        Ok(input
            .points
            .iter()
            .map(|p| (radius(p) / max).powi(4))
            .collect())
    }
}

fn main() -> anyhow::Result<()> {
    let file = locate("scenarios/mug_handle.toml".as_ref(), &[], Want::File)?;
    let mut scenario = Scenario::load(&file)?;
    scenario.trials = 10;
    let assets = ScenarioAssets::load(scenario)?;
    let model = Model::Blind(Arc::new(OutermostPoints));
    let cell = Cell::custom(&assets.scenario, policy_by_name("affordance")?, model);
    let result = run_cell(&assets, &cell, &Silent)?;
    let s = &result.summary;
    println!(
        "{}: held {}/{}, task success {:.2} [{:.2}, {:.2}]",
        assets.scenario.name,
        s.held,
        s.trials,
        s.task_success_rate,
        s.task_success_lo,
        s.task_success_hi
    );
    Ok(())
}
