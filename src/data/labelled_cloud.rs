//! Labelled clouds to take labels from (`graspbed annotate --from-cloud`): a graspbed NPZ
//! sample, a PLY with label-named vertex properties, and the alignment of a normalised cloud
//! (centred and scaled into the unit sphere, as 3D AffordanceNet and `graspbed gen` write
//! them) back onto the mesh it was sampled from.

use std::path::Path;

use rapier3d::math::Vector;

use crate::asset::annotate::{LabelledCloud, NearestPoints};
use crate::asset::{Affordance, AssetError, ObjectAsset};

/// Reads a labelled cloud by its extension: `.npz` (a graspbed sample: `points` and
/// `labels`), `.ply` (points with one float property per label name) or `.pkl` (a 3D
/// AffordanceNet pickle, see [`crate::sensor::io::read_pkl_cloud`]). `shape_id` picks the
/// entry of a multi-shape file and `view` the view of a partial-view entry.
pub fn read(
    path: &Path,
    shape_id: Option<&str>,
    view: Option<&str>,
) -> Result<LabelledCloud, AssetError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    for (flag, given) in [
        ("--shape-id", shape_id.is_some()),
        ("--view", view.is_some()),
    ] {
        if given && ext != "pkl" {
            return Err(AssetError::invalid(
                path,
                flag,
                "only a multi-shape file (a 3D AffordanceNet pickle) has entries to choose from",
            ));
        }
    }
    match ext.as_str() {
        "npz" => {
            let parse = |m: String| AssetError::parse(path, m);
            let mut cloud = crate::sensor::io::npz::read_cloud_npz(path).map_err(parse)?;
            if cloud.labels.is_empty() {
                return Err(AssetError::invalid(
                    path,
                    "labels",
                    "the sample has no labels",
                ));
            }
            // graspbed's samples keep the points before normalisation and, for a view, the
            // object's pose: their points go back to the mesh frame exactly.
            let mut archive = crate::sensor::io::npz::NpzReader::open(path).map_err(parse)?;
            let in_mesh_frame = match archive.f32_rows("world_points", 3).map_err(parse)? {
                Some(w) if w.len() == cloud.points.len() * 3 => {
                    let pose = archive
                        .f32_rows("object_pose", 4)
                        .map_err(parse)?
                        .filter(|m| m.len() == 16);
                    cloud.points = w
                        .chunks_exact(3)
                        .map(|c| {
                            let p = Vector::new(c[0], c[1], c[2]);
                            match &pose {
                                // R^T (p - t): the columns of R are the object's axes.
                                Some(m) => {
                                    let d = p - Vector::new(m[3], m[7], m[11]);
                                    [
                                        m[0] * d.x + m[4] * d.y + m[8] * d.z,
                                        m[1] * d.x + m[5] * d.y + m[9] * d.z,
                                        m[2] * d.x + m[6] * d.y + m[10] * d.z,
                                    ]
                                }
                                None => p.to_array(),
                            }
                        })
                        .collect();
                    if let Some(m) = &pose {
                        cloud.normals = cloud
                            .normals
                            .iter()
                            .map(|n| {
                                [
                                    m[0] * n[0] + m[4] * n[1] + m[8] * n[2],
                                    m[1] * n[0] + m[5] * n[1] + m[9] * n[2],
                                    m[2] * n[0] + m[6] * n[1] + m[10] * n[2],
                                ]
                            })
                            .collect();
                    }
                    true
                }
                _ => false,
            };
            // Every label a sample's class has is a channel of its rows; keep those that
            // score somewhere, so the result names only what the cloud says.
            let present = scoring_labels(&cloud.labels, Affordance::ALL);
            Ok(LabelledCloud {
                points: cloud.points,
                scores: cloud.labels,
                present,
                free: crate::asset::FreeLabels::default(),
                normals: cloud.normals,
                in_mesh_frame,
                category: None,
            })
        }
        "ply" => LabelledCloud::from_ply(path),
        "pkl" => {
            let pickled = crate::sensor::io::read_pkl_cloud(path, shape_id, view)?;
            let mut scores = vec![[0.0f32; 18]; pickled.points.len()];
            for (label, column) in &pickled.labels {
                for (row, s) in scores.iter_mut().zip(column) {
                    row[label.channel()] = *s;
                }
            }
            let present = scoring_labels(&scores, pickled.labels.iter().map(|(l, _)| *l));
            Ok(LabelledCloud {
                points: pickled.points,
                scores,
                present,
                free: crate::asset::FreeLabels::default(),
                // The benchmark's clouds carry no normals; they are centred and scaled.
                normals: Vec::new(),
                in_mesh_frame: false,
                category: Some(pickled.category),
            })
        }
        _ => Err(AssetError::unsupported(
            path,
            "a labelled cloud is a graspbed .npz sample, a .ply with label properties or a 3D \
             AffordanceNet .pkl",
        )),
    }
    .and_then(|c| {
        if c.points.is_empty() {
            Err(AssetError::invalid(
                path,
                "points",
                "the cloud has no points",
            ))
        } else {
            Ok(c)
        }
    })
}

/// The labels among `candidates` that score somewhere in `rows`: a file that writes every
/// label's column (graspbed's samples, the benchmark's pickles) names only what it marks.
fn scoring_labels(
    rows: &[[f32; 18]],
    candidates: impl IntoIterator<Item = Affordance>,
) -> Vec<Affordance> {
    candidates
        .into_iter()
        .filter(|l| rows.iter().any(|r| r[l.channel()] > 0.0))
        .collect()
}

/// Maps a cloud given up to translation and scale (normalised: centred on its centroid and
/// scaled into the unit sphere, as 3D AffordanceNet and `graspbed gen` write them) into the
/// mesh frame: an initial match of centroids and RMS radii against points spread over the
/// mesh surface, then iterations of nearest-point fitting of one scale and one translation.
/// Returns the cloud's points in the mesh frame.
pub fn align_to_mesh(cloud: &[[f32; 3]], object: &ObjectAsset) -> Vec<[f32; 3]> {
    let n = 20_000.max(cloud.len() * 4);
    let surface = crate::sensor::sampling::sample_surface(object, n, 0).points;
    let stats = |pts: &[[f32; 3]]| {
        let n = pts.len().max(1) as f32;
        let c = pts.iter().fold(Vector::ZERO, |s, p| s + Vector::from(*p)) / n;
        let rms = (pts
            .iter()
            .map(|p| Vector::from(*p).distance_squared(c))
            .sum::<f32>()
            / n)
            .sqrt();
        (c, rms)
    };
    let (cm, rm) = stats(&surface);
    let (cc, rc) = stats(cloud);
    let mut s = rm / rc.max(f32::MIN_POSITIVE);
    let mut t = cm - cc * s;
    let index = NearestPoints::new(&surface);
    for _ in 0..20 {
        // Least squares of s * p + t ≈ q over the nearest pairs.
        let pairs: Vec<(Vector, Vector)> = cloud
            .iter()
            .map(|p| {
                let p = Vector::from(*p);
                let (i, _) = index.nearest((p * s + t).to_array());
                (p, Vector::from(surface[i]))
            })
            .collect();
        let n = pairs.len() as f32;
        let pm = pairs.iter().fold(Vector::ZERO, |a, (p, _)| a + *p) / n;
        let qm = pairs.iter().fold(Vector::ZERO, |a, (_, q)| a + *q) / n;
        let (num, den) = pairs.iter().fold((0.0, 0.0), |(a, b), (p, q)| {
            (a + (*p - pm).dot(*q - qm), b + (*p - pm).length_squared())
        });
        let s_new = if den > 0.0 { num / den } else { s };
        let t_new = qm - pm * s_new;
        let done = (s_new - s).abs() < 1e-6 * s.abs() && t_new.distance(t) < 1e-7;
        (s, t) = (s_new, t_new);
        if done {
            break;
        }
    }
    cloud
        .iter()
        .map(|p| (Vector::from(*p) * s + t).to_array())
        .collect()
}

/// Points spread over the mesh surface for [`normals_from_mesh`]: about 1 mm apart on a
/// mug, well below the 4-5 mm walls of the shipped objects, so a point's nearest sample lies
/// on its own side of a wall.
const NORMAL_SAMPLES: usize = 100_000;

/// Unit normals for a cloud that has none (3D AffordanceNet's pickles, a PLY of points),
/// from the mesh it was aligned onto: each point takes the normal of the nearest of many
/// points spread over the mesh surface. The cloud lies on that surface, so this tells the
/// inside of a thin wall from its outside, and the transfer then carries labels only
/// between points and vertices that face the same way (see
/// [`transfer_nearest`](crate::asset::annotate::transfer_nearest)).
pub fn normals_from_mesh(points: &[[f32; 3]], object: &ObjectAsset) -> Vec<[f32; 3]> {
    let surface = crate::sensor::sampling::sample_surface(object, NORMAL_SAMPLES, 0);
    if surface.points.is_empty() {
        return Vec::new();
    }
    let index = NearestPoints::new(&surface.points);
    points
        .iter()
        .map(|p| surface.normals[index.nearest(*p).0])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::TriangleMesh;

    #[test]
    fn a_normalised_cloud_is_aligned_back_onto_its_mesh() {
        let options = crate::asset::object::ObjectOptions {
            cache_dir: None,
            ..Default::default()
        };
        let object =
            ObjectAsset::from_mesh("box", TriangleMesh::cuboid([0.03, 0.02, 0.05]), &options)
                .unwrap();
        let surface = crate::sensor::sampling::sample_surface(&object, 3000, 7).points;
        // Normalise as the benchmark does: centroid at the origin, inside the unit sphere.
        let n = surface.len() as f32;
        let c = surface
            .iter()
            .fold(Vector::ZERO, |s, p| s + Vector::from(*p))
            / n;
        let r = surface
            .iter()
            .map(|p| Vector::from(*p).distance(c))
            .fold(0.0, f32::max);
        let normalised: Vec<[f32; 3]> = surface
            .iter()
            .map(|p| ((Vector::from(*p) - c) / r + Vector::new(0.3, -0.2, 0.1)).to_array())
            .collect();
        let back = align_to_mesh(&normalised, &object);
        let err = back
            .iter()
            .zip(&surface)
            .map(|(a, b)| Vector::from(*a).distance(Vector::from(*b)))
            .fold(0.0, f32::max);
        assert!(err < 1e-3, "{err} m");
    }
}
