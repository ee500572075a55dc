//! The depth camera end to end: analytic depths, labels that follow the parts of an object,
//! fused views, and rendering that does not depend on the thread count.

mod common;

use std::sync::Arc;

use common::temp_dir;
use graspbed::asset::ply::{PlyMesh, write_binary_ply};
use graspbed::asset::{ObjectAsset, TriangleMesh};
use graspbed::sensor::render::{MeshBvhCache, RenderScene};
use graspbed::sensor::sampling::SamplingMethod;
use graspbed::sensor::{CameraBuilder, HitTarget, PointCloud};
use graspbed::sim::{SimParams, WorldBuilder};
use rapier3d::math::Vector;

/// A 10 cm x 4 cm x 4 cm bar made of two boxes, left (x < 0) labelled `grasp` = 1 and right
/// labelled `cut` = 1, written as a PLY object folder. The asset holds everything it read, so
/// the folder goes once it is loaded.
fn two_part_object() -> Arc<ObjectAsset> {
    let dir = temp_dir("two-part");
    let mut mesh = PlyMesh {
        vertices: Vec::new(),
        triangles: Vec::new(),
        vertex_properties: vec![("grasp".into(), Vec::new()), ("cut".into(), Vec::new())],
    };
    for (centre_x, grasp) in [(-0.025f32, 1.0f32), (0.025, 0.0)] {
        let part = TriangleMesh::cuboid([0.025, 0.02, 0.02]);
        let base = mesh.vertices.len() as u32;
        for v in &part.vertices {
            mesh.vertices.push([v.x + centre_x, v.y, v.z + 0.02]);
            mesh.vertex_properties[0].1.push(grasp);
            mesh.vertex_properties[1].1.push(1.0 - grasp);
        }
        mesh.triangles
            .extend(part.triangles.iter().map(|t| t.map(|k| k + base)));
    }
    write_binary_ply(&dir.join("mesh.ply"), &mesh).unwrap();
    std::fs::write(
        dir.join("object.toml"),
        "name = \"two_part\"\ncategory = \"knife\"\nmesh = \"mesh.ply\"\nmass = 0.2\n",
    )
    .unwrap();
    Arc::new(ObjectAsset::load(&dir).unwrap())
}

#[test]
fn a_top_down_view_sees_the_box_top_at_its_analytic_depth_and_labels_follow_the_parts() {
    let object = two_part_object();
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    let mut world = WorldBuilder::new(SimParams::default())
        .object(object.clone(), pose)
        .build();
    world.settle(0.5);
    let top = world.object_pose(0).translation.z + 0.04;
    let eye = Vector::new(0.0, 0.0, 0.5);
    let camera = CameraBuilder::new(160, 120)
        .look_at(eye, Vector::ZERO, Vector::Y)
        .build()
        .unwrap();
    let cache = MeshBvhCache::new();
    let frame = RenderScene::of_world(&world, &cache)
        .render(&camera)
        .unwrap();
    let centre = frame.pixels[60 * 160 + 80].expect("the centre pixel sees the bar");
    assert_eq!(centre.target, HitTarget::Object(0));
    // The pixel's ray is slightly off axis: compare z-depth with the plane's analytic depth.
    assert!(
        (centre.depth - (0.5 - top)).abs() < 1e-5,
        "{} vs {}",
        centre.depth,
        0.5 - top
    );
    let corner = frame.pixels[0].expect("the table fills the corners");
    assert_eq!(corner.target, HitTarget::Table);
    assert!((corner.depth - 0.5).abs() < 1e-5);

    let cloud = frame.object_cloud(0, &object);
    assert!(cloud.len() > 250, "{}", cloud.len());
    let x_mesh = |p: &[f32; 3]| {
        world
            .object_pose(0)
            .inverse_transform_point(Vector::from(*p))
            .x
    };
    let (mut left, mut right) = (0, 0);
    for (p, l) in cloud.points.iter().zip(&cloud.labels) {
        let x = x_mesh(p);
        if x < -0.002 {
            assert!(
                l[0] >= 0.5 && l[16] < 0.5,
                "a left point is grasp, not cut: {l:?}"
            );
            left += 1;
        } else if x > 0.002 {
            assert!(
                l[0] < 0.5 && l[16] >= 0.5,
                "a right point is cut, not grasp: {l:?}"
            );
            right += 1;
        }
    }
    assert!(left > 100 && right > 100, "{left} {right}");
}

#[test]
fn fused_views_cover_more_and_rendering_ignores_the_thread_count() {
    let object = Arc::new(
        ObjectAsset::load(
            &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("objects/mug_000"),
        )
        .unwrap(),
    );
    let mut world = WorldBuilder::new(SimParams::default())
        .object(object.clone(), object.rest_pose(0.0, 0.0, 0.0))
        .build();
    world.settle(0.5);
    let cache = MeshBvhCache::new();
    let scene = RenderScene::of_world(&world, &cache);
    let target = Vector::new(0.0, 0.0, 0.05);
    let view = |x: f32, y: f32| {
        CameraBuilder::new(200, 150)
            .look_at(Vector::new(x, y, 0.3), target, Vector::Z)
            .build()
            .unwrap()
    };
    let render_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| scene.render(&view(-0.4, 0.0)).unwrap())
    };
    let (a, b) = (render_on(1), render_on(2));
    assert_eq!(a.pixels, b.pixels);
    let front = a.object_cloud(0, &object);
    let back = scene
        .render(&view(0.4, 0.1))
        .unwrap()
        .object_cloud(0, &object);
    let fused = PointCloud::fuse(&[front.clone(), back.clone()]);
    assert_eq!(fused.len(), front.len() + back.len());
    assert_eq!(fused.labels.len(), fused.len());
    // The far side of the mug (its handle at +x) is seen only from behind.
    let handle = |c: &PointCloud| c.labels.iter().filter(|l| l[0] >= 0.5).count();
    assert!(handle(&back) > handle(&front));
    let sampled = fused.sample(1024, SamplingMethod::Farthest, 0);
    assert_eq!(sampled.len(), 1024);
}

/// The noisy render around the objects is a window of the full image: every pixel, point
/// and noise draw equals the full frame's (masked to the objects' neighbourhood), and the
/// full frame holds nothing outside the window. Two objects at opposite corners make the
/// window span both.
#[test]
fn the_noisy_window_around_the_objects_is_exactly_the_full_noisy_frame() {
    use graspbed::sensor::DepthNoise;
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mug = Arc::new(ObjectAsset::load(&root.join("objects/mug_000")).unwrap());
    let bar = two_part_object();
    let mut world = WorldBuilder::new(SimParams::default())
        .object(mug.clone(), mug.rest_pose(-0.06, 0.05, 0.3))
        .object(bar.clone(), bar.rest_pose(0.08, -0.06, 1.1))
        .build();
    world.settle(0.5);
    let cache = MeshBvhCache::new();
    let scene = RenderScene::of_world(&world, &cache);
    // A principal point off the pixel grid, as a calibrated camera has.
    let camera = CameraBuilder::new(240, 180)
        .focal(230.0, 231.5, 118.37, 91.71)
        .look_at(Vector::new(-0.45, -0.1, 0.4), Vector::ZERO, Vector::Z)
        .build()
        .unwrap();
    let is_object = |t: HitTarget| matches!(t, HitTarget::Object(_));
    for noise in ["none", "gaussian", "kinect"] {
        let noise = DepthNoise::preset(noise).unwrap();
        let near = scene
            .render_noisy_near(&camera, &noise, 7, is_object)
            .unwrap();
        let full = scene.render(&camera).unwrap();
        let needed = full.neighbourhood(3, is_object);
        let mut masked = full.clone();
        masked.mask(&needed);
        let expected = noise.apply_window(
            &masked,
            0,
            7,
            &|from, f| scene.shadow_mask(from, f),
            Some(&needed),
        );
        let k = near.camera.intrinsics;
        let (u0, v0) = (
            (camera.intrinsics.cx - k.cx).round() as usize,
            (camera.intrinsics.cy - k.cy).round() as usize,
        );
        assert!(
            k.width < camera.intrinsics.width && k.height < camera.intrinsics.height,
            "the window is smaller than the image: {k:?}"
        );
        let w = camera.intrinsics.width as usize;
        let mut inside = 0;
        for (i, p) in expected.pixels.iter().enumerate() {
            let (u, v) = (i % w, i / w);
            let in_window = (u0..u0 + k.width as usize).contains(&u)
                && (v0..v0 + k.height as usize).contains(&v);
            if in_window {
                let j = (v - v0) * k.width as usize + (u - u0);
                assert_eq!(near.pixels[j], *p, "pixel ({u}, {v}) with {}", noise.name());
                inside += p.is_some() as usize;
            } else {
                assert!(
                    p.is_none(),
                    "pixel ({u}, {v}) outside the window has a return"
                );
            }
        }
        for o in 0..2 {
            assert!(near.object_pixel_count(o) > 50, "object {o} is in view");
        }
        assert!(inside > 500, "{inside}");
    }
}
