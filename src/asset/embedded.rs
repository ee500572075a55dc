//! The assets graspbed ships, embedded in the binary: robots/, objects/, scenarios/ and
//! models/ as they were in the source tree at build time. An installed binary (`cargo
//! install`, a copied file, the Python wheel) has no source tree; loaders that need real
//! paths (meshes beside a URDF, an object folder, weights) get them by [`unpacked`], which
//! writes the embedded copy once into a cache folder named after its content hash.
//!
//! Use [`super::locate`] to find a path a user gave: it falls back to this copy last.

use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

use include_dir::{Dir, DirEntry, include_dir};

use super::AssetError;

// `include_dir!` reads the folders at compile time (the build script makes cargo rebuild
// when they change); nothing at run time depends on where the crate was built.
static ROBOTS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/robots");
static OBJECTS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/objects");
static SCENARIOS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/scenarios");
static MODELS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/models");

/// The embedded top-level folders, by name.
const ROOTS: [(&str, &Dir<'static>); 4] = [
    ("robots", &ROBOTS),
    ("objects", &OBJECTS),
    ("scenarios", &SCENARIOS),
    ("models", &MODELS),
];

/// A hash of every embedded name and byte (from the build script): the cache folder's name.
pub const CONTENT_HASH: &str = env!("GRASPBED_EMBEDDED_HASH");

/// One embedded asset as `graspbed assets list` shows it: a gripper or object folder, a
/// scenario file or a weights file.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct EmbeddedAsset {
    /// Its name, which is also its path relative to the asset root (`robots/franka_like`).
    pub name: String,
    /// What it is: `gripper`, `object`, `prop`, `scenario`, `weights` or `file`.
    pub kind: &'static str,
    /// Files in it.
    pub files: usize,
    /// Their total size in bytes.
    pub bytes: u64,
}

/// Every embedded asset, in name order: the folders and files directly under robots/,
/// objects/ (and objects/props/), scenarios/ and models/.
pub fn list() -> Vec<EmbeddedAsset> {
    let mut out = Vec::new();
    for (root, dir) in ROOTS {
        for entry in dir.entries() {
            let name = format!("{root}/{}", slash_path(entry.path()));
            match entry {
                DirEntry::Dir(d) if root == "objects" && name == "objects/props" => {
                    for prop in d.dirs() {
                        out.push(summary(
                            format!("{root}/{}", slash_path(prop.path())),
                            "prop",
                            &DirEntry::Dir(prop.clone()),
                        ));
                    }
                }
                DirEntry::Dir(_) => {
                    let kind = match root {
                        "robots" if has_file(entry, "gripper.toml") => "gripper",
                        "objects" if has_file(entry, "object.toml") => "object",
                        _ => "folder",
                    };
                    out.push(summary(name, kind, entry));
                }
                DirEntry::File(f) => {
                    let kind = match f.path().extension().and_then(|e| e.to_str()) {
                        Some("toml") if root == "scenarios" => "scenario",
                        Some("safetensors") => "weights",
                        _ => "file",
                    };
                    out.push(summary(name, kind, entry));
                }
            }
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

fn has_file(entry: &DirEntry, name: &str) -> bool {
    matches!(entry, DirEntry::Dir(d) if d.get_file(d.path().join(name)).is_some())
}

fn summary(name: String, kind: &'static str, entry: &DirEntry<'static>) -> EmbeddedAsset {
    let (mut files, mut bytes) = (0, 0);
    walk(entry, &mut |f| {
        files += 1;
        bytes += f.contents().len() as u64;
    });
    EmbeddedAsset {
        name,
        kind,
        files,
        bytes,
    }
}

fn walk(entry: &DirEntry<'static>, f: &mut dyn FnMut(&include_dir::File<'static>)) {
    match entry {
        DirEntry::File(file) => f(file),
        DirEntry::Dir(d) => walk_dir(d, f),
    }
}

fn walk_dir(dir: &Dir<'static>, f: &mut dyn FnMut(&include_dir::File<'static>)) {
    dir.entries().iter().for_each(|e| walk(e, f));
}

/// An embedded file or folder, borrowed from the binary's static data.
#[derive(Clone, Copy)]
enum Node {
    Dir(&'static Dir<'static>),
    File(&'static include_dir::File<'static>),
}

impl Node {
    fn walk(self, f: &mut dyn FnMut(&include_dir::File<'static>)) {
        match self {
            Node::Dir(d) => walk_dir(d, f),
            Node::File(file) => f(file),
        }
    }
}

/// `a/b/c` whatever the platform's separator.
fn slash_path(p: &Path) -> String {
    p.components()
        .filter_map(|c| match c {
            Component::Normal(s) => s.to_str(),
            _ => None,
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// The embedded entry at `rel` (`robots/franka_like`, `scenarios/mug_handle.toml`), if any.
/// Only plain relative paths match: no `..`, no root.
fn entry(rel: &Path) -> Option<Node> {
    let mut parts = Vec::new();
    for c in rel.components() {
        match c {
            Component::Normal(s) => parts.push(s.to_str()?),
            Component::CurDir => {}
            _ => return None,
        }
    }
    let (first, rest) = parts.split_first()?;
    let dir: &'static Dir<'static> = ROOTS.iter().find(|(name, _)| name == first)?.1;
    if rest.is_empty() {
        return Some(Node::Dir(dir));
    }
    match dir.get_entry(rest.join("/"))? {
        DirEntry::Dir(d) => Some(Node::Dir(d)),
        DirEntry::File(f) => Some(Node::File(f)),
    }
}

/// Whether `rel` names an embedded file or folder.
pub fn contains(rel: &Path) -> bool {
    entry(rel).is_some()
}

/// The bytes of the embedded file at `rel`, if there is one.
pub fn file(rel: &Path) -> Option<&'static [u8]> {
    match entry(rel)? {
        Node::File(f) => Some(f.contents()),
        Node::Dir(_) => None,
    }
}

/// Where the embedded copy is unpacked: `<cache>/assets-<hash>`, under graspbed's cache
/// folder ([`super::convex::default_cache_dir`]).
pub fn unpack_root() -> PathBuf {
    super::convex::default_cache_dir().join(format!("assets-{CONTENT_HASH}"))
}

/// The real path of the embedded `rel`, unpacking the whole embedded copy on first use
/// (scenarios name grippers and objects beside them, so they are unpacked together). `None`
/// when nothing embedded has that name.
pub fn unpacked(rel: &Path) -> Result<Option<PathBuf>, AssetError> {
    if !contains(rel) {
        return Ok(None);
    }
    static ROOT: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let root = ROOT
        .get_or_init(|| {
            let root = unpack_root();
            unpack_into(&root).map(|()| root).map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| AssetError::parse(&unpack_root(), e.clone()))?;
    Ok(Some(root.join(rel)))
}

/// Writes the embedded copy into `root` unless a complete copy is there (a marker file is
/// written last). A fresh copy is written beside it and renamed into place, so a concurrent
/// process or an interrupted one never leaves a half-written tree under `root`.
fn unpack_into(root: &Path) -> std::io::Result<()> {
    let marker = root.join(".complete");
    if marker.is_file() {
        return Ok(());
    }
    let parent = root.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let staging = parent.join(format!(".assets-{CONTENT_HASH}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    export_all(&staging)?;
    std::fs::write(staging.join(".complete"), CONTENT_HASH)?;
    match std::fs::rename(&staging, root) {
        Ok(()) => Ok(()),
        // Another process finished first: its copy is the same bytes.
        Err(_) if marker.is_file() => {
            let _ = std::fs::remove_dir_all(&staging);
            Ok(())
        }
        Err(e) => {
            // A stale, incomplete folder from a killed run: replace it.
            if root.exists() && !marker.is_file() {
                std::fs::remove_dir_all(root)?;
                std::fs::rename(&staging, root)
            } else {
                let _ = std::fs::remove_dir_all(&staging);
                Err(e)
            }
        }
    }
}

/// Writes every embedded asset under `dir` (robots/, objects/, scenarios/, models/).
pub fn export_all(dir: &Path) -> std::io::Result<()> {
    for (name, _) in ROOTS {
        export(Path::new(name), dir)?;
    }
    Ok(())
}

/// Writes the embedded `rel` (a file or a folder) to `dir/rel`; returns the files written.
/// Existing files are overwritten; nothing else in `dir` is touched.
pub fn export(rel: &Path, dir: &Path) -> std::io::Result<usize> {
    let Some(entry) = entry(rel) else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!(
                "no embedded asset `{}` (see `graspbed assets list`)",
                rel.display()
            ),
        ));
    };
    let root = rel
        .components()
        .next()
        .map(|c| PathBuf::from(c.as_os_str()))
        .unwrap_or_default();
    let mut written = 0;
    let mut result = Ok(());
    entry.walk(&mut |f| {
        if result.is_err() {
            return;
        }
        let path = dir.join(&root).join(f.path());
        result = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| crate::io::write_atomic(&path, f.contents()));
        written += 1;
    });
    result.map(|()| written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_assets_are_embedded_by_name() {
        let names: Vec<String> = list().into_iter().map(|a| a.name).collect();
        for n in [
            "robots/franka_like",
            "objects/mug_000",
            "objects/props/knife_rack",
            "scenarios/mug_handle.toml",
            "models/pavlm_lite.safetensors",
        ] {
            assert!(names.iter().any(|x| x == n), "{n} missing from {names:?}");
        }
        assert!(contains(Path::new("robots/franka_like/gripper.urdf")));
        assert!(contains(Path::new("./objects/mug_000")));
        assert!(!contains(Path::new("objects/../robots")));
        assert!(!contains(Path::new("/robots")));
        assert!(!contains(Path::new("robots/no_such_hand")));
        assert!(file(Path::new("scenarios/mug_handle.toml")).is_some_and(|b| !b.is_empty()));
        assert!(file(Path::new("robots/franka_like")).is_none());
    }

    #[test]
    fn export_writes_the_files_under_their_names() {
        let dir = std::env::temp_dir().join(format!("graspbed-export-{}", std::process::id()));
        let n = export(Path::new("robots/franka_like"), &dir).unwrap();
        assert!(n >= 2);
        assert!(dir.join("robots/franka_like/gripper.toml").is_file());
        let shipped = file(Path::new("robots/franka_like/gripper.toml")).unwrap();
        assert_eq!(
            std::fs::read(dir.join("robots/franka_like/gripper.toml")).unwrap(),
            shipped
        );
        assert!(export(Path::new("robots/nope"), &dir).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
