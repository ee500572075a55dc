//! Where a dataset's object lies and its cameras stand: the drop pose of each of an
//! instance's poses on the table and the camera positions on a sphere cap around it.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

/// A camera position on the sphere cap around `target`: distance, elevation above the
/// table and azimuth drawn from `rng`.
pub fn view_on_cap(target: Vector, rng: &mut ChaCha8Rng, cap: &ViewCap) -> Vector {
    let r = cap.min_distance + (cap.max_distance - cap.min_distance) * rng.random::<f32>();
    let el = (cap.min_elevation_deg
        + (cap.max_elevation_deg - cap.min_elevation_deg) * rng.random::<f32>())
    .to_radians();
    let az = std::f32::consts::TAU * rng.random::<f32>();
    target + Vector::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * r
}

/// Where dataset cameras stand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewCap {
    /// Nearest camera distance, m.
    pub min_distance: f32,
    /// Farthest camera distance, m.
    pub max_distance: f32,
    /// Lowest elevation above the table, degrees.
    pub min_elevation_deg: f32,
    /// Highest elevation, degrees.
    pub max_elevation_deg: f32,
}

impl Default for ViewCap {
    fn default() -> Self {
        ViewCap {
            min_distance: 0.4,
            max_distance: 0.8,
            min_elevation_deg: 15.0,
            max_elevation_deg: 75.0,
        }
    }
}

/// A random orientation for dropping an object onto the table (uniform over rotations).
pub fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation {
    // Shoemake's method: uniform unit quaternions from three uniforms.
    let (u1, u2, u3): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (t2, t3) = (std::f32::consts::TAU * u2, std::f32::consts::TAU * u3);
    Rotation::from_xyzw(a * t2.sin(), a * t2.cos(), b * t3.sin(), b * t3.cos()).normalize()
}

/// The drop pose of pose number `k` of an instance: pose 0 stands in the object's own rest
/// orientation (turned about the vertical), the others fall from a random orientation.
pub fn drop_pose(object: &crate::asset::ObjectAsset, k: usize, rng: &mut ChaCha8Rng) -> Pose {
    let yaw = std::f32::consts::TAU * rng.random::<f32>();
    if k == 0 {
        return object.rest_pose(0.0, 0.0, yaw);
    }
    let rotation = random_rotation(rng);
    let oriented = Pose::from_parts(Vector::ZERO, rotation);
    let aabb = object.collision.compute_aabb(&oriented);
    let com = rotation * object.mass_properties.local_com;
    // A few millimetres of drop: enough to land on a face, not to bounce away.
    Pose::from_parts(Vector::new(-com.x, -com.y, -aabb.mins.z + 0.005), rotation)
}
