//! Measuring a hand's two sides of fingers: the gap between them and their pads (the part of
//! the finger geometry that faces the other side). One piece of code serves the loader's
//! opening table, `graspbed gripper init` (which places the TCP from it) and
//! `graspbed check` (which prints it), so the three can never disagree.

use parry3d::bounding_volume::BoundingVolume;
use parry3d::query::Ray;
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use super::GripperBody;

/// Finger geometry within this distance of a side's innermost point along the closing axis
/// counts as its pad face: flat pads are exact to it, and a finger's body behind its pad
/// (a few millimetres back on real hands) is left out.
pub const FACE_TOLERANCE: f32 = 0.001;
/// Spacing of the rays that find the pad faces, m: at most a quarter of a millimetre of
/// error on each end of a pad.
const RAY_STEP: f32 = 0.0005;
/// At most this many rays per axis of the grid (a hand-sized finger needs a few hundred).
const MAX_RAYS_PER_AXIS: usize = 400;

/// The colliders of the two sides of a hand posed at one configuration, in the base frame:
/// side 0 is the one at lower y of the frame the pads are measured in.
pub struct Fingers<'a> {
    sides: [Vec<(Pose, &'a SharedShape)>; 2],
}

/// The pads of both sides, measured in a frame whose y is the closing axis and z the approach
/// (the TCP frame, or the frame `gripper init` places the TCP in). Side 0 is at lower y.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pads {
    /// The y of each side's pad face (its innermost geometry), m.
    pub face_y: [f32; 2],
    /// Each pad face's extent along the approach (z), m.
    pub along_z: [[f32; 2]; 2],
    /// Each pad face's extent across the closing plane (x), m.
    pub across_x: [[f32; 2]; 2],
    /// The farthest any finger collider reaches along the approach (z), m.
    pub tip_z: f32,
}

impl Pads {
    /// The point midway between the two faces, at the pads' centre along z and x.
    pub fn centre(&self) -> Vector {
        let mid = |r: [[f32; 2]; 2]| (r[0][0] + r[0][1] + r[1][0] + r[1][1]) / 4.0;
        Vector::new(
            mid(self.across_x),
            (self.face_y[0] + self.face_y[1]) / 2.0,
            mid(self.along_z),
        )
    }

    /// The pad length along the approach, m (the shorter side's, where they differ).
    pub fn length(&self) -> f32 {
        let l = |r: [f32; 2]| r[1] - r[0];
        l(self.along_z[0]).min(l(self.along_z[1]))
    }

    /// The pad width across the closing plane, m (the narrower side's).
    pub fn width(&self) -> f32 {
        let l = |r: [f32; 2]| r[1] - r[0];
        l(self.across_x[0]).min(l(self.across_x[1]))
    }

    /// The distance between the two faces, m.
    pub fn gap(&self) -> f32 {
        self.face_y[1] - self.face_y[0]
    }
}

impl<'a> Fingers<'a> {
    /// The colliders of bodies `sides[0]` and `sides[1]` of `bodies` posed at `poses` (the
    /// base-frame body poses of [`GripperAsset::body_poses`](super::GripperAsset::body_poses)).
    pub fn at(bodies: &'a [GripperBody], poses: &[Pose], sides: [&[usize]; 2]) -> Fingers<'a> {
        let side = |ids: &[usize]| {
            ids.iter()
                .flat_map(|&b| {
                    let pose = poses[b];
                    bodies[b].colliders.iter().map(move |(p, s)| (pose * *p, s))
                })
                .collect::<Vec<_>>()
        };
        Fingers {
            sides: [side(sides[0]), side(sides[1])],
        }
    }

    /// The pad-to-pad gap: the smallest distance between a collider of one side and one of
    /// the other (0 when they touch or overlap).
    pub fn gap(&self) -> f32 {
        let mut best = f32::INFINITY;
        for (p0, s0) in &self.sides[0] {
            for (p1, s1) in &self.sides[1] {
                if let Ok(d) = parry3d::query::distance(p0, s0.as_ref(), p1, s1.as_ref()) {
                    best = best.min(d.distance);
                }
            }
        }
        best
    }

    /// The mean of each side's collider centres (their bounding boxes' centres), or `None`
    /// when a side has no collider.
    pub fn centres(&self) -> Option<[Vector; 2]> {
        let centre = |side: &[(Pose, &SharedShape)]| {
            (!side.is_empty()).then(|| {
                side.iter()
                    .map(|(p, s)| s.compute_aabb(p).center())
                    .fold(Vector::ZERO, |a, c| a + c)
                    / side.len() as f32
            })
        };
        Some([centre(&self.sides[0])?, centre(&self.sides[1])?])
    }

    /// The closing axis seen from `from` (a point between the sides) with `dir` a first
    /// guess of it (unit, from side 0 towards side 1): a ray towards each side, and the
    /// bisector of the two surface normals it meets. For flat pads facing each other this is
    /// their normal, exactly, whatever the fingers' shape behind them. `None` when a ray
    /// misses its side or starts inside it.
    pub fn closing_axis(&self, from: Vector, dir: Vector) -> Option<Vector> {
        let normal = |side: &[(Pose, &SharedShape)], d: Vector| {
            let ray = Ray::new(from, d);
            side.iter()
                .filter_map(|(p, s)| s.cast_ray_and_get_normal(p, &ray, 1.0, true))
                .min_by(|a, b| a.time_of_impact.total_cmp(&b.time_of_impact))
                .filter(|hit| hit.time_of_impact > 0.0)
                .map(|hit| hit.normal)
        };
        // The outward normals: side 0's faces side 1 (along +dir), side 1's faces back.
        let n0 = normal(&self.sides[0], -dir)?;
        let n1 = normal(&self.sides[1], dir)?;
        let axis = n0 - n1;
        (axis.length() > 1e-3).then(|| axis.normalize())
    }

    /// The pads seen in `frame` (base frame; y = closing axis with side 0 at lower y,
    /// z = approach): rays cast along ±y from the plane midway between the sides, on a grid
    /// over the fingers' extent in x and z; each side's pad face is where its rays stop
    /// within [`FACE_TOLERANCE`] of its innermost hit. `None` when a side has no geometry
    /// or no ray meets it.
    pub fn pads(&self, frame: &Pose) -> Option<Pads> {
        let inv = frame.inverse();
        // Per side, the colliders' bounding box in the frame.
        let boxes: Vec<_> = self
            .sides
            .iter()
            .map(|side| {
                side.iter()
                    .map(|(p, s)| s.compute_aabb(&(inv * *p)))
                    .reduce(|a, b| a.merged(&b))
            })
            .collect::<Option<Vec<_>>>()?;
        let (lo, hi) = (
            boxes[0].mins.min(boxes[1].mins),
            boxes[0].maxs.max(boxes[1].maxs),
        );
        // Rays start between the sides: side 0's innermost box face and side 1's.
        let y_mid = (boxes[0].maxs.y + boxes[1].mins.y) / 2.0;
        let cells = |a: f32, b: f32| {
            let n = (((b - a) / RAY_STEP).ceil() as usize).clamp(1, MAX_RAYS_PER_AXIS);
            (n, (b - a) / n as f32)
        };
        let ((nx, dx), (nz, dz)) = (cells(lo.x, hi.x), cells(lo.z, hi.z));
        let mut measured = [None, None];
        for (k, side) in self.sides.iter().enumerate() {
            let dir = if k == 0 { -Vector::Y } else { Vector::Y };
            let mut hits = Vec::new();
            for i in 0..nx {
                for j in 0..nz {
                    let (x, z) = (lo.x + (i as f32 + 0.5) * dx, lo.z + (j as f32 + 0.5) * dz);
                    let ray = Ray::new(*frame * Vector::new(x, y_mid, z), frame.rotation * dir);
                    let toi = side
                        .iter()
                        .filter_map(|(p, s)| s.cast_ray(p, &ray, 1.0, true))
                        .fold(f32::INFINITY, f32::min);
                    if toi.is_finite() {
                        hits.push((x, z, toi));
                    }
                }
            }
            let inner = hits.iter().map(|h| h.2).fold(f32::INFINITY, f32::min);
            if !inner.is_finite() {
                return None;
            }
            let (mut xr, mut zr) = (
                [f32::INFINITY, f32::NEG_INFINITY],
                [f32::INFINITY, f32::NEG_INFINITY],
            );
            for &(x, z, _) in hits.iter().filter(|h| h.2 <= inner + FACE_TOLERANCE) {
                xr = [xr[0].min(x - dx / 2.0), xr[1].max(x + dx / 2.0)];
                zr = [zr[0].min(z - dz / 2.0), zr[1].max(z + dz / 2.0)];
            }
            let face = if k == 0 { y_mid - inner } else { y_mid + inner };
            measured[k] = Some((face, xr, zr));
        }
        let [Some(s0), Some(s1)] = measured else {
            return None;
        };
        Some(Pads {
            face_y: [s0.0, s1.0],
            along_z: [s0.2, s1.2],
            across_x: [s0.1, s1.1],
            tip_z: hi.z,
        })
    }
}
