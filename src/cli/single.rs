//! Verbs on one thing at a time: `trial` (one physical grasp), `check` (one asset) and
//! `resolve` (instructions).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use rapier3d::math::{Pose, Vector};

use super::line;
use crate::asset::pose::{Triple, rotation_from_rpy};
use crate::asset::{Want, arg_path};
use crate::grasp::{Disturbances, Grasp, TrialConfig};

/// `graspbed trial`.
#[derive(Args)]
pub struct TrialArgs {
    /// Gripper folder (with gripper.toml).
    #[arg(long)]
    gripper: PathBuf,
    /// Object folder (with object.toml) or mesh file.
    #[arg(long)]
    object: PathBuf,
    /// TCP position in the world, m: X,Y,Z.
    #[arg(long, allow_hyphen_values = true)]
    xyz: Triple,
    /// TCP orientation, fixed-axis roll,pitch,yaw in radians (TCP z = approach).
    #[arg(long, allow_hyphen_values = true, default_value = "3.14159265,0,0")]
    rpy: Triple,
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
}

pub fn trial(a: TrialArgs, out: &mut String) -> anyhow::Result<()> {
    if let Some(w) = a.width
        && !(w.is_finite() && w > 0.0)
    {
        bail!("--width must be a positive number of metres, got {w}");
    }
    let grasp = Grasp {
        tcp: Pose::from_parts(Vector::from(a.xyz.0), rotation_from_rpy(a.rpy.0)),
        width: a.width,
    };
    let config = TrialConfig {
        disturbances: Disturbances {
            tugs: a.tugs,
            shake: a.shake,
            ..Disturbances::default()
        },
        ..TrialConfig::default()
    };
    let gripper = arg_path(&a.gripper, Want::FolderWith("gripper.toml"));
    let object = arg_path(&a.object, Want::FolderWithOrFile("object.toml"));
    let outcome = crate::grasp::table::trial_on_table(&gripper, &object, &grasp, &config, a.seed)?;
    if a.json {
        line(out, serde_json::to_string_pretty(&outcome)?);
    } else {
        out.push_str(&outcome.to_text());
    }
    Ok(())
}

/// `graspbed check`.
#[derive(Args)]
pub struct CheckArgs {
    /// The folder or file.
    path: PathBuf,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

pub fn check(a: CheckArgs, out: &mut String) -> anyhow::Result<()> {
    let path = arg_path(&a.path, Want::Any);
    let report = crate::asset::check::check(&path)?;
    if a.json {
        line(out, serde_json::to_string_pretty(&report)?);
    } else {
        out.push_str(&report.to_text());
    }
    Ok(())
}

/// `graspbed resolve`.
#[derive(Args)]
pub struct ResolveArgs {
    /// The texts (none with --eval or --fit-calibration).
    #[arg(required_unless_present_any = ["eval", "fit_calibration"])]
    texts: Vec<String>,
    /// Extra phrasings, one `label<TAB>phrase` per line.
    #[arg(long)]
    phrasings: Option<PathBuf>,
    /// Show why: the words read, the cues hit with their weights, the frames, the objects
    /// and their prior, every label's score and the confidence (text, not JSON).
    #[arg(long)]
    explain: bool,
    /// Measure the resolver on a labelled file (`label<TAB>text`): top-1 per label, the
    /// unknown rate, the reliability table and the expected calibration error.
    #[arg(long, value_name = "FILE")]
    eval: Option<PathBuf>,
    /// With --eval: list the lines resolved wrongly. Never use it on a held-apart file
    /// while tuning.
    #[arg(long, requires = "eval")]
    errors: bool,
    /// Fit the confidence model on a labelled file (the tuning part only) and print it.
    #[arg(long, value_name = "FILE")]
    fit_calibration: Option<PathBuf>,
    /// With --eval or --fit-calibration: print JSON.
    #[arg(long)]
    json: bool,
}

pub fn resolve(a: ResolveArgs, out: &mut String) -> anyhow::Result<()> {
    use crate::affordance::instruction::{Resolver, evaluate, fit_calibration, read_labelled};
    let mut resolver = Resolver::configured();
    if let Some(file) = &a.phrasings {
        resolver = resolver
            .with_phrasings_file(file)
            .map_err(anyhow::Error::msg)?;
    }
    if let Some(file) = &a.fit_calibration {
        let c = fit_calibration(&resolver, &read_labelled(file)?);
        if a.json {
            line(out, serde_json::to_string_pretty(&c)?);
        } else {
            line(
                out,
                format!(
                    "bias: {:.4}, log_score: {:.4}, margin: {:.4}",
                    c.bias, c.log_score, c.margin
                ),
            );
        }
    }
    if let Some(file) = &a.eval {
        let e = evaluate(&resolver, &read_labelled(file)?);
        if a.json {
            line(out, serde_json::to_string_pretty(&e)?);
        } else {
            out.push_str(&e.to_text(a.errors));
        }
    }
    for text in &a.texts {
        if a.explain {
            out.push_str(&resolver.explain(text).to_text());
        } else {
            line(out, serde_json::to_string(&resolver.resolve(text))?);
        }
    }
    Ok(())
}
