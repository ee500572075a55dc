//! Gripper assets: `robots/<name>/gripper.toml` plus the URDF it names, compiled once into the
//! rigid bodies, joints, actuators and grasp frame a simulation needs.
//!
//! Compilation follows the URDF tree below `base_link` only. Links joined by fixed joints are
//! merged into one rigid body (as simulators usually do: it is exact and cheaper); every
//! other joint becomes a motorised joint between two bodies. `<mimic>` joints are driven by
//! the controller to `multiplier * q_leader + offset`, since rapier has no mimic constraint.
//!
//! [`GripperAsset::load`] reads the files; the compilation's stages, in order, are `tree`
//! (the links and joints below `base_link`), `actuators` (what drives each joint), `bodies`
//! (links merged over fixed joints), `mass` (colliders and mass properties) and `tcp` (the
//! grasp frame and the opening table). `measure` measures the fingers (gap and pads) for the
//! opening table, `graspbed check` and `init`, which proposes a gripper.toml from a URDF alone
//! (`graspbed gripper init`).

mod actuators;
mod bodies;
pub mod init;
mod loops;
mod mass;
pub mod measure;
mod tcp;
mod tree;

pub use init::GripperProposal;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::Deserialize;

use super::error::{AssetError, read_toml};
use super::pose::rotation_from_rpy;
use super::urdf::UrdfDocument;
pub use loops::LoopClosure;

/// Mass given to a moving link whose URDF declares no `<inertial>` and whose collision
/// volume is too small to derive one: 10 g, a light finger.
pub const MIN_LINK_MASS: f32 = 0.01;
/// Density used to derive a mass from collision volume for links without `<inertial>`
/// (kg/m³; aluminium is 2700, printed plastic ~1200).
pub const LINK_DENSITY: f32 = 1200.0;
/// Principal inertias are kept at least `mass * MIN_GYRATION_RADIUS²`: an inertia far smaller
/// than a link's size makes a joint chain stiff and explode (5 mm radius of gyration).
pub const MIN_GYRATION_RADIUS: f32 = 0.005;
/// ... and at most `mass * MAX_GYRATION_RADIUS²` (1 m): a larger one on a hand-sized link is
/// a typo (units in g·mm², say) and is replaced by the collision shape's inertia.
pub const MAX_GYRATION_RADIUS: f32 = 1.0;
/// Default of gripper.toml's `min_solver_mass`, kg: the least effective mass any collider
/// point of a moving link may have in the solver (see `mass::solver_mass`); lighter links are
/// made uniformly denser for the solver, keeping their true weight. 4 g sits below the
/// shipped hands' weakest points (franka_like 4.6 g, parallel_jaw 5.5 g: they are left as
/// they are, so their tuned trials do not change) and well above the 0.2 g of box-pad fingers
/// weighing 15 g, whose contacts the solver otherwise pushes apart faster than the motors close.
pub const DEFAULT_MIN_SOLVER_MASS: f32 = 0.004;
/// Default `min_solver_mass` of a hand with closed loops, kg: its bars carry the squeeze in
/// series, and each light one loses part of it (linkage_2f's bars weigh 0.9-5.9 g at their
/// weakest points; mug_handle with the oracle, 40 trials: task success 0.50 with no floor,
/// 0.65 at 4 g, 0.78 at 10 g, 0.93 at 30 g, 0.90 at 100 g; on a second set of seeds 0.47 at
/// 4 g, 0.57 at 10 g, 0.75 at 30 g, 0.72 at 100 g; measured with the pads' parallel lock,
/// before their orientation was held to the base instead). An open parallel hand is better
/// left alone (franka_like at 30 g: 1.00 -> 0.90 on the same scenario).
pub const LOOP_MIN_SOLVER_MASS: f32 = 0.03;
/// Solver passes per substep for a hand with closed loops or with links made denser for the
/// solver, when gripper.toml sets none. A loop's squeeze crosses two bars and a ball joint
/// (linkage_2f, mug_handle with the oracle over 40 trials, pads held parallel to the base,
/// on two seed sets: task success 0.72 / 0.82 at 1 pass, 0.70 / 0.88 at 2, 0.78 / 0.97 at 4;
/// on a third set kept out of that choice: 0.90, 0.93, 0.90); a light finger's squeeze spreads over several small box contacts whose
/// friction one pass leaves short (tests/fixtures/urdf/light_box_pads, the same scenario: 0.10
/// at 1 pass, 0.55 at 2, 0.78 at 4, and 0.00 at 4 without the mass floor). 4 passes cost about
/// 1.3x one; hands that need neither keep 1.
pub const STIFF_SOLVER_PASSES: usize = 4;
/// The solver-mass floor also grows with the grip force, kg per newton at the pads: the
/// squeeze is an impulse of `force * dt` per step on the finger, and the lighter the finger is
/// to the solver, the deeper it is driven into the object (ManiSkill's 15 g Franka fingers at
/// their URDF's 100 N hold a 5 cm cylinder only at the one height tried of four with the 4 g
/// floor, at all four with 20 g; at 20 N, 4 g holds at all four). 0.2 g/N keeps the floor at
/// 4 g for a 20 N hand, so the shipped hands (15-22 N) are unchanged.
pub const SOLVER_MASS_PER_NEWTON: f32 = 2e-4;

/// The `min_solver_mass` of a hand whose gripper.toml sets none: the default, or the loop
/// default for a hand with closed loops, raised for a strong grip by
/// [`SOLVER_MASS_PER_NEWTON`].
fn default_min_solver_mass(asset: &GripperAsset) -> f32 {
    let base = if asset.loops.is_empty() {
        DEFAULT_MIN_SOLVER_MASS
    } else {
        LOOP_MIN_SOLVER_MASS
    };
    let tcp = asset.tcp.translation;
    let strongest = (0..asset.actuators.len())
        .map(|a| asset.actuators[a].max_effort * asset.pad_force_per_effort(a, tcp))
        .fold(0.0, f32::max);
    base.max(SOLVER_MASS_PER_NEWTON * strongest)
}

/// gripper.toml as written on disk.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperToml {
    urdf: PathBuf,
    base_link: String,
    actuated: Vec<String>,
    open: Vec<f32>,
    closed: Vec<f32>,
    max_effort: Option<Vec<f32>>,
    finger_links: Option<Vec<String>>,
    friction: Option<f32>,
    solver_passes: Option<usize>,
    min_solver_mass: Option<f32>,
    infer_loops: Option<bool>,
    #[serde(default, rename = "loop")]
    loops: Vec<loops::LoopToml>,
    tcp: TcpToml,
    #[serde(default)]
    package_roots: BTreeMap<String, PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TcpToml {
    link: String,
    #[serde(default)]
    xyz: [f32; 3],
    #[serde(default)]
    rpy: [f32; 3],
}

/// How a joint moves its child body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Translation along the joint axis, metres.
    Prismatic,
    /// Rotation about the joint axis, radians (URDF revolute and continuous).
    Revolute,
}

/// What sets a joint's target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Driven by actuator `i` of [`GripperAsset::actuators`].
    Actuator(usize),
    /// Follows actuator `actuator`: q = multiplier · q_actuator + offset (mimic chains resolved).
    Mimic {
        /// The actuator at the root of the mimic chain.
        actuator: usize,
        /// Gain on the actuator's position.
        multiplier: f32,
        /// Offset, m or rad.
        offset: f32,
    },
    /// Neither actuated nor mimic: held at its zero position (clamped into its limits).
    Passive,
}

/// The joint that connects a body to its parent body.
#[derive(Clone, Debug)]
pub struct BodyJoint {
    /// The URDF joint's name.
    pub name: String,
    /// Index of the parent body.
    pub parent: usize,
    /// The joint frame in the parent body's frame; rapier joints act along/about its x axis.
    pub frame_in_parent: Pose,
    /// The joint frame in this body's frame.
    pub frame_in_child: Pose,
    /// Prismatic or revolute.
    pub kind: JointKind,
    /// Position limits, if the joint has them (continuous joints do not).
    pub limits: Option<[f32; 2]>,
    /// The URDF's limit effort, N or N·m (0 when absent).
    pub effort: f32,
    /// What drives it.
    pub drive: Drive,
}

impl BodyJoint {
    /// The child's motion relative to the joint frame at position `q`.
    pub fn motion(&self, q: f32) -> Pose {
        match self.kind {
            JointKind::Prismatic => Pose::from_translation(Vector::X * q),
            JointKind::Revolute => Pose::from_parts(Vector::ZERO, Rotation::from_rotation_x(q)),
        }
    }

    /// The joint position implied by the two bodies' world poses (the inverse of `motion`).
    pub fn position(&self, parent: &Pose, child: &Pose) -> f32 {
        let f1 = *parent * self.frame_in_parent;
        let f2 = *child * self.frame_in_child;
        let rel = f1.inverse() * f2;
        match self.kind {
            JointKind::Prismatic => rel.translation.x,
            JointKind::Revolute => {
                let r = rel.rotation;
                let sign = if r.w < 0.0 { -1.0 } else { 1.0 };
                2.0 * (sign * r.x).atan2(sign * r.w)
            }
        }
    }

    /// `q` clamped into the limits.
    pub fn clamp(&self, q: f32) -> f32 {
        match self.limits {
            Some([lo, hi]) => q.clamp(lo, hi),
            None => q,
        }
    }
}

/// Which side of the closing axis a finger body is on, seen in the TCP frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Side {
    /// Negative TCP y.
    Left,
    /// Positive TCP y.
    Right,
}

/// One rigid body of the gripper: one URDF link, or several merged by fixed joints.
#[derive(Clone, Debug)]
pub struct GripperBody {
    /// The URDF links it holds, the first being the one its frame sits at.
    pub links: Vec<String>,
    /// Collision shapes in the body frame.
    pub colliders: Vec<(Pose, SharedShape)>,
    /// Mass properties in the body frame, as the URDF gives them (unused for the kinematic
    /// base).
    pub mass_properties: MassProperties,
    /// The mass properties the solver integrates the body with: `mass_properties` raised to
    /// the hand's `min_solver_mass` (see [`solver_mass`](mass::solver_mass)). Equal to
    /// `mass_properties` for links heavier than the floor and for the base.
    pub solver_mass: MassProperties,
    /// Gravity scale that keeps the body's weight its true weight under `solver_mass`
    /// (true mass / solver mass; 1 when not raised).
    pub gravity_scale: f32,
    /// The joint to the parent body; `None` for the base (body 0).
    pub joint: Option<BodyJoint>,
    /// Holds a finger link: its contacts with objects are the grasp's contacts.
    pub is_finger: bool,
    /// For fingers: the side of the closing axis it is on at the open configuration.
    pub side: Option<Side>,
}

/// One actuated joint with its open and closed targets.
#[derive(Clone, Debug)]
pub struct Actuator {
    /// The URDF joint.
    pub joint: String,
    /// The body this joint moves.
    pub body: usize,
    /// Target when open.
    pub open: f32,
    /// Target when closed.
    pub closed: f32,
    /// Force (N) or torque (N·m) limit while closing: it sets the grip force.
    pub max_effort: f32,
}

/// A link as reported by `graspbed check`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LinkSummary {
    /// Link name.
    pub name: String,
    /// The body it was merged into.
    pub body: usize,
    /// The mass used, kg.
    pub mass: f32,
    /// Where the mass came from.
    pub mass_source: String,
    /// Number of collision elements.
    pub collisions: usize,
}

/// A gripper compiled from gripper.toml and its URDF: immutable, shared by `Arc`.
#[derive(Clone, Debug)]
pub struct GripperAsset {
    /// The folder name.
    pub name: String,
    /// gripper.toml.
    pub source: PathBuf,
    /// The URDF.
    pub urdf: PathBuf,
    /// Bodies, parents before children; body 0 is the base (kinematic, moved as the hand).
    pub bodies: Vec<GripperBody>,
    /// Actuated joints, in gripper.toml order.
    pub actuators: Vec<Actuator>,
    /// The grasp frame (TCP) in the base body's frame.
    pub tcp: Pose,
    /// Friction coefficient of every gripper collider.
    pub friction: f32,
    /// Kinematic loops closed by graspbed (four-bar fingers), see [`LoopClosure`].
    pub loops: Vec<LoopClosure>,
    /// Solver passes per substep a world needs for this gripper (rapier's
    /// `num_internal_pgs_iterations`; worlds take the maximum of theirs and this): gripper.toml's
    /// `solver_passes`, else [`STIFF_SOLVER_PASSES`] for a hand with closed loops or with links
    /// made denser for the solver, else 1.
    pub solver_passes: usize,
    /// Pad-to-pad opening, m, at closure fractions 0 (closed) ..= 1 (open), evenly spaced.
    pub opening_table: Vec<f32>,
    /// Per link: body, mass and its source.
    pub links: Vec<LinkSummary>,
    /// Things that load but deserve the user's attention.
    pub warnings: Vec<String>,
}

impl GripperAsset {
    /// Loads a gripper folder (holding gripper.toml) or a gripper.toml file.
    pub fn load(path: &Path) -> Result<GripperAsset, AssetError> {
        let toml_path = if path.is_dir() {
            path.join("gripper.toml")
        } else {
            path.to_path_buf()
        };
        if !toml_path.is_file() {
            return Err(AssetError::io(
                &toml_path,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no gripper.toml here: a gripper folder needs gripper.toml naming its URDF, base link and actuated joints",
                ),
            ));
        }
        let spec: GripperToml = read_toml(&toml_path)?;
        let dir = toml_path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let name = dir
            .canonicalize()
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "gripper".into());
        let urdf_path = dir.join(&spec.urdf);
        let doc = UrdfDocument::read(&urdf_path)?;
        let package_roots = spec
            .package_roots
            .iter()
            .map(|(k, v)| (k.clone(), dir.join(v)))
            .collect();
        Compiler {
            toml: &toml_path,
            spec: &spec,
            doc: &doc,
            package_roots,
        }
        .compile(name)
    }

    /// Number of actuators.
    pub fn actuator_count(&self) -> usize {
        self.actuators.len()
    }

    /// Actuator targets at closure fraction `t` (0 = closed, 1 = open), linear between the two.
    pub fn targets_at(&self, t: f32) -> Vec<f32> {
        self.actuators
            .iter()
            .map(|a| a.closed + (a.open - a.closed) * t.clamp(0.0, 1.0))
            .collect()
    }

    /// Every joint's position (per body; 0 for the base) when the actuators are at `q`.
    pub fn joint_positions(&self, actuators: &[f32]) -> Vec<f32> {
        self.bodies
            .iter()
            .map(|b| match &b.joint {
                None => 0.0,
                Some(j) => j.clamp(match j.drive {
                    Drive::Actuator(i) => actuators[i],
                    Drive::Mimic {
                        actuator,
                        multiplier,
                        offset,
                    } => multiplier * actuators[actuator] + offset,
                    Drive::Passive => 0.0,
                }),
            })
            .collect()
    }

    /// Forward kinematics: every body's pose in the base frame for per-body joint positions `q`.
    pub fn body_poses(&self, q: &[f32]) -> Vec<Pose> {
        let mut poses: Vec<Pose> = Vec::with_capacity(self.bodies.len());
        for (b, body) in self.bodies.iter().enumerate() {
            let pose = match &body.joint {
                None => Pose::IDENTITY,
                Some(j) => {
                    poses[j.parent]
                        * j.frame_in_parent
                        * j.motion(q[b])
                        * j.frame_in_child.inverse()
                }
            };
            poses.push(pose);
        }
        poses
    }

    /// Newtons at the pads per unit of actuator `a`'s effort, with the hand open and its grasp
    /// frame at `tcp_point` (base frame): 1 for a slider; for a revolute joint the inverse of
    /// its lever arm, the distance from its axis to the TCP (at least 1 cm).
    pub fn pad_force_per_effort(&self, a: usize, tcp_point: Vector) -> f32 {
        let body = self.actuators[a].body;
        match &self.bodies[body].joint {
            Some(j) if j.kind == JointKind::Revolute => {
                let poses = self.body_poses(&self.joint_positions(&self.targets_at(1.0)));
                let frame = poses[j.parent] * j.frame_in_parent;
                let axis = frame.rotation * Vector::X;
                let r = tcp_point - frame.translation;
                1.0 / (r - axis * r.dot(axis)).length().max(0.01)
            }
            _ => 1.0,
        }
    }

    /// The finger bodies on each side of the closing axis: `[left, right]` (TCP y < 0, > 0).
    pub fn finger_sides(&self) -> [Vec<usize>; 2] {
        [Side::Left, Side::Right].map(|side| {
            (0..self.bodies.len())
                .filter(|&b| self.bodies[b].side == Some(side))
                .collect()
        })
    }

    /// The finger pads at the open configuration, in the TCP frame: what `graspbed check`
    /// prints so that a user can see where the grasp frame sits on the fingers. `None` when
    /// the rays that find the pads meet no finger.
    pub fn finger_pads(&self) -> Option<measure::Pads> {
        let poses = self.body_poses(&self.joint_positions(&self.targets_at(1.0)));
        let sides = self.finger_sides();
        measure::Fingers::at(&self.bodies, &poses, [&sides[0], &sides[1]]).pads(&self.tcp)
    }

    /// Largest pad-to-pad opening, m.
    pub fn max_opening(&self) -> f32 {
        self.opening_table.iter().copied().fold(0.0, f32::max)
    }

    /// The closure fraction whose opening is `width` (clamped to the achievable range),
    /// by interpolation in the opening table.
    pub fn fraction_for_width(&self, width: f32) -> f32 {
        let n = self.opening_table.len();
        if n < 2 {
            return 1.0;
        }
        for k in 1..n {
            let (w0, w1) = (self.opening_table[k - 1], self.opening_table[k]);
            if (w0..=w1).contains(&width) && w1 > w0 {
                let t0 = (k - 1) as f32 / (n - 1) as f32;
                return t0 + (width - w0) / (w1 - w0) / (n - 1) as f32;
            }
        }
        if width <= self.opening_table[0] {
            0.0
        } else {
            1.0
        }
    }
}

/// The state of one compilation, so helpers can name the file and element in errors.
struct Compiler<'a> {
    toml: &'a Path,
    spec: &'a GripperToml,
    doc: &'a UrdfDocument,
    package_roots: BTreeMap<String, PathBuf>,
}

impl<'a> Compiler<'a> {
    fn toml_error(&self, field: &str, message: impl Into<String>) -> AssetError {
        AssetError::invalid(self.toml, format!("field '{field}'"), message)
    }

    fn urdf_error(&self, kind: &str, name: &str, message: impl Into<String>) -> AssetError {
        AssetError::invalid(&self.doc.path, self.doc.element(kind, name), message)
    }

    /// Compiles the gripper in five stages, each in its own module and each handing plain
    /// data to the next (the first error in that order is the one reported), then applies the
    /// solver-mass floor, whose default depends on the TCP and the loops.
    fn compile(&self, name: String) -> Result<GripperAsset, AssetError> {
        let (asset, link_body) = self.bodies(name)?;
        let mut asset = tcp::place(self, &link_body, asset)?;
        let spec = loops::LoopSpec {
            infer: self.spec.infer_loops.unwrap_or(true),
            declared: &self.spec.loops,
        };
        asset.loops = loops::close(self, spec, &link_body, &asset)?;
        let floor = self
            .spec
            .min_solver_mass
            .unwrap_or_else(|| default_min_solver_mass(&asset));
        for body in asset.bodies.iter_mut().filter(|b| b.joint.is_some()) {
            (body.solver_mass, body.gravity_scale) = mass::solver_mass(body, floor);
        }
        let made_denser = asset.bodies.iter().any(|b| b.gravity_scale < 1.0);
        if self.spec.solver_passes.is_none() && (made_denser || !asset.loops.is_empty()) {
            asset.solver_passes = STIFF_SOLVER_PASSES;
        }
        Ok(asset)
    }

    /// The first four stages: the asset with everything but the TCP, the finger sides and
    /// the opening table, and where each link went (its body and its pose in it). `init`
    /// measures these bodies to propose the rest.
    #[allow(clippy::type_complexity)]
    fn bodies(
        &self,
        name: String,
    ) -> Result<(GripperAsset, HashMap<&'a str, (usize, Pose)>), AssetError> {
        let spec = self.spec;
        let tree = tree::walk(self)?;
        let drives = actuators::drives(self, &tree)?;
        let bodies::Merged { bodies, placement } = bodies::merge(self, &tree, &drives)?;
        let mass::Filled {
            bodies,
            links,
            warnings,
        } = mass::colliders_and_mass(self, &tree, &placement, bodies)?;
        let actuators = actuators::actuators(self, &bodies)?;

        if spec.solver_passes.is_some_and(|p| !(1..=256).contains(&p)) {
            return Err(self.toml_error("solver_passes", "must be between 1 and 256"));
        }
        let friction = spec.friction.unwrap_or(1.0);
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(self.toml_error("friction", "must be >= 0"));
        }
        let asset = GripperAsset {
            name,
            source: self.toml.to_path_buf(),
            urdf: self.doc.path.clone(),
            bodies,
            actuators,
            tcp: Pose::IDENTITY,
            loops: Vec::new(),
            friction,
            solver_passes: spec.solver_passes.unwrap_or(1),
            opening_table: Vec::new(),
            links,
            // What the URDF reader left out comes first: it happened first.
            warnings: self.doc.warnings.iter().cloned().chain(warnings).collect(),
        };
        Ok((asset, placement.link_body))
    }
}

/// A URDF `<origin>` as a pose.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        Vector::new(p.xyz[0] as f32, p.xyz[1] as f32, p.xyz[2] as f32),
        rotation_from_rpy([p.rpy[0] as f32, p.rpy[1] as f32, p.rpy[2] as f32]),
    )
}
