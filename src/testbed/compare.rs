//! `graspbed compare`: the cross product of scenarios x policies x models, every cell over
//! the same seeded trials (so the comparison is paired), with Wilson intervals, as CSV, JSON,
//! Markdown and bar charts. A large comparison runs as an array job: each shard runs every
//! N-th (scenario, cell, trial) unit and writes its share; `compare-merge` joins the shares
//! into the same outputs an unsharded run writes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use super::episode::ScenarioAssets;
use super::runner::{Cell, CellKey, CellResult, CellSummary, Pool, RunPlan, TrialStats, run_cells};
use super::scenario::Scenario;
use crate::io::write_atomic;
use crate::progress::{Cancelled, Progress};
use crate::shard::Shard;

/// Trials per cell when the command line does not say: fewer swing by tens of points.
pub const DEFAULT_TRIALS: usize = 75;

/// What to compare.
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Scenario files.
    pub scenarios: Vec<PathBuf>,
    /// Policy names.
    pub policies: Vec<String>,
    /// Model SPECs (default: each scenario's own).
    pub models: Vec<String>,
    /// Trials per cell.
    pub trials: usize,
    /// This process's share, when sharded.
    pub shard: Option<Shard>,
}

/// One cell's part of a comparison: its key, its threshold, and its trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CellTrials {
    /// Which cell.
    #[serde(flatten)]
    pub key: CellKey,
    /// The model's name and version as reported.
    pub model_name: String,
    /// Its version.
    pub model_version: String,
    /// The scenario's task threshold.
    pub task_threshold: f32,
    /// Per trial (a shard holds some of them).
    pub trials: Vec<TrialStats>,
}

/// A shard's (or a whole run's) trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ComparisonPart {
    /// Trials per cell in the whole comparison.
    pub trials: usize,
    /// Shard index and count (0 of 1 unsharded).
    pub shard: [usize; 2],
    /// The cells, in order.
    pub cells: Vec<CellTrials>,
}

/// Why a comparison failed.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A scenario is wrong.
    #[error(transparent)]
    Scenario(#[from] super::scenario::ScenarioError),
    /// Bad options or inputs.
    #[error("{0}")]
    Input(String),
    /// The caller cancelled the comparison.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// An output could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Runs this process's share of the comparison; `progress` hears of every trial and may
/// cancel.
pub fn run_comparison(
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<ComparisonPart, CompareError> {
    check_options(options)?;
    let scenarios = options
        .scenarios
        .iter()
        .map(|f| Scenario::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    run_comparison_of(scenarios, options, &mut Pool::default(), progress)
}

/// Runs a comparison of scenarios given as values (loaded or built in code) instead of
/// `options.scenarios`, taking models from `models` first (see [`Pool::insert`]): how a
/// caller compares models that have no SPEC string.
pub fn run_comparison_of(
    scenarios: Vec<Scenario>,
    options: &CompareOptions,
    models: &mut Pool,
    progress: &dyn Progress,
) -> Result<ComparisonPart, CompareError> {
    check_options(options)?;
    let scenarios = scenarios
        .into_iter()
        .map(|s| ScenarioAssets::load(s).map(Arc::new))
        .collect::<Result<Vec<_>, _>>()?;
    let mut cell_lists = Vec::new();
    for a in &scenarios {
        let s = &a.scenario;
        let specs = if options.models.is_empty() {
            vec![s.model.value.clone()]
        } else {
            options.models.clone()
        };
        let mut cells = Vec::new();
        for p in &options.policies {
            for m in &specs {
                cells.push(Cell::new(s, p, m, models)?);
            }
        }
        cell_lists.push(cells);
    }
    let total: usize = cell_lists.iter().map(|c| c.len() * options.trials).sum();
    let owned = options
        .shard
        .map_or(total, |sh| (0..total).filter(|&k| sh.owns(k)).count());
    progress.start("compare", owned);
    let mut base = 0;
    let mut out = Vec::new();
    for (assets, cells) in scenarios.iter().zip(&cell_lists) {
        let offset = base;
        let owns = move |k: usize| options.shard.is_none_or(|sh| sh.owns(offset + k));
        let results = run_cells(
            &RunPlan {
                assets,
                cells,
                trials: options.trials,
                owns: &owns,
            },
            progress,
        );
        let results = match results {
            Ok(r) => r,
            Err(e) => {
                progress.finish();
                return Err(e.into());
            }
        };
        base += cells.len() * options.trials;
        out.extend(cell_trials(&results, assets.scenario.task_threshold));
    }
    progress.finish();
    Ok(ComparisonPart {
        trials: options.trials,
        shard: options.shard.map_or([0, 1], |s| [s.index, s.count]),
        cells: out,
    })
}

/// The options every comparison needs: a policy and a trial.
fn check_options(options: &CompareOptions) -> Result<(), CompareError> {
    if options.policies.is_empty() {
        return Err(CompareError::Input("name at least one policy".into()));
    }
    if options.trials == 0 {
        return Err(CompareError::Input(
            "run at least one trial per cell".into(),
        ));
    }
    Ok(())
}

/// What a comparison keeps of a scenario's cell results.
pub fn cell_trials(results: &[CellResult], task_threshold: f32) -> Vec<CellTrials> {
    results
        .iter()
        .map(|r| CellTrials {
            key: r.key.clone(),
            model_name: r.model_metadata.name.clone(),
            model_version: r.model_metadata.version.clone(),
            task_threshold,
            trials: r.trials.iter().map(TrialStats::of).collect(),
        })
        .collect()
}

impl ComparisonPart {
    /// The file a shard writes into the output folder.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.json", self.shard[0], self.shard[1])
    }
}

/// Joins shards of one comparison (the same cells in the same order, each trial in exactly
/// one shard) into the whole.
pub fn merge_parts(parts: &[ComparisonPart]) -> Result<ComparisonPart, CompareError> {
    let Some(first) = parts.first() else {
        return Err(CompareError::Input("no shards to merge".into()));
    };
    let count = first.shard[1];
    let mut seen = vec![false; count];
    for p in parts {
        let same_cells = p.cells.len() == first.cells.len()
            && p.cells
                .iter()
                .zip(&first.cells)
                .all(|(a, b)| a.key == b.key);
        if p.shard[1] != count || p.trials != first.trials || !same_cells {
            return Err(CompareError::Input(format!(
                "shard {} of {} does not belong to the same comparison as shard {} of {}",
                p.shard[0], p.shard[1], first.shard[0], count
            )));
        }
        if p.shard[0] >= count || std::mem::replace(&mut seen[p.shard[0]], true) {
            return Err(CompareError::Input(format!(
                "shard {} of {count} is given twice or out of range",
                p.shard[0]
            )));
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(CompareError::Input(format!(
            "shard {missing} of {count} is missing"
        )));
    }
    let mut cells = first.cells.clone();
    for (c, cell) in cells.iter_mut().enumerate() {
        cell.trials = parts
            .iter()
            .flat_map(|p| p.cells[c].trials.iter().cloned())
            .collect();
        cell.trials.sort_by_key(|t| t.trial);
    }
    Ok(ComparisonPart {
        trials: first.trials,
        shard: [0, 1],
        cells,
    })
}

/// One row of the comparison table.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonRow {
    /// Which cell.
    #[serde(flatten)]
    pub key: CellKey,
    /// The model's reported name and version.
    pub model_name: String,
    /// Its version.
    pub model_version: String,
    /// The summary.
    #[serde(flatten)]
    pub summary: CellSummary,
}

/// The whole comparison, summarised: a row per cell and per (policy, model) overall.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// Trials per cell.
    pub trials_per_cell: usize,
    /// Per (scenario, policy, model).
    pub rows: Vec<ComparisonRow>,
    /// Per (policy, model), pooled over scenarios (scenario = "overall").
    pub overall: Vec<ComparisonRow>,
}

impl Comparison {
    /// Summarises a complete comparison.
    pub fn of(part: &ComparisonPart) -> Comparison {
        let row = |c: &CellTrials, trials: &[TrialStats], scenario: &str| ComparisonRow {
            key: CellKey {
                scenario: scenario.into(),
                ..c.key.clone()
            },
            model_name: c.model_name.clone(),
            model_version: c.model_version.clone(),
            summary: CellSummary::of(trials, c.task_threshold),
        };
        let rows = part
            .cells
            .iter()
            .map(|c| row(c, &c.trials, &c.key.scenario))
            .collect();
        let mut pooled: BTreeMap<(String, String), (Vec<TrialStats>, &CellTrials)> =
            BTreeMap::new();
        for c in &part.cells {
            let e = pooled
                .entry((c.key.policy.clone(), c.key.model.clone()))
                .or_insert_with(|| (Vec::new(), c));
            e.0.extend(c.trials.iter().cloned());
        }
        let overall = pooled
            .values()
            .map(|(trials, c)| row(c, trials, "overall"))
            .collect();
        Comparison {
            trials_per_cell: part.trials,
            rows,
            overall,
        }
    }

    /// The CSV: one row per (scenario, policy, model), overall rows last; rates as fractions.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "scenario,policy,model,trials,success_rate,success_lo,success_hi,task_success_rate,task_success_lo,task_success_hi,affordance_hit_rate,mean_plan_ms,mean_trial_ms,mean_model_ms,failures\n",
        );
        for r in self.rows.iter().chain(&self.overall) {
            let m = &r.summary;
            let _ = writeln!(
                out,
                "{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.3},{:.3},{:.3},{}",
                csv_field(&r.key.scenario),
                csv_field(&r.key.policy),
                csv_field(&r.key.model),
                m.trials,
                m.success_rate,
                m.success_lo,
                m.success_hi,
                m.task_success_rate,
                m.task_success_lo,
                m.task_success_hi,
                m.affordance_hit_rate,
                m.mean_plan_ms,
                m.mean_trial_ms,
                m.mean_model_ms,
                csv_field(&super::report::failures(&m.failures))
            );
        }
        out
    }

    /// The tables as text (per scenario, then overall).
    pub fn table(&self) -> String {
        let mut out = String::new();
        let mut current = None;
        for r in self.rows.iter().chain(&self.overall) {
            if current != Some(&r.key.scenario) {
                current = Some(&r.key.scenario);
                let _ = writeln!(
                    out,
                    "\n{}\n  {}",
                    r.key.scenario,
                    super::report::TEXT_HEADER
                );
            }
            let _ = writeln!(
                out,
                "  {}",
                super::report::text_row(&r.key.policy, &r.key.model, &r.summary)
            );
        }
        out
    }

    /// The tables in Markdown.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "# graspbed compare\n\n{} trials per cell; intervals are Wilson 95%.\n",
            self.trials_per_cell
        );
        let mut current = None;
        for r in self.rows.iter().chain(&self.overall) {
            if current != Some(&r.key.scenario) {
                current = Some(&r.key.scenario);
                let _ = write!(
                    out,
                    "\n## {}\n\n{}",
                    r.key.scenario,
                    super::report::MARKDOWN_HEADER
                );
            }
            out.push_str(&super::report::markdown_row(
                &r.key.policy,
                &r.key.model,
                &r.summary,
            ));
        }
        out.push_str("\n![task success](task_success.png)\n\n![success](success.png)\n");
        out
    }
}

/// Whether the task-success intervals of two rows are disjoint with `a` above `b`: the
/// margin a Wilson interval supports.
pub fn clearly_better(a: &CellSummary, b: &CellSummary) -> bool {
    a.task_success_lo > b.task_success_hi
}

/// Reads a shard file.
pub fn read_part(path: &Path) -> Result<ComparisonPart, CompareError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CompareError::Input(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| {
        CompareError::Input(format!("{} is not a comparison shard: {e}", path.display()))
    })
}

/// The shard files in `dirs` (files as given, folders by their `shard-*.json`).
pub fn shard_files(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, CompareError> {
    let mut out = Vec::new();
    for d in dirs {
        if d.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(d)
                .map_err(|e| CompareError::Input(format!("cannot read {}: {e}", d.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".json"))
                })
                .collect();
            files.sort();
            out.extend(files);
        } else {
            out.push(d.clone());
        }
    }
    Ok(out)
}

/// Writes a shard's share into `dir`.
pub fn write_part(part: &ComparisonPart, dir: &Path) -> Result<PathBuf, CompareError> {
    std::fs::create_dir_all(dir).map_err(|e| CompareError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let path = dir.join(part.file_name());
    let json = serde_json::to_vec(part).map_err(|e| CompareError::Write {
        path: path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&path, &json).map_err(|e| CompareError::Write {
        path: path.clone(),
        message: e.to_string(),
    })?;
    Ok(path)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
