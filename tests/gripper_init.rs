//! `graspbed gripper init`: gripper.toml proposed from a URDF alone, compared with the shipped
//! sidecars, written, loaded by the real loader and run in real trials; the arm case, a hand
//! turned inside its base link, the errors, the command line and what `check` prints.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::*;
use graspbed::asset::GripperAsset;
use graspbed::asset::check::{CheckReport, check};
use graspbed::asset::gripper::GripperProposal;
use graspbed::asset::pose::rotation_from_rpy;
use graspbed::grasp::{Disturbances, TrialConfig, TrialOutcome, run_trial};
use rapier3d::math::{Pose, Vector};

fn propose(urdf: &Path) -> GripperProposal {
    GripperProposal::propose(urdf).unwrap_or_else(|e| panic!("{}: {e}", urdf.display()))
}

/// Writes the proposal into `dir` (naming the URDF by its absolute path) and loads it with
/// the loader every trial uses.
fn write_and_load(p: &GripperProposal, dir: &Path) -> Arc<GripperAsset> {
    let file = dir.join("gripper.toml");
    std::fs::write(&file, p.to_toml(&p.urdf.canonicalize().unwrap())).unwrap();
    Arc::new(GripperAsset::load(&file).unwrap_or_else(|e| panic!("{e}\n{}", p.to_toml(&p.urdf))))
}

/// The angle between two rotations, degrees.
fn angle_deg(a: &Pose, b: &Pose) -> f32 {
    a.rotation.angle_between(b.rotation).to_degrees()
}

fn holds_a_cylinder_top_down(g: &Arc<GripperAsset>) -> TrialOutcome {
    let object = cylinder(0.1);
    let config = TrialConfig {
        disturbances: Disturbances::standard(),
        ..TrialConfig::default()
    };
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    run_trial(
        g,
        &[(object.clone(), pose)],
        0,
        &top_down(0.0, 0.0, 0.045, 0.0),
        &config,
        1,
    )
}

#[test]
fn franka_like_and_parallel_jaw_proposals_match_their_sidecars_and_hold_a_cylinder() {
    for name in ["franka_like", "parallel_jaw"] {
        let shipped = gripper(name);
        let p = propose(&repo(&format!("robots/{name}/gripper.urdf")));
        let dir = temp_dir(&format!("init-{name}"));
        let g = write_and_load(&p, &dir);
        assert_eq!(
            g.bodies[0].links[0], shipped.bodies[0].links[0],
            "{name}: base"
        );
        let joints = |a: &GripperAsset| {
            a.actuators
                .iter()
                .map(|a| a.joint.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(joints(&g), joints(&shipped), "{name}: actuated");
        for (a, s) in g.actuators.iter().zip(&shipped.actuators) {
            assert!(
                (a.open - s.open).abs() < 1e-6 && (a.closed - s.closed).abs() < 1e-6,
                "{name}: {a:?} vs {s:?}"
            );
        }
        let fingers = |a: &GripperAsset| {
            a.bodies
                .iter()
                .filter(|b| b.is_finger)
                .map(|b| b.links[0].clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(fingers(&g), fingers(&shipped), "{name}: finger links");
        let d = (g.tcp.translation - shipped.tcp.translation).length();
        assert!(
            d < 0.002,
            "{name}: TCP {:?} is {d} m from the sidecar's {:?}",
            g.tcp.translation,
            shipped.tcp.translation
        );
        let a = angle_deg(&g.tcp, &shipped.tcp);
        assert!(a < 2.0, "{name}: TCP turned {a} degrees from the sidecar's");
        assert!((g.max_opening() - shipped.max_opening()).abs() < 1e-3);
        let outcome = holds_a_cylinder_top_down(&g);
        assert!(
            outcome.success,
            "{name}: the proposal does not hold: {outcome:?}"
        );
        assert!(outcome.lift_m > 0.09, "{name}: lifted {}", outcome.lift_m);
    }
}

#[test]
fn the_linkage_proposal_loads_with_open_and_closed_taken_from_the_gap() {
    // linkage_2f's joint opens at its LOWER limit (q = 0 open, 0.8 closed): a rule that
    // assumed lower = closed would propose a hand that never opens.
    let shipped = gripper("linkage_2f");
    let p = propose(&repo("robots/linkage_2f/gripper.urdf"));
    assert_eq!((p.open.clone(), p.closed.clone()), (vec![0.0], vec![0.8]));
    assert_eq!(p.actuated, ["finger_joint"]);
    // The inner knuckles are leaves with collision geometry too, but one joint from the
    // base; the fingers are the distal links.
    assert_eq!(p.finger_links, ["left_inner_finger", "right_inner_finger"]);
    assert!(
        p.notes["finger_links"][0].contains("left_inner_knuckle"),
        "{:?}",
        p.notes
    );
    let dir = temp_dir("init-linkage");
    let g = write_and_load(&p, &dir);
    assert!((g.max_opening() - shipped.max_opening()).abs() < 1e-3);
    // At the open position the pads' centre is at z = 0.1407 (gripper.urdf's comment), 4.3 mm
    // short of the sidecar's TCP, which is placed for mid-stroke.
    let t = g.tcp.translation;
    assert!(
        t.x.abs() < 1e-3 && t.y.abs() < 1e-3 && (t.z - 0.1407).abs() < 1e-3,
        "{t:?}"
    );
    assert!(angle_deg(&g.tcp, &shipped.tcp) < 2.0);
    assert!(
        p.to_toml(Path::new("gripper.urdf"))
            .contains("solver_passes"),
        "a linkage gets the solver_passes hint"
    );
}

#[test]
fn an_arm_with_its_hand_roots_at_the_hand() {
    let fixture = repo("tests/fixtures/urdf/arm_with_hand");
    let p = propose(&fixture.join("gripper.urdf"));
    assert_eq!(p.base_link, "hand");
    assert_eq!(p.actuated, ["left_finger_joint"]);
    let note = &p.notes["base_link"][0];
    for arm_joint in ["world_to_base", "joint1", "joint2", "joint3"] {
        assert!(note.contains(arm_joint), "{note}");
    }
    let dir = temp_dir("init-arm");
    let g = write_and_load(&p, &dir);
    assert_eq!(g.bodies.len(), 3, "the hand and its two fingers only");
    let by_hand = GripperAsset::load(&fixture).unwrap();
    assert!((g.tcp.translation - by_hand.tcp.translation).length() < 0.002);
    assert!(angle_deg(&g.tcp, &by_hand.tcp) < 2.0);
    assert!(holds_a_cylinder_top_down(&g).success);
}

#[test]
fn a_hand_built_turned_inside_its_base_link_gets_a_turned_tcp_that_holds() {
    // parallel_jaw with both finger joints turned by rpy (0.3, -0.2, 0.5) about the palm
    // origin: the pads' frame is that rotation, so the TCP must be too (up to the half turn
    // about the approach that swaps the fingers), at R (0, 0, 0.09).
    let rpy = [0.3f32, -0.2, 0.5];
    let r = rotation_from_rpy(rpy);
    let o = r * Vector::new(0.0, 0.0, 0.03);
    let text = std::fs::read_to_string(repo("robots/parallel_jaw/gripper.urdf")).unwrap();
    let joint_origin = r#"<origin xyz="0 0 0.03" rpy="0 0 0"/>"#;
    assert_eq!(
        text.matches(joint_origin).count(),
        2,
        "the two finger joints"
    );
    let turned = text.replace(
        joint_origin,
        &format!(
            r#"<origin xyz="{} {} {}" rpy="{} {} {}"/>"#,
            o.x, o.y, o.z, rpy[0], rpy[1], rpy[2]
        ),
    );
    let dir = temp_dir("init-turned");
    let urdf = dir.join("turned.urdf");
    std::fs::write(&urdf, turned).unwrap();
    let p = propose(&urdf);
    let g = write_and_load(&p, &dir);
    let expected = r * Vector::new(0.0, 0.0, 0.09);
    assert!(
        (g.tcp.translation - expected).length() < 0.002,
        "{:?} vs {expected:?}",
        g.tcp.translation
    );
    let z = g.tcp.rotation * Vector::Z;
    let y = g.tcp.rotation * Vector::Y;
    assert!(
        z.dot(r * Vector::Z) > 2f32.to_radians().cos(),
        "approach {z:?}"
    );
    assert!(
        y.dot(r * Vector::Y).abs() > 2f32.to_radians().cos(),
        "closing axis {y:?}"
    );
    assert!(
        p.tcp_rpy.iter().any(|v| v.abs() > 0.1),
        "a turned frame: {:?}",
        p.tcp_rpy
    );
    assert!(holds_a_cylinder_top_down(&g).success);
}

#[test]
fn joints_that_move_no_finger_are_left_out_of_actuated() {
    // As in PR2-like hands: a motor screw (continuous) and a slider that carry no geometry
    // hang from the palm beside the fingers; they drive nothing a grasp touches.
    let text = std::fs::read_to_string(repo("robots/parallel_jaw/gripper.urdf")).unwrap();
    let extra = r#"<link name="motor_screw"/><link name="slider"/>
  <joint name="motor_screw_joint" type="continuous"><parent link="palm"/><child link="motor_screw"/><axis xyz="0 0 1"/></joint>
  <joint name="slider_joint" type="prismatic"><parent link="palm"/><child link="slider"/><axis xyz="0 0 1"/><limit lower="-0.01" upper="0.02" effort="5" velocity="1"/></joint>
</robot>"#;
    let dir = temp_dir("init-extra-joints");
    let urdf = dir.join("gripper.urdf");
    std::fs::write(&urdf, text.replace("</robot>", extra)).unwrap();
    let p = propose(&urdf);
    assert_eq!(p.actuated, ["left_finger_joint", "right_finger_joint"]);
    for joint in ["motor_screw_joint", "slider_joint"] {
        assert!(
            p.warnings
                .iter()
                .any(|w| w.contains(joint) && w.contains("moves no finger")),
            "{:?}",
            p.warnings
        );
    }
    let g = write_and_load(&p, &dir);
    assert!((g.tcp.translation - Vector::new(0.0, 0.0, 0.09)).length() < 0.002);
    assert!(holds_a_cylinder_top_down(&g).success);
}

/// A copy of a shipped gripper's URDF (with its meshes folder) in `dir` with `from`
/// replaced by `to`.
fn shipped_urdf_with(dir: &Path, gripper: &str, from: &str, to: &str) -> PathBuf {
    let src = repo(&format!("robots/{gripper}"));
    let copy = dir.join(gripper);
    std::fs::create_dir_all(copy.join("meshes")).unwrap();
    let text = std::fs::read_to_string(src.join("gripper.urdf")).unwrap();
    assert!(text.contains(from), "{gripper}: no {from}");
    let urdf = copy.join("gripper.urdf");
    std::fs::write(&urdf, text.replace(from, to)).unwrap();
    if let Ok(meshes) = std::fs::read_dir(src.join("meshes")) {
        for mesh in meshes {
            let mesh = mesh.unwrap().path();
            std::fs::copy(&mesh, copy.join("meshes").join(mesh.file_name().unwrap())).unwrap();
        }
    }
    urdf
}

/// The lever arm of linkage_2f's finger_joint (axis x through (0, 0.042, 0.06), gripper.urdf)
/// to the proposed TCP.
fn linkage_lever(p: &GripperProposal) -> f32 {
    let [_, y, z] = p.tcp_xyz;
    ((y - 0.042).powi(2) + (z - 0.06).powi(2)).sqrt()
}

#[test]
fn a_missing_effort_gets_the_default_grip_force_with_a_warning() {
    use graspbed::asset::gripper::init::DEFAULT_GRIP_FORCE;
    let dir = temp_dir("init-effort");
    // Prismatic: the force itself.
    let p = propose(&shipped_urdf_with(
        &dir,
        "parallel_jaw",
        r#"effort="15""#,
        r#"effort="0""#,
    ));
    assert_eq!(p.max_effort, [DEFAULT_GRIP_FORCE; 2]);
    assert!(
        p.warnings
            .iter()
            .any(|w| w.contains("no positive <limit effort>")),
        "{:?}",
        p.warnings
    );
    // Revolute: the force at the lever arm from the joint axis to the TCP.
    let p = propose(&shipped_urdf_with(
        &dir,
        "linkage_2f",
        r#"effort="1.5""#,
        r#"effort="0""#,
    ));
    let lever = linkage_lever(&p);
    assert!(
        (p.max_effort[0] - DEFAULT_GRIP_FORCE * lever).abs() < 1e-3,
        "{:?} vs lever {lever}",
        p.max_effort
    );
}

#[test]
fn a_placeholder_effort_gets_the_default_grip_force_with_a_warning() {
    // Description packages write 1000 to mean "unlimited" (a Robotiq 2F-85 URDF does, for a
    // revolute joint: 1000 N*m); taken as a force it crushes and throws the object.
    use graspbed::asset::gripper::init::{DEFAULT_GRIP_FORCE, MAX_PLAUSIBLE_GRIP_FORCE};
    let dir = temp_dir("init-placeholder");
    let urdf = shipped_urdf_with(&dir, "linkage_2f", r#"effort="1.5""#, r#"effort="1000""#);
    let p = propose(&urdf);
    let lever = linkage_lever(&p);
    assert!(
        (p.max_effort[0] - DEFAULT_GRIP_FORCE * lever).abs() < 1e-3,
        "{:?} vs lever {lever}",
        p.max_effort
    );
    assert!(
        p.warnings
            .iter()
            .any(|w| w.contains("effort=\"1000") && w.contains("placeholder")),
        "{:?}",
        p.warnings
    );
    // ... and the hand it proposes holds (its loops closed by the loader).
    let g = write_and_load(&p, urdf.parent().unwrap());
    let outcome = holds_a_cylinder_top_down(&g);
    assert!(outcome.success, "{outcome:?}");
    // A plausible force is kept as written: 200 N on a slider.
    let p = propose(&shipped_urdf_with(
        &dir,
        "parallel_jaw",
        r#"effort="15""#,
        r#"effort="200""#,
    ));
    assert_eq!(p.max_effort, [200.0; 2]);
    const { assert!(200.0 < MAX_PLAUSIBLE_GRIP_FORCE) };
}

#[test]
fn proposals_are_deterministic() {
    let urdf = repo("robots/linkage_2f/gripper.urdf");
    let name = Path::new("gripper.urdf");
    assert_eq!(propose(&urdf).to_toml(name), propose(&urdf).to_toml(name));
}

/// A URDF written into `dir`, its error message when proposed.
fn error_of(dir: &Path, file: &str, text: &str) -> (PathBuf, String) {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let e = GripperProposal::propose(&path).expect_err("must be refused");
    (path, e.to_string())
}

const BOX: &str = r#"<collision><geometry><box size="0.02 0.01 0.05"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>"#;

#[test]
fn urdfs_that_are_no_gripper_are_refused_naming_the_file_and_what_is_missing() {
    let dir = temp_dir("init-errors");
    let cases = [
        (
            "fixed.urdf",
            format!(r#"<robot name="r"><link name="a">{BOX}</link><link name="b">{BOX}</link>
              <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#),
            "no moving joint",
        ),
        (
            "arm_only.urdf",
            format!(r#"<robot name="r"><link name="a">{BOX}</link><link name="b">{BOX}</link><link name="c">{BOX}</link>
              <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
              <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint></robot>"#),
            "no two finger chains",
        ),
        (
            "no_collision.urdf",
            r#"<robot name="r"><link name="palm"/><link name="l"/><link name="r"/>
              <joint name="jl" type="prismatic"><parent link="palm"/><child link="l"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/></joint>
              <joint name="jr" type="prismatic"><parent link="palm"/><child link="r"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/></joint></robot>"#.to_string(),
            "no two finger chains",
        ),
        (
            "continuous.urdf",
            format!(r#"<robot name="r"><link name="palm">{BOX}</link><link name="l">{BOX}</link><link name="r">{BOX}</link>
              <joint name="spin" type="continuous"><origin xyz="0 0.02 0.05"/><parent link="palm"/><child link="l"/><axis xyz="1 0 0"/></joint>
              <joint name="jr" type="continuous"><origin xyz="0 -0.02 0.05"/><parent link="palm"/><child link="r"/><axis xyz="-1 0 0"/><mimic joint="spin"/></joint></robot>"#),
            "joint 'spin'",
        ),
        ("malformed.urdf", "<robot name=\"r\"><link name=\"a\"></robot>".to_string(), "malformed XML"),
    ];
    for (file, text, expected) in cases {
        let (path, message) = error_of(&dir, file, &text);
        assert!(
            message.contains(&path.display().to_string()),
            "{file}: {message}"
        );
        assert!(message.contains(expected), "{file}: {message}");
    }
    let missing = dir.join("nope.urdf");
    let e = GripperProposal::propose(&missing).unwrap_err().to_string();
    assert!(e.contains("nope.urdf"), "{e}");
}

#[test]
fn the_command_writes_a_sidecar_that_check_accepts_and_refuses_to_overwrite_it() {
    let dir = temp_dir("init-cli");
    let out = dir.join("gripper.toml");
    let out_s = out.to_str().unwrap();
    let run = |args: &[&str]| graspbed(args, 1);
    let o = run(&[
        "gripper",
        "init",
        "robots/franka_like/gripper.urdf",
        "--out",
        out_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(
        written.contains("base_link = \"hand\"") && written.contains("# tcp:"),
        "{written}"
    );
    let c = run(&["check", dir.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&c.stdout);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    assert!(
        text.contains("finger depth: pads 18.0 mm") && text.contains("TCP in link `hand`"),
        "{text}"
    );

    // An existing --out is kept unless --force.
    std::fs::write(&out, "# mine\n").unwrap();
    let o = run(&[
        "gripper",
        "init",
        "robots/franka_like/gripper.urdf",
        "--out",
        out_s,
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "# mine\n");
    let o = run(&[
        "gripper",
        "init",
        "robots/franka_like/gripper.urdf",
        "--out",
        out_s,
        "--force",
    ]);
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(&out).unwrap(), written);

    // Without --out the proposal is printed, naming the URDF as a file beside it.
    let o = run(&["gripper", "init", "robots/parallel_jaw/gripper.urdf"]);
    let printed: toml::Table = toml::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
    assert_eq!(printed["urdf"].as_str(), Some("gripper.urdf"));
    assert_eq!(printed["base_link"].as_str(), Some("palm"));

    // A sidecar under another name, as `init` suggests: check reads it by its keys.
    let named = dir.join("franka.toml");
    let o = run(&[
        "gripper",
        "init",
        "robots/franka_like/gripper.urdf",
        "--out",
        named.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("next: graspbed check"));
    let c = run(&["check", named.to_str().unwrap()]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    assert!(String::from_utf8_lossy(&c.stdout).contains("TCP in link `hand`"));
    let other = dir.join("other.toml");
    std::fs::write(&other, "name = \"x\"\n").unwrap();
    let c = run(&["check", other.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&c.stderr);
    assert!(
        !c.status.success() && e.contains("other.toml") && e.contains("`urdf`"),
        "{e}"
    );

    // Bad input: one message naming the file, exit status 1, no panic.
    let o = run(&["gripper", "init", "tests/fixtures/bad/malformed.urdf"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("malformed.urdf") && !e.contains("panicked"),
        "{e}"
    );
}

#[test]
fn check_prints_the_opening_the_finger_depth_and_the_tcp() {
    // The design values in the shipped sidecars' comments: (pad length, width, fingertips
    // beyond the TCP, pad centre from the TCP along the approach), m.
    // ... and the solver passes: 4 for the linkage (closed loops), 1 for the parallel hands.
    for (name, length, width, tip, centre, passes) in [
        ("franka_like", 0.018, 0.020, 0.012, 0.0, 1),
        ("parallel_jaw", 0.020, 0.020, 0.013, 0.0, 1),
        // The linkage's TCP is placed for mid-stroke: at open its pads sit 4.3 mm behind it.
        ("linkage_2f", 0.022, 0.022, 0.0097, -0.0043, 4),
    ] {
        let CheckReport::Gripper(r) = check(&repo(&format!("robots/{name}"))).unwrap() else {
            panic!("{name}: not a gripper report");
        };
        let p = r.pads.unwrap_or_else(|| panic!("{name}: no pads measured"));
        let near = |a: f32, b: f32| (a - b).abs() < 6e-4;
        assert!(
            near(p.length(), length) && near(p.width(), width),
            "{name}: {p:?}"
        );
        assert!(
            near(p.tip_z, tip) && near(p.centre().z, centre),
            "{name}: {p:?}"
        );
        assert!(
            near(p.gap(), r.opening_m[1]),
            "{name}: faces {p:?} vs opening {:?}",
            r.opening_m
        );
        let text = CheckReport::Gripper(r).to_text();
        assert!(
            text.contains("opening: 0.0000 m closed")
                && text.contains("finger depth")
                && text.contains("rpy [0.0000, 0.0000, 0.0000]")
                && text.contains(&format!("solver passes per substep: {passes}\n")),
            "{text}"
        );
    }
}
