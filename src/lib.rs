#![warn(missing_docs)]

//! graspbed: a simulation-in-the-loop grasp testbed for language-conditioned affordance models.
//!
//! A rapier scene loads URDF grippers and mesh objects, executes grasps for real and records
//! why each one held or failed; a ray-cast depth camera renders labelled partial point clouds
//! for models and for synthetic datasets. The layers, in data-flow order (ARCHITECTURE.md):
//!
//! - [`asset`]: immutable descriptions read from disk (grippers, objects, meshes, labels), the
//!   embedded copy of the shipped assets and the lookup of a named asset;
//! - [`sim`]: the rapier state of one trial ([`sim::World`]); [`sensor`]: cameras, ray
//!   casting, noise and point clouds;
//! - [`affordance`]: instructions, the [`affordance::model::AffordanceModel`] trait and the
//!   models, the benchmark's metrics;
//! - [`grasp`]: grasps, policies, the physical trial and its scoring;
//! - [`testbed`]: the closed loop as a library (scenarios, episodes, runs, comparisons);
//!   [`data`]: synthetic datasets and what reads them;
//! - [`report`]: the files runs write; [`cli`]: the command line, one function per verb.
//!
//! [`prelude`] re-exports the types most programs need.

pub mod affordance;
pub mod asset;
pub mod cli;
pub mod data;
pub mod error;
pub mod grasp;
pub mod io;
pub mod panic;
pub mod progress;
pub mod report;
pub mod rpc;
pub mod seed;
pub mod sensor;
pub mod shard;
pub mod sim;
pub mod testbed;

/// The math types of graspbed's public API ([`grasp::Grasp`]'s pose, positions, rotations),
/// re-exported from rapier so that a user need not depend on the same rapier version.
pub mod math {
    pub use rapier3d::math::{Matrix, Pose, Rotation, Vector};
}

/// The types most programs use, in one import: `use graspbed::prelude::*;`.
pub mod prelude {
    pub use crate::affordance::model::{
        AffordanceModel, Model, ModelError, ModelInput, ModelMetadata,
    };
    pub use crate::asset::{
        Affordance, AssetError, Category, GripperAsset, ObjectAsset, TriangleMesh, Want, locate,
    };
    pub use crate::grasp::{
        Disturbances, FailureCause, Grasp, GraspPolicy, Observation, PlannedGrasp, TrialConfig,
        TrialOutcome, policy_by_name, run_trial,
    };
    pub use crate::math::{Pose, Rotation, Vector};
    pub use crate::progress::{CancelFlag, Cancelled, Progress, Silent};
    pub use crate::sensor::render::{MeshBvhCache, RenderScene};
    pub use crate::sensor::{Camera, CameraBuilder, DepthFrame, DepthNoise, PointCloud};
    pub use crate::sim::{SimParams, World, WorldBuilder};
    pub use crate::testbed::episode::{ScenarioAssets, TrialRecord};
    pub use crate::testbed::runner::{Cell, CellResult, CellSummary, run_cell};
    pub use crate::testbed::scenario::{CameraSpec, ObjectSpec, Scenario, ScenarioBuilder};
}
