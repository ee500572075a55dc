//! glTF 2.0 meshes (`.gltf` with its buffers, or a single `.glb`), as ManiSkill and other
//! simulators' robot descriptions ship their visuals and collisions.
//!
//! Every triangle primitive of every node of the default scene (else of every scene) is
//! read, with the node's transform chain applied, into one mesh. Coordinates are taken as
//! stored: glTF's own convention is +Y up, but robot description files put their meshes in
//! the link frame and URDF loaders (PyBullet, SAPIEN, trimesh) apply no Y-up to Z-up turn, so
//! neither does graspbed; a `.glb` of a part reads the same as the `.obj` of that part
//! (tested). Buffers come from the GLB's binary chunk, from `data:` URIs (base64) or from
//! files beside the `.gltf`; images are never decoded.

use std::path::Path;

use base64::Engine as _;
use rapier3d::math::Vector;

use super::AssetError;
use super::mesh::TriangleMesh;

/// Reads `path` (`.gltf` or `.glb`) into one triangle mesh.
pub fn read_gltf(path: &Path) -> Result<TriangleMesh, AssetError> {
    let bytes = std::fs::read(path).map_err(|e| AssetError::io(path, e))?;
    let gltf = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| AssetError::parse(path, format!("glTF: {e}")))?;
    let buffers = gltf
        .document
        .buffers()
        .map(|b| buffer_data(path, &gltf, &b))
        .collect::<Result<Vec<_>, _>>()?;
    let scenes: Vec<gltf::Scene> = match gltf.document.default_scene() {
        Some(s) => vec![s],
        None => gltf.document.scenes().collect(),
    };
    let mut mesh = TriangleMesh::default();
    for scene in scenes {
        for node in scene.nodes() {
            add_node(path, &node, IDENTITY, &buffers, &mut mesh)?;
        }
    }
    if mesh.triangles.is_empty() {
        return Err(AssetError::invalid(
            path,
            "mesh",
            "no triangle primitive in the file's scene",
        ));
    }
    Ok(mesh.welded().0)
}

type Mat4 = [[f32; 4]; 4];

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// `a * b` for column-major 4x4 matrices (glTF's layout: `m[column][row]`).
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut out = [[0.0; 4]; 4];
    for (c, col) in out.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    out
}

fn add_node(
    path: &Path,
    node: &gltf::Node,
    parent: Mat4,
    buffers: &[Vec<u8>],
    out: &mut TriangleMesh,
) -> Result<(), AssetError> {
    let world = mul(&parent, &node.transform().matrix());
    if let Some(m) = node.mesh() {
        for primitive in m.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let base = out.vertices.len() as u32;
            let n = positions.len() as u32;
            out.vertices.extend(positions.map(|p| {
                let t = |r: usize| {
                    world[0][r] * p[0] + world[1][r] * p[1] + world[2][r] * p[2] + world[3][r]
                };
                Vector::new(t(0), t(1), t(2))
            }));
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n).collect(),
            };
            if !indices.len().is_multiple_of(3) || indices.iter().any(|&i| i >= n) {
                return Err(AssetError::invalid(
                    path,
                    format!("mesh {}", m.index()),
                    "triangle indices out of range or not a multiple of three",
                ));
            }
            // A mirroring node transform flips the winding.
            let flip = det3(&world) < 0.0;
            out.triangles.extend(indices.chunks_exact(3).map(|t| {
                if flip {
                    [t[0] + base, t[2] + base, t[1] + base]
                } else {
                    [t[0] + base, t[1] + base, t[2] + base]
                }
            }));
        }
    }
    for child in node.children() {
        add_node(path, &child, world, buffers, out)?;
    }
    Ok(())
}

fn det3(m: &Mat4) -> f32 {
    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
}

fn buffer_data(
    path: &Path,
    gltf: &gltf::Gltf,
    buffer: &gltf::Buffer,
) -> Result<Vec<u8>, AssetError> {
    let element = format!("buffer {}", buffer.index());
    let mut data = match buffer.source() {
        gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
            AssetError::invalid(
                path,
                &element,
                "refers to the binary chunk, which is missing",
            )
        })?,
        gltf::buffer::Source::Uri(uri) => {
            if let Some(rest) = uri.strip_prefix("data:") {
                let (_, encoded) = rest.split_once(";base64,").ok_or_else(|| {
                    AssetError::invalid(path, &element, "a data: URI that is not base64")
                })?;
                base64::engine::general_purpose::STANDARD
                    .decode(encoded)
                    .map_err(|e| AssetError::invalid(path, &element, format!("data: URI: {e}")))?
            } else {
                let file = path.parent().unwrap_or(Path::new("")).join(uri);
                std::fs::read(&file).map_err(|e| {
                    AssetError::invalid(path, &element, format!("{}: {e}", file.display()))
                })?
            }
        }
    };
    if data.len() < buffer.length() {
        return Err(AssetError::invalid(
            path,
            &element,
            format!(
                "{} bytes, the file declares {}",
                data.len(),
                buffer.length()
            ),
        ));
    }
    data.truncate(buffer.length());
    Ok(data)
}
