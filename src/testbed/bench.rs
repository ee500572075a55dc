//! `graspbed bench trial`: the cost of one full physical trial, and how it scales across
//! threads running independent trials.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use rapier3d::math::{Pose, Rotation, Vector};
use rayon::prelude::*;
use serde::Serialize;

use crate::asset::object::{MassSpec, ObjectOptions};
use crate::asset::{AssetError, GripperAsset, ObjectAsset, TriangleMesh};
use crate::grasp::{Grasp, TrialConfig, run_trial};

/// The benchmark trial: 3.75 s simulated at 240 Hz (approach 0.5 s, close 0.75 s, lift 1 s,
/// hold 1.5 s), no early end of the close, no settling.
pub fn benchmark_config() -> TrialConfig {
    TrialConfig {
        settle_time: 0.0,
        approach_time: 0.5,
        close_time: 0.75,
        stop_close_on_stall: false,
        lift_time: 1.0,
        hold_time: 1.5,
        ..TrialConfig::default()
    }
}

/// The benchmark's object: a 0.1 kg cylinder, radius 2.5 cm, 8 cm tall (64 sides).
pub fn benchmark_cylinder() -> Result<ObjectAsset, AssetError> {
    let options = ObjectOptions {
        mass: MassSpec::Mass(0.1),
        friction: 1.0,
        ..ObjectOptions::default()
    };
    let mut options = options;
    options.decomposition.single_hull = true;
    ObjectAsset::from_mesh(
        "cylinder_r25_h80",
        TriangleMesh::cylinder(0.025, 0.08, 64),
        &options,
    )
}

/// Figures of one benchmark run.
#[derive(Debug, Serialize)]
pub struct TrialBench {
    /// Trials timed per thread count.
    pub trials: usize,
    /// Steps in one trial.
    pub steps_per_trial: u64,
    /// Did the benchmark grasp hold (it must, or the figure is meaningless).
    pub held: bool,
    /// Median wall time of one trial on one thread, ms.
    pub median_ms_1_thread: f64,
    /// Fastest trial on one thread, ms.
    pub min_ms_1_thread: f64,
    /// Simulation steps per second on one thread (median trial).
    pub steps_per_s_1_thread: f64,
    /// Trials per second on one thread.
    pub trials_per_s_1_thread: f64,
    /// Trials per second with `threads` threads running independent trials.
    pub trials_per_s_n_threads: f64,
    /// The thread count of the parallel run.
    pub threads: usize,
    /// `trials_per_s_n_threads / trials_per_s_1_thread`.
    pub speedup: f64,
}

impl TrialBench {
    /// The figures in words, as `graspbed bench trial` prints them for `gripper`.
    pub fn to_text(&self, gripper: &str) -> String {
        format!(
            "trial benchmark: {gripper} ({} steps per trial, held: {})\n  1 thread:  median {:.2} ms/trial (min {:.2}), {:.0} steps/s, {:.1} trials/s\n  {} threads: {:.1} trials/s = {:.2}x one thread",
            self.steps_per_trial,
            self.held,
            self.median_ms_1_thread,
            self.min_ms_1_thread,
            self.steps_per_s_1_thread,
            self.trials_per_s_1_thread,
            self.threads,
            self.trials_per_s_n_threads,
            self.speedup
        )
    }
}

/// Times `trials` benchmark trials of `gripper` on one thread, then on `threads` threads.
pub fn bench_trial(
    gripper: &Arc<GripperAsset>,
    trials: usize,
    threads: usize,
) -> anyhow::Result<TrialBench> {
    if trials == 0 || threads == 0 {
        anyhow::bail!("--trials and --threads must be at least 1");
    }
    let object = Arc::new(benchmark_cylinder()?);
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    let scene = vec![(object, pose)];
    let config = benchmark_config();
    // Top-down: approach (TCP z) pointing down, TCP at mid-height of the cylinder.
    let grasp = Grasp {
        tcp: Pose::from_parts(
            Vector::new(0.0, 0.0, 0.04),
            Rotation::from_rotation_x(std::f32::consts::PI),
        ),
        width: None,
    };
    let one = || run_trial(gripper, &scene, 0, &grasp, &config, 0);
    let first = one();
    let mut times = Vec::with_capacity(trials);
    let start_all = Instant::now();
    for _ in 0..trials {
        let t = Instant::now();
        std::hint::black_box(one());
        times.push(t.elapsed().as_secs_f64());
    }
    let serial = start_all.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            AssetError::invalid(std::path::Path::new("<bench>"), "threads", e.to_string())
        })?;
    let parallel_trials = trials * threads;
    let start = Instant::now();
    pool.install(|| {
        (0..parallel_trials).into_par_iter().for_each(|_| {
            std::hint::black_box(one());
        })
    });
    let parallel = start.elapsed().as_secs_f64();
    let tps1 = trials as f64 / serial;
    let tpsn = parallel_trials as f64 / parallel;
    Ok(TrialBench {
        trials,
        steps_per_trial: first.steps,
        held: first.success,
        median_ms_1_thread: median * 1e3,
        min_ms_1_thread: times[0] * 1e3,
        steps_per_s_1_thread: first.steps as f64 / median,
        trials_per_s_1_thread: tps1,
        trials_per_s_n_threads: tpsn,
        threads,
        speedup: tpsn / tps1,
    })
}

/// The ray-casting benchmark of the README: 640x480 frames of (a) a ~50k-triangle object on
/// the table filling the frame and (b) the shipped mug `objects/mug_000` on the table seen
/// from 0.5 m at 30 degrees, each on 1 and `threads` threads.
pub fn bench_render(
    frames: usize,
    threads: usize,
) -> anyhow::Result<Vec<crate::sensor::raycast::bench::RayBench>> {
    if frames == 0 || threads == 0 {
        anyhow::bail!("--frames and --threads must be at least 1");
    }
    use crate::sensor::raycast::bench::{bench_frames, scene_a, scene_b};
    let mug = ObjectAsset::load(&crate::asset::locate(
        Path::new("objects/mug_000"),
        &[],
        crate::asset::Want::FolderWith("object.toml"),
    )?)?;
    let (scene, origins, dirs) = scene_a();
    let a = bench_frames(
        "a: 50k-triangle object filling the frame",
        &scene,
        &origins,
        &dirs,
        frames,
        threads,
    );
    let (scene, origins, dirs) = scene_b(&mug);
    let b = bench_frames(
        "b: mug_000 on the table",
        &scene,
        &origins,
        &dirs,
        frames,
        threads,
    );
    Ok(vec![a, b])
}

/// Figures of the closed-loop benchmark.
#[derive(Debug, Serialize)]
pub struct LoopBench {
    /// The scenario timed.
    pub scenario: String,
    /// Trials per measurement.
    pub trials: usize,
    /// Views per trial and their size.
    pub views: String,
    /// Median testbed overhead of one trial on one thread (scene, render, policy, physics,
    /// scoring; the model's time taken out), ms.
    pub median_overhead_ms_1_thread: f64,
    /// Median render time of one trial (all views, noise, clouds), ms.
    pub median_render_ms: f64,
    /// Median planning time, ms.
    pub median_plan_ms: f64,
    /// Median physics time, ms.
    pub median_physics_ms: f64,
    /// Trials per second on one thread.
    pub trials_per_s_1_thread: f64,
    /// Trials per second on `threads` threads.
    pub trials_per_s_n_threads: f64,
    /// The thread count of the parallel run.
    pub threads: usize,
    /// `trials_per_s_n_threads / trials_per_s_1_thread`.
    pub speedup: f64,
}

impl std::fmt::Display for LoopBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "loop benchmark: {} ({} trials, {} views)\n  overhead per trial on 1 thread: {:.1} ms median (render {:.1}, plan {:.1}, physics {:.1})\n  {:.1} trials/s on 1 thread, {:.1} on {} ({:.2}x)",
            self.scenario,
            self.trials,
            self.views,
            self.median_overhead_ms_1_thread,
            self.median_render_ms,
            self.median_plan_ms,
            self.median_physics_ms,
            self.trials_per_s_1_thread,
            self.trials_per_s_n_threads,
            self.threads,
            self.speedup
        )
    }
}

/// Times `trials` trials of `scenario` (its own policy and model) on one thread, then on
/// `threads` threads; `views` keeps only the scenario's first cameras.
pub fn bench_loop(
    scenario: &std::path::Path,
    trials: usize,
    threads: usize,
    views: Option<usize>,
) -> anyhow::Result<LoopBench> {
    if trials == 0 || threads == 0 || views == Some(0) {
        anyhow::bail!("--trials, --threads and --views must be at least 1");
    }
    use super::episode::{ScenarioAssets, run_episode};
    use super::runner::{Cell, Pool};
    let mut scenario = super::scenario::Scenario::load(scenario)?;
    if let Some(n) = views {
        scenario.cameras.truncate(n.max(1));
    }
    let assets = ScenarioAssets::load(scenario)?;
    let s = &assets.scenario;
    let cell = Cell::new(s, &s.policy.value, &s.model.value, &mut Pool::default())?;
    let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build();
    // Warm up: the mesh BVHs and the parry surface meshes are built on first use.
    run_episode(&assets, cell.policy.as_ref(), &cell.model, 0, false);
    let one = pool(1)?;
    let start = Instant::now();
    let records: Vec<_> = one.install(|| {
        (0..trials)
            .map(|t| run_episode(&assets, cell.policy.as_ref(), &cell.model, t, false).0)
            .collect()
    });
    let serial = start.elapsed().as_secs_f64();
    let median = |f: &dyn Fn(&super::episode::TrialRecord) -> f64| {
        let mut v: Vec<f64> = records.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let parallel = pool(threads)?;
    let start = Instant::now();
    parallel.install(|| {
        (0..trials * threads).into_par_iter().for_each(|t| {
            std::hint::black_box(run_episode(
                &assets,
                cell.policy.as_ref(),
                &cell.model,
                t % trials,
                false,
            ));
        })
    });
    let par = start.elapsed().as_secs_f64();
    let tps1 = trials as f64 / serial;
    let tpsn = (trials * threads) as f64 / par;
    let first = &s.cameras[0];
    Ok(LoopBench {
        scenario: s.name.clone(),
        trials,
        views: format!("{} x {}x{}", s.cameras.len(), first.width, first.height),
        median_overhead_ms_1_thread: median(&|r| r.timings.total_ms - r.timings.model_ms),
        median_render_ms: median(&|r| r.timings.render_ms),
        median_plan_ms: median(&|r| r.timings.plan_ms),
        median_physics_ms: median(&|r| r.timings.physics_ms),
        trials_per_s_1_thread: tps1,
        trials_per_s_n_threads: tpsn,
        threads,
        speedup: tpsn / tps1,
    })
}

/// Figures of `graspbed bench clutter`.
#[derive(Debug, Serialize)]
pub struct ClutterBench {
    /// `pile` or `packed`.
    pub scene: String,
    /// The policy.
    pub policy: String,
    /// Objects drawn per round.
    pub objects_per_round: usize,
    /// Rounds timed per thread count.
    pub rounds: usize,
    /// Mean objects on the table per round (some roll out of a pile).
    pub mean_objects: f64,
    /// Mean grasps per round.
    pub mean_grasps: f64,
    /// Median wall time of one round on one thread, ms.
    pub median_round_ms_1_thread: f64,
    /// Mean wall time of one round on one thread, ms.
    pub mean_round_ms_1_thread: f64,
    /// Slowest round on one thread, ms.
    pub max_round_ms_1_thread: f64,
    /// Mean per grasp on one thread: rebuilding and settling the scene, rendering, the
    /// model, planning, the physics of the grasp, ms.
    pub mean_grasp_stages_ms: [f64; 5],
    /// Threads of the parallel run.
    pub threads: usize,
    /// Rounds per second on one thread.
    pub rounds_per_s_1_thread: f64,
    /// Rounds per second on `threads` threads.
    pub rounds_per_s_n_threads: f64,
}

impl std::fmt::Display for ClutterBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [scene, render, model, plan, physics] = self.mean_grasp_stages_ms;
        writeln!(
            f,
            "clutter {} rounds of {} objects ({:.1} on the table, {:.1} grasps per round), policy {}",
            self.scene, self.objects_per_round, self.mean_objects, self.mean_grasps, self.policy
        )?;
        writeln!(
            f,
            "  one round on 1 thread: median {:.0} ms, mean {:.0} ms, max {:.0} ms ({} rounds)",
            self.median_round_ms_1_thread,
            self.mean_round_ms_1_thread,
            self.max_round_ms_1_thread,
            self.rounds
        )?;
        writeln!(
            f,
            "  per grasp: scene {scene:.1} ms, render {render:.1} ms, model {model:.1} ms, plan {plan:.1} ms, physics {physics:.1} ms"
        )?;
        write!(
            f,
            "  {:.2} rounds/s on 1 thread, {:.2} rounds/s on {} threads",
            self.rounds_per_s_1_thread, self.rounds_per_s_n_threads, self.threads
        )
    }
}

/// Figures of the resolver benchmark (`graspbed bench resolve`).
#[derive(Debug, Serialize)]
pub struct ResolveBench {
    /// Texts in the file.
    pub texts: usize,
    /// Passes over them.
    pub passes: usize,
    /// The text encoder's directory, when the resolver had one.
    pub encoder: Option<String>,
    /// Building the first resolver (compiling its tables, once per process; with the
    /// encoder, loading the model and embedding the exemplars), ms.
    pub build_ms: f64,
    /// Mean time per instruction over all passes, microseconds.
    pub mean_us: f64,
    /// Median over texts of each text's mean time, microseconds.
    pub median_us: f64,
    /// The slowest text's mean time, microseconds.
    pub max_us: f64,
}

impl ResolveBench {
    /// The figures in words, as `graspbed bench resolve` prints them for `file`.
    pub fn to_text(&self, file: &str) -> String {
        let which = match &self.encoder {
            Some(dir) => format!("with the text encoder {dir}"),
            None => "cues only".to_string(),
        };
        format!(
            "resolver benchmark ({which}): {} texts of {file}, {} passes, one thread\n  build {:.2} ms; per instruction: mean {:.1} us, median {:.1} us, slowest text {:.1} us",
            self.texts, self.passes, self.build_ms, self.mean_us, self.median_us, self.max_us
        )
    }
}

/// Times clutter rounds of `options` (its rounds, seed and scene) on one thread, each round
/// on its own, then all of them on `threads` threads.
pub fn bench_clutter(
    options: super::clutter::ClutterOptions,
    threads: usize,
) -> anyhow::Result<ClutterBench> {
    use super::clutter::{Clutter, run_round};
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    let c = Clutter::load(options)?;
    let rounds = c.options.rounds;
    let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build();
    // Warm up: the mesh BVHs are built on first use.
    run_round(&c, rounds);
    let one = pool(1)?;
    let timed: Vec<(f64, super::clutter::RoundRecord)> = one.install(|| {
        (0..rounds)
            .map(|id| {
                let start = Instant::now();
                let r = run_round(&c, id);
                (start.elapsed().as_secs_f64() * 1e3, r)
            })
            .collect()
    });
    let mut ms: Vec<f64> = timed.iter().map(|(t, _)| *t).collect();
    ms.sort_by(f64::total_cmp);
    let serial: f64 = ms.iter().sum::<f64>() / 1e3;
    let grasps: Vec<&super::clutter::GraspRecord> =
        timed.iter().flat_map(|(_, r)| &r.grasps).collect();
    let mean_stage = |f: fn(&super::clutter::GraspTimings) -> f64| {
        grasps.iter().map(|g| f(&g.timings)).sum::<f64>() / grasps.len().max(1) as f64
    };
    let parallel = pool(threads)?;
    let start = Instant::now();
    parallel.install(|| {
        (0..rounds).into_par_iter().for_each(|id| {
            std::hint::black_box(run_round(&c, id));
        })
    });
    let par = start.elapsed().as_secs_f64();
    let n = rounds.max(1) as f64;
    Ok(ClutterBench {
        scene: c.options.scene.name().into(),
        policy: c.options.policy.clone(),
        objects_per_round: c.options.objects_per_round,
        rounds,
        mean_objects: timed
            .iter()
            .map(|(_, r)| r.object_count as f64)
            .sum::<f64>()
            / n,
        mean_grasps: grasps.len() as f64 / n,
        median_round_ms_1_thread: ms[ms.len() / 2],
        mean_round_ms_1_thread: serial * 1e3 / n,
        max_round_ms_1_thread: ms.last().copied().unwrap_or(0.0),
        mean_grasp_stages_ms: [
            mean_stage(|t| t.scene_ms),
            mean_stage(|t| t.render_ms),
            mean_stage(|t| t.model_ms),
            mean_stage(|t| t.plan_ms),
            mean_stage(|t| t.physics_ms),
        ],
        threads,
        rounds_per_s_1_thread: n / serial,
        rounds_per_s_n_threads: n / par,
    })
}

/// Times [`crate::affordance::instruction::Resolver::resolve`] on `texts`, `passes` times
/// each, on one thread; the resolver ([`Resolver::configured`](crate::affordance::instruction::Resolver::configured):
/// with the text encoder when one is configured) is built once, as every caller does. With the
/// encoder, its embedding cache is emptied before every text, so each resolution embeds.
///
/// `passes` defaults to 50, or 3 with the text encoder (each embedding takes milliseconds).
pub fn bench_resolve(texts: &[String], passes: Option<usize>) -> anyhow::Result<ResolveBench> {
    use crate::affordance::instruction::Resolver;
    let start = Instant::now();
    let resolver = Resolver::configured();
    let passes = passes.unwrap_or(if resolver.is_semantic() { 3 } else { 50 });
    if texts.is_empty() || passes == 0 {
        anyhow::bail!("--passes must be at least 1 and the file must hold at least one text");
    }
    #[allow(unused_mut)]
    let mut build_ms = start.elapsed().as_secs_f64() * 1e3;
    #[allow(unused_mut)]
    let mut encoder = None;
    #[cfg(feature = "text-encoder")]
    if let Some(s) = resolver.semantic() {
        // Loaded before the clock started (the CLI loads it first): report its own time.
        build_ms = s.build_ms;
        encoder = Some(s.encoder().dir().display().to_string());
    }
    let uncached = || {
        #[cfg(feature = "text-encoder")]
        if let Some(s) = resolver.semantic() {
            s.clear_cache();
        }
    };
    let mut per_text = vec![0.0f64; texts.len()];
    for _ in 0..passes {
        for (t, text) in texts.iter().enumerate() {
            uncached();
            let one = Instant::now();
            std::hint::black_box(resolver.resolve(std::hint::black_box(text)));
            per_text[t] += one.elapsed().as_secs_f64();
        }
    }
    // The sum of the timed calls alone (emptying the cache is not the resolver's time).
    let total: f64 = per_text.iter().sum();
    let mut means: Vec<f64> = per_text.iter().map(|s| s / passes as f64 * 1e6).collect();
    means.sort_by(f64::total_cmp);
    Ok(ResolveBench {
        texts: texts.len(),
        passes,
        encoder,
        build_ms,
        mean_us: total / (texts.len() * passes) as f64 * 1e6,
        median_us: means[means.len() / 2],
        max_us: means[means.len() - 1],
    })
}
