//! The data verbs: `render`, `gen`, `gen-merge`, `eval-affordance`, `train`, `metrics` and
//! `objects generate`.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use super::line;
use super::progress::Bar;
use crate::affordance::metrics::IouThresholds;
use crate::asset::pose::Triple;
use crate::asset::{Affordance, Want, arg_path};
use crate::data::dataset::{Format, GenOptions, Part, Split};
use crate::sensor::DepthNoise;
use crate::shard::Shard;

/// `graspbed render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Object folder (with object.toml) or mesh file.
    #[arg(long)]
    object: PathBuf,
    /// Camera centre X,Y,Z (default: 0.5 m away, 30 degrees above the table).
    #[arg(long, allow_hyphen_values = true)]
    eye: Option<Triple>,
    /// Look-at point X,Y,Z (default: the object's centre).
    #[arg(long, allow_hyphen_values = true)]
    target: Option<Triple>,
    /// Image width, pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Vertical field of view, degrees.
    #[arg(long = "fov-y", default_value_t = crate::sensor::camera::DEFAULT_FOV_Y_DEG)]
    fov_y: f32,
    /// Depth noise preset: none, gaussian or kinect.
    #[arg(long, default_value = "none")]
    noise: DepthNoise,
    /// Points in a written cloud.
    #[arg(long, default_value_t = 2048)]
    points: usize,
    /// Label painted by a heat-map PNG (default: the object's first).
    #[arg(long)]
    label: Option<Affordance>,
    /// Seed of the noise and the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output: .ply, .npz, .png (heat map) or .depth.png.
    #[arg(long)]
    out: PathBuf,
}

pub fn render(a: RenderArgs, out: &mut String) -> anyhow::Result<()> {
    let options = crate::data::render::RenderOptions {
        eye: a.eye.map(|t| t.0),
        target: a.target.map(|t| t.0),
        width: a.width,
        height: a.height,
        fov_y_deg: a.fov_y,
        noise: a.noise,
        points: a.points,
        label: a.label,
        seed: a.seed,
    };
    let object = arg_path(&a.object, Want::FolderWithOrFile("object.toml"));
    let summary = crate::data::render::render_object(&object, &options, &a.out)?;
    line(out, summary);
    Ok(())
}

/// `graspbed gen`.
#[derive(Args)]
pub struct GenArgs {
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
    #[arg(long, default_value = "kinect")]
    noise: DepthNoise,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// seen (8:1:1 over all instances) or unseen (mug, knife, scissors only in test).
    #[arg(long, default_value = "seen")]
    split: Split,
    /// This process's shard I/N (default: from SLURM_ARRAY_TASK_ID/COUNT or
    /// JOB_COMPLETION_INDEX with GRASPBED_SHARDS, else the whole job).
    #[arg(long)]
    shard: Option<Shard>,
    /// Image width, pixels.
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 240)]
    height: u32,
    /// Dataset layout: affordancenet (3D AffordanceNet's pickles and PAVLM's JSONL), laso
    /// or openad (docs/dataset.md).
    #[arg(long, default_value = "affordancenet")]
    format: Format,
}

pub fn gen_dataset(a: GenArgs, out: &mut String) -> anyhow::Result<()> {
    let shard = Shard::resolve(a.shard).map_err(anyhow::Error::msg)?;
    let objects = a.objects.iter().map(|p| arg_path(p, Want::Any)).collect();
    let options = GenOptions {
        objects,
        out: a.out.clone(),
        views: a.views,
        poses: a.poses,
        points: a.points,
        noise: a.noise,
        seed: a.seed,
        split: a.split,
        shard,
        width: a.width,
        height: a.height,
        format: a.format,
        ..GenOptions::default()
    };
    let report = crate::data::dataset::generate(&options, &Bar::new("samples"))?;
    line(out, report.to_text(shard, &a.out));
    for f in &report.failed {
        eprintln!("error: {f}");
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

/// `graspbed gen-merge`.
#[derive(Args)]
pub struct GenMergeArgs {
    /// Shard folders.
    #[arg(num_args = 1.., required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder (default: the first shard folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Dataset layout: affordancenet, laso or openad (as `gen --format`).
    #[arg(long, default_value = "affordancenet")]
    format: Format,
    /// The shards' `gen --seed`: seeds what a layout draws (LASO's question order).
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn gen_merge(a: GenMergeArgs, out: &mut String) -> anyhow::Result<()> {
    let target = a.out.unwrap_or_else(|| a.dirs[0].clone());
    crate::data::dataset::merge(&target, &a.dirs, a.format, a.seed)?;
    line(
        out,
        format!(
            "merged {} folder(s) into {}",
            a.dirs.len(),
            target.display()
        ),
    );
    Ok(())
}

/// `graspbed eval-affordance`.
#[derive(Args)]
pub struct EvalArgs {
    /// Model SPEC: oracle, uniform, random, geometric, learned, learned:PATH,
    /// external:PROGRAM ARG..., http://HOST:PORT/PATH, https://HOST:PORT/PATH or onnx:PATH
    /// (docs/model-protocol.md).
    #[arg(long)]
    model: String,
    /// A `graspbed gen` folder.
    #[arg(long)]
    data: PathBuf,
    /// test, val or train.
    #[arg(long, default_value = "test")]
    split: Part,
    /// Also write the report as JSON (fractions).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn eval(a: EvalArgs, out: &mut String) -> anyhow::Result<()> {
    let model = crate::affordance::model::Model::from_spec(&a.model)?;
    let report =
        crate::data::eval::eval_affordance(&model, &a.data, a.split, &Bar::new("predictions"))?;
    if let Some(file) = a.out {
        crate::io::write_atomic(&file, serde_json::to_string_pretty(&report)?.as_bytes())
            .with_context(|| format!("writing {}", file.display()))?;
    }
    out.push_str(&report.to_table());
    Ok(())
}

/// `graspbed train`.
#[derive(Args)]
pub struct TrainCommandArgs {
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
}

pub fn train(a: TrainCommandArgs, out: &mut String) -> anyhow::Result<()> {
    let args = crate::data::train::TrainArgs {
        data: a.data,
        out: a.out,
        epochs: a.epochs,
        seed: a.seed,
        full_repeats: a.full_repeats,
        full_tilt_deg: a.full_tilt,
    };
    out.push_str(&crate::data::train::run_train(&args, &Bar::new("steps"))?);
    Ok(())
}

/// `graspbed metrics`.
#[derive(Args)]
pub struct MetricsArgs {
    /// The JSON file.
    file: PathBuf,
    /// aIoU thresholds: 20 (the released code's linspace(0, 1, 20)) or 100 (the paper's).
    #[arg(long, default_value = "20")]
    aiou_thresholds: IouThresholds,
}

pub fn metrics(a: MetricsArgs, out: &mut String) -> anyhow::Result<()> {
    let report = crate::affordance::metrics_file::metrics_file(
        &a.file,
        a.aiou_thresholds == IouThresholds::Paper100,
    )?;
    line(out, serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// `graspbed objects ...`.
#[derive(Subcommand)]
pub enum ObjectsCommand {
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

pub fn objects(c: ObjectsCommand, out: &mut String) -> anyhow::Result<()> {
    let ObjectsCommand::Generate {
        out: folder,
        seed,
        per_category,
    } = c;
    let written = crate::asset::procedural::generate_all(&folder, seed, per_category)
        .with_context(|| format!("generating objects into {}", folder.display()))?;
    line(
        out,
        format!("wrote {} objects to {}", written.len(), folder.display()),
    );
    Ok(())
}
