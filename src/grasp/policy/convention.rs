//! The grasp conventions an outside planner may answer in, each with its axes and origin,
//! turned into graspbed's TCP (z = approach, y = closing axis, origin midway between the
//! pads). docs/policy-protocol.md has the same table with pictures in words.
//!
//! | name | approach | closing | origin | `tcp_offset` default (origin to TCP along the approach) |
//! |---|---|---|---|---|
//! | `graspbed` | z | y | the TCP | 0 |
//! | `graspnet` (GraspNet-1Billion `GraspGroup`) | x | y | the grasp point the jaws close on; the fingertips reach `depth` beyond it | half the grasp's `depth` (0.01 when it has none) |
//! | `contact_graspnet` (`pred_grasps_cam`) | z | x | the hand's base (the Franka hand's flange) | 0.1034 m, Contact-GraspNet's `gripper_depth` |
//!
//! Use [`Convention::tcp`] to read a pose written in a convention; the offset is a parameter
//! (per answer or per grasp) so a planner trained for another hand's depth can say so.

use rapier3d::math::{Matrix, Pose, Rotation, Vector};

/// A named grasp convention.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convention {
    /// graspbed's own: the pose is the TCP.
    Graspbed,
    /// GraspNet-1Billion's (graspnetAPI `GraspGroup` rows): x approach, y closing.
    GraspNet,
    /// Contact-GraspNet's `pred_grasps_cam`: z approach, x closing, origin at the hand's base.
    ContactGraspNet,
}

/// Contact-GraspNet's distance from the hand's base to the middle of the fingertips, m.
pub const CONTACT_GRASPNET_DEPTH: f64 = 0.1034;

/// The depth GraspNet grasps are given when a planner names none, m (graspnet-baseline's
/// depth classes are 0.01 ... 0.04).
pub const GRASPNET_DEFAULT_DEPTH: f64 = 0.02;

impl Convention {
    /// The names accepted in answers.
    pub const NAMES: [&'static str; 3] = ["graspbed", "graspnet", "contact_graspnet"];

    /// The convention called `name`; an unknown name is an error listing the known ones.
    pub fn by_name(name: &str) -> Result<Convention, String> {
        match name {
            "graspbed" => Ok(Convention::Graspbed),
            "graspnet" => Ok(Convention::GraspNet),
            "contact_graspnet" => Ok(Convention::ContactGraspNet),
            other => Err(format!(
                "unknown grasp convention `{other}`: use {}",
                Convention::NAMES.join(", ")
            )),
        }
    }

    /// The name written in answers.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Graspbed => "graspbed",
            Convention::GraspNet => "graspnet",
            Convention::ContactGraspNet => "contact_graspnet",
        }
    }

    /// The distance from the convention's origin to graspbed's TCP along the approach when
    /// the planner names none; `depth` is the grasp's own depth (GraspNet only).
    pub fn default_tcp_offset(self, depth: Option<f64>) -> f64 {
        match self {
            Convention::Graspbed => 0.0,
            Convention::GraspNet => 0.5 * depth.unwrap_or(GRASPNET_DEFAULT_DEPTH),
            Convention::ContactGraspNet => CONTACT_GRASPNET_DEPTH,
        }
    }

    /// graspbed's TCP of the pose `rotation` (columns: the convention's x, y, z axes) and
    /// `origin`, both in the world, with `tcp_offset` from the origin along the approach.
    /// `rotation` must be orthonormal and right-handed (checked before).
    pub fn tcp(self, rotation: [[f64; 3]; 3], origin: [f64; 3], tcp_offset: f64) -> Pose {
        let column = |j: usize| [rotation[0][j], rotation[1][j], rotation[2][j]];
        let (approach, closing) = match self {
            Convention::Graspbed => (column(2), column(1)),
            Convention::GraspNet => (column(0), column(1)),
            Convention::ContactGraspNet => (column(2), column(0)),
        };
        let centre: [f64; 3] = std::array::from_fn(|i| origin[i] + tcp_offset * approach[i]);
        let v = |a: [f64; 3]| Vector::new(a[0] as f32, a[1] as f32, a[2] as f32);
        let z = v(approach).normalize();
        let y = v(closing).normalize();
        let x = y.cross(z);
        Pose::from_parts(v(centre), Rotation::from_mat3(&Matrix::from_cols(x, y, z)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_convention_puts_the_tcp_where_its_table_says() {
        // A top-down grasp closing along world x, TCP at (0.1, 0.2, 0.3).
        let down = [0.0, 0.0, -1.0];
        let closing = [1.0, 0.0, 0.0];
        let third = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let cols = |c: [[f64; 3]; 3]| {
            [
                [c[0][0], c[1][0], c[2][0]],
                [c[0][1], c[1][1], c[2][1]],
                [c[0][2], c[1][2], c[2][2]],
            ]
        };
        // graspbed: (y x z, y, z); graspnet: (approach, closing, approach x closing);
        // contact_graspnet: (closing, approach x closing, approach).
        let ours = cols([third(closing, down), closing, down]);
        let gn = cols([down, closing, third(down, closing)]);
        let cgn = cols([closing, third(down, closing), down]);
        let tcp = [0.1, 0.2, 0.3];
        let a = Convention::Graspbed.tcp(ours, tcp, 0.0);
        let b = Convention::GraspNet.tcp(gn, [0.1, 0.2, 0.31], 0.01);
        let c =
            Convention::ContactGraspNet.tcp(cgn, [0.1, 0.2, 0.3 + CONTACT_GRASPNET_DEPTH], 0.1034);
        for p in [b, c] {
            assert!(
                (p.translation - a.translation).length() < 1e-6,
                "{p:?} vs {a:?}"
            );
            // Axis by axis: acos near 1 is too ill-conditioned in f32 to compare nearly
            // equal rotations by their angle.
            for axis in [Vector::X, Vector::Y, Vector::Z] {
                let d = (p.rotation * axis - a.rotation * axis).length();
                assert!(d < 1e-5, "{p:?} vs {a:?}");
            }
        }
        assert!((a.rotation * Vector::Z - Vector::new(0.0, 0.0, -1.0)).length() < 1e-6);
        assert_eq!(Convention::by_name("graspnet"), Ok(Convention::GraspNet));
        assert!(
            Convention::by_name("6dof")
                .unwrap_err()
                .contains("contact_graspnet")
        );
        assert_eq!(Convention::GraspNet.default_tcp_offset(Some(0.04)), 0.02);
    }
}
