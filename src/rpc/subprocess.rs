//! A server that is a local program: JSON lines on its stdin and stdout (`external:PROGRAM
//! ARG...` for models and planners).
//!
//! The program is started from an argv list, never through a shell, with stderr passed
//! through (its log lands in graspbed's). Its first line is the handshake. Each request has a
//! timeout; a server that crashes, hangs, closes its output or answers with another `id` is
//! killed, the request fails, and the next request starts a fresh server, which must announce
//! the same handshake as the first.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

use serde_json::{Map, Value};

use super::{Channel, RpcError, parse_json};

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

/// A program serving JSON lines, restarted when it fails.
pub struct Subprocess {
    argv: Vec<String>,
    timeout: Duration,
    /// The running server (none after a failure) and the last request id.
    server: Mutex<(Option<Server>, u64)>,
    handshake: String,
}

impl Subprocess {
    /// Starts `argv[0]` with the rest as arguments and waits up to `timeout` for its
    /// handshake line; `timeout` is also each request's budget.
    pub fn start(argv: Vec<String>, timeout: Duration) -> Result<Subprocess, RpcError> {
        if argv.is_empty() {
            return Err(RpcError("external: no program given".into()));
        }
        let (server, handshake) = spawn(&argv, timeout)?;
        Ok(Subprocess {
            argv,
            timeout,
            server: Mutex::new((Some(server), 0)),
            handshake,
        })
    }
}

/// Parses the part after `external:` into an argv list (whitespace separated, double quotes
/// group words); no shell is involved, so nothing else is special.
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

/// Starts the server and reads its handshake line.
fn spawn(argv: &[String], timeout: Duration) -> Result<(Server, String), RpcError> {
    let mut child = Command::new(&argv[0])
        .args(&argv[1..])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| RpcError(format!("cannot start `{}`: {e}", argv[0])))?;
    let stdin = child
        .stdin
        .take()
        .ok_or_else(|| RpcError("no stdin".into()))?;
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| RpcError("no stdout".into()))?;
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
    Ok((server, line))
}

fn receive(server: &mut Server, timeout: Duration, what: &str) -> Result<String, RpcError> {
    match server.lines.recv_timeout(timeout) {
        Ok(Ok(line)) => Ok(line),
        Ok(Err(e)) => Err(RpcError(format!("reading {what}: {e}"))),
        Err(RecvTimeoutError::Timeout) => Err(RpcError(format!(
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
            Err(RpcError(format!(
                "the server closed its output before {what} ({status})"
            )))
        }
    }
}

impl Channel for Subprocess {
    fn handshake(&self) -> &str {
        &self.handshake
    }

    fn call(&self, mut request: Map<String, Value>) -> Result<Value, RpcError> {
        let mut guard = self.server.lock().unwrap_or_else(|p| p.into_inner());
        let (slot, next_id) = &mut *guard;
        *next_id += 1;
        let id = *next_id;
        if slot.is_none() {
            let (server, handshake) = spawn(&self.argv, self.timeout)?;
            // Requests are encoded for what the first server announced.
            if parse_json(&handshake).ok() != parse_json(&self.handshake).ok() {
                return Err(RpcError(format!(
                    "the restarted server announced `{}`, the first one `{}`",
                    super::truncate(&handshake),
                    super::truncate(&self.handshake)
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
                .map_err(|e| RpcError(format!("writing the request: {e}")))?;
            let line = receive(server, self.timeout, &format!("request {id}"))?;
            let answer = parse_json(&line)?;
            let got = answer.get("id").and_then(Value::as_u64);
            if got != Some(id) {
                return Err(RpcError(format!("answer for id {got:?} to request {id}")));
            }
            Ok(answer)
        })();
        if result.is_err() {
            // The stream may be out of step: start afresh for the next request.
            *slot = None;
        }
        result
    }
}
