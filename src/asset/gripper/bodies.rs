//! Stage 3 of compiling a gripper: the rigid bodies. Links joined by fixed joints are merged
//! into one body; every moving joint starts a new body, jointed to its parent's.

use std::collections::HashMap;

use parry3d::mass_properties::MassProperties;
use rapier3d::math::{Pose, Vector};

use super::actuators::Drives;
use super::tree::Tree;
use super::{BodyJoint, Compiler, GripperBody, JointKind, MIN_LINK_MASS, urdf_pose};
use crate::asset::error::AssetError;
use crate::asset::pose::rotation_x_to;

/// The bodies, with their joints and links but no colliders or mass yet, and where each
/// link went.
pub(super) struct Merged<'a> {
    /// Body 0 is the base; parents come before children.
    pub(super) bodies: Vec<GripperBody>,
    pub(super) placement: Placement<'a>,
}

/// Where each link of the tree went, for the stages after merging.
pub(super) struct Placement<'a> {
    /// The URDF link indices of each body, in tree order.
    pub(super) body_links: Vec<Vec<usize>>,
    /// Each link's pose in its body's frame, by URDF link index.
    pub(super) link_pose_in_body: HashMap<usize, Pose>,
    /// Each link's body and its pose in that body's frame, by name.
    pub(super) link_body: HashMap<&'a str, (usize, Pose)>,
}

/// Walks the tree in order, merging links over fixed joints and making a body with a
/// [`BodyJoint`] for every prismatic, revolute or continuous joint. Fails on a zero axis,
/// inverted limits, an unsupported joint type, or a drive [`Drives::resolve`] rejects.
pub(super) fn merge<'a>(
    c: &Compiler<'a>,
    tree: &Tree<'a>,
    drives: &Drives,
) -> Result<Merged<'a>, AssetError> {
    let robot = &c.doc.robot;
    let mut link_body: HashMap<&str, (usize, Pose)> = HashMap::new();
    let mut bodies: Vec<GripperBody> = Vec::new();
    let mut body_links: Vec<Vec<usize>> = Vec::new();
    let mut link_pose_in_body: HashMap<usize, Pose> = HashMap::new();
    for &(link, joint) in &tree.order {
        let li = tree.link_index[link];
        let (body, pose) = match joint {
            None => {
                bodies.push(empty_body(link, None));
                body_links.push(Vec::new());
                (0, Pose::IDENTITY)
            }
            Some(ji) => {
                let j = &robot.joints[ji];
                let (parent_body, parent_pose) = link_body[j.parent.link.as_str()];
                let origin = urdf_pose(&j.origin);
                match &j.joint_type {
                    urdf_rs::JointType::Fixed => (parent_body, parent_pose * origin),
                    urdf_rs::JointType::Prismatic
                    | urdf_rs::JointType::Revolute
                    | urdf_rs::JointType::Continuous => {
                        let axis = Vector::new(
                            j.axis.xyz[0] as f32,
                            j.axis.xyz[1] as f32,
                            j.axis.xyz[2] as f32,
                        );
                        if axis.length() < 1e-9 {
                            return Err(c.urdf_error(
                                "joint",
                                &j.name,
                                "<axis> is the zero vector",
                            ));
                        }
                        let axis_frame = Pose::from_parts(Vector::ZERO, rotation_x_to(axis));
                        let kind = if j.joint_type == urdf_rs::JointType::Prismatic {
                            JointKind::Prismatic
                        } else {
                            JointKind::Revolute
                        };
                        let limits = (j.joint_type != urdf_rs::JointType::Continuous)
                            .then_some([j.limit.lower as f32, j.limit.upper as f32]);
                        if let Some([lo, hi]) = limits
                            && lo > hi
                        {
                            return Err(c.urdf_error(
                                "joint",
                                &j.name,
                                format!("<limit> lower {lo} > upper {hi}"),
                            ));
                        }
                        let drive = drives.resolve(c, tree, ji)?;
                        let joint = BodyJoint {
                            name: j.name.clone(),
                            parent: parent_body,
                            frame_in_parent: parent_pose * origin * axis_frame,
                            frame_in_child: axis_frame,
                            kind,
                            limits,
                            effort: j.limit.effort.max(0.0) as f32,
                            drive,
                        };
                        bodies.push(empty_body(link, Some(joint)));
                        body_links.push(Vec::new());
                        (bodies.len() - 1, Pose::IDENTITY)
                    }
                    other => {
                        return Err(c.urdf_error("joint", &j.name, format!("{other:?} joints inside the hand are not supported (only fixed, prismatic, revolute, continuous)")));
                    }
                }
            }
        };
        body_links[body].push(li);
        link_pose_in_body.insert(li, pose);
        link_body.insert(link, (body, pose));
        if bodies[body].links[0] != link {
            bodies[body].links.push(link.to_string());
        }
    }
    Ok(Merged {
        bodies,
        placement: Placement {
            body_links,
            link_pose_in_body,
            link_body,
        },
    })
}

/// A body holding `link` alone, with no colliders and a placeholder mass until stage 4.
fn empty_body(link: &str, joint: Option<BodyJoint>) -> GripperBody {
    GripperBody {
        links: vec![link.to_string()],
        colliders: Vec::new(),
        mass_properties: MassProperties::new(
            Vector::ZERO,
            MIN_LINK_MASS,
            Vector::splat(MIN_LINK_MASS * 1e-4),
        ),
        solver_mass: MassProperties::default(),
        gravity_scale: 1.0,
        joint,
        is_finger: false,
        side: None,
    }
}
