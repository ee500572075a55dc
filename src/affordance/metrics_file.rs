//! `graspbed metrics`: the benchmark's metrics of predictions stored in a JSON file.

use std::path::Path;

use serde::Deserialize;

use crate::affordance::metrics::{IouThresholds, MetricsError, MetricsReport, Sample, evaluate};

/// The input file: one row of ground truth and one of predictions per sample, and the
/// sample's label. Rows may differ in length between samples.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsInput {
    /// Ground-truth soft scores per point.
    pub gt: Vec<Vec<f64>>,
    /// Predicted scores per point.
    pub pred: Vec<Vec<f64>>,
    /// The label of each sample.
    pub labels: Vec<String>,
}

crate::error::file_error!(
    /// Why the file could not be evaluated.
    MetricsFileError
);

/// Reads `path` and evaluates it.
pub fn metrics_file(
    path: &Path,
    paper_thresholds: bool,
) -> Result<MetricsReport, MetricsFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| MetricsFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let input: MetricsInput = serde_json::from_str(&text).map_err(|e| MetricsFileError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let invalid = |message: String| MetricsFileError::invalid(path, "", message);
    if input.gt.len() != input.pred.len() || input.gt.len() != input.labels.len() {
        return Err(invalid(format!(
            "{} gt rows, {} pred rows and {} labels: one of each per sample",
            input.gt.len(),
            input.pred.len(),
            input.labels.len()
        )));
    }
    let samples: Vec<Sample> = input
        .gt
        .iter()
        .zip(&input.pred)
        .zip(&input.labels)
        .map(|((gt, pred), label)| Sample { label, gt, pred })
        .collect();
    let thresholds = if paper_thresholds {
        IouThresholds::Paper100
    } else {
        IouThresholds::Code20
    };
    evaluate(&samples, thresholds).map_err(|e: MetricsError| invalid(e.to_string()))
}
