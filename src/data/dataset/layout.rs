//! The layout of a dataset folder: where each sample's NPZ goes and the metadata written
//! beside an instance's samples.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::split::Part;
use crate::asset::Category;

/// The relative path of a sample's NPZ inside a dataset folder.
pub fn sample_path(part: Part, shape_id: &str, view_id: Option<&str>) -> PathBuf {
    let file = match view_id {
        None => "full.npz".to_string(),
        Some(v) => format!("view_{v}.npz"),
    };
    Path::new("samples")
        .join(part.name())
        .join(shape_id)
        .join(file)
}

/// Per-instance metadata, beside its samples, so a merge needs nothing but the folder.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InstanceMeta {
    /// The instance's name.
    pub shape_id: String,
    /// Its class.
    pub category: Category,
    /// Its part of the split.
    pub part: Part,
}
