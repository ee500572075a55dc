//! A server behind a URL (`http://HOST:PORT/PATH`, and `https://` with the `https` cargo
//! feature): `GET` on the URL answers the handshake, each request is `POST`ed as JSON and the
//! JSON answer read back. Use it for a server run the way people serve models (FastAPI +
//! uvicorn, a lab server behind TLS and a token), in another environment or on another
//! machine; [`super::Subprocess`] is simpler for a local program.
//!
//! The client is [`ureq`]: kept-alive connections, chunked bodies (a streamed answer),
//! proxies from `HTTP_PROXY`/`HTTPS_PROXY`/`NO_PROXY` (never for loopback), and TLS by rustls
//! when built with `--features https` (Mozilla's roots compiled in, plus the PEM file named
//! by [`CA_FILE_VAR`]). [`TOKEN_VAR`], when set, is sent as `Authorization: Bearer ...` on
//! every request and never written into a message. Connection failures and timeouts are
//! retried with a short back-off; non-200 answers (with their status and the start of their
//! body), certificate errors and bad JSON are errors naming the cause.

use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use serde_json::{Map, Value};

use super::{Channel, RpcError, parse_json, truncate};

/// The environment variable whose value, when set and not empty, is sent as
/// `Authorization: Bearer VALUE` to HTTP models and planners.
pub const TOKEN_VAR: &str = "GRASPBED_MODEL_TOKEN";

/// The environment variable naming a PEM file of certificate authorities trusted for
/// `https://` servers, besides the compiled-in public roots (for a lab's private CA).
pub const CA_FILE_VAR: &str = "GRASPBED_CA_FILE";

/// The largest answer read (a batch of 32 clouds of 100k points as JSON text is ~60 MB).
const BODY_LIMIT: u64 = 512 << 20;

/// How to reach an HTTP server. [`HttpOptions::from_env`] is what `--model http://...` and
/// `--policy http://...` use;
/// build one by hand to pass a token or a CA file without the environment (tests, a program
/// talking to several servers).
#[derive(Clone)]
pub struct HttpOptions {
    /// The budget of one request, from connecting to the last byte of the answer.
    pub timeout: Duration,
    /// How many times a request that failed to connect, broke off or timed out is tried
    /// again (with a back-off from 0.2 s, doubling up to 3.2 s).
    pub retries: usize,
    /// Sent as `Authorization: Bearer TOKEN` on every request.
    pub token: Option<String>,
    /// A PEM file of certificate authorities trusted for `https://` URLs, besides the
    /// compiled-in public roots.
    pub ca_file: Option<PathBuf>,
}

impl HttpOptions {
    /// `timeout` and `retries`, with the token and CA file from [`TOKEN_VAR`] and
    /// [`CA_FILE_VAR`] (unset or empty: none).
    pub fn from_env(timeout: Duration, retries: usize) -> HttpOptions {
        let var = |name| std::env::var_os(name).filter(|v| !v.is_empty());
        HttpOptions {
            timeout,
            retries,
            token: var(TOKEN_VAR).map(|v| v.to_string_lossy().into_owned()),
            ca_file: var(CA_FILE_VAR).map(PathBuf::from),
        }
    }
}

/// Never shows the token.
impl fmt::Debug for HttpOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("HttpOptions")
            .field("timeout", &self.timeout)
            .field("retries", &self.retries)
            .field("token", &self.token.as_ref().map(|_| "<set>"))
            .field("ca_file", &self.ca_file)
            .finish()
    }
}

/// A server behind a URL.
pub struct Http {
    url: String,
    agent: ureq::Agent,
    /// The whole `Authorization` header value, `Bearer TOKEN`.
    authorization: Option<String>,
    retries: usize,
    handshake: String,
    next_id: AtomicU64,
}

impl Http {
    /// Connects to `url` (`http://HOST:PORT/PATH` or `https://...`) with `options` and reads
    /// its handshake (`GET`).
    pub fn connect(url: &str, options: &HttpOptions) -> Result<Http, RpcError> {
        let failed = |why: String| RpcError(format!("`{url}`: {why}"));
        let uri: ureq::http::Uri = url
            .parse()
            .map_err(|e| failed(format!("not a URL ({e})")))?;
        let https = match uri.scheme_str() {
            Some("http") => false,
            Some("https") => true,
            _ => {
                return Err(failed(
                    "use http://HOST:PORT/PATH or https://HOST:PORT/PATH".into(),
                ));
            }
        };
        let Some(host) = uri.host().filter(|h| !h.is_empty()) else {
            return Err(failed("no host".into()));
        };
        let mut config = ureq::Agent::config_builder()
            .timeout_global(Some(options.timeout))
            .http_status_as_error(false)
            .user_agent(concat!("graspbed/", env!("CARGO_PKG_VERSION")));
        // A proxy cannot reach this machine's loopback: a model served on it is always
        // asked directly, whatever HTTP_PROXY says (ureq would need NO_PROXY for that).
        if is_loopback(host) {
            config = config.proxy(None);
        }
        let config = tls::configure(config, https, options).map_err(failed)?;
        let mut server = Http {
            url: url.to_string(),
            agent: config.build().new_agent(),
            authorization: options.token.as_ref().map(|t| format!("Bearer {t}")),
            retries: options.retries,
            handshake: String::new(),
            next_id: AtomicU64::new(0),
        };
        server.handshake = server.request(None)?;
        Ok(server)
    }

    /// One exchange (`GET` without a body, `POST` with one), retried on connection
    /// failures and timeouts; returns the body of a 200 answer.
    fn request(&self, body: Option<&str>) -> Result<String, RpcError> {
        let mut last = String::new();
        for attempt in 0..=self.retries {
            if attempt > 0 {
                std::thread::sleep(Duration::from_millis(100 * (1 << attempt.min(5))));
            }
            match self.exchange(body) {
                Ok((200, text)) => return Ok(text),
                Ok((code, text)) => {
                    return Err(RpcError(format!(
                        "HTTP {code} from {}: {}",
                        self.url,
                        truncate(&text)
                    )));
                }
                Err(e) => match tls::failure(&e) {
                    Some(hint) => {
                        return Err(RpcError(format!("{}: {e}{hint}", self.url)));
                    }
                    None if transient(&e) => last = e.to_string(),
                    None => return Err(RpcError(format!("{}: {e}", self.url))),
                },
            }
        }
        Err(RpcError(format!(
            "{}: {last} (after {} attempts)",
            self.url,
            self.retries + 1
        )))
    }

    fn exchange(&self, body: Option<&str>) -> Result<(u16, String), ureq::Error> {
        let mut response = match body {
            None => self.headers(self.agent.get(&self.url)).call()?,
            Some(body) => self
                .headers(self.agent.post(&self.url))
                .header("Content-Type", "application/json")
                .send(body)?,
        };
        let code = response.status().as_u16();
        let text = response
            .body_mut()
            .with_config()
            .limit(BODY_LIMIT)
            .read_to_string()?;
        Ok((code, text))
    }

    /// The headers of every request: JSON wanted, and the token when there is one.
    fn headers<B>(&self, request: ureq::RequestBuilder<B>) -> ureq::RequestBuilder<B> {
        let request = request.header("Accept", "application/json");
        match &self.authorization {
            Some(value) => request.header("Authorization", value),
            None => request,
        }
    }
}

/// `localhost`, `127.x.y.z` or `[::1]`.
fn is_loopback(host: &str) -> bool {
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    bare.eq_ignore_ascii_case("localhost")
        || bare
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Failures worth another attempt: the server was not reachable, broke off or was too slow.
/// A bad URL or an oversized answer will not change by trying again (nor will a TLS failure,
/// which reaches here as an I/O error and is told apart first by [`tls::failure`]).
fn transient(e: &ureq::Error) -> bool {
    matches!(
        e,
        ureq::Error::Io(_)
            | ureq::Error::Timeout(_)
            | ureq::Error::ConnectionFailed
            | ureq::Error::HostNotFound
            | ureq::Error::Protocol(_)
            | ureq::Error::BodyStalled
    )
}

/// TLS for `https://` URLs, present only in builds with the `https` feature.
#[cfg(feature = "https")]
mod tls {
    use std::sync::Arc;

    use ureq::config::ConfigBuilder;
    use ureq::tls::{Certificate, PemItem, RootCerts, TlsConfig, TlsProvider};
    use ureq::typestate::AgentScope;

    use super::{CA_FILE_VAR, HttpOptions};

    /// Adds the TLS settings for an `https://` URL.
    pub fn configure(
        config: ConfigBuilder<AgentScope>,
        https: bool,
        options: &HttpOptions,
    ) -> Result<ConfigBuilder<AgentScope>, String> {
        Ok(if https {
            config.tls_config(tls_config(options)?)
        } else {
            config
        })
    }

    /// rustls with the ring provider (ureq's own default, aws-lc-rs, needs cmake and nasm to
    /// build), trusting Mozilla's roots and the certificates of the CA file. rustls deprecates
    /// ring's provider for lacking post-quantum key exchange, which only aws-lc-rs offers; the
    /// classical suites it keeps are what model servers (uvicorn, nginx) negotiate today.
    #[allow(deprecated)]
    fn tls_config(options: &HttpOptions) -> Result<TlsConfig, String> {
        let mut roots: Vec<Certificate<'static>> = webpki_root_certs::TLS_SERVER_ROOT_CERTS
            .iter()
            .map(|c| Certificate::from_der(c.as_ref()))
            .collect();
        if let Some(file) = &options.ca_file {
            roots.extend(
                ca_file(file).map_err(|e| format!("{CA_FILE_VAR}={}: {e}", file.display()))?,
            );
        }
        Ok(TlsConfig::builder()
            .provider(TlsProvider::Rustls)
            .root_certs(RootCerts::from(roots))
            .unversioned_rustls_crypto_provider(Arc::new(rustls::crypto::ring::default_provider()))
            .build())
    }

    /// The certificates of a PEM file, each checked to be one rustls can trust (ureq would
    /// skip a broken one silently, leaving a confusing "unknown issuer" later).
    fn ca_file(file: &std::path::Path) -> Result<Vec<Certificate<'static>>, String> {
        let pem = std::fs::read(file).map_err(|e| format!("cannot read it: {e}"))?;
        let mut certs = Vec::new();
        for item in ureq::tls::parse_pem(&pem) {
            // Keys or other sections next to the certificates are passed over.
            if let PemItem::Certificate(c) = item.map_err(|e| format!("not a PEM file ({e})"))? {
                rustls::RootCertStore::empty()
                    .add(rustls::pki_types::CertificateDer::from(c.der()))
                    .map_err(|e| format!("certificate {} is not usable: {e}", certs.len() + 1))?;
                certs.push(c);
            }
        }
        if certs.is_empty() {
            return Err(
                "no certificate in it (expected -----BEGIN CERTIFICATE----- blocks)".into(),
            );
        }
        Ok(certs)
    }

    /// When `e` is a TLS failure (a certificate not trusted, a handshake refused): what to
    /// add to its message. Such failures are not retried. rustls reports them through the
    /// I/O error of the stream, so that error's source is looked at too.
    pub fn failure(e: &ureq::Error) -> Option<String> {
        let rustls_error = match e {
            ureq::Error::Rustls(r) => Some(r),
            ureq::Error::Io(io) => io.get_ref().and_then(|inner| inner.downcast_ref()),
            ureq::Error::Tls(_) | ureq::Error::Pem(_) => return Some(String::new()),
            _ => None,
        }?;
        Some(match rustls_error {
            rustls::Error::InvalidCertificate(_) => format!(
                " (a server whose certificate comes from a private certificate authority: set \
                 {CA_FILE_VAR} to that authority's PEM file)"
            ),
            _ => String::new(),
        })
    }
}

/// Without the `https` feature, `https://` URLs are refused, naming the feature.
#[cfg(not(feature = "https"))]
mod tls {
    use ureq::config::ConfigBuilder;
    use ureq::typestate::AgentScope;

    use super::HttpOptions;

    pub fn configure(
        config: ConfigBuilder<AgentScope>,
        https: bool,
        _: &HttpOptions,
    ) -> Result<ConfigBuilder<AgentScope>, String> {
        if https {
            let why = "https:// needs graspbed built with the `https` cargo feature \
                       (cargo build --release --features https)";
            return Err(why.into());
        }
        Ok(config)
    }

    /// No TLS, no TLS failures.
    pub fn failure(_: &ureq::Error) -> Option<String> {
        None
    }
}

impl Channel for Http {
    fn handshake(&self) -> &str {
        &self.handshake
    }

    fn call(&self, mut request: Map<String, Value>) -> Result<Value, RpcError> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        request.insert("id".into(), id.into());
        let body = self.request(Some(&Value::Object(request).to_string()))?;
        parse_json(&body)
    }
}
