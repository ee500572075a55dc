//! `graspbed demo`: the main job on embedded defaults. The shipped mug-handle scenario runs
//! the whole loop — camera, model, policy, physics, scoring — comparing the `affordance` and
//! `antipodal` policies with the `oracle` and `geometric` models, and writes the comparison
//! and the pictures of each cell's best and worst trials.

use std::path::{Path, PathBuf};

use crate::progress::Progress;
use crate::testbed::compare::{Comparison, ComparisonPart, cell_trials};
use crate::testbed::episode::ScenarioAssets;
use crate::testbed::runner::{Cell, Pool, RunPlan, run_cells};
use crate::testbed::scenario::Scenario;

/// The demo's scenario: the asset folder's (`--assets`, `$GRASPBED_HOME`) or the embedded one.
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
    /// Trials per cell.
    pub trials: usize,
}

impl std::fmt::Display for DemoResult {
    /// What `graspbed demo` prints: the comparison table and where the files are.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "graspbed demo: {} ({} trials per cell): policies {} x models {}",
            self.scenario.display(),
            self.trials,
            DEMO_POLICIES.join(", "),
            DEMO_MODELS.join(", ")
        )?;
        writeln!(f, "{}", self.comparison.table())?;
        write!(
            f,
            "report: {}/compare.md (CSV, JSON and charts beside it)",
            self.out.display()
        )?;
        for p in &self.pictures {
            write!(f, "\npicture: {}/{p}", self.out.display())?;
        }
        Ok(())
    }
}

/// Runs the demo with `trials` per cell and writes its outputs into `out`.
pub fn run_demo(trials: usize, out: &Path, progress: &dyn Progress) -> anyhow::Result<DemoResult> {
    let file = crate::asset::locate(Path::new(DEMO_SCENARIO), &[], crate::asset::Want::File)?;
    let assets = ScenarioAssets::load(Scenario::load(&file)?)?;
    let mut models = Pool::default();
    let mut cells = Vec::new();
    for p in DEMO_POLICIES {
        for m in DEMO_MODELS {
            cells.push(Cell::new(&assets.scenario, p, m, &mut models)?);
        }
    }
    progress.start("demo", cells.len() * trials);
    let results = run_cells(
        &RunPlan {
            assets: &assets,
            cells: &cells,
            trials,
            owns: &|_| true,
        },
        progress,
    );
    progress.finish();
    let results = results?;
    let comparison = Comparison::of(&ComparisonPart {
        trials,
        shard: [0, 1],
        cells: cell_trials(&results, assets.scenario.task_threshold),
    });
    super::write_comparison(&comparison, out)?;
    let pictures = super::pictures::write_pictures(&assets, &cells, &results, out)?;
    Ok(DemoResult {
        scenario: file,
        comparison,
        out: out.to_path_buf(),
        pictures,
        trials,
    })
}
