//! The files of a comparison: compare.csv, compare.json, compare.md and the bar charts of
//! task success and grasp success with their Wilson intervals.

use std::path::Path;

use super::figure::chart::{Bar, BarGroup, write_bar_chart};
use crate::io::write_atomic;
use crate::testbed::compare::{CompareError, Comparison};
use crate::testbed::runner::CellSummary;

/// Writes compare.csv, compare.json, compare.md, task_success.png and success.png into
/// `dir`.
pub fn write_comparison(c: &Comparison, dir: &Path) -> Result<(), CompareError> {
    let w = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        write_atomic(&path, bytes).map_err(|e| CompareError::Write {
            path,
            message: e.to_string(),
        })
    };
    std::fs::create_dir_all(dir).map_err(|e| CompareError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    w("compare.csv", c.csv().as_bytes())?;
    let json = serde_json::to_vec_pretty(c).map_err(|e| CompareError::Write {
        path: dir.join("compare.json"),
        message: e.to_string(),
    })?;
    w("compare.json", &json)?;
    w("compare.md", c.markdown().as_bytes())?;
    for (file, title, pick) in [
        (
            "task_success.png",
            "Task success (held, contacts in the region)",
            (|m: &CellSummary| (m.task_success_rate, m.task_success_lo, m.task_success_hi))
                as fn(&CellSummary) -> (f64, f64, f64),
        ),
        ("success.png", "Grasp success (held)", |m: &CellSummary| {
            (m.success_rate, m.success_lo, m.success_hi)
        }),
    ] {
        let groups = bar_groups(c, pick);
        let path = dir.join(file);
        write_bar_chart(&path, title, "rate (Wilson 95% interval)", &groups).map_err(|e| {
            CompareError::Write {
                path,
                message: e.to_string(),
            }
        })?;
    }
    Ok(())
}

fn bar_groups(c: &Comparison, pick: fn(&CellSummary) -> (f64, f64, f64)) -> Vec<BarGroup> {
    let mut groups: Vec<BarGroup> = Vec::new();
    for r in c.rows.iter().chain(&c.overall) {
        let (value, lo, hi) = pick(&r.summary);
        let bar = Bar {
            series: format!("{} / {}", r.key.policy, r.key.model),
            value,
            lo,
            hi,
        };
        match groups.iter_mut().find(|g| g.label == r.key.scenario) {
            Some(g) => g.bars.push(bar),
            None => groups.push(BarGroup {
                label: r.key.scenario.clone(),
                bars: vec![bar],
            }),
        }
    }
    groups
}
