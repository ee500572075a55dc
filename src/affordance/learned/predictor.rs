//! PAVLM-lite as an [`AffordanceModel`]: resolve the instruction to a label, patch the cloud,
//! one forward pass, sigmoid.

use std::path::Path;

use super::network::{Batch, Network};
use super::prepare::patches;
use super::weights::{self, WeightsError, WeightsInfo};
use crate::affordance::instruction::Resolver;
use crate::affordance::model::{AffordanceModel, ModelError, ModelInput, ModelMetadata};
use crate::asset::label::Affordance;

/// The learned model with its weights loaded.
pub struct Learned {
    network: Network,
    info: WeightsInfo,
    resolver: Resolver,
}

impl Learned {
    /// Loads and validates a weights file.
    pub fn load(path: &Path) -> Result<Learned, WeightsError> {
        let loaded = weights::load(path)?;
        Ok(Learned::from_network(loaded.network, loaded.info))
    }

    /// Wraps a network already in memory (training validates with this).
    pub fn from_network(network: Network, info: WeightsInfo) -> Learned {
        Learned {
            network,
            info,
            resolver: Resolver::configured(),
        }
    }

    /// The network (validation scores it directly).
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// The weights' metadata.
    pub fn info(&self) -> &WeightsInfo {
        &self.info
    }

    /// Scores for one label, bypassing the instruction resolver.
    pub fn predict_label(
        &self,
        points: &[[f32; 3]],
        label: Affordance,
    ) -> Result<Vec<f32>, ModelError> {
        predict_with(&self.network, points, &[label]).map(|mut v| v.pop().unwrap_or_default())
    }
}

/// Inference of `network` on one cloud for several labels (one score row per label).
pub fn predict_with(
    network: &Network,
    points: &[[f32; 3]],
    labels: &[Affordance],
) -> Result<Vec<Vec<f32>>, ModelError> {
    if points.is_empty() {
        return Ok(vec![Vec::new(); labels.len()]);
    }
    if points.iter().flatten().any(|c| !c.is_finite()) {
        return Err(ModelError::Failed(
            "the cloud has a NaN or infinite coordinate".into(),
        ));
    }
    let p = patches(points, network.config());
    let ids: Vec<usize> = (0..points.len()).collect();
    let examples: Vec<(usize, usize)> = labels.iter().map(|l| (0, l.channel())).collect();
    let failed = |e: candle_core::Error| ModelError::Failed(format!("pavlm-lite: {e}"));
    let prior = network.config().geometric_prior.then(|| {
        labels
            .iter()
            .flat_map(|&l| geometric_prior(points, l))
            .collect()
    });
    let batch = Batch::new(&[(&p, points, &ids)], &examples, &[], prior).map_err(failed)?;
    let logits = network.forward(&batch, false).map_err(failed)?;
    let probs = candle_nn::ops::sigmoid(&logits).map_err(failed)?;
    probs.to_vec2::<f32>().map_err(failed)
}

/// The geometric prior the network takes: the `geometric` baseline's scores, from the
/// points alone (training clouds carry no normals, so inference does without them too).
pub fn geometric_prior(points: &[[f32; 3]], label: Affordance) -> Vec<f32> {
    crate::affordance::geometric::scores(points, None, label)
}

impl AffordanceModel for Learned {
    fn metadata(&self) -> ModelMetadata {
        ModelMetadata {
            name: "learned".into(),
            version: format!(
                "{} seed {} epochs {}",
                weights::MODEL_NAME,
                self.info.seed,
                self.info.epochs
            ),
        }
    }

    /// One input channel per label of the 18: a free label has none.
    fn open_vocabulary(&self) -> bool {
        false
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let label = self
            .resolver
            .resolve(input.instruction)
            .label
            .ok_or_else(|| {
                ModelError::Failed(format!(
                    "cannot resolve `{}` to an affordance label",
                    input.instruction
                ))
            })?;
        self.predict_label(input.points, label)
    }
}
