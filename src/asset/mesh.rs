//! Triangle meshes from disk (OBJ, STL ASCII/binary, COLLADA, PLY) and the statistics a user
//! needs to trust them: size, bounding box, watertightness, volume.

use std::collections::HashMap;
use std::path::Path;

use rapier3d::math::Vector;

use super::error::AssetError;
use super::ply;

/// A triangle mesh in metres, in its own frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<Vector>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// A mesh as read from a file, with the per-vertex float properties some formats carry
/// (graspbed's PLY files hold affordance scores this way).
#[derive(Clone, Debug, Default)]
pub struct LoadedMesh {
    /// The geometry, scaled.
    pub mesh: TriangleMesh,
    /// Named per-vertex properties, one value per vertex of `mesh`.
    pub vertex_properties: Vec<(String, Vec<f32>)>,
}

/// What a user should know about a mesh before simulating it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeshStats {
    /// Number of vertices as stored.
    pub vertices: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Axis-aligned bounding box minimum, metres.
    pub aabb_min: [f32; 3],
    /// Axis-aligned bounding box maximum, metres.
    pub aabb_max: [f32; 3],
    /// Edges used by only one triangle (holes), counted after welding equal positions.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles, or twice in the same direction.
    pub non_manifold_edges: usize,
    /// Closed, manifold and consistently oriented.
    pub watertight: bool,
    /// Enclosed volume, m³ (meaningful only when watertight).
    pub volume: f32,
    /// Surface area, m².
    pub area: f32,
}

/// Meshes above this many triangles still load but are slow to decompose and cast.
pub const HUGE_TRIANGLE_COUNT: usize = 200_000;

/// The mesh file extensions graspbed reads (lower case; any case is accepted).
pub const MESH_EXTENSIONS: [&str; 6] = ["obj", "stl", "dae", "gltf", "glb", "ply"];

impl TriangleMesh {
    /// Loads a mesh file, choosing the reader by extension (any case): `.obj`, `.stl`,
    /// `.dae`, `.gltf` / `.glb`, `.ply`. `scale` multiplies each axis. The result is checked: no NaN, no
    /// out-of-range index, at least one triangle.
    pub fn load(path: &Path, scale: [f32; 3]) -> Result<LoadedMesh, AssetError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        if !path.is_file() {
            return Err(AssetError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "mesh file not found"),
            ));
        }
        let mut loaded = match ext.as_str() {
            "ply" => {
                let ply =
                    ply::read_ply(path).map_err(|e| AssetError::parse(path, e.to_string()))?;
                LoadedMesh {
                    mesh: TriangleMesh {
                        vertices: ply.vertices.iter().map(|v| Vector::from(*v)).collect(),
                        triangles: ply.triangles,
                    },
                    vertex_properties: ply.vertex_properties,
                }
            }
            "gltf" | "glb" => LoadedMesh {
                mesh: super::gltf_reader::read_gltf(path)?,
                vertex_properties: vec![],
            },
            "obj" | "stl" | "dae" => LoadedMesh {
                mesh: load_with_mesh_loader(path)?,
                vertex_properties: vec![],
            },
            _ => {
                return Err(AssetError::unsupported(
                    path,
                    format!(
                        "mesh format `.{ext}`: use OBJ, STL, COLLADA (.dae), glTF (.gltf, .glb) or PLY"
                    ),
                ));
            }
        };
        let s = Vector::from(scale);
        for v in &mut loaded.mesh.vertices {
            *v *= s;
        }
        // A negative scale mirrors the mesh: flip the winding to keep normals outward.
        if scale[0] * scale[1] * scale[2] < 0.0 {
            for t in &mut loaded.mesh.triangles {
                t.swap(1, 2);
            }
        }
        loaded.mesh.validate(path)?;
        Ok(loaded)
    }

    /// Unit normals per vertex: the area-weighted mean of its triangles' normals (zero for a
    /// vertex no triangle uses).
    pub fn vertex_normals(&self) -> Vec<Vector> {
        let mut n = vec![Vector::ZERO; self.vertices.len()];
        for (i, t) in self.triangles.iter().enumerate() {
            let [a, b, c] = self.triangle(i);
            // The cross product's length is twice the area: the weight comes for free.
            let face = (b - a).cross(c - a);
            for &v in t {
                n[v as usize] += face;
            }
        }
        n.into_iter().map(|v| v.normalize_or_zero()).collect()
    }

    /// A closed box centred at the origin with the given half extents.
    pub fn cuboid(half: [f32; 3]) -> TriangleMesh {
        let [x, y, z] = half;
        let vertices = (0..8)
            .map(|i| {
                Vector::new(
                    if i & 1 == 0 { -x } else { x },
                    if i & 2 == 0 { -y } else { y },
                    if i & 4 == 0 { -z } else { z },
                )
            })
            .collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1],
            [4, 5, 7],
            [4, 7, 6],
            [0, 1, 5],
            [0, 5, 4],
            [2, 6, 7],
            [2, 7, 3],
            [0, 4, 6],
            [0, 6, 2],
            [1, 3, 7],
            [1, 7, 5],
        ];
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    /// A closed cylinder along z centred at the origin, with `segments` sides.
    pub fn cylinder(radius: f32, height: f32, segments: usize) -> TriangleMesh {
        let n = segments.max(3);
        let h = height / 2.0;
        let mut vertices = Vec::with_capacity(2 * n + 2);
        for z in [-h, h] {
            for i in 0..n {
                let a = std::f32::consts::TAU * i as f32 / n as f32;
                vertices.push(Vector::new(radius * a.cos(), radius * a.sin(), z));
            }
        }
        vertices.push(Vector::new(0.0, 0.0, -h));
        vertices.push(Vector::new(0.0, 0.0, h));
        let (bottom, top) = (2 * n as u32, 2 * n as u32 + 1);
        let mut triangles = Vec::with_capacity(4 * n);
        for i in 0..n as u32 {
            let j = (i + 1) % n as u32;
            let (b0, b1, t0, t1) = (i, j, i + n as u32, j + n as u32);
            triangles.extend([[b0, b1, t1], [b0, t1, t0], [bottom, b1, b0], [top, t0, t1]]);
        }
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    /// Checks the mesh is usable: at least one triangle, finite coordinates, indices in range.
    pub fn validate(&self, path: &Path) -> Result<(), AssetError> {
        if self.triangles.is_empty() {
            return Err(AssetError::invalid(
                path,
                "mesh",
                "the mesh has no triangles",
            ));
        }
        if let Some(i) = self.vertices.iter().position(|v| !v.is_finite()) {
            return Err(AssetError::invalid(
                path,
                format!("vertex {i}"),
                "coordinate is NaN or infinite",
            ));
        }
        let n = self.vertices.len() as u32;
        if let Some(i) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&k| k >= n))
        {
            return Err(AssetError::invalid(
                path,
                format!("triangle {i}"),
                format!("vertex index out of range ({} vertices)", n),
            ));
        }
        Ok(())
    }

    /// The three corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Vector; 3] {
        let t = self.triangles[i];
        [
            self.vertices[t[0] as usize],
            self.vertices[t[1] as usize],
            self.vertices[t[2] as usize],
        ]
    }

    /// Axis-aligned bounding box (min, max).
    pub fn aabb(&self) -> (Vector, Vector) {
        self.vertices.iter().fold(
            (
                Vector::splat(f32::INFINITY),
                Vector::splat(f32::NEG_INFINITY),
            ),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        )
    }

    /// A copy with vertices of bit-identical position merged; `remap[i]` is the new index of
    /// old vertex `i`. STL stores every triangle corner separately, so topology (holes,
    /// watertightness) only exists after welding.
    pub fn welded(&self) -> (TriangleMesh, Vec<u32>) {
        let mut index: HashMap<[u32; 3], u32> = HashMap::with_capacity(self.vertices.len());
        let mut vertices = Vec::new();
        let remap: Vec<u32> = self
            .vertices
            .iter()
            .map(|v| {
                // +0.0 and -0.0 are the same point.
                let key = [v.x + 0.0, v.y + 0.0, v.z + 0.0].map(f32::to_bits);
                *index.entry(key).or_insert_with(|| {
                    vertices.push(*v);
                    (vertices.len() - 1) as u32
                })
            })
            .collect();
        let triangles = self
            .triangles
            .iter()
            .map(|t| t.map(|k| remap[k as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        (
            TriangleMesh {
                vertices,
                triangles,
            },
            remap,
        )
    }

    /// Size, watertightness, volume and area.
    pub fn stats(&self) -> MeshStats {
        let (welded, _) = self.welded();
        // Count each directed edge; a closed oriented manifold uses every undirected edge
        // exactly once in each direction.
        let mut directed: HashMap<(u32, u32), u32> =
            HashMap::with_capacity(welded.triangles.len() * 3);
        for t in &welded.triangles {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let mut boundary = 0;
        let mut non_manifold = 0;
        for (&(a, b), &count) in &directed {
            let reverse = directed.get(&(b, a)).copied().unwrap_or(0);
            if count > 1 || reverse > 1 {
                if a < b || reverse == 0 {
                    non_manifold += 1;
                }
            } else if reverse == 0 {
                boundary += 1;
            }
        }
        let (lo, hi) = self.aabb();
        let (mut volume, mut area) = (0.0f64, 0.0f64);
        for i in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(i).map(|v| v.as_dvec3());
            volume += a.dot(b.cross(c)) / 6.0;
            area += (b - a).cross(c - a).length() / 2.0;
        }
        MeshStats {
            vertices: self.vertices.len(),
            triangles: self.triangles.len(),
            aabb_min: lo.to_array(),
            aabb_max: hi.to_array(),
            boundary_edges: boundary,
            non_manifold_edges: non_manifold,
            watertight: boundary == 0 && non_manifold == 0 && volume > 0.0,
            volume: volume as f32,
            area: area as f32,
        }
    }

    /// Warnings about a mesh that loads but may not be what its author meant.
    pub fn warnings(&self, stats: &MeshStats) -> Vec<String> {
        let mut out = Vec::new();
        let extent = Vector::from(stats.aabb_max) - Vector::from(stats.aabb_min);
        let largest = extent.max_element();
        if largest > 3.0 {
            out.push(format!(
                "the mesh is {largest:.1} units across: if it is in millimetres, set scale = 0.001"
            ));
        } else if largest < 0.005 {
            out.push(format!(
                "the mesh is only {:.2} mm across: if it is in metres already scaled down, check `scale`",
                largest * 1000.0
            ));
        }
        if !stats.watertight {
            out.push(format!(
                "the mesh is not watertight ({} boundary and {} non-manifold edges): \
                 volume, mass and convex decomposition are approximate",
                stats.boundary_edges, stats.non_manifold_edges
            ));
        }
        if stats.triangles > HUGE_TRIANGLE_COUNT {
            out.push(format!(
                "the mesh has {} triangles: decomposition and ray casting will be slow; consider decimating it",
                stats.triangles
            ));
        }
        out
    }
}

/// OBJ, STL and COLLADA through mesh-loader, all parts merged into one mesh.
fn load_with_mesh_loader(path: &Path) -> Result<TriangleMesh, AssetError> {
    let bytes = std::fs::read(path).map_err(|e| AssetError::io(path, e))?;
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(AssetError::invalid(path, "mesh", "the file is empty"));
    }
    let loader = mesh_loader::Loader::default().merge_meshes(true);
    // mesh-loader's format detection looks at the extension case-sensitively; give it a
    // lower-case name so `finger.STL` is read as STL.
    let lower = path.with_extension(
        path.extension()
            .and_then(|e| e.to_str())
            .unwrap_or_default()
            .to_ascii_lowercase(),
    );
    let scene = crate::panic::catch(|| loader.load_from_slice(&bytes, &lower))
        .map_err(|message| {
            AssetError::parse(
                path,
                format!("the mesh reader failed on this file (corrupt mesh?): {message}"),
            )
        })?
        .map_err(|e| AssetError::parse(path, e.to_string()))?;
    let mut mesh = TriangleMesh::default();
    for part in scene.meshes {
        let base = mesh.vertices.len() as u32;
        mesh.vertices
            .extend(part.vertices.iter().map(|v| Vector::from(*v)));
        mesh.triangles
            .extend(part.faces.iter().map(|f| f.map(|k| k + base)));
    }
    // STL and many OBJ exports duplicate vertices per face; welding restores the topology and
    // shrinks the mesh for decomposition and ray casting.
    Ok(mesh.welded().0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriangleMesh {
        let v = |x: f32, y: f32, z: f32| Vector::new(x, y, z);
        let vertices = vec![
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ];
        let triangles = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn a_closed_cube_is_watertight_with_unit_volume() {
        let s = cube().stats();
        assert!(s.watertight, "{s:?}");
        assert!((s.volume - 1.0).abs() < 1e-6);
        assert!((s.area - 6.0).abs() < 1e-6);
    }

    #[test]
    fn a_missing_face_leaves_boundary_edges() {
        let mut m = cube();
        m.triangles.truncate(10);
        let s = m.stats();
        assert!(!s.watertight);
        assert_eq!(s.boundary_edges, 4);
        assert!(m.warnings(&s).iter().any(|w| w.contains("not watertight")));
    }

    #[test]
    fn welding_merges_duplicated_corners() {
        let m = cube();
        let split = TriangleMesh {
            vertices: m
                .triangles
                .iter()
                .flat_map(|t| t.map(|k| m.vertices[k as usize]))
                .collect(),
            triangles: (0..m.triangles.len() as u32)
                .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
                .collect(),
        };
        assert!(split.stats().watertight);
        assert_eq!(split.welded().0.vertices.len(), 8);
    }

    #[test]
    fn primitives_are_closed_with_the_right_volume() {
        let b = TriangleMesh::cuboid([0.025; 3]).stats();
        assert!(
            b.watertight && (b.volume - 0.05f32.powi(3)).abs() < 1e-9,
            "{b:?}"
        );
        let c = TriangleMesh::cylinder(0.025, 0.08, 256).stats();
        let exact = std::f32::consts::PI * 0.025 * 0.025 * 0.08;
        assert!(
            c.watertight && (c.volume - exact).abs() / exact < 1e-3,
            "{c:?}"
        );
    }

    #[test]
    fn validation_rejects_bad_meshes() {
        let p = Path::new("x.obj");
        assert!(TriangleMesh::default().validate(p).is_err());
        let mut m = cube();
        m.triangles.push([0, 1, 99]);
        assert!(
            m.validate(p)
                .unwrap_err()
                .to_string()
                .contains("triangle 12")
        );
        let mut m = cube();
        m.vertices[3].y = f32::NAN;
        assert!(m.validate(p).unwrap_err().to_string().contains("vertex 3"));
    }
}
