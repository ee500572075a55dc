//! One physical grasp trial: pre-grasp -> approach -> close -> lift -> hold -> disturbances,
//! with the outcome and, on failure, its cause.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::asset::{GripperAsset, ObjectAsset};
use crate::sim::{FingerContact, GripperCommand, SimParams, World, WorldBuilder};

/// A grasp to execute: where the TCP goes (z = approach, y = closing axis) and how wide the
/// fingers open before closing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    /// TCP pose in the world frame at the grasp.
    #[serde(with = "pose_serde")]
    pub tcp: Pose,
    /// Pad-to-pad opening before closing, m; `None` opens fully.
    pub width: Option<f32>,
}

/// Forces applied to the held object after the hold, to tell firm grasps from lucky ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbances {
    /// Number of tugs (0 = none), each in a different direction.
    pub tugs: usize,
    /// Duration of each tug, s.
    pub tug_duration: f32,
    /// Tug force in multiples of the object's weight.
    pub tug_weight_factor: f32,
    /// Shake the hand after the tugs.
    pub shake: bool,
    /// Shake amplitude, m (along the hand's x and y).
    pub shake_amplitude: f32,
    /// Shake frequency, Hz.
    pub shake_frequency: f32,
    /// Shake duration, s.
    pub shake_duration: f32,
}

impl Default for Disturbances {
    fn default() -> Self {
        Disturbances {
            tugs: 0,
            tug_duration: 0.5,
            tug_weight_factor: 1.0,
            shake: false,
            shake_amplitude: 0.02,
            shake_frequency: 2.0,
            shake_duration: 1.0,
        }
    }
}

impl Disturbances {
    /// GraspDataGen's test: 5 tugs of 0.5 s at 1 g of the object's weight, then a shake.
    pub fn standard() -> Self {
        Disturbances {
            tugs: 5,
            shake: true,
            ..Disturbances::default()
        }
    }
}

/// Timings and thresholds of a trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrialConfig {
    /// Integration settings.
    pub sim: SimParams,
    /// Longest settling of the scene before the gripper appears, s.
    pub settle_time: f32,
    /// Distance the pre-grasp backs off along the approach axis, m.
    pub approach_distance: f32,
    /// Approach duration, s.
    pub approach_time: f32,
    /// Approach with the open hand as one rigid kinematic piece (a position-controlled hand
    /// at its stops), the fingers compliant only from closing on; `false` simulates the open
    /// fingers on their joints all the way (the same hold rates over 200 trials, ~1 ms more
    /// physics per trial).
    pub rigid_approach: bool,
    /// Longest closing, s.
    pub close_time: f32,
    /// End closing as soon as the fingers stall (after at least 0.1 s).
    pub stop_close_on_stall: bool,
    /// Lift height, m.
    pub lift_height: f32,
    /// Lift duration, s.
    pub lift_time: f32,
    /// Hold duration, s.
    pub hold_time: f32,
    /// Disturbances after the hold.
    pub disturbances: Disturbances,
    /// The object may lag the hand by at most this much and still count as held, m.
    pub max_slip: f32,
    /// Penetration allowed between the open gripper and the scene at the start, m.
    pub start_collision_tolerance: f32,
}

impl TrialConfig {
    /// Checks the timings, distances and disturbances; on error, the field (dotted below
    /// `trial`) and why.
    pub fn check(&self) -> Result<(), (String, &'static str)> {
        self.sim
            .check()
            .map_err(|(field, why)| (format!("sim.{field}"), why))?;
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        let d = &self.disturbances;
        let fields = [
            ("settle_time", self.settle_time),
            ("approach_distance", self.approach_distance),
            ("approach_time", self.approach_time),
            ("close_time", self.close_time),
            ("lift_height", self.lift_height),
            ("lift_time", self.lift_time),
            ("hold_time", self.hold_time),
            ("max_slip", self.max_slip),
            ("start_collision_tolerance", self.start_collision_tolerance),
            ("disturbances.tug_duration", d.tug_duration),
            ("disturbances.tug_weight_factor", d.tug_weight_factor),
            ("disturbances.shake_amplitude", d.shake_amplitude),
            ("disturbances.shake_frequency", d.shake_frequency),
            ("disturbances.shake_duration", d.shake_duration),
        ];
        match fields.into_iter().find(|(_, x)| !non_negative(*x)) {
            Some((field, _)) => Err((field.to_string(), "a finite number >= 0")),
            None => Ok(()),
        }
    }
}

impl Default for TrialConfig {
    fn default() -> Self {
        TrialConfig {
            sim: SimParams::default(),
            settle_time: 0.5,
            approach_distance: 0.10,
            approach_time: 0.5,
            rigid_approach: true,
            close_time: 0.75,
            stop_close_on_stall: true,
            lift_height: 0.10,
            lift_time: 1.0,
            hold_time: 1.5,
            disturbances: Disturbances::default(),
            max_slip: 0.02,
            start_collision_tolerance: 1e-3,
        }
    }
}

/// The phases of a trial, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Placing the open gripper at the pre-grasp pose.
    PreGrasp,
    /// Moving along the approach axis to the grasp pose.
    Approach,
    /// Closing the fingers.
    Close,
    /// Lifting.
    Lift,
    /// Holding still.
    Hold,
    /// Tugs and shake.
    Disturbance,
}

/// Why a trial failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FailureCause {
    /// The open gripper intersects the scene at the pre-grasp or the grasp pose.
    CollisionAtStart,
    /// The fingers closed without touching the object.
    NoContact,
    /// The object did not rise with the hand.
    SlipDuringLift,
    /// The object fell or slid out during the hold.
    DroppedDuringHold,
    /// A tug or the shake pulled it out.
    DroppedDuringDisturbance,
    /// The simulation produced NaN or exploded.
    Unstable,
}

impl FailureCause {
    /// The cause's name as written in reports.
    pub fn name(self) -> &'static str {
        match self {
            FailureCause::CollisionAtStart => "CollisionAtStart",
            FailureCause::NoContact => "NoContact",
            FailureCause::SlipDuringLift => "SlipDuringLift",
            FailureCause::DroppedDuringHold => "DroppedDuringHold",
            FailureCause::DroppedDuringDisturbance => "DroppedDuringDisturbance",
            FailureCause::Unstable => "Unstable",
        }
    }
}

impl std::fmt::Display for FailureCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What happened in one trial.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialOutcome {
    /// The object was lifted and held through the hold and any disturbances.
    pub success: bool,
    /// Why not, when it failed.
    pub cause: Option<FailureCause>,
    /// The phase in which it failed (or the last phase run).
    pub phase: Phase,
    /// The object's rise over the trial, m.
    pub lift_m: f32,
    /// How far the object slid through the fingers after closing (at the grasp point), m.
    pub slip_m: f32,
    /// The object's rotation relative to the hand after closing, rad.
    pub slip_rotation_rad: f32,
    /// Finger-object contacts at the end of the hold (or of the last phase run).
    pub contacts: Vec<FingerContact>,
    /// Finger-object contacts once the fingers closed, before the lift: where the grasp
    /// touched, even when it did not hold.
    pub close_contacts: Vec<FingerContact>,
    /// The actuators' positions once closed.
    pub closed_positions: Vec<f32>,
    /// Simulated steps from the pre-grasp on (settling not included).
    pub steps: u64,
    /// Simulated time from the pre-grasp on, s.
    pub sim_time_s: f32,
}

impl TrialOutcome {
    /// The outcome in words, as `graspbed trial` prints it: success or the failure cause,
    /// the lift and slip, and the finger contacts at the end of the hold.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let _ = match self.cause {
            None => writeln!(out, "success: held through {:?}", self.phase),
            Some(cause) => writeln!(out, "failure: {cause} (during {:?})", self.phase),
        };
        let _ = writeln!(
            out,
            "  object rose {:.4} m, slipped {:.4} m and {:.2} deg relative to the hand; {} steps ({:.2} s simulated)",
            self.lift_m,
            self.slip_m,
            self.slip_rotation_rad.to_degrees(),
            self.steps,
            self.sim_time_s
        );
        let _ = writeln!(
            out,
            "  {} finger contacts at the end of the hold:",
            self.contacts.len()
        );
        for c in &self.contacts {
            let _ = writeln!(
                out,
                "    {:<20} at [{:+.4}, {:+.4}, {:+.4}] (object frame), normal force {:.2} N",
                c.finger_link, c.point[0], c.point[1], c.point[2], c.normal_force
            );
        }
        out
    }
}

/// Runs one trial: `objects` are placed at their poses and settled, the gripper executes
/// `grasp` on object `target`. `seed` drives the only random choice (tug directions).
pub fn run_trial(
    gripper: &Arc<GripperAsset>,
    objects: &[(Arc<ObjectAsset>, Pose)],
    target: usize,
    grasp: &Grasp,
    config: &TrialConfig,
    seed: u64,
) -> TrialOutcome {
    let mut builder = WorldBuilder::new(config.sim);
    for (asset, pose) in objects {
        builder = builder.object(asset.clone(), *pose);
    }
    let mut world = builder.build();
    world.settle(config.settle_time);
    execute_grasp(world, gripper, target, grasp, config, seed)
}

/// Executes `grasp` on object `target` of a world that is already set up and settled (the
/// world a camera has just observed): pre-grasp, approach, close, lift, hold, disturbances.
pub fn execute_grasp(
    world: World,
    gripper: &Arc<GripperAsset>,
    target: usize,
    grasp: &Grasp,
    config: &TrialConfig,
    seed: u64,
) -> TrialOutcome {
    execute_grasp_in(
        world,
        gripper,
        GraspTarget::Object(target),
        grasp,
        config,
        seed,
    )
    .outcome
}

/// A trial with the world it ran in, as [`execute_grasp_in`] hands it back.
pub struct TrialRun {
    /// What happened.
    pub outcome: TrialOutcome,
    /// The world at the end of the trial, the gripper still in it.
    pub world: World,
    /// The object the outcome is about (with [`GraspTarget::Touched`], the one the fingers
    /// closed on; the one nearest the grasp if they touched none).
    pub target: usize,
}

/// Which object a trial judges (slip, hold, contacts, lift).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraspTarget {
    /// This object, known before the grasp (a single-object trial).
    Object(usize),
    /// The object the fingers touch most once closed (ties: the lowest index): a grasp
    /// planned on a whole scene, as in clutter removal, names no object.
    Touched,
}

/// Executes `grasp` as [`execute_grasp`] does and hands back the world at the end of the
/// trial (the gripper still in it) and the object judged, so a caller can see where every
/// object ended up (which were lifted) and go on with the scene, as clutter removal does.
/// The outcome's object is the one `target` says; on a world without objects the trial ends
/// as [`FailureCause::NoContact`] before the gripper appears.
pub fn execute_grasp_in(
    world: World,
    gripper: &Arc<GripperAsset>,
    target: GraspTarget,
    grasp: &Grasp,
    config: &TrialConfig,
    seed: u64,
) -> TrialRun {
    let settle_steps = world.steps();
    let start_zs = world
        .objects
        .iter()
        .map(|o| world.physics.bodies[o.body].position().translation.z)
        .collect();
    let (index, touched) = match target {
        GraspTarget::Object(i) => (i, false),
        // Until the fingers close, judge the object nearest the grasp.
        GraspTarget::Touched => (nearest_object(&world, grasp.tcp.translation), true),
    };
    Trial {
        world,
        target: index,
        touched,
        start_zs,
        config,
        start_z: 0.0,
        grip_offset: None,
        settle_steps,
        close_contacts: Vec::new(),
    }
    .run(gripper, grasp, seed)
}

/// The object whose centre of mass is nearest `p` (0 when there is none).
fn nearest_object(world: &World, p: Vector) -> usize {
    let mut best = (f32::INFINITY, 0);
    for (i, o) in world.objects.iter().enumerate() {
        let d = world.physics.bodies[o.body].center_of_mass().distance(p);
        if d < best.0 {
            best = (d, i);
        }
    }
    best.1
}

struct Trial<'a> {
    world: World,
    target: usize,
    /// Whether the target is chosen once the fingers close ([`GraspTarget::Touched`]).
    touched: bool,
    /// Every object's height before the trial.
    start_zs: Vec<f32>,
    config: &'a TrialConfig,
    start_z: f32,
    /// The object's pose in the TCP frame once the fingers closed.
    grip_offset: Option<Pose>,
    /// Steps spent settling the scene before the trial proper.
    settle_steps: u64,
    /// Contacts once closed.
    close_contacts: Vec<FingerContact>,
}

impl Trial<'_> {
    fn run(mut self, gripper: &Arc<GripperAsset>, grasp: &Grasp, seed: u64) -> TrialRun {
        let c = self.config;
        if self.world.objects.is_empty() {
            return self.finish(Phase::PreGrasp, Some(FailureCause::NoContact), Vec::new());
        }
        self.start_z = self.world.object_pose(self.target).translation.z;
        let opening = grasp.width.map_or(1.0, |w| gripper.fraction_for_width(w));
        let approach = grasp.tcp.rotation * Vector::Z;
        let pre = Pose::from_parts(
            grasp.tcp.translation - approach * c.approach_distance,
            grasp.tcp.rotation,
        );

        if self.gripper_collides(gripper, &pre, opening)
            || self.gripper_collides(gripper, &grasp.tcp, opening)
        {
            return self.finish(
                Phase::PreGrasp,
                Some(FailureCause::CollisionAtStart),
                Vec::new(),
            );
        }
        self.world.add_gripper(gripper.clone(), pre, opening);

        // Approach along the approach axis, fingers open, by default with the hand rigid
        // (both ends are clear of the table and the rotation is fixed, so the path is too).
        let physics = &mut self.world.physics;
        if let Some(g) = self.world.gripper.as_mut() {
            g.set_rigid(physics, c.rigid_approach);
        }
        if let Err(cause) = self.move_tcp(&pre, &grasp.tcp, c.approach_time, |_| Ok(())) {
            return self.finish(Phase::Approach, Some(cause), Vec::new());
        }

        // Close until the fingers stall.
        let physics = &mut self.world.physics;
        if let Some(g) = self.world.gripper.as_mut() {
            g.set_rigid(physics, false);
        }
        self.gripper_mut().set_command(GripperCommand::Close);
        let close_steps = self.steps_for(c.close_time);
        let min_steps = self.steps_for(0.1).min(close_steps);
        let mut stalled_for = 0;
        for k in 0..close_steps {
            self.command_tcp(grasp.tcp);
            if let Err(cause) = self.step() {
                return self.finish(Phase::Close, Some(cause), Vec::new());
            }
            stalled_for = if self.gripper().is_stalled() {
                stalled_for + 1
            } else {
                0
            };
            if c.stop_close_on_stall && k >= min_steps && stalled_for >= self.steps_for(0.05) {
                break;
            }
        }
        if self.touched {
            self.target = self.most_touched();
            self.start_z = self.start_zs[self.target];
        }
        self.close_contacts = self.world.finger_contacts(self.target);
        if self.close_contacts.is_empty() {
            return self.finish(Phase::Close, Some(FailureCause::NoContact), Vec::new());
        }
        let tcp_now = self.gripper().tcp_pose(&self.world.physics);
        self.grip_offset = Some(tcp_now.inverse() * self.world.object_pose(self.target));

        // Lift, hold.
        let lifted = Pose::from_parts(
            grasp.tcp.translation + Vector::Z * c.lift_height,
            grasp.tcp.rotation,
        );
        if let Err(cause) = self.move_tcp(&grasp.tcp, &lifted, c.lift_time, |t| {
            t.held_or(FailureCause::SlipDuringLift)
        }) {
            return self.finish(Phase::Lift, Some(cause), Vec::new());
        }
        if let Err(cause) = self.held_or(FailureCause::SlipDuringLift) {
            return self.finish(Phase::Lift, Some(cause), Vec::new());
        }
        let hold = lifted;
        if let Err(cause) = self.move_tcp(&hold, &hold, c.hold_time, |t| {
            t.held_or(FailureCause::DroppedDuringHold)
        }) {
            return self.finish(Phase::Hold, Some(cause), Vec::new());
        }
        let contacts = self.world.finger_contacts(self.target);
        if let Err(cause) = self.disturb(&hold, seed) {
            return self.finish(Phase::Disturbance, Some(cause), contacts);
        }
        let phase = if c.disturbances.tugs > 0 || c.disturbances.shake {
            Phase::Disturbance
        } else {
            Phase::Hold
        };
        self.finish(phase, None, contacts)
    }

    /// The object with the most finger contacts (ties and none: the lowest index).
    fn most_touched(&self) -> usize {
        let mut best = (0, self.target);
        for i in 0..self.world.objects.len() {
            let n = self.world.finger_contacts(i).len();
            if n > best.0 {
                best = (n, i);
            }
        }
        best.1
    }

    fn gripper(&self) -> &crate::sim::GripperInstance {
        self.world
            .gripper
            .as_ref()
            .expect("the gripper is spawned before it is used")
    }

    fn gripper_mut(&mut self) -> &mut crate::sim::GripperInstance {
        self.world
            .gripper
            .as_mut()
            .expect("the gripper is spawned before it is used")
    }

    fn command_tcp(&mut self, pose: Pose) {
        if let Some(g) = &self.world.gripper {
            g.move_tcp(&mut self.world.physics, pose);
        }
    }

    fn steps_for(&self, seconds: f32) -> usize {
        (seconds / self.config.sim.dt).round() as usize
    }

    fn step(&mut self) -> Result<(), FailureCause> {
        self.world.step();
        if self.world.is_finite() {
            Ok(())
        } else {
            Err(FailureCause::Unstable)
        }
    }

    /// Moves the TCP from `from` to `to` over `duration` with a smooth (zero end velocity)
    /// profile, calling `check` after every step.
    fn move_tcp(
        &mut self,
        from: &Pose,
        to: &Pose,
        duration: f32,
        check: impl Fn(&Self) -> Result<(), FailureCause>,
    ) -> Result<(), FailureCause> {
        let steps = self.steps_for(duration).max(1);
        for k in 1..=steps {
            let s = k as f32 / steps as f32;
            let s = s * s * (3.0 - 2.0 * s);
            let pose = Pose::from_parts(
                from.translation.lerp(to.translation, s),
                from.rotation.slerp(to.rotation, s),
            );
            self.command_tcp(pose);
            self.step()?;
            check(self)?;
        }
        Ok(())
    }

    /// The object still sits in the hand where it was gripped (within `max_slip`) and is off
    /// the table; otherwise `cause`.
    fn held_or(&self, cause: FailureCause) -> Result<(), FailureCause> {
        let (slip, _) = self.slip();
        if slip > self.config.max_slip {
            Err(cause)
        } else {
            Ok(())
        }
    }

    /// How far the object slid through the fingers since they closed — the displacement,
    /// relative to the hand, of the object's material point that sat at the TCP then — and how
    /// far it turned. Measuring at the grasp point, not the centre of mass, keeps a mug that
    /// swings on its handle (held, turning about the contacts) apart from one that slides out.
    fn slip(&self) -> (f32, f32) {
        let Some(offset) = self.grip_offset else {
            return (0.0, 0.0);
        };
        let now = self.gripper().tcp_pose(&self.world.physics).inverse()
            * self.world.object_pose(self.target);
        let grasp_point = offset.inverse().translation;
        let moved = now.transform_point(grasp_point).length();
        let turned = (offset.rotation.inverse() * now.rotation)
            .to_axis_angle()
            .1
            .abs();
        (moved, turned.min(std::f32::consts::TAU - turned))
    }

    /// Tugs in `tugs` directions, then an optional shake, checking the hold after each.
    fn disturb(&mut self, hold: &Pose, seed: u64) -> Result<(), FailureCause> {
        let d = self.config.disturbances.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let object = &self.world.objects[self.target];
        let (body, weight) = (object.body, object.asset.mass() * self.config.sim.gravity);
        let yaw: f32 = rng.random::<f32>() * std::f32::consts::TAU;
        for k in 0..d.tugs {
            let direction = tug_direction(k, d.tugs, yaw);
            let force = direction * weight * d.tug_weight_factor;
            for _ in 0..self.steps_for(d.tug_duration) {
                let b = &mut self.world.physics.bodies[body];
                b.reset_forces(false);
                b.add_force(force, true);
                self.command_tcp(*hold);
                self.step()?;
                self.held_or(FailureCause::DroppedDuringDisturbance)?;
            }
            self.world.physics.bodies[body].reset_forces(false);
        }
        if d.shake {
            let steps = self.steps_for(d.shake_duration);
            for k in 1..=steps {
                let t = k as f32 * self.config.sim.dt;
                let phase = std::f32::consts::TAU * d.shake_frequency * t;
                // Ramp the amplitude in and out so the hand's velocity is continuous.
                let envelope = (std::f32::consts::PI * k as f32 / steps as f32).sin();
                let offset = hold.rotation
                    * Vector::new(phase.sin(), (2.0 * phase).sin(), 0.0)
                    * d.shake_amplitude
                    * envelope;
                let pose = Pose::from_parts(hold.translation + offset, hold.rotation);
                self.command_tcp(pose);
                self.step()?;
                self.held_or(FailureCause::DroppedDuringDisturbance)?;
            }
        }
        Ok(())
    }

    /// Whether the open gripper at `tcp` penetrates the table or an object by more than the
    /// tolerance.
    fn gripper_collides(&self, gripper: &GripperAsset, tcp: &Pose, opening: f32) -> bool {
        let base = *tcp * gripper.tcp.inverse();
        let poses = gripper.body_poses(&gripper.joint_positions(&gripper.targets_at(opening)));
        let tol = self.config.start_collision_tolerance;
        let colliders = &self.world.physics.colliders;
        let scene: Vec<ColliderHandle> = std::iter::once(self.world.table)
            .chain(self.world.objects.iter().map(|o| o.collider))
            .collect();
        gripper.bodies.iter().enumerate().any(|(b, body)| {
            body.colliders.iter().any(|(local, shape)| {
                let pose = base * poses[b] * *local;
                scene.iter().any(|&h| {
                    let other = &colliders[h];
                    matches!(
                        parry3d::query::contact(&pose, shape.as_ref(), other.position(), other.shape(), 0.0),
                        Ok(Some(c)) if c.dist < -tol
                    )
                })
            })
        })
    }

    fn finish(
        self,
        phase: Phase,
        cause: Option<FailureCause>,
        contacts: Vec<FingerContact>,
    ) -> TrialRun {
        let (slip_m, slip_rotation_rad) = if self.world.gripper.is_some() {
            self.slip()
        } else {
            (0.0, 0.0)
        };
        let lift_m = if self.target < self.world.objects.len() {
            self.world.object_pose(self.target).translation.z - self.start_z
        } else {
            0.0
        };
        let contacts = if contacts.is_empty() && cause.is_none() {
            self.world.finger_contacts(self.target)
        } else {
            contacts
        };
        let outcome = TrialOutcome {
            success: cause.is_none(),
            cause,
            phase,
            lift_m: if lift_m.is_finite() { lift_m } else { 0.0 },
            slip_m: if slip_m.is_finite() {
                slip_m
            } else {
                f32::INFINITY
            },
            slip_rotation_rad,
            contacts,
            close_contacts: self.close_contacts,
            closed_positions: self
                .world
                .gripper
                .as_ref()
                .map(|g| g.actuator_positions())
                .unwrap_or_default(),
            steps: self.world.steps() - self.settle_steps,
            sim_time_s: (self.world.steps() - self.settle_steps) as f32 * self.config.sim.dt,
        };
        TrialRun {
            outcome,
            world: self.world,
            target: self.target,
        }
    }
}

/// Tug `k` of `n`: horizontal directions evenly spread (turned by `yaw`), the last one down.
fn tug_direction(k: usize, n: usize, yaw: f32) -> Vector {
    if n > 1 && k == n - 1 {
        return -Vector::Z;
    }
    let horizontal = (n - usize::from(n > 1)).max(1);
    let a = yaw + std::f32::consts::TAU * k as f32 / horizontal as f32;
    Vector::new(a.cos(), a.sin(), 0.0)
}

/// Serialises a pose as `{ xyz, quat_wxyz }`.
mod pose_serde {
    use rapier3d::math::{Pose, Rotation, Vector};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct PoseRepr {
        xyz: [f32; 3],
        quat_wxyz: [f32; 4],
    }

    pub fn serialize<S: Serializer>(pose: &Pose, s: S) -> Result<S::Ok, S::Error> {
        let q = pose.rotation;
        PoseRepr {
            xyz: pose.translation.to_array(),
            quat_wxyz: [q.w, q.x, q.y, q.z],
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pose, D::Error> {
        let r = PoseRepr::deserialize(d)?;
        let [w, x, y, z] = r.quat_wxyz;
        Ok(Pose::from_parts(
            Vector::from(r.xyz),
            Rotation::from_xyzw(x, y, z, w).normalize(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::TriangleMesh;
    use crate::asset::object::{MassSpec, ObjectOptions};

    #[test]
    fn a_non_finite_state_ends_the_trial_as_unstable() {
        let options = ObjectOptions {
            mass: MassSpec::Mass(0.1),
            cache_dir: None,
            ..ObjectOptions::default()
        };
        let object = Arc::new(
            ObjectAsset::from_mesh("cube", TriangleMesh::cuboid([0.025; 3]), &options).unwrap(),
        );
        let pose = object.rest_pose(0.0, 0.0, 0.0);
        let config = TrialConfig::default();
        let world = WorldBuilder::new(config.sim).object(object, pose).build();
        let mut trial = Trial {
            world,
            target: 0,
            touched: false,
            start_zs: vec![0.0],
            config: &config,
            start_z: 0.0,
            grip_offset: None,
            settle_steps: 0,
            close_contacts: Vec::new(),
        };
        assert_eq!(trial.step(), Ok(()));
        let body = trial.world.objects[0].body;
        trial.world.physics.bodies[body].set_linvel(Vector::new(f32::NAN, 0.0, 0.0), true);
        assert_eq!(trial.step(), Err(FailureCause::Unstable));
        let outcome = trial
            .finish(Phase::Lift, Some(FailureCause::Unstable), Vec::new())
            .outcome;
        assert!(
            outcome.lift_m.is_finite(),
            "a blown-up state is reported with finite numbers"
        );
    }
}
