//! A gripper in a world: the kinematic base moved as the hand, dynamic finger bodies on
//! motorised impulse joints, and the controller that opens, closes (force-limited) and
//! drives `<mimic>` followers, which rapier cannot constrain by itself.

use std::sync::Arc;

use rapier3d::math::Pose;
use rapier3d::prelude::*;

use super::world::groups;
use crate::asset::GripperAsset;
use crate::asset::gripper::{Drive, JointKind};

/// What the gripper's actuators are asked to do.
#[derive(Clone, Debug, PartialEq)]
pub enum GripperCommand {
    /// Hold the actuators at these targets (position control, at their effort limits).
    Position(Vec<f32>),
    /// Close towards `closed` at a steady speed with the force capped at `max_effort`,
    /// so the fingers stall on the object and squeeze with exactly that force.
    Close,
}

/// Bandwidth of position control (opening, holding open, linkage bars), Hz.
const POSITION_BANDWIDTH_HZ: f32 = 15.0;
/// A finger that moved less than `STALL_SPEED * STALL_WINDOW_S` over `STALL_WINDOW_S` has
/// stalled (m/s, rad/s; s).
const STALL_SPEED_LINEAR: f32 = 0.01;
const STALL_SPEED_ANGULAR: f32 = 0.1;
const STALL_WINDOW_S: f32 = 0.05;
/// The squeeze spring reaches zero force this far back from its pre-loaded target (m, rad):
/// the smaller, the stiffer the hold.
const PRELOAD_TRAVEL_LINEAR: f32 = 0.005;
const PRELOAD_TRAVEL_ANGULAR: f32 = 0.05;
/// While squeezing, the motor may exceed the effort limit by this factor to resist a tug.
const SQUEEZE_FORCE_MARGIN: f32 = 1.5;
/// Free closing speed: prismatic m/s, revolute rad/s.
const CLOSE_SPEED_LINEAR: f32 = 0.1;
const CLOSE_SPEED_ANGULAR: f32 = 1.5;

/// How the controller drives one joint, decided once from the asset.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    /// The base: moved kinematically, no joint.
    Base,
    /// Moves a finger: an actuated joint, or a mimic follower on another branch (Franka's
    /// second finger). Closes force-limited.
    Finger,
    /// A mimic follower down its own finger's chain (the bar that keeps a pad parallel):
    /// geometry, rigidly held where its chain's driven joint `anchor` implies.
    Linkage {
        anchor: usize,
        multiplier: f32,
        offset: f32,
    },
    /// A mimic follower that carries no finger (a dangling bar of an open four-bar): keeps up
    /// with its leader's measured position.
    Follower {
        leader: usize,
        multiplier: f32,
        offset: f32,
    },
    /// A pad-carrying bar of a closed parallelogram: it keeps its orientation to the base over
    /// the whole stroke, so instead of a lock on its joint (which lags its chain by a step and
    /// over-constrains the closed loop) it is held at that orientation to the base, a
    /// constraint that never changes, and its joint is free.
    Oriented,
    /// Neither actuated nor mimic: held at zero.
    Passive,
    /// The cut-off bar of a closed loop (see [`LoopClosure`](crate::asset::gripper::LoopClosure)):
    /// no motor, moved by the loop. It carries part of the squeeze, as the real linkage's
    /// second bar does.
    Free,
}

/// A gripper spawned in a rapier world.
#[derive(Clone, Debug)]
pub struct GripperInstance {
    /// Its asset.
    pub asset: Arc<GripperAsset>,
    /// One rapier body per asset body; index 0 is the kinematic base.
    pub bodies: Vec<RigidBodyHandle>,
    /// The joint to each body's parent (`None` for the base).
    pub joints: Vec<Option<ImpulseJointHandle>>,
    /// Colliders of each body.
    pub colliders: Vec<Vec<ColliderHandle>>,
    command: GripperCommand,
    /// Per body: how it is driven.
    roles: Vec<Role>,
    /// Per body: the joint target the command implies.
    joint_targets: Vec<f32>,
    /// Per body: the joint's force or torque limit.
    efforts: Vec<f32>,
    /// Per body: +1 or -1, the sign of the joint's motion from open to closed.
    closing_direction: Vec<f32>,
    /// Per body: how far past the stall position the squeeze spring aims.
    preload_travel: Vec<f32>,
    /// Per body, while closing: the sweeping position set-point.
    setpoints: Vec<f32>,
    /// Per body, while closing: (stall position, squeeze target) once the finger stalled.
    squeeze: Vec<Option<(f32, f32)>>,
    /// Per body, while closing: steps the joint has stayed near `still_anchor`.
    still_steps: Vec<u32>,
    /// Per body, while closing: where the current still window started.
    still_anchor: Vec<f32>,
    /// Joint positions (per body) measured at the last control step.
    pub positions: Vec<f32>,
    /// Their rate of change at the last control step, m/s or rad/s.
    pub speeds: Vec<f32>,
    /// While the hand is rigid (see [`set_rigid`](Self::set_rigid)): each body's pose in the
    /// base's frame.
    rigid_offsets: Option<Vec<Pose>>,
    dt: f32,
}

impl GripperInstance {
    /// Builds the gripper's bodies and joints with its TCP at `tcp_pose` and the fingers at
    /// closure fraction `opening` (0 closed, 1 open), holding there.
    pub fn spawn(
        physics: &mut PhysicsWorld,
        asset: Arc<GripperAsset>,
        tcp_pose: Pose,
        opening: f32,
    ) -> GripperInstance {
        let targets = asset.targets_at(opening);
        let q = asset.joint_positions(&targets);
        let passes = &mut physics.integration_parameters.num_internal_pgs_iterations;
        *passes = (*passes).max(asset.solver_passes);
        let base_pose = tcp_pose * asset.tcp.inverse();
        let poses = asset.body_poses(&q);
        let roles = roles(&asset);
        let mut bodies = Vec::with_capacity(asset.bodies.len());
        let mut joints = Vec::with_capacity(asset.bodies.len());
        let mut colliders = Vec::with_capacity(asset.bodies.len());
        for (i, body) in asset.bodies.iter().enumerate() {
            let pose = base_pose * poses[i];
            let builder = if body.joint.is_none() {
                RigidBodyBuilder::kinematic_position_based()
            } else {
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(body.solver_mass)
                    .gravity_scale(body.gravity_scale)
            };
            let handle = physics.insert_body(builder.pose(pose).can_sleep(false));
            let mut handles = Vec::with_capacity(body.colliders.len());
            for (local, shape) in &body.colliders {
                handles.push(
                    physics.insert_collider(
                        // The body carries the link's mass; zero mass properties given
                        // outright spare rapier integrating each hull's volume per trial.
                        ColliderBuilder::new(shape.clone())
                            .position(*local)
                            .mass_properties(parry3d::mass_properties::MassProperties::default())
                            .friction(asset.friction)
                            .collision_groups(groups::gripper()),
                        Some(handle),
                    ),
                );
            }
            let joint = body.joint.as_ref().map(|j| {
                if matches!(roles[i], Role::Linkage { .. }) {
                    // A linkage bar is a rigid lock whose frame the controller moves each step
                    // to where its chain puts it (see `control`).
                    let lock = GenericJointBuilder::new(JointAxesMask::all())
                        .local_frame1(j.frame_in_parent * j.motion(q[i]))
                        .local_frame2(j.frame_in_child)
                        .contacts_enabled(false)
                        .build();
                    return physics.insert_impulse_joint(bodies[j.parent], handle, lock);
                }
                let (free, axis) = match j.kind {
                    JointKind::Prismatic => (JointAxesMask::LIN_X, JointAxis::LinX),
                    JointKind::Revolute => (JointAxesMask::ANG_X, JointAxis::AngX),
                };
                let mut builder = GenericJointBuilder::new(JointAxesMask::all() ^ free)
                    .local_frame1(j.frame_in_parent)
                    .local_frame2(j.frame_in_child)
                    .contacts_enabled(false)
                    .motor_model(axis, MotorModel::ForceBased);
                if let Some(limits) = j.limits {
                    builder = builder.limits(axis, limits);
                }
                physics.insert_impulse_joint(bodies[j.parent], handle, builder.build())
            });
            bodies.push(handle);
            joints.push(joint);
            colliders.push(handles);
        }
        // Each parallel bar: its orientation to the base, as it is at every stroke position.
        for (i, role) in roles.iter().enumerate() {
            if *role == Role::Oriented {
                let keep = GenericJointBuilder::new(JointAxesMask::ANG_AXES)
                    .local_frame1(Pose::from_parts(Vector::ZERO, poses[i].rotation))
                    .local_frame2(Pose::IDENTITY)
                    .contacts_enabled(false)
                    .build();
                physics.insert_impulse_joint(bodies[0], bodies[i], keep);
            }
        }
        // Each closed loop: a ball joint where its two bars meet (see `asset::gripper::loops`).
        for l in &asset.loops {
            let ball = GenericJointBuilder::new(JointAxesMask::LIN_AXES)
                .local_anchor1(l.anchors[0])
                .local_anchor2(l.anchors[1])
                .contacts_enabled(false)
                .build();
            physics.insert_impulse_joint(bodies[l.bodies[0]], bodies[l.bodies[1]], ball);
        }
        let n = bodies.len();
        let q_open = asset.joint_positions(&asset.targets_at(1.0));
        let q_closed = asset.joint_positions(&asset.targets_at(0.0));
        let closing_direction = q_open
            .iter()
            .zip(&q_closed)
            .map(|(o, c)| if c >= o { 1.0 } else { -1.0 })
            .collect();
        let preload_travel = asset
            .bodies
            .iter()
            .map(|b| match b.joint.as_ref().map(|j| j.kind) {
                Some(JointKind::Revolute) => PRELOAD_TRAVEL_ANGULAR,
                _ => PRELOAD_TRAVEL_LINEAR,
            })
            .collect();
        let efforts = asset
            .bodies
            .iter()
            .map(|b| joint_effort(&asset, b))
            .collect();
        let ip = &physics.integration_parameters;
        GripperInstance {
            joint_targets: q.clone(),
            asset,
            bodies,
            joints,
            colliders,
            command: GripperCommand::Position(targets),
            roles,
            efforts,
            closing_direction,
            preload_travel,
            setpoints: vec![0.0; n],
            squeeze: vec![None; n],
            still_steps: vec![0; n],
            still_anchor: vec![0.0; n],
            positions: q,
            speeds: vec![0.0; n],
            rigid_offsets: None,
            dt: ip.dt,
        }
    }

    /// Moves the hand so that its TCP reaches `tcp_pose` at the end of the next step.
    pub fn move_tcp(&self, physics: &mut PhysicsWorld, tcp_pose: Pose) {
        let base = tcp_pose * self.asset.tcp.inverse();
        physics.bodies[self.bodies[0]].set_next_kinematic_position(base);
        if let Some(offsets) = &self.rigid_offsets {
            for (&body, offset) in self.bodies.iter().zip(offsets).skip(1) {
                physics.bodies[body].set_next_kinematic_position(base * *offset);
            }
        }
    }

    /// Makes the whole hand one rigid, kinematic piece with the fingers where they are
    /// (`true`), or gives the fingers back to their joints and motors (`false`).
    ///
    /// An open hand moving through free space is what a position-controlled hand held at
    /// its stops is: rigid. Simulating its fingers on motorised joints there costs about as
    /// much as the object resting on the table (two 6-row joint constraints per solver
    /// iteration) and changed no hold rate measurably (docs/trial.md), so a trial approaches
    /// with a rigid hand and turns the fingers compliant when they start to close. A rigid
    /// hand pushes what it bumps like the kinematic base does.
    pub fn set_rigid(&mut self, physics: &mut PhysicsWorld, rigid: bool) {
        if rigid == self.rigid_offsets.is_some() {
            return;
        }
        let base = *physics.bodies[self.bodies[0]].position();
        let offsets = self
            .bodies
            .iter()
            .map(|&b| base.inverse() * *physics.bodies[b].position())
            .collect();
        let kind = if rigid {
            RigidBodyType::KinematicPositionBased
        } else {
            RigidBodyType::Dynamic
        };
        for &body in &self.bodies[1..] {
            physics.bodies[body].set_body_type(kind, true);
        }
        self.rigid_offsets = rigid.then_some(offsets);
        if !rigid {
            // The joints were idle: measure them afresh so no speed spike reaches the
            // controller's stall detection.
            self.control(physics);
            self.speeds.iter_mut().for_each(|s| *s = 0.0);
        }
    }

    /// The TCP's current pose in the world.
    pub fn tcp_pose(&self, physics: &PhysicsWorld) -> Pose {
        *physics.bodies[self.bodies[0]].position() * self.asset.tcp
    }

    /// Sets the command; the per-joint targets it implies are computed here, once.
    pub fn set_command(&mut self, command: GripperCommand) {
        self.setpoints.clone_from(&self.positions);
        self.squeeze.iter_mut().for_each(|s| *s = None);
        self.still_steps.iter_mut().for_each(|s| *s = 0);
        self.joint_targets = match &command {
            GripperCommand::Position(targets) => self.asset.joint_positions(targets),
            GripperCommand::Close => self.asset.joint_positions(&self.asset.targets_at(0.0)),
        };
        self.command = command;
    }

    /// The current command.
    pub fn command(&self) -> &GripperCommand {
        &self.command
    }

    /// Measures the joints and sets every motor (and actuator force) for the current
    /// command. Called by [`World::step`](super::World::step) before each physics step.
    ///
    /// Closing a finger: a set-point sweeps towards `closed` at the closing speed on a stiff
    /// spring capped at the effort, so the free finger follows it and a blocked one is
    /// pushed with the effort (a soft, heavily damped spring would set the speed too, but
    /// its push on a light link within one solver pass is far below the effort). Once the
    /// finger has stalled, a spring pre-loaded to exactly the effort at the stall position
    /// takes over: unlike a saturated motor it pushes back when the object moves sideways,
    /// so the grasp is stable and damped.
    ///
    /// Mimic followers on another finger get their own target `multiplier * leader_target +
    /// offset`; tracking the leader's *measured* position would couple the fingers through
    /// the object with a one-step delay, which oscillates. Followers down their own finger's
    /// chain are rigid locks moved to where the chain puts them; followers that carry no
    /// finger keep up with their leader.
    pub fn control(&mut self, physics: &mut PhysicsWorld) {
        if self.rigid_offsets.is_some() {
            return;
        }
        let closing = matches!(self.command, GripperCommand::Close);
        for b in 1..self.bodies.len() {
            let Some(j) = self.asset.bodies[b].joint.clone() else {
                continue;
            };
            let parent_pose = *physics.bodies[self.bodies[j.parent]].position();
            let child_pose = *physics.bodies[self.bodies[b]].position();
            let q = j.position(&parent_pose, &child_pose);
            self.speeds[b] = (q - self.positions[b]) / self.dt;
            self.positions[b] = q;
            let Some(handle) = self.joints[b] else {
                continue;
            };
            let axis = match j.kind {
                JointKind::Prismatic => JointAxis::LinX,
                JointKind::Revolute => JointAxis::AngX,
            };
            let inertia = effective_inertia(&self.asset.bodies[b], j.kind);
            let effort = self.efforts[b];
            let (target, k, d, cap) = match (self.roles[b], closing) {
                (Role::Finger, true) => self.close_finger(b, &j, q, inertia),
                (
                    Role::Linkage {
                        anchor,
                        multiplier,
                        offset,
                    },
                    _,
                ) => {
                    let target = match self.command {
                        GripperCommand::Close => {
                            j.clamp(multiplier * self.actuator_estimate(anchor) + offset)
                        }
                        GripperCommand::Position(_) => self.joint_targets[b],
                    };
                    if let Some(joint) = physics.impulse_joints.get_mut(handle, false) {
                        joint
                            .data
                            .set_local_frame1(j.frame_in_parent * j.motion(target));
                    }
                    continue;
                }
                (
                    Role::Follower {
                        leader,
                        multiplier,
                        offset,
                    },
                    true,
                ) => {
                    let (k, d) = position_gains(inertia, POSITION_BANDWIDTH_HZ);
                    (
                        j.clamp(multiplier * self.positions[leader] + offset),
                        k,
                        d,
                        effort,
                    )
                }
                (Role::Free | Role::Oriented, _) => (0.0, 0.0, 0.0, 0.0),
                (Role::Passive, _) => {
                    let (k, d) = position_gains(inertia, POSITION_BANDWIDTH_HZ);
                    (j.clamp(0.0), k, d, effort)
                }
                _ => {
                    let (k, d) = position_gains(inertia, POSITION_BANDWIDTH_HZ);
                    (self.joint_targets[b], k, d, effort)
                }
            };
            if let Some(joint) = physics.impulse_joints.get_mut(handle, false) {
                joint.data.set_motor(axis, target, 0.0, k, d);
                joint.data.set_motor_max_force(axis, cap);
            }
        }
    }

    /// One closing finger: stall detection, then the sweeping set-point or the latched
    /// squeeze. Returns the motor's (target, stiffness, damping, force cap).
    fn close_finger(
        &mut self,
        b: usize,
        j: &crate::asset::gripper::BodyJoint,
        q: f32,
        inertia: f32,
    ) -> (f32, f32, f32, f32) {
        let direction = self.closing_direction[b];
        let (close_speed, stall_speed) = match j.kind {
            JointKind::Prismatic => (CLOSE_SPEED_LINEAR, STALL_SPEED_LINEAR),
            JointKind::Revolute => (CLOSE_SPEED_ANGULAR, STALL_SPEED_ANGULAR),
        };
        // Contacts make a stalled finger chatter by fractions of a millimetre per step, so
        // stalling is judged by displacement over a window, not by speed.
        if (q - self.still_anchor[b]).abs() < stall_speed * STALL_WINDOW_S {
            self.still_steps[b] += 1;
        } else {
            self.still_anchor[b] = q;
            self.still_steps[b] = 0;
        }
        let travel = self.preload_travel[b];
        // If the finger runs through most of the squeeze travel (the object turned or slid
        // out of it), the spring has gone slack: close again and latch anew where it stalls.
        // Re-latching on every small inward move instead would ratchet one finger in and
        // push the object out of the other side.
        let slack =
            self.squeeze[b].is_some_and(|(q_stall, _)| (q - q_stall) * direction > 0.8 * travel);
        if slack {
            self.squeeze[b] = None;
            self.still_steps[b] = 0;
            self.setpoints[b] = q;
        } else if self.squeeze[b].is_none()
            && self.still_steps[b] as f32 * self.dt >= STALL_WINDOW_S
        {
            self.squeeze[b] = Some((q, q + direction * travel));
        }
        let effort = self.efforts[b];
        let k = effort / travel;
        let d = 2.0 * (k * inertia).sqrt();
        match self.squeeze[b] {
            Some((_, squeeze_target)) => (squeeze_target, k, d, SQUEEZE_FORCE_MARGIN * effort),
            None => {
                let closed = self.joint_targets[b];
                let setpoint = &mut self.setpoints[b];
                *setpoint = if direction > 0.0 {
                    (*setpoint + close_speed * self.dt).min(closed)
                } else {
                    (*setpoint - close_speed * self.dt).max(closed)
                };
                (*setpoint, k, d, effort)
            }
        }
    }

    /// The actuator position implied by the measured position of body `b`'s joint (the
    /// inverse of its mimic relation).
    fn actuator_estimate(&self, b: usize) -> f32 {
        match self.asset.bodies[b].joint.as_ref().map(|j| j.drive) {
            Some(Drive::Mimic {
                multiplier, offset, ..
            }) if multiplier != 0.0 => (self.positions[b] - offset) / multiplier,
            _ => self.positions[b],
        }
    }

    /// True when every actuated joint has stalled while closing and squeezes.
    pub fn is_stalled(&self) -> bool {
        self.asset
            .actuators
            .iter()
            .all(|a| self.squeeze[a.body].is_some())
    }

    /// The actuators' measured positions.
    pub fn actuator_positions(&self) -> Vec<f32> {
        self.asset
            .actuators
            .iter()
            .map(|a| self.positions[a.body])
            .collect()
    }
}

/// Decides how each body's joint is driven.
fn roles(asset: &GripperAsset) -> Vec<Role> {
    let n = asset.bodies.len();
    let mut moves_finger: Vec<bool> = asset.bodies.iter().map(|b| b.is_finger).collect();
    // Parents come before children: propagate "carries a finger" upwards from the leaves.
    for b in (1..n).rev() {
        if let Some(j) = &asset.bodies[b].joint
            && moves_finger[b]
        {
            moves_finger[j.parent] = true;
        }
    }
    let driven_by = |b: usize| match asset.bodies[b].joint.as_ref().map(|j| j.drive) {
        Some(Drive::Actuator(a)) | Some(Drive::Mimic { actuator: a, .. }) => Some(a),
        _ => None,
    };
    // The cut-off bar of a closed loop is moved by the loop alone. The finger it joins must
    // not rest its orientation on the loop's convergence (freed, linkage_2f on mug_handle with
    // the oracle, 40 trials, 4 passes: 0.82 against 0.88 locked), nor on a lock moved each
    // step to where the last step's chain put it: inside the loop that lock lags by one step,
    // the four-bar then has no freedom within a step and moves only as far as the solver
    // yields (closures off by mrad with the approach; a hand at 5 % torque with 30 g bars
    // stalled before touching). A parallelogram's pad keeps its orientation to the base over
    // the stroke, a constraint that never changes: held by it (`Oriented`), the same trials
    // give 0.78 and 0.97 on two seed sets where the lock gave 0.75 and 0.93, and the weak hand
    // closes and slips. Fingers that turn relative to the base keep the lock.
    let looped = |b: usize| asset.loops.iter().any(|l| l.bodies[0] == b);
    // Whether body b keeps its orientation to the base from open to closed.
    let strokes =
        [0.0, 0.5, 1.0].map(|f| asset.body_poses(&asset.joint_positions(&asset.targets_at(f))));
    let keeps_orientation = |b: usize| {
        strokes
            .iter()
            .all(|p| p[b].rotation.angle_between(strokes[0][b].rotation) < 1e-3)
    };
    (0..n)
        .map(|b| {
            let Some(j) = &asset.bodies[b].joint else {
                return Role::Base;
            };
            if looped(b) {
                return Role::Free;
            }
            match j.drive {
                Drive::Passive => Role::Passive,
                Drive::Actuator(_) => Role::Finger,
                Drive::Mimic {
                    actuator,
                    multiplier,
                    offset,
                } => {
                    // The nearest ancestor driven by the same actuator, if any.
                    let mut parent = j.parent;
                    let anchor = loop {
                        if driven_by(parent) == Some(actuator) {
                            break Some(parent);
                        }
                        match asset.bodies[parent].joint.as_ref() {
                            Some(pj) => parent = pj.parent,
                            None => break None,
                        }
                    };
                    let closes_a_loop = asset.loops.iter().any(|l| l.bodies[1] == b);
                    match anchor {
                        Some(_) if closes_a_loop && keeps_orientation(b) => Role::Oriented,
                        Some(anchor) => Role::Linkage {
                            anchor,
                            multiplier,
                            offset,
                        },
                        None if moves_finger[b] => Role::Finger,
                        None => Role::Follower {
                            leader: asset.actuators[actuator].body,
                            multiplier,
                            offset,
                        },
                    }
                }
            }
        })
        .collect()
}

/// The force or torque limit of a body's joint: an actuator's `max_effort`; for a mimic
/// follower its leader's, scaled by the multiplier when both move the same way (prismatic or
/// revolute), else its own URDF effort; for a passive joint its URDF effort (or unlimited).
fn joint_effort(asset: &GripperAsset, body: &crate::asset::gripper::GripperBody) -> f32 {
    let Some(j) = &body.joint else { return 0.0 };
    let urdf = if j.effort > 0.0 { j.effort } else { f32::MAX };
    match j.drive {
        Drive::Actuator(a) => asset.actuators[a].max_effort,
        Drive::Mimic {
            actuator,
            multiplier,
            ..
        } => {
            let leader = &asset.actuators[actuator];
            let leader_kind = asset.bodies[leader.body].joint.as_ref().map(|l| l.kind);
            if leader_kind == Some(j.kind) {
                leader.max_effort * multiplier.abs().max(1e-3)
            } else {
                urdf.min(leader.max_effort)
            }
        }
        Drive::Passive => urdf,
    }
}

/// Mass (prismatic) or a representative moment of inertia (revolute) of a joint's child.
fn effective_inertia(body: &crate::asset::gripper::GripperBody, kind: JointKind) -> f32 {
    let props = &body.solver_mass;
    match kind {
        JointKind::Prismatic => props.mass(),
        // The child swings about the joint: its inertia there is dominated by m·r², with r
        // the distance from the joint axis to the centre of mass.
        JointKind::Revolute => {
            let r = body
                .joint
                .as_ref()
                .map(|j| {
                    let com_in_joint = j.frame_in_child.inverse() * props.local_com;
                    (com_in_joint.y * com_in_joint.y + com_in_joint.z * com_in_joint.z).sqrt()
                })
                .unwrap_or(0.0);
            props.mass() * r * r + props.principal_inertia().max_element()
        }
    }
}

/// Critically damped PD gains for a second-order response at `bandwidth_hz`.
fn position_gains(inertia: f32, bandwidth_hz: f32) -> (f32, f32) {
    let w = std::f32::consts::TAU * bandwidth_hz;
    (inertia * w * w, 2.0 * inertia * w)
}
