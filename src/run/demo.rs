//! `graspbed demo`: the main job on embedded defaults. The shipped mug-handle scenario runs
//! the whole loop — camera, model, policy, physics, scoring — comparing the `affordance` and
//! `antipodal` policies with the `oracle` and `geometric` models, and writes the comparison
//! and the pictures of each cell's best and worst trials.

use std::path::{Path, PathBuf};

use indicatif::ProgressBar;

use super::compare::{Comparison, ComparisonPart, cell_trials};
use super::episode::ScenarioAssets;
use super::runner::{Cell, ModelPool, RunPlan, run_cells, trial_progress};
use super::scenario::Scenario;
use super::shipped_root;

/// The demo's scenario, relative to the graspbed checkout.
pub const DEMO_SCENARIO: &str = "scenarios/mug_handle.toml";
/// The policies it compares.
pub const DEMO_POLICIES: [&str; 2] = ["affordance", "antipodal"];
/// The models it compares.
pub const DEMO_MODELS: [&str; 2] = ["oracle", "geometric"];
/// Trials per cell by default: enough to separate the cells, quick on two cores.
pub const DEMO_TRIALS: usize = 40;

/// What the demo found and wrote.
#[derive(Debug, serde::Serialize)]
pub struct DemoResult {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The comparison.
    pub comparison: Comparison,
    /// The folder written.
    pub out: PathBuf,
    /// The pictures, relative to `out`.
    pub pictures: Vec<String>,
}

/// Runs the demo with `trials` per cell and writes its outputs into `out`.
pub fn run_demo(trials: usize, out: &Path, progress: bool) -> anyhow::Result<DemoResult> {
    let file = shipped_root().join(DEMO_SCENARIO);
    let assets = ScenarioAssets::load(Scenario::load(&file)?)?;
    let mut models = ModelPool::default();
    let mut cells = Vec::new();
    for p in DEMO_POLICIES {
        for m in DEMO_MODELS {
            cells.push(Cell::new(&assets.scenario, p, m, &mut models)?);
        }
    }
    let bar = if progress {
        trial_progress(cells.len() * trials, "demo")
    } else {
        ProgressBar::hidden()
    };
    let results = run_cells(
        &RunPlan {
            assets: &assets,
            cells: &cells,
            trials,
            owns: &|_| true,
        },
        &bar,
    );
    bar.finish_and_clear();
    let comparison = Comparison::of(&ComparisonPart {
        trials,
        shard: [0, 1],
        cells: cell_trials(&results, assets.scenario.task_threshold),
    });
    comparison.write_dir(out)?;
    let pictures = super::report::write_pictures(&assets, &cells, &results, out)?;
    Ok(DemoResult {
        scenario: file,
        comparison,
        out: out.to_path_buf(),
        pictures,
    })
}
