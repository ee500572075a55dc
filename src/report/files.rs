//! The report folder of `graspbed run`: report.json (every trial), summary.md and, on
//! request, JUnit XML (one test case per judged scenario).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::write_atomic;
use crate::testbed::report::{RunReport, ScenarioReport, failures};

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

/// Writes report.json and summary.md of `report` into `dir`.
pub fn write_run_report(report: &RunReport, dir: &Path) -> Result<(), ReportError> {
    let json = serde_json::to_vec_pretty(report).map_err(|e| ReportError {
        path: "report.json".into(),
        message: e.to_string(),
    })?;
    write(&dir.join("report.json"), &json)?;
    write(&dir.join("summary.md"), report.markdown().as_bytes())
}

/// Writes the JUnit XML of `report` to `path`.
pub fn write_junit(report: &RunReport, path: &Path) -> Result<(), ReportError> {
    write(path, junit(report).as_bytes())
}

/// JUnit XML: one test suite, one test case per judged scenario.
pub fn junit(report: &RunReport) -> String {
    let judged: Vec<&ScenarioReport> = report.scenarios.iter().filter(|s| s.judged).collect();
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

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
