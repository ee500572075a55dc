//! Affordance models in the loop: the label vocabulary (re-exported from `asset`) and the
//! benchmark's metrics.

pub mod external;
pub mod geometric;
pub mod http;
pub mod instruction;
pub mod learned;
pub mod metrics;
pub mod metrics_file;
pub mod model;
#[cfg(feature = "onnx")]
pub mod onnx;
pub mod vertex_scores;
pub mod wire;

pub use crate::asset::label::{Affordance, Category};
