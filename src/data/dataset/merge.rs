//! The merge stage of `graspbed gen` and `gen-merge`: the samples of one or more shard
//! folders gathered once ([`Gathered`]) and laid out by the chosen [`Format`]'s writer.

use std::path::{Path, PathBuf};

use super::format::{Format, Gathered, GatheredShape};
use super::generate::GenError;
use super::layout::InstanceMeta;
use super::read::{LoadedSample, read_part};
use super::split::Part;

/// Gathers the samples of shard folders `dirs` into `out` (copying shards' samples there)
/// and writes `format`'s dataset files; `seed` seeds what a layout draws (LASO's question
/// order) and should be `gen`'s. The result depends only on the samples and the seed, not
/// on how they were sharded.
pub fn merge(out: &Path, dirs: &[PathBuf], format: Format, seed: u64) -> Result<(), GenError> {
    use std::collections::BTreeMap;
    // shape id -> (meta, samples)
    let mut shapes: BTreeMap<String, (InstanceMeta, Vec<LoadedSample>)> = BTreeMap::new();
    for dir in dirs {
        for part in Part::ALL {
            for shape in read_part(dir, part)? {
                // Shards merged into another folder bring their samples along, so the
                // JSONL's relative paths resolve from the merged dataset.
                let target = out
                    .join("samples")
                    .join(part.name())
                    .join(&shape.meta.shape_id);
                if !same_folder(&shape.folder, &target) {
                    copy_folder(&shape.folder, &target)?;
                }
                let entry = shapes
                    .entry(shape.meta.shape_id.clone())
                    .or_insert_with(|| (shape.meta, Vec::new()));
                entry.1.extend(shape.samples);
            }
        }
    }
    std::fs::create_dir_all(out).map_err(|e| GenError::Read {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let gathered = Gathered {
        shapes: shapes
            .into_values()
            .map(|(meta, samples)| {
                let mut full = None;
                let mut views = Vec::new();
                for s in samples {
                    match s.view_id {
                        None => full = full.or(Some(s.cloud)),
                        Some(v) => views.push((v, s.cloud)),
                    }
                }
                views.sort_by(|a, b| a.0.cmp(&b.0));
                GatheredShape { meta, full, views }
            })
            .collect(),
    };
    format.write(out, &gathered, seed)
}

fn same_folder(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Copies the files of `from` into `to` (atomically each), creating `to`.
fn copy_folder(from: &Path, to: &Path) -> Result<(), GenError> {
    let fail = |p: &Path, e: std::io::Error| GenError::Read {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(to).map_err(|e| fail(to, e))?;
    for entry in std::fs::read_dir(from).map_err(|e| fail(from, e))? {
        let path = entry.map_err(|e| fail(from, e))?.path();
        if path.is_file()
            && let Some(name) = path.file_name()
        {
            let bytes = std::fs::read(&path).map_err(|e| fail(&path, e))?;
            crate::io::write_atomic(&to.join(name), &bytes).map_err(|e| fail(&to.join(name), e))?;
        }
    }
    Ok(())
}
