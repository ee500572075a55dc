//! The merge stage of `graspbed gen` and `gen-merge`: the samples of one or more shard
//! folders gathered into the pickles and JSONL files the benchmarks' loaders read.

use std::path::{Path, PathBuf};

use super::generate::GenError;
use super::layout::InstanceMeta;
use super::read::{LoadedSample, read_part};
use super::split::Part;
use crate::sensor::io::{PartialRecord, ShapeRecord};
use crate::sensor::{PointCloud, io};

/// Gathers the samples of shard folders `dirs` into the dataset files in `out`:
/// `full_shape_{train,val,test}_data.pkl`, `partial_{train,val,test}_data.pkl` (3D
/// AffordanceNet's layout) and `pavlm_{train,val,test}.jsonl`. The result depends only on the
/// samples, not on how they were sharded.
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<(), GenError> {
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
    for part in Part::ALL {
        let in_part: Vec<_> = shapes.values().filter(|(m, _)| m.part == part).collect();
        let full: Vec<ShapeRecord> = in_part
            .iter()
            .filter_map(|(m, s)| {
                s.iter().find(|x| x.view_id.is_none()).map(|x| ShapeRecord {
                    shape_id: &m.shape_id,
                    category: m.category,
                    cloud: &x.cloud,
                })
            })
            .collect();
        let mut partial: Vec<PartialRecord> = Vec::new();
        let mut rows = Vec::new();
        for (m, s) in &in_part {
            let mut views: Vec<(String, &PointCloud)> = s
                .iter()
                .filter_map(|x| x.view_id.clone().map(|v| (v, &x.cloud)))
                .collect();
            views.sort_by(|a, b| a.0.cmp(&b.0));
            for (view_id, _) in &views {
                let npz = format!("samples/{}/{}/view_{view_id}.npz", part.name(), m.shape_id);
                rows.extend(io::InstructionRow::for_sample(m.category, &npz));
            }
            if !views.is_empty() {
                partial.push(PartialRecord {
                    shape_id: &m.shape_id,
                    category: m.category,
                    views,
                });
            }
        }
        io::write_full_shape_pkl(
            &out.join(format!("full_shape_{}_data.pkl", part.name())),
            &full,
        )?;
        io::write_partial_pkl(
            &out.join(format!("partial_{}_data.pkl", part.name())),
            &partial,
        )?;
        io::write_jsonl(&out.join(format!("pavlm_{}.jsonl", part.name())), &rows)?;
    }
    Ok(())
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
