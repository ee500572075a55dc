//! Poses as written in graspbed's files: `{ xyz = [x, y, z], rpy = [roll, pitch, yaw] }`, with
//! URDF's fixed-axis roll-pitch-yaw convention, and their conversion to rapier's `Pose`.

use rapier3d::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

/// A rigid pose in a file: translation in metres and fixed-axis roll, pitch, yaw in radians.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Translation, metres.
    #[serde(default)]
    pub xyz: [f32; 3],
    /// Fixed-axis roll (about x), pitch (about y), yaw (about z), radians; R = Rz·Ry·Rx.
    #[serde(default)]
    pub rpy: [f32; 3],
}

impl PoseSpec {
    /// The rapier pose this spec describes.
    pub fn to_pose(&self) -> Pose {
        Pose::from_parts(Vector::from(self.xyz), rotation_from_rpy(self.rpy))
    }

    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.xyz
            .iter()
            .chain(self.rpy.iter())
            .all(|v| v.is_finite())
    }
}

/// Three numbers written `X,Y,Z` (a position, an rpy triple, a camera centre): what the
/// command line's `--xyz`, `--rpy`, `--eye` and `--target` take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triple(pub [f32; 3]);

impl std::str::FromStr for Triple {
    type Err = String;

    fn from_str(s: &str) -> Result<Triple, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(format!("expected three comma-separated numbers, got `{s}`"));
        }
        let mut out = [0.0; 3];
        for (o, p) in out.iter_mut().zip(parts) {
            *o = p
                .parse::<f32>()
                .map_err(|_| format!("`{p}` is not a number"))?;
            if !o.is_finite() {
                return Err(format!("`{p}` is not finite"));
            }
        }
        Ok(Triple(out))
    }
}

/// URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll).
pub fn rotation_from_rpy(rpy: [f32; 3]) -> Rotation {
    Rotation::from_rotation_z(rpy[2])
        * Rotation::from_rotation_y(rpy[1])
        * Rotation::from_rotation_x(rpy[0])
}

/// The inverse of [`rotation_from_rpy`]: fixed-axis roll, pitch, yaw of a rotation.
pub fn rpy_from_rotation(rotation: Rotation) -> [f32; 3] {
    let (yaw, pitch, roll) = rotation.to_euler(rapier3d::glamx::glam::EulerRot::ZYX);
    [roll, pitch, yaw]
}

/// A rotation whose local x axis is `axis` (unit length), completed to a right-handed frame.
/// Joint frames use it: rapier's joints act along or about their frame's x axis.
pub fn rotation_x_to(axis: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, axis.normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_the_urdf_convention() {
        // yaw of 90 degrees maps x to y.
        let r = rotation_from_rpy([0.0, 0.0, std::f32::consts::FRAC_PI_2]);
        assert!((r * Vector::X - Vector::Y).length() < 1e-6);
        // roll then pitch, fixed axes: Ry(p) * Rx(r).
        let rpy = [0.3, -0.4, 1.1];
        let r = rotation_from_rpy(rpy);
        let back = rpy_from_rotation(r);
        for i in 0..3 {
            assert!((back[i] - rpy[i]).abs() < 1e-5, "{back:?} vs {rpy:?}");
        }
    }

    #[test]
    fn axis_frames_send_x_to_the_axis() {
        for axis in [
            Vector::X,
            -Vector::X,
            Vector::Y,
            Vector::new(0.3, -0.2, 0.9).normalize(),
        ] {
            assert!((rotation_x_to(axis) * Vector::X - axis).length() < 1e-6);
        }
    }
}
