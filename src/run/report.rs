//! What `graspbed run` writes: report.json (every trial), summary.md, JUnit XML (one test
//! case per scenario, judged against its [expect] block) and the summary table it prints.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::runner::CellResult;
use super::scenario::Expect;
use crate::io::write_atomic;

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

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct ReportError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| ReportError {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
    }
    write_atomic(path, bytes).map_err(|e| ReportError {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

impl RunReport {
    /// Writes report.json and summary.md into `dir`.
    pub fn write_dir(&self, dir: &Path) -> Result<(), ReportError> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| ReportError {
            path: "report.json".into(),
            message: e.to_string(),
        })?;
        write(&dir.join("report.json"), &json)?;
        write(&dir.join("summary.md"), self.markdown().as_bytes())
    }

    /// Writes the JUnit XML to `path`.
    pub fn write_junit(&self, path: &Path) -> Result<(), ReportError> {
        write(path, self.junit().as_bytes())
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

    /// JUnit XML: one test suite, one test case per judged scenario.
    pub fn junit(&self) -> String {
        let judged: Vec<&ScenarioReport> = self.scenarios.iter().filter(|s| s.judged).collect();
        let failures = judged.iter().filter(|s| !s.passed()).count();
        let time: f64 = judged
            .iter()
            .flat_map(|s| &s.cells)
            .map(|c| c.summary.mean_trial_ms * c.summary.trials as f64 / 1e3)
            .sum();
        let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let _ = writeln!(
            out,
            "<testsuites tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"graspbed\" tests=\"{}\" failures=\"{failures}\" errors=\"0\" time=\"{time:.3}\">",
            judged.len(),
            judged.len()
        );
        for s in judged {
            let t: f64 = s
                .cells
                .iter()
                .map(|c| c.summary.mean_trial_ms * c.summary.trials as f64 / 1e3)
                .sum();
            let _ = write!(
                out,
                "    <testcase classname=\"graspbed.scenarios\" name=\"{}\" file=\"{}\" time=\"{t:.3}\"",
                xml(&s.name),
                xml(&s.file)
            );
            if s.passed() {
                out.push_str("/>\n");
            } else {
                let _ = writeln!(
                    out,
                    ">\n      <failure message=\"{}\">{}</failure>\n    </testcase>",
                    xml(&s.unmet.join("; ")),
                    xml(&self_summary(s))
                );
            }
        }
        out.push_str("  </testsuite>\n</testsuites>\n");
        out
    }
}

fn self_summary(s: &ScenarioReport) -> String {
    s.cells
        .iter()
        .map(|c| {
            format!(
                "{} / {}: success {:.2}, task success {:.2}, affordance hit {:.2}, failures {}",
                c.key.policy,
                c.key.model,
                c.summary.success_rate,
                c.summary.task_success_rate,
                c.summary.affordance_hit_rate,
                failures(&c.summary.failures)
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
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

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Re-runs and draws the best and worst trials of every cell (see
/// [`picture_trials`](super::runner::picture_trials)) into `dir/pictures/`; returns the files
/// written, relative to `dir`.
pub fn write_pictures(
    assets: &super::episode::ScenarioAssets,
    cells: &[super::runner::Cell],
    results: &[super::runner::CellResult],
    dir: &Path,
) -> Result<Vec<String>, ReportError> {
    use super::picture::{GraspGlyph, PictureInput, write_grasp_picture};
    let mut written = Vec::new();
    for (cell, result) in cells.iter().zip(results) {
        for (kind, trial) in super::runner::picture_trials(result) {
            let Some(capture) = super::runner::capture_trial(assets, cell, trial) else {
                continue;
            };
            let record = &result.trials[trial];
            let outcome = record
                .score
                .failure
                .map_or("task success".to_string(), |f| f.name().to_string());
            let caption = format!(
                "{} | {} / {} | trial {trial}: {outcome}, affordance hit {}",
                assets.scenario.name,
                cell.key.policy,
                cell.key.model,
                record
                    .score
                    .affordance_hit
                    .map_or("-".to_string(), |h| format!("{h:.2}"))
            );
            let grasp = capture.grasp.as_ref().map(|g| GraspGlyph {
                tcp: g.grasp.tcp,
                width: g.grasp.width.unwrap_or(assets.geometry.max_opening),
                finger_length: assets.geometry.tip_reach + assets.geometry.pad_depth,
                held: capture.held,
            });
            let name = format!(
                "pictures/{}_{}_{}_{kind}.png",
                file_part(&assets.scenario.name),
                file_part(&cell.key.policy),
                file_part(&cell.key.model)
            );
            let path = dir.join(&name);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(|e| ReportError {
                    path: parent.display().to_string(),
                    message: e.to_string(),
                })?;
            }
            write_grasp_picture(
                &path,
                &PictureInput {
                    frame: &capture.frame,
                    target: capture.target,
                    scored_points: &capture.scored,
                    grasp,
                    contacts: &capture.contacts,
                    caption: &caption,
                },
            )
            .map_err(|e| ReportError {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            written.push(name);
        }
    }
    Ok(written)
}

/// A name safe in a file name: letters, digits, `-` and `_`, at most 40 characters.
fn file_part(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '-'
            }
        })
        .take(40)
        .collect()
}
