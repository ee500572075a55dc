//! Grasp policies: from what a robot observes (a partial cloud with normals, the model's
//! scores, the gripper's geometry) to ranked grasps.
//!
//! A policy is handed an [`Observation`], which holds points, normals and predicted scores
//! and has no field for ground truth: no policy can read the labels, by construction.

mod antipodal;
mod baseline;
pub mod convention;
pub mod external;
pub mod wire;

use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::Serialize;

pub use antipodal::{Antipodal, AntipodalOptions};
pub use baseline::{Centroid, RandomGrasp};
pub use convention::Convention;
pub use external::{ExternalPolicy, HttpPolicy, RemotePolicy};

use super::Grasp;
use super::geometry::GripperGeometry;
use crate::sensor::{Camera, DepthFrame};

/// What a policy sees, all in the world frame. There is no field for ground truth, so no
/// policy can be handed the labels:
///
/// ```compile_fail
/// let labels = [[0.0f32; 18]; 1];
/// let seen = graspbed::grasp::Observation {
///     labels: &labels,
///     ..graspbed::grasp::Observation::of_cloud(&[[0.0; 3]], &[[0.0, 0.0, 1.0]])
/// };
/// ```
///
/// Build one with [`Observation::of_cloud`] and struct update syntax for the rest.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The target object's observed points.
    pub points: &'a [[f32; 3]],
    /// Their unit normals (facing the camera that saw them).
    pub normals: &'a [[f32; 3]],
    /// The model's score per point, when a model was asked.
    pub scores: Option<&'a [f32]>,
    /// The object instance each point belongs to, only when the run gives ground-truth
    /// segmentation (clutter with `--segmentation gt`); `None` otherwise.
    pub instance_ids: Option<&'a [u32]>,
    /// Other observed points of the scene (other objects) the hand must not sweep through.
    pub obstacles: &'a [[f32; 3]],
    /// Height of the table plane.
    pub table_z: f32,
    /// The instruction the trial was given.
    pub instruction: &'a str,
    /// The cameras that made the cloud, in the scenario's order (their depth images only for
    /// a policy that [asks for them](GraspPolicy::wants_depth)).
    pub cameras: &'a [CameraView],
    /// The gripper's opening range, metres: fully closed and fully open, between the pads.
    pub opening_range: [f32; 2],
}

impl<'a> Observation<'a> {
    /// An observation of a bare cloud: no scores, no instance ids, no obstacles, the table at
    /// z = 0, no instruction, no cameras and an unknown opening range (`[0, inf]`).
    pub fn of_cloud(points: &'a [[f32; 3]], normals: &'a [[f32; 3]]) -> Observation<'a> {
        Observation {
            points,
            normals,
            scores: None,
            instance_ids: None,
            obstacles: &[],
            table_z: 0.0,
            instruction: "",
            cameras: &[],
            opening_range: [0.0, f32::INFINITY],
        }
    }
}

/// One camera of an observation: its intrinsics and pose (a [`Camera`]) and, when the policy
/// asked, the depth frame it rendered (noisy, as the cloud was made from it).
#[derive(Clone, Debug)]
pub struct CameraView {
    /// Intrinsics, image size and pose (camera to world).
    pub camera: Camera,
    /// The depth frame, when [`GraspPolicy::wants_depth`].
    pub depth: Option<DepthFrame>,
}

/// A grasp a policy proposes, with why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedGrasp {
    /// The grasp to execute.
    pub grasp: Grasp,
    /// The planned contacts (points on the cloud, world frame) when the policy chose some.
    pub contacts: Option<[[f32; 3]; 2]>,
    /// The contacts' normals, as observed.
    pub contact_normals: Option<[[f32; 3]; 2]>,
    /// The policy's ranking score (higher first).
    pub rank_score: f32,
}

/// Why a policy could not plan.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// The policy needs the model's scores and none were given.
    #[error("policy `{0}` needs a model's scores")]
    NeedsScores(&'static str),
    /// The observation is unusable.
    #[error("the observation is unusable: {0}")]
    BadObservation(String),
    /// An outside planner failed (crashed, hung, refused) or answered something unusable
    /// (not finite, a rotation that is not orthonormal, a width outside the opening): the
    /// trial fails as `PlannerError` with this reason.
    #[error("{0}")]
    Planner(String),
}

/// A grasp policy.
pub trait GraspPolicy: Send + Sync {
    /// The policy's name as written in reports.
    fn name(&self) -> &str;

    /// Whether it reads the model's scores.
    fn uses_scores(&self) -> bool {
        false
    }

    /// Whether it reads the cameras' depth images ([`CameraView::depth`]); rendering keeps
    /// them only for a policy that does.
    fn wants_depth(&self) -> bool {
        false
    }

    /// Ranked grasps, best first; empty when it finds none. The observation is checked
    /// first (as many normals and scores as points, all finite); an empty cloud has no grasp.
    fn propose(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        check(observation)?;
        if observation.points.is_empty() {
            return Ok(Vec::new());
        }
        self.plan(observation, gripper, rng)
    }

    /// The policy proper, on a checked, non-empty observation.
    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError>;
}

/// The shipped policies' names.
pub const POLICY_NAMES: [&str; 4] = ["centroid", "random", "antipodal", "affordance"];

/// A policy name that is not one of [`POLICY_NAMES`] nor an outside planner's SPEC.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown policy `{0}`: use {names}, \"external:PROGRAM ARG...\" or http://HOST:PORT/PATH",
    names = POLICY_NAMES.join(", ")
)]
pub struct UnknownPolicy(pub String);

/// Why a policy SPEC gave no policy.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PolicySpecError {
    /// Not a name nor a SPEC graspbed knows.
    #[error(transparent)]
    Unknown(#[from] UnknownPolicy),
    /// An outside planner that could not be started or reached.
    #[error("cannot start policy `{0}`: {1}")]
    Start(String, String),
}

/// What a policy SPEC names, checked without starting anything (scenario files are checked
/// when read; their planners start when they run).
pub fn check_policy_spec(spec: &str) -> Result<(), UnknownPolicy> {
    let s = spec.trim();
    let url = s
        .strip_prefix("http://")
        .or_else(|| s.strip_prefix("https://"));
    let remote = s
        .strip_prefix("external:")
        .is_some_and(|rest| !crate::rpc::parse_argv(rest).is_empty())
        || url.is_some_and(|rest| !rest.is_empty());
    if POLICY_NAMES.contains(&s) || remote {
        Ok(())
    } else {
        Err(UnknownPolicy(spec.into()))
    }
}

/// The policy a SPEC names: a shipped policy's name ([`POLICY_NAMES`]), `external:PROGRAM
/// ARG...` (a planner on stdin/stdout, argv split as for models, never a shell) or
/// `http://HOST:PORT/PATH` / `https://...` (token and CA file from the environment, as for
/// models); `timeout` is an outside planner's budget per request.
pub fn policy_from_spec(
    spec: &str,
    timeout: std::time::Duration,
) -> Result<Box<dyn GraspPolicy>, PolicySpecError> {
    check_policy_spec(spec)?;
    let s = spec.trim();
    let start = |e: String| PolicySpecError::Start(s.to_string(), e);
    if let Some(rest) = s.strip_prefix("external:") {
        let argv = crate::rpc::parse_argv(rest);
        return Ok(Box::new(
            ExternalPolicy::start(argv, timeout).map_err(start)?,
        ));
    }
    if s.starts_with("http://") || s.starts_with("https://") {
        let options = crate::rpc::HttpOptions::from_env(timeout, 3);
        return Ok(Box::new(HttpPolicy::connect(s, &options).map_err(start)?));
    }
    Ok(policy_by_name(s)?)
}

/// The shipped policy called `name`, with default options.
pub fn policy_by_name(name: &str) -> Result<Box<dyn GraspPolicy>, UnknownPolicy> {
    Ok(match name {
        "centroid" => Box::new(Centroid),
        "random" => Box::new(RandomGrasp),
        "antipodal" => Box::new(Antipodal::new(AntipodalOptions::default())),
        "affordance" => Box::new(Antipodal::new(AntipodalOptions {
            score_threshold: Some(0.5),
            ..AntipodalOptions::default()
        })),
        _ => return Err(UnknownPolicy(name.into())),
    })
}

/// The TCP orientation with approach `z` and closing axis `y` (made orthogonal to `z`).
pub fn tcp_rotation(approach: Vector, closing: Vector) -> Rotation {
    let z = approach.normalize();
    let y = (closing - z * closing.dot(z)).normalize();
    let x = y.cross(z);
    Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(x, y, z))
}

/// A grasp at `centre` with approach `z`, closing axis `y` and opening `width`.
pub fn grasp_at(centre: Vector, approach: Vector, closing: Vector, width: f32) -> Grasp {
    Grasp {
        tcp: Pose::from_parts(centre, tcp_rotation(approach, closing)),
        width: Some(width),
    }
}

/// Checks the observation's shape: as many normals (and scores) as points, all finite.
fn check(observation: &Observation) -> Result<(), PolicyError> {
    let n = observation.points.len();
    if observation.normals.len() != n {
        return Err(PolicyError::BadObservation(format!(
            "{} normals for {n} points",
            observation.normals.len()
        )));
    }
    if let Some(s) = observation.scores
        && s.len() != n
    {
        return Err(PolicyError::BadObservation(format!(
            "{} scores for {n} points",
            s.len()
        )));
    }
    if let Some(ids) = observation.instance_ids
        && ids.len() != n
    {
        return Err(PolicyError::BadObservation(format!(
            "{} instance ids for {n} points",
            ids.len()
        )));
    }
    if observation
        .points
        .iter()
        .chain(observation.normals)
        .any(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(PolicyError::BadObservation(
            "a point or normal is not finite".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_specs_are_checked_without_starting_anything() {
        for ok in [
            "antipodal",
            " affordance ",
            "external:python3 planner.py --ckpt \"my net.pt\"",
            "http://x",
            "https://gpu:8443/plan",
        ] {
            assert_eq!(check_policy_spec(ok), Ok(()), "{ok}");
        }
        for bad in [
            "antipodall",
            "external:",
            "external:   ",
            "http://",
            "ftp://x",
            "",
        ] {
            let e = check_policy_spec(bad).unwrap_err().to_string();
            assert!(
                e.contains("unknown policy") && e.contains("http://HOST"),
                "{e}"
            );
        }
    }
}
