//! The closed-loop verbs: `demo`, `run`, `compare` and `compare-merge`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use super::line;
use super::progress::Bar;
use crate::report;
use crate::shard::Shard;
use crate::testbed::compare::{self, CompareOptions, Comparison};
use crate::testbed::runner::RunOptions;
use crate::testbed::scenario::scenario_files;

/// `graspbed demo`.
#[derive(Args)]
pub struct DemoArgs {
    /// Trials per (policy, model) cell.
    #[arg(long, default_value_t = report::demo::DEMO_TRIALS)]
    trials: usize,
    /// Output folder.
    #[arg(long, default_value = "graspbed-demo")]
    out: PathBuf,
    /// Print the comparison as JSON.
    #[arg(long)]
    json: bool,
}

pub fn demo(a: DemoArgs, out: &mut String) -> anyhow::Result<()> {
    let demo =
        report::demo::run_demo(a.trials, &a.out, &Bar::new("trials")).context("the demo failed")?;
    if a.json {
        line(out, serde_json::to_string_pretty(&demo)?);
    } else {
        line(out, &demo);
    }
    Ok(())
}

/// `graspbed run`.
#[derive(Args)]
pub struct RunArgs {
    /// Scenario files or folders of them.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Trials per scenario (default: each scenario's own).
    #[arg(long)]
    trials: Option<usize>,
    /// Seed (default: each scenario's own).
    #[arg(long)]
    seed: Option<u64>,
    /// Model SPEC instead of the scenarios' (expectations are then not judged).
    #[arg(long)]
    model: Option<String>,
    /// Policy instead of the scenarios': centroid, random, antipodal, affordance, or an
    /// outside planner: "external:PROGRAM ARG..." or http://HOST:PORT/PATH
    /// (docs/policy-protocol.md).
    #[arg(long)]
    policy: Option<String>,
    /// Report folder: report.json, summary.md, pictures.
    #[arg(long, default_value = "graspbed-report")]
    out: PathBuf,
    /// Also write JUnit XML here.
    #[arg(long)]
    junit: Option<PathBuf>,
    /// Skip the pictures.
    #[arg(long)]
    no_pictures: bool,
}

pub fn run_scenarios(a: RunArgs, out: &mut String) -> anyhow::Result<()> {
    let files = scenario_files(&a.scenarios)?;
    let options = RunOptions {
        trials: a.trials,
        seed: a.seed,
        model: a.model,
        policy: a.policy,
    };
    let report = report::run_and_write(
        &files,
        &options,
        &a.out,
        !a.no_pictures,
        &Bar::new("trials"),
    )?;
    if let Some(j) = a.junit {
        report::write_junit(&report, &j)?;
    }
    line(out, report.table());
    line(
        out,
        format!("report: {}", a.out.join("report.json").display()),
    );
    let failed = report.failed_scenarios();
    if !failed.is_empty() {
        bail!(
            "{} scenario(s) failed their expectations: {}",
            failed.len(),
            failed.join(", ")
        );
    }
    Ok(())
}

/// `graspbed compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// Scenario files or folders of them.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Policies, comma separated: centroid, random, antipodal, affordance (use `--policy`
    /// for a SPEC with commas in it).
    #[arg(long, value_delimiter = ',', required_unless_present = "policy")]
    policies: Vec<String>,
    /// One policy, repeatable: a name or an outside planner's SPEC ("external:PROGRAM
    /// ARG...", http://HOST:PORT/PATH); taken whole, commas and all, after `--policies`.
    #[arg(long)]
    policy: Vec<String>,
    /// Model SPECs, comma separated (default: each scenario's own).
    #[arg(long, value_delimiter = ',')]
    models: Vec<String>,
    /// Trials per (scenario, policy, model) cell.
    #[arg(long, default_value_t = compare::DEFAULT_TRIALS)]
    trials: usize,
    /// Output folder.
    #[arg(long, default_value = "graspbed-compare")]
    out: PathBuf,
    /// This process's shard I/N (default: from SLURM_ARRAY_TASK_ID/COUNT or
    /// JOB_COMPLETION_INDEX with GRASPBED_SHARDS, else the whole job). A shard writes its
    /// share; join the shares with `graspbed compare-merge`.
    #[arg(long)]
    shard: Option<Shard>,
}

pub fn compare(a: CompareArgs, out: &mut String) -> anyhow::Result<()> {
    let shard = Shard::resolve(a.shard).map_err(anyhow::Error::msg)?;
    let options = CompareOptions {
        scenarios: scenario_files(&a.scenarios)?,
        policies: a.policies.into_iter().chain(a.policy).collect(),
        models: a.models,
        trials: a.trials,
        shard: shard.is_partial().then_some(shard),
    };
    let part = compare::run_comparison(&options, &Bar::new("trials"))?;
    if shard.is_partial() {
        let file = compare::write_part(&part, &a.out)?;
        line(
            out,
            format!(
                "shard {shard} written to {}: join the shards with `graspbed compare-merge {}`",
                file.display(),
                a.out.display()
            ),
        );
        return Ok(());
    }
    write_comparison(out, &Comparison::of(&part), &a.out)
}

/// `graspbed compare-merge`.
#[derive(Args)]
pub struct CompareMergeArgs {
    /// Shard files or the folders holding them.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "graspbed-compare")]
    out: PathBuf,
}

pub fn compare_merge(a: CompareMergeArgs, out: &mut String) -> anyhow::Result<()> {
    let parts = compare::shard_files(&a.shards)?
        .iter()
        .map(|f| compare::read_part(f))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = compare::merge_parts(&parts)?;
    write_comparison(out, &Comparison::of(&merged), &a.out)
}

/// Writes a comparison's files into `dir` and prints its tables.
fn write_comparison(out: &mut String, c: &Comparison, dir: &Path) -> anyhow::Result<()> {
    report::write_comparison(c, dir)?;
    line(out, c.table());
    line(
        out,
        format!(
            "written: {}/compare.{{csv,json,md}}, task_success.png, success.png",
            dir.display()
        ),
    );
    Ok(())
}
