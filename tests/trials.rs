//! Physical grasp trials with every shipped gripper: holds, misses, collisions, slips, and
//! bit-identical outcomes across runs and thread counts.

mod common;

use std::sync::Arc;

use common::*;
use graspbed::grasp::{Disturbances, FailureCause, TrialConfig, TrialOutcome, run_trial};
use rayon::prelude::*;

fn trial(
    gripper: &Arc<graspbed::asset::GripperAsset>,
    object: &Arc<graspbed::asset::ObjectAsset>,
    grasp: &graspbed::grasp::Grasp,
    config: &TrialConfig,
) -> TrialOutcome {
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    run_trial(gripper, &[(object.clone(), pose)], 0, grasp, config, 1)
}

#[test]
fn every_shipped_gripper_lifts_and_holds_a_cube_and_a_cylinder() {
    let config = TrialConfig {
        disturbances: Disturbances::standard(),
        ..TrialConfig::default()
    };
    for name in SHIPPED_GRIPPERS {
        let g = gripper(name);
        for (object, z) in [(cube(0.1), 0.025), (cylinder(0.1), 0.045)] {
            let outcome = trial(&g, &object, &top_down(0.0, 0.0, z, 0.0), &config);
            assert!(outcome.success, "{name} on {}: {outcome:?}", object.name);
            assert!(
                outcome.lift_m > 0.09,
                "{name}: lifted only {}",
                outcome.lift_m
            );
            // Well inside the 2 cm that counts as dropped.
            assert!(outcome.slip_m < 0.01, "{name}: slipped {}", outcome.slip_m);
            assert!(!outcome.contacts.is_empty());
            let sides: std::collections::BTreeSet<_> = outcome
                .contacts
                .iter()
                .map(|c| c.finger_link.clone())
                .collect();
            assert!(
                sides.len() >= 2,
                "{name}: contacts on one finger only: {sides:?}"
            );
            for c in &outcome.contacts {
                let n = c.normal.iter().map(|v| v * v).sum::<f32>().sqrt();
                assert!((n - 1.0).abs() < 1e-3, "unit normals");
                assert!(
                    c.point.iter().all(|v| v.abs() < 0.1),
                    "contact points are in the object frame: {c:?}"
                );
            }
        }
    }
}

#[test]
fn a_grasp_beside_the_object_touches_nothing() {
    for name in SHIPPED_GRIPPERS {
        let outcome = trial(
            &gripper(name),
            &cube(0.1),
            &top_down(0.10, 0.0, 0.025, 0.0),
            &TrialConfig::default(),
        );
        assert_eq!(
            outcome.cause,
            Some(FailureCause::NoContact),
            "{name}: {outcome:?}"
        );
        assert!(!outcome.success);
    }
}

#[test]
fn a_grasp_starting_inside_the_object_collides_at_start() {
    for name in SHIPPED_GRIPPERS {
        let g = gripper(name);
        // Fingertips at the cube's centre: the palm sits inside the cube.
        let outcome = trial(
            &g,
            &cube(0.1),
            &top_down(0.0, 0.0, 0.0, 0.0),
            &TrialConfig::default(),
        );
        let deep = trial(
            &g,
            &cylinder(0.1),
            &top_down(0.0, 0.0, -0.02, 0.0),
            &TrialConfig::default(),
        );
        assert_eq!(
            outcome.cause,
            Some(FailureCause::CollisionAtStart),
            "{name}: {outcome:?}"
        );
        assert_eq!(
            deep.cause,
            Some(FailureCause::CollisionAtStart),
            "{name}: {deep:?}"
        );
        assert_eq!(
            outcome.steps, 0,
            "nothing is simulated after a collision at start"
        );
    }
}

#[test]
fn a_weak_grip_on_a_heavy_object_slips() {
    for name in SHIPPED_GRIPPERS {
        let mut weak = (*gripper(name)).clone();
        for a in &mut weak.actuators {
            a.max_effort *= 0.05;
        }
        let outcome = trial(
            &Arc::new(weak),
            &cube(2.0),
            &top_down(0.0, 0.0, 0.025, 0.0),
            &TrialConfig::default(),
        );
        assert_eq!(
            outcome.cause,
            Some(FailureCause::SlipDuringLift),
            "{name}: {outcome:?}"
        );
        assert!(outcome.lift_m < 0.05);
    }
}

#[test]
fn outcomes_are_bit_identical_across_runs_and_thread_counts() {
    let g = gripper("franka_like");
    let object = cylinder(0.1);
    let config = TrialConfig {
        disturbances: Disturbances::standard(),
        ..TrialConfig::default()
    };
    let grasps: Vec<_> = (0..6)
        .map(|i| top_down(0.004 * i as f32, -0.002 * i as f32, 0.04, 0.3 * i as f32))
        .collect();
    let run_all = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                grasps
                    .par_iter()
                    .map(|grasp| trial(&g, &object, grasp, &config))
                    .collect::<Vec<_>>()
            })
    };
    let one = run_all(1);
    let two = run_all(2);
    let again = run_all(2);
    // Debug formatting shows every float exactly: equal strings mean equal bits.
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert_eq!(format!("{two:?}"), format!("{again:?}"));
    assert!(one.iter().any(|o| o.success));
}

#[test]
fn an_opening_narrower_than_the_object_collides_at_start() {
    let mut grasp = top_down(0.0, 0.0, 0.025, 0.0);
    grasp.width = Some(0.03);
    let outcome = trial(
        &gripper("franka_like"),
        &cube(0.1),
        &grasp,
        &TrialConfig::default(),
    );
    assert_eq!(
        outcome.cause,
        Some(FailureCause::CollisionAtStart),
        "{outcome:?}"
    );
    grasp.width = Some(0.065);
    let outcome = trial(
        &gripper("franka_like"),
        &cube(0.1),
        &grasp,
        &TrialConfig::default(),
    );
    assert!(outcome.success, "{outcome:?}");
}

#[test]
fn a_fixed_prop_holds_a_dropped_object_up_and_never_moves() {
    use graspbed::sim::{SimParams, WorldBuilder};
    use rapier3d::math::{Pose, Vector};
    // A 10 cm cube block fixed 10 cm above the table (floating, like a shelf), a 5 cm cube
    // dropped onto it from 2 cm above its top.
    let block = Arc::new(
        graspbed::asset::ObjectAsset::from_mesh(
            "block",
            graspbed::asset::TriangleMesh::cuboid([0.05; 3]),
            &options(2.0),
        )
        .unwrap(),
    );
    let block_pose = Pose::from_translation(Vector::new(0.0, 0.0, 0.15));
    let dropped = Pose::from_translation(Vector::new(0.0, 0.0, 0.2 + 0.025 + 0.02));
    let mut world = WorldBuilder::new(SimParams::default())
        .object(cube(0.1), dropped)
        .fixed_object(block, block_pose)
        .build();
    assert!(world.settle(2.0), "the cube comes to rest");
    let cube_z = world.object_pose(0).translation.z;
    assert!(
        (cube_z - 0.225).abs() < 2e-3,
        "the cube rests on the block's top: {cube_z}"
    );
    assert_eq!(
        world.object_pose(1),
        block_pose,
        "the prop has not moved at all"
    );
}

#[test]
fn a_fixed_prop_collides_with_its_exact_mesh_so_a_slot_stays_open() {
    use graspbed::sim::{SimParams, WorldBuilder};
    use rapier3d::math::{Pose, Vector};
    // The shipped knife rack: its 9 mm slot is ~2 voxels of the default decomposition, whose
    // hulls bridge it. A 2 mm card dropped edge-down over the slot must sink into it.
    let rack =
        Arc::new(graspbed::asset::ObjectAsset::load(&repo("objects/props/knife_rack")).unwrap());
    let card = Arc::new(
        graspbed::asset::ObjectAsset::from_mesh(
            "card",
            graspbed::asset::TriangleMesh::cuboid([0.025, 0.001, 0.015]),
            &options(0.02),
        )
        .unwrap(),
    );
    // Bottom edge 1 mm above the rack's 12 mm top.
    let dropped = Pose::from_translation(Vector::new(0.0, 0.0, 0.013 + 0.015));
    let mut world = WorldBuilder::new(SimParams::default())
        .object(card, dropped)
        .fixed_object(rack, Pose::IDENTITY)
        .build();
    assert!(world.settle(2.0), "the card comes to rest");
    let z = world.object_pose(0).translation.z;
    // In the slot its centre sits at ~16.5 mm (floor 1.5 mm + 15); on the top, at 27 mm.
    assert!(z < 0.02, "the card rests in the slot, not on the top: {z}");
}

/// While rigid, the open hand moves as one piece: every finger keeps its pose in the base's
/// frame to float precision. Given back to its joints, it closes on the cube as before; a
/// trial approaching with compliant fingers ends the same way.
#[test]
fn the_open_hand_approaches_rigidly_then_closes_on_its_joints() {
    use graspbed::sim::{GripperCommand, SimParams, WorldBuilder};
    use rapier3d::math::Vector;
    let object = cube(0.1);
    for name in SHIPPED_GRIPPERS {
        let g = gripper(name);
        let grasp = top_down(0.0, 0.0, 0.025, 0.0);
        let mut world = WorldBuilder::new(SimParams::default())
            .object(object.clone(), object.rest_pose(0.0, 0.0, 0.0))
            .build();
        world.settle(0.5);
        let above = |dz: f32| {
            rapier3d::math::Pose::from_parts(
                grasp.tcp.translation + Vector::Z * dz,
                grasp.tcp.rotation,
            )
        };
        world.add_gripper(g.clone(), above(0.1), 1.0);
        let relative = |w: &graspbed::sim::World| {
            let h = w.gripper.as_ref().unwrap();
            let base = *w.physics.bodies[h.bodies[0]].position();
            h.bodies
                .iter()
                .map(|&b| base.inverse() * *w.physics.bodies[b].position())
                .collect::<Vec<_>>()
        };
        let physics = &mut world.physics;
        world.gripper.as_mut().unwrap().set_rigid(physics, true);
        let start = relative(&world);
        for k in 1..=60 {
            let pose = above(0.1 * (1.0 - k as f32 / 60.0));
            world
                .gripper
                .as_ref()
                .unwrap()
                .move_tcp(&mut world.physics, pose);
            world.step();
        }
        let tcp = world.gripper.as_ref().unwrap().tcp_pose(&world.physics);
        assert!(
            tcp.translation.distance(grasp.tcp.translation) < 1e-5,
            "{name}: the hand reached the grasp pose"
        );
        for (a, b) in start.iter().zip(relative(&world)) {
            assert!(
                a.translation.distance(b.translation) < 1e-5,
                "{name}: a finger moved relative to the base while rigid"
            );
        }
        let open = world.gripper.as_ref().unwrap().actuator_positions();
        let physics = &mut world.physics;
        let hand = world.gripper.as_mut().unwrap();
        hand.set_rigid(physics, false);
        hand.set_command(GripperCommand::Close);
        for _ in 0..120 {
            world
                .gripper
                .as_ref()
                .unwrap()
                .move_tcp(&mut world.physics, grasp.tcp);
            world.step();
        }
        let hand = world.gripper.as_ref().unwrap();
        assert!(hand.is_stalled(), "{name}: the fingers closed on the cube");
        assert_ne!(hand.actuator_positions(), open, "{name}: the fingers moved");

        let rigid = trial(&g, &object, &grasp, &TrialConfig::default());
        let compliant = trial(
            &g,
            &object,
            &grasp,
            &TrialConfig {
                rigid_approach: false,
                ..TrialConfig::default()
            },
        );
        assert!(
            rigid.success && compliant.success,
            "{name}: {rigid:?} {compliant:?}"
        );
        for (a, b) in rigid
            .closed_positions
            .iter()
            .zip(&compliant.closed_positions)
        {
            assert!((a - b).abs() < 1e-3, "{name}: closed at {a} vs {b}");
        }
    }
}
