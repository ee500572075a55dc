//! Checks every family against the asset contract: closed oriented manifold components,
//! resting on z = 0 in a statically stable pose, labels of its class present and soft, sizes
//! and masses in real-world ranges, and byte-for-byte determinism.

use std::collections::HashMap;

use super::*;
use crate::asset::label::Affordance;

/// Instances checked per family (the shipped set uses three; more catches rare parameters).
const INSTANCES: u32 = 6;

/// Real-world ranges of a family: (category, largest extent in metres, mass in kg).
type Expectation = (Category, (f32, f32), (f32, f32));

const EXPECT: &[Expectation] = &[
    (Category::Mug, (0.09, 0.16), (0.25, 0.4)),
    (Category::Bottle, (0.18, 0.28), (0.2, 0.5)),
    (Category::Bowl, (0.11, 0.2), (0.15, 0.6)),
    (Category::Vase, (0.14, 0.32), (0.3, 1.5)),
    (Category::Knife, (0.18, 0.28), (0.06, 0.15)),
    (Category::Scissors, (0.12, 0.22), (0.04, 0.15)),
    (Category::Hat, (0.22, 0.38), (0.06, 0.25)),
    (Category::Earphone, (0.14, 0.26), (0.15, 0.35)),
    (Category::Bag, (0.2, 0.46), (0.3, 0.9)),
    (Category::Faucet, (0.12, 0.3), (0.4, 1.0)),
    (Category::TrashCan, (0.25, 0.72), (0.5, 1.6)),
];

fn expect(category: Category) -> ((f32, f32), (f32, f32)) {
    let row = EXPECT
        .iter()
        .find(|e| e.0 == category)
        .expect("expectation row");
    (row.1, row.2)
}

fn v3(m: &PlyMesh, i: u32) -> [f64; 3] {
    m.vertices[i as usize].map(f64::from)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Every directed edge once, its reverse once: closed, consistently oriented, 2-manifold.
fn assert_closed_manifold(name: &str, m: &PlyMesh) {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &m.triangles {
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "{name}: repeated index"
        );
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
        let area = 0.5
            * dot(
                cross(sub(v3(m, t[1]), v3(m, t[0])), sub(v3(m, t[2]), v3(m, t[0]))),
                cross(sub(v3(m, t[1]), v3(m, t[0])), sub(v3(m, t[2]), v3(m, t[0]))),
            )
            .sqrt();
        assert!(
            area > 1e-11,
            "{name}: degenerate triangle {t:?} area {area}"
        );
    }
    for (&(a, b), &count) in &directed {
        assert_eq!(count, 1, "{name}: edge {a}->{b} used {count} times");
        assert_eq!(
            directed.get(&(b, a)),
            Some(&1),
            "{name}: edge {a}-{b} is a border"
        );
    }
    let used: std::collections::HashSet<u32> = m.triangles.iter().flatten().copied().collect();
    assert_eq!(used.len(), m.vertices.len(), "{name}: unused vertices");
}

/// Triangle sets of the connected components.
fn components(m: &PlyMesh) -> Vec<Vec<[u32; 3]>> {
    let mut parent: Vec<u32> = (0..m.vertices.len() as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    for t in &m.triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            parent[a as usize] = b;
        }
    }
    let mut groups: Vec<(u32, Vec<[u32; 3]>)> = Vec::new();
    for t in &m.triangles {
        let root = find(&mut parent, t[0]);
        match groups.iter_mut().find(|(r, _)| *r == root) {
            Some((_, g)) => g.push(*t),
            None => groups.push((root, vec![*t])),
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}

fn volume_and_centroid(m: &PlyMesh, tris: &[[u32; 3]]) -> (f64, [f64; 3]) {
    let (mut vol, mut c) = (0.0, [0.0; 3]);
    for t in tris {
        let [a, b, d] = t.map(|i| v3(m, i));
        let v = dot(a, cross(b, d)) / 6.0;
        vol += v;
        for k in 0..3 {
            c[k] += v * (a[k] + b[k] + d[k]) / 4.0;
        }
    }
    (vol, c.map(|x| x / vol))
}

fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Distance of `p` inside the convex polygon (negative outside).
fn depth_inside(hull: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = hull.len();
    (0..n)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = (ex * ex + ey * ey).sqrt();
            (ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / len
        })
        .fold(f64::INFINITY, f64::min)
}

fn check_object(o: &GeneratedObject) {
    let name = &o.name;
    let m = &o.mesh;
    let tris = m.triangles.len();
    assert!((1000..=8000).contains(&tris), "{name}: {tris} triangles");
    assert!(
        m.vertices.iter().flatten().all(|c| c.is_finite()),
        "{name}: NaN"
    );
    assert_closed_manifold(name, m);
    for (k, comp) in components(m).iter().enumerate() {
        let (vol, _) = volume_and_centroid(m, comp);
        assert!(vol > 1e-8, "{name}: component {k} has volume {vol}");
    }

    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in &m.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    assert!(lo[2].abs() <= 1e-6, "{name}: min z {}", lo[2]);
    assert!(
        (lo[0] + hi[0]).abs() < 1e-3 && (lo[1] + hi[1]).abs() < 1e-3,
        "{name}: not centred"
    );
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max);
    let ((e_lo, e_hi), (m_lo, m_hi)) = expect(o.category);
    assert!(
        extent >= e_lo && extent <= e_hi,
        "{name}: largest extent {extent}"
    );
    assert!(
        o.mass_kg >= m_lo && o.mass_kg <= m_hi,
        "{name}: mass {}",
        o.mass_kg
    );
    assert!(
        (0.6..=1.0).contains(&o.friction),
        "{name}: friction {}",
        o.friction
    );

    let mut expected: Vec<Affordance> = o.category.affordances().to_vec();
    expected.sort_by_key(|a| a.channel());
    let names: Vec<&str> = m
        .vertex_properties
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(
        names,
        expected.iter().map(|a| a.name()).collect::<Vec<_>>(),
        "{name}"
    );
    for (label, values) in &m.vertex_properties {
        assert_eq!(values.len(), m.vertices.len());
        assert!(
            values.iter().all(|v| (0.0..=1.0).contains(v)),
            "{name}/{label}: out of [0,1]"
        );
        let inside = values.iter().filter(|&&v| v >= 0.5).count();
        assert!(
            inside >= 10,
            "{name}/{label}: only {inside} vertices >= 0.5"
        );
        let soft = values.iter().filter(|&&v| v > 0.0 && v < 1.0).count();
        assert!(soft > 0, "{name}/{label}: labels are not soft");
    }

    // Statically stable: the centre of mass projects inside the contact patch on z = 0.
    let (_, com) = volume_and_centroid(m, &m.triangles);
    let contact: Vec<[f64; 2]> = m
        .vertices
        .iter()
        .filter(|v| v[2] <= 1e-5)
        .map(|v| [f64::from(v[0]), f64::from(v[1])])
        .collect();
    let hull = convex_hull(contact);
    assert!(hull.len() >= 3, "{name}: rests on {} points", hull.len());
    let depth = depth_inside(&hull, [com[0], com[1]]);
    assert!(
        depth > 0.004,
        "{name}: centre of mass {depth} m inside its support"
    );
}

#[test]
fn every_family_meets_the_asset_contract() {
    assert!(CATEGORIES.len() >= 10);
    // GRASPBED_FAMILY=mug narrows the check to one family while working on it.
    let only = std::env::var("GRASPBED_FAMILY").ok();
    let jobs: Vec<(Category, u32)> = CATEGORIES
        .iter()
        .filter(|c| only.as_deref().is_none_or(|o| o == c.name()))
        .flat_map(|&c| (0..INSTANCES).map(move |i| (c, i)))
        .collect();
    jobs.par_iter()
        .for_each(|&(c, i)| check_object(&generate_instance(c, i, 7)));
}

#[test]
fn generation_is_deterministic_and_seeded() {
    CATEGORIES.par_iter().for_each(|&c| {
        let a = generate_instance(c, 1, 42);
        let b = generate_instance(c, 1, 42);
        assert_eq!(
            ply::encode_binary_ply(&a.mesh),
            ply::encode_binary_ply(&b.mesh)
        );
        assert_eq!(object_toml(&a, 42), object_toml(&b, 42));
        let other = generate_instance(c, 1, 43);
        assert_ne!(
            ply::encode_binary_ply(&a.mesh),
            ply::encode_binary_ply(&other.mesh)
        );
        let next = generate_instance(c, 2, 42);
        assert_ne!(a.parameters, next.parameters);
    });
}

#[test]
fn toml_has_the_loader_fields() {
    let o = generate_instance(Category::Mug, 0, 7);
    let text = object_toml(&o, 7);
    let mut lines = text.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("# generated by `graspbed objects generate --seed 7`: height=")
    );
    assert_eq!(lines.next(), Some("name = \"mug_000\""));
    assert_eq!(lines.next(), Some("category = \"mug\""));
    assert_eq!(lines.next(), Some("mesh = \"mesh.ply\""));
    assert_eq!(lines.next(), Some("scale = 1.0"));
    assert_eq!(lines.next(), Some(format!("mass = {}", o.mass_kg).as_str()));
    assert_eq!(
        lines.next(),
        Some(format!("friction = {}", o.friction).as_str())
    );
    assert_eq!(lines.next(), None);
    assert!(!format!("{}", o.mass_kg).contains("0000"));
    assert_eq!(short_float(0.0950), "0.095");
    assert_eq!(short_float(2.0), "2");
}

#[test]
fn generate_all_writes_every_folder() {
    let out = std::env::temp_dir().join(format!("graspbed-generate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let folders = generate_all(&out, 3, 1).unwrap();
    assert_eq!(folders.len(), CATEGORIES.len());
    for (folder, &c) in folders.iter().zip(CATEGORIES) {
        assert_eq!(folder, &out.join(format!("{}_000", c.name())));
        let mesh = ply::read_ply(&folder.join("mesh.ply")).unwrap();
        assert_eq!(mesh, generate_instance(c, 0, 3).mesh);
        let text = std::fs::read_to_string(folder.join("object.toml")).unwrap();
        assert!(text.contains(&format!("category = \"{}\"", c.name())));
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn categories_without_a_family_are_an_error() {
    let err = try_generate_instance(Category::Bed, 0, 7).unwrap_err();
    assert!(err.to_string().contains("bed"));
}

/// The committed `objects/` folder is exactly what the generator produces: a change to any
/// family must come with regenerated assets (objects made by hand or other tools are skipped).
#[test]
fn shipped_objects_match_the_generator() {
    // cargo runs unit tests from the package root.
    let root = Path::new("objects");
    let Ok(entries) = std::fs::read_dir(root) else {
        return;
    };
    let folders: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    folders.par_iter().for_each(|folder| {
        let name = folder
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        let Ok(text) = std::fs::read_to_string(folder.join("object.toml")) else {
            return;
        };
        let prefix = "# generated by `graspbed objects generate --seed ";
        let Some(seed) = text
            .strip_prefix(prefix)
            .and_then(|rest| rest.split('`').next())
            .and_then(|s| s.parse::<u64>().ok())
        else {
            return;
        };
        let (category, index) = name.rsplit_once('_').expect("generated folder name");
        let category = Category::parse(category).expect("generated category");
        let index: u32 = index.parse().expect("generated index");
        let object = generate_instance(category, index, seed);
        let hint = "regenerate: graspbed objects generate --out objects --seed 7 --per-category 3";
        assert!(
            std::fs::read(folder.join("mesh.ply")).unwrap() == ply::encode_binary_ply(&object.mesh),
            "{name}/mesh.ply is stale; {hint}"
        );
        assert_eq!(
            text,
            object_toml(&object, seed),
            "{name}/object.toml is stale; {hint}"
        );
    });
}
