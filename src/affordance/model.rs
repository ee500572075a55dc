//! The affordance-model interface, response validation, model SPEC strings and the built-in
//! models.
//!
//! A model sees a normalised point cloud (optionally with normals) and an instruction, never
//! the ground truth: [`ModelInput`] has no field for it, and only [`Model::Oracle`] receives a
//! [`GroundTruth`], through a separate argument. The type system keeps every other model honest.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use sha2::{Digest, Sha256};

use super::instruction::Resolver;
use crate::asset::FreeLabels;
use crate::asset::label::{Affordance, TaskLabel};

/// What a model is given: a cloud normalised as the benchmark does (centred, in the unit
/// sphere, z still up) and the instruction text.
#[derive(Clone, Copy, Debug)]
pub struct ModelInput<'a> {
    /// Normalised points.
    pub points: &'a [[f32; 3]],
    /// Unit normals, one per point, when the sensor gives them.
    pub normals: Option<&'a [[f32; 3]]>,
    /// The instruction.
    pub instruction: &'a str,
    /// The label the task means, when the caller knows it (a scenario's `affordance`);
    /// `None` when only the instruction says. Models that read text take the instruction
    /// as before; it matters when it is a free label, which the oracle answers from the
    /// object's free-label scores and a model of the 18 refuses
    /// ([`ModelError::FreeLabel`]).
    pub label: Option<&'a TaskLabel>,
}

/// The per-point ground-truth scores of the 18 labels and of the object's free labels: only
/// the oracle may read them.
#[derive(Clone, Copy, Debug)]
pub struct GroundTruth<'a> {
    /// One row of 18 scores per point of the matching [`ModelInput`].
    pub labels: &'a [[f32; 18]],
    /// The free labels at the same points (one column per label), when the object has any.
    pub free: Option<&'a FreeLabels>,
}

/// Name and version of a model, for reports.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ModelMetadata {
    /// The model's name.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// A failed or invalid prediction: counted by the caller, never fatal to a run.
#[derive(Debug, thiserror::Error, PartialEq, Clone)]
pub enum ModelError {
    /// The model returned a different number of scores than points.
    #[error("the model returned {got} scores for {expected} points")]
    WrongLength {
        /// Points sent.
        expected: usize,
        /// Scores returned.
        got: usize,
    },
    /// A score is NaN or infinite.
    #[error("score {index} is not finite ({value})")]
    NonFinite {
        /// The point.
        index: usize,
        /// The value.
        value: f32,
    },
    /// A score lies outside [0, 1].
    #[error("score {index} = {value} is outside [0, 1]")]
    OutOfRange {
        /// The point.
        index: usize,
        /// The value.
        value: f32,
    },
    /// The model itself failed (crashed, timed out, refused).
    #[error("the model failed: {0}")]
    Failed(String),
    /// A model of the 18 labels was asked for a free label.
    #[error(
        "model {model} knows only the 18 3D AffordanceNet labels; '{label}' is not one of them"
    )]
    FreeLabel {
        /// The model's name.
        model: String,
        /// The free label asked for.
        label: String,
    },
}

/// Checks a response: one finite score in [0, 1] per point.
pub fn validate(points: usize, scores: Vec<f32>) -> Result<Vec<f32>, ModelError> {
    if scores.len() != points {
        return Err(ModelError::WrongLength {
            expected: points,
            got: scores.len(),
        });
    }
    for (index, &value) in scores.iter().enumerate() {
        if !value.is_finite() {
            return Err(ModelError::NonFinite { index, value });
        }
        if !(0.0..=1.0).contains(&value) {
            return Err(ModelError::OutOfRange { index, value });
        }
    }
    Ok(scores)
}

/// The most clouds a model is handed in one go by the batching models (one ONNX run, one
/// request over the wire): it bounds memory and the time one request may take, whatever the
/// size of the batch the caller passes.
pub const MAX_BATCH: usize = 32;

/// An affordance model: normalised cloud + instruction -> one score in [0, 1] per point.
pub trait AffordanceModel: Send + Sync {
    /// Name and version.
    fn metadata(&self) -> ModelMetadata;

    /// Scores for one input (unvalidated: callers go through [`Model::predict`]).
    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError>;

    /// Scores for several inputs, one result per input in order (unvalidated, as
    /// [`AffordanceModel::predict`]); the default runs them one by one.
    fn predict_batch(&self, inputs: &[ModelInput]) -> Vec<Result<Vec<f32>, ModelError>> {
        inputs.iter().map(|i| self.predict(i)).collect()
    }

    /// Whether the model answers free labels (names outside the 18). Models that read the
    /// instruction's text (external, http, the baselines that ignore it) do; models with one
    /// input channel per label of the 18 (geometric, learned, onnx) say no, and
    /// [`Model::predict`] answers a free label for them with [`ModelError::FreeLabel`]
    /// before they run.
    fn open_vocabulary(&self) -> bool {
        true
    }
}

/// A model selected by a SPEC string, ready to predict.
#[derive(Clone)]
pub enum Model {
    /// The ground truth of the label the instruction resolves to: the upper bound.
    Oracle(Arc<Resolver>),
    /// Any model that sees only the input.
    Blind(Arc<dyn AffordanceModel>),
}

/// Why a SPEC string selects no model.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpecError {
    /// Not a known form.
    #[error(
        "`{0}` is not a model SPEC: use oracle, uniform, random, geometric, learned, learned:PATH, external:PROGRAM ARG..., http://HOST:PORT/PATH, https://HOST:PORT/PATH or onnx:PATH"
    )]
    Unknown(String),
    /// The model could not be started.
    #[error("`{0}`: {1}")]
    Start(String, String),
    /// A known form this build cannot run (the message says why).
    #[error("`{0}`: {1}")]
    NotYetAvailable(String, String),
}

impl Model {
    /// Parses a SPEC: `oracle`, `uniform`, `random`, `geometric`, `external:PROGRAM ARG...`
    /// (a subprocess speaking the JSON-lines protocol; started here), `http://HOST:PORT/PATH`
    /// (the same JSON over HTTP; `https://` with the `https` cargo feature; the token and CA
    /// file from `GRASPBED_MODEL_TOKEN` and `GRASPBED_CA_FILE`), `onnx:PATH` (an ONNX graph run in-process; needs the `onnx`
    /// cargo feature, on by default).
    pub fn from_spec(spec: &str) -> Result<Model, SpecError> {
        let blind = |m: Arc<dyn AffordanceModel>| Ok(Model::Blind(m));
        match spec.trim() {
            "oracle" => Ok(Model::Oracle(Arc::new(Resolver::configured()))),
            "uniform" => blind(Arc::new(Uniform)),
            "random" => blind(Arc::new(RandomScores)),
            "geometric" => blind(Arc::new(super::geometric::Geometric::new())),
            s if s.starts_with("external:") => {
                let argv = super::external::ExternalModel::parse_argv(&s["external:".len()..]);
                let model =
                    super::external::ExternalModel::start(argv, std::time::Duration::from_secs(30))
                        .map_err(|e| SpecError::Start(s.to_string(), e.to_string()))?;
                blind(Arc::new(model))
            }
            s if s.starts_with("http://") || s.starts_with("https://") => {
                let model =
                    super::http::HttpModel::connect(s, std::time::Duration::from_secs(30), 3)
                        .map_err(|e| SpecError::Start(s.to_string(), e.to_string()))?;
                blind(Arc::new(model))
            }
            #[cfg(feature = "onnx")]
            s if s.starts_with("onnx:") => {
                let model = super::onnx::OnnxModel::load(&s["onnx:".len()..])
                    .map_err(|e| SpecError::Start(s.to_string(), e.to_string()))?;
                blind(Arc::new(model))
            }
            #[cfg(not(feature = "onnx"))]
            s if s.starts_with("onnx:") => Err(SpecError::NotYetAvailable(
                s.to_string(),
                "this build of graspbed lacks the `onnx` cargo feature (rebuild without \
                 `--no-default-features`, or with `--features onnx`)"
                    .into(),
            )),
            "learned" => super::learned::from_spec("learned", None),
            s if s.starts_with("learned:") => {
                super::learned::from_spec(s, Some(&s["learned:".len()..]))
            }
            s => Err(SpecError::Unknown(s.to_string())),
        }
    }

    /// Name and version.
    pub fn metadata(&self) -> ModelMetadata {
        match self {
            Model::Oracle(_) => ModelMetadata {
                name: "oracle".into(),
                version: env!("CARGO_PKG_VERSION").into(),
            },
            Model::Blind(m) => m.metadata(),
        }
    }

    /// Validated scores for `input`. `truth` reaches only the oracle.
    pub fn predict(&self, input: &ModelInput, truth: &GroundTruth) -> Result<Vec<f32>, ModelError> {
        let raw = match self {
            Model::Oracle(resolver) => oracle(resolver, input, truth),
            Model::Blind(m) => refuse_free_label(m.as_ref(), input).and_then(|()| m.predict(input)),
        };
        validate(input.points.len(), raw?)
    }

    /// Validated scores for several inputs, one result per input in order, through the
    /// model's batch path (one ONNX run or one request for many clouds, where the model has
    /// one). `truths[i]` belongs to `inputs[i]` and reaches only the oracle.
    pub fn predict_batch(
        &self,
        inputs: &[ModelInput],
        truths: &[GroundTruth],
    ) -> Vec<Result<Vec<f32>, ModelError>> {
        let raw: Vec<Result<Vec<f32>, ModelError>> = match self {
            Model::Oracle(resolver) => inputs
                .iter()
                .enumerate()
                .map(|(i, input)| {
                    let truth = truths.get(i).ok_or_else(|| {
                        ModelError::Failed(format!("no ground truth for input {i}"))
                    })?;
                    oracle(resolver, input, truth)
                })
                .collect(),
            Model::Blind(m) => {
                // Inputs asking a closed-vocabulary model for a free label fail on their own;
                // the others go through the model's batch path together.
                let refused: Vec<Result<(), ModelError>> = inputs
                    .iter()
                    .map(|i| refuse_free_label(m.as_ref(), i))
                    .collect();
                let asked: Vec<ModelInput> = inputs
                    .iter()
                    .zip(&refused)
                    .filter(|(_, r)| r.is_ok())
                    .map(|(i, _)| *i)
                    .collect();
                let mut answers = m.predict_batch(&asked).into_iter();
                refused
                    .into_iter()
                    .map(|r| match r {
                        Ok(()) => answers.next().unwrap_or_else(|| {
                            Err(ModelError::Failed("the model returned no result".into()))
                        }),
                        Err(e) => Err(e),
                    })
                    .collect()
            }
        };
        // A model that returns fewer results than inputs fails the missing ones, not the run.
        let mut raw = raw.into_iter();
        inputs
            .iter()
            .map(|input| {
                let result = raw.next().unwrap_or_else(|| {
                    Err(ModelError::Failed("the model returned no result".into()))
                });
                validate(input.points.len(), result?)
            })
            .collect()
    }
}

/// [`ModelError::FreeLabel`] when `input` asks a closed-vocabulary model for a free label.
fn refuse_free_label(model: &dyn AffordanceModel, input: &ModelInput) -> Result<(), ModelError> {
    match input.label {
        Some(TaskLabel::Free(name)) if !model.open_vocabulary() => Err(ModelError::FreeLabel {
            model: model.metadata().name,
            label: name.clone(),
        }),
        _ => Ok(()),
    }
}

/// The oracle's scores: the ground truth of the label the instruction resolves to, or of the
/// free label the task names (which no resolver of the 18 could find in the text).
fn oracle(
    resolver: &Resolver,
    input: &ModelInput,
    truth: &GroundTruth,
) -> Result<Vec<f32>, ModelError> {
    if let Some(TaskLabel::Free(name)) = input.label {
        let column = truth.free.and_then(|f| f.column(name)).ok_or_else(|| {
            ModelError::Failed(format!(
                "the oracle has no ground truth of the free label '{name}' for this cloud"
            ))
        })?;
        return Ok(column.to_vec());
    }
    let label = resolver.resolve(input.instruction).label.ok_or_else(|| {
        ModelError::Failed(format!(
            "the oracle cannot resolve `{}` to a label",
            input.instruction
        ))
    })?;
    Ok(truth
        .labels
        .iter()
        .map(|row| row[label.channel()])
        .collect())
}

/// Every point scores 0.5: the chance lower bound.
pub struct Uniform;

impl AffordanceModel for Uniform {
    fn metadata(&self) -> ModelMetadata {
        ModelMetadata {
            name: "uniform".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        Ok(vec![0.5; input.points.len()])
    }
}

/// Uniformly random scores, seeded by the input itself so the same input always gets the
/// same scores.
pub struct RandomScores;

impl AffordanceModel for RandomScores {
    fn metadata(&self) -> ModelMetadata {
        ModelMetadata {
            name: "random".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let mut h = Sha256::new();
        h.update(input.instruction.as_bytes());
        for p in input.points {
            for c in p {
                h.update(c.to_le_bytes());
            }
        }
        let d = h.finalize();
        let mut rng =
            ChaCha8Rng::seed_from_u64(u64::from_le_bytes(d[..8].try_into().unwrap_or([0; 8])));
        Ok((0..input.points.len())
            .map(|_| rng.random::<f32>())
            .collect())
    }
}

/// The label an instruction asks for, if any (models resolve instructions the same way).
pub fn resolved_label(instruction: &str) -> Option<Affordance> {
    Resolver::configured().resolve(instruction).label
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_oracle_answers_a_free_label_and_closed_models_refuse_it() {
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let rows = [[0.0f32; 18]; 2];
        let free = FreeLabels {
            names: vec!["hang".into()],
            columns: vec![vec![0.25, 1.0]],
        };
        let hang = TaskLabel::Free("hang".into());
        let input = ModelInput {
            points: &points,
            normals: None,
            instruction: "Hang the mug on the hook",
            label: Some(&hang),
        };
        let truth = GroundTruth {
            labels: &rows,
            free: Some(&free),
        };
        let oracle = Model::from_spec("oracle").unwrap();
        assert_eq!(oracle.predict(&input, &truth), Ok(vec![0.25, 1.0]));
        let none = GroundTruth {
            free: None,
            ..truth
        };
        assert!(oracle.predict(&input, &none).is_err());
        let geometric = Model::from_spec("geometric").unwrap();
        let err = geometric.predict(&input, &truth).unwrap_err();
        assert_eq!(
            err.to_string(),
            "model geometric knows only the 18 3D AffordanceNet labels; 'hang' is not one of them"
        );
        let batch = geometric.predict_batch(
            &[
                input,
                ModelInput {
                    label: None,
                    ..input
                },
            ],
            &[truth, truth],
        );
        assert!(batch[0].is_err() && batch[1].is_ok());
        // Text-taking baselines answer as ever.
        assert!(
            Model::from_spec("uniform")
                .unwrap()
                .predict(&input, &truth)
                .is_ok()
        );
    }

    #[test]
    fn responses_are_validated() {
        assert_eq!(validate(2, vec![0.1, 0.9]), Ok(vec![0.1, 0.9]));
        assert_eq!(
            validate(3, vec![0.1, 0.9]),
            Err(ModelError::WrongLength {
                expected: 3,
                got: 2
            })
        );
        assert!(matches!(
            validate(2, vec![0.1, f32::NAN]),
            Err(ModelError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            validate(2, vec![1.5, 0.0]),
            Err(ModelError::OutOfRange { index: 0, .. })
        ));
    }

    #[test]
    fn the_oracle_reads_the_resolved_label_and_others_cannot() {
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let mut rows = [[0.0f32; 18]; 2];
        rows[1][Affordance::Cut.channel()] = 1.0;
        let input = ModelInput {
            points: &points,
            normals: None,
            instruction: "Slice the bread with it",
            label: None,
        };
        let truth = GroundTruth {
            labels: &rows,
            free: None,
        };
        let oracle = Model::from_spec("oracle").unwrap();
        assert_eq!(oracle.predict(&input, &truth), Ok(vec![0.0, 1.0]));
        let hi = ModelInput {
            instruction: "Hi",
            ..input
        };
        assert!(matches!(
            oracle.predict(&hi, &truth),
            Err(ModelError::Failed(_))
        ));
        assert_eq!(
            Model::from_spec("uniform").unwrap().predict(&input, &truth),
            Ok(vec![0.5, 0.5])
        );
        let random = Model::from_spec("random").unwrap();
        assert_eq!(
            random.predict(&input, &truth),
            random.predict(&input, &truth)
        );
        assert!(matches!(
            Model::from_spec("magic"),
            Err(SpecError::Unknown(_))
        ));
        // Without the `onnx` feature the SPEC is known but refused, saying why; with it, a
        // missing file is a start error naming the path.
        let onnx = Model::from_spec("onnx:no/such/model.onnx");
        #[cfg(not(feature = "onnx"))]
        assert!(
            matches!(&onnx, Err(SpecError::NotYetAvailable(_, why)) if why.contains("`onnx` cargo feature"))
        );
        #[cfg(feature = "onnx")]
        assert!(
            matches!(&onnx, Err(SpecError::Start(_, why)) if why.contains("no/such/model.onnx"))
        );
    }
}
