//! `graspbed bench`: the cost of a trial, of ray casting, of a closed-loop trial and of
//! resolving an instruction.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Subcommand;

use super::line;
use crate::asset::{GripperAsset, Want, arg_path};
use crate::testbed::bench;

/// The benchmarks.
#[derive(Subcommand)]
pub enum BenchCommand {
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
    /// Clutter-removal rounds (scene drawn and settled, then observe, plan, grasp, remove
    /// until done) on 1 thread, each timed, then on N threads.
    Clutter {
        #[command(flatten)]
        round: super::clutter::RoundArgs,
        /// Rounds per thread count.
        #[arg(long, default_value_t = 20)]
        rounds: usize,
        /// Threads of the parallel run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// The instruction resolver: time per instruction over a labelled file's texts (one
    /// thread, the resolver built once; with --text-encoder, the semantic one, every text
    /// embedded afresh).
    Resolve {
        /// The texts, one `label<TAB>text` per line.
        #[arg(long, default_value = "tests/data/instructions/tuning.tsv")]
        file: PathBuf,
        /// Passes over the file (default 50; 3 with a text encoder).
        #[arg(long)]
        passes: Option<usize>,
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

pub fn bench(c: BenchCommand, out: &mut String) -> anyhow::Result<()> {
    match c {
        BenchCommand::Render {
            frames,
            threads,
            json,
        } => {
            let results = bench::bench_render(frames, threads)?;
            if json {
                line(out, serde_json::to_string_pretty(&results)?);
            } else {
                results.iter().for_each(|r| line(out, r));
            }
        }
        BenchCommand::Loop {
            scenario,
            trials,
            threads,
            views,
            json,
        } => {
            let scenario = arg_path(&scenario, Want::File);
            let b = bench::bench_loop(&scenario, trials, threads, views)?;
            if json {
                line(out, serde_json::to_string_pretty(&b)?);
            } else {
                line(out, b);
            }
        }
        BenchCommand::Clutter {
            round,
            rounds,
            threads,
            json,
        } => {
            let b = bench::bench_clutter(round.options(rounds)?, threads)?;
            if json {
                line(out, serde_json::to_string_pretty(&b)?);
            } else {
                line(out, b);
            }
        }
        BenchCommand::Resolve { file, passes, json } => {
            let texts: Vec<String> = crate::affordance::instruction::read_labelled(&file)?
                .into_iter()
                .map(|l| l.text)
                .collect();
            let b = bench::bench_resolve(&texts, passes)?;
            if json {
                line(out, serde_json::to_string_pretty(&b)?);
            } else {
                line(out, b.to_text(&file.display().to_string()));
            }
        }
        BenchCommand::Trial {
            gripper,
            trials,
            threads,
            json,
        } => {
            let gripper = arg_path(&gripper, Want::FolderWith("gripper.toml"));
            let gripper = Arc::new(GripperAsset::load(&gripper)?);
            let b = bench::bench_trial(&gripper, trials, threads)?;
            if json {
                line(out, serde_json::to_string_pretty(&b)?);
            } else {
                line(out, b.to_text(&gripper.name));
            }
        }
    }
    Ok(())
}
