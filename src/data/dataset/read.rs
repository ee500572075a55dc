//! Reading a dataset folder back: each instance's metadata and samples, as evaluation,
//! training and the merge stage take them.

use std::path::{Path, PathBuf};

use super::generate::GenError;
use super::layout::InstanceMeta;
use super::split::Part;
use crate::sensor::PointCloud;

/// A sample read back from its NPZ.
pub struct LoadedSample {
    /// `None` for the full shape, else the view id (`pose_view`).
    pub view_id: Option<String>,
    /// The normalised cloud with its normals and labels.
    pub cloud: PointCloud,
}

/// One instance of a dataset folder, read back.
pub struct DatasetShape {
    /// Its metadata.
    pub meta: InstanceMeta,
    /// Its samples, full shape first, then views in id order.
    pub samples: Vec<LoadedSample>,
    /// The folder holding them.
    pub folder: PathBuf,
}

/// Reads every instance of `part` in the dataset folder `dir` (instances sorted by folder).
pub fn read_part(dir: &Path, part: Part) -> Result<Vec<DatasetShape>, GenError> {
    let part_dir = dir.join("samples").join(part.name());
    let Ok(entries) = std::fs::read_dir(&part_dir) else {
        return Ok(Vec::new());
    };
    let read_err = |path: &Path, e: &dyn std::fmt::Display| GenError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut folders: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut out = Vec::new();
    for folder in folders {
        let meta_path = folder.join("meta.json");
        let Ok(text) = std::fs::read(&meta_path) else {
            continue;
        };
        let meta: InstanceMeta =
            serde_json::from_slice(&text).map_err(|e| read_err(&meta_path, &e))?;
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map_err(|e| read_err(&folder, &e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "npz"))
            .collect();
        files.sort();
        let mut samples = Vec::with_capacity(files.len());
        for f in files {
            let stem = f
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or_default()
                .to_string();
            samples.push(LoadedSample {
                view_id: stem.strip_prefix("view_").map(str::to_string),
                cloud: read_npz(&f)?,
            });
        }
        out.push(DatasetShape {
            meta,
            samples,
            folder,
        });
    }
    Ok(out)
}

/// A dataset sample's cloud; a dataset's samples are labelled (gen refuses objects without
/// labels), so one without is an error here.
fn read_npz(path: &Path) -> Result<PointCloud, GenError> {
    let err = |m: String| GenError::Read {
        path: path.to_path_buf(),
        message: m,
    };
    let cloud = crate::sensor::io::npz::read_cloud_npz(path).map_err(err)?;
    if cloud.labels.len() != cloud.points.len() {
        return Err(err("no array `labels`".into()));
    }
    Ok(cloud)
}
