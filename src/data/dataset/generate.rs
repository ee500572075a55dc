//! The render stage of `graspbed gen`: the object instances loaded and split, then, per
//! instance of this shard, its full-shape cloud and its labelled partial views written as
//! NPZs, skipping those already there.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::format::Format;
use super::layout::{InstanceMeta, sample_path};
use super::merge::merge;
use super::split::{Part, Split, assign_parts};
use super::view::{ViewCap, drop_pose, view_on_cap};
use crate::asset::{Category, ObjectAsset};
use crate::progress::{Cancelled, Progress};
use crate::seed::derive_seed;
use crate::sensor::camera::{CameraBuilder, camera_matrix};
use crate::sensor::io::{NpyArray, NpzSample};
use crate::sensor::noise::DepthNoise;
use crate::sensor::render::{MeshBvhCache, RenderScene};
use crate::sensor::sampling::{Normalization, SamplingMethod, sample_surface};
use crate::sensor::{HitTarget, PointCloud, io};
use crate::shard::Shard;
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
    /// The layout the merge writes (an unsharded run merges at its end).
    pub format: Format,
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
            format: Format::default(),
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
        merge(
            &options.out,
            std::slice::from_ref(&options.out),
            options.format,
            options.seed,
        )?;
    }
    Ok(report)
}
