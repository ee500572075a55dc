//! Pictures of a run: each cell's best and worst trial, re-run and drawn.

use std::path::Path;

use super::files::ReportError;
use crate::testbed::episode::ScenarioAssets;
use crate::testbed::runner::{Cell, CellResult, capture_trial, picture_trials};

/// Re-runs and draws the best and worst trials of every cell (see
/// [`picture_trials`](crate::testbed::runner::picture_trials)) into `dir/pictures/`; returns the files
/// written, relative to `dir`.
pub fn write_pictures(
    assets: &ScenarioAssets,
    cells: &[Cell],
    results: &[CellResult],
    dir: &Path,
) -> Result<Vec<String>, ReportError> {
    use super::figure::picture::{GraspGlyph, PictureInput, write_grasp_picture};
    let mut written = Vec::new();
    for (cell, result) in cells.iter().zip(results) {
        for (kind, trial) in picture_trials(result) {
            let Some(capture) = capture_trial(assets, cell, trial) else {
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
