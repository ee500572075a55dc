//! What the command line runs, as library calls: asset checks, single trials on the table,
//! the demo and the benchmarks.

pub mod bench;
pub mod chart;
pub mod check;
pub mod compare;
pub mod dataset;
pub mod demo;
pub mod episode;
pub mod eval;
pub mod metrics;
pub mod picture;
pub mod render;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod stats;
pub mod train;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::asset::{AssetError, GripperAsset, ObjectAsset};
use crate::grasp::{Grasp, TrialConfig, TrialOutcome, run_trial};

/// The folder graspbed was built from, where the shipped robots/ and objects/ live.
pub fn shipped_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One grasp of one object standing in its rest pose on the table at the origin.
pub fn trial_on_table(
    gripper: &Path,
    object: &Path,
    grasp: &Grasp,
    config: &TrialConfig,
    seed: u64,
) -> Result<TrialOutcome, AssetError> {
    let gripper = Arc::new(GripperAsset::load(gripper)?);
    let object = Arc::new(ObjectAsset::load(object)?);
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    Ok(run_trial(
        &gripper,
        &[(object, pose)],
        0,
        grasp,
        config,
        seed,
    ))
}
