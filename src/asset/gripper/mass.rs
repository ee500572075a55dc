//! Stage 4 of compiling a gripper: each body's collision shapes and mass properties, from
//! its links' `<collision>` and `<inertial>` elements (or derived from the shapes where those
//! are missing or implausible), and which bodies are fingers.

use std::path::Path;

use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;
use rapier3d::math::{Matrix, Pose, Rotation, Vector};

use super::bodies::Placement;
use super::tree::Tree;
use super::{
    Compiler, GripperBody, JointKind, LINK_DENSITY, LinkSummary, MAX_GYRATION_RADIUS,
    MIN_GYRATION_RADIUS, MIN_LINK_MASS, urdf_pose,
};
use crate::asset::error::AssetError;
use crate::asset::mesh::TriangleMesh;
use crate::asset::urdf::resolve_mesh_path;

/// The bodies with colliders and mass, the per-link report and what deserves a warning.
pub(super) struct Filled {
    pub(super) bodies: Vec<GripperBody>,
    /// Per link: its body, mass and where the mass came from.
    pub(super) links: Vec<LinkSummary>,
    /// Warnings so far, in the order they arose.
    pub(super) warnings: Vec<String>,
}

/// Gives every body the colliders and summed mass of its links, marks the bodies holding a
/// finger link (gripper.toml's `finger_links`, else every link off the base body), and
/// anchors prismatic joints at their child's centre of mass. Fails on an unknown or empty
/// finger list, a bad collision element, or a moving link with a non-positive mass.
pub(super) fn colliders_and_mass(
    c: &Compiler,
    tree: &Tree,
    placement: &Placement,
    mut bodies: Vec<GripperBody>,
) -> Result<Filled, AssetError> {
    let robot = &c.doc.robot;
    let spec = c.spec;
    let Placement {
        body_links,
        link_pose_in_body,
        link_body,
    } = placement;
    let finger_links: Vec<String> = match &spec.finger_links {
        Some(list) => {
            for l in list {
                if !link_body.contains_key(l.as_str()) {
                    return Err(
                        c.toml_error("finger_links", format!("link `{l}` is not below base_link"))
                    );
                }
            }
            list.clone()
        }
        None => tree
            .order
            .iter()
            .filter(|(l, _)| link_body[l].0 != 0)
            .map(|(l, _)| l.to_string())
            .collect(),
    };
    if finger_links.is_empty() {
        return Err(c.toml_error(
            "finger_links",
            "no finger links: the base link has no moving children",
        ));
    }
    let mut warnings = Vec::new();
    let mut links_summary = Vec::new();
    for (b, link_ids) in body_links.iter().enumerate() {
        let mut mass_props: Option<MassProperties> = None;
        for &li in link_ids {
            let link = &robot.links[li];
            let pose = link_pose_in_body[&li];
            let mut link_colliders = Vec::new();
            for collision in &link.collision {
                let (shape, local) = collision_shape(c, &link.name, collision)?;
                link_colliders.push((pose * urdf_pose(&collision.origin) * local, shape));
            }
            let (props, source) = link_mass(c, b, link, pose, &link_colliders, &mut warnings)?;
            links_summary.push(LinkSummary {
                name: link.name.clone(),
                body: b,
                mass: props.as_ref().map_or(0.0, |p| p.mass()),
                mass_source: source,
                collisions: link.collision.len(),
            });
            if let Some(p) = props {
                mass_props = Some(match mass_props {
                    None => p,
                    Some(acc) => acc + p,
                });
            }
            bodies[b].colliders.extend(link_colliders);
            if finger_links.iter().any(|f| f == &link.name) {
                bodies[b].is_finger = true;
            }
        }
        bodies[b].mass_properties = floor_inertia(mass_props.unwrap_or_else(|| {
            MassProperties::new(
                Vector::ZERO,
                MIN_LINK_MASS,
                Vector::splat(MIN_LINK_MASS * 1e-4),
            )
        }));
    }
    // Anchor prismatic joints at the child's centre of mass. It is the same joint (a
    // translation commutes with a shift of both frames), but rapier solves the locked
    // axes at the anchor: far from the mass, a lifted finger pitches under its own inertia
    // and the grasp slips.
    for body in &mut bodies {
        let com = body.mass_properties.local_com;
        if let Some(j) = body.joint.as_mut()
            && j.kind == JointKind::Prismatic
        {
            let shift = Pose::from_translation(j.frame_in_child.inverse() * com);
            j.frame_in_child *= shift;
            j.frame_in_parent *= shift;
        }
    }
    // The solver-mass floor needs the TCP and the loops (its default depends on both), so the
    // compiler applies it last; here the bodies keep their true masses.
    if let Some(floor) = spec.min_solver_mass
        && !(floor.is_finite() && (0.0..=100.0).contains(&floor))
    {
        return Err(c.toml_error("min_solver_mass", "must be a mass in [0, 100] kg"));
    }
    for body in &mut bodies {
        (body.solver_mass, body.gravity_scale) = (body.mass_properties, 1.0);
    }
    if bodies[0].is_finger {
        warnings.push("a finger link is merged into the base body; its contacts still count as finger contacts".into());
    }
    Ok(Filled {
        bodies,
        links: links_summary,
        warnings,
    })
}

/// A URDF collision element of link `link` as a parry shape plus the extra local rotation
/// parry needs.
fn collision_shape(
    c: &Compiler,
    link: &str,
    collision: &urdf_rs::Collision,
) -> Result<(SharedShape, Pose), AssetError> {
    let positive = |v: f64, what: &str| -> Result<f32, AssetError> {
        if v > 0.0 {
            Ok(v as f32)
        } else {
            Err(c.urdf_error(
                "link",
                link,
                format!("<collision> {what} must be positive, got {v}"),
            ))
        }
    };
    Ok(match &collision.geometry {
        urdf_rs::Geometry::Box { size } => (
            SharedShape::cuboid(
                positive(size[0], "box size")? / 2.0,
                positive(size[1], "box size")? / 2.0,
                positive(size[2], "box size")? / 2.0,
            ),
            Pose::IDENTITY,
        ),
        // parry's cylinders run along y, URDF's along z.
        urdf_rs::Geometry::Cylinder { radius, length } => (
            SharedShape::cylinder(
                positive(*length, "cylinder length")? / 2.0,
                positive(*radius, "cylinder radius")?,
            ),
            Pose::from_parts(
                Vector::ZERO,
                Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2),
            ),
        ),
        urdf_rs::Geometry::Capsule { radius, length } => (
            SharedShape::capsule_z(
                positive(*length, "capsule length")? / 2.0,
                positive(*radius, "capsule radius")?,
            ),
            Pose::IDENTITY,
        ),
        urdf_rs::Geometry::Sphere { radius } => (
            SharedShape::ball(positive(*radius, "sphere radius")?),
            Pose::IDENTITY,
        ),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let path = resolve_mesh_path(
                filename,
                c.doc.path.parent().unwrap_or(Path::new(".")),
                &c.package_roots,
            )
            .map_err(|m| c.urdf_error("link", link, m))?;
            let scale = scale.map_or([1.0; 3], |s| [s[0] as f32, s[1] as f32, s[2] as f32]);
            let mesh = TriangleMesh::load(&path, scale).map_err(|e| match e {
                AssetError::Io { .. } => {
                    c.urdf_error("link", link, format!("<mesh filename=\"{filename}\">: {e}"))
                }
                other => other,
            })?;
            // Gripper links are simulated as the convex hull of each collision mesh:
            // finger and palm meshes are close to convex, and hulls are fast and robust.
            let shape = SharedShape::convex_hull(&mesh.mesh.vertices).ok_or_else(|| {
                c.urdf_error(
                    "link",
                    link,
                    format!("<mesh filename=\"{filename}\"> is flat or degenerate"),
                )
            })?;
            (shape, Pose::IDENTITY)
        }
    })
}

/// The mass properties of one link in its body's frame, and where they came from.
fn link_mass(
    c: &Compiler,
    body: usize,
    link: &urdf_rs::Link,
    link_pose: Pose,
    colliders: &[(Pose, SharedShape)],
    warnings: &mut Vec<String>,
) -> Result<(Option<MassProperties>, String), AssetError> {
    let presence = c.doc.inertials.get(&link.name).copied().unwrap_or_default();
    let from_shapes = |mass: Option<f32>| -> Option<MassProperties> {
        let mut acc: Option<MassProperties> = None;
        for (pose, shape) in colliders {
            let p = shape.mass_properties(LINK_DENSITY).transform_by(pose);
            acc = Some(acc.map_or(p, |a| a + p));
        }
        let mut props = acc.filter(|p| p.mass() > 0.0 && p.mass().is_finite())?;
        if let Some(m) = mass {
            props.set_mass(m, true);
        } else if props.mass() < MIN_LINK_MASS {
            props.set_mass(MIN_LINK_MASS, true);
        }
        Some(props)
    };
    let moving = body != 0;
    if !presence.inertial || !presence.mass {
        if !moving {
            return Ok((None, "none (kinematic base)".into()));
        }
        let props = from_shapes(None).unwrap_or_else(|| {
            MassProperties::new(
                link_pose.translation,
                MIN_LINK_MASS,
                Vector::splat(MIN_LINK_MASS * MIN_GYRATION_RADIUS.powi(2)),
            )
        });
        warnings.push(format!("link `{}` has no <inertial>: mass {:.4} kg derived from its collision shapes at {LINK_DENSITY} kg/m³ (min {MIN_LINK_MASS} kg)", link.name, props.mass()));
        return Ok((Some(props), "derived from collision shapes".into()));
    }
    let mass = link.inertial.mass.value as f32;
    if mass <= 0.0 {
        if !moving {
            return Ok((None, "none (kinematic base)".into()));
        }
        return Err(c.urdf_error(
            "link",
            &link.name,
            format!("<mass value=\"{mass}\"> on a link moved by a joint: a moving link needs a positive mass (or omit <inertial> to let graspbed derive one)"),
        ));
    }
    let com_pose = link_pose * urdf_pose(&link.inertial.origin);
    let i = &link.inertial.inertia;
    let m = Matrix::from_cols_array(
        &[
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        ]
        .map(|v| v as f32),
    );
    let rot = Matrix::from_quat(com_pose.rotation);
    let world_inertia = rot * m * rot.transpose();
    let plausible = presence.inertia && inertia_is_plausible(&m, mass);
    if plausible {
        return Ok((
            Some(MassProperties::with_inertia_matrix(
                com_pose.translation,
                mass,
                world_inertia,
            )),
            "URDF <inertial>".into(),
        ));
    }
    let why = if presence.inertia {
        "an implausible <inertia> (not positive definite, violating the triangle inequality, or far too large for its mass)"
    } else {
        "<inertial> without <inertia>"
    };
    let props = from_shapes(Some(mass))
        .map(|mut p| {
            p.local_com = com_pose.translation;
            p
        })
        .unwrap_or_else(|| {
            MassProperties::new(
                com_pose.translation,
                mass,
                Vector::splat(mass * MIN_GYRATION_RADIUS.powi(2)),
            )
        });
    warnings.push(format!(
        "link `{}` has {why}: using the inertia of its collision shapes scaled to {mass} kg",
        link.name
    ));
    Ok((
        Some(props),
        "URDF mass, inertia from collision shapes".into(),
    ))
}

/// Symmetric, positive definite, triangle inequality on the principal moments, and a radius
/// of gyration below [`MAX_GYRATION_RADIUS`].
fn inertia_is_plausible(m: &Matrix, mass: f32) -> bool {
    if !m.is_finite() {
        return false;
    }
    let eig = rapier3d::glamx::SymmetricEigen3::new(*m).eigenvalues;
    let e = [eig.x, eig.y, eig.z];
    let max = mass * MAX_GYRATION_RADIUS * MAX_GYRATION_RADIUS;
    e.iter().all(|&v| v > 0.0 && v < max)
        && e[0] + e[1] >= e[2] * 0.999
        && e[1] + e[2] >= e[0] * 0.999
        && e[0] + e[2] >= e[1] * 0.999
}

/// The mass properties the solver integrates a moving body with, and the gravity scale that
/// keeps its weight true: the link made uniformly denser (mass and inertia scaled by one
/// factor) until no point of its colliders responds to a push like less than `floor` kg,
/// i.e. until the smallest effective mass over the corners of its collider boxes,
/// `1 / max_n nᵀ (I/m + [r]ₓᵀ I⁻¹ [r]ₓ) n` for the corner at `r` from the centre of mass, is
/// `floor`. Links that already meet it are left as they are.
///
/// Why: rapier's contacts and joints are soft in proportion to the masses they join. A 15 g
/// finger whose pad sits 45 mm from its centre of mass, with the tiny inertia its URDF gives,
/// weighs ~1 g at the pad once rotation counts; squeezed against a 100 g object it sinks
/// millimetres into it and lets go (measured: ManiSkill's Franka gripper on a 5 cm
/// cylinder). The extra mass and inertia are invisible to a finger's motion except along its
/// joint, as the reflected inertia of its drive (what MuJoCo calls armature): every other
/// direction is held by the joint to the hand, which moves kinematically.
pub(super) fn solver_mass(body: &GripperBody, floor: f32) -> (MassProperties, f32) {
    let true_props = body.mass_properties;
    let true_mass = true_props.mass();
    let weakest = weakest_point_mass(body);
    if !(true_mass > 0.0 && weakest > 0.0 && weakest < floor) {
        return (true_props, 1.0);
    }
    let scale = floor / weakest;
    let mut props = true_props;
    props.set_mass(true_mass * scale, true);
    (props, 1.0 / scale)
}

/// The smallest effective mass, kg, of a body at the corners of its collider boxes: what a
/// unit impulse in the worst direction at the worst corner sees (0 without colliders).
pub(super) fn weakest_point_mass(body: &GripperBody) -> f32 {
    let props = &body.mass_properties;
    let inv_inertia = props.inv_principal_inertia;
    let to_principal = props.principal_inertia_local_frame.inverse();
    let com = props.local_com;
    let inv_mass = props.inv_mass as f64;
    body.colliders
        .iter()
        .flat_map(|(pose, shape)| {
            let aabb = shape.compute_aabb(pose);
            (0..8).map(move |k| {
                Vector::new(
                    if k & 1 == 0 { aabb.mins.x } else { aabb.maxs.x },
                    if k & 2 == 0 { aabb.mins.y } else { aabb.maxs.y },
                    if k & 4 == 0 { aabb.mins.z } else { aabb.maxs.z },
                )
            })
        })
        .map(|corner| {
            let r = to_principal * (corner - com);
            #[rustfmt::skip]
            let cross = nalgebra::Matrix3::<f64>::new(
                0.0, -r.z as f64, r.y as f64,
                r.z as f64, 0.0, -r.x as f64,
                -r.y as f64, r.x as f64, 0.0,
            );
            let inv_i = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
                inv_inertia.x as f64,
                inv_inertia.y as f64,
                inv_inertia.z as f64,
            ));
            let response =
                nalgebra::Matrix3::identity() * inv_mass + cross.transpose() * inv_i * cross;
            let largest = response.symmetric_eigenvalues().max();
            (1.0 / largest) as f32
        })
        .fold(f32::INFINITY, f32::min)
        .min(if body.colliders.is_empty() {
            0.0
        } else {
            f32::INFINITY
        })
}

/// Raises tiny principal inertias to `mass * MIN_GYRATION_RADIUS²`.
fn floor_inertia(mut props: MassProperties) -> MassProperties {
    let floor = props.mass() * MIN_GYRATION_RADIUS * MIN_GYRATION_RADIUS;
    let inertia = props.principal_inertia().max(Vector::splat(floor));
    props.inv_principal_inertia = inertia.recip();
    props
}
