//! Grasps and their physical execution: a [`Grasp`] is a TCP pose and an opening; a trial
//! executes it in a fresh world and records a [`TrialOutcome`].

pub mod quality;
pub mod trial;

pub use quality::{ContactPoint, GraspQuality, QualityOptions, grasp_quality};
pub use trial::{Disturbances, FailureCause, Grasp, Phase, TrialConfig, TrialOutcome, run_trial};
