//! `graspbed clutter` and `graspbed clutter-merge`: the clutter-removal benchmark.

use std::path::PathBuf;

use clap::Args;

use super::line;
use super::progress::Bar;
use crate::asset::{Want, arg_path};
use crate::shard::Shard;
use crate::testbed::clutter::{self, Clutter, ClutterOptions};

/// What both `graspbed clutter` and `graspbed bench clutter` take to make rounds.
#[derive(Args)]
pub struct RoundArgs {
    /// The object set: a folder of object folders and/or a set.toml listing them.
    #[arg(long, default_value = "objects/clutter")]
    objects: PathBuf,
    /// How objects are put on the table: pile or packed.
    #[arg(long, default_value = "pile")]
    scene: String,
    /// Objects drawn per round.
    #[arg(long, default_value_t = 5)]
    objects_per_round: usize,
    /// Policy: centroid, random, antipodal, affordance, or an outside planner's SPEC
    /// ("external:PROGRAM ARG...", http://HOST:PORT/PATH; docs/policy-protocol.md).
    #[arg(long, default_value = "antipodal")]
    policy: String,
    /// The run's seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

impl RoundArgs {
    /// The options of `rounds` rounds of these arguments (everything else at its default).
    pub fn options(self, rounds: usize) -> anyhow::Result<ClutterOptions> {
        Ok(ClutterOptions {
            objects_per_round: self.objects_per_round,
            rounds,
            policy: self.policy,
            seed: self.seed,
            ..ClutterOptions::new(self.objects, self.scene.parse()?)
        })
    }
}

/// `graspbed clutter`.
#[derive(Args)]
pub struct ClutterArgs {
    #[command(flatten)]
    round: RoundArgs,
    /// Rounds.
    #[arg(long, default_value_t = 100)]
    rounds: usize,
    /// Model SPEC scoring the points for the policy (default: none).
    #[arg(long)]
    model: Option<String>,
    /// An instruction naming an object and a part ("the mug, by its handle"): every round
    /// holds such an object, and the task success rate is reported.
    #[arg(long)]
    instruction: Option<String>,
    /// What the planner and the model are told of object instances: none or gt.
    #[arg(long, default_value = "none")]
    segmentation: String,
    /// Gripper folder.
    #[arg(long, default_value = clutter::DEFAULT_GRIPPER)]
    gripper: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "graspbed-clutter")]
    out: PathBuf,
    /// This process's shard I/N (default: from SLURM_ARRAY_TASK_ID/COUNT or
    /// JOB_COMPLETION_INDEX with GRASPBED_SHARDS, else the whole job). A shard writes its
    /// rounds; join the shards with `graspbed clutter-merge`.
    #[arg(long)]
    shard: Option<Shard>,
}

pub fn clutter(a: ClutterArgs, out: &mut String) -> anyhow::Result<()> {
    let shard = Shard::resolve(a.shard).map_err(anyhow::Error::msg)?;
    let options = ClutterOptions {
        model: a.model,
        instruction: a.instruction,
        segmentation: a.segmentation.parse()?,
        shard: shard.is_partial().then_some(shard),
        gripper: arg_path(&a.gripper, Want::FolderWith("gripper.toml")),
        ..a.round.options(a.rounds)?
    };
    let setup = Clutter::load(options)?;
    let part = clutter::run_clutter(&setup, &Bar::new("rounds"))?;
    if shard.is_partial() {
        let file = clutter::write_part(&part, &a.out)?;
        line(
            out,
            format!(
                "shard {shard} written to {}: join the shards with `graspbed clutter-merge {}`",
                file.display(),
                a.out.display()
            ),
        );
        return Ok(());
    }
    write(out, &part, &a.out)
}

/// `graspbed clutter-merge`.
#[derive(Args)]
pub struct ClutterMergeArgs {
    /// Shard files or the folders holding them.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "graspbed-clutter")]
    out: PathBuf,
}

pub fn clutter_merge(a: ClutterMergeArgs, out: &mut String) -> anyhow::Result<()> {
    let parts = clutter::part_files(&a.shards)?
        .iter()
        .map(|f| clutter::read_part(f))
        .collect::<Result<Vec<_>, _>>()?;
    write(out, &clutter::merge_parts(&parts)?, &a.out)
}

fn write(
    out: &mut String,
    part: &clutter::ClutterPart,
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    clutter::write_clutter(part, dir)?;
    line(out, part.summary());
    line(
        out,
        format!(
            "written: {}/{{grasps.csv,rounds.csv,summary.md,summary.json}}",
            dir.display()
        ),
    );
    Ok(())
}
