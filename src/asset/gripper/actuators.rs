//! Stage 2 of compiling a gripper, and its epilogue: which joint each actuator of
//! gripper.toml drives, what drives every other joint (mimic chains resolved), and, once the
//! bodies exist, the actuators themselves.

use std::collections::HashMap;

use super::tree::Tree;
use super::{Actuator, Compiler, Drive, GripperBody};
use crate::asset::error::AssetError;

/// The actuated joints, checked against the tree: what [`Drives::resolve`] needs.
pub(super) struct Drives<'a> {
    /// The index in gripper.toml's `actuated` of each actuated joint, by name.
    actuator_of_joint: HashMap<&'a str, usize>,
}

/// Checks gripper.toml's `actuated`, `open`, `closed` and `max_effort` against each other and
/// the tree, and every `<mimic>` for a leader that exists.
pub(super) fn drives<'a>(c: &Compiler<'a>, tree: &Tree<'a>) -> Result<Drives<'a>, AssetError> {
    let robot = &c.doc.robot;
    let spec = c.spec;
    if spec.actuated.is_empty() {
        return Err(c.toml_error(
            "actuated",
            "name at least one joint that opens and closes the gripper",
        ));
    }
    for (field, len) in [("open", spec.open.len()), ("closed", spec.closed.len())] {
        if len != spec.actuated.len() {
            return Err(c.toml_error(
                field,
                format!("{len} values for {} actuated joints", spec.actuated.len()),
            ));
        }
    }
    if let Some(e) = &spec.max_effort
        && e.len() != spec.actuated.len()
    {
        return Err(c.toml_error(
            "max_effort",
            format!(
                "{} values for {} actuated joints",
                e.len(),
                spec.actuated.len()
            ),
        ));
    }
    let in_tree: HashMap<&str, usize> = tree
        .order
        .iter()
        .filter_map(|(_, j)| *j)
        .map(|ji| (robot.joints[ji].name.as_str(), ji))
        .collect();
    let mut actuator_of_joint: HashMap<&str, usize> = HashMap::new();
    for (i, a) in spec.actuated.iter().enumerate() {
        let Some(&ji) = in_tree.get(a.as_str()) else {
            let where_ = if tree.joint_index.contains_key(a.as_str()) {
                "is not below base_link"
            } else {
                "is not in the URDF"
            };
            return Err(c.toml_error("actuated", format!("joint `{a}` {where_}")));
        };
        let j = &robot.joints[ji];
        if !matches!(
            j.joint_type,
            urdf_rs::JointType::Prismatic
                | urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
        ) {
            return Err(c.toml_error("actuated", format!("joint `{a}` is {:?}; only prismatic, revolute and continuous joints can be actuated", j.joint_type)));
        }
        if j.mimic.is_some() {
            return Err(c.toml_error(
                "actuated",
                format!("joint `{a}` is a <mimic> follower; actuate its leader instead"),
            ));
        }
        if !spec.open[i].is_finite() || !spec.closed[i].is_finite() {
            return Err(c.toml_error("open/closed", "targets must be finite"));
        }
        actuator_of_joint.insert(a.as_str(), i);
    }
    for j in &robot.joints {
        if let Some(m) = &j.mimic
            && !tree.joint_index.contains_key(m.joint.as_str())
        {
            return Err(c.urdf_error(
                "joint",
                &j.name,
                format!("<mimic joint=\"{}\">: no joint of that name", m.joint),
            ));
        }
    }
    Ok(Drives { actuator_of_joint })
}

impl Drives<'_> {
    /// What drives URDF joint `ji`, for the body merging to call on each moving joint as it
    /// meets it (so that the first error in tree order is the one reported). Fails when `ji`
    /// mimics a joint that is neither actuated nor a mimic of one, or its chain is a cycle.
    pub(super) fn resolve(
        &self,
        c: &Compiler,
        tree: &Tree,
        ji: usize,
    ) -> Result<Drive, AssetError> {
        let robot = &c.doc.robot;
        let (mut mult, mut off) = (1.0f64, 0.0f64);
        let mut current = ji;
        for _ in 0..=robot.joints.len() {
            let j = &robot.joints[current];
            if let Some(&a) = self.actuator_of_joint.get(j.name.as_str()) {
                return Ok(if current == ji {
                    Drive::Actuator(a)
                } else {
                    Drive::Mimic {
                        actuator: a,
                        multiplier: mult as f32,
                        offset: off as f32,
                    }
                });
            }
            match &j.mimic {
                None => {
                    return if current == ji {
                        Ok(Drive::Passive)
                    } else {
                        Err(c.urdf_error("joint", &robot.joints[ji].name, format!("mimics `{}`, which is neither actuated (gripper.toml `actuated`) nor a mimic of an actuated joint", j.name)))
                    };
                }
                Some(m) => {
                    // q_current = m·q_leader + o, composed down the chain.
                    let (m1, o1) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
                    off += mult * o1;
                    mult *= m1;
                    current = tree.joint_index[m.joint.as_str()];
                }
            }
        }
        Err(c.urdf_error(
            "joint",
            &robot.joints[ji].name,
            "its <mimic> chain is a cycle",
        ))
    }
}

/// The actuators, in gripper.toml order, each with the body its joint moves and its effort
/// limit (gripper.toml's `max_effort`, else the URDF's). Fails on an effort that is not
/// positive.
pub(super) fn actuators(c: &Compiler, bodies: &[GripperBody]) -> Result<Vec<Actuator>, AssetError> {
    let spec = c.spec;
    let actuators: Vec<Actuator> = spec
        .actuated
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let body = bodies
                .iter()
                .position(|b| b.joint.as_ref().is_some_and(|j| &j.name == a))
                .unwrap_or(0);
            let urdf_effort = bodies[body].joint.as_ref().map_or(0.0, |j| j.effort);
            let max_effort = spec.max_effort.as_ref().map_or(urdf_effort, |e| e[i]);
            Actuator {
                joint: a.clone(),
                body,
                open: spec.open[i],
                closed: spec.closed[i],
                max_effort,
            }
        })
        .collect();
    for a in &actuators {
        if !(a.max_effort.is_finite() && a.max_effort > 0.0) {
            return Err(c.toml_error(
                "max_effort",
                format!(
                    "joint `{}` needs a positive effort (its URDF <limit effort> is {})",
                    a.joint, a.max_effort
                ),
            ));
        }
    }
    Ok(actuators)
}
