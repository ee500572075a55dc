//! Grasps, where they come from and how they are judged: a [`Grasp`] is a TCP pose and an
//! opening; policies propose them from observations, a trial executes one in a world and
//! records a [`TrialOutcome`], and scoring says whether it held and touched the right part.

pub mod geometry;
pub mod policy;
pub mod quality;
pub mod score;
pub mod trial;

pub use geometry::GripperGeometry;
pub mod table;

pub use policy::{
    CameraView, GraspPolicy, Observation, PlannedGrasp, PolicyError, UnknownPolicy, policy_by_name,
};
pub use quality::{ContactPoint, GraspQuality, QualityOptions, grasp_quality};
pub use score::{TaskFailure, TaskScore, score_outcome};
pub use table::trial_on_table;
pub use trial::{
    Disturbances, FailureCause, Grasp, GraspTarget, Phase, TrialConfig, TrialOutcome,
    execute_grasp, execute_grasp_in, run_trial,
};
