//! `graspbed eval-affordance`: a model over a generated dataset, scored with the benchmark's
//! metrics in PAVLM's table layout (full shapes and partial views).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::progress::{Cancelled, Progress};
use serde::Serialize;

use super::dataset::{GenError, Part, read_part};
use crate::affordance::instruction::template_question;
use crate::affordance::metrics::{IouThresholds, MetricsReport, Sample, evaluate};
use crate::affordance::model::{GroundTruth, Model, ModelInput};

/// The result of an evaluation, as `--out` writes it (fractions, not x100).
#[derive(Debug, Serialize)]
pub struct EvalReport {
    /// The model's name.
    pub model: String,
    /// The dataset folder.
    pub data: PathBuf,
    /// Full shapes.
    pub full: MetricsReport,
    /// Partial views.
    pub partial: MetricsReport,
    /// Predictions that failed or were invalid (counted, not scored).
    pub errors: usize,
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The dataset could not be read.
    #[error(transparent)]
    Data(#[from] GenError),
    /// The dataset has no sample in that part.
    #[error("{}: no samples in the {part} part (is it a `graspbed gen` folder?)", data.display())]
    Empty {
        /// The folder.
        data: PathBuf,
        /// The part.
        part: &'static str,
    },
    /// Metrics could not be computed.
    #[error("{0}")]
    Metrics(String),
    /// The caller cancelled the evaluation.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// One scored prediction.
struct Scored {
    full: bool,
    label: &'static str,
    gt: Vec<f64>,
    pred: Vec<f64>,
}

/// Runs `model` on every sample of `part` of the dataset in `data`, once per label of the
/// sample's class (the instruction is the benchmark's question for it). `progress` hears of
/// every prediction and may cancel ([`EvalError::Cancelled`]).
pub fn eval_affordance(
    model: &Model,
    data: &Path,
    part: Part,
    progress: &dyn Progress,
) -> Result<EvalReport, EvalError> {
    let shapes = read_part(data, part)?;
    let jobs: Vec<(
        &super::dataset::DatasetShape,
        &super::dataset::LoadedSample,
        crate::asset::Affordance,
    )> = shapes
        .iter()
        .flat_map(|s| {
            s.samples.iter().flat_map(move |x| {
                s.meta
                    .category
                    .affordances()
                    .iter()
                    .map(move |a| (s, x, *a))
            })
        })
        .collect();
    if jobs.is_empty() {
        return Err(EvalError::Empty {
            data: data.to_path_buf(),
            part: part.name(),
        });
    }
    let errors = AtomicUsize::new(0);
    progress.start("predictions", jobs.len());
    let rows: Option<Vec<Option<Scored>>> = jobs
        .par_iter()
        .map(|(shape, sample, label)| {
            if progress.cancelled() {
                return None;
            }
            let instruction = template_question(shape.meta.category, *label);
            let cloud = &sample.cloud;
            let input = ModelInput {
                points: &cloud.points,
                normals: Some(&cloud.normals),
                instruction: &instruction,
                label: None,
            };
            let truth = GroundTruth {
                labels: &cloud.labels,
                free: None,
            };
            let result = model.predict(&input, &truth);
            progress.advance(1);
            Some(match result {
                Ok(pred) => {
                    let gt = cloud
                        .labels
                        .iter()
                        .map(|l| l[label.channel()] as f64)
                        .collect();
                    Some(Scored {
                        full: sample.view_id.is_none(),
                        label: label.name(),
                        gt,
                        pred: pred.into_iter().map(f64::from).collect(),
                    })
                }
                Err(_) => {
                    errors.fetch_add(1, Ordering::Relaxed);
                    None
                }
            })
        })
        .collect();
    progress.finish();
    let rows = rows.ok_or(EvalError::Cancelled(Cancelled))?;
    let report = |full: bool| -> Result<MetricsReport, EvalError> {
        let samples: Vec<Sample> = rows
            .iter()
            .flatten()
            .filter(|r| r.full == full)
            .map(|r| Sample {
                label: r.label,
                gt: &r.gt,
                pred: &r.pred,
            })
            .collect();
        evaluate(&samples, IouThresholds::Code20).map_err(|e| EvalError::Metrics(e.to_string()))
    };
    Ok(EvalReport {
        model: model.metadata().name,
        data: data.to_path_buf(),
        full: report(true)?,
        partial: report(false)?,
        errors: errors.into_inner(),
    })
}

impl EvalReport {
    /// PAVLM's table: rows full shape and partial, columns mAP, AUC, aIoU, MSE (x100), then the
    /// per-label breakdown.
    pub fn to_table(&self) -> String {
        use std::fmt::Write;
        let pct = |v: Option<f64>| v.map_or("   -  ".to_string(), |x| format!("{:6.2}", 100.0 * x));
        let mut s = String::new();
        let _ = writeln!(
            s,
            "model `{}` on {} ({} failed predictions)",
            self.model,
            self.data.display(),
            self.errors
        );
        let _ = writeln!(
            s,
            "{:<12} {:>6} {:>6} {:>6} {:>6}",
            "setting", "mAP", "AUC", "aIoU", "MSE"
        );
        for (name, r) in [("full shape", &self.full), ("partial", &self.partial)] {
            let _ = writeln!(
                s,
                "{:<12} {} {} {} {}",
                name,
                pct(r.mAP),
                pct(r.AUC),
                pct(r.aIoU),
                pct(r.MSE)
            );
        }
        for (name, r) in [("full shape", &self.full), ("partial", &self.partial)] {
            let _ = writeln!(s, "\n{name}, per label:");
            for (label, m) in &r.per_label {
                let _ = writeln!(
                    s,
                    "  {:<12} {} {} {} {}  ({} samples)",
                    label,
                    pct(m.AP),
                    pct(m.AUC),
                    pct(m.aIoU),
                    pct(m.MSE),
                    m.n_samples
                );
            }
        }
        s
    }
}
