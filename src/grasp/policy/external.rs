//! Grasp planners outside graspbed (`--policy "external:PROGRAM ARG..."`, `--policy
//! http://HOST:PORT/PATH`): a GraspNet-, Contact-GraspNet- or VGN-style network served over
//! the protocol of docs/policy-protocol.md, on the transports the models use
//! ([`crate::rpc`]: a subprocess restarted when it crashes or hangs, or an HTTP server).
//!
//! Use [`RemotePolicy::start`] / [`RemotePolicy::connect`] from code, or
//! [`super::policy_from_spec`] with a SPEC string. A planner that announces `batch` gets the
//! observations of trials running at the same time in one request ([`Gather`]), as a GPU
//! network wants them.

use std::collections::BTreeMap;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Map, Value};

use super::wire::{self, PlannerInfo};
use super::{GraspPolicy, Observation, PlannedGrasp, PolicyError};
use crate::grasp::GripperGeometry;
use crate::rpc::{Channel, Http, HttpOptions, Subprocess};

/// A planner served outside graspbed over any [`Channel`].
pub struct RemotePolicy<C: Channel> {
    channel: C,
    info: PlannerInfo,
    gather: Gather,
}

/// A planner that is a local program speaking JSON lines.
pub type ExternalPolicy = RemotePolicy<Subprocess>;

/// A planner behind a URL.
pub type HttpPolicy = RemotePolicy<Http>;

impl<C: Channel> RemotePolicy<C> {
    /// The planner on `channel`, once its handshake is read.
    pub fn on(channel: C) -> Result<RemotePolicy<C>, String> {
        let info = wire::parse_handshake(channel.handshake())?;
        Ok(RemotePolicy {
            channel,
            info,
            gather: Gather::new(Gather::MAX_BATCH, Gather::MAX_WAIT),
        })
    }

    /// What the planner announced.
    pub fn info(&self) -> &PlannerInfo {
        &self.info
    }

    /// For a planner that announced `batch`: at most `max_batch` observations per request,
    /// gathered for at most `max_wait` after the first (defaults [`Gather::MAX_BATCH`],
    /// [`Gather::MAX_WAIT`]).
    pub fn batching(mut self, max_batch: usize, max_wait: Duration) -> RemotePolicy<C> {
        self.gather = Gather::new(max_batch, max_wait);
        self
    }

    /// One request's answer: alone, or in a batch with the requests of other trials.
    fn ask(&self, request: Map<String, Value>) -> Result<Value, PolicyError> {
        if !self.info.batch {
            return self
                .channel
                .call(request)
                .map_err(|e| PolicyError::Planner(e.0));
        }
        self.gather.ask(request, |requests| {
            let count = requests.len();
            let mut batch = Map::new();
            batch.insert(
                "batch".into(),
                Value::Array(requests.into_iter().map(Value::Object).collect()),
            );
            match self.channel.call(batch) {
                Ok(answer) => match wire::batch_answers(&answer, count) {
                    Ok(answers) => answers.into_iter().map(Ok).collect(),
                    Err(e) => vec![Err(e); count],
                },
                Err(e) => vec![Err(PolicyError::Planner(e.0)); count],
            }
        })
    }
}

impl RemotePolicy<Subprocess> {
    /// Starts `argv[0]` with the rest as arguments and reads its handshake; `timeout` is the
    /// budget of the handshake and of each request.
    pub fn start(argv: Vec<String>, timeout: Duration) -> Result<ExternalPolicy, String> {
        RemotePolicy::on(Subprocess::start(argv, timeout).map_err(|e| e.0)?)
    }
}

impl RemotePolicy<Http> {
    /// Connects to `url` with `options` and reads its handshake.
    pub fn connect(url: &str, options: &HttpOptions) -> Result<HttpPolicy, String> {
        let channel = Http::connect(url, options).map_err(|e| e.0)?;
        RemotePolicy::on(channel).map_err(|e| format!("{url}: {e}"))
    }
}

impl<C: Channel> GraspPolicy for RemotePolicy<C> {
    fn name(&self) -> &str {
        &self.info.name
    }

    /// The model's scores are always sent when a model ran; the planner may ignore them.
    fn uses_scores(&self) -> bool {
        false
    }

    fn wants_depth(&self) -> bool {
        self.info.depth
    }

    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        let request = wire::request(observation, gripper, &self.info, rng.next_u64());
        let answer = self.ask(request)?;
        wire::parse_answer(&answer, observation)
    }
}

/// Gathers the requests of trials planning at the same time into batches: the first caller
/// to find requests waiting and no batch being gathered leads, waits up to `max_wait` for
/// more (or until `max_batch`), sends them as one, and hands each caller its own answer.
/// Each answer depends only on its own request, so which trials share a batch changes
/// nothing in the results.
pub struct Gather {
    max_batch: usize,
    max_wait: Duration,
    state: Mutex<Queue>,
    changed: Condvar,
}

#[derive(Default)]
struct Queue {
    next: u64,
    waiting: Vec<(u64, Map<String, Value>)>,
    done: BTreeMap<u64, Result<Value, PolicyError>>,
    leading: bool,
}

impl Gather {
    /// The most requests in one batch by default (as for models).
    pub const MAX_BATCH: usize = crate::affordance::model::MAX_BATCH;
    /// How long a batch waits for more requests by default.
    pub const MAX_WAIT: Duration = Duration::from_millis(5);

    fn new(max_batch: usize, max_wait: Duration) -> Gather {
        Gather {
            max_batch: max_batch.max(1),
            max_wait,
            state: Mutex::new(Queue::default()),
            changed: Condvar::new(),
        }
    }

    /// `request`'s answer, sent by whichever caller leads its batch through `send` (which
    /// returns one result per request, in order).
    fn ask(
        &self,
        request: Map<String, Value>,
        send: impl Fn(Vec<Map<String, Value>>) -> Vec<Result<Value, PolicyError>>,
    ) -> Result<Value, PolicyError> {
        let lock = || self.state.lock().unwrap_or_else(|p| p.into_inner());
        let mut q = lock();
        let ticket = q.next;
        q.next += 1;
        q.waiting.push((ticket, request));
        self.changed.notify_all();
        loop {
            if let Some(result) = q.done.remove(&ticket) {
                return result;
            }
            if !q.leading && q.waiting.iter().any(|(t, _)| *t == ticket) {
                q.leading = true;
                let deadline = Instant::now() + self.max_wait;
                while q.waiting.len() < self.max_batch {
                    let now = Instant::now();
                    if now >= deadline {
                        break;
                    }
                    q = self
                        .changed
                        .wait_timeout(q, deadline - now)
                        .unwrap_or_else(|p| p.into_inner())
                        .0;
                }
                let take = q.waiting.len().min(self.max_batch);
                let (tickets, requests): (Vec<u64>, Vec<_>) = q.waiting.drain(..take).unzip();
                drop(q);
                let count = tickets.len();
                // Followers wait on this leader: a panic in `send` must still answer them.
                let results =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| send(requests)))
                        .unwrap_or_else(|_| {
                            vec![
                                Err(PolicyError::Planner("sending the batch panicked".into()));
                                count
                            ]
                        });
                q = lock();
                for (t, r) in tickets.into_iter().zip(results) {
                    q.done.insert(t, r);
                }
                q.leading = false;
                self.changed.notify_all();
                continue;
            }
            q = self.changed.wait(q).unwrap_or_else(|p| p.into_inner());
        }
    }
}
