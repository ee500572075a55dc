//! One grasp of one object on the table, straight from asset paths: what `graspbed trial`
//! runs, and the quickest way to try a gripper on an object from code.

use std::path::Path;
use std::sync::Arc;

use super::{Grasp, TrialConfig, TrialOutcome, run_trial};
use crate::asset::{AssetError, GripperAsset, ObjectAsset};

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
    Ok(trial_on_table_of(&gripper, &object, grasp, config, seed))
}

/// [`trial_on_table`] with assets already loaded (the Python package's `graspbed.trial`
/// loads a gripper and an object once for many grasps).
pub fn trial_on_table_of(
    gripper: &Arc<GripperAsset>,
    object: &Arc<ObjectAsset>,
    grasp: &Grasp,
    config: &TrialConfig,
    seed: u64,
) -> TrialOutcome {
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    run_trial(gripper, &[(object.clone(), pose)], 0, grasp, config, seed)
}
