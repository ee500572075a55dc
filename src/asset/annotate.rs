//! Labelling a mesh that came without labels (a scan, a YCB or Google-Scanned-Objects model):
//! `graspbed annotate` paints per-vertex affordance scores from a labelled cloud of the same
//! shape, from simple volumes, or from a model, and writes a labelled object folder.
//!
//! Labels travel by name (PLY vertex properties called `grasp`, `contain`, ...), so a file
//! format change is never needed to add one. Use [`transfer_nearest`] to carry labels from
//! points to vertices, [`align_to_mesh`] first when the cloud is normalised (centred and
//! scaled, as 3D AffordanceNet and `graspbed gen` write clouds), [`Region`] to paint volumes,
//! and [`write_labelled_object`] to write the result; `crate::data::labelled_cloud` reads
//! labelled clouds and aligns a normalised one to its mesh.

use std::path::{Path, PathBuf};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rapier3d::math::Vector;

use super::free_labels::FreeLabels;
use super::label::{Affordance, TaskLabel};
use super::mesh::TriangleMesh;
use super::object::AffordanceLabels;
use super::ply::{PlyMesh, write_binary_ply};
use super::{AssetError, Category};

/// Labelled points: one row of 18 scores per point, and which labels they carry.
#[derive(Clone, Debug)]
pub struct LabelledCloud {
    /// Points.
    pub points: Vec<[f32; 3]>,
    /// One row of 18 scores per point (channel order).
    pub scores: Vec<[f32; 18]>,
    /// The labels the cloud provides.
    pub present: Vec<Affordance>,
    /// Free labels (names outside the 18), one column per label, one score per point.
    pub free: FreeLabels,
    /// Unit normals, one per point, when known (empty otherwise).
    pub normals: Vec<[f32; 3]>,
    /// The points are in the mesh frame already (no alignment needed).
    pub in_mesh_frame: bool,
    /// The object's class, when the file says it (a 3D AffordanceNet pickle's
    /// `semantic class`).
    pub category: Option<Category>,
}

impl LabelledCloud {
    /// A PLY of points with one float property per label name (a 3D AffordanceNet cloud
    /// exported to PLY, `annotations = "points.ply"` of an object.toml), as stored: not
    /// aligned, no normals.
    pub fn from_ply(path: &Path) -> Result<LabelledCloud, AssetError> {
        let ply = super::ply::read_ply(path).map_err(|e| AssetError::parse(path, e.to_string()))?;
        let labels = AffordanceLabels::from_vertex_properties(
            path,
            ply.vertices.len(),
            &ply.vertex_properties,
        )?
        .ok_or_else(|| {
            AssetError::invalid(
                path,
                "vertex properties",
                "no property is named after an affordance label (one of the 18 or a free one)",
            )
        })?;
        if ply.vertices.is_empty() {
            return Err(AssetError::invalid(
                path,
                "vertices",
                "the cloud has no points",
            ));
        }
        Ok(LabelledCloud {
            points: ply.vertices,
            scores: labels.scores,
            present: labels.present,
            free: labels.free,
            normals: Vec::new(),
            in_mesh_frame: false,
            category: None,
        })
    }
}

/// What a transfer did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Coverage {
    /// Vertices that found a point within the cut-off.
    pub covered: usize,
    /// All vertices.
    pub vertices: usize,
}

impl Coverage {
    /// The covered fraction.
    pub fn fraction(&self) -> f64 {
        self.covered as f64 / self.vertices.max(1) as f64
    }
}

/// A nearest-point index over a fixed point set (a k-d tree: kiddo's immutable tree, which
/// takes duplicated points, as scans and resampled clouds have).
pub struct NearestPoints {
    tree: ImmutableKdTree<f32, 3>,
    len: usize,
}

impl NearestPoints {
    /// The index of `points` (at least one).
    pub fn new(points: &[[f32; 3]]) -> NearestPoints {
        NearestPoints {
            tree: ImmutableKdTree::new_from_slice(points),
            len: points.len(),
        }
    }

    /// The index of the point nearest `p` and its squared distance.
    pub fn nearest(&self, p: [f32; 3]) -> (usize, f32) {
        let n = self.tree.nearest_one::<SquaredEuclidean>(&p);
        (
            (n.item as usize).min(self.len.saturating_sub(1)),
            n.distance,
        )
    }
    /// The `k` points nearest `p`, nearest first, with their squared distances.
    pub fn nearest_k(&self, p: [f32; 3], k: usize) -> Vec<(usize, f32)> {
        let k = std::num::NonZeroUsize::new(k.max(1)).unwrap_or(std::num::NonZeroUsize::MIN);
        self.tree
            .nearest_n::<SquaredEuclidean>(&p, k)
            .into_iter()
            .map(|n| {
                (
                    (n.item as usize).min(self.len.saturating_sub(1)),
                    n.distance,
                )
            })
            .collect()
    }
}

/// Candidates a vertex considers for a point on its own side of the surface.
const SAME_SIDE_CANDIDATES: usize = 8;
/// Same-side points whose scores `graspbed annotate` blends per vertex: a vertex between
/// two points of different labels takes the nearer one's more. Chosen on six objects
/// (tests/annotate.rs reports it on twelve others).
pub const ANNOTATE_BLEND: usize = 3;

/// Each vertex of `mesh` takes the scores of its nearest cloud point when that lies within
/// `cutoff` (metres, in the mesh frame; `f32::INFINITY` for none); vertices farther away
/// score 0. When the cloud has normals, only points that face the vertex's own way count: a
/// thin wall's inside (a bag's `contain`) does not take the labels of its outside. With
/// `blend` > 1 the scores of that many nearest points are averaged by inverse distance
/// (1: the nearest point's scores as they are).
pub fn transfer_nearest(
    mesh: &TriangleMesh,
    cloud: &LabelledCloud,
    cutoff: f32,
    blend: usize,
) -> (AffordanceLabels, Coverage) {
    let index = NearestPoints::new(&cloud.points);
    let normals = (cloud.normals.len() == cloud.points.len()).then(|| mesh.vertex_normals());
    let limit = cutoff * cutoff;
    let mut covered = 0;
    let mut free = FreeLabels::with_names(&cloud.free.names);
    let scores = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(k, v)| {
            // The nearest same-side points (all the nearest when the cloud has no normals),
            // their scores averaged by inverse distance: a vertex between two points of
            // different labels takes the nearer one's more.
            let near = index.nearest_k(v.to_array(), SAME_SIDE_CANDIDATES);
            let mut same: Vec<(usize, f32)> = match &normals {
                Some(vn) => near
                    .iter()
                    .copied()
                    .filter(|&(i, _)| Vector::from(cloud.normals[i]).dot(vn[k]) > 0.0)
                    .collect(),
                None => near.clone(),
            };
            if same.is_empty() {
                same.push(near[0]);
            }
            same.truncate(blend.max(1));
            let d2 = same[0].1;
            let weight = |d2: f32| 1.0 / (d2.sqrt() + 1e-6);
            let total: f32 = same.iter().map(|&(_, d)| weight(d)).sum();
            let inside = d2 <= limit;
            // The same weights blend a free label's column as they blend each of the 18.
            let blended_of = |value: &dyn Fn(usize) -> f32| {
                let mut b = 0.0f32;
                for &(i, d) in &same {
                    b += value(i) * weight(d) / total;
                }
                if inside { b.clamp(0.0, 1.0) } else { 0.0 }
            };
            for (out, column) in free.columns.iter_mut().zip(&cloud.free.columns) {
                out.push(blended_of(&|i| column[i]));
            }
            if inside {
                covered += 1;
            }
            std::array::from_fn(|c| blended_of(&|i| cloud.scores[i][c]))
        })
        .collect();
    (
        AffordanceLabels {
            present: cloud.present.clone(),
            scores,
            free,
        },
        Coverage {
            covered,
            vertices: mesh.vertices.len(),
        },
    )
}

/// A simple volume that paints one label with score 1 on the vertices inside it, in the
/// mesh frame: `LABEL:box:X0,Y0,Z0,X1,Y1,Z1` (two opposite corners),
/// `LABEL:sphere:X,Y,Z,R` or `LABEL:cylinder:X0,Y0,Z0,X1,Y1,Z1,R` (the axis from one end's
/// centre to the other's, and the radius).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// The label painted: one of the 18 or a free label.
    pub label: TaskLabel,
    /// The volume.
    pub volume: Volume,
}

/// The volume of a [`Region`].
#[derive(Clone, Debug, PartialEq)]
pub enum Volume {
    /// An axis-aligned box between two corners.
    Box {
        /// One corner.
        min: [f32; 3],
        /// The opposite corner.
        max: [f32; 3],
    },
    /// A ball.
    Sphere {
        /// Centre.
        centre: [f32; 3],
        /// Radius.
        radius: f32,
    },
    /// A solid cylinder between two end centres.
    Cylinder {
        /// One end's centre.
        a: [f32; 3],
        /// The other end's centre.
        b: [f32; 3],
        /// Radius.
        radius: f32,
    },
}

impl Volume {
    /// Whether `p` is inside (boundary included).
    pub fn contains(&self, p: Vector) -> bool {
        match self {
            Volume::Box { min, max } => (0..3).all(|k| {
                let (lo, hi) = (min[k].min(max[k]), min[k].max(max[k]));
                (lo..=hi).contains(&p[k])
            }),
            Volume::Sphere { centre, radius } => p.distance(Vector::from(*centre)) <= *radius,
            Volume::Cylinder { a, b, radius } => {
                let (a, b) = (Vector::from(*a), Vector::from(*b));
                let axis = b - a;
                let len2 = axis.length_squared();
                let t = (p - a).dot(axis) / len2.max(f32::MIN_POSITIVE);
                (0.0..=1.0).contains(&t) && p.distance(a + axis * t) <= *radius
            }
        }
    }
}

impl std::str::FromStr for Region {
    type Err = String;

    fn from_str(s: &str) -> Result<Region, String> {
        let mut parts = s.splitn(3, ':');
        let (Some(label), Some(kind), Some(params)) = (parts.next(), parts.next(), parts.next())
        else {
            return Err(format!(
                "`{s}`: expected LABEL:box|sphere|cylinder:NUMBERS (e.g. grasp:sphere:0,0,0.05,0.02)"
            ));
        };
        let label: TaskLabel = label.parse().map_err(|e| format!("`{s}`: {e}"))?;
        let numbers = params
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("`{s}`: `{x}` is not a finite number"))
            })
            .collect::<Result<Vec<f32>, String>>()?;
        let want = |n: usize, form: &str| {
            if numbers.len() == n {
                Ok(())
            } else {
                Err(format!(
                    "`{s}`: {kind} takes {n} numbers ({form}), got {}",
                    numbers.len()
                ))
            }
        };
        let v3 = |i: usize| [numbers[i], numbers[i + 1], numbers[i + 2]];
        let volume = match kind {
            "box" => {
                want(6, "X0,Y0,Z0,X1,Y1,Z1")?;
                Volume::Box {
                    min: v3(0),
                    max: v3(3),
                }
            }
            "sphere" => {
                want(4, "X,Y,Z,R")?;
                Volume::Sphere {
                    centre: v3(0),
                    radius: numbers[3],
                }
            }
            "cylinder" => {
                want(7, "X0,Y0,Z0,X1,Y1,Z1,R")?;
                Volume::Cylinder {
                    a: v3(0),
                    b: v3(3),
                    radius: numbers[6],
                }
            }
            other => {
                return Err(format!(
                    "`{s}`: `{other}` is not a volume (box, sphere, cylinder)"
                ));
            }
        };
        if let Volume::Sphere { radius, .. } | Volume::Cylinder { radius, .. } = &volume
            && *radius <= 0.0
        {
            return Err(format!("`{s}`: the radius must be positive"));
        }
        Ok(Region { label, volume })
    }
}

/// Paints each region's label (score 1) on the vertices inside it, over `labels` (created
/// when `None`); returns how many vertices each region painted.
pub fn paint_regions(
    vertices: &[Vector],
    regions: &[Region],
    labels: &mut Option<AffordanceLabels>,
) -> Vec<usize> {
    let labels = labels.get_or_insert_with(|| AffordanceLabels {
        present: Vec::new(),
        scores: vec![[0.0; 18]; vertices.len()],
        free: FreeLabels::default(),
    });
    regions
        .iter()
        .map(|r| {
            let inside: Vec<usize> = (0..vertices.len())
                .filter(|&i| r.volume.contains(vertices[i]))
                .collect();
            match &r.label {
                TaskLabel::Known(a) => {
                    if !labels.present.contains(a) {
                        labels.present.push(*a);
                        labels.present.sort();
                    }
                    for &i in &inside {
                        labels.scores[i][a.channel()] = 1.0;
                    }
                }
                TaskLabel::Free(name) => {
                    let column = labels.free.column_mut(name, vertices.len());
                    for &i in &inside {
                        column[i] = 1.0;
                    }
                }
            }
            inside.len()
        })
        .collect()
}

/// Writes a labelled object folder: `dir/mesh.ply` (the mesh with one float vertex property
/// per present label of the 18, then one per free label, by name) and `dir/object.toml`
/// naming it, with `category` when known.
pub fn write_labelled_object(
    dir: &Path,
    name: &str,
    category: Option<Category>,
    mesh: &TriangleMesh,
    labels: &AffordanceLabels,
    note: &str,
) -> Result<PathBuf, AssetError> {
    std::fs::create_dir_all(dir).map_err(|e| AssetError::io(dir, e))?;
    let mesh_path = dir.join("mesh.ply");
    let ply = PlyMesh {
        vertices: mesh.vertices.iter().map(|v| v.to_array()).collect(),
        triangles: mesh.triangles.clone(),
        vertex_properties: labels
            .present
            .iter()
            .map(|l| {
                (
                    l.name().to_string(),
                    labels.scores.iter().map(|row| row[l.channel()]).collect(),
                )
            })
            .chain(labels.free.properties())
            .collect(),
    };
    write_binary_ply(&mesh_path, &ply).map_err(|e| AssetError::parse(&mesh_path, e.to_string()))?;
    let mut toml = format!("# {note}\nname = \"{name}\"\n");
    if let Some(c) = category {
        toml.push_str(&format!("category = \"{}\"\n", c.name()));
    }
    toml.push_str("mesh = \"mesh.ply\"\n");
    let toml_path = dir.join("object.toml");
    crate::io::write_atomic(&toml_path, toml.as_bytes())
        .map_err(|e| AssetError::io(&toml_path, e))?;
    Ok(toml_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_parse_and_contain() {
        let r: Region = "grasp:sphere:0,0,0.05,0.02".parse().unwrap();
        assert_eq!(r.label, TaskLabel::Known(Affordance::Grasp));
        let free: Region = "hang:sphere:0,0,0.05,0.02".parse().unwrap();
        assert_eq!(free.label, TaskLabel::Free("hang".into()));
        assert!(r.volume.contains(Vector::new(0.0, 0.01, 0.05)));
        assert!(!r.volume.contains(Vector::new(0.0, 0.03, 0.05)));
        let c: Region = "wrap_grasp:cylinder:0,0,0,0,0,0.1,0.03".parse().unwrap();
        assert!(c.volume.contains(Vector::new(0.02, 0.0, 0.05)));
        assert!(!c.volume.contains(Vector::new(0.0, 0.0, 0.11)));
        let b: Region = "contain:box:0.1,0.1,0.1,-0.1,-0.1,0".parse().unwrap();
        assert!(b.volume.contains(Vector::new(0.0, 0.0, 0.05)));
        for bad in [
            "grasp:sphere:0,0,0",
            "Hold:sphere:0,0,0,1",
            "grasp:cone:0,0,0,1",
            "grasp:sphere:0,0,0,-1",
            "grasp:box:0,0,0,1,1,nan",
            "grasp",
        ] {
            assert!(bad.parse::<Region>().is_err(), "{bad}");
        }
    }
}
