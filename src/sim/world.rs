//! A [`World`] is the mutable rapier state of one trial: the table, the objects and the
//! gripper, built from `Arc`-shared assets by a [`WorldBuilder`]. Worlds never share state,
//! so trials run in parallel safely, and each is deterministic from its inputs.

use std::sync::Arc;

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::*;

use super::gripper::GripperInstance;
use crate::asset::{GripperAsset, ObjectAsset};

/// Integration settings. The defaults are the ones measured to hold 5-20 N grasps of
/// 50-300 g objects steadily: 240 Hz steps, 6 solver iterations without contact clustering,
/// stiff contacts (240 Hz natural frequency, damping ratio 2: a 15 N squeeze then sinks
/// 0.4 mm into the fingers and does not chatter; at rapier's 30 Hz / 10 it sinks centimetres,
/// at 120 Hz / 10 it sinks 2.5 mm). Rapier's own 4 iterations with clustering let a squeezed
/// object creep down through the fingers: 20 N pinches of a mug's body held 0.59 of 75 trials
/// there and 0.97 here, of a knife's handle 0.36 and 0.80, for ~5.6 ms more physics per trial
/// (docs/trial.md has the table).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Time step, s.
    pub dt: f32,
    /// Solver iterations (substeps) per step.
    pub solver_iterations: usize,
    /// Natural frequency of the contact constraints, Hz.
    pub contact_frequency: f32,
    /// Damping ratio of the contact constraints (1 let fingers squeeze through a box).
    pub contact_damping_ratio: f32,
    /// Gravity, m/s², pointing down -z.
    pub gravity: f32,
    /// Friction coefficient of the table.
    pub table_friction: f32,
    /// Continuous collision detection (rapier's sweeps of fast bodies). On by default: the
    /// thin brim of a hat resting on the table sinks through it without (rapier counts a
    /// body as fast when it moves half its thinnest part in a step). Off saves ~5 % of a
    /// trial's physics when every object is thick.
    pub continuous_collision: bool,
    /// Rapier's contact clustering: the manifolds of a finger pressing several convex parts
    /// with nearly one normal merge into at most 4 points, and its simplified friction then
    /// solves one friction constraint per cluster. Off by default: with it, squeezed objects
    /// creep down through the fingers during the lift (see above); on is cheaper.
    pub contact_clustering: bool,
    /// Contact recycling, m: a collider pair whose contact points all moved less than this
    /// (relative to each other, since its last full contact update) keeps its contacts
    /// instead of recomputing them. 0 turns recycling off. At 0.2 mm it saves ~20 % of a
    /// trial's physics (an object resting on the table, or riding still in a closed hand,
    /// is not re-collided every step) and changed no hold rate measurably; read-out contact
    /// points are then at most this stale. Rapier's own 5 cm (at a 1 m length unit) would
    /// report where the fingers were, not where they are.
    pub contact_recycle_distance: f32,
}

impl SimParams {
    /// Checks every setting is one rapier can integrate; on error, the field and why.
    pub fn check(&self) -> Result<(), (&'static str, &'static str)> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        if !(positive(self.dt) && self.dt <= 0.05) {
            return Err(("dt", "a time step in (0, 0.05] s"));
        }
        if self.solver_iterations == 0 || self.solver_iterations > 100 {
            return Err(("solver_iterations", "between 1 and 100"));
        }
        if !positive(self.contact_frequency) {
            return Err(("contact_frequency", "a positive frequency in Hz"));
        }
        if !positive(self.contact_damping_ratio) {
            return Err(("contact_damping_ratio", "a positive damping ratio"));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err((
                "gravity",
                "a non-negative acceleration in m/s² (it points down)",
            ));
        }
        if !(self.table_friction.is_finite() && self.table_friction >= 0.0) {
            return Err(("table_friction", "a non-negative friction coefficient"));
        }
        if !(self.contact_recycle_distance.is_finite() && self.contact_recycle_distance >= 0.0) {
            return Err(("contact_recycle_distance", "a distance >= 0 m (0 = off)"));
        }
        Ok(())
    }
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt: 1.0 / 240.0,
            solver_iterations: 6,
            contact_frequency: 240.0,
            contact_damping_ratio: 2.0,
            gravity: 9.81,
            table_friction: 0.8,
            continuous_collision: true,
            contact_clustering: false,
            contact_recycle_distance: 2e-4,
        }
    }
}

/// Collision groups: the gripper never collides with itself.
pub(crate) mod groups {
    use rapier3d::prelude::*;
    pub const GRIPPER: Group = Group::GROUP_1;
    pub const TABLE: Group = Group::GROUP_2;
    pub const OBJECT: Group = Group::GROUP_3;

    pub fn gripper() -> InteractionGroups {
        InteractionGroups::new(GRIPPER, Group::ALL ^ GRIPPER, InteractionTestMode::And)
    }
    pub fn table() -> InteractionGroups {
        InteractionGroups::new(TABLE, Group::ALL ^ TABLE, InteractionTestMode::And)
    }
    pub fn object() -> InteractionGroups {
        InteractionGroups::new(OBJECT, Group::ALL, InteractionTestMode::And)
    }
}

/// Half-size of the table slab, m; its top face is the plane z = 0.
pub const TABLE_HALF_EXTENTS: [f32; 3] = [1.0, 1.0, 0.05];

/// An object placed in a world.
#[derive(Clone, Debug)]
pub struct ObjectInstance {
    /// Its asset.
    pub asset: Arc<ObjectAsset>,
    /// Its dynamic body; the body frame is the mesh frame.
    pub body: RigidBodyHandle,
    /// Its collider (the convex decomposition).
    pub collider: ColliderHandle,
}

/// Builds a [`World`]: `WorldBuilder::new(params).object(mug, pose).gripper(hand, tcp, 1.0).build()`.
#[derive(Clone, Debug, Default)]
pub struct WorldBuilder {
    params: SimParams,
    /// Each object with its pose and whether it is fixed in place.
    objects: Vec<(Arc<ObjectAsset>, Pose, bool)>,
    gripper: Option<(Arc<GripperAsset>, Pose, f32)>,
}

impl WorldBuilder {
    /// A builder with the given integration settings.
    pub fn new(params: SimParams) -> Self {
        WorldBuilder {
            params,
            ..Default::default()
        }
    }

    /// Adds an object at `pose` (of its mesh frame, in the world).
    pub fn object(mut self, asset: Arc<ObjectAsset>, pose: Pose) -> Self {
        self.objects.push((asset, pose, false));
        self
    }

    /// Adds an object fixed at `pose`, like the table: a prop such as a rack or a board that
    /// holds other objects up and never moves.
    pub fn fixed_object(mut self, asset: Arc<ObjectAsset>, pose: Pose) -> Self {
        self.objects.push((asset, pose, true));
        self
    }

    /// Adds the gripper with its TCP at `tcp_pose`, fingers at closure fraction `opening`
    /// (0 closed, 1 open).
    pub fn gripper(mut self, asset: Arc<GripperAsset>, tcp_pose: Pose, opening: f32) -> Self {
        self.gripper = Some((asset, tcp_pose, opening));
        self
    }

    /// Creates the rapier state.
    pub fn build(self) -> World {
        let p = self.params;
        let mut physics = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -p.gravity),
            ..PhysicsWorld::default()
        };
        let ip = &mut physics.integration_parameters;
        ip.dt = p.dt;
        ip.num_solver_iterations = p.solver_iterations;
        ip.contact_softness.natural_frequency = p.contact_frequency;
        ip.contact_softness.damping_ratio = p.contact_damping_ratio;
        // Contacts with the table keep rapier's own (60 Hz, damping ratio 10) softness: the
        // lightly damped finger contacts above let tall objects rock on the table.
        ip.contact_recycling = p.contact_recycle_distance > 0.0;
        ip.contact_clustering = p.contact_clustering;
        // 0 substeps is rapier's global CCD switch.
        ip.max_ccd_substeps = usize::from(p.continuous_collision);
        // Slop and prediction distances scale with the length unit: 1 m makes them large
        // next to 5 cm objects.
        ip.length_unit = 0.1;
        ip.normalized_contact_recycle_distance = p.contact_recycle_distance / ip.length_unit;

        let [hx, hy, hz] = TABLE_HALF_EXTENTS;
        let table_body =
            physics.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -hz)));
        let table = physics.insert_collider(
            ColliderBuilder::cuboid(hx, hy, hz)
                .friction(p.table_friction)
                .collision_groups(groups::table()),
            Some(table_body),
        );
        let objects = self
            .objects
            .into_iter()
            .map(|(asset, pose, fixed)| {
                // A fixed prop collides with its exact mesh: it never moves, so it needs
                // no convex parts, and they would fill a rack's slot.
                let (builder, shape) = match fixed.then(|| asset.exact_shape()).flatten() {
                    Some(exact) => (RigidBodyBuilder::fixed(), exact),
                    None if fixed => (RigidBodyBuilder::fixed(), asset.collision.clone()),
                    None => (RigidBodyBuilder::dynamic(), asset.collision.clone()),
                };
                let body = physics.insert_body(builder.pose(pose));
                let collider = physics.insert_collider(
                    ColliderBuilder::new(shape)
                        .mass_properties(asset.mass_properties)
                        .friction(asset.friction)
                        .collision_groups(groups::object()),
                    Some(body),
                );
                ObjectInstance {
                    asset,
                    body,
                    collider,
                }
            })
            .collect();
        let gripper = self.gripper.map(|(asset, tcp_pose, opening)| {
            GripperInstance::spawn(&mut physics, asset, tcp_pose, opening)
        });
        World {
            physics,
            params: p,
            table,
            objects,
            gripper,
            steps: 0,
        }
    }
}

/// The rapier state of one trial.
pub struct World {
    /// The rapier sets and pipelines.
    pub physics: PhysicsWorld,
    /// The settings it was built with.
    pub params: SimParams,
    /// The table's collider (top face at z = 0).
    pub table: ColliderHandle,
    /// Objects, in the order they were added.
    pub objects: Vec<ObjectInstance>,
    /// The gripper, if any.
    pub gripper: Option<GripperInstance>,
    steps: u64,
}

impl World {
    /// Advances one time step: the gripper controller sets its motors, then rapier steps.
    pub fn step(&mut self) {
        if let Some(g) = &mut self.gripper {
            g.control(&mut self.physics);
        }
        self.physics.step();
        self.steps += 1;
    }

    /// Simulated time, s.
    pub fn time(&self) -> f32 {
        self.steps as f32 * self.params.dt
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Adds the gripper to a built world (after the objects have settled, say) with its TCP at
    /// `tcp_pose` and fingers at closure fraction `opening`.
    pub fn add_gripper(&mut self, asset: Arc<GripperAsset>, tcp_pose: Pose, opening: f32) {
        self.gripper = Some(GripperInstance::spawn(
            &mut self.physics,
            asset,
            tcp_pose,
            opening,
        ));
    }

    /// The pose of object `i`.
    pub fn object_pose(&self, i: usize) -> Pose {
        *self.physics.bodies[self.objects[i].body].position()
    }

    /// Steps until every object is at rest (linear speed below 1 mm/s and angular below
    /// 0.01 rad/s for 10 consecutive steps) or `max_time` has passed; true if at rest.
    pub fn settle(&mut self, max_time: f32) -> bool {
        self.settle_where(max_time, |_, _| true)
    }

    /// [`World::settle`], judging only the objects `watched` accepts (by index and pose): a
    /// clutter scene ignores objects that rolled out of its workspace, which leave it anyway.
    pub fn settle_where(&mut self, max_time: f32, watched: impl Fn(usize, &Pose) -> bool) -> bool {
        let mut quiet = 0;
        let max_steps = (max_time / self.params.dt).ceil() as u64;
        for _ in 0..max_steps {
            self.step();
            let at_rest = self.objects.iter().enumerate().all(|(i, o)| {
                let b = &self.physics.bodies[o.body];
                !watched(i, b.position())
                    || b.is_sleeping()
                    || (b.linvel().length() < 1e-3 && b.angvel().length() < 1e-2)
            });
            quiet = if at_rest { quiet + 1 } else { 0 };
            if quiet >= 10 {
                return true;
            }
        }
        false
    }

    /// True when the last step was sound: rapier quarantined no body or collider for a
    /// non-finite state (it resets and disables such bodies, which would silently spoil the
    /// trial), and every body is finite and within 100 m of the origin.
    pub fn is_finite(&self) -> bool {
        let q = self.physics.quarantine();
        q.bodies().is_empty()
            && q.colliders().is_empty()
            && self.physics.bodies.iter().all(|(_, b)| {
                let p = b.position();
                p.translation.is_finite()
                    && p.rotation.is_finite()
                    && p.translation.length() < 100.0
                    && b.linvel().is_finite()
            })
    }
}
