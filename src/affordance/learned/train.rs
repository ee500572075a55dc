//! Training PAVLM-lite: AdamW on BCE + Dice over (cloud, label) examples, every label of each
//! cloud's category decoded from one encoder pass, rotation augmentation (about z, and full
//! shapes optionally tilted), validation metrics per epoch and an atomically written
//! checkpoint of the best epoch so far. Deterministic
//! from the seed on a given machine: the initialisation, the shuffles, the point subsets and
//! the rotations all draw from seeded ChaCha streams.

use std::collections::BTreeMap;
use std::path::PathBuf;

use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::network::{Batch, CloudRef, Config, Network, about_z, fresh, loss, tilted};
use super::predictor::geometric_prior;
use super::prepare::{Patches, patches};
use super::weights::{self, MODEL_NAME, WeightsError, WeightsInfo};
use crate::affordance::metrics::{IouThresholds, MetricsReport, Sample, evaluate};
use crate::asset::label::Affordance;

/// One training or validation cloud: normalised points, their 18 ground-truth scores, and the
/// labels its category has (the instructions asked of it).
#[derive(Clone, Debug)]
pub struct TrainCloud {
    /// Normalised points.
    pub points: Vec<[f32; 3]>,
    /// Soft ground truth per point.
    pub labels: Vec<[f32; 18]>,
    /// The labels to train and validate on.
    pub affordances: Vec<Affordance>,
    /// A full shape (true) or a partial view.
    pub full: bool,
}

/// How to train.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Passes over the training clouds.
    pub epochs: usize,
    /// Seed of the initialisation and of every random choice.
    pub seed: u64,
    /// Clouds per step.
    pub batch: usize,
    /// Points scored per cloud per step (a random subset; the patches use the whole cloud).
    pub points: usize,
    /// Visits of each full shape per epoch (partial views are visited once): a `graspbed
    /// gen` dataset holds one full shape per `views x poses` partial views.
    pub full_repeats: usize,
    /// Largest tilt off the vertical, radians, of the rotation that augments a full shape
    /// (0: rotations about z only). Partial views are always turned about z alone: they are
    /// gravity-aligned views of an object in a stable pose, as the camera sees it in the loop,
    /// while a full shape sits in its model's upright frame, and tilting it shows the network
    /// the whole object in the orientations the partial views do not cover. The geometric
    /// prior is computed on the upright cloud and travels with its points.
    pub full_tilt: f32,
    /// Peak AdamW learning rate (cosine-decayed to 5 % of it).
    pub learning_rate: f64,
    /// The architecture.
    pub config: Config,
    /// Stop after this many steps in total (short runs and tests).
    pub max_steps: Option<usize>,
    /// Where the checkpoint goes.
    pub out: PathBuf,
    /// Recorded in the weights' metadata (the command, the data).
    pub notes: BTreeMap<String, String>,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            epochs: 20,
            seed: 0,
            batch: 8,
            points: 1024,
            full_repeats: 1,
            full_tilt: 0.0,
            learning_rate: 1e-3,
            config: Config::default(),
            max_steps: None,
            out: PathBuf::from(super::SHIPPED_WEIGHTS),
            notes: BTreeMap::new(),
        }
    }
}

/// What training reports as it goes, beyond the step count.
#[derive(Debug)]
pub enum TrainEvent<'a> {
    /// Before the first step.
    Start {
        /// Steps per epoch.
        steps_per_epoch: usize,
        /// Epochs.
        epochs: usize,
    },
    /// After each step.
    Step {
        /// Epoch, from 1.
        epoch: usize,
        /// Loss of the step's batch.
        loss: f32,
    },
    /// After each epoch.
    Epoch {
        /// Epoch, from 1.
        epoch: usize,
        /// Mean training loss over its steps.
        train_loss: f64,
        /// Validation metrics on partial views and full shapes (when there is validation data).
        val: Option<(&'a MetricsReport, &'a MetricsReport)>,
        /// True when this epoch's weights were written as the checkpoint.
        saved: bool,
    },
}

/// The record of a run.
#[derive(Clone, Debug)]
pub struct TrainReport {
    /// Loss of every step.
    pub step_losses: Vec<f32>,
    /// Mean loss per epoch.
    pub epoch_losses: Vec<f64>,
    /// Validation partial-view mAP per epoch.
    pub val_map: Vec<Option<f64>>,
    /// The epoch whose weights are in the checkpoint.
    pub best_epoch: usize,
    /// Training clouds left out for having fewer points than patches.
    pub skipped: usize,
}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Nothing to train on.
    #[error("no training cloud with at least {0} points and a label to learn")]
    NoData(usize),
    /// A bad option.
    #[error("{0}")]
    Options(String),
    /// candle failed.
    #[error("training failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// The checkpoint could not be written.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// The caller cancelled training (the last checkpoint written stays).
    #[error(transparent)]
    Cancelled(#[from] crate::progress::Cancelled),
}

/// Scores `clouds` with `network` (inference mode) and computes the benchmark's metrics for
/// the partial views and the full shapes.
pub fn validate(
    network: &Network,
    clouds: &[TrainCloud],
) -> Result<(MetricsReport, MetricsReport), TrainError> {
    let mut rows: Vec<(bool, &'static str, Vec<f64>, Vec<f64>)> = Vec::new();
    for c in clouds {
        let preds = super::predictor::predict_with(network, &c.points, &c.affordances)
            .map_err(|e| TrainError::Options(e.to_string()))?;
        for (a, p) in c.affordances.iter().zip(preds) {
            let gt = c.labels.iter().map(|l| l[a.channel()] as f64).collect();
            rows.push((c.full, a.name(), gt, p.into_iter().map(f64::from).collect()));
        }
    }
    let report = |full: bool| {
        let samples: Vec<Sample> = rows
            .iter()
            .filter(|r| r.0 == full)
            .map(|r| Sample {
                label: r.1,
                gt: &r.2,
                pred: &r.3,
            })
            .collect();
        evaluate(&samples, IouThresholds::Code20).map_err(|e| TrainError::Options(e.to_string()))
    };
    Ok((report(false)?, report(true)?))
}

/// Trains from `seed` on `train`, validating on `val` after each epoch, and writes the best
/// epoch's weights (by validation partial-view mAP; the last epoch without validation data)
/// to `options.out`. `progress` counts steps and may cancel between them; `events` hears of
/// each step's loss and each epoch's validation.
pub fn train(
    train: &[TrainCloud],
    val: &[TrainCloud],
    options: &TrainOptions,
    progress: &dyn crate::progress::Progress,
    events: &mut dyn FnMut(TrainEvent),
) -> Result<TrainReport, TrainError> {
    let cfg = &options.config;
    cfg.check().map_err(TrainError::Options)?;
    if options.batch == 0 || options.points == 0 || options.epochs == 0 || options.full_repeats == 0
    {
        return Err(TrainError::Options(
            "epochs, batch, points and full repeats must be at least 1".into(),
        ));
    }
    if !(0.0..=std::f32::consts::PI + 1e-6).contains(&options.full_tilt) {
        return Err(TrainError::Options(format!(
            "the full shapes' tilt must be between 0 and 180 degrees, not {}",
            options.full_tilt.to_degrees()
        )));
    }
    let min_points = cfg.centres.max(cfg.neighbours);
    let usable: Vec<&TrainCloud> = train
        .iter()
        .filter(|c| {
            c.points.len() >= min_points
                && c.labels.len() == c.points.len()
                && !c.affordances.is_empty()
        })
        .collect();
    let skipped = train.len() - usable.len();
    if usable.is_empty() {
        return Err(TrainError::NoData(min_points));
    }
    // Patches depend only on the cloud's shape (a rotation changes no distance, so FPS, kNN
    // and IDW give the same patches), so they are computed once.
    let cached: Vec<Patches> = usable.iter().map(|c| patches(&c.points, cfg)).collect();
    // So is the geometric prior, per cloud and label: it is invariant to rotations about z,
    // and a tilted full shape keeps its upright cloud's prior.
    let priors: Vec<Vec<Vec<f32>>> = usable
        .iter()
        .map(|c| {
            if cfg.geometric_prior {
                c.affordances
                    .iter()
                    .map(|&a| geometric_prior(&c.points, a))
                    .collect()
            } else {
                Vec::new()
            }
        })
        .collect();

    let (map, network) = fresh(cfg)?;
    weights::seeded_init(&map, options.seed)?;
    let mut opt = AdamW::new(
        map.all_vars(),
        ParamsAdamW {
            lr: options.learning_rate,
            weight_decay: 1e-4,
            ..ParamsAdamW::default()
        },
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x7261_696e_5f64_6174);
    // One epoch's visits: every partial view once, every full shape `full_repeats` times.
    let visits: Vec<usize> = (0..usable.len())
        .flat_map(|i| {
            let n = if usable[i].full {
                options.full_repeats
            } else {
                1
            };
            std::iter::repeat_n(i, n)
        })
        .collect();
    let steps_per_epoch = visits.len().div_ceil(options.batch);
    let total_steps = options
        .max_steps
        .unwrap_or(usize::MAX)
        .min(steps_per_epoch * options.epochs);
    progress.start("steps", total_steps);
    events(TrainEvent::Start {
        steps_per_epoch,
        epochs: options.epochs,
    });
    let mut report = TrainReport {
        step_losses: Vec::new(),
        epoch_losses: Vec::new(),
        val_map: Vec::new(),
        best_epoch: 0,
        skipped,
    };
    let mut best = f64::NEG_INFINITY;
    let mut step = 0usize;
    let mut history = Vec::new();
    'epochs: for epoch in 1..=options.epochs {
        let mut order = visits.clone();
        shuffle(&mut order, &mut rng);
        let mut losses = Vec::new();
        for chunk in order.chunks(options.batch) {
            if progress.cancelled() {
                return Err(crate::progress::Cancelled.into());
            }
            if step >= total_steps {
                break;
            }
            let lr = cosine(options.learning_rate, step, total_steps);
            opt.set_learning_rate(lr);
            let mut ids = Vec::with_capacity(chunk.len());
            let mut examples = Vec::new();
            let mut targets = Vec::new();
            let mut rotation = Vec::with_capacity(chunk.len());
            let mut prior = Vec::new();
            for (b, &ci) in chunk.iter().enumerate() {
                let cloud = usable[ci];
                let subset = subset(cloud.points.len(), options.points, &mut rng);
                for (k, a) in cloud.affordances.iter().enumerate() {
                    examples.push((b, a.channel()));
                    targets.extend(subset.iter().map(|&i| cloud.labels[i][a.channel()]));
                    if let Some(p) = priors[ci].get(k) {
                        prior.extend(subset.iter().map(|&i| p[i]));
                    }
                }
                ids.push(subset);
                let yaw = rng.random_range(0.0..std::f32::consts::TAU);
                rotation.push(if cloud.full && options.full_tilt > 0.0 {
                    let heading = rng.random_range(0.0..std::f32::consts::TAU);
                    let angle = rng.random_range(0.0..=options.full_tilt);
                    tilted(yaw, heading, angle)
                } else {
                    about_z(yaw)
                });
            }
            let clouds: Vec<CloudRef> = chunk
                .iter()
                .zip(&ids)
                .map(|(&ci, s)| (&cached[ci], usable[ci].points.as_slice(), s.as_slice()))
                .collect();
            let batch = Batch::new(
                &clouds,
                &examples,
                &rotation,
                cfg.geometric_prior.then_some(prior),
            )?;
            let targets =
                Tensor::from_vec(targets, (examples.len(), options.points), &Device::Cpu)?;
            let logits = network.forward(&batch, true)?;
            let l = loss(&logits, &targets)?;
            opt.backward_step(&l)?;
            let value = l.to_scalar::<f32>()?;
            if !value.is_finite() {
                return Err(TrainError::Options(format!(
                    "the loss became {value} at step {step}: lower the learning rate"
                )));
            }
            losses.push(value);
            report.step_losses.push(value);
            step += 1;
            progress.advance(1);
            events(TrainEvent::Step { epoch, loss: value });
        }
        let train_loss = losses.iter().map(|&x| x as f64).sum::<f64>() / losses.len().max(1) as f64;
        report.epoch_losses.push(train_loss);
        let metrics = if val.is_empty() {
            None
        } else {
            Some(validate(&network, val)?)
        };
        let score = metrics
            .as_ref()
            .and_then(|(partial, _)| partial.mAP)
            .unwrap_or(epoch as f64 - 1e9);
        report.val_map.push(metrics.as_ref().and_then(|m| m.0.mAP));
        history.push(format!(
            "epoch {epoch}: loss {train_loss:.4}, val partial mAP {}, full mAP {}",
            fmt(metrics.as_ref().and_then(|m| m.0.mAP)),
            fmt(metrics.as_ref().and_then(|m| m.1.mAP))
        ));
        let saved = score > best;
        if saved {
            best = score;
            report.best_epoch = epoch;
            let mut notes = options.notes.clone();
            notes.insert("history".into(), history.join("; "));
            notes.insert("steps".into(), step.to_string());
            let info = WeightsInfo {
                model: MODEL_NAME.into(),
                config: cfg.clone(),
                seed: options.seed,
                epochs: epoch,
                notes,
            };
            weights::save(&options.out, &map, &info)?;
        }
        events(TrainEvent::Epoch {
            epoch,
            train_loss,
            val: metrics.as_ref().map(|(a, b)| (a, b)),
            saved,
        });
        if step >= total_steps {
            break 'epochs;
        }
    }
    Ok(report)
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.4}", x))
}

/// Cosine decay from `peak` to 5 % of it, after a short linear warm-up.
fn cosine(peak: f64, step: usize, total: usize) -> f64 {
    let warm = 20.min(total / 10);
    if step < warm {
        return peak * (step + 1) as f64 / warm as f64;
    }
    let t = (step - warm) as f64 / (total - warm).max(1) as f64;
    let floor = 0.05 * peak;
    floor + (peak - floor) * 0.5 * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
}

fn shuffle(v: &mut [usize], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// `count` point indices out of `n`: without repetition when the cloud has enough points.
fn subset(n: usize, count: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    if n >= count {
        let mut all: Vec<usize> = (0..n).collect();
        for i in 0..count {
            let j = rng.random_range(i..n);
            all.swap(i, j);
        }
        all.truncate(count);
        all
    } else {
        (0..count).map(|_| rng.random_range(0..n)).collect()
    }
}
