//! `graspbed bench render`: ray-casting throughput on two reference frames, and the
//! geometry helpers they need (a UV sphere, the rays of a 640×480 pinhole camera).
//!
//! (a) a 49 600-triangle sphere on the table filling the whole frame; (b) the shipped mug
//! on the table, seen from 0.5 m at 30° above the table. Figures: median over frames of
//! [`RayScene::cast_many_parallel`] on a 1-thread and an n-thread rayon pool.

use std::sync::Arc;
use std::time::Instant;

use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use super::{MeshBvh, RayScene};
use crate::asset::{ObjectAsset, TriangleMesh};

/// Image size of the benchmark camera.
pub const WIDTH: usize = 640;
/// Image size of the benchmark camera.
pub const HEIGHT: usize = 480;
/// Horizontal field of view of the benchmark camera, degrees.
pub const HFOV_DEG: f32 = 60.0;
/// Ray length used by the benchmark, m.
pub const T_MAX: f32 = 10.0;

/// Throughput figures of one benchmark scene.
#[derive(Clone, Debug, Serialize)]
pub struct RayBench {
    /// Scene name.
    pub scene: String,
    /// Rays per frame.
    pub rays: usize,
    /// Rays that hit something.
    pub hits: usize,
    /// Million rays per second on a 1-thread pool (median frame).
    pub mrays_per_s_1_thread: f64,
    /// Million rays per second on a `threads`-thread pool (median frame).
    pub mrays_per_s_n_threads: f64,
    /// Threads of the second pool.
    pub threads: usize,
    /// Time to build the scene's mesh BVHs, ms.
    pub build_ms: f64,
}

impl std::fmt::Display for RayBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} rays, {} hits: {:.1} Mrays/s on 1 thread, {:.1} on {} ({:.1} ms BVH build)",
            self.scene,
            self.rays,
            self.hits,
            self.mrays_per_s_1_thread,
            self.mrays_per_s_n_threads,
            self.threads,
            self.build_ms
        )
    }
}

/// Times `frames` frames (after one warm-up) of `cast_many_parallel` on a 1-thread pool and
/// on a `threads`-thread pool; reports the median frame of each.
pub fn bench_frames(
    scene_name: &str,
    scene: &RayScene,
    origins: &[Vector],
    dirs: &[Vector],
    frames: usize,
    threads: usize,
) -> RayBench {
    let frames = frames.max(1);
    let threads = threads.max(1);
    let mut out = vec![None; origins.len()];
    let mut rate = |n: usize| -> f64 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("a rayon pool");
        pool.install(|| {
            scene.cast_many_parallel(origins, dirs, T_MAX, &mut out);
            let mut secs: Vec<f64> = (0..frames)
                .map(|_| {
                    let start = Instant::now();
                    scene.cast_many_parallel(origins, dirs, T_MAX, &mut out);
                    start.elapsed().as_secs_f64()
                })
                .collect();
            secs.sort_by(f64::total_cmp);
            origins.len() as f64 / secs[secs.len() / 2] / 1e6
        })
    };
    let one = rate(1);
    let many = rate(threads);
    RayBench {
        scene: scene_name.to_string(),
        rays: origins.len(),
        hits: out.iter().filter(|h| h.is_some()).count(),
        mrays_per_s_1_thread: one,
        mrays_per_s_n_threads: many,
        threads,
        build_ms: scene.build_time().as_secs_f64() * 1e3,
    }
}

/// A UV sphere centred at the origin: `rings` bands from pole to pole (at least 2),
/// `segments` around (at least 3); `2 · segments · (rings - 1)` triangles, counter-clockwise
/// seen from outside. `uv_sphere(0.1, 125, 200)` has 49 600.
pub fn uv_sphere(radius: f32, rings: usize, segments: usize) -> TriangleMesh {
    let rings = rings.max(2);
    let segments = segments.max(3);
    let mut vertices = vec![Vector::new(0.0, 0.0, radius)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let r = f64::from(radius);
            vertices.push(Vector::new(
                (r * theta.sin() * phi.cos()) as f32,
                (r * theta.sin() * phi.sin()) as f32,
                (r * theta.cos()) as f32,
            ));
        }
    }
    vertices.push(Vector::new(0.0, 0.0, -radius));
    let south = (vertices.len() - 1) as u32;
    let at = |ring: usize, j: usize| (1 + (ring - 1) * segments + j % segments) as u32;
    let mut triangles = Vec::with_capacity(2 * segments * (rings - 1));
    for j in 0..segments {
        triangles.push([0, at(1, j), at(1, j + 1)]);
    }
    for ring in 1..rings - 1 {
        for j in 0..segments {
            let (a, b) = (at(ring, j), at(ring, j + 1));
            let (c, d) = (at(ring + 1, j), at(ring + 1, j + 1));
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    for j in 0..segments {
        triangles.push([at(rings - 1, j), south, at(rings - 1, j + 1)]);
    }
    TriangleMesh {
        vertices,
        triangles,
    }
}

/// Rays (origins, unit directions) through the pixel centres of a `width × height` pinhole
/// camera at `eye` looking at `target`, row-major from the top-left pixel; image x to the
/// right, y down, world z up (a camera looking straight down has image up = world +y).
/// `hfov_deg` is the horizontal field of view; pixels are square.
pub fn pinhole_rays(
    eye: Vector,
    target: Vector,
    width: usize,
    height: usize,
    hfov_deg: f32,
) -> (Vec<Vector>, Vec<Vector>) {
    let forward = (target - eye).normalize();
    let up = if forward.cross(Vector::Z).length() < 1e-6 {
        Vector::Y
    } else {
        Vector::Z
    };
    let right = forward.cross(up).normalize();
    let down = forward.cross(right);
    let f = 0.5 * width as f32 / (0.5 * hfov_deg.to_radians()).tan();
    let (cx, cy) = (0.5 * width as f32, 0.5 * height as f32);
    let mut dirs = Vec::with_capacity(width * height);
    for v in 0..height {
        for u in 0..width {
            let x = (u as f32 + 0.5 - cx) / f;
            let y = (v as f32 + 0.5 - cy) / f;
            dirs.push((forward + x * right + y * down).normalize());
        }
    }
    (vec![eye; width * height], dirs)
}

/// The table of every benchmark scene: a box of half extents [1, 1, 0.05] with its top at
/// z = 0.
pub fn table_shape() -> (SharedShape, Pose) {
    (
        SharedShape::cuboid(1.0, 1.0, 0.05),
        Pose::from_translation(Vector::new(0.0, 0.0, -0.05)),
    )
}

/// Where a camera `distance` away looks at `target` from `elevation_deg` above the
/// horizontal, from the -x side.
pub fn eye_at(target: Vector, distance: f32, elevation_deg: f32) -> Vector {
    let e = elevation_deg.to_radians();
    target + distance * Vector::new(-e.cos(), 0.0, e.sin())
}

/// Scene (a): a 49 600-triangle UV sphere (radius 0.1 m) resting on the table, seen from
/// 0.15 m from its centre at 30° elevation so that it covers every pixel of the 640×480
/// frame. Returns the scene and the frame's rays.
pub fn scene_a() -> (RayScene, Vec<Vector>, Vec<Vector>) {
    let radius = 0.1;
    let sphere = Arc::new(MeshBvh::build(&uv_sphere(radius, 125, 200)));
    let centre = Vector::new(0.0, 0.0, radius);
    let mut scene = RayScene::new();
    let (table, table_pose) = table_shape();
    scene.add_shape(&table, table_pose);
    scene.add_mesh(sphere, Pose::from_translation(centre));
    let eye = eye_at(centre, 0.15, 30.0);
    let (origins, dirs) = pinhole_rays(eye, centre, WIDTH, HEIGHT, HFOV_DEG);
    (scene, origins, dirs)
}

/// Scene (b): an object (the shipped `objects/mug_000`) on the table at its rest pose
/// `rest_pose(0, 0, 0)`, seen from 0.5 m at 30° above the table, looking at the centre of
/// its bounding box. Returns the scene and the frame's rays.
pub fn scene_b(object: &ObjectAsset) -> (RayScene, Vec<Vector>, Vec<Vector>) {
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    let mesh = Arc::new(MeshBvh::build(&object.mesh));
    let mut scene = RayScene::new();
    let (table, table_pose) = table_shape();
    scene.add_shape(&table, table_pose);
    scene.add_mesh(mesh, pose);
    let (lo, hi) = object.mesh.vertices.iter().fold(
        (
            Vector::splat(f32::INFINITY),
            Vector::splat(f32::NEG_INFINITY),
        ),
        |(lo, hi), v| {
            let w = pose.transform_point(*v);
            (lo.min(w), hi.max(w))
        },
    );
    let target = 0.5 * (lo + hi);
    let eye = eye_at(target, 0.5, 30.0);
    let (origins, dirs) = pinhole_rays(eye, target, WIDTH, HEIGHT, HFOV_DEG);
    (scene, origins, dirs)
}
