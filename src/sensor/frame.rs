//! What a camera sees: per pixel, the z-depth, the world point and normal, what was hit
//! (which object, the table, the gripper) and where on its mesh.

use rapier3d::math::Vector;
use serde::Serialize;

use super::camera::Camera;
use super::cloud::PointCloud;
use crate::asset::{FreeLabels, ObjectAsset};

/// What a pixel's ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum HitTarget {
    /// The table.
    Table,
    /// Object `i` of the world (in the order the objects were added).
    Object(usize),
    /// Body `body` of the gripper.
    Gripper {
        /// The gripper body index.
        body: usize,
    },
}

/// One pixel's return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// Depth along the camera's viewing axis, m.
    pub depth: f32,
    /// The hit point in the world, m.
    pub point: Vector,
    /// The surface's unit normal in the world, facing the camera.
    pub normal: Vector,
    /// What was hit.
    pub target: HitTarget,
    /// For an object: the triangle of its exact mesh.
    pub triangle: u32,
    /// For an object: the barycentric weights of the triangle's corners at the hit.
    pub barycentric: [f32; 3],
}

/// A rendered view: the camera and one optional hit per pixel, row-major.
#[derive(Clone, Debug)]
pub struct DepthFrame {
    /// The camera that took it.
    pub camera: Camera,
    /// Per pixel (row-major), the return, if any.
    pub pixels: Vec<Option<PixelHit>>,
}

impl DepthFrame {
    /// Z-depth per pixel, m; 0 where there is no return (the convention of depth PNGs).
    pub fn depth_image(&self) -> Vec<f32> {
        self.pixels
            .iter()
            .map(|p| p.map_or(0.0, |h| h.depth))
            .collect()
    }

    /// Z-depth per pixel of `full`'s whole image, m (0 where there is no return), for a frame
    /// taken by a window of `full` ([`Camera::window`], as `render_noisy_near` returns):
    /// the window's pixels at their place, no return elsewhere.
    pub fn depth_image_in(&self, full: &Camera) -> Vec<f32> {
        let (k, w) = (full.intrinsics, self.camera.intrinsics);
        let (u0, v0) = (
            (k.cx - w.cx).round() as usize,
            (k.cy - w.cy).round() as usize,
        );
        let (width, height) = (k.width as usize, k.height as usize);
        let mut image = vec![0.0; width * height];
        for (j, row) in self
            .depth_image()
            .chunks(w.width.max(1) as usize)
            .enumerate()
        {
            for (i, &d) in row.iter().enumerate() {
                let (u, v) = (u0 + i, v0 + j);
                if u < width && v < height {
                    image[v * width + u] = d;
                }
            }
        }
        image
    }

    /// What each pixel saw, row-major, as one integer: -1 nothing, 0 the table, `i + 1`
    /// object `i`, -2 the gripper (the segmentation image of `graspbed.render`).
    pub fn segmentation(&self) -> Vec<i32> {
        self.pixels
            .iter()
            .map(|p| match p.map(|h| h.target) {
                None => -1,
                Some(HitTarget::Table) => 0,
                Some(HitTarget::Object(i)) => i as i32 + 1,
                Some(HitTarget::Gripper { .. }) => -2,
            })
            .collect()
    }

    /// The pixels that saw object `index`, as a cloud in the world frame, with normals and
    /// the object's ground-truth labels interpolated at each hit (empty labels if the object
    /// has none).
    pub fn object_cloud(&self, index: usize, object: &ObjectAsset) -> PointCloud {
        let mut cloud = PointCloud::default();
        for hit in self.pixels.iter().flatten() {
            if hit.target != HitTarget::Object(index) {
                continue;
            }
            cloud.points.push(hit.point.to_array());
            cloud.normals.push(hit.normal.to_array());
            if let Some(labels) = &object.labels {
                cloud.labels.push(labels.at_triangle(
                    &object.mesh,
                    hit.triangle as usize,
                    hit.barycentric,
                ));
            }
        }
        cloud
    }

    /// The free labels of object `index` interpolated at the same hits, in the same order,
    /// as [`DepthFrame::object_cloud`]'s points (none when the object carries none): they
    /// travel beside the cloud's 18-channel rows, never inside them.
    pub fn object_free_labels(&self, index: usize, object: &ObjectAsset) -> FreeLabels {
        let Some(source) = object.labels.as_ref().map(|l| &l.free) else {
            return FreeLabels::default();
        };
        let mut out = FreeLabels::with_names(&source.names);
        for hit in self.pixels.iter().flatten() {
            if hit.target == HitTarget::Object(index) {
                let corners = object.mesh.triangles[hit.triangle as usize];
                out.push_at_triangle(source, corners, hit.barycentric);
            }
        }
        out
    }

    /// The pixels within `radius` pixels (in both image axes) of one that saw object
    /// `index`: what noise with lateral jitter needs to produce that object's returns.
    pub fn object_neighbourhood(&self, index: usize, radius: usize) -> Vec<bool> {
        self.neighbourhood(radius, |t| t == HitTarget::Object(index))
    }

    /// The pixels within `radius` pixels (in both image axes) of one whose hit `select`
    /// accepts.
    pub fn neighbourhood(&self, radius: usize, select: impl Fn(HitTarget) -> bool) -> Vec<bool> {
        let (w, h) = (
            self.camera.intrinsics.width as usize,
            self.camera.intrinsics.height as usize,
        );
        let mut rows = vec![false; w * h];
        for (i, p) in self.pixels.iter().enumerate() {
            if p.is_some_and(|p| select(p.target)) {
                let (x, y) = (i % w, i / w);
                for xx in x.saturating_sub(radius)..=(x + radius).min(w - 1) {
                    rows[y * w + xx] = true;
                }
            }
        }
        let mut out = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                if rows[y * w + x] {
                    for yy in y.saturating_sub(radius)..=(y + radius).min(h - 1) {
                        out[yy * w + x] = true;
                    }
                }
            }
        }
        out
    }

    /// Turns every pixel outside `keep` into no return.
    pub fn mask(&mut self, keep: &[bool]) {
        for (p, k) in self.pixels.iter_mut().zip(keep) {
            if !k {
                *p = None;
            }
        }
    }

    /// How many pixels saw object `index`.
    pub fn object_pixel_count(&self, index: usize) -> usize {
        self.pixels
            .iter()
            .flatten()
            .filter(|h| h.target == HitTarget::Object(index))
            .count()
    }

    /// The incidence angle of pixel `i`'s return (between the ray and the surface normal), rad.
    pub fn incidence(&self, i: usize) -> Option<f32> {
        let hit = self.pixels[i]?;
        let to_camera = (self.camera.eye() - hit.point).normalize_or_zero();
        Some(hit.normal.dot(to_camera).clamp(-1.0, 1.0).acos())
    }

    /// The world ray direction of pixel `i`.
    pub fn pixel_direction(&self, i: usize) -> Vector {
        let w = self.camera.intrinsics.width as usize;
        self.camera
            .direction((i % w) as f32 + 0.5, (i / w) as f32 + 0.5)
    }
}
