//! Rendering a World: every collider is ray cast — objects by their exact triangle meshes
//! (never their convex decompositions), the table, and the gripper when present.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Vector};

use super::camera::Camera;
use super::frame::{DepthFrame, HitTarget, PixelHit};
use super::noise::DepthNoise;
use super::raycast::{MeshBvh, RayScene};
use crate::asset::ObjectAsset;
use crate::sim::World;
use crate::sim::world::TABLE_HALF_EXTENTS;

/// Why a view could not be rendered.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    /// The camera centre lies inside an object.
    #[error("the camera at [{:.3}, {:.3}, {:.3}] is inside object `{object}`: move the eye out", eye[0], eye[1], eye[2])]
    CameraInsideObject {
        /// The object.
        object: String,
        /// The camera centre.
        eye: [f32; 3],
    },
}

/// The ray-casting structures of object meshes, built once per asset and shared by every
/// scene and thread (a 50k-triangle mesh's BVH takes milliseconds; poses change per frame).
#[derive(Default)]
pub struct MeshBvhCache {
    bvhs: Mutex<HashMap<usize, Arc<MeshBvh>>>,
}

impl MeshBvhCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The BVH of `object`'s exact mesh, built on first use. Keyed by the asset's address,
    /// so it is valid while the `Arc` lives.
    pub fn get(&self, object: &Arc<ObjectAsset>) -> Arc<MeshBvh> {
        let key = Arc::as_ptr(object) as usize;
        let mut map = self
            .bvhs
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        map.entry(key)
            .or_insert_with(|| Arc::new(MeshBvh::build(&object.mesh)))
            .clone()
    }
}

/// A world's geometry prepared for ray casting, with what each instance is.
pub struct RenderScene {
    scene: RayScene,
    targets: Vec<HitTarget>,
    /// Objects and their poses, for labels and the camera-inside check.
    objects: Vec<(Arc<ObjectAsset>, Pose)>,
}

impl RenderScene {
    /// Captures the world as it is now (bodies at their current poses).
    pub fn of_world(world: &World, cache: &MeshBvhCache) -> RenderScene {
        let mut scene = RayScene::new();
        let mut targets = Vec::new();
        let mut objects = Vec::new();
        for (i, o) in world.objects.iter().enumerate() {
            let pose = world.object_pose(i);
            scene.add_mesh(cache.get(&o.asset), pose);
            targets.push(HitTarget::Object(i));
            objects.push((o.asset.clone(), pose));
        }
        let [hx, hy, hz] = TABLE_HALF_EXTENTS;
        scene.add_shape(
            &SharedShape::cuboid(hx, hy, hz),
            Pose::from_translation(Vector::new(0.0, 0.0, -hz)),
        );
        targets.push(HitTarget::Table);
        if let Some(g) = &world.gripper {
            for (b, colliders) in g.colliders.iter().enumerate() {
                for &c in colliders {
                    let collider = &world.physics.colliders[c];
                    scene.add_shape(collider.shared_shape(), *collider.position());
                    targets.push(HitTarget::Gripper { body: b });
                }
            }
        }
        RenderScene {
            scene,
            targets,
            objects,
        }
    }

    /// The ray-casting scene.
    pub fn rays(&self) -> &RayScene {
        &self.scene
    }

    /// Per pixel of `frame`, whether its point is hidden from `from` (blocked short of the
    /// point by more than 1 mm): the projector shadows of a structured-light sensor, cast as
    /// one coherent batch.
    pub fn shadow_mask(&self, from: Vector, frame: &DepthFrame) -> Vec<bool> {
        let lit: Vec<(usize, Vector)> = frame
            .pixels
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.map(|h| (i, h.point)))
            .collect();
        let dirs: Vec<Vector> = lit
            .iter()
            .map(|(_, p)| (*p - from).normalize_or_zero())
            .collect();
        let origins = vec![from; dirs.len()];
        let far = lit
            .iter()
            .map(|(_, p)| (*p - from).length())
            .fold(0.0, f32::max)
            + 1.0;
        let mut hits = vec![None; dirs.len()];
        self.scene
            .cast_many_parallel(&origins, &dirs, far, &mut hits);
        let mut mask = vec![false; frame.pixels.len()];
        for ((i, p), hit) in lit.iter().zip(&hits) {
            mask[*i] = hit.is_some_and(|h| h.t < (*p - from).length() - 1e-3);
        }
        mask
    }

    /// Renders one view with `noise` (seeded by `seed`), keeping only the pixels around the
    /// hits `select` accepts: what a segmented sensor needs of those targets, at a fraction of
    /// the cost of a noisy full frame. Lateral jitter moves returns by a few pixels, so a
    /// 3-pixel border (beyond 3.5 sigma of the kinect preset's jitter) is kept too. Only the
    /// pixels whose rays can reach an object (its screen rectangle and that border) are cast;
    /// `select` must accept object hits only.
    ///
    /// The frame returned is the window of the image around the objects (its camera is
    /// [`Camera::window`] of `camera`): every pixel outside it would be no return, and its
    /// pixels, points and noise are exactly those of the full image's.
    pub fn render_noisy_near(
        &self,
        camera: &Camera,
        noise: &DepthNoise,
        seed: u64,
        select: impl Fn(HitTarget) -> bool,
    ) -> Result<DepthFrame, RenderError> {
        const BORDER: usize = 3;
        let (window, first_row, pixels) = match self.object_window(camera, BORDER + 1) {
            Some(w) => (
                camera.window(w.u0 as u32, w.v0 as u32, w.width as u32, w.height as u32),
                w.v0,
                Some(w.pixels),
            ),
            None => (*camera, 0, None),
        };
        let mut frame = self.render_pixels(&window, pixels)?;
        if frame.pixels.is_empty() {
            return Ok(frame);
        }
        let needed = frame.neighbourhood(BORDER, select);
        frame.mask(&needed);
        Ok(noise.apply_window(
            &frame,
            first_row,
            seed,
            &|from, f| self.shadow_mask(from, f),
            Some(&needed),
        ))
    }

    /// Renders one view. Depths outside the camera's clip range are no returns.
    pub fn render(&self, camera: &Camera) -> Result<DepthFrame, RenderError> {
        self.render_pixels(camera, None)
    }

    /// The smallest window of the image holding every object's screen rectangle (the
    /// projection of its bounding box) grown by `margin` pixels, with the pixels inside a
    /// grown rectangle (row-major indices in the window); `None` (the whole image) when a box
    /// reaches behind the camera.
    fn object_window(&self, camera: &Camera, margin: usize) -> Option<ObjectWindow> {
        let k = camera.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rects = Vec::with_capacity(self.objects.len());
        for (asset, pose) in &self.objects {
            let (lo, hi) = asset.mesh.aabb();
            let (mut u0, mut v0, mut u1, mut v1) = (
                f32::INFINITY,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NEG_INFINITY,
            );
            for c in 0..8 {
                let corner = Vector::new(
                    if c & 1 == 0 { lo.x } else { hi.x },
                    if c & 2 == 0 { lo.y } else { hi.y },
                    if c & 4 == 0 { lo.z } else { hi.z },
                );
                let [u, v] = camera.project(pose.transform_point(corner))?;
                (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u), v1.max(v));
            }
            let m = margin as f32;
            let clamp = |x: f32, n: usize| x.clamp(0.0, n as f32) as usize;
            let (i0, i1) = (clamp(u0 - m, w), clamp(u1 + m + 1.0, w));
            let (j0, j1) = (clamp(v0 - m, h), clamp(v1 + m + 1.0, h));
            if i0 < i1 && j0 < j1 {
                rects.push((i0, j0, i1, j1));
            }
        }
        let u0 = rects.iter().map(|r| r.0).min().unwrap_or(0);
        let v0 = rects.iter().map(|r| r.1).min().unwrap_or(0);
        let u1 = rects.iter().map(|r| r.2).max().unwrap_or(0);
        let v1 = rects.iter().map(|r| r.3).max().unwrap_or(0);
        let width = u1 - u0;
        let mut inside = vec![false; width * (v1 - v0)];
        for &(i0, j0, i1, j1) in &rects {
            for j in j0..j1 {
                let row = (j - v0) * width;
                inside[row + i0 - u0..row + i1 - u0].fill(true);
            }
        }
        Some(ObjectWindow {
            u0,
            v0,
            width,
            height: v1 - v0,
            pixels: (0..inside.len()).filter(|&i| inside[i]).collect(),
        })
    }

    /// Renders the pixels at `pixels` (row-major indices; all when `None`); the others are no
    /// returns.
    fn render_pixels(
        &self,
        camera: &Camera,
        pixels: Option<Vec<usize>>,
    ) -> Result<DepthFrame, RenderError> {
        let eye = camera.eye();
        for (asset, pose) in &self.objects {
            if asset.collision.contains_point(pose, eye) {
                return Err(RenderError::CameraInsideObject {
                    object: asset.name.clone(),
                    eye: eye.to_array(),
                });
            }
        }
        let k = camera.intrinsics;
        let w = k.width as usize;
        let pixels = pixels.unwrap_or_else(|| (0..k.pixel_count()).collect());
        let dirs: Vec<Vector> = pixels
            .iter()
            .map(|&i| camera.direction((i % w) as f32 + 0.5, (i / w) as f32 + 0.5))
            .collect();
        let origins = vec![eye; dirs.len()];
        let mut hits = vec![None; dirs.len()];
        // Rays run to the far plane at the image corners, where the ray is longest.
        let corner = Vector::new(
            k.cx.max(k.width as f32 - k.cx) / k.fx,
            k.cy.max(k.height as f32 - k.cy) / k.fy,
            1.0,
        );
        let t_max = camera.far * corner.length();
        self.scene
            .cast_many_parallel(&origins, &dirs, t_max, &mut hits);
        let mut out = vec![None; k.pixel_count()];
        for ((&i, hit), dir) in pixels.iter().zip(&hits).zip(&dirs) {
            let Some(h) = *hit else { continue };
            let point = eye + *dir * h.t;
            let depth = camera.depth_of(point);
            if depth < camera.near || depth > camera.far {
                continue;
            }
            out[i] = Some(PixelHit {
                depth,
                point,
                normal: h.normal,
                target: self.targets[h.instance as usize],
                triangle: h.triangle,
                barycentric: h.barycentric,
            });
        }
        Ok(DepthFrame {
            camera: *camera,
            pixels: out,
        })
    }
}

/// The part of an image that can see objects: the window's top-left pixel and size, and the
/// pixels of it whose rays can reach one.
struct ObjectWindow {
    u0: usize,
    v0: usize,
    width: usize,
    height: usize,
    pixels: Vec<usize>,
}
