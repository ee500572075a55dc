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
//! request starts a fresh server.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

use serde_json::{Map, Value};

use super::model::{AffordanceModel, ModelError, ModelInput, ModelMetadata};
use super::wire::{self, Features, Response, Transport};

pub use super::wire::PROTOCOL_VERSION;

/// A running server.
struct Server {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<std::io::Result<String>>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A model served by a subprocess.
pub struct ExternalModel {
    argv: Vec<String>,
    timeout: Duration,
    server: Mutex<(Option<Server>, u64)>,
    metadata: ModelMetadata,
    features: Features,
}

impl ExternalModel {
    /// Starts `argv[0]` with the rest as arguments and waits for its handshake.
    pub fn start(argv: Vec<String>, timeout: Duration) -> Result<ExternalModel, ModelError> {
        if argv.is_empty() {
            return Err(ModelError::Failed("external: no program given".into()));
        }
        let (server, metadata, features) = spawn(&argv, timeout)?;
        Ok(ExternalModel {
            argv,
            timeout,
            server: Mutex::new((Some(server), 0)),
            metadata,
            features,
        })
    }

    /// Parses the part after `external:` into an argv list (whitespace separated, double
    /// quotes group words).
    pub fn parse_argv(spec: &str) -> Vec<String> {
        let mut out = Vec::new();
        let mut cur = String::new();
        let mut quoted = false;
        let mut any = false;
        for c in spec.chars() {
            match c {
                '"' => {
                    quoted = !quoted;
                    any = true;
                }
                c if c.is_whitespace() && !quoted => {
                    if any {
                        out.push(std::mem::take(&mut cur));
                        any = false;
                    }
                }
                c => {
                    cur.push(c);
                    any = true;
                }
            }
        }
        if any {
            out.push(cur);
        }
        out
    }
}

/// Starts the server and reads its handshake.
fn spawn(
    argv: &[String],
    timeout: Duration,
) -> Result<(Server, ModelMetadata, Features), ModelError> {
    let mut child = Command::new(&argv[0])
        .args(&argv[1..])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| ModelError::Failed(format!("cannot start `{}`: {e}", argv[0])))?;
    let stdin = child
        .stdin
        .take()
        .ok_or_else(|| ModelError::Failed("no stdin".into()))?;
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| ModelError::Failed("no stdout".into()))?;
    // A reader thread turns the blocking pipe into a channel the caller can wait on with a
    // timeout; it ends when the pipe closes.
    let (tx, lines) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let stop = line.is_err();
            if tx.send(line).is_err() || stop {
                break;
            }
        }
    });
    let mut server = Server {
        child,
        stdin,
        lines,
    };
    let line = receive(&mut server, timeout, "the handshake")?;
    let (metadata, features) = wire::parse_handshake(&line)?;
    Ok((server, metadata, features))
}

fn receive(server: &mut Server, timeout: Duration, what: &str) -> Result<String, ModelError> {
    match server.lines.recv_timeout(timeout) {
        Ok(Ok(line)) => Ok(line),
        Ok(Err(e)) => Err(ModelError::Failed(format!("reading {what}: {e}"))),
        Err(RecvTimeoutError::Timeout) => Err(ModelError::Failed(format!(
            "no answer to {what} within {:.1} s",
            timeout.as_secs_f32()
        ))),
        Err(RecvTimeoutError::Disconnected) => {
            let status = server
                .child
                .try_wait()
                .ok()
                .flatten()
                .map_or("still running".to_string(), |s| s.to_string());
            Err(ModelError::Failed(format!(
                "the server closed its output before {what} ({status})"
            )))
        }
    }
}

impl Transport for ExternalModel {
    fn features(&self) -> Features {
        self.features
    }

    fn send(&self, mut request: Map<String, Value>) -> Result<Response, ModelError> {
        let mut guard = self.server.lock().unwrap_or_else(|p| p.into_inner());
        let (slot, next_id) = &mut *guard;
        *next_id += 1;
        let id = *next_id;
        if slot.is_none() {
            let (server, _, features) = spawn(&self.argv, self.timeout)?;
            // Requests are encoded for what the first server announced.
            if features != self.features {
                return Err(ModelError::Failed(format!(
                    "the restarted server announced {features:?}, the first one {:?}",
                    self.features
                )));
            }
            *slot = Some(server);
        }
        let Some(server) = slot.as_mut() else {
            unreachable!("just started")
        };
        request.insert("id".into(), id.into());
        let result = (|| {
            writeln!(server.stdin, "{}", Value::Object(request))
                .and_then(|_| server.stdin.flush())
                .map_err(|e| ModelError::Failed(format!("writing the request: {e}")))?;
            let line = receive(server, self.timeout, &format!("request {id}"))?;
            let response = wire::parse_response(&line)?;
            if response.id != Some(id) {
                return Err(ModelError::Failed(format!(
                    "answer for id {:?} to request {id}",
                    response.id
                )));
            }
            Ok(response)
        })();
        if result.is_err() {
            // The stream may be out of step: start afresh for the next request.
            *slot = None;
        }
        result
    }
}

impl AffordanceModel for ExternalModel {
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
