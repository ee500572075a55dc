//! The shipped objects: every one loads, carries the labels of its class and rests stably on
//! the table in its rest pose; knives and scissors are steel with plastic handles.

mod common;

use std::sync::Arc;

use common::{repo, temp_dir};
use graspbed::asset::ObjectAsset;
use graspbed::sim::{SimParams, WorldBuilder};
use rayon::prelude::*;

fn shipped_objects() -> Vec<std::path::PathBuf> {
    let mut dirs: Vec<_> = std::fs::read_dir(repo("objects"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("object.toml").is_file())
        .collect();
    dirs.sort();
    dirs
}

#[test]
fn at_least_three_instances_of_ten_categories_are_shipped() {
    let mut per_category = std::collections::BTreeMap::new();
    for dir in shipped_objects() {
        let o = ObjectAsset::load(&dir).unwrap();
        *per_category
            .entry(o.category.expect("shipped objects name their class"))
            .or_insert(0) += 1;
    }
    assert!(per_category.len() >= 10, "{per_category:?}");
    assert!(per_category.values().all(|&n| n >= 3), "{per_category:?}");
}

#[test]
fn every_shipped_object_has_its_class_labels_and_rests_stably() {
    shipped_objects().par_iter().for_each(|dir| {
        let o = Arc::new(ObjectAsset::load(dir).unwrap_or_else(|e| panic!("{e}")));
        let category = o.category.unwrap();
        let labels = o
            .labels
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no labels", o.name));
        for a in category.affordances() {
            assert!(labels.present.contains(a), "{}: no {a} label", o.name);
            assert!(
                labels.scores.iter().any(|s| s[a.channel()] >= 0.5),
                "{}: no vertex in the {a} region",
                o.name
            );
        }
        assert!(o.stats.watertight, "{}", o.name);
        let rest = o.rest_pose(0.0, 0.0, 0.0);
        let mut world = WorldBuilder::new(SimParams::default())
            .object(o.clone(), rest)
            .build();
        // Some objects keep rocking by a fraction of a degree on their convex hulls; what
        // matters is that none tips over or sinks.
        world.settle(2.0);
        let end = world.object_pose(0);
        let sink = rest.translation.z - end.translation.z;
        let tilt = (rest.rotation.inverse() * end.rotation)
            .to_axis_angle()
            .1
            .to_degrees();
        assert!(sink.abs() < 0.005, "{} moved {sink} m vertically", o.name);
        assert!(
            tilt < 5.0,
            "{} tipped over by {tilt} degrees: its rest pose is not stable",
            o.name
        );
    });
}

/// The knife's object.toml with `edit` applied, beside a copy of its mesh.
fn knife_with(edit: impl Fn(&str) -> String) -> common::TempDir {
    let dir = temp_dir("knife");
    let src = repo("objects/knife_000");
    std::fs::copy(src.join("mesh.ply"), dir.join("mesh.ply")).unwrap();
    let text = std::fs::read_to_string(src.join("object.toml")).unwrap();
    std::fs::write(dir.join("object.toml"), edit(&text)).unwrap();
    dir
}

#[test]
fn a_steel_blade_moves_the_knifes_centre_of_mass_to_its_bolster() {
    let knife = ObjectAsset::load(&repo("objects/knife_000")).unwrap();
    let uniform_dir = knife_with(|t| t[..t.find("density = ").unwrap()].to_string());
    let uniform = ObjectAsset::load(&uniform_dir).unwrap();
    assert_eq!(knife.mass(), uniform.mass(), "the same total");
    // The handle spans x in [-0.124, -0.011], the blade [-0.005, 0.124]. At one density the
    // bulky handle puts the centre of mass in its middle; steel (7800) against plastic
    // (1100) moves it to the bolster, where a real knife balances.
    let (x, x_uniform) = (
        knife.mass_properties.local_com.x,
        uniform.mass_properties.local_com.x,
    );
    assert!(x_uniform < -0.04, "uniform: {x_uniform}");
    assert!(x > -0.025 && x < 0.0, "steel and plastic: {x}");
}

#[test]
fn part_densities_are_checked() {
    let cases: [(&str, &[&str]); 5] = [
        (
            "\n[part_density]\nhandel = 1100.0\n",
            &["part_density.handel", "not an affordance label"],
        ),
        (
            "\n[part_density]\ngrasp = -1.0\n",
            &["part_density.grasp", "positive"],
        ),
        (
            "\n[part_density]\ngrasp = \"heavy\"\n",
            &["object.toml", "line", "heavy"],
        ),
        ("density = 900.0\n", &["'mass', 'density'", "not both"]),
        (
            "density = -1.0\n[part_density]\ngrasp = 1100.0\n",
            &["'density'", "positive"],
        ),
    ];
    for (tail, says) in cases {
        let dir = knife_with(|t| format!("{}{tail}", &t[..t.find("density = ").unwrap()]));
        let e = ObjectAsset::load(&dir).unwrap_err().to_string();
        for s in says {
            assert!(e.contains(s), "`{e}` should mention `{s}`");
        }
    }
    // Parts are found by their labels: an object without any cannot have part densities.
    let dir = temp_dir("unlabelled");
    std::fs::copy(
        repo("objects/props/knife_rack/mesh.ply"),
        dir.join("mesh.ply"),
    )
    .unwrap();
    std::fs::write(
        dir.join("object.toml"),
        "mesh = \"mesh.ply\"\n[part_density]\ngrasp = 1100.0\n",
    )
    .unwrap();
    let e = ObjectAsset::load(&dir).unwrap_err().to_string();
    assert!(e.contains("needs affordance labels"), "{e}");
}

/// A binary STL of a scanned pot, as scanners and photogrammetry leave them: open at the top,
/// every triangle with its own three vertices, noise on the wall, some degenerate triangles
/// (a repeated corner) and some non-manifold fins (a third triangle on an edge); about 200k
/// triangles.
fn write_scan_like_stl(path: &std::path::Path) -> usize {
    use std::f32::consts::TAU;
    let (r, h, nu, nv, rings) = (0.04f32, 0.08f32, 300usize, 160usize, 150usize);
    let mut state = 12345u64;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 4e-4
    };
    let wall: Vec<Vec<[f32; 3]>> = (0..=nv)
        .map(|v| {
            (0..nu)
                .map(|u| {
                    let a = TAU * u as f32 / nu as f32;
                    let rr = r * (1.0 + 0.01 * (7.0 * a).sin());
                    [
                        rr * a.cos() + noise(),
                        rr * a.sin() + noise(),
                        h * v as f32 / nv as f32,
                    ]
                })
                .collect()
        })
        .collect();
    let mut tris: Vec<[[f32; 3]; 3]> = Vec::new();
    for v in 0..nv {
        for u in 0..nu {
            let (a, b) = (wall[v][u], wall[v][(u + 1) % nu]);
            let (c, d) = (wall[v + 1][(u + 1) % nu], wall[v + 1][u]);
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    for ring in 0..rings {
        let (r0, r1) = (
            r * ring as f32 / rings as f32,
            r * (ring + 1) as f32 / rings as f32,
        );
        for u in 0..nu {
            let (a0, a1) = (TAU * u as f32 / nu as f32, TAU * (u + 1) as f32 / nu as f32);
            let q = |rr: f32, a: f32| [rr * a.cos(), rr * a.sin(), 0.0];
            tris.push([q(r0, a0), q(r1, a1), q(r1, a0)]);
            if ring > 0 {
                tris.push([q(r0, a0), q(r0, a1), q(r1, a1)]);
            }
        }
    }
    for i in 0..500 {
        let t = tris[i * 7];
        tris.push([t[0], t[0], t[1]]);
        tris.push([t[0], t[1], [t[0][0], t[0][1], t[0][2] + 0.003]]);
    }
    let mut bytes = vec![0u8; 80];
    bytes.extend((tris.len() as u32).to_le_bytes());
    for t in &tris {
        bytes.extend([0u8; 12]);
        for v in t {
            for c in v {
                bytes.extend(c.to_le_bytes());
            }
        }
        bytes.extend([0u8; 2]);
    }
    std::fs::write(path, bytes).unwrap();
    tris.len()
}

#[test]
fn a_200k_triangle_open_scan_loads_and_a_top_down_grasp_runs_to_an_outcome() {
    use graspbed::asset::object::ObjectOptions;
    use graspbed::grasp::{TrialConfig, run_trial};
    let dir = temp_dir("scan");
    let stl = dir.join("pot.stl");
    let n = write_scan_like_stl(&stl);
    assert!(n >= 185_000, "{n} triangles");
    let loaded = graspbed::asset::TriangleMesh::load(&stl, [1.0; 3])
        .unwrap()
        .mesh;
    let options = ObjectOptions {
        cache_dir: Some(dir.join("cache")),
        ..ObjectOptions::default()
    };
    let cold = ObjectAsset::from_mesh("pot", loaded.clone(), &options).unwrap();
    assert!(!cold.stats.watertight && cold.stats.boundary_edges > 0);
    assert!(
        cold.stats.non_manifold_edges > 0,
        "the fins are non-manifold"
    );
    assert!(cold.hull_count >= 1 && cold.mass_properties.mass() > 0.0);
    // Rendering keeps the exact surface: every scanned triangle is still there (only the
    // degenerate ones may go).
    assert!(
        cold.mesh.triangles.len() >= n - 500,
        "{}",
        cold.mesh.triangles.len()
    );
    // The decomposition is cached: a second load reads the same hulls.
    assert!(std::fs::read_dir(dir.join("cache")).unwrap().count() > 0);
    let warm = ObjectAsset::from_mesh("pot", loaded, &options).unwrap();
    assert_eq!(warm.hull_count, cold.hull_count);
    // A top-down pinch of the wall, closing across it.
    let gripper = common::gripper("franka_like");
    let object = Arc::new(cold);
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    let grasp = common::top_down(0.04, 0.0, 0.07, std::f32::consts::FRAC_PI_2);
    let outcome = run_trial(
        &gripper,
        &[(object, pose)],
        0,
        &grasp,
        &TrialConfig::default(),
        1,
    );
    assert!(
        outcome.steps > 0 && outcome.lift_m.is_finite(),
        "{outcome:?}"
    );
}
