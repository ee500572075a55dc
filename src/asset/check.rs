//! `graspbed check`: validate a gripper or object folder, a URDF or a mesh, and say what was
//! found.

use std::fmt::Write;
use std::path::Path;

use serde::Serialize;

use crate::asset::gripper::measure::Pads;
use crate::asset::gripper::{Drive, JointKind};
use crate::asset::mesh::MeshStats;
use crate::asset::pose::rpy_from_rotation;
use crate::asset::urdf::UrdfDocument;
use crate::asset::{AssetError, GripperAsset, ObjectAsset};

/// What `check` found, printable as text or JSON.
#[derive(Debug, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CheckReport {
    /// A gripper folder or gripper.toml.
    Gripper(GripperReport),
    /// An object folder, object.toml or bare mesh.
    Object(ObjectReport),
    /// A bare URDF (no gripper.toml): parsed and summarised.
    Urdf {
        /// Link names.
        links: Vec<String>,
        /// Joint names with their types.
        joints: Vec<String>,
    },
}

/// A gripper's summary.
#[derive(Debug, Serialize)]
pub struct GripperReport {
    /// Folder name.
    pub name: String,
    /// Links with body, mass and the mass's source.
    pub links: Vec<crate::asset::gripper::LinkSummary>,
    /// Joints: name, kind, limits, drive.
    pub joints: Vec<String>,
    /// Finger links.
    pub finger_links: Vec<String>,
    /// Opening range, m: the pad-to-pad gap closed and open.
    pub opening_m: [f32; 2],
    /// Bodies the solver integrates heavier than they are (see gripper.toml's
    /// `min_solver_mass`).
    pub solver_masses: Vec<String>,
    /// Solver passes per substep the gripper asks of a world (gripper.toml's `solver_passes`,
    /// or its default: 4 with closed loops or links made denser, else 1).
    pub solver_passes: usize,
    /// Kinematic loops graspbed closes: the two links, the meeting point and its residual.
    pub loops: Vec<String>,
    /// The finger pads at the open position in the TCP frame (`None` when no ray meets a
    /// finger, which a loaded gripper's fingers always allow).
    pub pads: Option<Pads>,
    /// The TCP in the base link's frame.
    pub tcp: TcpReport,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// Where the grasp frame is: in the base link's frame, z = approach, y = closing axis.
#[derive(Debug, Serialize)]
pub struct TcpReport {
    /// The base link.
    pub link: String,
    /// Position, m.
    pub xyz: [f32; 3],
    /// Fixed-axis roll, pitch, yaw, rad.
    pub rpy: [f32; 3],
}

/// An object's summary.
#[derive(Debug, Serialize)]
pub struct ObjectReport {
    /// Name.
    pub name: String,
    /// Class.
    pub category: Option<String>,
    /// Mesh statistics.
    pub mesh: MeshStats,
    /// Mass, kg.
    pub mass_kg: f32,
    /// Centre of mass in the mesh frame, m.
    pub center_of_mass: [f32; 3],
    /// Convex parts of the collision shape.
    pub convex_hulls: usize,
    /// Labels present, with the number of vertices >= 0.5 for each.
    pub labels: Vec<(String, usize)>,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// Loads whatever `path` is and summarises it.
pub fn check(path: &Path) -> Result<CheckReport, AssetError> {
    let is = |name: &str| path.join(name).is_file() || path.file_name().is_some_and(|n| n == name);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if is("gripper.toml") {
        return Ok(CheckReport::Gripper(gripper_report(&GripperAsset::load(
            path,
        )?)));
    }
    if is("object.toml") || super::mesh::MESH_EXTENSIONS.contains(&ext.as_str()) {
        return Ok(CheckReport::Object(object_report(&ObjectAsset::load(
            path,
        )?)));
    }
    if ext == "urdf" || ext == "xacro" {
        let doc = UrdfDocument::read(path)?;
        return Ok(CheckReport::Urdf {
            links: doc.robot.links.iter().map(|l| l.name.clone()).collect(),
            joints: doc
                .robot
                .joints
                .iter()
                .map(|j| format!("{} ({:?})", j.name, j.joint_type))
                .collect(),
        });
    }
    if path.is_dir() {
        return Err(AssetError::invalid(
            path,
            "folder",
            "holds neither gripper.toml nor object.toml",
        ));
    }
    if ext == "toml" {
        // A sidecar under another name (`graspbed gripper init URDF --out panda.toml`): what
        // it is follows from the key only that kind has.
        let table: toml::Table = super::error::read_toml(path)?;
        if table.contains_key("urdf") {
            return Ok(CheckReport::Gripper(gripper_report(&GripperAsset::load(
                path,
            )?)));
        }
        if table.contains_key("mesh") {
            return Ok(CheckReport::Object(object_report(&ObjectAsset::load(
                path,
            )?)));
        }
        return Err(AssetError::invalid(
            path,
            "toml",
            "is neither a gripper.toml (no `urdf` key) nor an object.toml (no `mesh` key)",
        ));
    }
    Err(AssetError::unsupported(
        path,
        "expected a gripper or object folder, a .toml, a .urdf or a mesh file",
    ))
}

fn gripper_report(g: &GripperAsset) -> GripperReport {
    let joints = g
        .bodies
        .iter()
        .filter_map(|b| b.joint.as_ref())
        .map(|j| {
            let kind = match (j.kind, j.limits) {
                (JointKind::Prismatic, _) => "prismatic",
                (JointKind::Revolute, Some(_)) => "revolute",
                (JointKind::Revolute, None) => "continuous",
            };
            let limits = j
                .limits
                .map_or(String::new(), |[lo, hi]| format!(" [{lo}, {hi}]"));
            let drive = match j.drive {
                Drive::Actuator(a) => {
                    format!("actuated (max effort {})", g.actuators[a].max_effort)
                }
                Drive::Mimic {
                    actuator,
                    multiplier,
                    offset,
                } => {
                    format!(
                        "mimic of {} (x{multiplier} + {offset})",
                        g.actuators[actuator].joint
                    )
                }
                Drive::Passive => "passive (held at 0)".into(),
            };
            format!("{}: {kind}{limits}, {drive}", j.name)
        })
        .collect();
    let finger_links = g
        .bodies
        .iter()
        .filter(|b| b.is_finger)
        .flat_map(|b| b.links.clone())
        .collect();
    GripperReport {
        name: g.name.clone(),
        links: g.links.clone(),
        joints,
        finger_links,
        opening_m: [g.opening_table[0], g.max_opening()],
        solver_passes: g.solver_passes,
        solver_masses: g
            .bodies
            .iter()
            .filter(|b| b.gravity_scale < 1.0)
            .map(|b| {
                format!(
                    "{}: {:.4} kg for the solver (true {:.4} kg, weight kept true)",
                    b.links[0],
                    b.solver_mass.mass(),
                    b.mass_properties.mass()
                )
            })
            .collect(),
        loops: g
            .loops
            .iter()
            .map(|l| {
                let [a, b] = l.bodies.map(|i| g.bodies[i].links[0].as_str());
                let p = l.anchors[0];
                format!(
                    "{a} <-> {b}, ball joint at ({:.4}, {:.4}, {:.4}) in {a}, residual {:.2} mm over the stroke",
                    p.x,
                    p.y,
                    p.z,
                    l.residual * 1e3
                )
            })
            .collect(),
        pads: g.finger_pads(),
        tcp: TcpReport {
            link: g.bodies[0].links[0].clone(),
            xyz: g.tcp.translation.to_array(),
            rpy: rpy_from_rotation(g.tcp.rotation),
        },
        warnings: g.warnings.clone(),
    }
}

fn object_report(o: &ObjectAsset) -> ObjectReport {
    let labels = o
        .labels
        .as_ref()
        .map(|l| {
            l.present
                .iter()
                .map(|a| {
                    (
                        a.name().to_string(),
                        l.scores.iter().filter(|s| s[a.channel()] >= 0.5).count(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    ObjectReport {
        name: o.name.clone(),
        category: o.category.map(|c| c.name().to_string()),
        mesh: o.stats.clone(),
        mass_kg: o.mass(),
        center_of_mass: o.mass_properties.local_com.to_array(),
        convex_hulls: o.hull_count,
        labels,
        warnings: o.warnings.clone(),
    }
}

impl CheckReport {
    /// A human-readable summary.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        match self {
            CheckReport::Gripper(g) => {
                let _ = writeln!(
                    s,
                    "gripper `{}`: {} links, {} moving joints",
                    g.name,
                    g.links.len(),
                    g.joints.len()
                );
                for l in &g.links {
                    let _ = writeln!(
                        s,
                        "  link {:<24} body {:>2}  mass {:.4} kg ({}), {} collision(s)",
                        l.name, l.body, l.mass, l.mass_source, l.collisions
                    );
                }
                for j in &g.joints {
                    let _ = writeln!(s, "  joint {j}");
                }
                let _ = writeln!(s, "  finger links: {}", g.finger_links.join(", "));
                let _ = writeln!(
                    s,
                    "  opening: {:.4} m closed .. {:.4} m open (pad to pad)",
                    g.opening_m[0], g.opening_m[1]
                );
                for m in &g.solver_masses {
                    let _ = writeln!(s, "  solver mass: {m}");
                }
                for l in &g.loops {
                    let _ = writeln!(s, "  loop closed: {l}");
                }
                let _ = writeln!(s, "  solver passes per substep: {}", g.solver_passes);
                // Values that round to zero print as 0, not -0.
                let z = |v: f32, resolution: f32| if v.abs() < resolution / 2.0 { 0.0 } else { v };
                if let Some(p) = &g.pads {
                    let c = p.centre();
                    let _ = writeln!(
                        s,
                        "  finger depth: pads {:.1} mm along the approach (their centre {:+.1} mm from the TCP), {:.1} mm wide; fingertips {:.1} mm beyond the TCP (open)",
                        p.length() * 1e3,
                        z(c.z * 1e3, 0.1),
                        p.width() * 1e3,
                        p.tip_z * 1e3
                    );
                }
                let (t, [x, y, zz], [r, pi, ya]) = (
                    &g.tcp,
                    g.tcp.xyz.map(|v| z(v, 1e-4)),
                    g.tcp.rpy.map(|v| z(v, 1e-4)),
                );
                let _ = writeln!(
                    s,
                    "  TCP in link `{}`: xyz [{x:.4}, {y:.4}, {zz:.4}] m, rpy [{r:.4}, {pi:.4}, {ya:.4}] rad (z = approach, y = closing)",
                    t.link
                );
                for w in &g.warnings {
                    let _ = writeln!(s, "  warning: {w}");
                }
            }
            CheckReport::Object(o) => {
                let m = &o.mesh;
                let _ = writeln!(
                    s,
                    "object `{}` ({})",
                    o.name,
                    o.category.as_deref().unwrap_or("no category")
                );
                let _ = writeln!(
                    s,
                    "  mesh: {} vertices, {} triangles, watertight: {}",
                    m.vertices, m.triangles, m.watertight
                );
                let _ = writeln!(s, "  bounding box: {:?} .. {:?} m", m.aabb_min, m.aabb_max);
                let _ = writeln!(
                    s,
                    "  volume {:.3e} m³, area {:.3e} m², mass {:.4} kg, {} convex hull(s)",
                    m.volume, m.area, o.mass_kg, o.convex_hulls
                );
                let [x, y, z] = o.center_of_mass;
                let _ = writeln!(s, "  centre of mass: [{x:.4}, {y:.4}, {z:.4}] m");
                if o.labels.is_empty() {
                    let _ = writeln!(s, "  labels: none (physics and rendering only)");
                }
                for (label, n) in &o.labels {
                    let _ = writeln!(s, "  label {label:<12} {n} vertices >= 0.5");
                }
                for w in &o.warnings {
                    let _ = writeln!(s, "  warning: {w}");
                }
            }
            CheckReport::Urdf { links, joints } => {
                let _ = writeln!(
                    s,
                    "URDF: {} links, {} joints (add a gripper.toml to simulate it: `graspbed gripper init` proposes one)",
                    links.len(),
                    joints.len()
                );
                let _ = writeln!(s, "  links: {}", links.join(", "));
                let _ = writeln!(s, "  joints: {}", joints.join(", "));
            }
        }
        s
    }
}
