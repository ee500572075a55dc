//! Convex decomposition of object meshes for dynamic simulation (parry's VHACD), computed once
//! per mesh and cached on disk, keyed by the mesh content and the parameters.
//!
//! Dynamic triangle meshes are slow and sink into the table in rapier; a compound of convex
//! hulls is fast and stable. The exact mesh is kept elsewhere for ray casting and labels.

use std::path::{Path, PathBuf};

use parry3d::shape::SharedShape;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};
use rapier3d::math::{Pose, Vector};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::error::AssetError;
use super::mesh::TriangleMesh;

/// How an object's dynamic collision shape is made from its mesh.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct DecompositionParams {
    /// Voxel resolution along the longest axis (VHACD's `resolution`).
    #[serde(default = "default_resolution")]
    pub resolution: u32,
    /// Largest concavity a hull may keep, as a fraction of the mesh size.
    #[serde(default = "default_concavity")]
    pub concavity: f32,
    /// Upper bound on the number of hulls.
    #[serde(default = "default_max_hulls")]
    pub max_hulls: u32,
    /// Use the single convex hull of the mesh instead (exact for convex objects, and faster).
    #[serde(default)]
    pub single_hull: bool,
    /// How far (m) the simplified hulls may cut inside the exact ones (0: exact hulls). The
    /// exact hulls of a curved mesh carry 40-400 vertices each and every support-point query
    /// of the narrow phase scans them all; see [`simplify_hull`].
    #[serde(default = "default_hull_tolerance")]
    pub hull_tolerance: f32,
}

fn default_resolution() -> u32 {
    64
}
fn default_concavity() -> f32 {
    0.01
}
fn default_max_hulls() -> u32 {
    32
}
fn default_hull_tolerance() -> f32 {
    1e-3
}

impl Default for DecompositionParams {
    fn default() -> Self {
        DecompositionParams {
            resolution: default_resolution(),
            concavity: default_concavity(),
            max_hulls: default_max_hulls(),
            single_hull: false,
            hull_tolerance: default_hull_tolerance(),
        }
    }
}

/// Convex parts as vertex and triangle lists, in the mesh frame: the form that is cached.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexParts {
    /// One (vertices, triangles) per hull.
    pub hulls: Vec<(Vec<Vector>, Vec<[u32; 3]>)>,
}

const CACHE_MAGIC: &[u8; 8] = b"GBHULL02";

impl ConvexParts {
    /// Decomposes `mesh`, or reads the result from `cache_dir` when the same mesh and
    /// parameters were decomposed before. The cache file is written atomically, so
    /// concurrent processes at worst compute the same parts twice.
    pub fn of_mesh(
        mesh: &TriangleMesh,
        params: &DecompositionParams,
        cache_dir: Option<&Path>,
    ) -> Result<ConvexParts, AssetError> {
        let key = cache_key(mesh, params);
        let cache_file = cache_dir.map(|d| d.join(format!("{key}.hulls")));
        if let Some(file) = &cache_file
            && let Ok(bytes) = std::fs::read(file)
            && let Some(parts) = decode(&bytes)
        {
            return Ok(parts);
        }
        let parts = compute(mesh, params);
        if let (Some(file), Some(dir)) = (&cache_file, cache_dir) {
            // A cache that cannot be written only costs time: never fail the load for it.
            let _ = std::fs::create_dir_all(dir)
                .and_then(|_| crate::io::write_atomic(file, &encode(&parts)));
        }
        Ok(parts)
    }

    /// The compound collision shape made of these hulls. Hulls that are degenerate (flat)
    /// are skipped; `None` when none is left.
    pub fn to_shape(&self) -> Option<SharedShape> {
        let parts: Vec<(Pose, SharedShape)> = self
            .hulls
            .iter()
            .filter_map(|(v, t)| {
                SharedShape::convex_mesh(v.clone(), t).map(|s| (Pose::IDENTITY, s))
            })
            .collect();
        (!parts.is_empty()).then(|| SharedShape::compound(parts))
    }
}

/// A mesh whose volume is this close to its hull's is treated as convex: one exact hull
/// beats VHACD's voxel approximation of it.
const CONVEX_VOLUME_RATIO: f64 = 0.995;

fn compute(mesh: &TriangleMesh, params: &DecompositionParams) -> ConvexParts {
    // Meshes are checked for volume when loaded; a hull that still fails is left to VHACD.
    let hull = parry3d::transformation::try_convex_hull(&mesh.vertices).unwrap_or_default();
    let hull_mesh = TriangleMesh {
        vertices: hull.0.clone(),
        triangles: hull.1.clone(),
    };
    let (volume, hull_volume) = (mesh.stats().volume as f64, hull_mesh.stats().volume as f64);
    let tolerance = params.hull_tolerance;
    if params.single_hull || (hull_volume > 0.0 && volume >= CONVEX_VOLUME_RATIO * hull_volume) {
        return ConvexParts {
            hulls: vec![simplify_hull(hull, tolerance)],
        };
    }
    let vhacd_params = VHACDParameters {
        resolution: params.resolution,
        concavity: params.concavity,
        max_convex_hulls: params.max_hulls,
        ..VHACDParameters::default()
    };
    let decomposition = VHACD::decompose(&vhacd_params, &mesh.vertices, &mesh.triangles, true);
    let hulls = decomposition
        .compute_exact_convex_hulls(&mesh.vertices, &mesh.triangles)
        .into_iter()
        .map(|h| simplify_hull(h, tolerance))
        .collect();
    ConvexParts { hulls }
}

/// Simplifies `hull` to the fewest vertices it can find that leave none of its vertices
/// more than `tolerance` (m) outside (0: keep the exact hull). Greedy, like quickhull: start
/// from the extreme vertices along the axes and keep adding the vertex that lies farthest
/// outside the current hull. The result lies inside the exact hull.
pub fn simplify_hull(
    hull: (Vec<Vector>, Vec<[u32; 3]>),
    tolerance: f32,
) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let vertices = &hull.0;
    if tolerance <= 0.0 || vertices.len() <= 8 {
        return hull;
    }
    let mut chosen: Vec<usize> = Vec::new();
    for axis in 0..3 {
        let key = |i: &usize| vertices[*i][axis];
        let by = |a: &usize, b: &usize| key(a).total_cmp(&key(b));
        for i in [
            (0..vertices.len()).min_by(by),
            (0..vertices.len()).max_by(by),
        ]
        .into_iter()
        .flatten()
        {
            if !chosen.contains(&i) {
                chosen.push(i);
            }
        }
    }
    while chosen.len() < vertices.len() {
        let subset: Vec<Vector> = chosen.iter().map(|&i| vertices[i]).collect();
        // A needle-like hull can have the same two vertices extreme along every axis: fewer
        // than three points span no hull yet, so grow the subset by the vertex farthest
        // from it first.
        let Ok(simplified) = parry3d::transformation::try_convex_hull(&subset) else {
            let far = (0..vertices.len())
                .filter(|i| !chosen.contains(i))
                .max_by(|&a, &b| {
                    let d = |i: usize| {
                        subset
                            .iter()
                            .map(|p| p.distance(vertices[i]))
                            .fold(f32::INFINITY, f32::min)
                    };
                    d(a).total_cmp(&d(b))
                });
            match far {
                Some(i) => chosen.push(i),
                None => break,
            }
            continue;
        };
        let (worst, distance) = farthest_outside(&simplified, vertices);
        if distance <= tolerance {
            return simplified;
        }
        if chosen.contains(&worst) {
            break;
        }
        chosen.push(worst);
    }
    hull
}

/// The point of `points` farthest outside the convex `hull` and its distance, by the planes
/// of the hull's faces (a lower bound of the Euclidean distance, exact where a face is the
/// nearest feature); an infinite distance for a hull without volume.
fn farthest_outside(hull: &(Vec<Vector>, Vec<[u32; 3]>), points: &[Vector]) -> (usize, f32) {
    let (vertices, triangles) = hull;
    if vertices.is_empty() {
        return (0, f32::INFINITY);
    }
    let centre = vertices.iter().copied().sum::<Vector>() / vertices.len() as f32;
    let planes: Vec<(Vector, Vector)> = triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|k| vertices[k as usize]);
            let n = (b - a).cross(c - a).try_normalize()?;
            // Outward: away from the centre.
            Some((a, if n.dot(centre - a) > 0.0 { -n } else { n }))
        })
        .collect();
    let inradius = planes
        .iter()
        .map(|(a, n)| n.dot(*a - centre))
        .fold(f32::INFINITY, f32::min);
    if planes.len() < 4 || inradius <= 0.0 {
        // Flat so far: the first point off the plane is as good as any.
        return (points.len().saturating_sub(1), f32::INFINITY);
    }
    points
        .iter()
        .map(|p| {
            planes
                .iter()
                .map(|(a, n)| n.dot(*p - *a))
                .fold(0f32, f32::max)
        })
        .enumerate()
        .fold(
            (0, 0f32),
            |best, (i, d)| if d > best.1 { (i, d) } else { best },
        )
}

/// SHA-256 over the mesh bytes and the parameters: any change to either gives a new entry.
fn cache_key(mesh: &TriangleMesh, params: &DecompositionParams) -> String {
    let mut h = Sha256::new();
    h.update(CACHE_MAGIC);
    for v in &mesh.vertices {
        for c in v.to_array() {
            h.update(c.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for k in t {
            h.update(k.to_le_bytes());
        }
    }
    h.update(params.resolution.to_le_bytes());
    h.update(params.concavity.to_le_bytes());
    h.update(params.max_hulls.to_le_bytes());
    h.update([params.single_hull as u8]);
    h.update(params.hull_tolerance.to_le_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn encode(parts: &ConvexParts) -> Vec<u8> {
    let mut out = CACHE_MAGIC.to_vec();
    out.extend((parts.hulls.len() as u32).to_le_bytes());
    for (vertices, triangles) in &parts.hulls {
        out.extend((vertices.len() as u32).to_le_bytes());
        out.extend((triangles.len() as u32).to_le_bytes());
        for v in vertices {
            for c in v.to_array() {
                out.extend(c.to_le_bytes());
            }
        }
        for t in triangles {
            for k in t {
                out.extend(k.to_le_bytes());
            }
        }
    }
    out
}

/// Reads a cache file; `None` for anything malformed (it is then recomputed).
fn decode(bytes: &[u8]) -> Option<ConvexParts> {
    let mut r = bytes.strip_prefix(CACHE_MAGIC)?;
    let mut u32_ = || -> Option<u32> {
        let (head, rest) = r.split_first_chunk::<4>()?;
        r = rest;
        Some(u32::from_le_bytes(*head))
    };
    let parts = decode_hulls(&mut u32_)?;
    r.is_empty().then_some(parts)
}

fn decode_hulls(u32_: &mut impl FnMut() -> Option<u32>) -> Option<ConvexParts> {
    let n = u32_()? as usize;
    let mut hulls = Vec::with_capacity(n.min(4096));
    for _ in 0..n {
        let nv = u32_()? as usize;
        let nt = u32_()? as usize;
        let mut vertices = Vec::with_capacity(nv.min(1 << 20));
        for _ in 0..nv {
            let mut c = [0f32; 3];
            for x in &mut c {
                *x = f32::from_bits(u32_()?);
            }
            vertices.push(Vector::from(c));
        }
        let mut triangles = Vec::with_capacity(nt.min(1 << 20));
        for _ in 0..nt {
            let t = [u32_()?, u32_()?, u32_()?];
            if t.iter().any(|&k| k as usize >= nv) {
                return None;
            }
            triangles.push(t);
        }
        hulls.push((vertices, triangles));
    }
    Some(ConvexParts { hulls })
}

/// Where decompositions are cached: `$GRASPBED_CACHE_DIR`, else `$XDG_CACHE_HOME/graspbed`,
/// else `~/.cache/graspbed`, else the system temporary folder.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("GRASPBED_CACHE_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("graspbed");
    }
    if let Some(home) = std::env::var_os("HOME") {
        return PathBuf::from(home).join(".cache").join("graspbed");
    }
    std::env::temp_dir().join("graspbed-cache")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn torus_like() -> TriangleMesh {
        // A square ring: four boxes' worth of concavity, made as a closed grid torus.
        let (n, m) = (24, 8);
        let mut vertices = Vec::new();
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            for j in 0..m {
                let b = j as f32 / m as f32 * std::f32::consts::TAU;
                let r = 0.04 + 0.012 * b.cos();
                vertices.push(Vector::new(r * a.cos(), r * a.sin(), 0.012 * b.sin()));
            }
        }
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let p = |i: usize, j: usize| ((i % n) * m + (j % m)) as u32;
                triangles.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                triangles.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn cached_parts_equal_computed_parts() {
        let dir = std::env::temp_dir().join(format!("graspbed-convex-test-{}", std::process::id()));
        let mesh = torus_like();
        let params = DecompositionParams::default();
        let fresh = ConvexParts::of_mesh(&mesh, &params, Some(&dir)).unwrap();
        assert!(fresh.hulls.len() > 1, "a ring needs several hulls");
        let cached = ConvexParts::of_mesh(&mesh, &params, Some(&dir)).unwrap();
        assert_eq!(fresh, cached);
        assert_eq!(decode(&encode(&fresh)), Some(fresh.clone()));
        assert!(decode(&encode(&fresh)[..20]).is_none());
        assert!(fresh.to_shape().is_some());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_key_changes_with_mesh_and_parameters() {
        let mesh = torus_like();
        let p = DecompositionParams::default();
        let k = cache_key(&mesh, &p);
        assert_ne!(
            k,
            cache_key(
                &mesh,
                &DecompositionParams {
                    resolution: 32,
                    ..p
                }
            )
        );
        let mut moved = mesh.clone();
        moved.vertices[0].x += 1e-4;
        assert_ne!(k, cache_key(&moved, &p));
    }

    /// The outward face planes of a hull, for an independent inside test.
    fn contains(hull: &(Vec<Vector>, Vec<[u32; 3]>), p: Vector) -> bool {
        let centre = hull.0.iter().copied().sum::<Vector>() / hull.0.len() as f32;
        hull.1.iter().all(|t| {
            let [a, b, c] = t.map(|k| hull.0[k as usize]);
            let Some(n) = (b - a).cross(c - a).try_normalize() else {
                return true;
            };
            let n = if n.dot(centre - a) > 0.0 { -n } else { n };
            n.dot(p - a) <= 1e-6
        })
    }

    #[test]
    fn simplified_hulls_cut_at_most_the_tolerance_inside() {
        let (r, h, tolerance) = (0.025f32, 0.08f32, 1e-3f32);
        let mesh = TriangleMesh::cylinder(r, h, 128);
        let exact = parry3d::transformation::convex_hull(&mesh.vertices);
        let simplified = simplify_hull(exact.clone(), tolerance);
        // A 1 mm chord sagitta on a 25 mm circle needs 12 sides per rim: far fewer than 128.
        assert!(simplified.0.len() < 48, "{} vertices", simplified.0.len());
        assert!(simplified.0.iter().all(|v| exact.0.contains(v)));
        // The cylinder shrunk by the tolerance lies inside the simplified hull...
        for k in 0..360 {
            let a = (k as f32).to_radians();
            for z in [0.001 - h / 2.0, 0.0, h / 2.0 - 0.001] {
                let p = Vector::new(a.cos(), a.sin(), 0.0) * (r - tolerance - 1e-5) + Vector::Z * z;
                assert!(contains(&simplified, p), "{p:?} is cut away");
            }
        }
        // ...but the simplification really cut: some exact vertex lies outside.
        let cut = exact.0.iter().any(|&v| !contains(&simplified, v));
        assert!(cut);
        assert_eq!(
            simplify_hull(exact.clone(), 0.0),
            exact,
            "0 keeps the exact hull"
        );
    }

    #[test]
    fn a_needle_whose_ends_are_extreme_along_every_axis_simplifies_without_panicking() {
        // Along the diagonal, the two end points are the extremes in x, y and z.
        let mut points = vec![Vector::ZERO, Vector::splat(0.1)];
        let (u, w) = (
            Vector::new(1.0, -1.0, 0.0).normalize(),
            Vector::new(1.0, 1.0, -2.0).normalize(),
        );
        for k in 1..10 {
            let t = k as f32 / 10.0;
            for (a, b) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                points.push(Vector::splat(0.1 * t) + (u * a + w * b) * 1e-3);
            }
        }
        let exact = parry3d::transformation::convex_hull(&points);
        assert!(exact.0.len() > 8);
        let simplified = simplify_hull(exact.clone(), 1e-4);
        assert!(simplified.0.len() >= 4 && simplified.0.iter().all(|v| exact.0.contains(v)));
    }

    #[test]
    fn simplifying_a_thin_blade_keeps_both_faces() {
        // An elliptic blade 10 cm x 3 cm, 2 mm thick: a subset on one face would be flat.
        let mut points = Vec::new();
        for k in 0..200 {
            let a = k as f32 / 200.0 * std::f32::consts::TAU;
            for z in [-0.001f32, 0.001] {
                points.push(Vector::new(0.05 * a.cos(), 0.015 * a.sin(), z));
            }
        }
        let exact = parry3d::transformation::convex_hull(&points);
        let simplified = simplify_hull(exact.clone(), 1e-3);
        let volume = |h: &(Vec<Vector>, Vec<[u32; 3]>)| {
            TriangleMesh {
                vertices: h.0.clone(),
                triangles: h.1.clone(),
            }
            .stats()
            .volume
        };
        assert!(simplified.0.len() < exact.0.len() / 4);
        assert!(volume(&simplified) > 0.9 * volume(&exact));
        let zs = simplified.0.iter().map(|v| v.z);
        assert_eq!(zs.clone().fold(f32::MAX, f32::min), -0.001);
        assert_eq!(zs.fold(f32::MIN, f32::max), 0.001);
    }
}
