//! External models over HTTP (`http://HOST:PORT/PATH`): the JSON request of the subprocess
//! protocol is POSTed to the URL and the JSON response read back; `GET` on the URL returns the
//! handshake. A plain HTTP/1.1 client on a TCP stream: loopback and lab servers need no TLS,
//! and it keeps graspbed free of a web stack. Connection failures and timeouts are retried
//! with a short back-off; non-200 answers and bad JSON are model errors naming the cause.
//! Binary arrays and batches work as over the subprocess, when the handshake announces them:
//! both transports share [`super::wire`].

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use serde_json::{Map, Value};

use super::model::{AffordanceModel, ModelError, ModelInput, ModelMetadata};
use super::wire::{self, Features, Response, Transport};

/// A model behind an HTTP endpoint.
pub struct HttpModel {
    host: String,
    port: u16,
    path: String,
    timeout: Duration,
    retries: usize,
    metadata: ModelMetadata,
    features: Features,
    next_id: AtomicU64,
}

impl HttpModel {
    /// Connects to `url` (`http://HOST:PORT/PATH`) and reads its handshake.
    pub fn connect(url: &str, timeout: Duration, retries: usize) -> Result<HttpModel, ModelError> {
        let rest = url.strip_prefix("http://").ok_or_else(|| {
            ModelError::Failed(format!("`{url}`: only http:// URLs are supported"))
        })?;
        let (authority, path) = rest
            .split_once('/')
            .map_or((rest, "/".to_string()), |(a, p)| (a, format!("/{p}")));
        let (host, port) = match authority.rsplit_once(':') {
            Some((h, p)) => (
                h.to_string(),
                p.parse()
                    .map_err(|_| ModelError::Failed(format!("`{url}`: bad port `{p}`")))?,
            ),
            None => (authority.to_string(), 80),
        };
        let mut model = HttpModel {
            host,
            port,
            path,
            timeout,
            retries,
            metadata: ModelMetadata {
                name: url.to_string(),
                version: String::new(),
            },
            features: Features::default(),
            next_id: AtomicU64::new(0),
        };
        let body = model.request("GET", None)?;
        let (metadata, features) =
            wire::parse_handshake(&body).map_err(|e| ModelError::Failed(format!("{url}: {e}")))?;
        model.metadata = metadata;
        model.features = features;
        Ok(model)
    }

    /// One HTTP exchange, retried on connection failures; returns the body of a 200 answer.
    fn request(&self, method: &str, body: Option<&str>) -> Result<String, ModelError> {
        let mut last = String::new();
        for attempt in 0..=self.retries {
            if attempt > 0 {
                std::thread::sleep(Duration::from_millis(100 * (1 << attempt.min(5))));
            }
            match self.exchange(method, body) {
                Ok((200, text)) => return Ok(text),
                Ok((code, text)) => {
                    return Err(ModelError::Failed(format!(
                        "HTTP {code} from {}:{}{}: {}",
                        self.host,
                        self.port,
                        self.path,
                        wire::truncate(&text)
                    )));
                }
                Err(e) => last = e,
            }
        }
        Err(ModelError::Failed(format!(
            "{}:{}{}: {last} (after {} attempts)",
            self.host,
            self.port,
            self.path,
            self.retries + 1
        )))
    }

    fn exchange(&self, method: &str, body: Option<&str>) -> Result<(u16, String), String> {
        let addr = (self.host.as_str(), self.port)
            .to_socket_addrs()
            .map_err(|e| e.to_string())?
            .next()
            .ok_or("no address")?;
        let mut stream =
            TcpStream::connect_timeout(&addr, self.timeout).map_err(|e| e.to_string())?;
        stream
            .set_read_timeout(Some(self.timeout))
            .map_err(|e| e.to_string())?;
        stream
            .set_write_timeout(Some(self.timeout))
            .map_err(|e| e.to_string())?;
        let body = body.unwrap_or("");
        let head = format!(
            "{method} {} HTTP/1.1\r\nHost: {}:{}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            self.path,
            self.host,
            self.port,
            body.len()
        );
        stream
            .write_all(head.as_bytes())
            .and_then(|_| stream.write_all(body.as_bytes()))
            .map_err(|e| e.to_string())?;
        let mut raw = Vec::new();
        stream
            .read_to_end(&mut raw)
            .map_err(|e| format!("reading the answer: {e}"))?;
        let text = String::from_utf8_lossy(&raw);
        let (head, body) = text
            .split_once("\r\n\r\n")
            .ok_or("an answer without headers")?;
        let code = head
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .ok_or("an answer without a status")?;
        Ok((code, body.to_string()))
    }
}

impl Transport for HttpModel {
    fn features(&self) -> Features {
        self.features
    }

    fn send(&self, mut request: Map<String, Value>) -> Result<Response, ModelError> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        request.insert("id".into(), id.into());
        let body = self.request("POST", Some(&Value::Object(request).to_string()))?;
        wire::parse_response(&body)
    }
}

impl AffordanceModel for HttpModel {
    fn metadata(&self) -> ModelMetadata {
        self.metadata.clone()
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        wire::predict(self, input)
    }

    fn predict_batch(&self, inputs: &[ModelInput]) -> Vec<Result<Vec<f32>, ModelError>> {
        wire::predict_batch(self, inputs)
    }
}
