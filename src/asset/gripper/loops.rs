//! Stage 6 of compiling a gripper: the kinematic loops a URDF tree cannot express.
//!
//! A four-bar finger (the Robotiq 2F-85 kind) is a closed chain: base, outer knuckle, outer
//! finger, inner finger, inner knuckle, back to the base. URDF is a tree, so such files cut
//! the loop and describe the cut-off bar as a `<mimic>` joint that merely follows along. Its
//! far end and the inner finger then move together without being joined, and the squeeze
//! reaches the pad through the single actuated bar and the inner finger's own joint: a
//! longer lever than the real linkage has, and a chain of light bars the solver needs many
//! passes to carry the torque down.
//!
//! graspbed closes such loops with a ball joint where the two bodies meet. The meeting point
//! need not be written anywhere: a point fixed in both bodies over the whole stroke is
//! where they are joined, and it is found by least squares over poses sampled from open to
//! closed (exact when the mimic relations describe the linkage; the residual says how
//! well). gripper.toml may name the pairs (`[[loop]] links = [A, B]`), or turn inference off
//! with `infer_loops = false`; by default every mimic bar that carries no finger is tried against
//! every finger-carrying body of the other branches, and joined to the one it shares a point
//! with.

use nalgebra::{SMatrix, SVector};
use parry3d::query::PointQuery;
use rapier3d::math::{Pose, Vector};

use super::{Compiler, Drive, GripperAsset};
use crate::asset::error::AssetError;

/// Poses sampled over the stroke to find a meeting point.
const SAMPLES: usize = 9;
/// A meeting point must stay within this distance in both bodies over the stroke, m.
const TOLERANCE: f32 = 5e-4;
/// ... and lie within this distance of both bodies' collider boxes, m: two bars that merely
/// translate together share no physical point, only a mathematical one far away.
const REACH: f32 = 0.02;

/// Two bodies joined by a ball joint at a point fixed in both.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopClosure {
    /// The two bodies (the cut-off bar first).
    pub bodies: [usize; 2],
    /// The meeting point in each body's frame.
    pub anchors: [Vector; 2],
    /// Largest distance between the two anchors over the sampled stroke, m.
    pub residual: f32,
}

/// gripper.toml's `[[loop]]` entry.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LoopToml {
    links: [String; 2],
}

/// How gripper.toml asks for loops: `[[loop]]` entries name the pairs; without them,
/// `infer_loops` (default true) says whether to look for them.
pub(super) struct LoopSpec<'a> {
    pub(super) infer: bool,
    pub(super) declared: &'a [LoopToml],
}

/// Finds (or checks the declared) loop closures of `asset`, whose every other field is final.
pub(super) fn close(
    c: &Compiler,
    spec: LoopSpec,
    link_body: &std::collections::HashMap<&str, (usize, Pose)>,
    asset: &GripperAsset,
) -> Result<Vec<LoopClosure>, AssetError> {
    let stroke = stroke_poses(asset);
    if !spec.declared.is_empty() {
        return spec
            .declared
            .iter()
            .map(|l| {
                let body = |name: &str| {
                    link_body.get(name).map(|b| b.0).ok_or_else(|| {
                        c.toml_error("loop.links", format!("link `{name}` is not below base_link"))
                    })
                };
                let (a, b) = (body(&l.links[0])?, body(&l.links[1])?);
                if a == b {
                    return Err(c.toml_error(
                        "loop.links",
                        format!("`{}` and `{}` are one rigid body", l.links[0], l.links[1]),
                    ));
                }
                meeting_point(asset, &stroke, a, b)
                    .filter(|m| m.residual <= TOLERANCE)
                    .ok_or_else(|| {
                        c.toml_error(
                            "loop.links",
                            format!(
                                "`{}` and `{}` share no point over the stroke (their mimic joints do not move them as one linkage)",
                                l.links[0], l.links[1]
                            ),
                        )
                    })
            })
            .collect();
    }
    if !spec.infer {
        return Ok(Vec::new());
    }
    let carries_finger = carries_finger(asset);
    let mut loops = Vec::new();
    for bar in 1..asset.bodies.len() {
        let is_cut_bar = matches!(
            asset.bodies[bar].joint.as_ref().map(|j| j.drive),
            Some(Drive::Mimic { .. })
        ) && !carries_finger[bar];
        if !is_cut_bar {
            continue;
        }
        let best = (1..asset.bodies.len())
            .filter(|&b| carries_finger[b] && !related(asset, bar, b))
            .filter_map(|b| meeting_point(asset, &stroke, bar, b))
            .filter(|m| m.residual <= TOLERANCE)
            .min_by(|x, y| x.residual.total_cmp(&y.residual));
        loops.extend(best);
    }
    Ok(loops)
}

/// Every body's pose in the base frame at `SAMPLES` closure fractions from closed to open.
fn stroke_poses(asset: &GripperAsset) -> Vec<Vec<Pose>> {
    (0..SAMPLES)
        .map(|k| {
            let t = k as f32 / (SAMPLES - 1) as f32;
            asset.body_poses(&asset.joint_positions(&asset.targets_at(t)))
        })
        .collect()
}

/// Per body: it or a descendant holds a finger link.
fn carries_finger(asset: &GripperAsset) -> Vec<bool> {
    let mut carries: Vec<bool> = asset.bodies.iter().map(|b| b.is_finger).collect();
    // Parents come before children.
    for b in (1..asset.bodies.len()).rev() {
        if let Some(j) = &asset.bodies[b].joint
            && carries[b]
        {
            carries[j.parent] = true;
        }
    }
    carries
}

/// True when one body is an ancestor of the other (joined by the tree already).
fn related(asset: &GripperAsset, a: usize, b: usize) -> bool {
    let is_ancestor = |anc: usize, mut of: usize| loop {
        if of == anc {
            return true;
        }
        match asset.bodies[of].joint.as_ref() {
            Some(j) => of = j.parent,
            None => return false,
        }
    };
    is_ancestor(a, b) || is_ancestor(b, a)
}

/// The point fixed in both bodies `a` and `b` over the sampled stroke, if one lies within
/// reach of both: least squares for (p_a, p_b) in `T_a(q) p_a = T_b(q) p_b`. When the
/// bodies turn about a common axis relative to each other, every point of that axis
/// qualifies; a small pull towards the midpoint of their colliders picks the one between
/// them.
fn meeting_point(
    asset: &GripperAsset,
    stroke: &[Vec<Pose>],
    a: usize,
    b: usize,
) -> Option<LoopClosure> {
    let centre = |body: usize| {
        let c = &asset.bodies[body].colliders;
        (!c.is_empty()).then(|| {
            c.iter()
                .map(|(p, s)| s.compute_aabb(p).center())
                .fold(Vector::ZERO, |acc, x| acc + x)
                / c.len() as f32
        })
    };
    let (ca, cb) = (centre(a)?, centre(b)?);
    // The unknowns x = (p_a, p_b); each sample adds R_a p_a - R_b p_b = t_b - t_a.
    let mut normal = SMatrix::<f64, 6, 6>::zeros();
    let mut rhs = SVector::<f64, 6>::zeros();
    for poses in stroke {
        let (ta, tb) = (poses[a], poses[b]);
        let (ra, rb) = (rotation_matrix(ta), rotation_matrix(tb));
        let mut row = SMatrix::<f64, 3, 6>::zeros();
        row.fixed_view_mut::<3, 3>(0, 0).copy_from(&ra);
        row.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-rb));
        let d = tb.translation - ta.translation;
        let d = SVector::<f64, 3>::new(d.x as f64, d.y as f64, d.z as f64);
        normal += row.transpose() * row;
        rhs += row.transpose() * d;
    }
    // Tikhonov pull towards the colliders' midpoint, expressed in each body's frame at the
    // open configuration: small enough not to move a well-determined solution.
    let open = stroke.last()?;
    let mid = (open[a] * ca + open[b] * cb) * 0.5;
    let (ma, mb) = (open[a].inverse() * mid, open[b].inverse() * mid);
    let x0 = SVector::<f64, 6>::from_column_slice(&[
        ma.x as f64,
        ma.y as f64,
        ma.z as f64,
        mb.x as f64,
        mb.y as f64,
        mb.z as f64,
    ]);
    let eps = 1e-6 * normal.trace().max(1e-12);
    let x = (normal + SMatrix::<f64, 6, 6>::identity() * eps)
        .lu()
        .solve(&(rhs + x0 * eps))?;
    let pa = Vector::new(x[0] as f32, x[1] as f32, x[2] as f32);
    let pb = Vector::new(x[3] as f32, x[4] as f32, x[5] as f32);
    if !(pa.is_finite() && pb.is_finite()) {
        return None;
    }
    let residual = stroke
        .iter()
        .map(|poses| (poses[a] * pa - poses[b] * pb).length())
        .fold(0.0_f32, f32::max);
    let near = |body: usize, p: Vector| {
        asset.bodies[body]
            .colliders
            .iter()
            .any(|(pose, s)| s.compute_aabb(pose).distance_to_local_point(p, true) <= REACH)
    };
    (near(a, pa) && near(b, pb)).then_some(LoopClosure {
        bodies: [a, b],
        anchors: [pa, pb],
        residual,
    })
}

/// A pose's rotation as an nalgebra matrix, for the least squares in f64.
fn rotation_matrix(pose: Pose) -> SMatrix<f64, 3, 3> {
    let c = rapier3d::math::Matrix::from_quat(pose.rotation).to_cols_array();
    SMatrix::<f64, 3, 3>::from_column_slice(&c.map(f64::from))
}
