//! One round of clutter removal: draw the scene, then observe, plan, grasp and remove what
//! was lifted until the table is clear, the planner returns no grasp, or two consecutive
//! grasps fail (VGN's rules).

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use serde::{Deserialize, Serialize};

use super::scene::{self, Placed};
use super::{Clutter, Segmentation};
use crate::affordance::model::{GroundTruth, ModelInput};
use crate::grasp::score::score_outcome;
use crate::grasp::trial::{GraspTarget, execute_grasp_in};
use crate::grasp::{CameraView, Observation, PolicyError};
use crate::seed::derive_seed;
use crate::sensor::render::RenderScene;
use crate::sensor::sampling::{SamplingMethod, sample_indices};
use crate::sensor::{HitTarget, PointCloud};
use crate::sim::World;

/// Consecutive failed grasps that end a round.
pub const MAX_CONSECUTIVE_FAILURES: usize = 2;

/// Affordance-hit fraction a task success needs (as scenarios' default `task_threshold`).
const TASK_THRESHOLD: f32 = 0.5;

/// Why a round ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum RoundEnd {
    /// Every object was removed.
    Cleared,
    /// The planner returned no grasp (or could not plan, or the cameras saw nothing).
    NoGrasp,
    /// Two grasps in a row lifted nothing.
    TwoFailures,
    /// An outside planner failed or answered unusable grasps (the reason is the round's
    /// `error`).
    PlannerError,
    /// The model failed on the scene.
    ModelError,
    /// No scene could be drawn.
    Undrawn,
    /// A panic inside the round (a bug), recorded with its message.
    Crashed,
}

impl RoundEnd {
    /// The name written in files.
    pub fn name(self) -> &'static str {
        match self {
            RoundEnd::Cleared => "Cleared",
            RoundEnd::NoGrasp => "NoGrasp",
            RoundEnd::TwoFailures => "TwoFailures",
            RoundEnd::PlannerError => "PlannerError",
            RoundEnd::ModelError => "ModelError",
            RoundEnd::Undrawn => "Undrawn",
            RoundEnd::Crashed => "Crashed",
        }
    }
}

/// Milliseconds per stage of one grasp (the only values of a run that are not
/// deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GraspTimings {
    /// Rebuilding and settling the scene.
    pub scene_ms: f64,
    /// Rendering the views and building the cloud.
    pub render_ms: f64,
    /// The model's prediction.
    pub model_ms: f64,
    /// The policy's planning.
    pub plan_ms: f64,
    /// Executing the grasp.
    pub physics_ms: f64,
}

/// One grasp of a round (a row of grasps.csv).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    /// Its round.
    pub round_id: usize,
    /// The scene it was planned on: `<round>-<grasp number>`.
    pub scene_id: String,
    /// The executed grasp's TCP position (the planner's best), m, world frame.
    pub position: [f32; 3],
    /// Its orientation as a quaternion x, y, z, w (kept as numbers, not re-normalised, so a
    /// shard file gives back exactly what was run).
    pub quat_xyzw: [f32; 4],
    /// Its opening, m (`None`: fully open).
    pub width: Option<f32>,
    /// The planner's score of it.
    pub score: f32,
    /// At least one object was lifted.
    pub success: bool,
    /// The object the fingers closed on, by name.
    pub target: Option<String>,
    /// The objects lifted clear of the table (removed), by name.
    pub removed: Vec<String>,
    /// Objects that left the workspace during the grasp (pushed off), by name.
    pub lost: Vec<String>,
    /// The trial's failure cause, if it failed.
    pub cause: Option<String>,
    /// Time per stage.
    pub timings: GraspTimings,
}

/// The language task's verdict on a round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskOutcome {
    /// The first object removed was of the category and taken by the named part.
    pub success: bool,
    /// The first object removed, by name.
    pub first_removed: Option<String>,
    /// The fraction of that grasp's contacts in the part's region.
    pub affordance_hit: Option<f32>,
}

/// One round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundRecord {
    /// Round number.
    pub round_id: usize,
    /// Its seed.
    pub seed: u64,
    /// Draws the scene took.
    pub draws: usize,
    /// Objects on the table once settled (a row of rounds.csv).
    pub object_count: usize,
    /// Their names.
    pub objects: Vec<String>,
    /// The grasps, in order.
    pub grasps: Vec<GraspRecord>,
    /// Objects removed by grasps.
    pub removed: usize,
    /// Why it ended.
    pub end: RoundEnd,
    /// What went wrong, in words (an undrawn scene, a model error, a panic).
    pub error: Option<String>,
    /// The task's verdict, with an instruction.
    pub task: Option<TaskOutcome>,
}

impl RoundRecord {
    fn failed(round_id: usize, seed: u64, end: RoundEnd, error: String) -> RoundRecord {
        RoundRecord {
            round_id,
            seed,
            draws: 0,
            object_count: 0,
            objects: Vec::new(),
            grasps: Vec::new(),
            removed: 0,
            end,
            error: Some(error),
            task: None,
        }
    }
}

/// Runs round `id` of `c` on the calling thread (what [`super::run_clutter`] runs per
/// round, and what `graspbed bench clutter` times); a panic inside it is recorded as
/// [`RoundEnd::Crashed`].
pub fn run_round(c: &Clutter, id: usize) -> RoundRecord {
    let seed = c.round_seed(id);
    crate::panic::catch(|| round(c, id, seed)).unwrap_or_else(|message| {
        RoundRecord::failed(
            id,
            seed,
            RoundEnd::Crashed,
            format!("the round panicked: {message}"),
        )
    })
}

fn round(c: &Clutter, id: usize, seed: u64) -> RoundRecord {
    let drawn = match scene::draw_scene(c, seed) {
        Ok(d) => d,
        Err(e) => return RoundRecord::failed(id, seed, RoundEnd::Undrawn, e),
    };
    let name = |p: &Placed| c.objects[p.set_index].name.clone();
    let mut record = RoundRecord {
        round_id: id,
        seed,
        draws: drawn.attempts,
        object_count: drawn.objects.len(),
        objects: drawn.objects.iter().map(name).collect(),
        grasps: Vec::new(),
        removed: 0,
        end: RoundEnd::Cleared,
        error: None,
        task: c.task.as_ref().map(|_| TaskOutcome {
            success: false,
            first_removed: None,
            affordance_hit: None,
        }),
    };
    let mut present = drawn.objects;
    let mut failures = 0;
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    // Each success removes an object, so a round takes at most this many grasps; the cap
    // only guards against a bug looping forever.
    let cap = (record.object_count + 1) * (MAX_CONSECUTIVE_FAILURES + 1);
    for k in 0..cap {
        if present.is_empty() {
            record.end = RoundEnd::Cleared;
            break;
        }
        let step_seed = derive_seed(seed, &["grasp", &k.to_string()]);
        let mut timings = GraspTimings::default();
        let t = Instant::now();
        let mut world = scene::world_of(c, &present, false);
        world.settle(c.config.settle_time);
        present = scene::poses_in(&world, &present);
        timings.scene_ms = ms(t);

        let t = Instant::now();
        let seen = match observe(c, &world, step_seed) {
            Ok(s) if !s.cloud.is_empty() => s,
            Ok(_) => {
                record.end = RoundEnd::NoGrasp;
                break;
            }
            Err(e) => {
                record.end = RoundEnd::NoGrasp;
                record.error = Some(e);
                break;
            }
        };
        timings.render_ms = ms(t);

        let t = Instant::now();
        let scores = match score_points(c, &seen) {
            Ok(s) => s,
            Err(e) => {
                record.end = RoundEnd::ModelError;
                record.error = Some(e);
                break;
            }
        };
        timings.model_ms = ms(t);

        let t = Instant::now();
        let instruction = c.options.instruction.as_deref().unwrap_or("");
        let observation = Observation {
            scores: scores.as_deref(),
            instance_ids: (c.options.segmentation == Segmentation::Gt).then_some(&seen.ids[..]),
            instruction,
            cameras: &seen.cameras,
            opening_range: [0.0, c.geometry.max_opening],
            ..Observation::of_cloud(&seen.cloud.points, &seen.cloud.normals)
        };
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(step_seed, &["policy"]));
        let planned = c.policy.propose(&observation, &c.geometry, &mut rng);
        timings.plan_ms = ms(t);
        let best = match planned {
            Ok(p) if !p.is_empty() => p[0].clone(),
            Ok(_) => {
                record.end = RoundEnd::NoGrasp;
                break;
            }
            Err(e) => {
                record.end = match e {
                    PolicyError::Planner(_) => RoundEnd::PlannerError,
                    _ => RoundEnd::NoGrasp,
                };
                record.error = Some(e.to_string());
                break;
            }
        };

        let t = Instant::now();
        let heights: Vec<f32> = (0..present.len())
            .map(|i| world.object_pose(i).translation.z)
            .collect();
        let run = execute_grasp_in(
            world,
            &c.gripper,
            GraspTarget::Touched,
            &best.grasp,
            &c.config,
            step_seed,
        );
        let (outcome, after) = (run.outcome, run.world);
        timings.physics_ms = ms(t);

        // Lifted clear of the table: risen by at least half the lift with the hand.
        let lifted: Vec<bool> = (0..present.len())
            .map(|i| after.object_pose(i).translation.z - heights[i] >= c.config.lift_height * 0.5)
            .collect();
        let target = (!outcome.close_contacts.is_empty()).then_some(run.target);
        let success = lifted.iter().any(|&l| l);
        let after_poses = scene::poses_in(&after, &present);
        let mut removed = Vec::new();
        let mut lost = Vec::new();
        let mut kept = Vec::new();
        for (i, p) in after_poses.into_iter().enumerate() {
            if lifted[i] {
                removed.push(name(&p));
            } else if !scene::inside(&c.objects[p.set_index], &p.pose) {
                lost.push(name(&p));
            } else {
                kept.push(p);
            }
        }
        // The task looks at the first removal only.
        if let (Some(task), Some(verdict), true) = (&c.task, record.task.as_mut(), success)
            && record.removed == 0
        {
            let first = target
                .filter(|&t| lifted[t])
                .or_else(|| lifted.iter().position(|&l| l));
            if let Some(f) = first {
                let object = &c.objects[present[f].set_index];
                verdict.first_removed = Some(object.name.clone());
                if Some(f) == target && task.matches(object) {
                    let score = score_outcome(
                        &outcome,
                        object,
                        &crate::asset::TaskLabel::Known(task.affordance),
                        |_| None,
                        TASK_THRESHOLD,
                    );
                    verdict.affordance_hit = score.affordance_hit;
                    verdict.success = score.affordance_hit.is_some_and(|h| h >= TASK_THRESHOLD);
                }
            }
        }
        record.removed += removed.len();
        record.grasps.push(GraspRecord {
            round_id: id,
            scene_id: format!("{id}-{k}"),
            position: best.grasp.tcp.translation.to_array(),
            quat_xyzw: {
                let q = best.grasp.tcp.rotation;
                [q.x, q.y, q.z, q.w]
            },
            width: best.grasp.width,
            score: best.rank_score,
            success,
            target: target.map(|t| c.objects[present[t].set_index].name.clone()),
            removed,
            lost,
            cause: outcome.cause.map(|f| f.name().to_string()),
            timings,
        });
        present = kept;
        failures = if success { 0 } else { failures + 1 };
        if failures >= MAX_CONSECUTIVE_FAILURES {
            record.end = RoundEnd::TwoFailures;
            break;
        }
        if present.is_empty() {
            record.end = RoundEnd::Cleared;
            break;
        }
    }
    record
}

/// What the cameras saw of a scene: the sampled cloud with each point's object.
struct Seen {
    cloud: PointCloud,
    ids: Vec<u32>,
    cameras: Vec<CameraView>,
}

/// Renders every camera (with noise), fuses what each saw of every object, and samples the
/// scene's cloud, keeping which object each point is on.
fn observe(c: &Clutter, world: &World, seed: u64) -> Result<Seen, String> {
    let o = &c.options;
    let render = RenderScene::of_world(world, &c.bvhs);
    let centre = Vector::from(scene::WORKSPACE_CENTRE) + Vector::Z * 0.05;
    let mut clouds = Vec::new();
    let mut ids = Vec::new();
    let mut cameras = Vec::with_capacity(o.cameras.len());
    for (k, spec) in o.cameras.iter().enumerate() {
        let camera = super::super::episode::camera_of(spec, centre)?;
        let frame = render
            .render_noisy_near(
                &camera,
                &o.noise,
                derive_seed(seed, &["camera", &k.to_string()]),
                |t| matches!(t, HitTarget::Object(_)),
            )
            .map_err(|e| e.to_string())?;
        for (i, object) in world.objects.iter().enumerate() {
            let mut cloud = frame.object_cloud(i, &object.asset);
            // Unlabelled objects (boxes, cylinders) belong to no region.
            cloud.labels.resize(cloud.points.len(), [0.0; 18]);
            ids.extend(std::iter::repeat_n(i as u32, cloud.points.len()));
            clouds.push(cloud);
        }
        cameras.push(CameraView {
            camera,
            depth: c.policy.wants_depth().then_some(frame),
        });
    }
    let all = PointCloud::fuse(&clouds);
    let picked = sample_indices(
        &all.points,
        o.points,
        SamplingMethod::Farthest,
        derive_seed(seed, &["sample"]),
    );
    Ok(Seen {
        ids: picked.iter().map(|&i| ids[i]).collect(),
        cloud: all.select(&picked),
        cameras,
    })
}

/// The model's score per point, when there is a model: of the whole normalised cloud, or
/// with ground-truth segmentation of each object's points normalised on their own.
fn score_points(c: &Clutter, seen: &Seen) -> Result<Option<Vec<f32>>, String> {
    let Some(model) = &c.model else {
        return Ok(None);
    };
    let instruction = c.options.instruction.as_deref().unwrap_or("");
    let predict = |cloud: &PointCloud| {
        let (normalised, _) = cloud.normalized();
        model
            .predict(
                &ModelInput {
                    points: &normalised.points,
                    normals: Some(&normalised.normals),
                    instruction,
                    label: None,
                },
                &GroundTruth {
                    labels: &cloud.labels,
                    free: None,
                },
            )
            .map_err(|e| e.to_string())
    };
    match c.options.segmentation {
        Segmentation::None => predict(&seen.cloud).map(Some),
        Segmentation::Gt => {
            let mut scores = vec![0.0; seen.ids.len()];
            let mut objects: Vec<u32> = seen.ids.clone();
            objects.sort_unstable();
            objects.dedup();
            for id in objects {
                let idx: Vec<usize> = (0..seen.ids.len()).filter(|&i| seen.ids[i] == id).collect();
                let s = predict(&seen.cloud.select(&idx))?;
                for (&i, v) in idx.iter().zip(s) {
                    scores[i] = v;
                }
            }
            Ok(Some(scores))
        }
    }
}
