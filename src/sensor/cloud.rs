//! Point clouds with normals and per-point ground-truth affordance scores.

use std::path::Path;

use serde::Serialize;

use crate::asset::ply::{PlyError, PlyMesh, write_binary_ply};
use crate::asset::{Affordance, FreeLabels};

/// A point cloud in some frame (the world's, unless said otherwise).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PointCloud {
    /// Points, m.
    pub points: Vec<[f32; 3]>,
    /// Unit normals, one per point (pointing towards the camera for observed points).
    pub normals: Vec<[f32; 3]>,
    /// Ground-truth soft affordance scores per point in the benchmark's 18 channels; empty
    /// when unknown. Never handed to a policy or a model other than the oracle.
    pub labels: Vec<[f32; 18]>,
}

impl PointCloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

impl PointCloud {
    /// Writes the cloud as a binary PLY point set: `x y z`, then `nx ny nz` when there are
    /// normals, then one float property per affordance label (named as in
    /// [`Affordance::name`]) when there are labels. Written atomically.
    pub fn write_ply(&self, path: &Path) -> Result<(), PlyError> {
        self.write_ply_with_free(path, &FreeLabels::default())
    }

    /// [`PointCloud::write_ply`], with the free labels `free` (one score per point) as further
    /// float properties by name after the 18: the 18's layout is unchanged, and a reader that
    /// knows only the 18 skips them.
    pub fn write_ply_with_free(&self, path: &Path, free: &FreeLabels) -> Result<(), PlyError> {
        let mut vertex_properties = Vec::new();
        if self.normals.len() == self.points.len() && !self.points.is_empty() {
            for (k, name) in ["nx", "ny", "nz"].iter().enumerate() {
                vertex_properties.push((
                    name.to_string(),
                    self.normals.iter().map(|n| n[k]).collect(),
                ));
            }
        }
        if self.labels.len() == self.points.len() && !self.points.is_empty() {
            for a in Affordance::ALL {
                vertex_properties.push((
                    a.name().to_string(),
                    self.labels.iter().map(|l| l[a.channel()]).collect(),
                ));
            }
        }
        vertex_properties.extend(free.properties());
        let ply = PlyMesh {
            vertices: self.points.clone(),
            triangles: Vec::new(),
            vertex_properties,
        };
        write_binary_ply(path, &ply)
    }
}
