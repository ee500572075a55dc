//! The report folder of `graspbed run`: report.json (every trial), summary.md and, on
//! request, JUnit XML (one test case per judged scenario).

use std::path::Path;
use std::time::Duration;

use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};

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

/// JUnit XML: one test suite, one test case per judged scenario (written by quick-junit).
pub fn junit(report: &RunReport) -> String {
    let judged: Vec<&ScenarioReport> = report.scenarios.iter().filter(|s| s.judged).collect();
    let mut suite = TestSuite::new("graspbed");
    suite.set_time(seconds(judged.iter().map(|s| scenario_seconds(s)).sum()));
    for s in judged {
        let status = if s.passed() {
            TestCaseStatus::success()
        } else {
            let mut failure = TestCaseStatus::non_success(NonSuccessKind::Failure);
            failure
                .set_message(s.unmet.join("; "))
                .set_description(self_summary(s));
            failure
        };
        let mut case = TestCase::new(s.name.as_str(), status);
        case.set_classname("graspbed.scenarios")
            .set_time(seconds(scenario_seconds(s)));
        case.extra.insert("file".into(), s.file.as_str().into());
        suite.add_test_case(case);
    }
    let mut junit = Report::unnamed();
    junit.add_test_suite(suite);
    // Serialising fails only on an I/O error, and a String raises none.
    junit.to_string().expect("JUnit XML serialises into memory")
}

/// The time a scenario's trials took, s.
fn scenario_seconds(s: &ScenarioReport) -> f64 {
    s.cells
        .iter()
        .map(|c| c.summary.mean_trial_ms * c.summary.trials as f64 / 1e3)
        .sum()
}

/// `s` seconds as a duration; zero when not a finite, non-negative number of seconds.
fn seconds(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or_default()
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
