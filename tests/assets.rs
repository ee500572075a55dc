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
