//! `graspbed train`: PAVLM-lite from a `graspbed gen` folder (partial views and full shapes
//! together), with progress, validation metrics per epoch and atomic checkpoints.

use std::path::{Path, PathBuf};

use crate::progress::Progress;

/// What `graspbed train` was asked.
#[derive(Clone, Debug)]
pub struct TrainArgs {
    /// A `graspbed gen` folder.
    pub data: PathBuf,
    /// The weights file to write.
    pub out: PathBuf,
    /// Epochs.
    pub epochs: usize,
    /// Seed.
    pub seed: u64,
    /// Visits of each full shape per epoch.
    pub full_repeats: usize,
    /// Largest tilt off the vertical of a full shape's augmentation, degrees.
    pub full_tilt_deg: f32,
}

/// Why `graspbed train` failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainCommandError {
    /// Built without candle.
    #[error(
        "graspbed was built without the `learned` feature: rebuild with default features to train"
    )]
    NotBuilt,
    /// The dataset could not be read.
    #[error(transparent)]
    Data(#[from] super::dataset::GenError),
    /// No training samples.
    #[error("{}: no samples in the train part (is it a `graspbed gen` folder?)", .0.display())]
    Empty(PathBuf),
    /// Training failed (or was cancelled).
    #[cfg(feature = "learned")]
    #[error(transparent)]
    Train(#[from] crate::affordance::learned::train::TrainError),
}

/// Reads one part of a dataset as training clouds.
#[cfg(feature = "learned")]
pub fn training_clouds(
    data: &Path,
    part: super::dataset::Part,
) -> Result<Vec<crate::affordance::learned::train::TrainCloud>, TrainCommandError> {
    let shapes = super::dataset::read_part(data, part)?;
    Ok(shapes
        .into_iter()
        .flat_map(|s| {
            let affordances = s.meta.category.affordances().to_vec();
            s.samples
                .into_iter()
                .map(move |x| crate::affordance::learned::train::TrainCloud {
                    full: x.view_id.is_none(),
                    points: x.cloud.points,
                    labels: x.cloud.labels,
                    affordances: affordances.clone(),
                })
        })
        .collect())
}

/// Runs `graspbed train`; returns the summary to print.
#[cfg(feature = "learned")]
pub fn run_train(args: &TrainArgs, progress: &dyn Progress) -> Result<String, TrainCommandError> {
    use crate::affordance::learned::train::{TrainEvent, TrainOptions, train};
    let train_set = training_clouds(&args.data, super::dataset::Part::Train)?;
    if train_set.is_empty() {
        return Err(TrainCommandError::Empty(args.data.clone()));
    }
    let val_set = training_clouds(&args.data, super::dataset::Part::Val)?;
    let mut options = TrainOptions {
        epochs: args.epochs,
        seed: args.seed,
        full_repeats: args.full_repeats,
        full_tilt: args.full_tilt_deg.to_radians(),
        out: args.out.clone(),
        ..TrainOptions::default()
    };
    options.notes.insert(
        "command".into(),
        format!(
            "graspbed train --data {} --out {} --epochs {} --seed {} --full-repeats {} --full-tilt {}",
            args.data.display(),
            args.out.display(),
            args.epochs,
            args.seed,
            args.full_repeats,
            args.full_tilt_deg
        ),
    );
    options.notes.insert(
        "data".into(),
        format!(
            "{} training clouds, {} validation clouds",
            train_set.len(),
            val_set.len()
        ),
    );
    let started = std::time::Instant::now();
    let report = train(&train_set, &val_set, &options, progress, &mut |p| {
        if let TrainEvent::Epoch {
            epoch,
            train_loss,
            val,
            saved,
        } = p
        {
            let pct = |v: Option<f64>| v.map_or("-".into(), |x| format!("{:.2}", 100.0 * x));
            let line = match val {
                Some((partial, full)) => format!(
                    "epoch {epoch}: train loss {train_loss:.4}; val partial mAP {} AUC {} aIoU {}; full mAP {}{} ({:.0} s)",
                    pct(partial.mAP),
                    pct(partial.AUC),
                    pct(partial.aIoU),
                    pct(full.mAP),
                    if saved { "; checkpoint written" } else { "" },
                    started.elapsed().as_secs_f64()
                ),
                None => format!(
                    "epoch {epoch}: train loss {train_loss:.4}{} ({:.0} s)",
                    if saved { "; checkpoint written" } else { "" },
                    started.elapsed().as_secs_f64()
                ),
            };
            progress.note(&line);
        }
    });
    progress.finish();
    let report = report?;
    Ok(format!(
        "trained {} steps on {} clouds ({} skipped) in {:.0} s; best epoch {} written to {}",
        report.step_losses.len(),
        train_set.len() - report.skipped,
        report.skipped,
        started.elapsed().as_secs_f64(),
        report.best_epoch,
        args.out.display()
    ))
}

/// Runs `graspbed train`: this build has no learned model.
#[cfg(not(feature = "learned"))]
pub fn run_train(args: &TrainArgs, progress: &dyn Progress) -> Result<String, TrainCommandError> {
    let _: (&Path, &dyn Progress) = (&args.data, progress);
    Err(TrainCommandError::NotBuilt)
}
