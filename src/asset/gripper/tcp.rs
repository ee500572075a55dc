//! Stage 5 of compiling a gripper: the grasp frame (TCP), which side of it each finger is on,
//! and the opening table that maps a pad-to-pad width to a closure fraction.

use std::collections::HashMap;

use rapier3d::math::{Pose, Vector};

use super::measure::Fingers;
use super::{Compiler, GripperAsset, Side};
use crate::asset::error::AssetError;
use crate::asset::pose::rotation_from_rpy;

/// Samples of the opening table.
const OPENING_SAMPLES: usize = 33;

/// Completes `asset`, whose every other field is final: places the TCP of gripper.toml
/// (`tcp.link` found in `link_body`, the links' bodies and poses in them) at the open
/// configuration, sets the finger bodies' sides and fills the opening table. Fails on an
/// unknown or non-finite TCP, fingers all on one side, or fingers that do not open.
pub(super) fn place(
    c: &Compiler,
    link_body: &HashMap<&str, (usize, Pose)>,
    mut asset: GripperAsset,
) -> Result<GripperAsset, AssetError> {
    // The TCP, placed at the open configuration when it sits on a moving link.
    let tcp_spec = &c.spec.tcp;
    let Some(&(tcp_body, tcp_link_pose)) = link_body.get(tcp_spec.link.as_str()) else {
        return Err(c.toml_error(
            "tcp.link",
            format!("link `{}` is not below base_link", tcp_spec.link),
        ));
    };
    if !tcp_spec
        .xyz
        .iter()
        .chain(&tcp_spec.rpy)
        .all(|v| v.is_finite())
    {
        return Err(c.toml_error("tcp", "xyz and rpy must be finite"));
    }
    let open_poses = asset.body_poses(&asset.joint_positions(&asset.targets_at(1.0)));
    let tcp_in_link = Pose::from_parts(Vector::from(tcp_spec.xyz), rotation_from_rpy(tcp_spec.rpy));
    asset.tcp = open_poses[tcp_body] * tcp_link_pose * tcp_in_link;
    if tcp_body != 0 {
        asset.warnings.push(format!(
            "the TCP link `{}` moves; the TCP is fixed where it is at the open configuration",
            tcp_spec.link
        ));
    }

    // Finger sides, then the opening as a function of closure.
    let tcp_inv = asset.tcp.inverse();
    for (b, body) in asset.bodies.iter_mut().enumerate() {
        if !body.is_finger || body.colliders.is_empty() {
            continue;
        }
        let centre = body
            .colliders
            .iter()
            .map(|(p, s)| s.compute_aabb(&(open_poses[b] * *p)).center())
            .fold(Vector::ZERO, |a, c| a + c)
            / body.colliders.len() as f32;
        body.side = Some(if (tcp_inv * centre).y < 0.0 {
            Side::Left
        } else {
            Side::Right
        });
    }
    if !asset.bodies.iter().any(|b| b.side == Some(Side::Left))
        || !asset.bodies.iter().any(|b| b.side == Some(Side::Right))
    {
        return Err(c.toml_error("finger_links", "fingers must sit on both sides of the TCP's closing axis (TCP y): check tcp.rpy and finger_links"));
    }
    asset.opening_table = (0..OPENING_SAMPLES)
        .map(|k| opening_at(&asset, k as f32 / (OPENING_SAMPLES - 1) as f32))
        .collect();
    let (w_closed, w_open) = (
        asset.opening_table[0],
        asset.opening_table[OPENING_SAMPLES - 1],
    );
    if w_open <= w_closed + 1e-4 {
        return Err(c.toml_error(
            "open/closed",
            format!("the fingers do not open: pad gap {w_closed:.4} m closed, {w_open:.4} m open"),
        ));
    }
    if asset.opening_table.windows(2).any(|w| w[1] + 1e-5 < w[0]) {
        asset.warnings.push("the opening is not monotonic between closed and open; widths are interpolated approximately".into());
    }
    Ok(asset)
}

/// The pad-to-pad gap at closure fraction `t`: the smallest distance between a left and a
/// right finger collider.
fn opening_at(asset: &GripperAsset, t: f32) -> f32 {
    let poses = asset.body_poses(&asset.joint_positions(&asset.targets_at(t)));
    let sides = asset.finger_sides();
    Fingers::at(&asset.bodies, &poses, [&sides[0], &sides[1]]).gap()
}
