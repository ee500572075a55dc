//! `graspbed gen` and `gen-merge`: synthetic partial-view datasets in the 3D AffordanceNet
//! layout, sharded, resumable and deterministic.
//!
//! A run has two stages. **Render**: every object instance of this shard gets a full-shape
//! cloud and, for each of `poses` random stable poses on the table, `views` labelled partial
//! views from cameras on a sphere cap; each sample is one NPZ under `samples/`, written
//! atomically and skipped when it already exists, so a killed run resumes where it stopped.
//! **Merge**: the NPZs of one or more shard folders are gathered into the pickles and JSONL
//! files that 3D AffordanceNet's, LASO's and PAVLM's loaders read. Every sample's randomness
//! comes from a seed derived from (seed, shape id, pose, view), so the files are the same for
//! any thread count and any way of sharding.

use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

use crate::asset::Category;
pub use crate::seed::derive_seed;
pub use crate::shard::Shard;

/// How instances are divided between train, validation and test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// All instances shuffled, 8:1:1.
    #[default]
    Seen,
    /// Mugs, knives and scissors only in test; the rest 8:1 train/validation.
    Unseen,
}

/// One of the three parts of a dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// Training.
    Train,
    /// Validation.
    Val,
    /// Test.
    Test,
}

impl std::str::FromStr for Split {
    type Err = String;

    fn from_str(s: &str) -> Result<Split, String> {
        match s {
            "seen" => Ok(Split::Seen),
            "unseen" => Ok(Split::Unseen),
            _ => Err(format!("`{s}` is not a split (seen, unseen)")),
        }
    }
}

impl std::str::FromStr for Part {
    type Err = String;

    fn from_str(s: &str) -> Result<Part, String> {
        Part::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("`{s}` is not a split part (train, val, test)"))
    }
}

impl Part {
    /// All parts, in file order.
    pub const ALL: [Part; 3] = [Part::Train, Part::Val, Part::Test];

    /// The name used in file names (`train`, `val`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Part::Train => "train",
            Part::Val => "val",
            Part::Test => "test",
        }
    }
}

/// The classes held out of training in the unseen split.
pub const UNSEEN_CATEGORIES: [Category; 3] = [Category::Mug, Category::Knife, Category::Scissors];

/// Assigns each instance (by shape id, with its class) to a part. Deterministic from
/// `seed`; the order of `instances` does not matter.
pub fn assign_parts(instances: &[(String, Category)], split: Split, seed: u64) -> Vec<Part> {
    // Shuffle by a per-instance key rather than by position, so adding an instance does not
    // reshuffle the others more than necessary and input order is irrelevant.
    let key = |id: &str| derive_seed(seed, &["split", id]);
    let mut order: Vec<usize> = (0..instances.len()).collect();
    order.sort_by_key(|&i| (key(&instances[i].0), instances[i].0.clone()));
    let mut parts = vec![Part::Train; instances.len()];
    match split {
        Split::Seen => {
            let n = order.len();
            let (n_train, n_val) = ((n * 8).div_ceil(10), n.div_ceil(10));
            for (rank, &i) in order.iter().enumerate() {
                parts[i] = if rank < n_train {
                    Part::Train
                } else if rank < n_train + n_val {
                    Part::Val
                } else {
                    Part::Test
                };
            }
        }
        Split::Unseen => {
            let seen: Vec<usize> = order
                .iter()
                .copied()
                .filter(|&i| !UNSEEN_CATEGORIES.contains(&instances[i].1))
                .collect();
            let n_train = (seen.len() * 8).div_ceil(9);
            for (rank, &i) in seen.iter().enumerate() {
                parts[i] = if rank < n_train {
                    Part::Train
                } else {
                    Part::Val
                };
            }
            for (i, (_, c)) in instances.iter().enumerate() {
                if UNSEEN_CATEGORIES.contains(c) {
                    parts[i] = Part::Test;
                }
            }
        }
    }
    parts
}

/// A camera position on the sphere cap around `target`: distance, elevation above the
/// table and azimuth drawn from `rng`.
pub fn view_on_cap(target: Vector, rng: &mut ChaCha8Rng, cap: &ViewCap) -> Vector {
    let r = cap.min_distance + (cap.max_distance - cap.min_distance) * rng.random::<f32>();
    let el = (cap.min_elevation_deg
        + (cap.max_elevation_deg - cap.min_elevation_deg) * rng.random::<f32>())
    .to_radians();
    let az = std::f32::consts::TAU * rng.random::<f32>();
    target + Vector::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * r
}

/// Where dataset cameras stand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewCap {
    /// Nearest camera distance, m.
    pub min_distance: f32,
    /// Farthest camera distance, m.
    pub max_distance: f32,
    /// Lowest elevation above the table, degrees.
    pub min_elevation_deg: f32,
    /// Highest elevation, degrees.
    pub max_elevation_deg: f32,
}

impl Default for ViewCap {
    fn default() -> Self {
        ViewCap {
            min_distance: 0.4,
            max_distance: 0.8,
            min_elevation_deg: 15.0,
            max_elevation_deg: 75.0,
        }
    }
}

/// A random orientation for dropping an object onto the table (uniform over rotations).
pub fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation {
    // Shoemake's method: uniform unit quaternions from three uniforms.
    let (u1, u2, u3): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (t2, t3) = (std::f32::consts::TAU * u2, std::f32::consts::TAU * u3);
    Rotation::from_xyzw(a * t2.sin(), a * t2.cos(), b * t3.sin(), b * t3.cos()).normalize()
}

/// The drop pose of pose number `k` of an instance: pose 0 stands in the object's own rest
/// orientation (turned about the vertical), the others fall from a random orientation.
pub fn drop_pose(object: &crate::asset::ObjectAsset, k: usize, rng: &mut ChaCha8Rng) -> Pose {
    let yaw = std::f32::consts::TAU * rng.random::<f32>();
    if k == 0 {
        return object.rest_pose(0.0, 0.0, yaw);
    }
    let rotation = random_rotation(rng);
    let oriented = Pose::from_parts(Vector::ZERO, rotation);
    let aabb = object.collision.compute_aabb(&oriented);
    let com = rotation * object.mass_properties.local_com;
    // A few millimetres of drop: enough to land on a face, not to bounce away.
    Pose::from_parts(Vector::new(-com.x, -com.y, -aabb.mins.z + 0.005), rotation)
}

/// Finds the object folders under each of `roots` (a folder with object.toml, or a folder of
/// such folders), sorted by name and without duplicates.
pub fn find_objects(roots: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for root in roots {
        if root.join("object.toml").is_file() {
            out.push(root.clone());
            continue;
        }
        let entries = std::fs::read_dir(root).map_err(|e| format!("{}: {e}", root.display()))?;
        for e in entries {
            let p = e.map_err(|e| format!("{}: {e}", root.display()))?.path();
            if p.join("object.toml").is_file() {
                out.push(p);
            }
        }
    }
    out.sort_by(|a, b| a.file_name().cmp(&b.file_name()).then(a.cmp(b)));
    out.dedup();
    if out.is_empty() {
        return Err("no object folders (with object.toml) found in the given --objects".into());
    }
    Ok(out)
}

/// The relative path of a sample's NPZ inside a dataset folder.
pub fn sample_path(part: Part, shape_id: &str, view_id: Option<&str>) -> PathBuf {
    let file = match view_id {
        None => "full.npz".to_string(),
        Some(v) => format!("view_{v}.npz"),
    };
    Path::new("samples")
        .join(part.name())
        .join(shape_id)
        .join(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instances() -> Vec<(String, Category)> {
        let mut v = Vec::new();
        for c in [
            Category::Mug,
            Category::Bottle,
            Category::Bowl,
            Category::Knife,
            Category::Vase,
            Category::Scissors,
        ] {
            for i in 0..5 {
                v.push((format!("{}_{i:03}", c.name()), c));
            }
        }
        v
    }

    #[test]
    fn seen_split_is_eight_one_one_and_order_free() {
        let inst = instances();
        let parts = assign_parts(&inst, Split::Seen, 3);
        let count = |p| parts.iter().filter(|&&x| x == p).count();
        assert_eq!(
            (count(Part::Train), count(Part::Val), count(Part::Test)),
            (24, 3, 3)
        );
        let mut reversed = inst.clone();
        reversed.reverse();
        let parts_r = assign_parts(&reversed, Split::Seen, 3);
        for (i, (id, _)) in inst.iter().enumerate() {
            let j = reversed.iter().position(|(r, _)| r == id).unwrap();
            assert_eq!(parts[i], parts_r[j]);
        }
        assert_ne!(parts, assign_parts(&inst, Split::Seen, 4));
    }

    #[test]
    fn unseen_split_holds_out_mugs_knives_and_scissors() {
        let inst = instances();
        let parts = assign_parts(&inst, Split::Unseen, 3);
        for ((_, c), p) in inst.iter().zip(&parts) {
            assert_eq!(
                UNSEEN_CATEGORIES.contains(c),
                *p == Part::Test,
                "{c:?} -> {p:?}"
            );
        }
        let val = parts.iter().filter(|&&p| p == Part::Val).count();
        assert_eq!(val, 15 - 14, "15 seen instances, 8:1");
    }

    #[test]
    fn shards_parse_from_flags_and_schedulers() {
        assert_eq!(Shard::parse("1/4"), Ok(Shard { index: 1, count: 4 }));
        assert!(Shard::parse("4/4").is_err());
        assert!(Shard::parse("x").is_err());
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::from_env(slurm),
            Ok(Some(Shard { index: 2, count: 4 }))
        );
        let k8s = |k: &str| match k {
            "JOB_COMPLETION_INDEX" => Some("0".to_string()),
            "GRASPBED_SHARDS" => Some("2".to_string()),
            _ => None,
        };
        assert_eq!(Shard::from_env(k8s), Ok(Some(Shard { index: 0, count: 2 })));
        assert!(
            Shard::from_env(|k| (k == "JOB_COMPLETION_INDEX").then(|| "0".to_string())).is_err()
        );
        assert_eq!(Shard::from_env(|_| None), Ok(None));
    }

    #[test]
    fn derived_seeds_depend_on_every_part_of_the_path() {
        let a = derive_seed(1, &["mug_000", "0", "3"]);
        assert_eq!(a, derive_seed(1, &["mug_000", "0", "3"]));
        assert_ne!(a, derive_seed(2, &["mug_000", "0", "3"]));
        assert_ne!(a, derive_seed(1, &["mug_000", "03"]));
    }
}

// ---------------------------------------------------------------------------------------
// The render stage.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::asset::ObjectAsset;
use crate::progress::{Cancelled, Progress};
use crate::sensor::camera::{CameraBuilder, camera_matrix};
use crate::sensor::io::{NpyArray, NpzSample, PartialRecord, ShapeRecord};
use crate::sensor::noise::DepthNoise;
use crate::sensor::render::{MeshBvhCache, RenderScene};
use crate::sensor::sampling::{Normalization, SamplingMethod, sample_surface};
use crate::sensor::{HitTarget, PointCloud, io};
use crate::sim::{SimParams, WorldBuilder};

/// Everything `graspbed gen` needs.
#[derive(Clone, Debug)]
pub struct GenOptions {
    /// Object folders, or folders of them.
    pub objects: Vec<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Views per pose.
    pub views: usize,
    /// Stable poses per instance.
    pub poses: usize,
    /// Points per cloud.
    pub points: usize,
    /// Depth noise.
    pub noise: DepthNoise,
    /// Base seed.
    pub seed: u64,
    /// Split.
    pub split: Split,
    /// This process's shard.
    pub shard: Shard,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Where cameras stand.
    pub cap: ViewCap,
    /// A view that sees fewer object pixels than this is dropped.
    pub min_object_pixels: usize,
    /// Called with (shape id, pose index) as each pose's job starts; tests use it to make a
    /// job panic and check that the run records it and goes on.
    #[doc(hidden)]
    pub on_pose_job: Option<fn(&str, usize)>,
}

impl Default for GenOptions {
    fn default() -> Self {
        GenOptions {
            objects: Vec::new(),
            out: PathBuf::from("dataset"),
            views: 8,
            poses: 2,
            points: 2048,
            noise: DepthNoise::None,
            seed: 0,
            split: Split::Seen,
            shard: Shard::ALL,
            width: 320,
            height: 240,
            fov_y_deg: crate::sensor::camera::DEFAULT_FOV_Y_DEG,
            cap: ViewCap::default(),
            min_object_pixels: 64,
            on_pose_job: None,
        }
    }
}

/// Why generation stopped.
#[derive(Debug, thiserror::Error)]
pub enum GenError {
    /// Bad options.
    #[error("{0}")]
    Options(String),
    /// An object did not load, or lacks what a dataset needs.
    #[error(transparent)]
    Asset(#[from] crate::asset::AssetError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] io::DatasetIoError),
    /// A file could not be read back while merging.
    #[error("{}: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The caller cancelled the run (what was written stays).
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// What a run did.
#[derive(Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct GenReport {
    /// Instances this shard rendered.
    pub instances: usize,
    /// Samples written by this run.
    pub written: usize,
    /// Samples found already written (a resumed run).
    pub skipped: usize,
    /// Views dropped because the object was (nearly) out of sight.
    pub dropped_views: usize,
    /// Jobs that panicked (in physics, rendering or sampling), sorted: their samples are
    /// missing and everything else was written.
    #[serde(default)]
    pub failed: Vec<GenFailure>,
}

impl GenReport {
    /// What `graspbed gen` prints for this shard's run into `out`.
    pub fn to_text(&self, shard: Shard, out: &Path) -> String {
        let mut text = format!(
            "shard {}/{}: {} instances, {} samples written, {} already there, {} views dropped (object out of sight) -> {}",
            shard.index,
            shard.count,
            self.instances,
            self.written,
            self.skipped,
            self.dropped_views,
            out.display()
        );
        if shard.is_partial() {
            text.push_str("\nsharded run: join the shard folders with `graspbed gen-merge DIR...`");
        }
        text
    }
}

/// A generation job that panicked.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
pub struct GenFailure {
    /// The instance.
    pub shape_id: String,
    /// Which of its jobs: `full shape` or `pose N`.
    pub job: String,
    /// Samples of the job left unwritten.
    pub missing: usize,
    /// The panic's message.
    pub message: String,
}

impl std::fmt::Display for GenFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}) crashed, {} sample(s) not written: {}",
            self.shape_id, self.job, self.missing, self.message
        )
    }
}

/// One instance of the dataset.
struct Instance {
    asset: Arc<ObjectAsset>,
    category: Category,
    part: Part,
}

fn load_instances(options: &GenOptions) -> Result<Vec<Instance>, GenError> {
    let folders = find_objects(&options.objects).map_err(GenError::Options)?;
    let assets: Vec<Arc<ObjectAsset>> = folders
        .par_iter()
        .map(|f| ObjectAsset::load(f).map(Arc::new))
        .collect::<Result<_, _>>()?;
    let mut ids = std::collections::BTreeSet::new();
    let mut keys = Vec::with_capacity(assets.len());
    for a in &assets {
        let problem = match a.category {
            None => Some("has no category"),
            Some(_) if a.labels.is_none() => Some("has no affordance labels"),
            Some(_) if !ids.insert(a.name.clone()) => Some("shares its name with another instance"),
            Some(c) => {
                keys.push((a.name.clone(), c));
                None
            }
        };
        if let Some(problem) = problem {
            return Err(GenError::Options(format!(
                "{}: object `{}` {problem}; a dataset needs classes, labels and unique names (`graspbed annotate` writes a labelled object folder from a mesh)",
                a.source.display(),
                a.name
            )));
        }
    }
    let parts = assign_parts(&keys, options.split, options.seed);
    Ok(assets
        .into_iter()
        .zip(keys)
        .zip(parts)
        .map(|((asset, (_, category)), part)| Instance {
            asset,
            category,
            part,
        })
        .collect())
}

/// Per-instance metadata, beside its samples, so a merge needs nothing but the folder.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InstanceMeta {
    /// The instance's name.
    pub shape_id: String,
    /// Its class.
    pub category: Category,
    /// Its part of the split.
    pub part: Part,
}

fn normalized_arrays(cloud: &PointCloud, t: &Normalization) -> Vec<(&'static str, NpyArray)> {
    vec![
        ("centroid", NpyArray::from_rows(&[t.centroid])),
        ("scale", NpyArray::from_rows(&[[t.scale]])),
    ]
    .into_iter()
    .chain(std::iter::once((
        "world_points",
        NpyArray::from_rows(&cloud.points),
    )))
    .collect()
}

/// Renders this shard's samples into `options.out`, skipping those already there; when the
/// run is not sharded, merges them into the dataset files too. `progress` hears of every
/// sample finished; when it cancels, no new job starts, the samples written so far stay
/// (a rerun renders only what is missing) and the call returns [`GenError::Cancelled`].
pub fn generate(options: &GenOptions, progress: &dyn Progress) -> Result<GenReport, GenError> {
    if options.views == 0 || options.poses == 0 || options.points == 0 {
        return Err(GenError::Options(
            "--views, --poses and --points must be at least 1".into(),
        ));
    }
    CameraBuilder::new(options.width, options.height)
        .fov_y_degrees(options.fov_y_deg)
        .build()
        .map_err(|e| GenError::Options(format!("camera: {e}")))?;
    let instances = load_instances(options)?;
    let mine: Vec<&Instance> = instances
        .iter()
        .enumerate()
        .filter(|(k, _)| options.shard.owns(*k))
        .map(|(_, i)| i)
        .collect();
    let total = mine.len() * (1 + options.poses * options.views);
    let (written, skipped, dropped) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    progress.start("samples", total);
    let tick = |n: usize| progress.advance(n);
    let stop = || {
        if progress.cancelled() {
            Err(GenError::Cancelled(Cancelled))
        } else {
            Ok(())
        }
    };
    let failed = std::sync::Mutex::new(Vec::new());
    let record = |inst: &Instance, job: String, missing: usize, message: String| {
        let failure = GenFailure {
            shape_id: inst.asset.name.clone(),
            job,
            missing,
            message,
        };
        failed
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push(failure);
    };
    let cache = MeshBvhCache::new();

    // Full shapes and metadata: one job per instance.
    mine.par_iter()
        .try_for_each(|inst| -> Result<(), GenError> {
            stop()?;
            let id = &inst.asset.name;
            let meta_path = options
                .out
                .join(sample_path(inst.part, id, None))
                .with_file_name("meta.json");
            std::fs::create_dir_all(meta_path.parent().unwrap_or(&options.out)).map_err(|e| {
                GenError::Read {
                    path: meta_path.clone(),
                    message: e.to_string(),
                }
            })?;
            let meta = InstanceMeta {
                shape_id: id.clone(),
                category: inst.category,
                part: inst.part,
            };
            let json = serde_json::to_vec_pretty(&meta).unwrap_or_default();
            crate::io::write_atomic(&meta_path, &json).map_err(|e| GenError::Read {
                path: meta_path.clone(),
                message: e.to_string(),
            })?;
            let path = options.out.join(sample_path(inst.part, id, None));
            if path.is_file() {
                skipped.fetch_add(1, Ordering::Relaxed);
                tick(1);
                return Ok(());
            }
            let job = crate::panic::catch(|| -> Result<(), GenError> {
                let cloud = sample_surface(
                    &inst.asset,
                    options.points,
                    derive_seed(options.seed, &[id, "full"]),
                );
                let (normalized, t) = cloud.normalized();
                let sample = NpzSample {
                    cloud: &normalized,
                    category: Some(meta.category),
                    intrinsics: [[0.0; 3]; 3],
                    camera_pose: camera_matrix(&Pose::IDENTITY),
                };
                let mut arrays = sample
                    .to_arrays()
                    .map_err(|e| GenError::Options(e.to_string()))?;
                arrays.extend(normalized_arrays(&cloud, &t));
                io::write_array_npz(&path, &arrays)?;
                written.fetch_add(1, Ordering::Relaxed);
                Ok(())
            });
            tick(1);
            match job {
                Ok(result) => result,
                Err(message) => {
                    record(inst, "full shape".into(), 1, message);
                    Ok(())
                }
            }
        })?;

    // Partial views: one job per (instance, pose), sharing the settled world and its scene.
    let jobs: Vec<(&Instance, usize)> = mine
        .iter()
        .flat_map(|i| (0..options.poses).map(move |p| (*i, p)))
        .collect();
    jobs.par_iter()
        .try_for_each(|&(inst, pose_index)| -> Result<(), GenError> {
            stop()?;
            let id = &inst.asset.name;
            let view_ids: Vec<String> = (0..options.views)
                .map(|v| format!("{pose_index}_{v}"))
                .collect();
            let todo: Vec<usize> = (0..options.views)
                .filter(|&v| {
                    !options
                        .out
                        .join(sample_path(inst.part, id, Some(&view_ids[v])))
                        .is_file()
                })
                .collect();
            skipped.fetch_add(options.views - todo.len(), Ordering::Relaxed);
            tick(options.views - todo.len());
            if todo.is_empty() {
                return Ok(());
            }
            // Views finished (written or dropped) before a panic, if one comes.
            let mut finished = 0usize;
            let job = crate::panic::catch(|| -> Result<(), GenError> {
                if let Some(hook) = options.on_pose_job {
                    hook(id, pose_index);
                }
                let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(
                    options.seed,
                    &[id, "pose", &pose_index.to_string()],
                ));
                let drop = drop_pose(&inst.asset, pose_index, &mut rng);
                let mut world = WorldBuilder::new(SimParams::default())
                    .object(inst.asset.clone(), drop)
                    .build();
                world.settle(2.0);
                let scene = RenderScene::of_world(&world, &cache);
                let object_pose = world.object_pose(0);
                let (lo, hi) = inst.asset.mesh.aabb();
                let centre = object_pose.transform_point((lo + hi) / 2.0);
                for &v in &todo {
                    let view_id = &view_ids[v];
                    let mut view_rng = ChaCha8Rng::seed_from_u64(derive_seed(
                        options.seed,
                        &[id, "view", view_id],
                    ));
                    let eye = view_on_cap(centre, &mut view_rng, &options.cap);
                    let camera = CameraBuilder::new(options.width, options.height)
                        .fov_y_degrees(options.fov_y_deg)
                        .look_at(eye, centre, Vector::Z)
                        .build()
                        .map_err(|e| GenError::Options(format!("camera: {e}")))?;
                    let noisy = match scene.render_noisy_near(
                        &camera,
                        &options.noise,
                        derive_seed(options.seed, &[id, "noise", view_id]),
                        |t| t == HitTarget::Object(0),
                    ) {
                        Ok(f) => f,
                        Err(_) => {
                            dropped.fetch_add(1, Ordering::Relaxed);
                            finished += 1;
                            tick(1);
                            continue;
                        }
                    };
                    let seen = noisy.object_cloud(0, &inst.asset);
                    if seen.len() < options.min_object_pixels {
                        dropped.fetch_add(1, Ordering::Relaxed);
                        finished += 1;
                        tick(1);
                        continue;
                    }
                    let cloud = seen.sample(
                        options.points,
                        SamplingMethod::Farthest,
                        derive_seed(options.seed, &[id, "sample", view_id]),
                    );
                    let (normalized, t) = cloud.normalized();
                    let sample = NpzSample {
                        cloud: &normalized,
                        category: Some(inst.category),
                        intrinsics: camera.intrinsics.matrix(),
                        camera_pose: camera_matrix(&camera.pose),
                    };
                    let mut arrays = sample
                        .to_arrays()
                        .map_err(|e| GenError::Options(e.to_string()))?;
                    arrays.extend(normalized_arrays(&cloud, &t));
                    arrays.push((
                        "object_pose",
                        NpyArray::from_matrix(&camera_matrix(&object_pose)),
                    ));
                    io::write_array_npz(
                        &options.out.join(sample_path(inst.part, id, Some(view_id))),
                        &arrays,
                    )?;
                    written.fetch_add(1, Ordering::Relaxed);
                    finished += 1;
                    tick(1);
                }
                Ok(())
            });
            match job {
                Ok(result) => result,
                Err(message) => {
                    let missing = todo.len() - finished;
                    tick(missing);
                    record(inst, format!("pose {pose_index}"), missing, message);
                    Ok(())
                }
            }
        })?;

    let report = GenReport {
        instances: mine.len(),
        written: written.into_inner(),
        skipped: skipped.into_inner(),
        dropped_views: dropped.into_inner(),
        failed: {
            let mut f = failed
                .into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            f.sort();
            f
        },
    };
    if options.shard.count == 1 {
        merge(&options.out, std::slice::from_ref(&options.out))?;
    }
    Ok(report)
}

// ---------------------------------------------------------------------------------------
// The merge stage.

/// A sample read back from its NPZ.
pub struct LoadedSample {
    /// `None` for the full shape, else the view id (`pose_view`).
    pub view_id: Option<String>,
    /// The normalised cloud with its normals and labels.
    pub cloud: PointCloud,
}

/// One instance of a dataset folder, read back.
pub struct DatasetShape {
    /// Its metadata.
    pub meta: InstanceMeta,
    /// Its samples, full shape first, then views in id order.
    pub samples: Vec<LoadedSample>,
    /// The folder holding them.
    pub folder: PathBuf,
}

/// Reads every instance of `part` in the dataset folder `dir` (instances sorted by folder).
pub fn read_part(dir: &Path, part: Part) -> Result<Vec<DatasetShape>, GenError> {
    let part_dir = dir.join("samples").join(part.name());
    let Ok(entries) = std::fs::read_dir(&part_dir) else {
        return Ok(Vec::new());
    };
    let read_err = |path: &Path, e: &dyn std::fmt::Display| GenError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut folders: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut out = Vec::new();
    for folder in folders {
        let meta_path = folder.join("meta.json");
        let Ok(text) = std::fs::read(&meta_path) else {
            continue;
        };
        let meta: InstanceMeta =
            serde_json::from_slice(&text).map_err(|e| read_err(&meta_path, &e))?;
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map_err(|e| read_err(&folder, &e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "npz"))
            .collect();
        files.sort();
        let mut samples = Vec::with_capacity(files.len());
        for f in files {
            let stem = f
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or_default()
                .to_string();
            samples.push(LoadedSample {
                view_id: stem.strip_prefix("view_").map(str::to_string),
                cloud: read_npz(&f)?,
            });
        }
        out.push(DatasetShape {
            meta,
            samples,
            folder,
        });
    }
    Ok(out)
}

fn read_npz(path: &Path) -> Result<PointCloud, GenError> {
    let err = |m: String| GenError::Read {
        path: path.to_path_buf(),
        message: m,
    };
    let mut archive = npyz::npz::NpzArchive::open(path).map_err(|e| err(e.to_string()))?;
    let mut read = |name: &str, width: usize| -> Result<Vec<f32>, GenError> {
        let array = archive
            .by_name(name)
            .map_err(|e| err(e.to_string()))?
            .ok_or_else(|| err(format!("no array `{name}`")))?;
        let values: Vec<f32> = array
            .into_vec()
            .map_err(|e| err(format!("`{name}`: {e}")))?;
        if !values.len().is_multiple_of(width) {
            return Err(err(format!("`{name}` is not a [N, {width}] array")));
        }
        Ok(values)
    };
    let points = read("points", 3)?;
    let normals = read("normals", 3)?;
    let labels = read("labels", 18)?;
    let rows3 = |v: &[f32]| {
        v.chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect::<Vec<_>>()
    };
    let cloud = PointCloud {
        points: rows3(&points),
        normals: rows3(&normals),
        labels: labels
            .chunks_exact(18)
            .map(|c| c.try_into().unwrap_or([0.0; 18]))
            .collect(),
    };
    if cloud.normals.len() != cloud.points.len() || cloud.labels.len() != cloud.points.len() {
        return Err(err("points, normals and labels differ in length".into()));
    }
    Ok(cloud)
}

/// Gathers the samples of shard folders `dirs` into the dataset files in `out`:
/// `full_shape_{train,val,test}_data.pkl`, `partial_{train,val,test}_data.pkl` (3D
/// AffordanceNet's layout) and `pavlm_{train,val,test}.jsonl`. The result depends only on the
/// samples, not on how they were sharded.
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<(), GenError> {
    use std::collections::BTreeMap;
    // shape id -> (meta, samples)
    let mut shapes: BTreeMap<String, (InstanceMeta, Vec<LoadedSample>)> = BTreeMap::new();
    for dir in dirs {
        for part in Part::ALL {
            for shape in read_part(dir, part)? {
                // Shards merged into another folder bring their samples along, so the
                // JSONL's relative paths resolve from the merged dataset.
                let target = out
                    .join("samples")
                    .join(part.name())
                    .join(&shape.meta.shape_id);
                if !same_folder(&shape.folder, &target) {
                    copy_folder(&shape.folder, &target)?;
                }
                let entry = shapes
                    .entry(shape.meta.shape_id.clone())
                    .or_insert_with(|| (shape.meta, Vec::new()));
                entry.1.extend(shape.samples);
            }
        }
    }
    std::fs::create_dir_all(out).map_err(|e| GenError::Read {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    for part in Part::ALL {
        let in_part: Vec<_> = shapes.values().filter(|(m, _)| m.part == part).collect();
        let full: Vec<ShapeRecord> = in_part
            .iter()
            .filter_map(|(m, s)| {
                s.iter().find(|x| x.view_id.is_none()).map(|x| ShapeRecord {
                    shape_id: &m.shape_id,
                    category: m.category,
                    cloud: &x.cloud,
                })
            })
            .collect();
        let mut partial: Vec<PartialRecord> = Vec::new();
        let mut rows = Vec::new();
        for (m, s) in &in_part {
            let mut views: Vec<(String, &PointCloud)> = s
                .iter()
                .filter_map(|x| x.view_id.clone().map(|v| (v, &x.cloud)))
                .collect();
            views.sort_by(|a, b| a.0.cmp(&b.0));
            for (view_id, _) in &views {
                let npz = format!("samples/{}/{}/view_{view_id}.npz", part.name(), m.shape_id);
                rows.extend(io::InstructionRow::for_sample(m.category, &npz));
            }
            if !views.is_empty() {
                partial.push(PartialRecord {
                    shape_id: &m.shape_id,
                    category: m.category,
                    views,
                });
            }
        }
        io::write_full_shape_pkl(
            &out.join(format!("full_shape_{}_data.pkl", part.name())),
            &full,
        )?;
        io::write_partial_pkl(
            &out.join(format!("partial_{}_data.pkl", part.name())),
            &partial,
        )?;
        io::write_jsonl(&out.join(format!("pavlm_{}.jsonl", part.name())), &rows)?;
    }
    Ok(())
}

fn same_folder(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Copies the files of `from` into `to` (atomically each), creating `to`.
fn copy_folder(from: &Path, to: &Path) -> Result<(), GenError> {
    let fail = |p: &Path, e: std::io::Error| GenError::Read {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(to).map_err(|e| fail(to, e))?;
    for entry in std::fs::read_dir(from).map_err(|e| fail(from, e))? {
        let path = entry.map_err(|e| fail(from, e))?.path();
        if path.is_file()
            && let Some(name) = path.file_name()
        {
            let bytes = std::fs::read(&path).map_err(|e| fail(&path, e))?;
            crate::io::write_atomic(&to.join(name), &bytes).map_err(|e| fail(&to.join(name), e))?;
        }
    }
    Ok(())
}
