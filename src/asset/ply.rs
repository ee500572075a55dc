//! PLY triangle meshes with per-vertex float properties, the format object assets ship in.
//!
//! Affordance labels travel as extra vertex properties named after the label (`grasp`,
//! `wrap_grasp`, ...), so one file holds both the geometry the simulator collides with and
//! the ground truth the benchmark scores against. Writing is always binary little-endian and
//! byte-deterministic (the same mesh gives the same bytes on every machine, no timestamps), so
//! generated assets can be committed and diffed. Reading accepts what other tools export:
//! ASCII or binary of either endianness, coordinates of any numeric type, polygons of any
//! size (fan-triangulated), extra elements (ignored).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

/// A triangle mesh with optional per-vertex float properties (e.g. affordance scores named by
/// label).
#[derive(Clone, Debug, PartialEq)]
pub struct PlyMesh {
    /// Vertex positions, in the file's units (metres for shipped assets).
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
    /// Named per-vertex values, each with exactly one value per vertex, in file order.
    pub vertex_properties: Vec<(String, Vec<f32>)>,
}

impl PlyMesh {
    /// The values of the vertex property called `name`, if the mesh has one.
    pub fn property(&self, name: &str) -> Option<&[f32]> {
        self.vertex_properties
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Checks what a PLY writer needs: property lengths match the vertex count, property names
    /// are single header tokens and unique, indices are in range, coordinates are finite.
    /// Returns the first problem found, in words.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.vertices.len();
        if u32::try_from(n).is_err() {
            return Err(format!("{n} vertices do not fit 32-bit indices"));
        }
        if let Some(i) = self
            .vertices
            .iter()
            .position(|v| v.iter().any(|c| !c.is_finite()))
        {
            return Err(format!("vertex {i} has a non-finite coordinate"));
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(format!(
                    "triangle {t} uses vertex {bad} but the mesh has {n} vertices"
                ));
            }
        }
        for (k, (name, values)) in self.vertex_properties.iter().enumerate() {
            let is_token = !name.is_empty() && name.chars().all(|c| c.is_ascii_graphic());
            // Normals and colours may be written (point clouds carry normals); only the
            // coordinates are the writer's own.
            if !is_token || ["x", "y", "z"].contains(&name.as_str()) {
                return Err(format!(
                    "vertex property name `{name}` is not a usable PLY property name"
                ));
            }
            if self.vertex_properties[..k].iter().any(|(n, _)| n == name) {
                return Err(format!("vertex property `{name}` appears twice"));
            }
            if values.len() != n {
                return Err(format!(
                    "vertex property `{name}` has {} values for {n} vertices",
                    values.len()
                ));
            }
        }
        Ok(())
    }
}

/// Vertex property names with a conventional meaning (position, normal, colour, texture
/// coordinates). Reading drops all but x, y, z, so that `vertex_properties` only holds the
/// non-standard channels a caller asked a tool to carry, such as affordance scores.
const STANDARD_VERTEX_PROPERTIES: &[&str] = &[
    "x",
    "y",
    "z",
    "nx",
    "ny",
    "nz",
    "normal_x",
    "normal_y",
    "normal_z",
    "red",
    "green",
    "blue",
    "alpha",
    "r",
    "g",
    "b",
    "a",
    "diffuse_red",
    "diffuse_green",
    "diffuse_blue",
    "diffuse_alpha",
    "s",
    "t",
    "u",
    "v",
    "texture_u",
    "texture_v",
    "texture_s",
    "texture_t",
    "tu",
    "tv",
];

/// Whether `name` is a vertex property with a conventional meaning (position, normal,
/// colour, texture coordinate), never a label's.
pub fn is_standard_vertex_property(name: &str) -> bool {
    STANDARD_VERTEX_PROPERTIES.contains(&name)
}

/// What went wrong reading or writing a PLY file. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlyError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The header or payload is not valid PLY (this includes truncated files).
    #[error("{}: not a valid PLY file: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The parser's description, with the line where known.
        message: String,
    },
    /// The file is valid PLY but does not describe a usable mesh.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is missing or out of range.
        message: String,
    },
}

impl PlyError {
    fn invalid(path: &Path, message: impl Into<String>) -> PlyError {
        PlyError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Encodes `mesh` as binary little-endian PLY 1.0: vertex `float x, y, z` followed by one
/// `float` per named property, faces as `list uchar int vertex_indices`.
///
/// The output depends only on the mesh, so equal meshes give equal bytes. The mesh should
/// pass [`PlyMesh::validate`] (as [`write_binary_ply`] checks); for a mesh that does not, the
/// bytes are still produced, with missing property values written as 0, but may not read back.
pub fn encode_binary_ply(mesh: &PlyMesh) -> Vec<u8> {
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    let _ = writeln!(header, "element vertex {}", mesh.vertices.len());
    for axis in ["x", "y", "z"] {
        let _ = writeln!(header, "property float {axis}");
    }
    for (name, _) in &mesh.vertex_properties {
        let _ = writeln!(header, "property float {name}");
    }
    let _ = writeln!(header, "element face {}", mesh.triangles.len());
    header.push_str("property list uchar int vertex_indices\nend_header\n");

    let floats_per_vertex = 3 + mesh.vertex_properties.len();
    let mut bytes = Vec::with_capacity(
        header.len() + mesh.vertices.len() * floats_per_vertex * 4 + mesh.triangles.len() * 13,
    );
    bytes.extend_from_slice(header.as_bytes());
    for (i, v) in mesh.vertices.iter().enumerate() {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
        for (_, values) in &mesh.vertex_properties {
            let value = values.get(i).copied().unwrap_or(0.0);
            bytes.extend_from_slice(&value.to_le_bytes());
        }
    }
    for tri in &mesh.triangles {
        bytes.push(3);
        for &i in tri {
            // PLY's `int` is signed; indices beyond i32::MAX cannot be represented and are
            // rejected by validate() (vertex counts are capped well below that in practice).
            bytes.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    bytes
}

/// Writes `mesh` to `path` as binary little-endian PLY (see [`encode_binary_ply`]).
///
/// The mesh is validated first. The file is written atomically: to a temporary file in the
/// same folder, then renamed, so a reader never sees a half-written mesh.
pub fn write_binary_ply(path: &Path, mesh: &PlyMesh) -> Result<(), PlyError> {
    mesh.validate()
        .map_err(|m| PlyError::invalid(path, format!("cannot write mesh: {m}")))?;
    if mesh.vertices.len() > i32::MAX as usize {
        return Err(PlyError::invalid(
            path,
            "too many vertices for PLY int indices",
        ));
    }
    crate::io::write_atomic(path, &encode_binary_ply(mesh)).map_err(|source| PlyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a PLY mesh: ASCII, binary little- or big-endian.
///
/// Vertex `x, y, z` may have any numeric type; faces are lists of any length, polygons are
/// fan-triangulated. Every other scalar vertex property with a non-standard name (not a
/// normal, colour or texture coordinate) becomes a `vertex_property`. Other elements are
/// ignored. A file without a `face` element reads as a mesh without triangles (a point cloud).
///
/// Malformed or truncated input, faces with fewer than three or out-of-range indices, a
/// missing coordinate, and non-finite values all give an error naming the file.
pub fn read_ply(path: &Path) -> Result<PlyMesh, PlyError> {
    let bytes = std::fs::read(path).map_err(|source| PlyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode_ply(path, &bytes)
}

/// Parses the bytes of a PLY file; `path` only names the file in errors.
fn decode_ply(path: &Path, bytes: &[u8]) -> Result<PlyMesh, PlyError> {
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut &bytes[..])
        .map_err(|e| PlyError::Malformed {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;

    let vertex_def = ply
        .header
        .elements
        .get("vertex")
        .ok_or_else(|| PlyError::invalid(path, "no `vertex` element"))?;
    let empty = Vec::new();
    let vertex_rows = ply.payload.get("vertex").unwrap_or(&empty);
    if vertex_rows.len() != vertex_def.count {
        return Err(PlyError::Malformed {
            path: path.to_path_buf(),
            message: format!(
                "header declares {} vertices, payload has {}",
                vertex_def.count,
                vertex_rows.len()
            ),
        });
    }

    let kept: Vec<&str> = vertex_def
        .properties
        .keys()
        .map(String::as_str)
        .filter(|name| !STANDARD_VERTEX_PROPERTIES.contains(name))
        .collect();
    let mut vertices = Vec::with_capacity(vertex_rows.len());
    let mut columns: Vec<Vec<f32>> = vec![Vec::with_capacity(vertex_rows.len()); kept.len()];
    let mut scalar_column = vec![true; kept.len()];
    for (i, row) in vertex_rows.iter().enumerate() {
        let mut p = [0.0f32; 3];
        for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
            let value = row.get(name).and_then(scalar).ok_or_else(|| {
                PlyError::invalid(
                    path,
                    format!("vertex {i} has no numeric `{name}` coordinate"),
                )
            })?;
            if !value.is_finite() {
                return Err(PlyError::invalid(
                    path,
                    format!("vertex {i} has non-finite `{name}` = {value}"),
                ));
            }
            p[axis] = value as f32;
        }
        vertices.push(p);
        for (k, name) in kept.iter().enumerate() {
            if !scalar_column[k] {
                continue;
            }
            match row.get(*name).and_then(scalar) {
                Some(value) if value.is_finite() => columns[k].push(value as f32),
                Some(value) => {
                    return Err(PlyError::invalid(
                        path,
                        format!("vertex {i} has non-finite `{name}` = {value}"),
                    ));
                }
                // A list-valued property is not a per-vertex score: drop the whole column.
                None => scalar_column[k] = false,
            }
        }
    }
    let vertex_properties = kept
        .iter()
        .zip(columns)
        .zip(&scalar_column)
        .filter(|(_, keep)| **keep)
        .map(|((name, values), _)| (name.to_string(), values))
        .collect();

    let mut triangles = Vec::new();
    if let Some(face_def) = ply.header.elements.get("face") {
        let faces = ply.payload.get("face").unwrap_or(&empty);
        if faces.len() != face_def.count {
            return Err(PlyError::Malformed {
                path: path.to_path_buf(),
                message: format!(
                    "header declares {} faces, payload has {}",
                    face_def.count,
                    faces.len()
                ),
            });
        }
        let key = ["vertex_indices", "vertex_index"]
            .into_iter()
            .find(|k| face_def.properties.contains_key(*k))
            .ok_or_else(|| {
                PlyError::invalid(path, "`face` element has no `vertex_indices` list")
            })?;
        let n = vertices.len();
        for (f, row) in faces.iter().enumerate() {
            let indices = row.get(key).and_then(index_list).ok_or_else(|| {
                PlyError::invalid(path, format!("face {f}: `{key}` is not a list of integers"))
            })?;
            if indices.len() < 3 {
                return Err(PlyError::invalid(
                    path,
                    format!("face {f} has {} vertices, at least 3 needed", indices.len()),
                ));
            }
            if let Some(&bad) = indices.iter().find(|&&i| i < 0 || i as u64 >= n as u64) {
                return Err(PlyError::invalid(
                    path,
                    format!("face {f} uses vertex {bad} but the file has {n} vertices"),
                ));
            }
            // In range of a Vec length, and n fits u32 whenever any index is valid.
            let idx = |k: usize| indices[k] as u32;
            for k in 1..indices.len() - 1 {
                triangles.push([idx(0), idx(k), idx(k + 1)]);
            }
        }
    }
    if u32::try_from(vertices.len()).is_err() {
        return Err(PlyError::invalid(
            path,
            "too many vertices for 32-bit indices",
        ));
    }

    Ok(PlyMesh {
        vertices,
        triangles,
        vertex_properties,
    })
}

/// A scalar property as f64 (exact for every PLY scalar type); `None` for lists.
fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v.into(),
        Property::UChar(v) => v.into(),
        Property::Short(v) => v.into(),
        Property::UShort(v) => v.into(),
        Property::Int(v) => v.into(),
        Property::UInt(v) => v.into(),
        Property::Float(v) => v.into(),
        Property::Double(v) => v,
        _ => return None,
    })
}

/// An integer list property as i64; `None` for scalars and float lists.
fn index_list(p: &Property) -> Option<Vec<i64>> {
    fn widen<T: Copy + Into<i64>>(v: &[T]) -> Vec<i64> {
        v.iter().map(|&x| x.into()).collect()
    }
    Some(match p {
        Property::ListChar(v) => widen(v),
        Property::ListUChar(v) => widen(v),
        Property::ListShort(v) => widen(v),
        Property::ListUShort(v) => widen(v),
        Property::ListInt(v) => widen(v),
        Property::ListUInt(v) => widen(v),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file in the system temp dir, unique to this process; the tests remove what they
    /// write.
    fn temp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("graspbed-ply-test-{}-{name}", std::process::id()))
    }

    fn tetrahedron() -> PlyMesh {
        PlyMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            vertex_properties: vec![
                ("grasp".into(), vec![1.0, 0.5, 0.0, 0.25]),
                ("wrap_grasp".into(), vec![0.0, 0.0, 1.0, 0.125]),
            ],
        }
    }

    #[test]
    fn binary_round_trip_is_exact() {
        let path = temp_path("round_trip.ply");
        let mesh = tetrahedron();
        write_binary_ply(&path, &mesh).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), encode_binary_ply(&mesh));
        assert_eq!(read_ply(&path).unwrap(), mesh);
        assert_eq!(encode_binary_ply(&mesh), encode_binary_ply(&mesh.clone()));
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn ascii_with_standard_properties_and_quad() {
        let text = "ply\nformat ascii 1.0\ncomment made by hand\n\
            element vertex 4\nproperty double x\nproperty double y\nproperty double z\n\
            property float nx\nproperty float ny\nproperty float nz\n\
            property uchar red\nproperty uchar green\nproperty uchar blue\n\
            property float contain\n\
            element face 1\nproperty list uchar uint vertex_indices\n\
            element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n\
            0 0 0 0 0 1 255 0 0 0.5\n1 0 0 0 0 1 255 0 0 1\n\
            1 1 0 0 0 1 255 0 0 0\n0 1 0 0 0 1 255 0 0 0.25\n4 0 1 2 3\n0 1\n";
        let mesh = decode_ply(Path::new("quad.ply"), text.as_bytes()).unwrap();
        assert_eq!(mesh.vertices.len(), 4);
        assert_eq!(mesh.vertices[2], [1.0, 1.0, 0.0]);
        // A quad becomes a fan of two triangles around its first vertex.
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(mesh.vertex_properties.len(), 1);
        assert_eq!(mesh.property("contain"), Some(&[0.5, 1.0, 0.0, 0.25][..]));
    }

    #[test]
    fn big_endian_binary_is_read() {
        let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\n\
            property float x\nproperty float y\nproperty float z\n\
            element face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
            for c in v {
                bytes.extend_from_slice(&c.to_be_bytes());
            }
        }
        bytes.push(3);
        for i in [0i32, 1, 2] {
            bytes.extend_from_slice(&i.to_be_bytes());
        }
        let mesh = decode_ply(Path::new("be.ply"), &bytes).unwrap();
        assert_eq!(mesh.vertices[2], [0.0, 2.0, 0.0]);
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn truncated_file_is_an_error_naming_it() {
        let bytes = encode_binary_ply(&tetrahedron());
        let path = Path::new("cut/short.ply");
        for cut in [bytes.len() - 1, bytes.len() - 20, 40, 3, 0] {
            let err = decode_ply(path, &bytes[..cut]).unwrap_err();
            assert!(err.to_string().contains("cut/short.ply"), "{err}");
        }
    }

    #[test]
    fn out_of_range_index_is_an_error() {
        let mut mesh = tetrahedron();
        mesh.triangles[1] = [0, 1, 7];
        let bytes = encode_binary_ply(&mesh);
        let err = decode_ply(Path::new("bad.ply"), &bytes).unwrap_err();
        assert!(err.to_string().contains("vertex 7"), "{err}");
        let negative = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
            property float y\nproperty float z\nelement face 1\n\
            property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n";
        assert!(decode_ply(Path::new("neg.ply"), negative.as_bytes()).is_err());
        assert!(write_binary_ply(&temp_path("never.ply"), &mesh).is_err());
    }

    #[test]
    fn missing_coordinate_nan_and_short_faces_are_errors() {
        let header = |props: &str, faces: &str| {
            format!(
                "ply\nformat ascii 1.0\nelement vertex 3\n{props}element face 1\n\
                 property list uchar int vertex_indices\nend_header\n{faces}"
            )
        };
        let no_z = header(
            "property float x\nproperty float y\n",
            "0 0\n1 0\n0 1\n3 0 1 2\n",
        );
        let err = decode_ply(Path::new("noz.ply"), no_z.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("`z`"), "{err}");
        let xyz = "property float x\nproperty float y\nproperty float z\n";
        let nan = header(xyz, "0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n");
        assert!(decode_ply(Path::new("nan.ply"), nan.as_bytes()).is_err());
        let two = header(xyz, "0 0 0\n1 0 0\n0 1 0\n2 0 1\n");
        assert!(decode_ply(Path::new("two.ply"), two.as_bytes()).is_err());
        assert!(decode_ply(Path::new("junk.ply"), b"not a ply file at all").is_err());
        let missing = read_ply(Path::new("/nonexistent/graspbed/missing.ply")).unwrap_err();
        assert!(missing.to_string().contains("missing.ply"));
    }

    #[test]
    fn invalid_meshes_are_refused_by_the_writer() {
        let mut mesh = tetrahedron();
        mesh.vertex_properties[0].1.pop();
        assert!(mesh.validate().is_err());
        let mut mesh = tetrahedron();
        mesh.vertex_properties[1].0 = "has space".into();
        assert!(mesh.validate().is_err());
        let mut mesh = tetrahedron();
        mesh.vertices[0][1] = f32::NAN;
        assert!(write_binary_ply(&temp_path("nan.ply"), &mesh).is_err());
    }
}
