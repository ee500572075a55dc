//! External models over HTTP (`http://HOST:PORT/PATH`, and `https://` with the `https` cargo
//! feature): the JSON request of the subprocess protocol is POSTed to the URL and the JSON
//! response read back; `GET` on the URL returns the handshake. Use it for a model served the
//! way people serve them (FastAPI + uvicorn, a lab server behind TLS and a token), or running
//! in another environment or on another machine; `external:` is simpler for a local program.
//!
//! The client is [`ureq`]: kept-alive connections, chunked bodies (a streamed answer),
//! proxies from `HTTP_PROXY`/`HTTPS_PROXY`/`NO_PROXY` (never for loopback), and TLS by rustls when built with
//! `--features https` (Mozilla's roots compiled in, plus the PEM file named by
//! [`CA_FILE_VAR`]). [`TOKEN_VAR`], when set, is sent as `Authorization: Bearer ...` on every
//! request and never written into a message. Connection failures and timeouts are retried
//! with a short back-off; non-200 answers (with their status and the start of their body),
//! certificate errors and bad JSON are model errors naming the cause. Binary arrays and
//! batches work as over the subprocess, when the handshake announces them: both transports
//! share [`super::wire`] and [`crate::rpc`] (which grasp planners use too).

use std::time::Duration;

use super::model::ModelError;
use super::wire::RemoteModel;
use crate::rpc::Http;

pub use crate::rpc::http::{CA_FILE_VAR, HttpOptions, TOKEN_VAR};

/// A model behind an HTTP endpoint.
pub type HttpModel = RemoteModel<Http>;

impl RemoteModel<Http> {
    /// Connects to `url` (`http://HOST:PORT/PATH` or `https://...`) with the token and CA
    /// file from the environment ([`HttpOptions::from_env`]) and reads its handshake.
    pub fn connect(url: &str, timeout: Duration, retries: usize) -> Result<HttpModel, ModelError> {
        HttpModel::connect_with(url, &HttpOptions::from_env(timeout, retries))
    }

    /// Connects to `url` with explicit options and reads its handshake.
    pub fn connect_with(url: &str, options: &HttpOptions) -> Result<HttpModel, ModelError> {
        let channel = Http::connect(url, options).map_err(|e| ModelError::Failed(e.0))?;
        RemoteModel::on(channel).map_err(|e| ModelError::Failed(format!("{url}: {e}")))
    }
}
