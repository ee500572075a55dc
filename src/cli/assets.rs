//! `graspbed assets list|export` (the assets embedded in the binary) and `graspbed init` (a
//! starter project built from them).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use super::line;
use crate::asset::embedded;

/// `graspbed assets ...`.
#[derive(Subcommand)]
pub enum AssetsCommand {
    /// List the embedded assets: grippers, objects, props, scenarios and weights.
    List {
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write embedded assets into DIR under their names (all of them, or the NAMEs given,
    /// e.g. `robots/franka_like objects/mug_000`).
    Export {
        /// The folder to write into (created if missing).
        dir: PathBuf,
        /// Which assets (default: all).
        names: Vec<PathBuf>,
    },
}

pub fn assets(c: AssetsCommand, out: &mut String) -> anyhow::Result<()> {
    match c {
        AssetsCommand::List { json } => {
            let list = embedded::list();
            if json {
                line(out, serde_json::to_string_pretty(&list)?);
            } else {
                for a in &list {
                    line(
                        out,
                        format!(
                            "{:<36} {:<8} {:>3} files {:>9} bytes",
                            a.name, a.kind, a.files, a.bytes
                        ),
                    );
                }
                line(
                    out,
                    format!(
                        "{} assets; a path naming one is found from any folder (after the working folder and --assets / $GRASPBED_HOME)",
                        list.len()
                    ),
                );
            }
        }
        AssetsCommand::Export { dir, names } => {
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            let files = if names.is_empty() {
                embedded::export_all(&dir)
                    .map(|()| embedded::list().iter().map(|a| a.files).sum::<usize>())
            } else {
                names
                    .iter()
                    .map(|n| embedded::export(n, &dir))
                    .sum::<std::io::Result<usize>>()
            }
            .with_context(|| format!("exporting into {}", dir.display()))?;
            line(out, format!("wrote {files} files to {}", dir.display()));
        }
    }
    Ok(())
}

/// `graspbed init`.
#[derive(Args)]
pub struct InitArgs {
    /// The project folder to create (must be empty or absent).
    dir: PathBuf,
}

/// The starter scenario: the shipped hand picks the shipped mug up by its handle.
const STARTER_SCENARIO: &str = r#"# A starter scenario: edit the gripper, the object, the instruction and the bounds.
# The format is described in graspbed's scenarios/README.md (`graspbed assets export DIR
# scenarios` writes it and the shipped scenarios).
name = "my_first_scenario"
description = "Pick the mug up by its handle."
seed = 1
trials = 20
gripper = "robots/franka_like"
instruction = "Which part of the mug should I hold?"
model = "oracle"
policy = "affordance"

[[object]]
path = "objects/mug_000"
x = [-0.02, 0.02]
y = [-0.02, 0.02]
yaw_deg = [-30.0, 30.0]

[[camera]]
azimuth_deg = 45.0
elevation_deg = 35.0

[[camera]]
azimuth_deg = -45.0
elevation_deg = 35.0

[sensor]
noise = "kinect"

[expect]
min_task_success_rate = 0.6
"#;

const STARTER_README: &str = "# My graspbed testbed\n\nRun `graspbed run scenarios/my_first_scenario.toml`; \
edit the files in robots/, objects/ and scenarios/ (`graspbed check PATH` validates an asset).\n";

pub fn init(a: InitArgs, out: &mut String) -> anyhow::Result<()> {
    write_starter(&a.dir)?;
    line(
        out,
        format!(
            "wrote a starter testbed to {0}: robots/franka_like, objects/mug_000, scenarios/my_first_scenario.toml\nnext: cd {0} && graspbed run scenarios/my_first_scenario.toml",
            a.dir.display()
        ),
    );
    Ok(())
}

/// Writes the starter project into `dir`, refusing a folder that already holds files.
fn write_starter(dir: &Path) -> anyhow::Result<()> {
    if dir.exists()
        && std::fs::read_dir(dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .next()
            .is_some()
    {
        bail!(
            "{} is not empty: `graspbed init` writes a new project into an empty or absent folder",
            dir.display()
        );
    }
    for name in ["robots/franka_like", "objects/mug_000"] {
        embedded::export(Path::new(name), dir)
            .with_context(|| format!("writing {name} into {}", dir.display()))?;
    }
    let write = |rel: &str, text: &str| {
        let path = dir.join(rel);
        std::fs::create_dir_all(path.parent().unwrap_or(dir))
            .and_then(|()| crate::io::write_atomic(&path, text.as_bytes()))
            .with_context(|| format!("writing {}", path.display()))
    };
    write("scenarios/my_first_scenario.toml", STARTER_SCENARIO)?;
    write("README.md", STARTER_README)
}
