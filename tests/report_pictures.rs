//! Report pictures on a real render: the predicted heat map lands on the target where the
//! scores say, the glyph and caption are drawn, drawing stays fast, and the bar chart writes
//! through the public API. Set GRASPBED_PICTURE_DIR to keep the PNGs for a look.

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use common::{TempDir, temp_dir};
use graspbed::asset::{Affordance, ObjectAsset};
use graspbed::report::figure::chart::{Bar, BarGroup, write_bar_chart};
use graspbed::report::figure::picture::{
    GraspGlyph, HELD_COLOUR, PictureInput, grasp_picture, write_grasp_picture,
};
use graspbed::sensor::render::{MeshBvhCache, RenderScene};
use graspbed::sensor::{Camera, HitTarget};
use graspbed::sim::{SimParams, WorldBuilder};
use rapier3d::math::{Pose, Rotation, Vector};

/// The folder for a test's pictures and, when it is a temporary one, its guard, to be held
/// until the test ends. GRASPBED_PICTURE_DIR is the user's and is never deleted.
fn out_dir(name: &str) -> (PathBuf, Option<TempDir>) {
    match std::env::var_os("GRASPBED_PICTURE_DIR") {
        Some(d) => (PathBuf::from(d), None),
        None => {
            let temp = temp_dir(name);
            (temp.to_path_buf(), Some(temp))
        }
    }
}

fn object(name: &str) -> Arc<ObjectAsset> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("objects")
        .join(name);
    Arc::new(ObjectAsset::load(&path).unwrap())
}

#[test]
fn a_rendered_mug_gets_its_scores_painted_and_the_grasp_drawn_quickly() {
    let mug = object("mug_000");
    let bottle = object("bottle_000");
    let mut world = WorldBuilder::new(SimParams::default())
        .object(mug.clone(), mug.rest_pose(0.0, 0.0, 0.0))
        .object(bottle.clone(), bottle.rest_pose(0.05, 0.14, 0.0))
        .build();
    world.settle(0.5);
    let centre = world.object_pose(0).translation;
    let camera = Camera::default_view(centre, 320, 240).unwrap();
    let frame = RenderScene::of_world(&world, &MeshBvhCache::new())
        .render(&camera)
        .unwrap();
    let cloud = frame.object_cloud(0, &mug);
    assert!(cloud.len() > 2048, "{}", cloud.len());
    assert_eq!(cloud.labels.len(), cloud.len(), "the mug ships labels");
    // 2048 evenly strided points of the view's cloud, scored with the ground truth of the
    // mug's affordance that is most mixed in this view (the handle may face away): a
    // perfect model's prediction with both ends of the ramp in it.
    let mixed = |c: usize| {
        let high = cloud.labels.iter().filter(|l| l[c] > 0.9).count();
        let low = cloud.labels.iter().filter(|l| l[c] < 0.1).count();
        high.min(low)
    };
    let channel = Affordance::ALL
        .iter()
        .map(|a| a.channel())
        .max_by_key(|&c| (mixed(c), std::cmp::Reverse(c)))
        .unwrap();
    let scored: Vec<([f32; 3], f32)> = (0..2048)
        .map(|i| i * cloud.len() / 2048)
        .map(|i| (cloud.points[i], cloud.labels[i][channel]))
        .collect();
    let tcp = Pose::from_parts(
        centre + Vector::new(0.0, 0.0, 0.06),
        Rotation::from_rotation_x(std::f32::consts::PI),
    );
    let contacts = [
        (centre + Vector::new(0.0, 0.04, 0.02)).to_array(),
        (centre + Vector::new(0.0, -0.04, 0.02)).to_array(),
    ];
    let input = PictureInput {
        frame: &frame,
        target: 0,
        scored_points: &scored,
        grasp: Some(GraspGlyph {
            tcp,
            width: 0.085,
            finger_length: 0.05,
            held: true,
        }),
        contacts: &contacts,
        caption: "mug_000 / grasp: held",
    };

    // Median of a few draws, printed for the record (the assertion is loose: it catches an
    // O(pixels x points) lookup, not a slow machine).
    let mut times: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            let img = grasp_picture(&input);
            std::hint::black_box(&img);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    eprintln!(
        "grasp_picture 320x240, 2048 scored points: {:.2} ms (median of 7)",
        times[3] * 1e3
    );
    assert!(times[3] < 2.0, "{} s", times[3]);

    let (dir, _temp) = out_dir("picture");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mug_grasp.png");
    write_grasp_picture(&path, &input).unwrap();
    let decoded = image::open(&path).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (320, 240));
    let img = grasp_picture(&input);
    // Where the truth is high the pixel is yellow (red well above blue), where it is low,
    // purple (blue above red): a ratio, so shading does not matter.
    let labels = mug.labels.as_ref().unwrap();
    let (mut high, mut low, mut grey, mut target) = (Vec::new(), Vec::new(), 0, 0);
    for (i, hit) in frame.pixels.iter().enumerate() {
        let Some(hit) = hit else { continue };
        if hit.target != HitTarget::Object(0) {
            continue;
        }
        let [r, g, b] = img.get_pixel(i as u32 % 320, i as u32 / 320).0;
        if [r, g, b] == HELD_COLOUR || (r == g && g == b) {
            grey += usize::from(r == g && g == b);
            continue;
        }
        target += 1;
        let truth = labels.at_triangle(&mug.mesh, hit.triangle as usize, hit.barycentric)[channel];
        let ratio = f32::from(r) / (f32::from(b) + 1.0);
        if truth > 0.9 {
            high.push(ratio);
        } else if truth < 0.1 {
            low.push(ratio);
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    assert!(
        high.len() > 50 && low.len() > 50,
        "{} {}",
        high.len(),
        low.len()
    );
    assert!(
        mean(&high) > 3.0 && mean(&low) < 1.2,
        "{} {}",
        mean(&high),
        mean(&low)
    );
    // Every target pixel is near one of the 2048 samples of its own view: none is grey but
    // those under the caption band, the glyph's outline and the contact rings.
    assert!(grey * 20 < target, "{grey} grey of {target}");
}

#[test]
fn a_bar_chart_writes_through_the_public_api() {
    let (dir, _temp) = out_dir("chart");
    std::fs::create_dir_all(&dir).unwrap();
    let bar = |series: &str, value: f64, half: f64| Bar {
        series: series.into(),
        value,
        lo: value - half,
        hi: value + half,
    };
    let groups: Vec<BarGroup> = [
        ("mug_handle", [0.82, 0.55, 0.31]),
        ("knife_blade_avoidance", [0.64, 0.48, 0.22]),
        ("bottle_in_clutter", [0.71, 0.66, 0.40]),
        ("scissors", [0.35, 0.30, 0.12]),
    ]
    .iter()
    .map(|(label, v)| BarGroup {
        label: label.to_string(),
        bars: vec![
            bar("affordance / oracle", v[0], 0.06),
            bar("affordance / model", v[1], 0.08),
            bar("random", v[2], 0.07),
        ],
    })
    .collect();
    let path = dir.join("success.png");
    write_bar_chart(&path, "Grasp success by scenario", "success rate", &groups).unwrap();
    let img = image::open(&path).unwrap();
    assert_eq!(img.width(), 1000);
    assert!((520..=640).contains(&img.height()), "{}", img.height());
    let err = write_bar_chart(&dir.join("empty.png"), "t", "y", &[]).unwrap_err();
    assert!(err.to_string().contains("empty.png"), "{err}");
}
