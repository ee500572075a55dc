//! Grasp planners outside graspbed (`--policy "external:PROGRAM ARG..."`, `--policy
//! http://HOST:PORT/PATH`): a GraspNet-, Contact-GraspNet- or VGN-style network served over
//! the protocol of docs/policy-protocol.md, on the transports the models use
//! ([`crate::rpc`]: a subprocess restarted when it crashes or hangs, or an HTTP server).
//!
//! Use [`RemotePolicy::start`] / [`RemotePolicy::connect`] from code, or
//! [`super::policy_from_spec`] with a SPEC string.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::wire::{self, PlannerInfo};
use super::{GraspPolicy, Observation, PlannedGrasp, PolicyError};
use crate::grasp::GripperGeometry;
use crate::rpc::{Channel, Http, HttpOptions, Subprocess};

/// A planner served outside graspbed over any [`Channel`].
pub struct RemotePolicy<C: Channel> {
    channel: C,
    info: PlannerInfo,
}

/// A planner that is a local program speaking JSON lines.
pub type ExternalPolicy = RemotePolicy<Subprocess>;

/// A planner behind a URL.
pub type HttpPolicy = RemotePolicy<Http>;

impl<C: Channel> RemotePolicy<C> {
    /// The planner on `channel`, once its handshake is read.
    pub fn on(channel: C) -> Result<RemotePolicy<C>, String> {
        let info = wire::parse_handshake(channel.handshake())?;
        Ok(RemotePolicy { channel, info })
    }

    /// What the planner announced.
    pub fn info(&self) -> &PlannerInfo {
        &self.info
    }
}

impl RemotePolicy<Subprocess> {
    /// Starts `argv[0]` with the rest as arguments and reads its handshake; `timeout` is the
    /// budget of the handshake and of each request.
    pub fn start(
        argv: Vec<String>,
        timeout: std::time::Duration,
    ) -> Result<ExternalPolicy, String> {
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
        let answer = self
            .channel
            .call(request)
            .map_err(|e| PolicyError::Planner(e.0))?;
        wire::parse_answer(&answer, observation)
    }
}
