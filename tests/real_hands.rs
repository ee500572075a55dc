//! The project's own test hands for the conventions of the hands users bring (PyBullet's
//! folder layout and undeclared `drake:` tags, ManiSkill's light box-pad fingers, Robotiq's
//! four-bar linkage with millimetre meshes; tests/fixtures/README.md): each one loads, holds a
//! 5 cm cylinder and a 5 cm cube top-down through the tugs and the shake, and reaches task
//! success >= 0.6 on the mug handle with the oracle over 40 trials.

mod common;

use std::sync::Arc;

use common::*;
use graspbed::asset::GripperAsset;
use graspbed::asset::gripper::GripperBody;
use graspbed::grasp::{Disturbances, TrialConfig, TrialOutcome, run_trial};
use graspbed::prelude::*;
use graspbed::testbed::runner::Pool;

/// The test hands, by folder.
const TEST_HANDS: [&str; 3] = [
    "tests/fixtures/urdf/pybullet_layout",
    "tests/fixtures/urdf/light_box_pads",
    "tests/fixtures/urdf/linkage_mm",
];

fn load(path: &std::path::Path) -> Arc<GripperAsset> {
    Arc::new(GripperAsset::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// The body whose first link is `link`.
fn body<'a>(g: &'a GripperAsset, link: &str) -> &'a GripperBody {
    g.bodies
        .iter()
        .find(|b| b.links[0] == link)
        .unwrap_or_else(|| panic!("no body of link {link}"))
}

fn standard() -> TrialConfig {
    TrialConfig {
        disturbances: Disturbances::standard(),
        ..TrialConfig::default()
    }
}

/// A centred top-down grasp of `object` (at rest on the table) with its TCP at height `z`.
fn centred(g: &Arc<GripperAsset>, object: &Arc<ObjectAsset>, z: f32, yaw: f32) -> TrialOutcome {
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    run_trial(
        g,
        &[(object.clone(), pose)],
        0,
        &top_down(0.0, 0.0, z, yaw),
        &standard(),
        1,
    )
}

fn assert_holds_cylinder_and_cube(name: &str, g: &Arc<GripperAsset>) {
    for (object, z) in [(cylinder(0.1), 0.045), (cube(0.1), 0.025)] {
        let outcome = centred(g, &object, z, 0.0);
        assert!(outcome.success, "{name} on {}: {outcome:?}", object.name);
    }
}

#[test]
fn every_test_hand_holds_a_cylinder_and_a_cube_through_the_tugs_and_the_shake() {
    for hand in TEST_HANDS {
        assert_holds_cylinder_and_cube(hand, &load(&repo(hand)));
    }
}

#[test]
fn every_test_hand_picks_the_mug_by_its_handle_with_the_oracle() {
    for hand in TEST_HANDS {
        let mut scenario = Scenario::load(&repo("scenarios/mug_handle.toml")).unwrap();
        scenario.gripper = repo(hand);
        scenario.trials = 40;
        let assets = ScenarioAssets::load(scenario).unwrap_or_else(|e| panic!("{hand}: {e}"));
        let cell = Cell::new(
            &assets.scenario,
            "affordance",
            "oracle",
            &mut Pool::default(),
        )
        .unwrap();
        let result = run_cell(&assets, &cell, &Silent).unwrap();
        let s = &result.summary;
        assert_eq!(s.trials, 40);
        assert!(
            s.task_success_rate >= 0.6,
            "{hand}: task success {:.2} ({} of 40), held {}",
            s.task_success_rate,
            s.task_successes,
            s.held
        );
    }
}

#[test]
fn a_hand_in_pybullets_layout_with_undeclared_drake_tags_is_franka_like_to_the_bit() {
    // tests/fixtures/urdf/pybullet_layout: package://meshes/collision/... with meshes/ beside
    // the URDF (no [package_roots]) and <drake:collision_filter_group> with no xmlns:drake.
    let g = load(&repo("tests/fixtures/urdf/pybullet_layout"));
    let warnings = g.warnings.join("\n");
    assert!(
        warnings.contains("<drake:collision_filter_group>") && warnings.contains("undeclared"),
        "{warnings}"
    );
    let object = cylinder(0.1);
    assert_eq!(
        centred(&g, &object, 0.045, 0.3).closed_positions,
        centred(&gripper("franka_like"), &object, 0.045, 0.3).closed_positions
    );
}

/// light_box_pads with its fingers `factor` times heavier (mass and inertia), in `dir`.
fn heavier_fingers(dir: &std::path::Path, factor: f32) -> Arc<GripperAsset> {
    let src = repo("tests/fixtures/urdf/light_box_pads");
    let urdf = std::fs::read_to_string(src.join("gripper.urdf")).unwrap();
    let scaled = urdf
        .replace(
            "<mass value=\"0.015\"/>",
            &format!("<mass value=\"{}\"/>", 0.015 * factor),
        )
        .replace(
            "ixx=\"2.4e-06\" ixy=\"0\" ixz=\"0\" iyy=\"2.4e-06\" iyz=\"0\" izz=\"7.5e-07\"",
            &format!(
                "ixx=\"{a}\" ixy=\"0\" ixz=\"0\" iyy=\"{a}\" iyz=\"0\" izz=\"{b}\"",
                a = 2.4e-6 * factor,
                b = 7.5e-7 * factor
            ),
        );
    assert_ne!(scaled, urdf, "the finger masses were found and scaled");
    std::fs::write(dir.join("gripper.urdf"), scaled).unwrap();
    std::fs::copy(src.join("gripper.toml"), dir.join("gripper.toml")).unwrap();
    load(dir)
}

#[test]
fn a_parallel_hands_grip_does_not_depend_on_finger_mass() {
    let light = load(&repo("tests/fixtures/urdf/light_box_pads"));
    let dir = temp_dir("heavy-fingers");
    let heavy = heavier_fingers(&dir, 10.0);
    let finger_mass = |g: &GripperAsset| body(g, "left_finger").mass_properties.mass();
    assert!((finger_mass(&light) - 0.015).abs() < 1e-6);
    assert!((finger_mass(&heavy) - 0.15).abs() < 1e-5);
    // The 15 g fingers are made denser for the solver only; their weight stays true.
    let left = body(&light, "left_finger");
    assert!(left.solver_mass.mass() > left.mass_properties.mass());
    assert_eq!(
        light.solver_passes,
        graspbed::asset::gripper::STIFF_SOLVER_PASSES
    );
    assert!((left.solver_mass.mass() * left.gravity_scale - 0.015).abs() < 1e-6);
    for (name, g) in [("15 g fingers", &light), ("150 g fingers", &heavy)] {
        assert_holds_cylinder_and_cube(name, g);
    }
    // The same squeeze closes both to the same width on the cylinder (to 1 mm).
    let cyl = cylinder(0.1);
    let (a, b) = (
        centred(&light, &cyl, 0.045, 0.0),
        centred(&heavy, &cyl, 0.045, 0.0),
    );
    for (x, y) in a.closed_positions.iter().zip(&b.closed_positions) {
        assert!((x - y).abs() < 1e-3, "closed at {x} vs {y}");
    }
}

/// light_box_pads in `dir` with its gripper.toml edited by `(from, to)` replacements.
fn light_box_pads_with(dir: &std::path::Path, edits: &[(&str, &str)]) -> Arc<GripperAsset> {
    let src = repo("tests/fixtures/urdf/light_box_pads");
    std::fs::copy(src.join("gripper.urdf"), dir.join("gripper.urdf")).unwrap();
    let mut toml = std::fs::read_to_string(src.join("gripper.toml")).unwrap();
    for (from, to) in edits {
        assert!(toml.contains(from), "gripper.toml has no {from}");
        toml = toml.replace(from, to);
    }
    std::fs::write(dir.join("gripper.toml"), toml).unwrap();
    load(dir)
}

#[test]
fn a_strong_grip_on_light_fingers_holds_at_every_height() {
    // ManiSkill's Franka gripper squeezes with its URDF's 100 N, which `gripper init` keeps:
    // the floor grows with the force (SOLVER_MASS_PER_NEWTON), else the 15 g fingers are
    // driven into the cylinder and let go at most heights.
    use graspbed::asset::gripper::{DEFAULT_MIN_SOLVER_MASS, SOLVER_MASS_PER_NEWTON};
    let weakest = |g: &GripperAsset| {
        let b = body(g, "left_finger");
        b.solver_mass.mass() / b.mass_properties.mass()
    };
    let strong_dir = temp_dir("strong-grip");
    let strong = light_box_pads_with(
        &strong_dir,
        &[("max_effort = [20.0]", "max_effort = [100.0]")],
    );
    let fixed_dir = temp_dir("strong-grip-4g");
    let fixed_floor = light_box_pads_with(
        &fixed_dir,
        &[
            ("max_effort = [20.0]", "max_effort = [100.0]"),
            (
                "[tcp]",
                &format!("min_solver_mass = {DEFAULT_MIN_SOLVER_MASS}\n\n[tcp]"),
            ),
        ],
    );
    // Five times the force, five times the floor (100 N x 0.2 g/N = 20 g against 4 g).
    let ratio = weakest(&strong) / weakest(&fixed_floor);
    assert!((ratio - 100.0 * SOLVER_MASS_PER_NEWTON / DEFAULT_MIN_SOLVER_MASS).abs() < 1e-3);
    let cylinder = cylinder(0.1);
    let heights = [0.045, 0.05, 0.06, 0.07];
    for z in heights {
        let outcome = centred(&strong, &cylinder, z, 0.0);
        assert!(outcome.success, "100 N at z = {z}: {outcome:?}");
    }
    assert_holds_cylinder_and_cube("100 N", &strong);
    let held_at_4g = heights
        .iter()
        .filter(|&&z| centred(&fixed_floor, &cylinder, z, 0.0).success)
        .count();
    assert!(
        held_at_4g < heights.len(),
        "the 4 g floor held too: the test proves nothing"
    );
}

#[test]
fn without_a_solver_mass_floor_the_light_fingers_let_go() {
    // The floor is what makes box-pad fingers hold: set to 0, the 15 g fingers are pushed
    // apart by the contacts faster than the motor closes them (ManiSkill's Franka gripper
    // slipped at every height before the floor existed).
    let dir = temp_dir("no-floor");
    let g = light_box_pads_with(&dir, &[("[tcp]", "min_solver_mass = 0.0\n\n[tcp]")]);
    assert!(g.bodies.iter().all(|b| b.gravity_scale == 1.0));
    let held = [(cylinder(0.1), 0.045), (cube(0.1), 0.025)]
        .iter()
        .filter(|(o, z)| centred(&g, o, *z, 0.0).success)
        .count();
    assert!(
        held < 2,
        "held both without the floor: the test proves nothing"
    );
}

#[test]
fn a_linkage_hand_in_millimetres_is_the_linkage_2f_with_its_loops_closed() {
    let mm = load(&repo("tests/fixtures/urdf/linkage_mm"));
    let shipped = gripper("linkage_2f");
    let warnings = mm.warnings.join("\n");
    assert!(
        warnings.contains("<drake:collision_filter_group>"),
        "{warnings}"
    );
    // Declared in linkage_mm's gripper.toml, inferred for linkage_2f: the same two loops,
    // closed where the inner knuckle meets the inner finger, exactly.
    let pairs = |g: &GripperAsset| -> Vec<[String; 2]> {
        g.loops
            .iter()
            .map(|l| l.bodies.map(|i| g.bodies[i].links[0].clone()))
            .collect()
    };
    assert_eq!(pairs(&mm), pairs(&shipped));
    assert_eq!(mm.loops.len(), 2);
    for (a, b) in mm.loops.iter().zip(&shipped.loops) {
        assert!(a.residual < 1e-4, "residual {} m", a.residual);
        for (p, q) in a.anchors.iter().zip(&b.anchors) {
            assert!((*p - *q).length() < 1e-5, "anchor {p:?} vs {q:?}");
        }
    }
    // The millimetre meshes scaled by 0.001 are the metre meshes.
    assert!((mm.max_opening() - shipped.max_opening()).abs() < 1e-5);
    assert!((mm.max_opening() - 0.0857).abs() < 1e-3);
    // Without loops (inference off, none declared) the hand has none, and its light bars get
    // the open hand's 4 g floor instead of a closed linkage's 30 g.
    let dir = temp_dir("no-loops");
    let src = repo("robots/linkage_2f");
    for f in ["gripper.urdf", "gripper.toml"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    for e in std::fs::read_dir(src.join("meshes")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dir.join("meshes").join(e.file_name())).unwrap();
    }
    let toml = std::fs::read_to_string(dir.join("gripper.toml")).unwrap();
    std::fs::write(
        dir.join("gripper.toml"),
        toml.replace("[tcp]", "infer_loops = false\n\n[tcp]"),
    )
    .unwrap();
    let open = load(&dir);
    assert!(open.loops.is_empty());
    let knuckle = |g: &GripperAsset| body(g, "left_inner_knuckle").solver_mass.mass();
    assert!(knuckle(&open) < knuckle(&shipped));
    assert_eq!(
        shipped.solver_passes,
        graspbed::asset::gripper::STIFF_SOLVER_PASSES
    );
    // A declared pair that is not a linkage (the left bar and the right finger) is refused,
    // naming the file and both links.
    std::fs::write(
        dir.join("gripper.toml"),
        toml.replace(
            "[tcp]",
            "[[loop]]\nlinks = [\"left_inner_knuckle\", \"right_inner_finger\"]\n\n[tcp]",
        ),
    )
    .unwrap();
    let e = GripperAsset::load(&dir).unwrap_err().to_string();
    assert!(
        e.contains("gripper.toml")
            && e.contains("left_inner_knuckle")
            && e.contains("right_inner_finger")
            && e.contains("share no point"),
        "{e}"
    );
}
