//! Loading real gripper and object files: URDF features, mesh formats, path forms, inertia
//! repair and mesh diagnostics.

mod common;

use common::{repo, temp_dir};
use graspbed::asset::urdf::UrdfDocument;
use graspbed::asset::{GripperAsset, ObjectAsset, TriangleMesh};

fn load(path: &str) -> GripperAsset {
    GripperAsset::load(&repo(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn only_the_sub_tree_below_base_link_is_built() {
    let g = load("tests/fixtures/urdf/arm_with_hand");
    assert_eq!(
        g.bodies.len(),
        3,
        "the hand and its two fingers; the arm and the floating base are ignored"
    );
    assert!(
        g.links
            .iter()
            .all(|l| !l.name.contains("arm") && !l.name.contains("floating")),
        "{:?}",
        g.links
    );
    assert!(g.max_opening() > 0.05);
}

#[test]
fn primitives_joints_and_repaired_inertias_load() {
    let g = load("tests/fixtures/urdf/primitives");
    let warnings = g.warnings.join("\n");
    assert!(warnings.contains("no <inertial>"), "{warnings}");
    assert!(warnings.contains("without <inertia>"), "{warnings}");
    assert!(warnings.contains("implausible"), "{warnings}");
    assert!(g.bodies.iter().all(|b| b.mass_properties.mass() > 0.0));
    // A continuous joint has no limits; a revolute one keeps its own.
    let joints: Vec<_> = g.bodies.iter().filter_map(|b| b.joint.as_ref()).collect();
    assert!(joints.iter().any(|j| j.limits.is_none()));
    assert!(joints.iter().any(|j| j.limits.is_some()));
}

#[test]
fn every_mesh_format_and_path_form_loads() {
    let g = load("tests/fixtures/urdf/mesh_formats");
    let colliders: usize = g.bodies.iter().map(|b| b.colliders.len()).sum();
    assert!(
        colliders >= 4,
        "OBJ, ASCII STL, binary .Stl and COLLADA collisions: {colliders}"
    );
}

#[test]
fn file_urls_resolve_to_absolute_paths() {
    let dir = temp_dir("file-url");
    let mesh = repo("tests/fixtures/meshes/box_5cm.obj");
    let urdf = format!(
        r#"<robot name="f"><link name="palm"><collision><geometry><mesh filename="file://{}" scale="0.5 0.5 0.5"/></geometry></collision></link></robot>"#,
        mesh.display()
    );
    std::fs::write(dir.join("hand.urdf"), urdf).unwrap();
    let doc = UrdfDocument::read(&dir.join("hand.urdf")).unwrap();
    let urdf_rs::Geometry::Mesh { filename, .. } = &doc.robot.links[0].collision[0].geometry else {
        panic!()
    };
    let resolved =
        graspbed::asset::urdf::resolve_mesh_path(filename, &dir, &Default::default()).unwrap();
    assert_eq!(resolved, mesh);
    assert!(TriangleMesh::load(&resolved, [0.5; 3]).is_ok());
}

#[test]
fn unknown_tags_and_foreign_namespaces_are_ignored() {
    let doc = UrdfDocument::read(&repo("tests/fixtures/urdf/unknown_tags.urdf")).unwrap();
    assert!(!doc.robot.links.is_empty());
}

#[test]
fn meshes_in_every_format_are_watertight_boxes_and_cylinders() {
    for file in ["box_5cm.obj", "box_5cm_ascii.stl", "box_5cm_binary.STL"] {
        let o = ObjectAsset::load(&repo(&format!("tests/fixtures/meshes/{file}"))).unwrap();
        assert!(o.stats.watertight, "{file}: {:?}", o.stats);
        assert!(
            (o.stats.volume - 1.25e-4).abs() < 1e-6,
            "{file}: {}",
            o.stats.volume
        );
        assert_eq!(o.hull_count, 1, "a convex mesh is its own hull");
    }
    let cyl = ObjectAsset::load(&repo("tests/fixtures/meshes/cylinder_r25_h80.ply")).unwrap();
    assert!(cyl.stats.watertight);
    let exact = std::f32::consts::PI * 0.025 * 0.025 * 0.08;
    assert!((cyl.stats.volume - exact).abs() / exact < 0.01);
}

#[test]
fn meshes_that_need_attention_load_with_warnings() {
    let open = ObjectAsset::load(&repo("tests/fixtures/meshes/open_box.obj")).unwrap();
    assert!(!open.stats.watertight);
    assert!(
        open.warnings.iter().any(|w| w.contains("not watertight")),
        "{:?}",
        open.warnings
    );
    let mm = ObjectAsset::load(&repo("tests/fixtures/meshes/box_mm.stl")).unwrap();
    assert!(
        mm.warnings.iter().any(|w| w.contains("millimetres")),
        "{:?}",
        mm.warnings
    );
}

#[test]
fn openings_map_to_actuator_targets() {
    let franka = load("robots/franka_like");
    assert!(
        (franka.max_opening() - 0.08).abs() < 1e-3,
        "{}",
        franka.max_opening()
    );
    // The Franka-like fingers move 1:1, so half the opening is half the stroke.
    assert!((franka.fraction_for_width(0.04) - 0.5).abs() < 0.02);
    let linkage = load("robots/linkage_2f");
    let t = linkage.fraction_for_width(0.05);
    let q = linkage.joint_positions(&linkage.targets_at(t));
    let poses = linkage.body_poses(&q);
    assert_eq!(poses.len(), linkage.bodies.len());
    assert!(t > 0.0 && t < 1.0);
    assert!(
        linkage
            .opening_table
            .windows(2)
            .all(|w| w[1] >= w[0] - 1e-5),
        "opening grows with the fraction"
    );
}

/// The 12 outward triangles of a box whose 8 corners are numbered by the bits x, y, z.
const BOX_FACES: [[u32; 3]; 12] = [
    [0, 2, 1],
    [1, 2, 3],
    [4, 5, 6],
    [5, 7, 6],
    [0, 1, 4],
    [1, 5, 4],
    [2, 6, 3],
    [3, 6, 7],
    [0, 4, 2],
    [2, 4, 6],
    [1, 3, 5],
    [3, 7, 5],
];

/// A GLB of an axis-aligned box (8 corners, 12 triangles) whose mesh sits on a child node
/// scaled by `scale` under a root node translated by `offset`, with its buffer as the
/// binary chunk (`glb`) or as a `data:` URI in a `.gltf` JSON file.
fn box_gltf(half: [f32; 3], offset: [f32; 3], scale: f32, glb: bool) -> Vec<u8> {
    let corners: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -half[0] } else { half[0] },
                if i & 2 == 0 { -half[1] } else { half[1] },
                if i & 4 == 0 { -half[2] } else { half[2] },
            ]
        })
        .collect();
    let faces = BOX_FACES;
    let mut bin: Vec<u8> = corners
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let positions = bin.len();
    bin.extend(faces.iter().flatten().flat_map(|i| i.to_le_bytes()));
    let uri = if glb {
        String::new()
    } else {
        use base64::Engine as _;
        format!(
            r#","uri":"data:application/octet-stream;base64,{}""#,
            base64::engine::general_purpose::STANDARD.encode(&bin)
        )
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"translation":[{},{},{}],"children":[1]}},{{"mesh":0,"scale":[{scale},{scale},{scale}]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"byteLength":{}{uri}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{positions}}},{{"buffer":0,"byteOffset":{positions},"byteLength":{}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":8,"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}},
{{"bufferView":1,"componentType":5125,"count":36,"type":"SCALAR"}}]}}"#,
        offset[0],
        offset[1],
        offset[2],
        bin.len(),
        bin.len() - positions,
        -half[0],
        -half[1],
        -half[2],
        half[0],
        half[1],
        half[2],
    );
    if !glb {
        return json.into_bytes();
    }
    let mut json = json.into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

#[test]
fn gltf_and_glb_meshes_read_as_the_same_geometry_as_obj() {
    let dir = temp_dir("gltf");
    let (half, offset, scale) = ([0.02, 0.01, 0.03], [0.1, -0.05, 0.2], 2.0);
    // The same box as OBJ, transformed by hand: scaled by the child node, then translated.
    let mut obj = String::new();
    for i in 0..8 {
        let c = |k: usize, bit: usize| {
            (if i & bit == 0 { -half[k] } else { half[k] }) * scale + offset[k]
        };
        obj.push_str(&format!("v {} {} {}\n", c(0, 1), c(1, 2), c(2, 4)));
    }
    for f in BOX_FACES {
        obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    std::fs::write(dir.join("box.obj"), obj).unwrap();
    std::fs::write(dir.join("box.glb"), box_gltf(half, offset, scale, true)).unwrap();
    std::fs::write(dir.join("box.gltf"), box_gltf(half, offset, scale, false)).unwrap();
    let reference = TriangleMesh::load(&dir.join("box.obj"), [1.0; 3])
        .unwrap()
        .mesh;
    let sorted = |m: &TriangleMesh| {
        let mut v: Vec<[i64; 3]> = m
            .vertices
            .iter()
            .map(|p| [p.x, p.y, p.z].map(|c| (c * 1e6).round() as i64))
            .collect();
        v.sort();
        v
    };
    for name in ["box.glb", "box.gltf"] {
        let m = TriangleMesh::load(&dir.join(name), [1.0; 3]).unwrap().mesh;
        assert_eq!(sorted(&m), sorted(&reference), "{name}");
        assert!(m.stats().watertight, "{name}");
        assert_eq!(m.triangles.len(), reference.triangles.len(), "{name}");
    }
    // Broken files name the file.
    std::fs::write(dir.join("bad.glb"), b"glTF not really").unwrap();
    let e = TriangleMesh::load(&dir.join("bad.glb"), [1.0; 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.glb") && e.contains("glTF"), "{e}");
    let mut short = box_gltf(half, offset, scale, false);
    let text = String::from_utf8(short.clone()).unwrap().replace(
        "\"buffers\":[{\"byteLength\":240",
        "\"buffers\":[{\"byteLength\":999",
    );
    short = text.into_bytes();
    std::fs::write(dir.join("short.gltf"), short).unwrap();
    assert!(TriangleMesh::load(&dir.join("short.gltf"), [1.0; 3]).is_err());
}

#[test]
fn the_independent_python_checker_agrees_with_every_fixture() {
    // robots/tools/check_grippers.py reads the same files with its own parser (Python's
    // standard library only) and compares each case with the outcome tests/fixtures/README.md
    // lists; it must agree with this loader on the good and the bad inputs.
    let out = std::process::Command::new("python3")
        .arg(repo("robots/tools/check_grippers.py"))
        .arg("--fixtures")
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for fixture in ["pybullet_layout", "light_box_pads", "linkage_mm"] {
        assert!(
            text.lines()
                .any(|l| l.starts_with("ok ") && l.contains(&format!("urdf/{fixture}/"))),
            "{fixture} not checked:\n{text}"
        );
    }
}
