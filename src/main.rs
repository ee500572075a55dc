//! The `graspbed` command line: each verb parses its arguments, calls the library and prints.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use rapier3d::math::{Pose, Vector};

use graspbed::asset::Affordance;
use graspbed::asset::pose::rotation_from_rpy;
use graspbed::asset::{GripperAsset, procedural};
use graspbed::grasp::{Disturbances, Grasp, TrialConfig, TrialOutcome};
use graspbed::run;
use graspbed::run::dataset::{GenOptions, Part, Shard, Split};
use graspbed::sensor::DepthNoise;

/// Trials allocate and free frame-sized buffers (megabytes) many times a second; glibc's
/// allocator hands those back to the kernel each time and pays a page fault per page on the
/// next trial. mimalloc keeps them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "graspbed",
    version,
    about = "Simulation-in-the-loop grasp testbed for language-conditioned affordance models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on embedded defaults: the shipped mug-handle scenario, comparing the
    /// affordance and antipodal policies with the oracle and geometric models.
    Demo {
        /// Trials per (policy, model) cell.
        #[arg(long, default_value_t = run::demo::DEMO_TRIALS)]
        trials: usize,
        /// Output folder.
        #[arg(long, default_value = "graspbed-demo")]
        out: PathBuf,
        /// Print the comparison as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Execute one physical grasp of an object resting on the table at the origin.
    Trial {
        /// Gripper folder (with gripper.toml).
        #[arg(long)]
        gripper: PathBuf,
        /// Object folder (with object.toml) or mesh file.
        #[arg(long)]
        object: PathBuf,
        /// TCP position in the world, m: X,Y,Z.
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
        xyz: [f32; 3],
        /// TCP orientation, fixed-axis roll,pitch,yaw in radians (TCP z = approach).
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true, default_value = "3.14159265,0,0")]
        rpy: [f32; 3],
        /// Opening before closing, m (default: fully open).
        #[arg(long)]
        width: Option<f32>,
        /// Tugs after the hold (each 0.5 s at 1 g of the object's weight).
        #[arg(long, default_value_t = 0)]
        tugs: usize,
        /// Shake the hand after the hold.
        #[arg(long)]
        shake: bool,
        /// Seed of the trial's random choices.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print the outcome as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Validate a gripper or object folder (or a bare URDF or mesh) and print what was found.
    Check {
        /// The folder or file.
        path: PathBuf,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Render one labelled view of an object standing on the table: PLY, NPZ, depth PNG or
    /// heat-map PNG, by the extension of --out.
    Render {
        /// Object folder (with object.toml) or mesh file.
        #[arg(long)]
        object: PathBuf,
        /// Camera centre X,Y,Z (default: 0.5 m away, 30 degrees above the table).
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
        eye: Option<[f32; 3]>,
        /// Look-at point X,Y,Z (default: the object's centre).
        #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
        target: Option<[f32; 3]>,
        /// Image width, pixels.
        #[arg(long, default_value_t = 640)]
        width: u32,
        /// Image height, pixels.
        #[arg(long, default_value_t = 480)]
        height: u32,
        /// Vertical field of view, degrees.
        #[arg(long = "fov-y", default_value_t = graspbed::sensor::camera::DEFAULT_FOV_Y_DEG)]
        fov_y: f32,
        /// Depth noise preset: none, gaussian or kinect.
        #[arg(long, default_value = "none", value_parser = parse_noise)]
        noise: DepthNoise,
        /// Points in a written cloud.
        #[arg(long, default_value_t = 2048)]
        points: usize,
        /// Label painted by a heat-map PNG (default: the object's first).
        #[arg(long, value_parser = parse_label)]
        label: Option<Affordance>,
        /// Seed of the noise and the sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output: .ply, .npz, .png (heat map) or .depth.png.
        #[arg(long)]
        out: PathBuf,
    },
    /// Generate a synthetic partial-view dataset in the 3D AffordanceNet layout.
    Gen {
        /// Object folders, or folders of them.
        #[arg(long, num_args = 1.., required = true)]
        objects: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Camera views per pose.
        #[arg(long, default_value_t = 8)]
        views: usize,
        /// Random stable poses per instance.
        #[arg(long, default_value_t = 2)]
        poses: usize,
        /// Points per cloud.
        #[arg(long, default_value_t = 2048)]
        points: usize,
        /// Depth noise preset: none, gaussian or kinect.
        #[arg(long, default_value = "kinect", value_parser = parse_noise)]
        noise: DepthNoise,
        /// Base seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// seen (8:1:1 over all instances) or unseen (mug, knife, scissors only in test).
        #[arg(long, default_value = "seen", value_parser = parse_split)]
        split: Split,
        /// This process's shard I/N (default: from SLURM_ARRAY_TASK_ID/COUNT or
        /// JOB_COMPLETION_INDEX with GRASPBED_SHARDS, else the whole job).
        #[arg(long, value_parser = Shard::parse)]
        shard: Option<Shard>,
        /// Image width, pixels.
        #[arg(long, default_value_t = 320)]
        width: u32,
        /// Image height, pixels.
        #[arg(long, default_value_t = 240)]
        height: u32,
    },
    /// Merge the shard folders of a sharded `gen` run into one dataset.
    GenMerge {
        /// Shard folders.
        #[arg(num_args = 1.., required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder (default: the first shard folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run an affordance model over a generated dataset and score it with the benchmark's
    /// metrics (PAVLM's table: full shape and partial; mAP, AUC, aIoU, MSE x100).
    EvalAffordance {
        /// Model SPEC: oracle, uniform, random, geometric, learned, learned:PATH,
        /// external:PROGRAM ARG..., http://HOST:PORT/PATH or onnx:PATH (docs/model-protocol.md).
        #[arg(long)]
        model: String,
        /// A `graspbed gen` folder.
        #[arg(long)]
        data: PathBuf,
        /// test, val or train.
        #[arg(long, default_value = "test", value_parser = parse_part)]
        split: Part,
        /// Also write the report as JSON (fractions).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Train the built-in learned model (PAVLM-lite) on a `graspbed gen` folder; writes the
    /// best epoch's weights (by validation mAP) as safetensors.
    Train {
        /// A `graspbed gen` folder (train and val parts are read).
        #[arg(long)]
        data: PathBuf,
        /// The weights file to write (checkpointed atomically after improving epochs).
        #[arg(long)]
        out: PathBuf,
        /// Epochs.
        #[arg(long, default_value_t = 20)]
        epochs: usize,
        /// Seed of the initialisation and of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Visit every full shape this many times per epoch (each with its own rotation and
        /// point subset): a dataset holds one full shape per 32 partial views.
        #[arg(long, default_value_t = 1)]
        full_repeats: usize,
        /// Tilt each full shape by up to this many degrees off the vertical (in a random
        /// direction, then turn it about z) when it is visited; partial views are only turned
        /// about z, as the camera sees objects upright in their stable poses.
        #[arg(long, default_value_t = 0.0)]
        full_tilt: f32,
    },
    /// Resolve instructions to affordance labels: one JSON object per text.
    Resolve {
        /// The texts.
        #[arg(required = true)]
        texts: Vec<String>,
        /// Extra phrasings, one `label<TAB>phrase` per line.
        #[arg(long)]
        phrasings: Option<PathBuf>,
    },
    /// Run scenario files (or folders of them): the closed loop of camera, model, policy and
    /// physics per trial, judged against each scenario's [expect] block. Exits non-zero when
    /// an expectation fails.
    Run {
        /// Scenario files or folders of them.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Trials per scenario (default: each scenario's own).
        #[arg(long)]
        trials: Option<usize>,
        /// Seed (default: each scenario's own).
        #[arg(long)]
        seed: Option<u64>,
        /// Model SPEC instead of the scenarios' (expectations are then not judged).
        #[arg(long)]
        model: Option<String>,
        /// Policy instead of the scenarios': centroid, random, antipodal, affordance.
        #[arg(long)]
        policy: Option<String>,
        /// Report folder: report.json, summary.md, pictures.
        #[arg(long, default_value = "graspbed-report")]
        out: PathBuf,
        /// Also write JUnit XML here.
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Skip the pictures.
        #[arg(long)]
        no_pictures: bool,
    },
    /// Compare policies (and models) on scenarios: every cell runs the same seeded trials;
    /// prints a table per scenario and overall with Wilson 95% intervals and writes CSV,
    /// JSON, Markdown and bar charts.
    Compare {
        /// Scenario files or folders of them.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Policies, comma separated: centroid, random, antipodal, affordance.
        #[arg(long, value_delimiter = ',', required = true)]
        policies: Vec<String>,
        /// Model SPECs, comma separated (default: each scenario's own).
        #[arg(long, value_delimiter = ',')]
        models: Vec<String>,
        /// Trials per (scenario, policy, model) cell.
        #[arg(long, default_value_t = run::compare::DEFAULT_TRIALS)]
        trials: usize,
        /// Output folder.
        #[arg(long, default_value = "graspbed-compare")]
        out: PathBuf,
        /// This process's shard I/N (default: from SLURM_ARRAY_TASK_ID/COUNT or
        /// JOB_COMPLETION_INDEX with GRASPBED_SHARDS, else the whole job). A shard writes its
        /// share; join the shares with `graspbed compare-merge`.
        #[arg(long, value_parser = Shard::parse)]
        shard: Option<Shard>,
    },
    /// Join the shards of a sharded `compare` into its tables, CSV, JSON, Markdown and charts.
    CompareMerge {
        /// Shard files or the folders holding them.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "graspbed-compare")]
        out: PathBuf,
    },
    /// The benchmark's metrics (mAP, AUC, aIoU, MSE) of predictions in a JSON file
    /// {"gt": [[...]], "pred": [[...]], "labels": [...]}, one row per sample.
    Metrics {
        /// The JSON file.
        file: PathBuf,
        /// aIoU thresholds: 20 (the released code's linspace(0, 1, 20)) or 100 (the paper's).
        #[arg(long, default_value_t = 20, value_parser = parse_thresholds)]
        aiou_thresholds: u32,
    },
    /// Object assets.
    Objects {
        #[command(subcommand)]
        command: ObjectsCommand,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
}

#[derive(Subcommand)]
enum ObjectsCommand {
    /// Generate procedural objects with affordance labels for every shipped family.
    Generate {
        /// Output folder (one sub-folder per object).
        #[arg(long)]
        out: PathBuf,
        /// Seed; the same seed gives byte-identical files.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Instances per category.
        #[arg(long, default_value_t = 3)]
        per_category: usize,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Ray casting of 640x480 frames: (a) a ~50k-triangle object filling the frame and (b) a
    /// shipped mug on the table, on 1 and N threads.
    Render {
        /// Frames per measurement.
        #[arg(long, default_value_t = 20)]
        frames: usize,
        /// Threads of the parallel run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop trials of a scenario (render, model, policy, physics, scoring): the
    /// testbed's overhead per trial without the model's time, on 1 and N threads.
    Loop {
        /// The scenario.
        #[arg(long, default_value = "scenarios/mug_handle.toml")]
        scenario: PathBuf,
        /// Trials per thread count.
        #[arg(long, default_value_t = 40)]
        trials: usize,
        /// Threads of the parallel run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Look with only the scenario's first N cameras (default: all of them).
        #[arg(long)]
        views: Option<usize>,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// One full trial (3.75 s at 240 Hz) of a gripper on a 0.1 kg cylinder, on 1 and N threads.
    Trial {
        /// Gripper folder.
        #[arg(long, default_value = "robots/franka_like")]
        gripper: PathBuf,
        /// Trials per thread count.
        #[arg(long, default_value_t = 30)]
        trials: usize,
        /// Threads of the parallel run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Appends a formatted line to the output buffer (written once, at the end, so a closed pipe
/// such as `graspbed check ... | head` ends quietly instead of panicking).
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

macro_rules! out_str {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = write!($out, $($arg)*);
    }};
}

fn parse_part(s: &str) -> Result<Part, String> {
    Part::ALL
        .into_iter()
        .find(|p| p.name() == s)
        .ok_or_else(|| format!("`{s}` is not a split part (train, val, test)"))
}

fn parse_thresholds(s: &str) -> Result<u32, String> {
    match s {
        "20" => Ok(20),
        "100" => Ok(100),
        _ => Err(format!(
            "`{s}`: aIoU uses 20 (the released code) or 100 (the paper) thresholds"
        )),
    }
}

fn parse_noise(s: &str) -> Result<DepthNoise, String> {
    DepthNoise::preset(s)
        .ok_or_else(|| format!("`{s}` is not a noise preset (none, gaussian, kinect)"))
}

fn parse_label(s: &str) -> Result<Affordance, String> {
    s.parse::<Affordance>().map_err(|e| e.to_string())
}

fn parse_split(s: &str) -> Result<Split, String> {
    match s {
        "seen" => Ok(Split::Seen),
        "unseen" => Ok(Split::Unseen),
        _ => Err(format!("`{s}` is not a split (seen, unseen)")),
    }
}

fn parse_triple(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected three comma-separated numbers, got `{s}`"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse::<f32>()
            .map_err(|_| format!("`{p}` is not a number"))?;
        if !o.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
    }
    Ok(out)
}

fn print_outcome(out: &mut String, outcome: &TrialOutcome, json: bool) -> Result<()> {
    if json {
        outln!(out, "{}", serde_json::to_string_pretty(outcome)?);
        return Ok(());
    }
    match outcome.cause {
        None => outln!(out, "success: held through {:?}", outcome.phase),
        Some(cause) => outln!(out, "failure: {cause} (during {:?})", outcome.phase),
    }
    outln!(
        out,
        "  object rose {:.4} m, slipped {:.4} m and {:.2} deg relative to the hand; {} steps ({:.2} s simulated)",
        outcome.lift_m,
        outcome.slip_m,
        outcome.slip_rotation_rad.to_degrees(),
        outcome.steps,
        outcome.sim_time_s
    );
    outln!(
        out,
        "  {} finger contacts at the end of the hold:",
        outcome.contacts.len()
    );
    for c in &outcome.contacts {
        outln!(
            out,
            "    {:<20} at [{:+.4}, {:+.4}, {:+.4}] (object frame), normal force {:.2} N",
            c.finger_link,
            c.point[0],
            c.point[1],
            c.point[2],
            c.normal_force
        );
    }
    Ok(())
}

fn run(cli: Cli, text: &mut String) -> Result<()> {
    let out = text;
    match cli.command {
        Command::Demo {
            json,
            trials,
            out: dir,
        } => {
            let demo = run::demo::run_demo(
                trials,
                &dir,
                std::io::IsTerminal::is_terminal(&std::io::stderr()),
            )
            .context("the demo failed")?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&demo)?);
                return Ok(());
            }
            outln!(
                out,
                "graspbed demo: {} ({} trials per cell): policies {} x models {}",
                demo.scenario.display(),
                trials,
                run::demo::DEMO_POLICIES.join(", "),
                run::demo::DEMO_MODELS.join(", ")
            );
            outln!(out, "{}", demo.comparison.table());
            outln!(
                out,
                "report: {}/compare.md (CSV, JSON and charts beside it)",
                demo.out.display()
            );
            for p in &demo.pictures {
                outln!(out, "picture: {}/{p}", demo.out.display());
            }
            Ok(())
        }
        Command::Trial {
            gripper,
            object,
            xyz,
            rpy,
            width,
            tugs,
            shake,
            seed,
            json,
        } => {
            if let Some(w) = width
                && !(w.is_finite() && w > 0.0)
            {
                bail!("--width must be a positive number of metres, got {w}");
            }
            let grasp = Grasp {
                tcp: Pose::from_parts(Vector::from(xyz), rotation_from_rpy(rpy)),
                width,
            };
            let config = TrialConfig {
                disturbances: Disturbances {
                    tugs,
                    shake,
                    ..Disturbances::default()
                },
                ..TrialConfig::default()
            };
            let outcome = run::trial_on_table(&gripper, &object, &grasp, &config, seed)?;
            print_outcome(out, &outcome, json)
        }
        Command::Render {
            object,
            eye,
            target,
            width,
            height,
            fov_y,
            noise,
            points,
            label,
            seed,
            out: file,
        } => {
            let options = run::render::RenderOptions {
                eye,
                target,
                width,
                height,
                fov_y_deg: fov_y,
                noise,
                points,
                label,
                seed,
            };
            let summary = run::render::render_object(&object, &options, &file)?;
            outln!(
                out,
                "wrote {} ({} object pixels{})",
                summary.out.display(),
                summary.object_pixels,
                if summary.points > 0 {
                    format!(", {} points", summary.points)
                } else {
                    String::new()
                }
            );
            Ok(())
        }
        Command::Gen {
            objects,
            out: folder,
            views,
            poses,
            points,
            noise,
            seed,
            split,
            shard,
            width,
            height,
        } => {
            let shard = match shard {
                Some(s) => s,
                None => Shard::from_env(|k| std::env::var(k).ok())
                    .map_err(anyhow::Error::msg)?
                    .unwrap_or(Shard::ALL),
            };
            let options = GenOptions {
                objects,
                out: folder.clone(),
                views,
                poses,
                points,
                noise,
                seed,
                split,
                shard,
                width,
                height,
                ..GenOptions::default()
            };
            let bar = indicatif::ProgressBar::new(0);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} samples {per_sec} eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let report = run::dataset::generate(&options, &|done, total| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            })?;
            bar.finish_and_clear();
            outln!(
                out,
                "shard {}/{}: {} instances, {} samples written, {} already there, {} views dropped (object out of sight) -> {}",
                shard.index,
                shard.count,
                report.instances,
                report.written,
                report.skipped,
                report.dropped_views,
                folder.display()
            );
            if shard.count > 1 {
                outln!(
                    out,
                    "sharded run: join the shard folders with `graspbed gen-merge DIR...`"
                );
            }
            for f in &report.failed {
                eprintln!(
                    "error: {} ({}) crashed, {} sample(s) not written: {}",
                    f.shape_id, f.job, f.missing, f.message
                );
            }
            if report.failed.is_empty() {
                Ok(())
            } else {
                Err(anyhow::anyhow!(
                    "{} job(s) crashed (listed above); every other sample was written and merged",
                    report.failed.len()
                ))
            }
        }
        Command::GenMerge { dirs, out: target } => {
            let target = target.unwrap_or_else(|| dirs[0].clone());
            run::dataset::merge(&target, &dirs)?;
            outln!(
                out,
                "merged {} folder(s) into {}",
                dirs.len(),
                target.display()
            );
            Ok(())
        }
        Command::EvalAffordance {
            model,
            data,
            split,
            out: file,
        } => {
            let model = graspbed::affordance::model::Model::from_spec(&model)?;
            let bar = indicatif::ProgressBar::new(0);
            let report = run::eval::eval_affordance(&model, &data, split, &|done, total| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            })?;
            bar.finish_and_clear();
            if let Some(file) = file {
                graspbed::io::write_atomic(
                    &file,
                    serde_json::to_string_pretty(&report)?.as_bytes(),
                )
                .with_context(|| format!("writing {}", file.display()))?;
            }
            out_str!(out, "{}", report.to_table());
            Ok(())
        }
        Command::Train {
            data,
            out: file,
            epochs,
            seed,
            full_repeats,
            full_tilt,
        } => {
            let args = run::train::TrainArgs {
                data,
                out: file,
                epochs,
                seed,
                full_repeats,
                full_tilt_deg: full_tilt,
                show_progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            out_str!(out, "{}", run::train::run_train(&args)?);
            Ok(())
        }
        Command::Resolve { texts, phrasings } => {
            let mut resolver = graspbed::affordance::instruction::Resolver::new();
            if let Some(file) = phrasings {
                resolver = resolver
                    .with_phrasings_file(&file)
                    .map_err(anyhow::Error::msg)?;
            }
            for text in texts {
                outln!(out, "{}", serde_json::to_string(&resolver.resolve(&text))?);
            }
            Ok(())
        }
        Command::Run {
            scenarios,
            trials,
            seed,
            model,
            policy,
            out: dir,
            junit,
            no_pictures,
        } => {
            let files = run::scenario::scenario_files(&scenarios)?;
            let options = run::runner::RunOptions {
                trials,
                seed,
                model,
                policy,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let report = run::runner::run_and_write(&files, &options, &dir, !no_pictures)?;
            if let Some(j) = junit {
                report.write_junit(&j)?;
            }
            outln!(out, "{}", report.table());
            outln!(out, "report: {}", dir.join("report.json").display());
            let failed: Vec<&str> = report
                .scenarios
                .iter()
                .filter(|s| !s.passed())
                .map(|s| s.name.as_str())
                .collect();
            if !failed.is_empty() {
                let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), out.as_bytes());
                out.clear();
                bail!(
                    "{} scenario(s) failed their expectations: {}",
                    failed.len(),
                    failed.join(", ")
                );
            }
            Ok(())
        }
        Command::Compare {
            scenarios,
            policies,
            models,
            trials,
            out: dir,
            shard,
        } => {
            let shard = match shard {
                Some(s) => Some(s),
                None => Shard::from_env(|k| std::env::var(k).ok()).map_err(anyhow::Error::msg)?,
            }
            .filter(|s| s.count > 1);
            let options = run::compare::CompareOptions {
                scenarios: run::scenario::scenario_files(&scenarios)?,
                policies,
                models,
                trials,
                shard,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let part = run::compare::run_comparison(&options)?;
            if shard.is_some() {
                let file = run::compare::write_part(&part, &dir)?;
                outln!(
                    out,
                    "shard {}/{} written to {}: join the shards with `graspbed compare-merge {}`",
                    part.shard[0],
                    part.shard[1],
                    file.display(),
                    dir.display()
                );
                return Ok(());
            }
            write_comparison(out, &run::compare::Comparison::of(&part), &dir)
        }
        Command::CompareMerge { shards, out: dir } => {
            let parts = run::compare::shard_files(&shards)?
                .iter()
                .map(|f| run::compare::read_part(f))
                .collect::<Result<Vec<_>, _>>()?;
            let merged = run::compare::merge_parts(&parts)?;
            write_comparison(out, &run::compare::Comparison::of(&merged), &dir)
        }
        Command::Metrics {
            file,
            aiou_thresholds,
        } => {
            let report = run::metrics::metrics_file(&file, aiou_thresholds == 100)?;
            outln!(out, "{}", serde_json::to_string_pretty(&report)?);
            Ok(())
        }
        Command::Check { path, json } => {
            let report = run::check::check(&path)?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&report)?);
            } else {
                out_str!(out, "{}", report.to_text());
            }
            Ok(())
        }
        Command::Objects {
            command:
                ObjectsCommand::Generate {
                    out: folder,
                    seed,
                    per_category,
                },
        } => {
            let written = procedural::generate_all(&folder, seed, per_category)
                .with_context(|| format!("generating objects into {}", folder.display()))?;
            outln!(
                out,
                "wrote {} objects to {}",
                written.len(),
                folder.display()
            );
            Ok(())
        }
        Command::Bench {
            command:
                BenchCommand::Render {
                    frames,
                    threads,
                    json,
                },
        } => {
            if frames == 0 || threads == 0 {
                bail!("--frames and --threads must be at least 1");
            }
            let results = run::bench::bench_render(frames, threads)?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&results)?);
            } else {
                for r in &results {
                    outln!(
                        out,
                        "{}: {} rays, {} hits: {:.1} Mrays/s on 1 thread, {:.1} on {} ({:.1} ms BVH build)",
                        r.scene,
                        r.rays,
                        r.hits,
                        r.mrays_per_s_1_thread,
                        r.mrays_per_s_n_threads,
                        r.threads,
                        r.build_ms
                    );
                }
            }
            Ok(())
        }
        Command::Bench {
            command:
                BenchCommand::Loop {
                    scenario,
                    trials,
                    threads,
                    views,
                    json,
                },
        } => {
            if trials == 0 || threads == 0 || views == Some(0) {
                bail!("--trials, --threads and --views must be at least 1");
            }
            let b = run::bench::bench_loop(&scenario, trials, threads, views)?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&b)?);
            } else {
                outln!(
                    out,
                    "loop benchmark: {} ({} trials, {} views)\n  overhead per trial on 1 thread: {:.1} ms median (render {:.1}, plan {:.1}, physics {:.1})\n  {:.1} trials/s on 1 thread, {:.1} on {} ({:.2}x)",
                    b.scenario,
                    b.trials,
                    b.views,
                    b.median_overhead_ms_1_thread,
                    b.median_render_ms,
                    b.median_plan_ms,
                    b.median_physics_ms,
                    b.trials_per_s_1_thread,
                    b.trials_per_s_n_threads,
                    b.threads,
                    b.speedup
                );
            }
            Ok(())
        }
        Command::Bench {
            command:
                BenchCommand::Trial {
                    gripper,
                    trials,
                    threads,
                    json,
                },
        } => {
            if trials == 0 || threads == 0 {
                bail!("--trials and --threads must be at least 1");
            }
            let gripper = Arc::new(GripperAsset::load(&gripper)?);
            let b = run::bench::bench_trial(&gripper, trials, threads)?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&b)?);
            } else {
                outln!(
                    out,
                    "trial benchmark: {} ({} steps per trial, held: {})",
                    gripper.name,
                    b.steps_per_trial,
                    b.held
                );
                outln!(
                    out,
                    "  1 thread:  median {:.2} ms/trial (min {:.2}), {:.0} steps/s, {:.1} trials/s",
                    b.median_ms_1_thread,
                    b.min_ms_1_thread,
                    b.steps_per_s_1_thread,
                    b.trials_per_s_1_thread
                );
                outln!(
                    out,
                    "  {} threads: {:.1} trials/s = {:.2}x one thread",
                    b.threads,
                    b.trials_per_s_n_threads,
                    b.speedup
                );
            }
            Ok(())
        }
    }
}

/// Writes a comparison's files into `dir` and prints its tables.
fn write_comparison(
    out: &mut String,
    c: &run::compare::Comparison,
    dir: &std::path::Path,
) -> Result<()> {
    c.write_dir(dir)?;
    outln!(out, "{}", c.table());
    outln!(
        out,
        "written: {}/compare.{{csv,json,md}}, task_success.png, success.png",
        dir.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let mut out = String::new();
    let result = run(Cli::parse(), &mut out);
    // A reader that went away (a closed pipe) is not an error of ours.
    let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), out.as_bytes());
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("graspbed: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
