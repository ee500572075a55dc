//! The JSON protocol shared by the subprocess (`external:`) and HTTP (`http://`) models: the
//! handshake, requests for one cloud or a batch (arrays as JSON or as base64 little-endian
//! f32), their answers, and the predict / batch logic on top of a transport.
//!
//! The transports ([`crate::rpc`], shared with the grasp planners' protocol) only move one
//! JSON request and one JSON answer; everything about what is in them lives here, so both
//! speak exactly the same protocol, and [`RemoteModel`] is the one model type over either.

use serde::Deserialize;
use serde_json::{Map, Value, json};

use super::model::{AffordanceModel, MAX_BATCH, ModelError, ModelInput, ModelMetadata};
use crate::rpc::binary::{PROTOCOL_VERSION, decode_base64, decode_f32, encode_f32};
use crate::rpc::{Channel, RpcError};

/// What a server announced in its handshake, beyond its name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    /// Arrays travel as base64 of little-endian f32 (`points_b64`, `normals_b64`).
    pub binary: bool,
    /// A request may carry several clouds (`batch`).
    pub batch: bool,
}

#[derive(Deserialize)]
struct Handshake {
    name: String,
    version: String,
    protocol: u32,
    #[serde(default)]
    binary: bool,
    #[serde(default)]
    batch: bool,
}

/// Parses a handshake `{"name", "version", "protocol": 1, "binary"?, "batch"?}`.
pub fn parse_handshake(text: &str) -> Result<(ModelMetadata, Features), ModelError> {
    let hello: Handshake = serde_json::from_str(text)
        .map_err(|e| ModelError::Failed(format!("bad handshake `{}`: {e}", truncate(text))))?;
    if hello.protocol != PROTOCOL_VERSION {
        return Err(ModelError::Failed(format!(
            "the server speaks protocol {}, graspbed {PROTOCOL_VERSION}",
            hello.protocol
        )));
    }
    Ok((
        ModelMetadata {
            name: hello.name,
            version: hello.version,
        },
        Features {
            binary: hello.binary,
            batch: hello.batch,
        },
    ))
}

pub use crate::rpc::truncate;

/// One cloud's fields: `instruction`, `points` and `normals` as JSON arrays, or, in binary
/// form, `n`, `points_b64` and `normals_b64`.
fn cloud(input: &ModelInput, binary: bool) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("instruction".into(), json!(input.instruction));
    if binary {
        m.insert("n".into(), json!(input.points.len()));
        m.insert(
            "points_b64".into(),
            json!(encode_f32(input.points.as_flattened())),
        );
        if let Some(n) = input.normals {
            m.insert("normals_b64".into(), json!(encode_f32(n.as_flattened())));
        }
    } else {
        m.insert("points".into(), json!(input.points));
        if let Some(n) = input.normals {
            m.insert("normals".into(), json!(n));
        }
    }
    m
}

/// The request for one cloud, with `id` for the transport to fill in.
pub fn request(input: &ModelInput, features: Features) -> Map<String, Value> {
    cloud(input, features.binary)
}

/// The request for several clouds: `{"id", "batch": [cloud, ...]}`.
pub fn batch_request(inputs: &[ModelInput], features: Features) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "batch".into(),
        Value::Array(
            inputs
                .iter()
                .map(|i| Value::Object(cloud(i, features.binary)))
                .collect(),
        ),
    );
    m
}

/// One cloud's answer: `scores`, `scores_b64` or `error`.
#[derive(Deserialize)]
struct Entry {
    scores: Option<Vec<Option<f32>>>,
    scores_b64: Option<String>,
    error: Option<String>,
}

impl Entry {
    fn into_scores(self) -> Result<Vec<f32>, ModelError> {
        if let Some(error) = self.error {
            return Err(ModelError::Failed(format!("the model reported: {error}")));
        }
        if let Some(b64) = self.scores_b64 {
            let bytes = decode_base64(&b64)
                .map_err(|e| ModelError::Failed(format!("`scores_b64` is not base64: {e}")))?;
            return decode_f32(&bytes)
                .map_err(|e| ModelError::Failed(format!("`scores_b64`: {e}")));
        }
        let scores = self.scores.ok_or_else(|| {
            ModelError::Failed("an answer without `scores`, `scores_b64` or `error`".into())
        })?;
        // JSON has no NaN: servers that emit it (Python's default) are read as null here and
        // rejected by validation as non-finite.
        Ok(scores.into_iter().map(|s| s.unwrap_or(f32::NAN)).collect())
    }
}

/// A server's answer to one request.
#[derive(Deserialize)]
pub struct Response {
    /// The request it answers.
    pub id: Option<u64>,
    #[serde(flatten)]
    entry: Entry,
    batch: Option<Vec<Entry>>,
}

/// Parses an answer; text that is not a JSON answer is an error quoting it.
pub fn parse_response(text: &str) -> Result<Response, ModelError> {
    serde_json::from_str(text)
        .map_err(|e| ModelError::Failed(format!("bad JSON `{}`: {e}", truncate(text))))
}

/// Reads an answer a channel already parsed as JSON.
fn response_of(value: &Value) -> Result<Response, ModelError> {
    Response::deserialize(value).map_err(|e| {
        ModelError::Failed(format!(
            "bad answer `{}`: {e}",
            truncate(&value.to_string())
        ))
    })
}

impl Response {
    /// The scores of a one-cloud request.
    pub fn into_scores(self) -> Result<Vec<f32>, ModelError> {
        self.entry.into_scores()
    }

    /// The results of a batch request of `count` clouds: each entry succeeds or fails on its
    /// own; an answer that is not a batch of `count` entries fails them all.
    pub fn into_batch(self, count: usize) -> Result<Vec<Result<Vec<f32>, ModelError>>, ModelError> {
        let Some(entries) = self.batch else {
            // A server may refuse a whole batch with one `error`.
            return Err(match self.entry.into_scores() {
                Err(e) => e,
                Ok(_) => ModelError::Failed("a batch request answered without `batch`".into()),
            });
        };
        if entries.len() != count {
            return Err(ModelError::Failed(format!(
                "a batch of {count} clouds answered with {} entries",
                entries.len()
            )));
        }
        Ok(entries.into_iter().map(Entry::into_scores).collect())
    }
}

/// A model served outside graspbed, over any [`Channel`]: [`ExternalModel`] (a subprocess)
/// and [`HttpModel`] (a URL) are this type.
///
/// [`ExternalModel`]: super::external::ExternalModel
/// [`HttpModel`]: super::http::HttpModel
pub struct RemoteModel<C: Channel> {
    channel: C,
    metadata: ModelMetadata,
    features: Features,
}

impl<C: Channel> RemoteModel<C> {
    /// The model on `channel`, once its handshake is read.
    pub fn on(channel: C) -> Result<RemoteModel<C>, ModelError> {
        let (metadata, features) = parse_handshake(channel.handshake())?;
        Ok(RemoteModel {
            channel,
            metadata,
            features,
        })
    }

    /// What the server announced.
    pub fn features(&self) -> Features {
        self.features
    }

    /// Sends `request`; an error here fails every cloud of the request.
    fn send(&self, request: Map<String, Value>) -> Result<Response, ModelError> {
        let answer = self.channel.call(request).map_err(failed)?;
        response_of(&answer)
    }
}

/// A transport's failure as a model's.
fn failed(e: RpcError) -> ModelError {
    ModelError::Failed(e.0)
}

impl<C: Channel> AffordanceModel for RemoteModel<C> {
    fn metadata(&self) -> ModelMetadata {
        self.metadata.clone()
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        self.send(request(input, self.features))?.into_scores()
    }

    /// Batch requests of at most [`MAX_BATCH`] clouds when the server announced `batch`, one
    /// request per cloud otherwise.
    fn predict_batch(&self, inputs: &[ModelInput]) -> Vec<Result<Vec<f32>, ModelError>> {
        if !self.features.batch {
            return inputs.iter().map(|i| self.predict(i)).collect();
        }
        inputs
            .chunks(MAX_BATCH)
            .flat_map(|chunk| {
                match self
                    .send(batch_request(chunk, self.features))
                    .and_then(|r| r.into_batch(chunk.len()))
                {
                    Ok(results) => results,
                    Err(e) => vec![Err(e); chunk.len()],
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_decode_from_either_form_and_batches_fail_per_entry() {
        let json = parse_response(r#"{"id": 3, "scores": [0.5, null]}"#).unwrap();
        assert_eq!(json.id, Some(3));
        let s = json.into_scores().unwrap();
        assert!(s[0] == 0.5 && s[1].is_nan());
        let b64 = parse_response(r#"{"id": 3, "scores_b64": "AACAPw=="}"#).unwrap();
        assert_eq!(b64.into_scores().unwrap(), [1.0]);
        let bad = parse_response(r#"{"id": 3, "scores_b64": "AACAPw="}"#).unwrap();
        assert!(
            matches!(bad.into_scores(), Err(ModelError::Failed(m)) if m.contains("scores_b64"))
        );
        let batch = parse_response(
            r#"{"id": 4, "batch": [{"scores": [1.0]}, {"error": "no"}, {"scores_b64": "AACAPw=="}]}"#,
        )
        .unwrap()
        .into_batch(3)
        .unwrap();
        assert_eq!(batch[0], Ok(vec![1.0]));
        assert!(matches!(&batch[1], Err(ModelError::Failed(m)) if m.contains("reported: no")));
        assert_eq!(batch[2], Ok(vec![1.0]));
        let short = parse_response(r#"{"id": 4, "batch": [{"scores": [1.0]}]}"#).unwrap();
        assert!(
            matches!(short.into_batch(2), Err(ModelError::Failed(m)) if m.contains("1 entries"))
        );
        let refused = parse_response(r#"{"id": 4, "error": "too big"}"#).unwrap();
        assert!(
            matches!(refused.into_batch(2), Err(ModelError::Failed(m)) if m.contains("too big"))
        );
        assert!(parse_response("not json").is_err());
    }

    #[test]
    fn requests_carry_arrays_or_base64_and_handshakes_announce_features() {
        let points = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let input = ModelInput {
            points: &points,
            normals: None,
            instruction: "Hold it",
            label: None,
        };
        let plain = request(&input, Features::default());
        assert_eq!(plain["points"], json!(points));
        assert!(!plain.contains_key("normals"));
        let binary = request(
            &input,
            Features {
                binary: true,
                batch: false,
            },
        );
        assert_eq!(binary["n"], 2);
        assert_eq!(
            binary["points_b64"],
            json!(encode_f32(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
        );
        assert!(!binary.contains_key("points"));
        let batch = batch_request(&[input, input], Features::default());
        assert_eq!(batch["batch"].as_array().unwrap().len(), 2);
        let (meta, features) =
            parse_handshake(r#"{"name": "m", "version": "1", "protocol": 1, "batch": true}"#)
                .unwrap();
        assert_eq!(meta.name, "m");
        assert_eq!(
            features,
            Features {
                binary: false,
                batch: true
            }
        );
        assert!(parse_handshake(r#"{"name": "m", "version": "1", "protocol": 2}"#).is_err());
    }
}
