//! graspbed: a simulation-in-the-loop grasp testbed for language-conditioned affordance models.
//!
//! A rapier scene loads URDF grippers and mesh objects, executes grasps for real and records
//! why each one held or failed; a ray-cast depth camera renders labelled partial point clouds
//! for models and for synthetic datasets. The data flow (see DESIGN.md): immutable
//! [`asset`]s are loaded once and shared by `Arc`; a [`sim::World`] is the mutable state of one
//! trial; [`sensor`] renders a world; [`grasp`] runs trials; [`run`] holds what the command
//! line runs. [`prelude`] re-exports the types most programs need.

pub mod affordance;
pub mod asset;
pub mod grasp;
pub mod io;
pub mod panic;
pub mod run;
pub mod sensor;
pub mod sim;

/// The types most programs use, in one import: `use graspbed::prelude::*;`.
pub mod prelude {
    pub use crate::asset::{
        Affordance, AssetError, Category, GripperAsset, ObjectAsset, TriangleMesh,
    };
    pub use crate::grasp::{
        Disturbances, FailureCause, Grasp, TrialConfig, TrialOutcome, run_trial,
    };
    pub use crate::sensor::render::{MeshBvhCache, RenderScene};
    pub use crate::sensor::{Camera, CameraBuilder, DepthFrame, DepthNoise, PointCloud};
    pub use crate::sim::{SimParams, World, WorldBuilder};
}
