//! The pinhole depth camera: intrinsics, extrinsics (look-at or a pose) and the ray of every
//! pixel. The camera frame follows OpenCV: x right, y down, z forward (the viewing direction).

use rapier3d::math::{Pose, Rotation, Vector};
use serde::Serialize;

/// Why a camera could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    /// Zero width or height.
    #[error("the image must be at least 1x1 pixel, got {width}x{height}")]
    EmptyImage {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// A focal length, principal point, field of view or clip distance is unusable.
    #[error("camera parameter `{name}` = {value} is not usable: {why}")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f32,
        /// What is wrong.
        why: &'static str,
    },
    /// The look-at vectors do not define an orientation.
    #[error("look-at is degenerate: {0}")]
    DegenerateLookAt(&'static str),
}

/// Pinhole intrinsics in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels (the image centre is `width / 2`).
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
}

impl Intrinsics {
    /// Square pixels, the principal point at the image centre, and a vertical field of view.
    pub fn from_fov_y(width: u32, height: u32, fov_y_rad: f32) -> Intrinsics {
        let f = height as f32 / 2.0 / (fov_y_rad / 2.0).tan();
        Intrinsics {
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f32 / 2.0,
            cy: height as f32 / 2.0,
        }
    }

    /// The 3x3 matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`.
    pub fn matrix(&self) -> [[f32; 3]; 3] {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// A posed pinhole camera with clip distances.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera-to-world pose (OpenCV frame: x right, y down, z forward).
    #[serde(serialize_with = "serialize_pose")]
    pub pose: Pose,
    /// Nearest depth returned, m.
    pub near: f32,
    /// Farthest depth returned, m.
    pub far: f32,
}

fn serialize_pose<S: serde::Serializer>(pose: &Pose, s: S) -> Result<S::Ok, S::Error> {
    camera_matrix(pose).serialize(s)
}

/// The 4x4 camera-to-world matrix of a pose, row-major.
pub fn camera_matrix(pose: &Pose) -> [[f32; 4]; 4] {
    let r = rapier3d::math::Matrix::from_quat(pose.rotation);
    let t = pose.translation;
    let c = [r.x_axis, r.y_axis, r.z_axis];
    [
        [c[0].x, c[1].x, c[2].x, t.x],
        [c[0].y, c[1].y, c[2].y, t.y],
        [c[0].z, c[1].z, c[2].z, t.z],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// Builds a [`Camera`]: `CameraBuilder::new(640, 480).fov_y_degrees(45.0).look_at(eye, target, Vector::Z).build()`.
#[derive(Clone, Copy, Debug)]
pub struct CameraBuilder {
    width: u32,
    height: u32,
    fov_y_deg: f32,
    focal: Option<[f32; 4]>,
    pose: Option<Pose>,
    look_at: Option<(Vector, Vector, Vector)>,
    near: f32,
    far: f32,
}

/// graspbed's default vertical field of view, degrees (a Kinect-class depth camera's).
pub const DEFAULT_FOV_Y_DEG: f32 = 45.0;

impl CameraBuilder {
    /// A `width` x `height` camera with the default field of view and clip distances of
    /// 0.05 and 10 m, at the identity pose (looking along world +z) until given a pose or a
    /// look-at.
    pub fn new(width: u32, height: u32) -> Self {
        CameraBuilder {
            width,
            height,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
            focal: None,
            pose: None,
            look_at: None,
            near: 0.05,
            far: 10.0,
        }
    }

    /// Vertical field of view, degrees (square pixels, centred principal point).
    pub fn fov_y_degrees(mut self, fov: f32) -> Self {
        self.fov_y_deg = fov;
        self
    }

    /// Explicit intrinsics in pixels (overrides the field of view).
    pub fn focal(mut self, fx: f32, fy: f32, cx: f32, cy: f32) -> Self {
        self.focal = Some([fx, fy, cx, cy]);
        self
    }

    /// Camera-to-world pose in the OpenCV convention.
    pub fn pose(mut self, pose: Pose) -> Self {
        self.pose = Some(pose);
        self.look_at = None;
        self
    }

    /// Looks from `eye` at `target`, with `up` pointing up in the image.
    pub fn look_at(mut self, eye: Vector, target: Vector, up: Vector) -> Self {
        self.look_at = Some((eye, target, up));
        self.pose = None;
        self
    }

    /// Near and far clip distances (depth along the viewing axis), m.
    pub fn clip(mut self, near: f32, far: f32) -> Self {
        self.near = near;
        self.far = far;
        self
    }

    /// Checks the parameters and builds the camera.
    pub fn build(self) -> Result<Camera, CameraError> {
        if self.width == 0 || self.height == 0 {
            return Err(CameraError::EmptyImage {
                width: self.width,
                height: self.height,
            });
        }
        let bad = |name, value, why| Err(CameraError::BadParameter { name, value, why });
        let intrinsics = match self.focal {
            Some([fx, fy, cx, cy]) => {
                for (name, v) in [("fx", fx), ("fy", fy)] {
                    if !(v.is_finite() && v > 0.0) {
                        return bad(name, v, "focal lengths must be positive");
                    }
                }
                for (name, v) in [("cx", cx), ("cy", cy)] {
                    if !v.is_finite() {
                        return bad(name, v, "must be finite");
                    }
                }
                Intrinsics {
                    width: self.width,
                    height: self.height,
                    fx,
                    fy,
                    cx,
                    cy,
                }
            }
            None => {
                if !(self.fov_y_deg.is_finite() && self.fov_y_deg > 0.0 && self.fov_y_deg < 179.0) {
                    return bad("fov_y", self.fov_y_deg, "must lie in (0, 179) degrees");
                }
                Intrinsics::from_fov_y(self.width, self.height, self.fov_y_deg.to_radians())
            }
        };
        if !(self.near.is_finite() && self.near > 0.0) {
            return bad("near", self.near, "must be positive");
        }
        if !(self.far.is_finite() && self.far > self.near) {
            return bad("far", self.far, "must exceed near");
        }
        let pose = match (self.pose, self.look_at) {
            (Some(p), _) => {
                if !(p.translation.is_finite() && p.rotation.is_finite()) {
                    return Err(CameraError::DegenerateLookAt("the pose is not finite"));
                }
                p
            }
            (None, Some((eye, target, up))) => look_at_pose(eye, target, up)?,
            (None, None) => Pose::IDENTITY,
        };
        Ok(Camera {
            intrinsics,
            pose,
            near: self.near,
            far: self.far,
        })
    }
}

/// The camera-to-world pose of a camera at `eye` looking at `target` with `up` up.
pub fn look_at_pose(eye: Vector, target: Vector, up: Vector) -> Result<Pose, CameraError> {
    if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
        return Err(CameraError::DegenerateLookAt(
            "eye, target and up must be finite",
        ));
    }
    let forward = target - eye;
    if forward.length() < 1e-9 {
        return Err(CameraError::DegenerateLookAt("the eye is at the target"));
    }
    let z = forward.normalize();
    let right = z.cross(up);
    if right.length() < 1e-6 {
        return Err(CameraError::DegenerateLookAt(
            "`up` is parallel to the viewing direction",
        ));
    }
    let x = right.normalize();
    // Image y points down: opposite to the projection of `up`.
    let y = z.cross(x);
    let rotation = Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(x, y, z)).normalize();
    Ok(Pose::from_parts(eye, rotation))
}

impl Camera {
    /// graspbed's default view of a point: 0.5 m away, looking at it from 30 degrees above the
    /// table, from the -x side, 640x480.
    pub fn default_view(target: Vector, width: u32, height: u32) -> Result<Camera, CameraError> {
        let elevation = 30f32.to_radians();
        let eye = target + Vector::new(-elevation.cos(), 0.0, elevation.sin()) * 0.5;
        CameraBuilder::new(width, height)
            .look_at(eye, target, Vector::Z)
            .build()
    }

    /// The camera that sees only the `width` x `height` window of this one's image whose
    /// top-left pixel is `(u0, v0)`: pixel `(i, j)` of the window is pixel `(u0 + i, v0 + j)`
    /// of this image, on exactly the same ray (the principal point moves by whole pixels,
    /// which changes no rounding of `direction` or `unproject`).
    pub fn window(&self, u0: u32, v0: u32, width: u32, height: u32) -> Camera {
        let k = self.intrinsics;
        Camera {
            intrinsics: Intrinsics {
                width,
                height,
                cx: k.cx - u0 as f32,
                cy: k.cy - v0 as f32,
                ..k
            },
            ..*self
        }
    }

    /// The camera centre in the world.
    pub fn eye(&self) -> Vector {
        self.pose.translation
    }

    /// The unit direction (world frame) of the ray through pixel coordinates `(u, v)`; pixel
    /// `(i, j)` has its centre at `(i + 0.5, j + 0.5)`.
    pub fn direction(&self, u: f32, v: f32) -> Vector {
        let k = &self.intrinsics;
        let d = Vector::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        (self.pose.rotation * d).normalize()
    }

    /// Origins and unit directions of every pixel's ray, row-major (neighbouring rays are
    /// coherent, which the ray caster exploits).
    pub fn rays(&self) -> (Vec<Vector>, Vec<Vector>) {
        let k = &self.intrinsics;
        let n = k.pixel_count();
        let mut dirs = Vec::with_capacity(n);
        for j in 0..k.height {
            for i in 0..k.width {
                dirs.push(self.direction(i as f32 + 0.5, j as f32 + 0.5));
            }
        }
        (vec![self.eye(); n], dirs)
    }

    /// Depth along the viewing axis of a world point.
    pub fn depth_of(&self, world: Vector) -> f32 {
        self.pose.inverse_transform_point(world).z
    }

    /// Projects a world point to pixel coordinates `(u, v)`, the inverse of
    /// [`unproject`](Self::unproject) (pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`).
    /// `None` for a point nearer than the near clip distance (behind the camera included) or
    /// not finite, where a projection would be meaningless or blow up; a point beside the
    /// field of view projects outside `0..width` x `0..height`.
    pub fn project(&self, world: Vector) -> Option<[f32; 2]> {
        let p = self.pose.inverse_transform_point(world);
        if !(p.is_finite() && p.z >= self.near) {
            return None;
        }
        let k = &self.intrinsics;
        Some([k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy])
    }

    /// Back-projects pixel coordinates `(u, v)` at z-depth `depth` to a world point.
    pub fn unproject(&self, u: f32, v: f32, depth: f32) -> Vector {
        let k = &self.intrinsics;
        let p = Vector::new((u - k.cx) / k.fx * depth, (v - k.cy) / k.fy * depth, depth);
        self.pose.transform_point(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_the_optical_axis_at_the_target() {
        let cam = CameraBuilder::new(64, 48)
            .look_at(Vector::new(1.0, 2.0, 3.0), Vector::ZERO, Vector::Z)
            .build()
            .unwrap();
        let axis = cam.pose.rotation * Vector::Z;
        assert!((axis - (-Vector::new(1.0, 2.0, 3.0)).normalize()).length() < 1e-5);
        // Image "down" has a negative world-z component: the image is upright.
        assert!((cam.pose.rotation * Vector::Y).z < 0.0);
        // The centre pixel's ray is the optical axis; unproject inverts depth_of.
        let d = cam.direction(32.0, 24.0);
        assert!((d - axis).length() < 1e-5);
        let p = cam.unproject(10.5, 7.5, 2.0);
        assert!((cam.depth_of(p) - 2.0).abs() < 1e-5);
    }

    #[test]
    fn project_inverts_unproject_and_refuses_points_behind_the_camera() {
        let cam = CameraBuilder::new(64, 48)
            .focal(50.0, 60.0, 31.0, 25.0)
            .look_at(Vector::new(1.0, 2.0, 3.0), Vector::ZERO, Vector::Z)
            .build()
            .unwrap();
        let [u, v] = cam.project(cam.unproject(10.5, 40.25, 2.0)).unwrap();
        assert!(
            (u - 10.5).abs() < 1e-3 && (v - 40.25).abs() < 1e-3,
            "{u} {v}"
        );
        // Off to the side: projects, outside the image.
        let [u, _] = cam.project(cam.unproject(-500.0, 20.0, 1.0)).unwrap();
        assert!(u < 0.0);
        let axis = cam.pose.rotation * Vector::Z;
        assert_eq!(cam.project(cam.eye() - axis), None, "behind");
        assert_eq!(
            cam.project(cam.eye() + axis * 0.01),
            None,
            "nearer than near"
        );
        assert_eq!(cam.project(Vector::splat(f32::NAN)), None);
    }

    #[test]
    fn bad_cameras_are_errors() {
        assert!(matches!(
            CameraBuilder::new(0, 10).build(),
            Err(CameraError::EmptyImage { .. })
        ));
        assert!(CameraBuilder::new(8, 8).fov_y_degrees(0.0).build().is_err());
        assert!(CameraBuilder::new(8, 8).clip(1.0, 0.5).build().is_err());
        assert!(
            CameraBuilder::new(8, 8)
                .look_at(Vector::ONE, Vector::ONE, Vector::Z)
                .build()
                .is_err()
        );
        assert!(
            CameraBuilder::new(8, 8)
                .look_at(Vector::Z, Vector::ZERO, Vector::Z)
                .build()
                .is_err()
        );
    }

    #[test]
    fn the_default_view_is_half_a_metre_away_at_thirty_degrees() {
        let target = Vector::new(0.0, 0.0, 0.05);
        let cam = Camera::default_view(target, 640, 480).unwrap();
        let offset = cam.eye() - target;
        assert!((offset.length() - 0.5).abs() < 1e-5);
        assert!((offset.z / 0.5 - 0.5).abs() < 1e-5, "sin 30 = 0.5");
    }
}
