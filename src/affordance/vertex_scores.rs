//! A model's scores painted on a mesh's vertices: the starting point `graspbed annotate
//! --from-model` writes for a mesh without labels.

use crate::asset::annotate::{ANNOTATE_BLEND, LabelledCloud, transfer_nearest};
use crate::asset::label::template_question;
use crate::asset::object::AffordanceLabels;
use crate::asset::{Category, ObjectAsset};
use crate::sensor::sampling::sample_surface;

use super::model::{GroundTruth, Model, ModelInput};

/// Points the model is shown: the benchmark's full-shape cloud size.
const POINTS: usize = 2048;

/// Asks `model` about every label of `category` on a cloud sampled over the object's surface
/// (normalised as the benchmark does; the question is the benchmark's for the class and
/// label), and gives each vertex the scores of its nearest sampled point. The oracle has no
/// labels to read here and a failed prediction is an error naming the label.
pub fn score_vertices(
    model: &Model,
    object: &ObjectAsset,
    category: Category,
) -> Result<AffordanceLabels, String> {
    if matches!(model, Model::Oracle(_)) {
        return Err("the oracle needs labels, and this object has none: use a model that sees only the cloud (e.g. geometric)".into());
    }
    let cloud = sample_surface(object, POINTS, 0);
    let (normalised, _) = cloud.normalized();
    let mut scores = vec![[0.0f32; 18]; cloud.len()];
    let present = category.affordances().to_vec();
    for &label in &present {
        let question = template_question(category, label);
        let input = ModelInput {
            points: &normalised.points,
            normals: Some(&normalised.normals),
            instruction: &question,
            label: None,
        };
        let predicted = model
            .predict(
                &input,
                &GroundTruth {
                    labels: &[],
                    free: None,
                },
            )
            .map_err(|e| format!("{label}: {e}"))?;
        for (row, s) in scores.iter_mut().zip(predicted) {
            row[label.channel()] = s;
        }
    }
    let sampled = LabelledCloud {
        points: cloud.points,
        scores,
        present,
        free: crate::asset::FreeLabels::default(),
        normals: cloud.normals,
        in_mesh_frame: true,
        category: Some(category),
    };
    Ok(transfer_nearest(&object.mesh, &sampled, f32::INFINITY, ANNOTATE_BLEND).0)
}
