//! Finding an asset a user named: a gripper folder, an object folder or mesh, a scenario file,
//! a weights file. One lookup order serves the command line, scenario files and library
//! users, so `robots/franka_like` means the same thing everywhere:
//!
//! 1. an absolute path, as it is;
//! 2. the places the caller names, in order (the working folder for a command-line argument;
//!    the scenario's folder, its parent and the working folder for a path in a scenario);
//! 3. the asset folder: `--assets DIR` ([`set_assets_dir`]), else `$GRASPBED_HOME`;
//! 4. graspbed's embedded copy under the same name ([`super::embedded`]).
//!
//! The first candidate that exists (and, for a folder, holds the caller's marker file such as
//! `gripper.toml`) wins; the error lists every place tried.

use std::path::{Path, PathBuf};
use std::sync::RwLock;

use super::embedded;

/// The asset folder set by the command line's `--assets`; it wins over `$GRASPBED_HOME`.
static ASSETS_DIR: RwLock<Option<PathBuf>> = RwLock::new(None);

/// Sets (or, with `None`, clears) the asset folder searched before the embedded copy, for the
/// whole process: what `--assets DIR` does.
pub fn set_assets_dir(dir: Option<PathBuf>) {
    if let Ok(mut d) = ASSETS_DIR.write() {
        *d = dir;
    }
}

/// The asset folder in force: [`set_assets_dir`]'s, else `$GRASPBED_HOME`, else none.
pub fn assets_dir() -> Option<PathBuf> {
    ASSETS_DIR
        .read()
        .ok()
        .and_then(|d| d.clone())
        .or_else(|| std::env::var_os("GRASPBED_HOME").map(PathBuf::from))
}

/// What an asset path must be to count as found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Want<'a> {
    /// Any existing file.
    File,
    /// A folder holding this file (`gripper.toml`, `object.toml`).
    FolderWith(&'a str),
    /// A folder holding this file, or a file (an object folder or a bare mesh).
    FolderWithOrFile(&'a str),
    /// Any existing file or folder.
    Any,
}

impl Want<'_> {
    fn accepts(&self, p: &Path) -> bool {
        match *self {
            Want::File => p.is_file(),
            Want::FolderWith(m) => p.join(m).is_file(),
            Want::FolderWithOrFile(m) => p.join(m).is_file() || p.is_file(),
            Want::Any => p.exists(),
        }
    }
}

/// Why an asset was not found: the name and every place tried.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{}` not found (looked in: {})", name.display(), tried_list(tried))]
pub struct NotFound {
    /// The name asked for.
    pub name: PathBuf,
    /// Every candidate tried, in order (`embedded:NAME` for the embedded copy).
    pub tried: Vec<String>,
}

fn tried_list(tried: &[String]) -> String {
    tried.join(", ")
}

impl From<NotFound> for super::AssetError {
    fn from(e: NotFound) -> Self {
        super::AssetError::Io {
            path: e.name.clone(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, e.to_string()),
        }
    }
}

/// Finds `name` (see the module's lookup order), searching `near` before the asset folder
/// and the embedded copy.
pub fn locate(name: &Path, near: &[&Path], want: Want) -> Result<PathBuf, NotFound> {
    let mut tried = Vec::new();
    if name.is_absolute() {
        if want.accepts(name) {
            return Ok(name.to_path_buf());
        }
        return Err(NotFound {
            name: name.into(),
            tried: vec![name.display().to_string()],
        });
    }
    let assets = assets_dir();
    for dir in near.iter().copied().chain(assets.as_deref()) {
        let c = dir.join(name);
        if want.accepts(&c) {
            return Ok(c);
        }
        tried.push(c.display().to_string());
    }
    tried.push(format!("embedded:{}", name.display()));
    match embedded::unpacked(name) {
        Ok(Some(p)) if want.accepts(&p) => Ok(p),
        Ok(_) => Err(NotFound {
            name: name.into(),
            tried,
        }),
        Err(e) => {
            tried.push(format!("(the embedded copy could not be unpacked: {e})"));
            Err(NotFound {
                name: name.into(),
                tried,
            })
        }
    }
}

/// Finds a path given on the command line: from the working folder, then the asset folder,
/// then the embedded copy. A relative path that exists as given is returned as given, so
/// messages and reports keep the user's spelling.
pub fn locate_arg(name: &Path, want: Want) -> Result<PathBuf, NotFound> {
    if name.is_relative() && want.accepts(name) {
        return Ok(name.to_path_buf());
    }
    locate(name, &[], want)
}

/// [`locate_arg`], or `name` as given when it is found nowhere (so that the loader's own
/// error names the path the user typed).
pub fn arg_path(name: &Path, want: Want) -> PathBuf {
    locate_arg(name, want).unwrap_or_else(|_| name.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_copy_is_found_last_and_errors_list_every_place() {
        let p = locate(
            Path::new("robots/franka_like"),
            &[Path::new("/nonexistent-graspbed-dir")],
            Want::FolderWith("gripper.toml"),
        )
        .unwrap();
        assert!(p.join("gripper.urdf").is_file(), "{}", p.display());
        let e = locate(
            Path::new("robots/no_such_hand"),
            &[Path::new("/nonexistent-graspbed-dir")],
            Want::FolderWith("gripper.toml"),
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("/nonexistent-graspbed-dir/robots/no_such_hand")
                && text.contains("embedded:robots/no_such_hand"),
            "{text}"
        );
        // A folder that exists but lacks the marker is not a gripper.
        assert!(locate(Path::new("objects"), &[], Want::FolderWith("gripper.toml")).is_err());
    }
}
