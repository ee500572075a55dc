//! `graspbed gripper init`: a gripper.toml proposed from a URDF alone.
//!
//! Use it on a hand (or an arm with its hand) that has no sidecar yet: it reads the tree for
//! the hand's base and its finger chains, compiles those with the real loader, measures the
//! fingers (`measure`) to tell open from closed and to place the TCP, and finally loads the
//! proposal itself, so a proposal that is returned always loads. Each value carries the reason
//! it was chosen, written as comments by [`GripperProposal::to_toml`].

use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rapier3d::math::{Matrix, Pose, Rotation, Vector};
use urdf_rs::JointType;

use super::measure::{Fingers, Pads};
use super::{Compiler, Drive, GripperAsset, GripperToml, JointKind, TcpToml};
use crate::asset::error::AssetError;
use crate::asset::pose::rpy_from_rotation;
use crate::asset::urdf::UrdfDocument;

/// The grip force assumed when the URDF gives an actuated joint no `<limit effort>` (or 0):
/// 20 N, the shipped parallel hands' force, enough for a 5 cm object of a few hundred grams
/// at friction 1. A revolute joint gets this force times its lever arm (the distance from its
/// axis to the TCP).
pub const DEFAULT_GRIP_FORCE: f32 = 20.0;
/// A URDF effort implying more force than this at the pads (N) is taken for a placeholder and
/// replaced by [`DEFAULT_GRIP_FORCE`]: parallel grippers squeeze with 20-235 N (Franka Hand
/// 70 N continuous, Robotiq 2F-85 up to 235 N), while description packages often write 1000
/// or more to mean "unlimited" (the Robotiq 2F-85 URDF of airo-models: 1000 N·m), which
/// would crush and throw any object.
pub const MAX_PLAUSIBLE_GRIP_FORCE: f32 = 300.0;

/// A gripper.toml proposed from a URDF, with the reasons for each value.
#[derive(Clone, Debug)]
pub struct GripperProposal {
    /// The URDF it was made from.
    pub urdf: PathBuf,
    /// The hand's base link: where the finger chains branch, below any arm joint.
    pub base_link: String,
    /// The actuated joints: the finger chains' moving joints that mimic no other.
    pub actuated: Vec<String>,
    /// Their targets when open (the end of each `<limit>` where the pads are farther apart).
    pub open: Vec<f32>,
    /// ... and when closed.
    pub closed: Vec<f32>,
    /// Force (N) or torque (N·m) limits: the URDF's efforts, or [`DEFAULT_GRIP_FORCE`].
    pub max_effort: Vec<f32>,
    /// The distal link of each finger chain.
    pub finger_links: Vec<String>,
    /// The TCP in the base link's frame: position, m ...
    pub tcp_xyz: [f32; 3],
    /// ... and fixed-axis roll, pitch, yaw, rad (z = approach, y = closing axis).
    pub tcp_rpy: [f32; 3],
    /// The pad-to-pad opening when closed and when open, m, as the loader computes it.
    pub opening_m: [f32; 2],
    /// The pads at the open position, in the proposed TCP frame.
    pub pads: Pads,
    /// Why each value is what it is, by field (`base_link`, `actuated`, `open`, ...).
    pub notes: BTreeMap<&'static str, Vec<String>>,
    /// What deserves the user's attention (the loader's warnings included).
    pub warnings: Vec<String>,
}

impl GripperProposal {
    /// Proposes a gripper.toml for the URDF at `urdf`. Fails, naming the file and the
    /// element, on a URDF that does not parse, has no moving joint, has no two finger chains,
    /// or whose fingers the loader or the measurement cannot make sense of.
    pub fn propose(urdf: &Path) -> Result<GripperProposal, AssetError> {
        let doc = UrdfDocument::read(urdf)?;
        let mut notes: BTreeMap<&'static str, Vec<String>> = BTreeMap::new();
        let mut warnings = Vec::new();
        let hand = find_hand(&doc)?;
        notes.entry("base_link").or_default().push(if hand.above.is_empty() {
            format!("the finger chains branch at `{}`, the root of the URDF", robot_link(&doc, hand.base))
        } else {
            format!(
                "the finger chains branch at `{}`; the {} moving joint(s) above it ({}) belong to an arm or a mount, not to the hand",
                robot_link(&doc, hand.base),
                hand.above.len(),
                hand.above.join(", ")
            )
        });
        let robot = &doc.robot;
        // Each candidate driver's limits (none for a continuous joint); whether they can give
        // open and closed is asked only of the joints that turn out to move a finger.
        let limits: Vec<Option<[f32; 2]>> = hand
            .actuated
            .iter()
            .map(|&ji| {
                let j = &robot.joints[ji];
                (j.joint_type != JointType::Continuous)
                    .then_some([j.limit.lower as f32, j.limit.upper as f32])
            })
            .collect();
        let names: Vec<String> = hand
            .actuated
            .iter()
            .map(|&ji| robot.joints[ji].name.clone())
            .collect();
        let followers: Vec<String> = hand
            .followers
            .iter()
            .map(|&ji| {
                let j = &robot.joints[ji];
                let leader = j.mimic.as_ref().map_or("", |m| m.joint.as_str());
                format!("{} (of {leader})", j.name)
            })
            .collect();
        notes.entry("actuated").or_default().push(format!(
            "the moving joints of the finger chains that mimic no other joint; {}",
            if followers.is_empty() {
                "none mimics another: each finger is driven on its own".to_string()
            } else {
                format!("<mimic> followers: {}", followers.join(", "))
            }
        ));
        // The loader's bodies for a provisional sidecar (every candidate driver actuated,
        // open = upper limits); the values
        // that matter are measured on them below.
        let base_link = robot.links[hand.base].name.clone();
        let provisional = GripperToml {
            urdf: PathBuf::from(urdf.file_name().unwrap_or_default()),
            base_link: base_link.clone(),
            actuated: names.clone(),
            open: limits.iter().map(|l| l.map_or(0.0, |l| l[1])).collect(),
            closed: limits.iter().map(|l| l.map_or(0.0, |l| l[0])).collect(),
            max_effort: Some(vec![1.0; names.len()]),
            finger_links: None,
            friction: None,
            solver_passes: None,
            min_solver_mass: None,
            infer_loops: None,
            loops: Vec::new(),
            tcp: TcpToml {
                link: base_link.clone(),
                xyz: [0.0; 3],
                rpy: [0.0; 3],
            },
            package_roots: BTreeMap::new(),
        };
        let compiler = Compiler {
            toml: &doc.path,
            spec: &provisional,
            doc: &doc,
            package_roots: BTreeMap::new(),
        };
        let (mut asset, _) = compiler.bodies(String::new())?;
        let invalid =
            |element: String, message: String| AssetError::invalid(&doc.path, element, message);

        // Finger chains: the leaf bodies that carry collision geometry, split into the two
        // sides of the hand; on each side the most distal ones (a linkage's dangling bar is
        // a leaf too, but fewer joints from the base).
        let mid = asset.body_poses(&asset.joint_positions(&asset.targets_at(0.5)));
        let sides = split_sides(&asset, &mid).ok_or_else(|| {
            invalid(
                format!("link '{base_link}'"),
                "no two finger chains: below this link fewer than two moving links carry <collision> geometry on opposite sides, so there is nothing that closes on an object".into(),
            )
        })?;
        let finger_bodies: Vec<usize> = {
            let mut all: Vec<usize> = sides.iter().flatten().copied().collect();
            all.sort_unstable();
            all
        };
        let finger_links: Vec<String> = finger_bodies
            .iter()
            .map(|&b| asset.bodies[b].links[0].clone())
            .collect();
        let other_leaves: Vec<String> = leaves(&asset)
            .filter(|b| !finger_bodies.contains(b))
            .map(|b| format!("`{}`", asset.bodies[b].links[0]))
            .collect();
        notes.entry("finger_links").or_default().push(format!(
            "the distal link of each finger chain (the leaves with <collision> geometry farthest from the base in joints){}",
            if other_leaves.is_empty() {
                String::new()
            } else {
                format!("; left out, closer to the base: {}", other_leaves.join(", "))
            }
        ));
        let fingers_at = |asset: &GripperAsset, actuators: &[f32]| -> f32 {
            let poses = asset.body_poses(&asset.joint_positions(actuators));
            Fingers::at(&asset.bodies, &poses, [&sides[0], &sides[1]]).gap()
        };

        // The drivers: the candidates that move a finger, themselves or through a mimic on
        // its chain. The others (a motor screw, a virtual slider without geometry) are left
        // to the loader, which holds them at 0.
        let mut moves_finger = vec![false; names.len()];
        for &f in &finger_bodies {
            let mut b = f;
            while let Some(j) = &asset.bodies[b].joint {
                if let Drive::Actuator(i) | Drive::Mimic { actuator: i, .. } = j.drive {
                    moves_finger[i] = true;
                }
                b = j.parent;
            }
        }
        let drivers: Vec<usize> = (0..names.len()).filter(|&i| moves_finger[i]).collect();
        if drivers.is_empty() {
            return Err(invalid(
                format!("link '{base_link}'"),
                "no joint below this link moves the finger links".into(),
            ));
        }
        let held: Vec<f32> = limits
            .iter()
            .map(|l| l.map_or(0.0, |[lo, hi]| 0.0f32.clamp(lo, hi.max(lo))))
            .collect();
        for i in (0..names.len()).filter(|i| !moves_finger[*i]) {
            warnings.push(format!(
                "joint `{}` moves no finger link: it is left out of `actuated` (the loader holds it at {})",
                names[i], held[i]
            ));
            asset.actuators[i].open = held[i];
            asset.actuators[i].closed = held[i];
        }
        let mut driver_limits = Vec::new();
        for &i in &drivers {
            let element = doc.element("joint", &names[i]);
            let Some([lo, hi]) = limits[i] else {
                return Err(invalid(
                    element,
                    "a continuous joint has no limits to take `open` and `closed` from: write them into gripper.toml by hand (docs/gripper.md)".into(),
                ));
            };
            if hi <= lo {
                return Err(invalid(
                    element,
                    format!(
                        "<limit> lower {lo} .. upper {hi} is not a range: `open` and `closed` cannot be taken from it"
                    ),
                ));
            }
            driver_limits.push((i, lo, hi));
        }
        if drivers.len() > 2 {
            warnings.push(format!(
                "{} joints of the finger chains mimic no other ({}); all are actuated: if some are passive bars of a linkage, give them a <mimic> or list only the driver in `actuated`",
                drivers.len(),
                drivers.iter().map(|&i| names[i].as_str()).collect::<Vec<_>>().join(", ")
            ));
        }

        // Open and closed: the end of each limit where the pads are farther apart, the other
        // drivers held mid-range.
        let mut open = Vec::new();
        let mut closed = Vec::new();
        let mut middle = held.clone();
        for &(i, lo, hi) in &driver_limits {
            middle[i] = (lo + hi) / 2.0;
        }
        for &(i, lo, hi) in &driver_limits {
            let at = |q: f32| {
                let mut targets = middle.clone();
                targets[i] = q;
                fingers_at(&asset, &targets)
            };
            let (gap_lo, gap_hi) = (at(lo), at(hi));
            let name = &names[i];
            if (gap_hi - gap_lo).abs() < 1e-4 {
                return Err(invalid(
                    doc.element("joint", name),
                    format!(
                        "moving it over its <limit> [{lo}, {hi}] leaves the gap between the fingers at {gap_lo:.4} m: it does not open or close the hand"
                    ),
                ));
            }
            let (o, c) = if gap_hi > gap_lo { (hi, lo) } else { (lo, hi) };
            notes.entry("open").or_default().push(format!(
                "{name}: <limit> [{lo}, {hi}]; pad gap {:.4} m at {hi}, {:.4} m at {lo}: open = {o}",
                gap_hi, gap_lo
            ));
            open.push(o);
            closed.push(c);
            asset.actuators[i].open = o;
            asset.actuators[i].closed = c;
        }

        // The TCP. The closing axis: first the line joining the two sides' centres at the
        // open position, then the pad faces' normal seen from between them; the approach
        // points from where the finger chains leave the base towards the fingers.
        let open_poses = asset.body_poses(&asset.joint_positions(&asset.targets_at(1.0)));
        let open_fingers = Fingers::at(&asset.bodies, &open_poses, [&sides[0], &sides[1]]);
        let touching = || {
            invalid(
                format!("link '{base_link}'"),
                "the fingers touch even at the open position: no closing axis to measure".into(),
            )
        };
        if open_fingers.gap() <= 1e-4 {
            return Err(touching());
        }
        let [c0, c1] = open_fingers.centres().ok_or_else(touching)?;
        if (c1 - c0).length() < 1e-6 {
            return Err(touching());
        }
        let between = (c0 + c1) / 2.0;
        let guess = (c1 - c0).normalize();
        let mut y = snap(open_fingers.closing_axis(between, guess).unwrap_or(guess));
        // Of the two directions of the axis, the one whose largest component is positive
        // (so that a hand built along its base frame's y gets rpy 0).
        let flip = y
            .to_array()
            .into_iter()
            .fold(0.0f32, |a, v| if v.abs() > a.abs() { v } else { a })
            < 0.0;
        let (lower, upper) = if flip {
            y = -y;
            (1, 0)
        } else {
            (0, 1)
        };
        let ordered = [&sides[lower][..], &sides[upper][..]];
        let roots: Vec<Vector> = chain_roots(&asset, &finger_bodies)
            .into_iter()
            .map(|b| open_poses[b].translation)
            .collect();
        let anchor = roots.iter().copied().fold(Vector::ZERO, |a, b| a + b) / roots.len() as f32;
        let towards = between - anchor;
        let along = towards - y * towards.dot(y);
        if along.length() < 1e-3 {
            return Err(invalid(
                format!("link '{base_link}'"),
                "the pads sit level with the joints their chains leave the base at: the approach direction cannot be told".into(),
            ));
        }
        let z = snap(along.normalize());
        let rotation = Rotation::from_mat3(&Matrix::from_cols(y.cross(z), y, z)).normalize();
        let frame = Pose::from_parts(between, rotation);
        let fingers = Fingers::at(&asset.bodies, &open_poses, ordered);
        let pads = fingers.pads(&frame).ok_or_else(|| {
            invalid(
                format!("link '{base_link}'"),
                "no finger geometry faces the other side along the closing axis".into(),
            )
        })?;
        let tcp_xyz = (frame * pads.centre()).to_array().map(clean);
        let tcp_rpy = rpy_from_rotation(rotation).map(clean);
        notes.entry("tcp").or_default().push(format!(
            "midway between the pad faces at the open position ({:.4} m apart), at the pads' centre along the approach (pads {:.1} mm long, {:.1} mm wide); z = approach (from the base towards the fingertips), y = closing axis",
            pads.gap(),
            pads.length() * 1e3,
            pads.width() * 1e3
        ));

        // Efforts: the URDF's, else a documented default.
        let tcp_point = Vector::from(tcp_xyz);
        let mut max_effort = Vec::new();
        for &a_index in &drivers {
            let a = &asset.actuators[a_index];
            let joint = asset.bodies[a.body].joint.as_ref();
            let effort = joint.map_or(0.0, |j| j.effort);
            // The effort per newton at the pads: 1 for a slider, the lever arm from the axis
            // to the TCP for a revolute joint.
            let lever = 1.0 / asset.pad_force_per_effort(a_index, tcp_point);
            let at_lever = if joint.is_some_and(|j| j.kind == JointKind::Revolute) {
                " at its lever arm to the TCP"
            } else {
                ""
            };
            let default = DEFAULT_GRIP_FORCE * lever;
            let why = if effort <= 0.0 {
                "has no positive <limit effort>".to_string()
            } else if effort / lever > MAX_PLAUSIBLE_GRIP_FORCE {
                format!(
                    "has <limit effort=\"{}\">, {:.0} N at the pads, more than any parallel gripper squeezes (a placeholder?)",
                    fmt_num(effort),
                    effort / lever
                )
            } else {
                max_effort.push(effort);
                continue;
            };
            warnings.push(format!(
                "joint `{}` {why}: max_effort {} (graspbed's default grip force of {DEFAULT_GRIP_FORCE} N{at_lever}); set the hand's real force",
                a.joint,
                fmt_num(default),
            ));
            max_effort.push(default);
        }
        notes.entry("max_effort").or_default().push(
            "N (prismatic) or N·m (revolute) per actuated joint: the URDF's <limit effort> where it gives a plausible one; it sets the grip force".into(),
        );
        let depth = finger_bodies
            .iter()
            .map(|&b| joint_depth(&asset, b))
            .max()
            .unwrap_or(1);
        if depth > 1 {
            notes.entry("solver_passes").or_default().push(format!(
                "the fingers sit {depth} moving joints from the base (a linkage): graspbed closes the four-bar loops it finds (`graspbed check` lists them) and then takes 4 solver passes; if grasps slip, raise solver_passes (docs/gripper.md)"
            ));
        }

        let mut proposal = GripperProposal {
            urdf: doc.path.clone(),
            base_link,
            actuated: drivers.iter().map(|&i| names[i].clone()).collect(),
            open,
            closed,
            max_effort,
            finger_links,
            tcp_xyz,
            tcp_rpy,
            opening_m: [0.0; 2],
            pads,
            notes,
            warnings,
        };
        // The proposal through the real loader: what is returned loads.
        let loaded = proposal.load()?;
        proposal.opening_m = [loaded.opening_table[0], loaded.max_opening()];
        let mut all = loaded.warnings.clone();
        all.append(&mut proposal.warnings);
        proposal.warnings = all;
        Ok(proposal)
    }

    /// The proposal compiled by the loader, as if written beside the URDF.
    fn load(&self) -> Result<GripperAsset, AssetError> {
        let doc = UrdfDocument::read(&self.urdf)?;
        let spec = self.to_spec();
        Compiler {
            toml: &self.urdf,
            spec: &spec,
            doc: &doc,
            package_roots: BTreeMap::new(),
        }
        .compile(String::new())
    }

    fn to_spec(&self) -> GripperToml {
        GripperToml {
            urdf: PathBuf::from(self.urdf.file_name().unwrap_or_default()),
            base_link: self.base_link.clone(),
            actuated: self.actuated.clone(),
            open: self.open.clone(),
            closed: self.closed.clone(),
            max_effort: Some(self.max_effort.clone()),
            finger_links: Some(self.finger_links.clone()),
            friction: None,
            solver_passes: None,
            min_solver_mass: None,
            infer_loops: None,
            loops: Vec::new(),
            tcp: TcpToml {
                link: self.base_link.clone(),
                xyz: self.tcp_xyz,
                rpy: self.tcp_rpy,
            },
            package_roots: BTreeMap::new(),
        }
    }

    /// The proposal as a commented gripper.toml that names the URDF as `urdf_ref` (the
    /// URDF's path relative to where the file will be written).
    pub fn to_toml(&self, urdf_ref: &Path) -> String {
        let mut s = String::new();
        let q = |v: &str| toml::Value::String(v.to_string()).to_string();
        let list = |v: &[String]| {
            format!(
                "[{}]",
                v.iter().map(|x| q(x)).collect::<Vec<_>>().join(", ")
            )
        };
        let nums = |v: &[f32]| {
            format!(
                "[{}]",
                v.iter().map(|&x| fmt_num(x)).collect::<Vec<_>>().join(", ")
            )
        };
        let notes = |s: &mut String, field: &str| {
            for n in self.notes.get(field).into_iter().flatten() {
                let _ = writeln!(s, "# {field}: {n}");
            }
        };
        let file = self.urdf.file_name().unwrap_or_default().to_string_lossy();
        let _ = writeln!(
            s,
            "# Proposed by `graspbed gripper init` from {file}: every value below comes from the URDF"
        );
        let _ = writeln!(
            s,
            "# or from its collision geometry, as each comment says. Check it with `graspbed check` and a"
        );
        let _ = writeln!(
            s,
            "# trial before relying on it; the format is in graspbed's docs/gripper.md."
        );
        let _ = writeln!(
            s,
            "# Opening between the pads: {:.4} m closed .. {:.4} m open.",
            self.opening_m[0], self.opening_m[1]
        );
        for w in &self.warnings {
            let _ = writeln!(s, "# warning: {w}");
        }
        let _ = writeln!(s, "urdf = {}", q(&urdf_ref.to_string_lossy()));
        notes(&mut s, "base_link");
        let _ = writeln!(s, "base_link = {}", q(&self.base_link));
        notes(&mut s, "actuated");
        let _ = writeln!(s, "actuated = {}", list(&self.actuated));
        notes(&mut s, "open");
        let _ = writeln!(s, "open = {}", nums(&self.open));
        let _ = writeln!(s, "closed = {}", nums(&self.closed));
        notes(&mut s, "max_effort");
        let _ = writeln!(s, "max_effort = {}", nums(&self.max_effort));
        notes(&mut s, "finger_links");
        let _ = writeln!(s, "finger_links = {}", list(&self.finger_links));
        let _ = writeln!(
            s,
            "friction = 1.0               # graspbed's default for every gripper collider"
        );
        notes(&mut s, "solver_passes");
        let _ = writeln!(s);
        let _ = writeln!(s, "[tcp]");
        notes(&mut s, "tcp");
        let _ = writeln!(s, "link = {}", q(&self.base_link));
        let _ = writeln!(s, "xyz = {}", nums(&self.tcp_xyz));
        let _ = writeln!(s, "rpy = {}", nums(&self.tcp_rpy));
        s
    }
}

fn robot_link(doc: &UrdfDocument, link: usize) -> &str {
    &doc.robot.links[link].name
}

/// The hand found in a URDF tree, by joint and link index.
struct Hand {
    /// The base link.
    base: usize,
    /// The moving joints between the root and the base (arm, mount, floating joints).
    above: Vec<String>,
    /// The moving joints below the base that mimic no other, in tree order.
    actuated: Vec<usize>,
    /// The `<mimic>` joints below the base.
    followers: Vec<usize>,
}

/// Walks down from the root while a single branch carries moving joints (an arm, a mount,
/// fixed flanges); the link where two or more do is the hand's base.
fn find_hand(doc: &UrdfDocument) -> Result<Hand, AssetError> {
    let robot = &doc.robot;
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    let mut has_parent = vec![false; robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        // The reader checked that joints name links that exist.
        let (Some(&p), Some(&c)) = (
            link_index.get(j.parent.link.as_str()),
            link_index.get(j.child.link.as_str()),
        ) else {
            continue;
        };
        if has_parent[c] {
            return Err(AssetError::invalid(
                &doc.path,
                doc.element("joint", &j.name),
                format!(
                    "link `{}` has two parents: a URDF must be a tree",
                    j.child.link
                ),
            ));
        }
        has_parent[c] = true;
        children[p].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| !has_parent[l]).collect();
    let [root] = roots[..] else {
        let names: Vec<&str> = roots
            .iter()
            .map(|&l| robot.links[l].name.as_str())
            .collect();
        return Err(AssetError::invalid(
            &doc.path,
            "robot",
            format!(
                "a URDF must be one tree with one root link; the links without a parent are [{}]",
                names.join(", ")
            ),
        ));
    };
    let child_of = |ji: usize| link_index[robot.joints[ji].child.link.as_str()];
    let moving = |ji: usize| robot.joints[ji].joint_type != JointType::Fixed;
    // Whether a link's sub-tree holds a moving joint, children before parents.
    let mut order = vec![root];
    let mut k = 0;
    while k < order.len() {
        order.extend(children[order[k]].iter().map(|&ji| child_of(ji)));
        k += 1;
    }
    let mut moves_below = vec![false; robot.links.len()];
    for &l in order.iter().rev() {
        moves_below[l] = children[l]
            .iter()
            .any(|&ji| moving(ji) || moves_below[child_of(ji)]);
    }
    if !moves_below[root] {
        return Err(AssetError::invalid(
            &doc.path,
            "robot",
            "no moving joint (prismatic, revolute or continuous): a gripper needs joints that open and close it",
        ));
    }
    let mut link = root;
    let mut above = Vec::new();
    loop {
        let branches: Vec<usize> = children[link]
            .iter()
            .copied()
            .filter(|&ji| moving(ji) || moves_below[child_of(ji)])
            .collect();
        match branches[..] {
            [] => {
                return Err(AssetError::invalid(
                    &doc.path,
                    "robot",
                    format!(
                        "no two finger chains: the moving joints ({}) form a single chain that never branches into fingers",
                        above.join(", ")
                    ),
                ));
            }
            [ji] => {
                if moving(ji) {
                    above.push(robot.joints[ji].name.clone());
                }
                link = child_of(ji);
            }
            _ => break,
        }
    }
    // The moving joints below the base, breadth first.
    let (mut actuated, mut followers) = (Vec::new(), Vec::new());
    let mut queue = VecDeque::from([link]);
    let mut seen = HashSet::from([link]);
    while let Some(l) = queue.pop_front() {
        for &ji in &children[l] {
            if moving(ji) {
                if robot.joints[ji].mimic.is_some() {
                    followers.push(ji);
                } else {
                    actuated.push(ji);
                }
            }
            if seen.insert(child_of(ji)) {
                queue.push_back(child_of(ji));
            }
        }
    }
    Ok(Hand {
        base: link,
        above,
        actuated,
        followers,
    })
}

/// The bodies no other body hangs from (the base excluded) that carry colliders.
fn leaves(asset: &GripperAsset) -> impl Iterator<Item = usize> + '_ {
    let parents: HashSet<usize> = asset
        .bodies
        .iter()
        .filter_map(|b| b.joint.as_ref().map(|j| j.parent))
        .collect();
    (1..asset.bodies.len())
        .filter(move |b| !parents.contains(b) && !asset.bodies[*b].colliders.is_empty())
}

/// How many moving joints separate body `b` from the base.
fn joint_depth(asset: &GripperAsset, mut b: usize) -> usize {
    let mut depth = 0;
    while let Some(j) = &asset.bodies[b].joint {
        depth += 1;
        b = j.parent;
    }
    depth
}

/// The bodies hung on the base (body 0) whose chains lead to `fingers`.
fn chain_roots(asset: &GripperAsset, fingers: &[usize]) -> Vec<usize> {
    let mut roots: Vec<usize> = fingers
        .iter()
        .map(|&f| {
            let mut b = f;
            while let Some(j) = &asset.bodies[b].joint {
                if j.parent == 0 {
                    break;
                }
                b = j.parent;
            }
            b
        })
        .collect();
    roots.sort_unstable();
    roots.dedup();
    roots
}

/// The leaf bodies split into the hand's two sides at configuration `poses`: along the line
/// joining the two leaves farthest apart, on either side of the leaves' mean. On each side
/// only the leaves farthest from the base in joints are kept. `None` without two sides.
fn split_sides(asset: &GripperAsset, poses: &[Pose]) -> Option<[Vec<usize>; 2]> {
    let centre = |b: usize| {
        let body = &asset.bodies[b];
        body.colliders
            .iter()
            .map(|(p, s)| s.compute_aabb(&(poses[b] * *p)).center())
            .fold(Vector::ZERO, |a, c| a + c)
            / body.colliders.len() as f32
    };
    let leaves: Vec<(usize, Vector)> = leaves(asset).map(|b| (b, centre(b))).collect();
    let mut far = (0.0f32, Vector::ZERO);
    for (i, (_, a)) in leaves.iter().enumerate() {
        for (_, b) in &leaves[i + 1..] {
            let d = (*b - *a).length();
            if d > far.0 {
                far = (d, *b - *a);
            }
        }
    }
    if far.0 < 1e-4 {
        return None;
    }
    let mean = leaves.iter().fold(Vector::ZERO, |a, (_, c)| a + *c) / leaves.len() as f32;
    let mut sides: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for (b, c) in &leaves {
        sides[usize::from((*c - mean).dot(far.1) > 0.0)].push(*b);
    }
    for side in &mut sides {
        let deepest = side.iter().map(|&b| joint_depth(asset, b)).max()?;
        side.retain(|&b| joint_depth(asset, b) == deepest);
    }
    Some(sides)
}

/// A unit direction with components below 1e-5 set to zero (and renormalised), so that an
/// axis the URDF means exactly is written exactly.
fn snap(v: Vector) -> Vector {
    let s = Vector::from(v.to_array().map(|c| if c.abs() < 1e-5 { 0.0 } else { c }));
    s.normalize()
}

/// A number as written in the proposal, rounded to 10 µm (or 10 µrad): far finer than any
/// hand is built to, and it keeps float noise (1e-9 for an exact 0) out of the file.
fn clean(v: f32) -> f32 {
    let r = (v * 1e5).round() / 1e5;
    if r == 0.0 { 0.0 } else { r }
}

/// `v` in the shortest decimal form that reads back as the same f32, with a decimal point
/// (so TOML reads a float).
fn fmt_num(v: f32) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}
