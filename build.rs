//! Build script: the shipped assets (robots/, objects/, scenarios/, models/) are embedded in
//! the binary by `include_dir!` (src/asset/embedded.rs). Stable rustc does not tell cargo
//! which files a macro read, so this script names the folders (a change in them rebuilds the
//! crate) and hashes their contents, so that the installed binary unpacks its copy into a
//! cache folder of that hash and never reads a stale one.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

const EMBEDDED: [&str; 4] = ["robots", "objects", "scenarios", "models"];

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut hash = Sha256::new();
    for dir in EMBEDDED {
        println!("cargo:rerun-if-changed={dir}");
        let mut list = Vec::new();
        files(&root.join(dir), &mut list);
        for f in list {
            let rel = f.strip_prefix(&root).unwrap_or(&f);
            let name = rel.to_string_lossy();
            let bytes = std::fs::read(&f).unwrap_or_default();
            // Lengths first, so that no two trees hash alike by shifting bytes between names
            // and contents.
            hash.update((name.len() as u64).to_le_bytes());
            hash.update(name.as_bytes());
            hash.update((bytes.len() as u64).to_le_bytes());
            hash.update(&bytes);
        }
    }
    let digest = hash.finalize();
    let key: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    println!("cargo:rustc-env=GRASPBED_EMBEDDED_HASH={key}");
    // Where `include_dir!` reads the folders from, at compile time only.
    println!("cargo:rustc-env=GRASPBED_EMBED_ROOT={}", root.display());
}
