//! The `graspbed` command line as a library: argument structs (clap) and one function per
//! verb, each a thin layer over a library call that returns a value whose text the library
//! owns. [`main`] is the whole program: the binary and the Python wheel's console script both
//! call it, so every installation has the same command.

mod annotate;
mod assets;
mod bench;
mod clutter;
mod data;
mod gripper;
mod loop_verbs;
pub mod progress;
mod single;

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The command line.
#[derive(Parser)]
#[command(
    name = "graspbed",
    version,
    about = "Simulation-in-the-loop grasp testbed for language-conditioned affordance models"
)]
pub struct Cli {
    /// An asset folder (robots/, objects/, scenarios/, models/) searched after the working
    /// folder and before graspbed's embedded assets (default: $GRASPBED_HOME).
    #[arg(long, global = true, value_name = "DIR")]
    pub assets: Option<PathBuf>,
    /// A sentence-embedding model directory (a MiniLM-class BERT: config.json,
    /// tokenizer.json, model.safetensors) that makes the instruction resolver semantic, for
    /// every verb that resolves free text (default: $GRASPBED_TEXT_ENCODER). Needs the
    /// `text-encoder` cargo feature; nothing is downloaded.
    #[arg(long, global = true, value_name = "DIR")]
    pub text_encoder: Option<PathBuf>,
    /// The verb.
    #[command(subcommand)]
    pub command: Command,
}

/// The verbs.
#[derive(Subcommand)]
pub enum Command {
    /// Run the main job on embedded defaults: the shipped mug-handle scenario, comparing the
    /// affordance and antipodal policies with the oracle and geometric models.
    Demo(loop_verbs::DemoArgs),
    /// Execute one physical grasp of an object resting on the table at the origin.
    Trial(single::TrialArgs),
    /// Validate a gripper or object folder (or a bare URDF or mesh) and print what was found.
    Check(single::CheckArgs),
    /// Render one labelled view of an object standing on the table: PLY, NPZ, depth PNG or
    /// heat-map PNG, by the extension of --out.
    Render(data::RenderArgs),
    /// Generate a synthetic partial-view dataset in the 3D AffordanceNet layout.
    Gen(data::GenArgs),
    /// Merge the shard folders of a sharded `gen` run into one dataset.
    GenMerge(data::GenMergeArgs),
    /// Run an affordance model over a generated dataset and score it with the benchmark's
    /// metrics (PAVLM's table: full shape and partial; mAP, AUC, aIoU, MSE x100).
    EvalAffordance(data::EvalArgs),
    /// Train the built-in learned model (PAVLM-lite) on a `graspbed gen` folder; writes the
    /// best epoch's weights (by validation mAP) as safetensors.
    Train(data::TrainCommandArgs),
    /// Resolve instructions to affordance labels: one JSON object per text.
    Resolve(single::ResolveArgs),
    /// Run scenario files (or folders of them): the closed loop of camera, model, policy and
    /// physics per trial, judged against each scenario's [expect] block. Exits non-zero when
    /// an expectation fails.
    Run(loop_verbs::RunArgs),
    /// Compare policies (and models) on scenarios: every cell runs the same seeded trials;
    /// prints a table per scenario and overall with Wilson 95% intervals and writes CSV,
    /// JSON, Markdown and bar charts.
    Compare(loop_verbs::CompareArgs),
    /// Join the shards of a sharded `compare` into its tables, CSV, JSON, Markdown and charts.
    CompareMerge(loop_verbs::CompareMergeArgs),
    /// Clutter removal (VGN/GIGA protocol, optionally with an instruction): rounds of a pile
    /// or packed scene cleared grasp by grasp; grasp success, declutter (and task success)
    /// rates with Wilson 95% intervals, grasps.csv, rounds.csv, summary.md and summary.json.
    Clutter(clutter::ClutterArgs),
    /// Join the shards of a sharded `clutter` run into the files an unsharded run writes.
    ClutterMerge(clutter::ClutterMergeArgs),
    /// The benchmark's metrics (mAP, AUC, aIoU, MSE) of predictions in a JSON file
    /// {"gt": [[...]], "pred": [[...]], "labels": [...]}, one row per sample.
    Metrics(data::MetricsArgs),
    /// Object assets.
    Objects {
        /// What to do with them.
        #[command(subcommand)]
        command: data::ObjectsCommand,
    },
    /// Grippers: `gripper init URDF` proposes a gripper.toml from a URDF alone.
    Gripper {
        /// What to do.
        #[command(subcommand)]
        command: gripper::GripperCommand,
    },
    /// The assets embedded in this binary (grippers, objects, scenarios, weights).
    Assets {
        /// What to do with them.
        #[command(subcommand)]
        command: assets::AssetsCommand,
    },
    /// Write a labelled object folder from a mesh without labels: labels transferred from a
    /// labelled cloud of the same shape (a graspbed NPZ, a labelled PLY, or an entry of a 3D
    /// AffordanceNet .pkl), painted in simple volumes, or a model's scores.
    Annotate(annotate::AnnotateArgs),
    /// Write a starter project into DIR: a gripper, an object and a scenario that uses them.
    Init(assets::InitArgs),
    /// Benchmarks.
    Bench {
        /// Which.
        #[command(subcommand)]
        command: bench::BenchCommand,
    },
}

/// Runs the command line on `args` (the program name first, as `std::env::args_os` gives
/// them): parses, runs the verb, prints its output and returns the exit status. Errors are
/// printed as `graspbed: error: ...`; `--help` and `--version` print and return success.
pub fn main<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let mut out = String::new();
    let result = run(cli, &mut out);
    // The output is written once, at the end, so a reader that went away (a closed pipe such
    // as `graspbed check ... | head`) ends quietly instead of panicking.
    let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), out.as_bytes());
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("graspbed: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs a parsed command line, appending what it prints to `out`.
pub fn run(cli: Cli, out: &mut String) -> anyhow::Result<()> {
    if cli.assets.is_some() {
        crate::asset::locate::set_assets_dir(cli.assets.clone());
    }
    configure_text_encoder(&cli)?;
    match cli.command {
        Command::Demo(a) => loop_verbs::demo(a, out),
        Command::Trial(a) => single::trial(a, out),
        Command::Check(a) => single::check(a, out),
        Command::Render(a) => data::render(a, out),
        Command::Gen(a) => data::gen_dataset(a, out),
        Command::GenMerge(a) => data::gen_merge(a, out),
        Command::EvalAffordance(a) => data::eval(a, out),
        Command::Train(a) => data::train(a, out),
        Command::Resolve(a) => single::resolve(a, out),
        Command::Run(a) => loop_verbs::run_scenarios(a, out),
        Command::Compare(a) => loop_verbs::compare(a, out),
        Command::CompareMerge(a) => loop_verbs::compare_merge(a, out),
        Command::Clutter(a) => clutter::clutter(a, out),
        Command::ClutterMerge(a) => clutter::clutter_merge(a, out),
        Command::Metrics(a) => data::metrics(a, out),
        Command::Objects { command } => data::objects(command, out),
        Command::Gripper { command } => gripper::gripper(command, out),
        Command::Assets { command } => assets::assets(command, out),
        Command::Init(a) => assets::init(a, out),
        Command::Annotate(a) => annotate::annotate(a, out),
        Command::Bench { command } => bench::bench(command, out),
    }
}

/// Sets up the process's instruction resolver from `--text-encoder` or
/// $GRASPBED_TEXT_ENCODER (the flag wins). The verbs that resolve free text load the encoder
/// here, once, so a bad directory is an error before any work; the others never load it.
#[cfg(not(feature = "text-encoder"))]
fn configure_text_encoder(cli: &Cli) -> anyhow::Result<()> {
    use crate::affordance::instruction::{TEXT_ENCODER_ENV, text_encoder_from_env};
    let what = if cli.text_encoder.is_some() {
        "--text-encoder was given".to_string()
    } else if text_encoder_from_env().is_some() {
        format!("{TEXT_ENCODER_ENV} is set")
    } else {
        return Ok(());
    };
    anyhow::bail!(
        "{what}, but graspbed was built without the text-encoder feature; rebuild with --features text-encoder"
    )
}

/// [`configure_text_encoder`] with the feature: records the directory and, for the verbs
/// that resolve free text, loads it now.
#[cfg(feature = "text-encoder")]
fn configure_text_encoder(cli: &Cli) -> anyhow::Result<()> {
    use crate::affordance::instruction::{
        Resolver, TEXT_ENCODER_ENV, set_text_encoder, text_encoder_from_env,
    };
    let given = cli.text_encoder.clone();
    let from_env = given.is_none() && text_encoder_from_env().is_some();
    if given.is_none() && !from_env {
        return Ok(());
    }
    set_text_encoder(given);
    let resolves_text = matches!(
        cli.command,
        Command::Demo(_)
            | Command::Resolve(_)
            | Command::Run(_)
            | Command::Compare(_)
            | Command::Clutter(_)
            | Command::EvalAffordance(_)
            | Command::Train(_)
            | Command::Bench { .. }
    );
    if resolves_text {
        Resolver::try_configured().map_err(|e| {
            let source = if from_env {
                format!(" (from {TEXT_ENCODER_ENV})")
            } else {
                String::new()
            };
            anyhow::anyhow!("{e}{source}")
        })?;
    }
    Ok(())
}

/// Appends a line to a verb's output.
fn line(out: &mut String, text: impl std::fmt::Display) {
    use std::fmt::Write as _;
    let _ = writeln!(out, "{text}");
}
