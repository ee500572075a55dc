//! Shared helpers of the integration tests: the graspbed binary, temporary folders, the
//! shipped grippers and primitive objects.
#![allow(dead_code)]

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use graspbed::asset::object::{MassSpec, ObjectOptions};
use graspbed::asset::{GripperAsset, ObjectAsset, TriangleMesh};
use graspbed::grasp::Grasp;
use rapier3d::math::{Pose, Rotation, Vector};

/// Every gripper shipped in robots/.
pub const SHIPPED_GRIPPERS: [&str; 3] = ["parallel_jaw", "franka_like", "linkage_2f"];

pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// Runs the graspbed binary from the repository root with `threads` rayon threads and no
/// shard variables from the environment.
pub fn graspbed(args: &[&str], threads: usize) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_graspbed"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the graspbed binary runs")
}

/// A temporary folder that is removed when the guard drops, so that `cargo test` leaves
/// nothing behind in the system temp dir. A failing test keeps its folder (the drop happens
/// while panicking) and prints where it is, so the files it wrote can be looked at.
///
/// Bind it to a variable for as long as the folder is used: a temporary dropped at the end of
/// a statement deletes the folder under the test.
pub struct TempDir(PathBuf);

/// A fresh, existing, empty folder `graspbed-<tag>-<pid>-<n>` under the system temp dir. The
/// process id keeps concurrent test binaries apart and the per-process counter keeps the
/// tests of one binary (which run in parallel) and repeated calls of one test apart; a
/// leftover of an earlier process with the same id is removed first.
pub fn temp_dir(tag: &str) -> TempDir {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("graspbed-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    TempDir(dir)
}

impl Deref for TempDir {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("keeping {} of the failed test", self.0.display());
        } else {
            // Best effort: a folder the test removed itself is fine, and a cleanup failure
            // must not turn a passing test into a failing one.
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

pub fn gripper(name: &str) -> Arc<GripperAsset> {
    let path = repo(&format!("robots/{name}"));
    Arc::new(GripperAsset::load(&path).unwrap_or_else(|e| panic!("{name}: {e}")))
}

pub fn options(mass: f32) -> ObjectOptions {
    let mut o = ObjectOptions {
        mass: MassSpec::Mass(mass),
        friction: 1.0,
        ..ObjectOptions::default()
    };
    o.cache_dir = None;
    o
}

/// A 5 cm cube.
pub fn cube(mass: f32) -> Arc<ObjectAsset> {
    Arc::new(
        ObjectAsset::from_mesh("cube_5cm", TriangleMesh::cuboid([0.025; 3]), &options(mass))
            .unwrap(),
    )
}

/// A cylinder of radius 2.5 cm, 8 cm tall.
pub fn cylinder(mass: f32) -> Arc<ObjectAsset> {
    Arc::new(
        ObjectAsset::from_mesh(
            "cylinder",
            TriangleMesh::cylinder(0.025, 0.08, 48),
            &options(mass),
        )
        .unwrap(),
    )
}

/// A top-down grasp (approach = -z) with the TCP at (x, y, z), fingers closing along world y
/// rotated by `yaw`.
pub fn top_down(x: f32, y: f32, z: f32, yaw: f32) -> Grasp {
    Grasp {
        tcp: Pose::from_parts(
            Vector::new(x, y, z),
            Rotation::from_rotation_z(yaw) * Rotation::from_rotation_x(std::f32::consts::PI),
        ),
        width: None,
    }
}

/// Every file under `dir` (samples included), relative path -> bytes.
pub fn files(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

/// The trials of one (`policy`, `model`) cell of `assets`' scenario, `trials` of them, run
/// in this process on the crate's scheduler (a fresh pool, no progress output).
pub fn cell_trials(
    assets: &graspbed::testbed::episode::ScenarioAssets,
    policy: &str,
    model: &str,
    trials: usize,
) -> Vec<graspbed::testbed::episode::TrialRecord> {
    use graspbed::testbed::runner::{Cell, Pool, RunPlan, run_cells};
    let cell = Cell::new(&assets.scenario, policy, model, &mut Pool::default()).unwrap();
    let cells = [cell];
    let plan = RunPlan {
        assets,
        cells: &cells,
        trials,
        owns: &|_| true,
    };
    run_cells(&plan, &graspbed::progress::Silent)
        .unwrap()
        .remove(0)
        .trials
}
