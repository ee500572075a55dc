//! Stage 1 of compiling a gripper: the URDF tree below `base_link`.

use std::collections::{HashMap, HashSet, VecDeque};

use super::Compiler;
use crate::asset::error::AssetError;

/// The links and joints below `base_link`, which every later stage walks.
pub(super) struct Tree<'a> {
    /// Every URDF link's index by name, in the tree or not.
    pub(super) link_index: HashMap<&'a str, usize>,
    /// Every URDF joint's index by name, in the tree or not.
    pub(super) joint_index: HashMap<&'a str, usize>,
    /// The links below `base_link` (itself first) with the index of the joint from their
    /// parent, breadth first so that parents come before children.
    pub(super) order: Vec<(&'a str, Option<usize>)>,
}

/// Indexes the URDF's links and joints and walks the tree from `base_link`. Fails when
/// `base_link` or a joint's link does not exist, or a link has two parents.
pub(super) fn walk<'a>(c: &Compiler<'a>) -> Result<Tree<'a>, AssetError> {
    let robot = &c.doc.robot;
    let spec = c.spec;
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let joint_index: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    if !link_index.contains_key(spec.base_link.as_str()) {
        return Err(c.toml_error(
            "base_link",
            format!(
                "link `{}` is not in {}",
                spec.base_link,
                c.doc.path.display()
            ),
        ));
    }
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !link_index.contains_key(link.as_str()) {
                return Err(c.urdf_error(
                    "joint",
                    &j.name,
                    format!("names link `{link}`, which does not exist"),
                ));
            }
        }
    }

    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (i, j) in robot.joints.iter().enumerate() {
        children.entry(j.parent.link.as_str()).or_default().push(i);
    }
    let mut order: Vec<(&str, Option<usize>)> = vec![(spec.base_link.as_str(), None)];
    let mut queue = VecDeque::from([spec.base_link.as_str()]);
    let mut seen = HashSet::from([spec.base_link.as_str()]);
    while let Some(link) = queue.pop_front() {
        for &ji in children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
            let child = robot.joints[ji].child.link.as_str();
            if !seen.insert(child) {
                return Err(c.urdf_error(
                    "joint",
                    &robot.joints[ji].name,
                    format!("link `{child}` has two parents: a URDF must be a tree"),
                ));
            }
            order.push((child, Some(ji)));
            queue.push_back(child);
        }
    }
    Ok(Tree {
        link_index,
        joint_index,
        order,
    })
}
