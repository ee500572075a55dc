//! External models over JSON lines on a subprocess's stdin/stdout (`external:PROGRAM ARG...`),
//! so a PyTorch model plugs into graspbed without any Rust.
//!
//! The program is started from an argv list, never through a shell. It first writes one line
//! `{"name", "version", "protocol": 1}` (plus `"binary": true` and `"batch": true` if it
//! takes base64 arrays and batches); then, for each request line `{"id", "instruction",
//! "points": [[x, y, z], ...], "normals": [[...]]}` (points normalised), it answers one line
//! `{"id", "scores": [...]}` or `{"id", "error": "..."}` (the forms are in [`super::wire`]).
//! Each request has a timeout; a server that crashes, hangs or talks garbage is killed, the
//! request (every cloud of it, for a batch) is recorded as a [`ModelError`], and the next
//! request starts a fresh server ([`crate::rpc::Subprocess`], which grasp planners share).

use std::time::Duration;

use super::model::ModelError;
use super::wire::RemoteModel;
use crate::rpc::Subprocess;

pub use crate::rpc::binary::PROTOCOL_VERSION;

/// A model served by a subprocess.
pub type ExternalModel = RemoteModel<Subprocess>;

impl RemoteModel<Subprocess> {
    /// Starts `argv[0]` with the rest as arguments and waits for its handshake; `timeout` is
    /// the budget of the handshake and of each request.
    pub fn start(argv: Vec<String>, timeout: Duration) -> Result<ExternalModel, ModelError> {
        let channel = Subprocess::start(argv, timeout).map_err(|e| ModelError::Failed(e.0))?;
        RemoteModel::on(channel)
    }

    /// Parses the part after `external:` into an argv list (whitespace separated, double
    /// quotes group words).
    pub fn parse_argv(spec: &str) -> Vec<String> {
        crate::rpc::parse_argv(spec)
    }
}
