//! One JSON exchange at a time with a server outside graspbed: the two transports that
//! affordance models (docs/model-protocol.md) and grasp planners (docs/policy-protocol.md)
//! share.
//!
//! A server first announces itself with a JSON handshake; then each request is one JSON
//! object, to which graspbed adds an `id`, and each answer is one JSON object. What is *in*
//! those objects belongs to the protocol on top (`affordance::wire`, `grasp::policy::wire`);
//! this module only moves them, with timeouts, restarts and retries:
//!
//! - [`Subprocess`]: a program started from an argv list (never a shell), JSON lines on its
//!   stdin and stdout; a server that crashes, hangs or talks garbage is killed, and the next
//!   request starts a fresh one.
//! - [`Http`]: `GET` on a URL is the handshake, `POST` the request (`ureq`: kept-alive
//!   connections, chunked answers, a bearer token, a private CA, retries on connection
//!   failures and timeouts only).
//!
//! Use [`Channel`] to write a protocol once for both.

pub mod binary;
pub mod http;
pub mod subprocess;

use serde_json::{Map, Value};

pub use http::{CA_FILE_VAR, Http, HttpOptions, TOKEN_VAR};
pub use subprocess::{Subprocess, parse_argv};

/// Why one exchange failed: the message names the server and the cause.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RpcError(pub String);

/// One server, whatever carries the messages.
pub trait Channel: Send + Sync {
    /// The handshake the server announced itself with (text as received).
    fn handshake(&self) -> &str;

    /// Sends `request` with a fresh `id` added and returns the server's answer, a JSON value.
    /// An error here means this request got no usable answer; the channel is ready for the
    /// next one (a subprocess is restarted).
    fn call(&self, request: Map<String, Value>) -> Result<Value, RpcError>;
}

/// At most 80 characters of `s`, for error messages quoting what a server sent.
pub fn truncate(s: &str) -> String {
    match s.char_indices().nth(80) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s.to_string(),
    }
}

/// `text` parsed as JSON; an error quotes its start.
pub fn parse_json(text: &str) -> Result<Value, RpcError> {
    serde_json::from_str(text).map_err(|e| RpcError(format!("bad JSON `{}`: {e}", truncate(text))))
}
