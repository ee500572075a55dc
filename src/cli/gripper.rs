//! `graspbed gripper init`: a gripper.toml proposed from a URDF alone.

use std::path::{Component, Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use super::line;
use crate::asset::gripper::GripperProposal;
use crate::asset::{Want, arg_path};

/// `graspbed gripper ...`.
#[derive(Subcommand)]
pub enum GripperCommand {
    /// Propose a gripper.toml from a URDF alone: the hand's base link (below any arm), the
    /// actuated joints, open and closed from their limits, the finger links and the TCP
    /// (midway between the pads at the open position), each value with its reason as a
    /// comment. Prints it, or writes it to --out.
    Init(InitArgs),
}

/// `graspbed gripper init`.
#[derive(Args)]
pub struct InitArgs {
    /// The URDF (a hand, or an arm with its hand).
    urdf: PathBuf,
    /// Write the proposal to this file (atomically) instead of printing it; the URDF is
    /// named relative to it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
}

pub fn gripper(c: GripperCommand, out: &mut String) -> anyhow::Result<()> {
    match c {
        GripperCommand::Init(a) => init(a, out),
    }
}

fn init(a: InitArgs, out: &mut String) -> anyhow::Result<()> {
    let urdf = arg_path(&a.urdf, Want::File);
    if let Some(file) = &a.out
        && file.exists()
        && !a.force
    {
        bail!("{} exists: pass --force to overwrite it", file.display());
    }
    let proposal = GripperProposal::propose(&urdf)?;
    let Some(file) = a.out else {
        // Printed, the file is meant to be saved beside the URDF.
        out.push_str(&proposal.to_toml(Path::new(urdf.file_name().unwrap_or_default())));
        return Ok(());
    };
    let dir = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let urdf_ref = relative_to(&urdf, dir)
        .with_context(|| format!("naming {} from {}", urdf.display(), dir.display()))?;
    crate::io::write_atomic(&file, proposal.to_toml(&urdf_ref).as_bytes())
        .with_context(|| format!("writing {}", file.display()))?;
    let [closed, open] = proposal.opening_m;
    let [x, y, z] = proposal.tcp_xyz;
    line(
        out,
        format!(
            "wrote {}: base link `{}`, actuated {}, fingers {}, opening {closed:.4} .. {open:.4} m, TCP [{x:.4}, {y:.4}, {z:.4}]",
            file.display(),
            proposal.base_link,
            proposal.actuated.join(", "),
            proposal.finger_links.join(", "),
        ),
    );
    for w in &proposal.warnings {
        line(out, format!("warning: {w}"));
    }
    line(out, format!("next: graspbed check {}", file.display()));
    Ok(())
}

/// `path` relative to folder `dir` (both made absolute first), e.g. `../hand/hand.urdf`.
/// std has no such function and this is the only place that needs one; the few lines here
/// beat a dependency.
fn relative_to(path: &Path, dir: &Path) -> std::io::Result<PathBuf> {
    let path = std::path::absolute(path)?;
    let dir = std::path::absolute(dir)?;
    fn clean(p: &Path) -> Vec<Component<'_>> {
        let mut v: Vec<Component> = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir if matches!(v.last(), Some(Component::Normal(_))) => {
                    v.pop();
                }
                other => v.push(other),
            }
        }
        v
    }
    let (p, d) = (clean(&path), clean(&dir));
    let common = p.iter().zip(&d).take_while(|(a, b)| a == b).count();
    if common == 0 {
        // Different roots (another drive): only the absolute path names it.
        return Ok(path);
    }
    let mut rel = PathBuf::new();
    for _ in common..d.len() {
        rel.push("..");
    }
    for c in &p[common..] {
        rel.push(c.as_os_str());
    }
    Ok(rel)
}

#[cfg(test)]
mod tests {
    use super::relative_to;
    use std::path::Path;

    #[test]
    fn relative_paths_climb_out_of_the_folder_and_into_the_urdfs() {
        let r = |p: &str, d: &str| relative_to(Path::new(p), Path::new(d)).unwrap();
        assert_eq!(r("/a/b/hand.urdf", "/a/b"), Path::new("hand.urdf"));
        assert_eq!(
            r("/a/b/hand.urdf", "/a/c/d"),
            Path::new("../../b/hand.urdf")
        );
        assert_eq!(r("/a/./b/../b/hand.urdf", "/a/b/"), Path::new("hand.urdf"));
    }
}
