//! What runs write to disk: the report folder of `graspbed run` (report.json, summary.md,
//! JUnit XML, pictures), the files of a comparison (CSV, JSON, Markdown, bar charts), the
//! demo's folder, and the figures they draw ([`figure`]). Everything here takes the values the
//! [`crate::testbed`] layer returns; nothing here runs a trial except to redraw one.

pub mod compare;
pub mod demo;
pub mod figure;
pub mod files;
pub mod pictures;

use std::path::Path;

pub use compare::write_comparison;
pub use files::{ReportError, write_junit, write_run_report};
pub use pictures::write_pictures;

use crate::progress::Progress;
use crate::testbed::report::RunReport;
use crate::testbed::runner::{RunOptions, ScenarioRun, run_scenarios};

/// `graspbed run`: runs the scenario files, draws the pictures (unless `pictures` is false)
/// and writes the report folder `dir`; returns the report.
pub fn run_and_write(
    files: &[std::path::PathBuf],
    options: &RunOptions,
    dir: &Path,
    pictures: bool,
    progress: &dyn Progress,
) -> anyhow::Result<RunReport> {
    let ScenarioRun {
        assets,
        cells,
        mut report,
    } = run_scenarios(files, options, progress)?;
    if pictures {
        for ((a, cells), s) in assets.iter().zip(&cells).zip(&mut report.scenarios) {
            s.pictures = write_pictures(a, cells, &s.cells, dir)?;
        }
    }
    write_run_report(&report, dir)?;
    Ok(report)
}
