//! What a grasp planner knows of the gripper: its largest opening, where the finger pads
//! are, and the volume the open hand sweeps on its way in — as boxes in the TCP frame, so a
//! candidate grasp is checked against an observed cloud with a few comparisons per point.

use std::sync::Arc;

use rapier3d::math::{Pose, Vector};

use crate::asset::GripperAsset;

/// An axis-aligned box in the TCP frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TcpBox {
    /// Lower corner.
    pub min: Vector,
    /// Upper corner.
    pub max: Vector,
}

impl TcpBox {
    fn contains(&self, p: Vector) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    fn corners(&self) -> impl Iterator<Item = Vector> + '_ {
        (0..8).map(|k| {
            Vector::new(
                if k & 1 == 0 { self.min.x } else { self.max.x },
                if k & 2 == 0 { self.min.y } else { self.max.y },
                if k & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// The planner's view of a gripper (TCP frame: z = approach, y = closing axis).
#[derive(Clone)]
pub struct GripperGeometry {
    asset: Arc<GripperAsset>,
    /// Largest pad-to-pad opening, m.
    pub max_opening: f32,
    /// Half the pads' extent across the closing plane (TCP x), m.
    pub pad_half_width: f32,
    /// The pads' length along the approach, centred on the TCP, m.
    pub pad_depth: f32,
    /// How far the fingertips reach beyond the TCP along the approach, m.
    pub tip_reach: f32,
    /// How far behind the grasp the approach starts, m.
    pub approach_distance: f32,
    /// Distance the hand keeps from observed points and the table, m.
    pub margin: f32,
}

impl GripperGeometry {
    /// The geometry of `asset`, approaching from `approach_distance` behind the grasp.
    pub fn of(asset: &Arc<GripperAsset>, approach_distance: f32) -> GripperGeometry {
        let open = body_boxes(asset, 1.0, true);
        // The pad region is what every finger shares across x and along z.
        let (mut x, mut z) = (
            [f32::NEG_INFINITY, f32::INFINITY],
            [f32::NEG_INFINITY, f32::INFINITY],
        );
        for b in &open {
            x = [x[0].max(b.min.x), x[1].min(b.max.x)];
            z = [z[0].max(b.min.z), z[1].min(b.max.z)];
        }
        let pad_half_width = if x[1] > x[0] {
            ((x[1] - x[0]) / 2.0).max(0.004)
        } else {
            0.01
        };
        // The TCP sits at the pads' centre (gripper.toml says so); the pads reach from there
        // towards the fingertips, and as far back.
        let tip = if z[1].is_finite() && z[1] > 0.0 {
            z[1]
        } else {
            0.01
        };
        let pad_depth = (2.0 * tip).clamp(0.01, 0.04);
        // The fingertips proper: the farthest any finger collider reaches.
        let reach = open
            .iter()
            .map(|b| b.max.z)
            .fold(f32::NEG_INFINITY, f32::max);
        GripperGeometry {
            asset: asset.clone(),
            max_opening: asset.max_opening(),
            pad_half_width,
            pad_depth,
            tip_reach: if reach.is_finite() {
                reach.max(tip)
            } else {
                tip
            },
            approach_distance,
            margin: 0.002,
        }
    }

    /// The opening for an object `extent` wide along the closing axis: `clearance` on each
    /// side, within what the gripper can do.
    pub fn opening_for(&self, extent: f32, clearance: f32) -> f32 {
        (extent + 2.0 * clearance).min(self.max_opening)
    }

    /// The boxes of every collider of the hand opened to `width`, each stretched back along
    /// the approach by the approach distance: the volume the hand sweeps from the pre-grasp
    /// to the grasp.
    pub fn swept_boxes(&self, width: f32) -> Vec<TcpBox> {
        let fraction = self.asset.fraction_for_width(width);
        body_boxes(&self.asset, fraction, false)
            .into_iter()
            .map(|b| TcpBox {
                min: Vector::new(b.min.x, b.min.y, b.min.z - self.approach_distance) - self.margin,
                max: b.max + self.margin,
            })
            .collect()
    }

    /// Whether the hand at `tcp` (world), opened to `width`, would sweep through any of
    /// `points` (world) or reach below the table plane `table_z` on its way in.
    pub fn collides(&self, tcp: &Pose, width: f32, points: &[[f32; 3]], table_z: f32) -> bool {
        let boxes = self.swept_boxes(width);
        if boxes
            .iter()
            .flat_map(|b| b.corners().collect::<Vec<_>>())
            .any(|c| tcp.transform_point(c).z < table_z + self.margin)
        {
            return true;
        }
        // A bounding sphere of the swept volume rejects most points with one test.
        let (centre, radius) = bounding_sphere(&boxes);
        let to_tcp = tcp.inverse();
        points.iter().any(|p| {
            let local = to_tcp.transform_point(Vector::from(*p));
            local.distance_squared(centre) <= radius * radius
                && boxes.iter().any(|b| b.contains(local))
        })
    }
}

/// Per collider of the gripper (or of its fingers only), its box in the TCP frame at closure
/// fraction `fraction`.
fn body_boxes(asset: &GripperAsset, fraction: f32, fingers_only: bool) -> Vec<TcpBox> {
    let q = asset.joint_positions(&asset.targets_at(fraction));
    let poses = asset.body_poses(&q);
    let to_tcp = asset.tcp.inverse();
    let mut out = Vec::new();
    for (b, body) in asset.bodies.iter().enumerate() {
        if fingers_only && !body.is_finger {
            continue;
        }
        for (local, shape) in &body.colliders {
            let aabb = shape.compute_aabb(&(to_tcp * poses[b] * *local));
            out.push(TcpBox {
                min: aabb.mins,
                max: aabb.maxs,
            });
        }
    }
    out
}

fn bounding_sphere(boxes: &[TcpBox]) -> (Vector, f32) {
    let (mut lo, mut hi) = (
        Vector::splat(f32::INFINITY),
        Vector::splat(f32::NEG_INFINITY),
    );
    for b in boxes {
        lo = lo.min(b.min);
        hi = hi.max(b.max);
    }
    if !lo.is_finite() {
        return (Vector::ZERO, 0.0);
    }
    ((lo + hi) / 2.0, (hi - lo).length() / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::math::Rotation;

    #[test]
    fn the_franka_like_hand_has_pads_at_its_tip_and_sweeps_its_approach() {
        let asset = Arc::new(
            GripperAsset::load(
                &crate::asset::locate(
                    std::path::Path::new("robots/franka_like"),
                    &[],
                    crate::asset::Want::Any,
                )
                .unwrap(),
            )
            .unwrap(),
        );
        let g = GripperGeometry::of(&asset, 0.1);
        assert!((0.07..0.09).contains(&g.max_opening), "{}", g.max_opening);
        assert!((0.01..=0.04).contains(&g.pad_depth));
        // Top-down: the approach (TCP z) points at the table.
        let down = Rotation::from_rotation_x(std::f32::consts::PI);
        let tcp = Pose::from_parts(Vector::new(0.0, 0.0, 0.2), down);
        let at = |local: [f32; 3]| tcp.transform_point(Vector::from(local)).to_array();
        // A point between the open fingers is free; one on a finger's path is not.
        assert!(!g.collides(&tcp, 0.06, &[at([0.0, 0.0, 0.0])], 0.0));
        assert!(g.collides(&tcp, 0.06, &[at([0.0, 0.04, -0.05])], 0.0));
        // Too low: the fingertips would go through the table.
        let low = Pose::from_parts(Vector::new(0.0, 0.0, 0.005), down);
        assert!(g.collides(&low, 0.06, &[], 0.0));
    }
}
