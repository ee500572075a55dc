//! What a run of scenarios returns: per scenario its cells' records and summaries, the
//! verdict against its [expect] block, and the summary tables as text and Markdown. Writing
//! them to disk (report.json, summary.md, JUnit, pictures) is [`crate::report`]'s job.

use std::fmt::Write as _;

use serde::Serialize;

use super::runner::CellResult;
use super::scenario::Expect;
/// One scenario's part of a run.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioReport {
    /// Scenario name.
    pub name: String,
    /// Its file.
    pub file: String,
    /// What it tests.
    pub description: String,
    /// The instruction.
    pub instruction: String,
    /// The affordance scored.
    pub affordance: String,
    /// The gripper folder.
    pub gripper: String,
    /// The expectations.
    pub expect: Expect,
    /// Whether the expectations were checked (a run with other policies or models than the
    /// scenario's does not judge them).
    pub judged: bool,
    /// Expectations not met (empty when it passed).
    pub unmet: Vec<String>,
    /// Per (policy, model) cell.
    pub cells: Vec<CellResult>,
    /// Pictures written, relative to the report folder.
    pub pictures: Vec<String>,
    /// A clutter scenario's rates (it has no cells).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clutter: Option<super::clutter::ClutterSummary>,
}

impl ScenarioReport {
    /// Judged and every expectation met (or not judged).
    pub fn passed(&self) -> bool {
        self.unmet.is_empty()
    }
}

/// A whole run.
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    /// graspbed's version.
    pub graspbed: String,
    /// The scenarios.
    pub scenarios: Vec<ScenarioReport>,
}

impl RunReport {
    /// The names of the scenarios that failed their expectations.
    pub fn failed_scenarios(&self) -> Vec<&str> {
        self.scenarios
            .iter()
            .filter(|s| !s.passed())
            .map(|s| s.name.as_str())
            .collect()
    }

    /// The summary table as text, one row per cell.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "{:<24} {}", "scenario", TEXT_HEADER);
        for s in &self.scenarios {
            for c in &s.cells {
                let _ = writeln!(
                    out,
                    "{:<24} {}",
                    truncate(&s.name, 24),
                    text_row(&c.key.policy, &c.key.model, &c.summary)
                );
            }
            if let Some(c) = &s.clutter {
                let _ = writeln!(
                    out,
                    "{:<24} clutter: {}",
                    truncate(&s.name, 24),
                    c.one_line()
                );
            }
            if s.judged {
                let verdict = if s.passed() {
                    "PASS".to_string()
                } else {
                    format!("FAIL: {}", s.unmet.join("; "))
                };
                let _ = writeln!(out, "  {} -> {verdict}", s.name);
            }
        }
        out
    }

    /// summary.md: the table per scenario, the verdicts and the pictures.
    pub fn markdown(&self) -> String {
        let mut out = String::from("# graspbed run\n\n");
        for s in &self.scenarios {
            let _ = writeln!(out, "## {}\n\n{}\n", s.name, s.description);
            let _ = writeln!(
                out,
                "Instruction: \"{}\" (affordance `{}`), gripper `{}`.\n",
                s.instruction, s.affordance, s.gripper
            );
            out.push_str(MARKDOWN_HEADER);
            for c in &s.cells {
                out.push_str(&markdown_row(&c.key.policy, &c.key.model, &c.summary));
            }
            if let Some(c) = &s.clutter {
                let _ = writeln!(out, "\nClutter removal:\n\n{}", c.markdown_table());
            }
            if s.judged {
                if s.passed() {
                    out.push_str("\n**PASS**\n");
                } else {
                    let _ = writeln!(out, "\n**FAIL**: {}", s.unmet.join("; "));
                }
            }
            for p in &s.pictures {
                let _ = writeln!(out, "\n![{p}]({p})");
            }
            out.push('\n');
        }
        out
    }
}

/// The columns of the text tables after the scenario.
pub const TEXT_HEADER: &str = "policy      model                  trials    success [95% CI]       task [95% CI]  aff.hit  plan ms  trial ms  failures";

/// One cell's row of the text tables (after the scenario).
pub fn text_row(policy: &str, model: &str, m: &super::runner::CellSummary) -> String {
    format!(
        "{:<11} {:<22} {:>6} {:>5.2} [{:.2}, {:.2}] {:>5.2} [{:.2}, {:.2}] {:>8.2} {:>8.1} {:>9.1}  {}",
        policy,
        truncate(model, 22),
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
        failures(&m.failures)
    )
}

/// The header of the Markdown tables.
pub const MARKDOWN_HEADER: &str = "| policy | model | trials | success | 95% CI | task success | 95% CI | affordance hit | plan ms | trial ms | failures |\n|---|---|---:|---:|---|---:|---|---:|---:|---:|---|\n";

/// One cell's row of the Markdown tables, with its line end.
pub fn markdown_row(policy: &str, model: &str, m: &super::runner::CellSummary) -> String {
    format!(
        "| {} | {} | {} | {:.2} | [{:.2}, {:.2}] | {:.2} | [{:.2}, {:.2}] | {:.2} | {:.1} | {:.1} | {} |\n",
        policy,
        model,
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
        failures(&m.failures)
    )
}

/// `Cause xN, ...` or `-`.
pub fn failures(f: &std::collections::BTreeMap<String, usize>) -> String {
    if f.is_empty() {
        return "-".into();
    }
    f.iter()
        .map(|(k, v)| format!("{k} x{v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('~');
        t
    }
}
