//! One trial of the closed loop: place and settle the scene, look at it with the scenario's
//! cameras, ask the model where to act, let the policy plan, execute the best grasp and score
//! it. Everything random derives from the trial's seed, so a trial is the same for every
//! policy and model that runs it (comparisons are paired) and on every thread count.

use std::sync::Arc;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use super::scenario::{CameraSpec, Placement, Scenario, ScenarioError};
use crate::affordance::model::resolved_label;
use crate::affordance::model::{GroundTruth, Model, ModelInput};
use crate::asset::label::TaskLabel;
use crate::asset::pose::rotation_from_rpy;
use crate::asset::{FreeLabels, GripperAsset, ObjectAsset};
use crate::grasp::quality::{ContactPoint, GraspQuality, QualityOptions, grasp_quality};
use crate::grasp::score::{
    TaskFailure, TaskScore, score_outcome, score_unexecuted, touching_contacts,
};
use crate::grasp::{
    CameraView, Grasp, GraspPolicy, GripperGeometry, Observation, PlannedGrasp, PolicyError,
    TrialConfig, TrialOutcome, execute_grasp,
};
use crate::seed::derive_seed;
use crate::sensor::render::{MeshBvhCache, RenderScene};
use crate::sensor::sampling::{SamplingMethod, sample_indices};
use crate::sensor::{Camera, CameraBuilder, DepthFrame, HitTarget, PointCloud};
use crate::sim::{World, WorldBuilder};

/// What every trial of a scenario shares, loaded once.
pub struct ScenarioAssets {
    /// The scenario.
    pub scenario: Scenario,
    /// Its gripper.
    pub gripper: Arc<GripperAsset>,
    /// The gripper as planners see it.
    pub geometry: GripperGeometry,
    /// Its objects, in the scenario's order.
    pub objects: Vec<Arc<ObjectAsset>>,
    /// The label the task means: one of the 18 or a free label the target carries.
    pub affordance: TaskLabel,
    /// How trials run.
    pub config: TrialConfig,
    /// Ray-casting structures of the object meshes.
    pub bvhs: MeshBvhCache,
}

impl ScenarioAssets {
    /// Loads the scenario's gripper and objects and settles what the task means.
    pub fn load(scenario: Scenario) -> Result<ScenarioAssets, ScenarioError> {
        let asset_error = |field: &str, e: &dyn std::fmt::Display| {
            ScenarioError::invalid(&scenario.file, crate::error::field(field), e.to_string())
        };
        if scenario.clutter.is_some() {
            return Err(asset_error(
                "clutter",
                &"a clutter scenario has rounds, not trials: run it with `graspbed run`",
            ));
        }
        let gripper = Arc::new(
            GripperAsset::load(&scenario.gripper).map_err(|e| asset_error("gripper", &e))?,
        );
        let objects = scenario
            .objects
            .iter()
            .map(|o| {
                ObjectAsset::load(&o.path)
                    .map(|a| Arc::new(o.mass.map_or_else(|| a.clone(), |m| a.with_mass(m))))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| asset_error("object.path", &e))?;
        let affordance = match scenario
            .affordance
            .clone()
            .or_else(|| resolved_label(&scenario.instruction).map(TaskLabel::Known))
        {
            Some(a) => a,
            None => {
                return Err(asset_error(
                    "instruction",
                    &format!(
                        "`{}` names no affordance: state `affordance = \"...\"`",
                        scenario.instruction
                    ),
                ));
            }
        };
        let target = &objects[scenario.target];
        let Some(labels) = &target.labels else {
            return Err(asset_error(
                "object.target",
                &format!(
                    "object `{}` has no affordance labels to score contacts against",
                    target.name
                ),
            ));
        };
        // A free label means something only on an object that carries it; one of the 18
        // reads as 0 where not annotated, as it always has.
        if let TaskLabel::Free(name) = &affordance
            && !labels.carries(&affordance)
        {
            return Err(ScenarioError::invalid_at(
                &scenario.file,
                scenario.affordance_line,
                crate::error::field("affordance"),
                format!(
                    "object `{}` does not carry the label `{name}`; it carries: {}",
                    target.name,
                    labels.carried_names().join(", ")
                ),
            ));
        }
        let config = scenario.trial.clone();
        let geometry = GripperGeometry::of(&gripper, config.approach_distance);
        Ok(ScenarioAssets {
            scenario,
            gripper,
            geometry,
            objects,
            affordance,
            config,
            bvhs: MeshBvhCache::new(),
        })
    }
}

/// Milliseconds spent in each stage of a trial (the only fields of a report that are not
/// deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Placing and settling the scene.
    pub scene_ms: f64,
    /// Rendering the views and building the clouds.
    pub render_ms: f64,
    /// The model's prediction.
    pub model_ms: f64,
    /// The policy's planning.
    pub plan_ms: f64,
    /// Executing the grasp (and any friction ladder).
    pub physics_ms: f64,
    /// The whole trial.
    pub total_ms: f64,
}

/// One rung of the friction ladder.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrictionRung {
    /// Friction coefficient of the fingers and the object.
    pub friction: f32,
    /// Whether the same grasp held.
    pub held: bool,
}

/// The physical outcome of a trial as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExecutedGrasp {
    /// The grasp executed (the policy's best).
    pub planned: PlannedGrasp,
    /// How many grasps the policy proposed.
    pub candidates: usize,
    /// The physical outcome.
    pub outcome: TrialOutcome,
    /// Analytic quality of the contacts that held (or touched).
    pub quality: Option<GraspQuality>,
    /// Analytic quality of the planned contacts, as observed.
    pub planned_quality: Option<GraspQuality>,
    /// The same grasp at other friction coefficients.
    pub friction_ladder: Vec<FrictionRung>,
}

/// Everything recorded of one trial.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialRecord {
    /// Trial index in its scenario.
    pub trial: usize,
    /// The trial's seed.
    pub seed: u64,
    /// Observed points of the target (before sampling).
    pub observed_points: usize,
    /// The grasp and what happened, when one was executed.
    pub executed: Option<ExecutedGrasp>,
    /// The task score.
    pub score: TaskScore,
    /// What went wrong before the physics, in words.
    pub error: Option<String>,
    /// Time spent per stage.
    pub timings: Timings,
}

impl TrialRecord {
    /// The record of a trial that ended before the physics (no view, no model answer, no
    /// grasp, a panic): its cause and message.
    fn unexecuted(
        trial: usize,
        seed: u64,
        failure: TaskFailure,
        error: String,
        observed_points: usize,
        timings: Timings,
    ) -> TrialRecord {
        TrialRecord {
            trial,
            seed,
            observed_points,
            executed: None,
            score: score_unexecuted(failure),
            error: Some(error),
            timings,
        }
    }
}

/// A trial's view, kept for pictures.
pub struct Capture {
    /// The first camera's frame, whole and noise-free.
    pub frame: DepthFrame,
    /// Index of the target object.
    pub target: usize,
    /// The sampled points (world) with the model's scores.
    pub scored: Vec<([f32; 3], f32)>,
    /// The executed grasp.
    pub grasp: Option<PlannedGrasp>,
    /// Where the fingers touched (world, at observation time).
    pub contacts: Vec<[f32; 3]>,
    /// Whether it held.
    pub held: bool,
}

/// The seed of trial `index` of `scenario`.
pub fn trial_seed(scenario: &Scenario, index: usize) -> u64 {
    derive_seed(
        scenario.seed,
        &[&scenario.name, "trial", &index.to_string()],
    )
}

/// What the cameras saw of one scene.
struct Observed {
    /// The target's sampled cloud (world frame, normals, ground-truth labels).
    cloud: PointCloud,
    /// The target's free labels at the same points (ground truth, for the oracle only).
    free: FreeLabels,
    /// Points of the other objects.
    obstacles: Vec<[f32; 3]>,
    /// Target points before sampling.
    observed: usize,
    first_frame: Option<DepthFrame>,
    /// Each camera, with its frame when the policy asked for depth.
    cameras: Vec<CameraView>,
}

/// Runs trial `index` of the scenario with `policy` and `model`; `capture` keeps the view for
/// a picture. A panic inside the trial (a bug in graspbed, rapier or parry) does not end the
/// run: the trial is recorded as [`TaskFailure::Crashed`] with the panic's message.
pub fn run_episode(
    assets: &ScenarioAssets,
    policy: &dyn GraspPolicy,
    model: &Model,
    index: usize,
    capture: bool,
) -> (TrialRecord, Option<Capture>) {
    let start = Instant::now();
    crate::panic::catch(|| episode(assets, policy, model, index, capture)).unwrap_or_else(
        |message| {
            let record = TrialRecord::unexecuted(
                index,
                trial_seed(&assets.scenario, index),
                TaskFailure::Crashed,
                format!("the trial panicked: {message}"),
                0,
                Timings {
                    total_ms: start.elapsed().as_secs_f64() * 1e3,
                    ..Timings::default()
                },
            );
            (record, None)
        },
    )
}

fn episode(
    assets: &ScenarioAssets,
    policy: &dyn GraspPolicy,
    model: &Model,
    index: usize,
    capture: bool,
) -> (TrialRecord, Option<Capture>) {
    let start = Instant::now();
    let s = &assets.scenario;
    let seed = trial_seed(s, index);
    let mut timings = Timings::default();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let unexecuted = |failure, error: String, observed, timings: Timings| {
        let timings = Timings {
            total_ms: ms(start),
            ..timings
        };
        TrialRecord::unexecuted(index, seed, failure, error, observed, timings)
    };

    let t = Instant::now();
    let poses = place_objects(assets, seed);
    let world = settled_world(assets, &poses, None);
    timings.scene_ms = ms(t);

    let t = Instant::now();
    let observed = match observe(assets, &world, seed, capture, policy.wants_depth()) {
        Ok(o) => o,
        Err(e) => return (unexecuted(TaskFailure::NoGraspFound, e, 0, timings), None),
    };
    timings.render_ms = ms(t);
    if observed.cloud.is_empty() {
        return (
            unexecuted(
                TaskFailure::NoGraspFound,
                "the cameras see none of the target".into(),
                0,
                timings,
            ),
            None,
        );
    }

    let t = Instant::now();
    let (normalised, _) = observed.cloud.normalized();
    let input = ModelInput {
        points: &normalised.points,
        normals: Some(&normalised.normals),
        instruction: &s.instruction,
        label: Some(&assets.affordance),
    };
    let prediction = model.predict(
        &input,
        &GroundTruth {
            labels: &observed.cloud.labels,
            free: Some(&observed.free),
        },
    );
    timings.model_ms = ms(t);
    let scores = match prediction {
        Ok(scores) => scores,
        Err(e) => {
            return (
                unexecuted(
                    TaskFailure::ModelError,
                    e.to_string(),
                    observed.observed,
                    timings,
                ),
                None,
            );
        }
    };

    let t = Instant::now();
    let observation = Observation {
        scores: Some(&scores),
        obstacles: &observed.obstacles,
        instruction: &s.instruction,
        cameras: &observed.cameras,
        opening_range: [0.0, assets.geometry.max_opening],
        ..Observation::of_cloud(&observed.cloud.points, &observed.cloud.normals)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &["policy", policy.name()]));
    let planned = policy.propose(&observation, &assets.geometry, &mut rng);
    timings.plan_ms = ms(t);
    let planned = match planned {
        Ok(p) if !p.is_empty() => p,
        Ok(_) => {
            return (
                unexecuted(
                    TaskFailure::NoGraspFound,
                    format!("policy `{}` found no grasp", policy.name()),
                    observed.observed,
                    timings,
                ),
                None,
            );
        }
        Err(e) => {
            let failure = match e {
                PolicyError::Planner(_) => TaskFailure::PlannerError,
                _ => TaskFailure::NoGraspFound,
            };
            return (
                unexecuted(failure, e.to_string(), observed.observed, timings),
                None,
            );
        }
    };

    let best = planned[0].clone();
    let scene = Scene {
        index,
        seed,
        poses,
        world,
        observed,
    };
    finish(
        assets,
        scene,
        best,
        planned.len(),
        Some(&scores),
        timings,
        start,
        capture,
    )
}

/// A trial's scene: placed, settled and seen.
struct Scene {
    index: usize,
    seed: u64,
    poses: Vec<Pose>,
    world: World,
    observed: Observed,
}

/// Executes `best` (one of `candidates` grasps proposed) in the scene, scores it against the
/// task (and against `scores`, the model's, when there are some) and records the trial.
#[allow(clippy::too_many_arguments)]
fn finish(
    assets: &ScenarioAssets,
    scene: Scene,
    best: PlannedGrasp,
    candidates: usize,
    scores: Option<&[f32]>,
    mut timings: Timings,
    start: Instant,
    capture: bool,
) -> (TrialRecord, Option<Capture>) {
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let Scene {
        index,
        seed,
        poses,
        world,
        observed,
    } = scene;
    let s = &assets.scenario;
    let t = Instant::now();
    let target = s.target;
    let observed_pose = world.object_pose(target);
    let outcome = execute_grasp(
        world,
        &assets.gripper,
        target,
        &best.grasp,
        &assets.config,
        seed,
    );
    let friction_ladder = s
        .friction_ladder
        .iter()
        .map(|&mu| {
            let world = settled_world(assets, &poses, Some(mu));
            let gripper = Arc::new(GripperAsset {
                friction: mu,
                ..(*assets.gripper).clone()
            });
            let o = execute_grasp(world, &gripper, target, &best.grasp, &assets.config, seed);
            FrictionRung {
                friction: mu,
                held: o.success,
            }
        })
        .collect();
    timings.physics_ms = ms(t);

    // The model's score at a contact: that of the nearest sampled point, if one lies within
    // 2 cm (contacts on parts no camera saw have no prediction).
    let predicted = |p: [f32; 3]| {
        let w = observed_pose.transform_point(Vector::from(p));
        scores.and_then(|scores| nearest(&observed.cloud.points, w, 0.02).map(|i| scores[i]))
    };
    let object = &assets.objects[target];
    let score = score_outcome(
        &outcome,
        object,
        &assets.affordance,
        predicted,
        s.task_threshold,
    );
    let com = object.mass_properties.local_com;
    let options = QualityOptions {
        friction: object.friction.min(assets.gripper.friction),
        ..QualityOptions::default()
    };
    let executed_contacts: Vec<ContactPoint> = touching_contacts(&outcome)
        .iter()
        .map(|c| ContactPoint {
            point: Vector::from(c.point),
            normal: Vector::from(c.normal),
        })
        .collect();
    let quality = grasp_quality(&executed_contacts, com, &options);
    let planned_quality = best.contacts.zip(best.contact_normals).and_then(|(p, n)| {
        let to_object = observed_pose.inverse();
        let contacts: Vec<ContactPoint> = (0..2)
            .map(|k| ContactPoint {
                point: to_object.transform_point(Vector::from(p[k])),
                normal: to_object.rotation * Vector::from(n[k]),
            })
            .collect();
        grasp_quality(&contacts, com, &options)
    });
    let capture = capture.then(|| Capture {
        frame: observed.first_frame.clone().unwrap_or_else(|| DepthFrame {
            camera: Camera::default_view(Vector::ZERO, 1, 1).expect("a valid default view"),
            pixels: vec![None],
        }),
        target,
        scored: observed
            .cloud
            .points
            .iter()
            .copied()
            .zip(scores.unwrap_or_default().iter().copied())
            .collect(),
        grasp: Some(best.clone()),
        contacts: touching_contacts(&outcome)
            .iter()
            .map(|c| {
                observed_pose
                    .transform_point(Vector::from(c.point))
                    .to_array()
            })
            .collect(),
        held: outcome.success,
    });
    let record = TrialRecord {
        trial: index,
        seed,
        observed_points: observed.observed,
        executed: Some(ExecutedGrasp {
            planned: best,
            candidates,
            outcome,
            quality,
            planned_quality,
            friction_ladder,
        }),
        score,
        error: None,
        timings: Timings {
            total_ms: ms(start),
            ..timings
        },
    };
    (record, capture)
}

/// A trial's scene, settled and seen by the scenario's cameras (with their depth frames),
/// waiting for a grasp chosen outside graspbed's policies: what the Python package's
/// `graspbed.env.GraspEnv` observes before its `step`. [`execute_view`] executes a grasp in it
/// and records the trial as [`run_episode`] does (no model: no predicted hit).
pub struct TrialView {
    scene: Scene,
    timings: Timings,
    start: Instant,
}

impl TrialView {
    /// The trial's index in its scenario.
    pub fn index(&self) -> usize {
        self.scene.index
    }

    /// The trial's seed.
    pub fn seed(&self) -> u64 {
        self.scene.seed
    }

    /// The target's sampled points, world frame (as a model's input before normalising).
    pub fn points(&self) -> &[[f32; 3]] {
        &self.scene.observed.cloud.points
    }

    /// Their unit normals.
    pub fn normals(&self) -> &[[f32; 3]] {
        &self.scene.observed.cloud.normals
    }

    /// Each camera with its depth frame.
    pub fn cameras(&self) -> &[CameraView] {
        &self.scene.observed.cameras
    }
}

/// Places, settles and renders trial `index` of the scenario (the same scene every policy
/// sees in that trial); an error when the cameras see none of the target.
pub fn view_trial(assets: &ScenarioAssets, index: usize) -> Result<TrialView, String> {
    let start = Instant::now();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let seed = trial_seed(&assets.scenario, index);
    let mut timings = Timings::default();
    let t = Instant::now();
    let poses = place_objects(assets, seed);
    let world = settled_world(assets, &poses, None);
    timings.scene_ms = ms(t);
    let t = Instant::now();
    let observed = crate::panic::catch(|| observe(assets, &world, seed, false, true))
        .map_err(|m| format!("rendering trial {index} panicked: {m}"))??;
    timings.render_ms = ms(t);
    if observed.cloud.is_empty() {
        return Err(format!("trial {index}: the cameras see none of the target"));
    }
    Ok(TrialView {
        scene: Scene {
            index,
            seed,
            poses,
            world,
            observed,
        },
        timings,
        start,
    })
}

/// Executes `grasp` in the scene of `view` and records the trial (a panic is recorded as
/// `Crashed`, as in [`run_episode`]).
pub fn execute_view(assets: &ScenarioAssets, view: TrialView, grasp: Grasp) -> TrialRecord {
    let (index, seed, start) = (view.scene.index, view.scene.seed, view.start);
    let planned = PlannedGrasp {
        grasp,
        contacts: None,
        contact_normals: None,
        rank_score: 0.0,
    };
    crate::panic::catch(|| {
        finish(
            assets,
            view.scene,
            planned,
            1,
            None,
            view.timings,
            start,
            false,
        )
        .0
    })
    .unwrap_or_else(|message| {
        TrialRecord::unexecuted(
            index,
            seed,
            TaskFailure::Crashed,
            format!("the trial panicked: {message}"),
            0,
            Timings {
                total_ms: start.elapsed().as_secs_f64() * 1e3,
                ..Timings::default()
            },
        )
    })
}

/// The index of the point nearest to `p` within `radius`.
fn nearest(points: &[[f32; 3]], p: Vector, radius: f32) -> Option<usize> {
    let mut best = (radius * radius, None);
    for (i, q) in points.iter().enumerate() {
        let d = Vector::from(*q).distance_squared(p);
        if d <= best.0 {
            best = (d, Some(i));
        }
    }
    best.1
}

/// The objects' poses for a trial: fixed poses as given, rest poses at sampled positions and
/// yaws, redrawn (up to 100 times) while two footprints overlap.
pub fn place_objects(assets: &ScenarioAssets, seed: u64) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &["placement"]));
    let mut placed: Vec<(Pose, Vector, f32)> = Vec::new();
    for (o, asset) in assets.scenario.objects.iter().zip(&assets.objects) {
        let (lo, hi) = asset.mesh.aabb();
        let radius = ((hi - lo) * Vector::new(0.5, 0.5, 0.0)).length();
        let fixed = matches!(o.placement, Placement::Pose(_));
        let draw = |rng: &mut ChaCha8Rng| match &o.placement {
            Placement::Pose(p) => Pose::from_parts(Vector::from(p.xyz), rotation_from_rpy(p.rpy)),
            Placement::Rest { x, y, yaw_deg } => {
                let (u, v, w): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
                asset.rest_pose(x.at(u), y.at(v), yaw_deg.at(w).to_radians())
            }
        };
        let footprint =
            |pose: &Pose| pose.transform_point((lo + hi) / 2.0) * Vector::new(1.0, 1.0, 0.0);
        let mut pose = draw(&mut rng);
        // Redraw while the footprint overlaps one placed before; after 100 draws keep the
        // last and let the settling separate them.
        for _ in 0..100 {
            let c = footprint(&pose);
            if fixed || placed.iter().all(|(_, pc, r)| pc.distance(c) > r + radius) {
                break;
            }
            pose = draw(&mut rng);
        }
        placed.push((pose, footprint(&pose), radius));
    }
    placed.into_iter().map(|(p, _, _)| p).collect()
}

/// A world with the objects at `poses`, settled; `friction` overrides the objects' friction.
fn settled_world(assets: &ScenarioAssets, poses: &[Pose], friction: Option<f32>) -> World {
    let mut builder = WorldBuilder::new(assets.config.sim);
    for ((asset, pose), spec) in assets
        .objects
        .iter()
        .zip(poses)
        .zip(&assets.scenario.objects)
    {
        let asset = match friction {
            Some(mu) => Arc::new(asset.with_friction(mu)),
            None => asset.clone(),
        };
        builder = if spec.fixed {
            builder.fixed_object(asset, *pose)
        } else {
            builder.object(asset, *pose)
        };
    }
    let mut world = builder.build();
    world.settle(assets.config.settle_time);
    world
}

/// The camera of `spec` looking at `centre`.
pub fn camera_of(spec: &CameraSpec, centre: Vector) -> Result<Camera, String> {
    let target = spec.look_at.map_or(centre, Vector::from);
    let eye = match spec.eye {
        Some(e) => Vector::from(e),
        None => {
            let (az, el) = (
                spec.azimuth_deg.to_radians(),
                spec.elevation_deg.to_radians(),
            );
            target + Vector::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * spec.distance
        }
    };
    CameraBuilder::new(spec.width, spec.height)
        .fov_y_degrees(spec.fov_y_deg)
        .look_at(eye, target, Vector::Z)
        .build()
        .map_err(|e| e.to_string())
}

/// Renders every camera (with noise), fuses what each saw of the target and of the other
/// objects, and samples the target's cloud.
fn observe(
    assets: &ScenarioAssets,
    world: &World,
    seed: u64,
    keep_frame: bool,
    keep_depth: bool,
) -> Result<Observed, String> {
    let s = &assets.scenario;
    let target = s.target;
    let scene = RenderScene::of_world(world, &assets.bvhs);
    let (lo, hi) = assets.objects[target].mesh.aabb();
    let centre = world.object_pose(target).transform_point((lo + hi) / 2.0);
    let mut target_clouds = Vec::new();
    let mut target_free = Vec::new();
    let mut obstacle_clouds = Vec::new();
    let mut first_frame = None;
    let mut cameras = Vec::with_capacity(s.cameras.len());
    for (k, spec) in s.cameras.iter().enumerate() {
        let camera = camera_of(spec, centre)?;
        let frame = scene
            .render_noisy_near(
                &camera,
                &s.noise,
                derive_seed(seed, &["camera", &k.to_string()]),
                |t| matches!(t, HitTarget::Object(_)),
            )
            .map_err(|e| e.to_string())?;
        target_clouds.push(frame.object_cloud(target, &assets.objects[target]));
        target_free.push(frame.object_free_labels(target, &assets.objects[target]));
        for (i, o) in assets.objects.iter().enumerate() {
            if i != target {
                obstacle_clouds.push(frame.object_cloud(i, o));
            }
        }
        if keep_frame && first_frame.is_none() {
            // The picture shows the whole scene, table included, without noise.
            first_frame = Some(scene.render(&camera).map_err(|e| e.to_string())?);
        }
        cameras.push(CameraView {
            camera,
            depth: keep_depth.then_some(frame),
        });
    }
    let fused = PointCloud::fuse(&target_clouds);
    let observed = fused.len();
    let sampled = sample_indices(
        &fused.points,
        s.points,
        SamplingMethod::Farthest,
        derive_seed(seed, &["sample"]),
    );
    let cloud = fused.select(&sampled);
    let free = FreeLabels::fuse(&target_free).select(&sampled);
    let obstacles = PointCloud::fuse(&obstacle_clouds)
        .sample(
            1024,
            SamplingMethod::Farthest,
            derive_seed(seed, &["obstacles"]),
        )
        .points;
    Ok(Observed {
        cloud,
        free,
        obstacles,
        observed,
        first_frame,
        cameras,
    })
}
