//! Runs scenarios: each (scenario, policy, model) cell over its trials, in parallel over
//! trials with rayon and in a deterministic order, then summarises the cell and checks the
//! scenario's expectations.

use std::collections::BTreeMap;
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use super::episode::{Capture, ScenarioAssets, TrialRecord, run_episode};
use super::scenario::{Expect, Scenario, ScenarioError};
use super::stats::{Z95, rate, wilson_interval};
use crate::affordance::model::{Model, ModelMetadata};
use crate::grasp::GraspPolicy;
use crate::grasp::policy::policy_from_spec;
use crate::grasp::score::TaskFailure;
use crate::progress::{Cancelled, Progress};

/// A policy and a model, by name and SPEC.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, serde::Deserialize)]
pub struct CellKey {
    /// Scenario name.
    pub scenario: String,
    /// Policy name.
    pub policy: String,
    /// Model SPEC.
    pub model: String,
}

/// The summary of one cell.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CellSummary {
    /// Trials run.
    pub trials: usize,
    /// Trials that held.
    pub held: usize,
    /// Fraction that held, with its Wilson 95% interval.
    pub success_rate: f64,
    /// Lower end.
    pub success_lo: f64,
    /// Upper end.
    pub success_hi: f64,
    /// Task successes (held, in the region).
    pub task_successes: usize,
    /// Task-success rate with its interval.
    pub task_success_rate: f64,
    /// Lower end.
    pub task_success_lo: f64,
    /// Upper end.
    pub task_success_hi: f64,
    /// Fraction of trials whose contacts landed in the region (affordance hit >= the task
    /// threshold, held or not; trials without contacts count as misses).
    pub affordance_hit_rate: f64,
    /// Mean affordance hit over the trials that touched the object.
    pub mean_affordance_hit: Option<f64>,
    /// Mean predicted hit over the trials that touched the object where it was seen.
    pub mean_predicted_hit: Option<f64>,
    /// Mean planning time, ms.
    pub mean_plan_ms: f64,
    /// Mean model time, ms.
    pub mean_model_ms: f64,
    /// Mean whole-trial time, ms.
    pub mean_trial_ms: f64,
    /// Trials per failure cause.
    pub failures: BTreeMap<String, usize>,
}

/// What a summary needs of one trial (and what a comparison shard keeps of it).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct TrialStats {
    /// Trial index.
    pub trial: usize,
    /// It held.
    pub held: bool,
    /// It was a task success.
    pub task_success: bool,
    /// Its affordance hit.
    pub affordance_hit: Option<f32>,
    /// Its predicted hit.
    pub predicted_hit: Option<f32>,
    /// Its failure cause.
    pub failure: Option<String>,
    /// Planning time, ms.
    pub plan_ms: f64,
    /// Model time, ms.
    pub model_ms: f64,
    /// Whole-trial time, ms.
    pub trial_ms: f64,
}

impl TrialStats {
    /// The stats of a full record.
    pub fn of(r: &TrialRecord) -> TrialStats {
        TrialStats {
            trial: r.trial,
            held: r.score.held,
            task_success: r.score.task_success,
            affordance_hit: r.score.affordance_hit,
            predicted_hit: r.score.predicted_hit,
            failure: r.score.failure.map(|f| f.name().to_string()),
            plan_ms: r.timings.plan_ms,
            model_ms: r.timings.model_ms,
            trial_ms: r.timings.total_ms,
        }
    }
}

impl CellSummary {
    /// Summarises `trials`, counting an affordance hit at `threshold`.
    pub fn of(trials: &[TrialStats], threshold: f32) -> CellSummary {
        let n = trials.len();
        let held = trials.iter().filter(|r| r.held).count();
        let task = trials.iter().filter(|r| r.task_success).count();
        let hits = trials
            .iter()
            .filter(|r| r.affordance_hit.is_some_and(|h| h >= threshold))
            .count();
        let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let mean_ms =
            |f: fn(&TrialStats) -> f64| mean(trials.iter().map(f).collect()).unwrap_or(0.0);
        let mut failures = BTreeMap::new();
        for r in trials {
            if let Some(f) = &r.failure {
                *failures.entry(f.clone()).or_insert(0) += 1;
            }
        }
        let (success_lo, success_hi) = wilson_interval(held, n, Z95);
        let (task_success_lo, task_success_hi) = wilson_interval(task, n, Z95);
        CellSummary {
            trials: n,
            held,
            success_rate: rate(held, n),
            success_lo,
            success_hi,
            task_successes: task,
            task_success_rate: rate(task, n),
            task_success_lo,
            task_success_hi,
            affordance_hit_rate: rate(hits, n),
            mean_affordance_hit: mean(
                trials
                    .iter()
                    .filter_map(|r| r.affordance_hit.map(f64::from))
                    .collect(),
            ),
            mean_predicted_hit: mean(
                trials
                    .iter()
                    .filter_map(|r| r.predicted_hit.map(f64::from))
                    .collect(),
            ),
            mean_plan_ms: mean_ms(|r| r.plan_ms),
            mean_model_ms: mean_ms(|r| r.model_ms),
            mean_trial_ms: mean_ms(|r| r.trial_ms),
            failures,
        }
    }

    /// The most frequent failure cause (ties: the first by name).
    pub fn main_failure(&self) -> Option<&str> {
        let mut best: Option<(&str, usize)> = None;
        for (k, &v) in &self.failures {
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((k, v));
            }
        }
        best.map(|(k, _)| k)
    }

    /// Every expectation of `expect` this summary fails, in words; empty when it passes.
    pub fn unmet(&self, expect: &Expect) -> Vec<String> {
        let mut out = Vec::new();
        let mut bound = |name: &str, value: f64, min: Option<f64>, max: Option<f64>| {
            if let Some(m) = min
                && value < m
            {
                out.push(format!("{name} {value:.3} < {m}"));
            }
            if let Some(m) = max
                && value > m
            {
                out.push(format!("{name} {value:.3} > {m}"));
            }
        };
        bound(
            "success rate",
            self.success_rate,
            expect.min_success_rate,
            expect.max_success_rate,
        );
        bound(
            "task-success rate",
            self.task_success_rate,
            expect.min_task_success_rate,
            expect.max_task_success_rate,
        );
        bound(
            "affordance-hit rate",
            self.affordance_hit_rate,
            expect.min_affordance_hit_rate,
            None,
        );
        if let Some(cause) = &expect.cause
            && self.main_failure() != Some(cause.as_str())
        {
            out.push(format!(
                "most frequent failure is {}, expected {cause}",
                self.main_failure().unwrap_or("none")
            ));
        }
        let model_errors = self
            .failures
            .get(TaskFailure::ModelError.name())
            .copied()
            .unwrap_or(0);
        if let Some(m) = expect.max_model_errors
            && model_errors > m
        {
            out.push(format!("{model_errors} model errors > {m}"));
        }
        out
    }
}

/// One cell's results.
#[derive(Clone, Debug, Serialize)]
pub struct CellResult {
    /// Which cell.
    #[serde(flatten)]
    pub key: CellKey,
    /// The model's name and version as it reported them.
    pub model_metadata: ModelMetadata,
    /// Per trial, in trial order.
    pub trials: Vec<TrialRecord>,
    /// The summary.
    pub summary: CellSummary,
}

/// A cell ready to run.
pub struct Cell {
    /// Its key.
    pub key: CellKey,
    /// The policy (shared: an outside planner is one server for the whole run).
    pub policy: Arc<dyn GraspPolicy>,
    /// The model.
    pub model: Model,
}

impl Cell {
    /// The cell of `policy` and model `spec` for `scenario`; errors name the scenario's line
    /// when the names came from it.
    pub fn new(
        scenario: &Scenario,
        policy: &str,
        spec: &str,
        pool: &mut Pool,
    ) -> Result<Cell, ScenarioError> {
        let line_of = |value: &str, located: &super::scenario::Located| {
            if located.value == value {
                located.line
            } else {
                0
            }
        };
        let field = crate::error::field;
        let policy_arc = pool.policy(policy).map_err(|message| {
            ScenarioError::invalid_at(
                &scenario.file,
                line_of(policy, &scenario.policy),
                field("policy"),
                message,
            )
        })?;
        let model = pool.get(spec).map_err(|message| {
            ScenarioError::invalid_at(
                &scenario.file,
                line_of(spec, &scenario.model),
                field("model"),
                message,
            )
        })?;
        Ok(Cell {
            key: CellKey {
                scenario: scenario.name.clone(),
                policy: policy.into(),
                model: spec.into(),
            },
            policy: policy_arc,
            model,
        })
    }

    /// A cell of any policy and any model (your own [`AffordanceModel`] as
    /// `Model::Blind(Arc::new(m))`), named in reports by the policy's name and the model's.
    ///
    /// [`AffordanceModel`]: crate::affordance::model::AffordanceModel
    pub fn custom(scenario: &Scenario, policy: Box<dyn GraspPolicy>, model: Model) -> Cell {
        Cell {
            key: CellKey {
                scenario: scenario.name.clone(),
                policy: policy.name().into(),
                model: model.metadata().name,
            },
            policy: policy.into(),
            model,
        }
    }
}

/// Runs every trial of `cell` on the scenario of `assets`, in parallel; the records come
/// back in trial order with their summary.
pub fn run_cell(
    assets: &ScenarioAssets,
    cell: &Cell,
    progress: &dyn Progress,
) -> Result<CellResult, Cancelled> {
    let trials = assets.scenario.trials;
    progress.start(&assets.scenario.name, trials);
    let results = run_cells(
        &RunPlan {
            assets,
            cells: std::slice::from_ref(cell),
            trials,
            owns: &|_| true,
        },
        progress,
    );
    progress.finish();
    Ok(results?.remove(0))
}

/// Models and policies started once per SPEC and shared by every cell that names them (an
/// external model or planner is one process for the whole run), and in-process ones (a
/// Python callable, one built in code) selected by a name.
#[derive(Default)]
pub struct Pool {
    models: BTreeMap<String, Model>,
    policies: BTreeMap<String, Arc<dyn GraspPolicy>>,
}

impl Pool {
    /// How long an outside planner started from a SPEC may take per request.
    pub const POLICY_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(30);

    /// Makes `name` select `model`: an in-process model with no SPEC string (a Python
    /// callable, a model built in code) then runs wherever a SPEC is taken, by that name.
    pub fn insert(&mut self, name: &str, model: Model) {
        self.models.insert(name.to_string(), model);
    }

    /// Whether `name` already selects a model (inserted, or a SPEC already started).
    pub fn contains(&self, name: &str) -> bool {
        self.models.contains_key(name)
    }

    /// The model of `spec`, started on first use.
    pub fn get(&mut self, spec: &str) -> Result<Model, String> {
        if let Some(m) = self.models.get(spec) {
            return Ok(m.clone());
        }
        let m = Model::from_spec(spec).map_err(|e| e.to_string())?;
        self.models.insert(spec.to_string(), m.clone());
        Ok(m)
    }

    /// Makes `name` select `policy` wherever a policy SPEC is taken.
    pub fn insert_policy(&mut self, name: &str, policy: Arc<dyn GraspPolicy>) {
        self.policies.insert(name.to_string(), policy);
    }

    /// Whether `name` already selects a policy.
    pub fn contains_policy(&self, name: &str) -> bool {
        self.policies.contains_key(name)
    }

    /// The policy of `spec` (a shipped name, `external:...`, `http://...`), started on first
    /// use with [`Pool::POLICY_TIMEOUT`].
    pub fn policy(&mut self, spec: &str) -> Result<Arc<dyn GraspPolicy>, String> {
        if let Some(p) = self.policies.get(spec) {
            return Ok(p.clone());
        }
        let p: Arc<dyn GraspPolicy> = policy_from_spec(spec, Pool::POLICY_TIMEOUT)
            .map_err(|e| e.to_string())?
            .into();
        self.policies.insert(spec.to_string(), p.clone());
        Ok(p)
    }
}

/// What to run: trial indices per cell (all of them, or a shard's share).
pub struct RunPlan<'a> {
    /// The scenario's shared assets.
    pub assets: &'a ScenarioAssets,
    /// Cells.
    pub cells: &'a [Cell],
    /// Trials per cell.
    pub trials: usize,
    /// Which (cell, trial) units this process owns, by their running index.
    pub owns: &'a (dyn Fn(usize) -> bool + Sync),
}

/// Runs every owned (cell, trial) unit of `plan` in parallel; results come back per cell in
/// trial order, whatever the thread count. `progress` hears of each trial done; once it says
/// [`Progress::cancelled`], no further trial starts and the call returns [`Cancelled`].
pub fn run_cells(plan: &RunPlan, progress: &dyn Progress) -> Result<Vec<CellResult>, Cancelled> {
    let units: Vec<(usize, usize)> = (0..plan.cells.len())
        .flat_map(|c| (0..plan.trials).map(move |t| (c, t)))
        .enumerate()
        .filter(|(k, _)| (plan.owns)(*k))
        .map(|(_, u)| u)
        .collect();
    let records: Option<Vec<(usize, TrialRecord)>> = units
        .par_iter()
        .map(|&(c, t)| {
            if progress.cancelled() {
                return None;
            }
            let cell = &plan.cells[c];
            let (record, _) = run_episode(plan.assets, cell.policy.as_ref(), &cell.model, t, false);
            progress.advance(1);
            Some((c, record))
        })
        .collect();
    let records = records.ok_or(Cancelled)?;
    let threshold = plan.assets.scenario.task_threshold;
    let mut per_cell: Vec<Vec<TrialRecord>> = plan.cells.iter().map(|_| Vec::new()).collect();
    for (c, r) in records {
        per_cell[c].push(r);
    }
    Ok(plan
        .cells
        .iter()
        .zip(per_cell)
        .map(|(cell, trials)| {
            let stats: Vec<TrialStats> = trials.iter().map(TrialStats::of).collect();
            CellResult {
                key: cell.key.clone(),
                model_metadata: cell.model.metadata(),
                summary: CellSummary::of(&stats, threshold),
                trials,
            }
        })
        .collect())
}

/// Re-runs one trial of a cell keeping its view, for a picture (trials are deterministic, so
/// it is the trial that was recorded).
pub fn capture_trial(assets: &ScenarioAssets, cell: &Cell, trial: usize) -> Option<Capture> {
    run_episode(assets, cell.policy.as_ref(), &cell.model, trial, true).1
}

/// Loads every scenario file, reporting the first that is wrong.
pub fn load_scenarios(
    files: &[std::path::PathBuf],
) -> Result<Vec<Arc<ScenarioAssets>>, ScenarioError> {
    files
        .iter()
        .map(|f| {
            Scenario::load(f)
                .and_then(ScenarioAssets::load)
                .map(Arc::new)
        })
        .collect()
}

/// Options of `graspbed run`.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Trials per scenario instead of the scenarios' own.
    pub trials: Option<usize>,
    /// Seed instead of the scenarios' own.
    pub seed: Option<u64>,
    /// Model SPEC instead of the scenarios' own.
    pub model: Option<String>,
    /// Policy instead of the scenarios' own.
    pub policy: Option<String>,
}

/// A finished run: the loaded scenarios, their cells (to re-run trials for pictures) and
/// the report.
pub struct ScenarioRun {
    /// The scenarios' assets.
    pub assets: Vec<Arc<ScenarioAssets>>,
    /// Per scenario, its cells.
    pub cells: Vec<Vec<Cell>>,
    /// The report.
    pub report: super::report::RunReport,
}

/// Why a run of scenarios stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A scenario, its assets, its policy or its model is wrong.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The caller cancelled the run.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// Runs each scenario file with its policy and model (or those of `options`) and judges its
/// expectations. Pictures are not drawn here (see [`capture_trial`]).
pub fn run_scenarios(
    files: &[std::path::PathBuf],
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<ScenarioRun, RunError> {
    let scenarios = files
        .iter()
        .map(|f| Scenario::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    run_scenarios_of(scenarios, options, progress)
}

/// Runs scenarios given as values (loaded from files or built in code, see
/// [`super::scenario::ScenarioBuilder`]) as [`run_scenarios`] does.
pub fn run_scenarios_of(
    scenarios: Vec<Scenario>,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<ScenarioRun, RunError> {
    run_scenarios_in(scenarios, options, &mut Pool::default(), progress)
}

/// Runs scenarios as [`run_scenarios_of`] does, taking models from `models` first: a model
/// put there with [`Pool::insert`] runs when `options.model` (or a scenario) names it.
pub fn run_scenarios_in(
    scenarios: Vec<Scenario>,
    options: &RunOptions,
    models: &mut Pool,
    progress: &dyn Progress,
) -> Result<ScenarioRun, RunError> {
    // Clutter scenarios have rounds, not cells: their reports come after the others'.
    let (clutter, scenarios): (Vec<_>, Vec<_>) =
        scenarios.into_iter().partition(|s| s.clutter.is_some());
    let scenarios = scenarios
        .into_iter()
        .map(|mut s| {
            if let Some(seed) = options.seed {
                s.seed = seed;
            }
            if let Some(t) = options.trials {
                s.trials = t;
            }
            ScenarioAssets::load(s).map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut all_cells = Vec::new();
    let mut reports = Vec::new();
    for assets in &scenarios {
        let s = &assets.scenario;
        let policy = options
            .policy
            .clone()
            .unwrap_or_else(|| s.policy.value.clone());
        let spec = options
            .model
            .clone()
            .unwrap_or_else(|| s.model.value.clone());
        let judged = policy == s.policy.value && spec == s.model.value;
        let cells = vec![Cell::new(s, &policy, &spec, models)?];
        progress.start(&s.name, s.trials * cells.len());
        let results = run_cells(
            &RunPlan {
                assets,
                cells: &cells,
                trials: s.trials,
                owns: &|_| true,
            },
            progress,
        );
        progress.finish();
        let results = results?;
        let unmet = if judged {
            results
                .iter()
                .flat_map(|r| r.summary.unmet(&s.expect))
                .collect()
        } else {
            Vec::new()
        };
        reports.push(scenario_report(assets, results, judged, unmet));
        all_cells.push(cells);
    }
    for s in clutter {
        reports.push(super::clutter::run_scenario(s, options, models, progress)?);
    }
    Ok(ScenarioRun {
        assets: scenarios,
        cells: all_cells,
        report: super::report::RunReport {
            graspbed: env!("CARGO_PKG_VERSION").into(),
            scenarios: reports,
        },
    })
}

/// The report of one scenario's cells.
pub fn scenario_report(
    assets: &ScenarioAssets,
    cells: Vec<CellResult>,
    judged: bool,
    unmet: Vec<String>,
) -> super::report::ScenarioReport {
    let s = &assets.scenario;
    super::report::ScenarioReport {
        name: s.name.clone(),
        file: s.file.display().to_string(),
        description: s.description.clone(),
        instruction: s.instruction.clone(),
        affordance: assets.affordance.name().to_string(),
        gripper: s.gripper.display().to_string(),
        expect: s.expect.clone(),
        judged,
        unmet,
        cells,
        pictures: Vec::new(),
        clutter: None,
    }
}

/// The trials worth a picture: the best (a task success with the highest planned rank, else
/// the first that held) and the worst (the first failure; else the lowest affordance hit).
pub fn picture_trials(result: &CellResult) -> Vec<(&'static str, usize)> {
    let t = &result.trials;
    let best = t
        .iter()
        .find(|r| r.score.task_success)
        .or_else(|| t.iter().find(|r| r.score.held))
        .map(|r| r.trial);
    let worst = t
        .iter()
        .find(|r| !r.score.task_success && r.executed.is_some())
        .or_else(|| {
            t.iter().min_by(|a, b| {
                a.score
                    .affordance_hit
                    .unwrap_or(0.0)
                    .total_cmp(&b.score.affordance_hit.unwrap_or(0.0))
            })
        })
        .map(|r| r.trial);
    let mut out = Vec::new();
    if let Some(b) = best {
        out.push(("best", b));
    }
    if let Some(w) = worst
        && Some(w) != best
    {
        out.push(("worst", w));
    }
    out
}
