//! A round's scene: which objects, where, settled. Draws that fail (placements that
//! overlap, a scene that does not come to rest, a scene that loses the task's object) are
//! redrawn from the seed of (round seed, attempt number), so a round is the same in every
//! shard; after [`MAX_ATTEMPTS`] the round is recorded as undrawn.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use serde::Deserialize;

use super::{Clutter, ClutterError, SceneKind};
use crate::asset::ObjectAsset;
use crate::seed::derive_seed;
use crate::sim::{World, WorldBuilder};

/// The centre of the workspace the objects are put in (on the table top), m.
pub const WORKSPACE_CENTRE: [f32; 3] = [0.0, 0.0, 0.0];

/// Half the side of the square workspace, m: objects that end up outside it (rolled away
/// from the pile, pushed by a grasp) leave the round, as in VGN.
pub const WORKSPACE_HALF: f32 = 0.15;

/// Draws of a round's scene before it is given up.
pub const MAX_ATTEMPTS: usize = 8;

/// Half the inner side of the pile's box, m.
const BOX_HALF: f32 = 0.08;

/// Longest settling of a pile in its box, and after the box is lifted away, s.
const PILE_SETTLE: [f32; 2] = [3.0, 2.0];

/// Longest settling of a packed scene, s.
const PACKED_SETTLE: f32 = 1.5;

/// Objects in the middle of the workspace a packed scene stands in, m (half side).
const PACKED_HALF: f32 = 0.11;

/// One object on the table: its index in the set and its pose.
#[derive(Clone, Debug)]
pub(super) struct Placed {
    pub set_index: usize,
    pub pose: Pose,
}

/// A settled scene and how many draws it took.
pub(super) struct DrawnScene {
    pub objects: Vec<Placed>,
    pub attempts: usize,
}

/// Why a draw was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reject {
    Overlap,
    Unsettled,
    LostTask,
    Empty,
}

impl Reject {
    fn words(self) -> &'static str {
        match self {
            Reject::Overlap => "placements overlap",
            Reject::Unsettled => "the scene did not settle in time",
            Reject::LostTask => "no object of the instruction's category stayed in the workspace",
            Reject::Empty => "no object stayed in the workspace",
        }
    }
}

/// Draws and settles round `seed`'s scene; the error says why the last draw failed.
pub(super) fn draw_scene(c: &Clutter, round_seed: u64) -> Result<DrawnScene, String> {
    let mut last = Reject::Empty;
    for attempt in 0..MAX_ATTEMPTS {
        let seed = derive_seed(round_seed, &["attempt", &attempt.to_string()]);
        match draw_once(c, seed) {
            Ok(objects) => {
                return Ok(DrawnScene {
                    objects,
                    attempts: attempt + 1,
                });
            }
            Err(r) => last = r,
        }
    }
    Err(format!(
        "no scene after {MAX_ATTEMPTS} draws; the last: {}",
        last.words()
    ))
}

fn draw_once(c: &Clutter, seed: u64) -> Result<Vec<Placed>, Reject> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &["objects"]));
    let set = &c.objects;
    let mut chosen: Vec<usize> = (0..c.options.objects_per_round)
        .map(|_| rng.random_range(0..set.len()))
        .collect();
    // The language variant needs an object of the named category in every round.
    if let Some(task) = &c.task
        && !chosen.iter().any(|&i| task.matches(&set[i]))
    {
        let members = task.members(set);
        chosen[0] = members[rng.random_range(0..members.len())];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &["poses"]));
    let placed = match c.options.scene {
        SceneKind::Packed => packed_poses(set, &chosen, &mut rng)?,
        SceneKind::Pile => pile_poses(set, &chosen, &mut rng),
    };
    let settled = match c.options.scene {
        SceneKind::Packed => settle(c, &placed, false, PACKED_SETTLE)?,
        SceneKind::Pile => {
            let in_box = settle(c, &placed, true, PILE_SETTLE[0])?;
            settle(c, &in_box, false, PILE_SETTLE[1])?
        }
    };
    let kept = in_workspace(set, settled);
    if kept.is_empty() {
        return Err(Reject::Empty);
    }
    if let Some(task) = &c.task
        && !kept.iter().any(|p| task.matches(&set[p.set_index]))
    {
        return Err(Reject::LostTask);
    }
    Ok(kept)
}

/// Upright, at random positions and yaws in the middle of the workspace, no two footprints
/// overlapping (each object redrawn up to 50 times, then the whole draw is rejected).
fn packed_poses(
    set: &[Arc<ObjectAsset>],
    chosen: &[usize],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Placed>, Reject> {
    let mut placed: Vec<(Placed, Vector, f32)> = Vec::new();
    for &i in chosen {
        let asset = &set[i];
        let (lo, hi) = asset.mesh.aabb();
        let radius = ((hi - lo) * Vector::new(0.5, 0.5, 0.0)).length() * 0.85;
        let footprint =
            |pose: &Pose| pose.transform_point((lo + hi) / 2.0) * Vector::new(1.0, 1.0, 0.0);
        let mut found = None;
        for _ in 0..50 {
            let x = rng.random_range(-PACKED_HALF..PACKED_HALF);
            let y = rng.random_range(-PACKED_HALF..PACKED_HALF);
            let yaw = rng.random_range(0.0..std::f32::consts::TAU);
            let pose = asset.rest_pose(x, y, yaw);
            let f = footprint(&pose);
            if placed
                .iter()
                .all(|(_, c, r)| c.distance(f) > r + radius + 0.005)
            {
                found = Some((pose, f));
                break;
            }
        }
        let (pose, f) = found.ok_or(Reject::Overlap)?;
        placed.push((Placed { set_index: i, pose }, f, radius));
    }
    Ok(placed.into_iter().map(|(p, _, _)| p).collect())
}

/// In random orientations above the box, one above the other so none overlaps.
fn pile_poses(set: &[Arc<ObjectAsset>], chosen: &[usize], rng: &mut ChaCha8Rng) -> Vec<Placed> {
    let mut z = 0.0;
    chosen
        .iter()
        .map(|&i| {
            let asset = &set[i];
            let (lo, hi) = asset.mesh.aabb();
            let centre = (lo + hi) / 2.0;
            let radius = (hi - lo).length() / 2.0;
            let rotation = random_rotation(rng);
            let margin = (BOX_HALF - radius * 0.5).max(0.0);
            let x = rng.random_range(-margin..=margin);
            let y = rng.random_range(-margin..=margin);
            z += radius + 0.005;
            let at = Vector::new(x, y, z) - rotation * centre;
            z += radius;
            Placed {
                set_index: i,
                pose: Pose::from_parts(at, rotation),
            }
        })
        .collect()
}

/// A uniformly random rotation (Shoemake's method).
fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation {
    let (u1, u2, u3): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
    let tau = std::f32::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Rotation::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
    .normalize()
}

/// A world with `objects` at their poses (and the pile's box when `walls`).
pub(super) fn world_of(c: &Clutter, objects: &[Placed], walls: bool) -> World {
    let mut builder = WorldBuilder::new(c.config.sim);
    for p in objects {
        builder = builder.object(c.objects[p.set_index].clone(), p.pose);
    }
    let mut world = builder.build();
    if walls {
        add_box(&mut world);
    }
    world
}

/// The pile's box: four fixed walls around the workspace's middle, tall enough to hold the
/// drop. They are no objects of the world: the scene is rebuilt without them.
fn add_box(world: &mut World) {
    let (half, thick, height) = (BOX_HALF, 0.01, 0.4);
    for (x, y, hx, hy) in [
        (half + thick, 0.0, thick, half + 2.0 * thick),
        (-half - thick, 0.0, thick, half + 2.0 * thick),
        (0.0, half + thick, half + 2.0 * thick, thick),
        (0.0, -half - thick, half + 2.0 * thick, thick),
    ] {
        let body = world
            .physics
            .insert_body(RigidBodyBuilder::fixed().translation(Vector::new(x, y, height / 2.0)));
        world.physics.insert_collider(
            ColliderBuilder::cuboid(hx, hy, height / 2.0)
                .friction(0.3)
                .collision_groups(crate::sim::world::groups::table()),
            Some(body),
        );
    }
}

/// Settles `objects` (in the box when `walls`) for at most `max_time`; their rest poses.
fn settle(
    c: &Clutter,
    objects: &[Placed],
    walls: bool,
    max_time: f32,
) -> Result<Vec<Placed>, Reject> {
    let mut world = world_of(c, objects, walls);
    let watched = |i: usize, pose: &Pose| inside(&c.objects[objects[i].set_index], pose);
    if !world.settle_where(max_time, watched) || !world.is_finite() {
        return Err(Reject::Unsettled);
    }
    Ok(poses_in(&world, objects))
}

/// `objects` at their poses in `world` (built from them, in order).
pub(super) fn poses_in(world: &World, objects: &[Placed]) -> Vec<Placed> {
    objects
        .iter()
        .enumerate()
        .map(|(k, p)| Placed {
            set_index: p.set_index,
            pose: world.object_pose(k),
        })
        .collect()
}

/// Whether an object at `pose` is still on the table inside the workspace.
pub(super) fn inside(asset: &ObjectAsset, pose: &Pose) -> bool {
    let c = pose.transform_point(asset.mass_properties.local_com);
    let [x0, y0, _] = WORKSPACE_CENTRE;
    (c.x - x0).abs() <= WORKSPACE_HALF && (c.y - y0).abs() <= WORKSPACE_HALF && c.z > -0.01
}

fn in_workspace(set: &[Arc<ObjectAsset>], objects: Vec<Placed>) -> Vec<Placed> {
    objects
        .into_iter()
        .filter(|p| inside(&set[p.set_index], &p.pose))
        .collect()
}

/// `set.toml` of an object set: object folders (or mesh files) relative to it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SetFile {
    objects: Vec<String>,
}

/// The objects of a set folder: every sub-folder holding an object.toml, then those its
/// `set.toml` lists, in that order.
pub(super) fn load_object_set(dir: &Path) -> Result<Vec<Arc<ObjectAsset>>, ClutterError> {
    let err = |path: &Path, message: String| ClutterError::Objects {
        path: path.to_path_buf(),
        message,
    };
    let dir = crate::asset::arg_path(dir, crate::asset::Want::Any);
    if !dir.is_dir() {
        return Err(err(&dir, "no such folder".into()));
    }
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| err(&dir, e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("object.toml").is_file())
        .collect();
    paths.sort();
    let list = dir.join("set.toml");
    if list.is_file() {
        let text = std::fs::read_to_string(&list).map_err(|e| err(&list, e.to_string()))?;
        let file: SetFile = toml::from_str(&text).map_err(|e| err(&list, e.to_string()))?;
        for o in file.objects {
            let p = dir.join(&o);
            if !(p.join("object.toml").is_file() || p.is_file()) {
                return Err(err(&list, format!("`{o}` is no object folder or mesh")));
            }
            paths.push(p);
        }
    }
    if paths.is_empty() {
        return Err(err(
            &dir,
            "holds no object folders (with object.toml) and no set.toml".into(),
        ));
    }
    paths
        .iter()
        .map(|p| {
            ObjectAsset::load(p)
                .map(Arc::new)
                .map_err(|e| err(p, e.to_string()))
        })
        .collect()
}
