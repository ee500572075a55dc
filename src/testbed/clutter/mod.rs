//! Clutter removal, the benchmark of VGN and GIGA (plus an instruction): each round drops a
//! few objects on the table (`pile`: into a box that is then lifted away; `packed`: standing
//! side by side), then observes the whole scene, plans, grasps, and removes what was lifted,
//! until the table is clear, the planner finds nothing or two grasps in a row fail. The
//! rates (grasp success, declutter, and with an instruction task success) come with Wilson
//! intervals; `grasps.csv` and `rounds.csv` are the files VGN logs.
//!
//! Use [`Clutter::load`] with [`ClutterOptions`] and [`run_clutter`] from code, `graspbed
//! clutter` from the command line, or a scenario file with a `[clutter]` table. Rounds are
//! independent, seeded by name, and run in parallel: results are the same for any thread
//! count and any sharding ([`crate::shard`]).

mod report;
mod round;
mod scene;
mod task;

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use report::{
    ClutterPart, ClutterRunInfo, ClutterSummary, RateSummary, merge_parts, part_files, read_part,
    write_clutter, write_part,
};
pub use round::{GraspRecord, GraspTimings, RoundEnd, RoundRecord, TaskOutcome, run_round};
pub use scene::{WORKSPACE_CENTRE, WORKSPACE_HALF};
pub use task::{Task, category_in};

use super::scenario::CameraSpec;
use crate::affordance::model::Model;
use crate::asset::{GripperAsset, ObjectAsset};
use crate::grasp::{Disturbances, GraspPolicy, GripperGeometry, TrialConfig};
use crate::progress::{Cancelled, Progress};
use crate::seed::derive_seed;
use crate::sensor::DepthNoise;
use crate::sensor::render::MeshBvhCache;
use crate::shard::Shard;
use crate::testbed::runner::Pool;

/// How a round's objects are put on the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Dropped in random orientations into a box on the table; the box is removed once they
    /// settle (VGN's `pile`).
    Pile,
    /// Standing upright side by side (VGN's `packed`).
    Packed,
}

impl SceneKind {
    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Pile => "pile",
            SceneKind::Packed => "packed",
        }
    }
}

impl FromStr for SceneKind {
    type Err = ClutterError;

    fn from_str(s: &str) -> Result<SceneKind, ClutterError> {
        match s.trim() {
            "pile" => Ok(SceneKind::Pile),
            "packed" => Ok(SceneKind::Packed),
            other => Err(ClutterError::UnknownScene(other.to_string())),
        }
    }
}

/// What the planner and the model are told of which point belongs to which object.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Segmentation {
    /// Nothing: one cloud of the whole scene (VGN's setting).
    #[default]
    None,
    /// Ground-truth instance ids ([`crate::grasp::Observation::instance_ids`]); a model
    /// scores each object's points on their own.
    Gt,
}

impl Segmentation {
    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Segmentation::None => "none",
            Segmentation::Gt => "gt",
        }
    }
}

impl FromStr for Segmentation {
    type Err = ClutterError;

    fn from_str(s: &str) -> Result<Segmentation, ClutterError> {
        match s.trim() {
            "none" => Ok(Segmentation::None),
            "gt" => Ok(Segmentation::Gt),
            other => Err(ClutterError::UnknownSegmentation(other.to_string())),
        }
    }
}

/// Why a clutter run cannot start (or its shards cannot be merged).
#[derive(Debug, thiserror::Error)]
pub enum ClutterError {
    /// `--scene` is neither `pile` nor `packed`.
    #[error("unknown scene kind `{0}`: use pile or packed")]
    UnknownScene(String),
    /// `--segmentation` is neither `none` nor `gt`.
    #[error("unknown segmentation `{0}`: use none or gt")]
    UnknownSegmentation(String),
    /// A count that must be positive is zero.
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    /// The object set cannot be read.
    #[error("object set {}: {message}", path.display())]
    Objects {
        /// The folder or file at fault.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The gripper cannot be loaded.
    #[error("gripper {}: {message}", path.display())]
    Gripper {
        /// Its folder.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The policy is unknown, or an outside planner cannot start.
    #[error("{0}")]
    Policy(String),
    /// The model SPEC does not start.
    #[error("model `{spec}`: {message}")]
    Model {
        /// The SPEC.
        spec: String,
        /// Why.
        message: String,
    },
    /// The instruction cannot be used for the task.
    #[error("instruction `{instruction}`: {message}")]
    Instruction {
        /// The instruction.
        instruction: String,
        /// Why.
        message: String,
    },
    /// Shards or files of a run that do not fit together.
    #[error("{0}")]
    Input(String),
    /// Writing or reading the run's files.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// The gripper a clutter run uses unless told otherwise.
pub const DEFAULT_GRIPPER: &str = "robots/franka_like";

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct ClutterOptions {
    /// The object set: a folder of object folders and/or a `set.toml` listing them.
    pub objects: PathBuf,
    /// Pile or packed.
    pub scene: SceneKind,
    /// Objects drawn per round.
    pub objects_per_round: usize,
    /// Rounds.
    pub rounds: usize,
    /// The policy's name.
    pub policy: String,
    /// The model SPEC, when the policy should see scores.
    pub model: Option<String>,
    /// The instruction of the language variant.
    pub instruction: Option<String>,
    /// What the planner is told of instances.
    pub segmentation: Segmentation,
    /// The run's seed.
    pub seed: u64,
    /// This process's share of the rounds.
    pub shard: Option<Shard>,
    /// The gripper folder.
    pub gripper: PathBuf,
    /// The cameras (looking at the workspace's centre unless they say otherwise).
    pub cameras: Vec<CameraSpec>,
    /// Depth noise.
    pub noise: DepthNoise,
    /// Points sampled from the scene's cloud.
    pub points: usize,
}

impl ClutterOptions {
    /// The protocol's defaults (5 objects, 100 rounds, antipodal, no model, two cameras
    /// above the table, no noise, 2048 points, the Franka-like hand) for `objects`.
    pub fn new(objects: impl Into<PathBuf>, scene: SceneKind) -> ClutterOptions {
        ClutterOptions {
            objects: objects.into(),
            scene,
            objects_per_round: 5,
            rounds: 100,
            policy: "antipodal".into(),
            model: None,
            instruction: None,
            segmentation: Segmentation::None,
            seed: 0,
            shard: None,
            gripper: crate::asset::arg_path(
                Path::new(DEFAULT_GRIPPER),
                crate::asset::Want::FolderWith("gripper.toml"),
            ),
            cameras: default_cameras(),
            noise: DepthNoise::default(),
            points: 2048,
        }
    }
}

/// Two views from opposite sides, 45 degrees above the table, 0.6 m from the workspace.
pub fn default_cameras() -> Vec<CameraSpec> {
    [45.0, 225.0]
        .map(|azimuth_deg| CameraSpec {
            azimuth_deg,
            elevation_deg: 50.0,
            distance: 0.6,
            ..CameraSpec::default()
        })
        .to_vec()
}

/// The protocol's grasp: approach, close, lift 10 cm, hold 0.5 s; no tugs, no shake.
pub fn protocol_config() -> TrialConfig {
    TrialConfig {
        lift_height: 0.10,
        hold_time: 0.5,
        disturbances: Disturbances::default(),
        ..TrialConfig::default()
    }
}

/// A clutter run ready to go: its options and everything loaded once.
pub struct Clutter {
    /// The options.
    pub options: ClutterOptions,
    /// The gripper.
    pub gripper: Arc<GripperAsset>,
    /// The gripper as planners see it.
    pub geometry: GripperGeometry,
    /// The object set.
    pub objects: Vec<Arc<ObjectAsset>>,
    /// The policy.
    pub policy: Arc<dyn GraspPolicy>,
    /// The model, when one scores the points.
    pub model: Option<Model>,
    /// The language task, with an instruction.
    pub task: Option<Task>,
    /// How grasps run.
    pub config: TrialConfig,
    /// Ray-casting structures of the meshes.
    pub bvhs: MeshBvhCache,
}

impl Clutter {
    /// Checks the options and loads the gripper, the object set, the policy and the model
    /// (their SPECs as `run` takes them: a shipped name, `external:...`, `http://...`).
    pub fn load(options: ClutterOptions) -> Result<Clutter, ClutterError> {
        Clutter::load_in(options, &mut Pool::default())
    }

    /// As [`Clutter::load`], taking the policy and the model from `pool` (where `graspbed
    /// run` and the Python package keep what they started, and in-process ones by name).
    pub fn load_in(options: ClutterOptions, pool: &mut Pool) -> Result<Clutter, ClutterError> {
        let policy = pool.policy(&options.policy).map_err(ClutterError::Policy)?;
        let model = match &options.model {
            None => None,
            Some(spec) => Some(pool.get(spec).map_err(|message| ClutterError::Model {
                spec: spec.clone(),
                message,
            })?),
        };
        Clutter::with(options, policy, model)
    }

    /// As [`Clutter::load`], with a policy and a model made in code (the options' names of
    /// them are then only labels).
    pub fn with(
        options: ClutterOptions,
        policy: Arc<dyn GraspPolicy>,
        model: Option<Model>,
    ) -> Result<Clutter, ClutterError> {
        if options.objects_per_round == 0 {
            return Err(ClutterError::Zero("objects per round"));
        }
        if options.rounds == 0 {
            return Err(ClutterError::Zero("rounds"));
        }
        if options.points == 0 {
            return Err(ClutterError::Zero("points"));
        }
        if options.cameras.is_empty() {
            return Err(ClutterError::Zero("cameras"));
        }
        let objects = scene::load_object_set(&options.objects)?;
        let gripper =
            Arc::new(
                GripperAsset::load(&options.gripper).map_err(|e| ClutterError::Gripper {
                    path: options.gripper.clone(),
                    message: e.to_string(),
                })?,
            );
        let task = match &options.instruction {
            None => None,
            Some(text) => Some(Task::of(text, &objects)?),
        };
        let config = protocol_config();
        let geometry = GripperGeometry::of(&gripper, config.approach_distance);
        Ok(Clutter {
            options,
            gripper,
            geometry,
            objects,
            policy,
            model,
            task,
            config,
            bvhs: MeshBvhCache::new(),
        })
    }

    /// The seed of round `id`.
    pub fn round_seed(&self, id: usize) -> u64 {
        derive_seed(self.options.seed, &["clutter", "round", &id.to_string()])
    }

    /// What the run's files say about how it was run.
    pub fn info(&self) -> ClutterRunInfo {
        let o = &self.options;
        ClutterRunInfo {
            scene: o.scene.name().into(),
            objects: o.objects.display().to_string(),
            object_set: self.objects.iter().map(|a| a.name.clone()).collect(),
            objects_per_round: o.objects_per_round,
            rounds: o.rounds,
            policy: o.policy.clone(),
            model: o.model.clone(),
            instruction: o.instruction.clone(),
            segmentation: o.segmentation.name().into(),
            seed: o.seed,
        }
    }
}

/// Runs the rounds this process owns (all of them unsharded), in parallel; the records come
/// back in round order whatever the thread count. `progress` hears of each round; once it
/// says [`Progress::cancelled`] no further round starts.
pub fn run_clutter(clutter: &Clutter, progress: &dyn Progress) -> Result<ClutterPart, Cancelled> {
    let shard = clutter.options.shard.unwrap_or(Shard::ALL);
    let ids: Vec<usize> = (0..clutter.options.rounds)
        .filter(|&k| shard.owns(k))
        .collect();
    progress.start("clutter rounds", ids.len());
    let rounds: Option<Vec<RoundRecord>> = ids
        .par_iter()
        .map(|&id| {
            if progress.cancelled() {
                return None;
            }
            let r = round::run_round(clutter, id);
            progress.advance(1);
            Some(r)
        })
        .collect();
    progress.finish();
    Ok(ClutterPart {
        graspbed: env!("CARGO_PKG_VERSION").into(),
        info: clutter.info(),
        shard: [shard.index, shard.count],
        rounds: rounds.ok_or(Cancelled)?,
    })
}

/// The options of a scenario's `[clutter]` table, with `graspbed run`'s overrides (rounds
/// from `trials`, the seed, the policy and the model); `None` when it has no such table.
pub fn options_of_scenario(
    s: &super::scenario::Scenario,
    run: &super::runner::RunOptions,
) -> Option<ClutterOptions> {
    let c = s.clutter.as_ref()?;
    // Without [[camera]] a scenario has one default camera; clutter then uses its own two.
    let cameras = if s.cameras == vec![CameraSpec::default()] {
        default_cameras()
    } else {
        s.cameras.clone()
    };
    Some(ClutterOptions {
        objects_per_round: c.objects_per_round,
        rounds: run.trials.unwrap_or(c.rounds),
        policy: run.policy.clone().unwrap_or_else(|| s.policy.value.clone()),
        model: run
            .model
            .clone()
            .or_else(|| c.model.as_ref().map(|m| m.value.clone())),
        instruction: c.instruction.clone(),
        segmentation: c.segmentation,
        seed: run.seed.unwrap_or(s.seed),
        shard: None,
        gripper: s.gripper.clone(),
        cameras,
        noise: s.noise,
        points: s.points,
        ..ClutterOptions::new(c.objects.clone(), c.scene)
    })
}

/// Runs a clutter scenario for `graspbed run` and judges its `[expect]` bounds (unless the
/// run changed its policy or model); its report has no cells, only the clutter rates.
pub fn run_scenario(
    s: super::scenario::Scenario,
    run: &super::runner::RunOptions,
    pool: &mut Pool,
    progress: &dyn Progress,
) -> Result<super::report::ScenarioReport, super::runner::RunError> {
    let fail = |e: ClutterError| {
        super::scenario::ScenarioError::invalid(
            &s.file,
            crate::error::field("clutter"),
            e.to_string(),
        )
    };
    let Some(options) = options_of_scenario(&s, run) else {
        return Err(fail(ClutterError::Input(
            "the scenario has no [clutter] table".into(),
        ))
        .into());
    };
    let spec_model = s
        .clutter
        .as_ref()
        .and_then(|c| c.model.as_ref().map(|m| m.value.clone()));
    let judged = options.policy == s.policy.value && options.model == spec_model;
    let clutter = Clutter::load_in(options, pool).map_err(fail)?;
    let part = run_clutter(&clutter, progress)?;
    let summary = part.summary();
    let unmet = if judged {
        summary.unmet(&s.expect)
    } else {
        Vec::new()
    };
    Ok(super::report::ScenarioReport {
        name: s.name.clone(),
        file: s.file.display().to_string(),
        description: s.description.clone(),
        instruction: clutter.options.instruction.clone().unwrap_or_default(),
        affordance: clutter
            .task
            .as_ref()
            .map_or(String::new(), |t| t.affordance.name().to_string()),
        gripper: s.gripper.display().to_string(),
        expect: s.expect.clone(),
        judged,
        unmet,
        cells: Vec::new(),
        pictures: Vec::new(),
        clutter: Some(summary),
    })
}
