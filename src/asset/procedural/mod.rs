//! Procedural object families with affordance labels: mugs, bottles, bowls, vases, knives,
//! scissors, hats, earphones, bags, faucets and trash cans, each a parametric family whose
//! instances are drawn from a seeded RNG.
//!
//! Every instance is a closed, consistently oriented triangle mesh (possibly several
//! overlapping closed components, e.g. a mug body and its handle) in metres, z up, resting in
//! a statically stable pose on z = 0 and centred on its bounding box in x and y. Its vertices
//! carry one soft score per label of its class in 3D AffordanceNet's class table
//! ([`Category::affordances`]): 1 on the part, falling smoothly to 0 within 8 mm along the
//! surface (and across the junction where a handle meets its body), so a vertex is "in the
//! region" (score >= 0.5) up to 4 mm beyond the part.
//!
//! Generation is pure: an instance depends only on (seed, category, index), through a ChaCha8
//! stream keyed by a SHA-256 of the three, and all geometry uses platform-independent
//! arithmetic (see `math`), so the bytes of every file are the same on every machine and the
//! shipped `objects/` folder can be regenerated exactly:
//! `graspbed objects generate --out objects --seed 7 --per-category 3`.
//!
//! | family | rests | labels (part) |
//! |---|---|---|
//! | mug | upright | contain (cavity, rim), pourable (lip), wrap_grasp (outer wall), grasp (handle) |
//! | bottle (solid) | upright | openable (cap), pourable (neck, cap), contain (body, shoulder), wrap_grasp (body), grasp (upper body to neck) |
//! | bowl | upright | contain (inside), wrap_grasp (outside), pourable (lip) |
//! | vase | upright | contain (inside), wrap_grasp (outer body, neck), pourable (lip) |
//! | knife | flat | grasp (handle), cut (edge band), stab (tip) |
//! | scissors | flat, slightly open | grasp (loops, shanks), cut (inner edges), stab (tips) |
//! | hat | on the brim | grasp (brim), wear (inside of the crown) |
//! | earphone (over-ear) | on the cups | grasp (headband), listen (cushions, ear-facing faces) |
//! | bag (tote) | upright | grasp, lift (straps), contain (inside), openable (top opening) |
//! | faucet | on its deck plate | openable (lever, hub), grasp (lever, hub, spout) |
//! | trash_can | upright, lid open | contain (inside), pourable (rim), openable (lid, hinge) |
//!
//! Categorical parameters are recorded as numbers in [`GeneratedObject::parameters`]:
//! mug `handle_shape` 0 ring, 1 D-shape, 2 angular; knife `blade_shape` 0 chef, 1 utility,
//! 2 santoku; scissors `tip_shape` 0 pointed, 1 blunt and `loop_shape` 0 round, 1 one oval;
//! bag `strap_shape` 0 arch, 1 trapezoid; faucet `spout_shape` 0 straight, 1 gooseneck and
//! `lever_position` 0 top, 1 side (goosenecks always take a side lever); trash_can
//! `cross_section` 0 round, 1 rounded rectangle. Choices are stratified over the index, so
//! any n consecutive instances of a family show each of its n variants.

mod math;
mod mesh;
mod profile;
mod shapes;
mod vessel;

mod bag;
mod bottle;
mod bowl;
mod earphone;
mod faucet;
mod hat;
mod knife;
mod mug;
mod scissors;
mod trash_can;
mod vase;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::asset::density::PartDensity;
use crate::asset::label::Category;
use crate::asset::ply::{self, PlyError, PlyMesh};

/// One generated object instance, ready to be written as an object folder.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedObject {
    /// Folder and asset name, `<category>_<index:03>` (e.g. `mug_000`).
    pub name: String,
    /// The object's class.
    pub category: Category,
    /// The mesh; `vertex_properties` holds one score channel per label of the category, named
    /// by [`Affordance::name`](crate::asset::label::Affordance::name), in the benchmark's
    /// channel order.
    pub mesh: PlyMesh,
    /// Mass in kilograms, rounded to grams.
    pub mass_kg: f32,
    /// Coulomb friction coefficient, rounded to hundredths.
    pub friction: f32,
    /// Densities by labelled part (`[part_density]`), for objects of more than one material.
    pub part_density: Option<PartDensity>,
    /// The sampled family parameters (SI units; categorical choices as codes), in sampling
    /// order, for the comment at the top of `object.toml`.
    pub parameters: Vec<(String, f32)>,
}

/// The generated families, in the order [`generate_all`] writes them.
pub const CATEGORIES: &[Category] = &[
    Category::Mug,
    Category::Bottle,
    Category::Bowl,
    Category::Vase,
    Category::Knife,
    Category::Scissors,
    Category::Hat,
    Category::Earphone,
    Category::Bag,
    Category::Faucet,
    Category::TrashCan,
];

/// What went wrong writing generated objects.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// A category without a generator was requested.
    #[error("no procedural family for category `{0}` (families: {list})", list = family_list())]
    UnknownFamily(Category),
    /// A folder or file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder or file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A mesh could not be written.
    #[error(transparent)]
    Ply(#[from] PlyError),
}

fn family_list() -> String {
    CATEGORIES
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Generates instance `index` of `category`'s family for `seed`. Pure and deterministic:
/// equal arguments give bit-identical objects on every machine.
///
/// # Panics
///
/// If `category` is not one of [`CATEGORIES`]; [`try_generate_instance`] returns an error
/// instead.
pub fn generate_instance(category: Category, index: u32, seed: u64) -> GeneratedObject {
    match try_generate_instance(category, index, seed) {
        Ok(object) => object,
        Err(e) => panic!("{e}"),
    }
}

/// [`generate_instance`] for any category: an error for those without a family.
pub fn try_generate_instance(
    category: Category,
    index: u32,
    seed: u64,
) -> Result<GeneratedObject, GenerateError> {
    let mut params = Params::new(seed, category, index);
    let draft = match category {
        Category::Mug => mug::build(&mut params),
        Category::Bottle => bottle::build(&mut params),
        Category::Bowl => bowl::build(&mut params),
        Category::Vase => vase::build(&mut params),
        Category::Knife => knife::build(&mut params),
        Category::Scissors => scissors::build(&mut params),
        Category::Hat => hat::build(&mut params),
        Category::Earphone => earphone::build(&mut params),
        Category::Bag => bag::build(&mut params),
        Category::Faucet => faucet::build(&mut params),
        Category::TrashCan => trash_can::build(&mut params),
        other => return Err(GenerateError::UnknownFamily(other)),
    };
    let mut labels = category.affordances().to_vec();
    labels.sort_by_key(|a| a.channel());
    Ok(GeneratedObject {
        name: format!("{}_{index:03}", category.name()),
        category,
        mesh: draft.shape.into_ply(&labels),
        mass_kg: round_to(draft.mass_kg, 1000.0),
        friction: round_to(draft.friction, 100.0),
        part_density: draft.part_density,
        parameters: params.recorded,
    })
}

/// Rounds to a multiple of 1/`per_unit`, as the nearest f32 of that decimal, so `{}` prints
/// it back exactly (0.312, not 0.31200001).
fn round_to(x: f64, per_unit: f64) -> f32 {
    ((x * per_unit).round() as f32) / per_unit as f32
}

/// Writes `out/<name>/mesh.ply` and `out/<name>/object.toml` for `per_category` instances of
/// every family in [`CATEGORIES`], and returns the object folders in that order. Files are
/// written atomically; existing folders are overwritten file by file.
pub fn generate_all(
    out: &Path,
    seed: u64,
    per_category: usize,
) -> Result<Vec<PathBuf>, GenerateError> {
    let jobs: Vec<(Category, u32)> = CATEGORIES
        .iter()
        .flat_map(|&c| (0..per_category as u32).map(move |i| (c, i)))
        .collect();
    jobs.into_par_iter()
        .map(|(category, index)| {
            let object = try_generate_instance(category, index, seed)?;
            let dir = out.join(&object.name);
            std::fs::create_dir_all(&dir).map_err(|source| GenerateError::Io {
                path: dir.clone(),
                source,
            })?;
            ply::write_binary_ply(&dir.join("mesh.ply"), &object.mesh)?;
            let toml_path = dir.join("object.toml");
            crate::io::write_atomic(&toml_path, object_toml(&object, seed).as_bytes()).map_err(
                |source| GenerateError::Io {
                    path: toml_path.clone(),
                    source,
                },
            )?;
            Ok(dir)
        })
        .collect()
}

/// The `object.toml` text for `object`: a comment with the generating command and the family
/// parameters, then the fields the object loader reads (labels live in the PLY).
pub fn object_toml(object: &GeneratedObject, seed: u64) -> String {
    let parameters = object
        .parameters
        .iter()
        .map(|(name, value)| format!("{name}={}", short_float(*value)))
        .collect::<Vec<_>>()
        .join(" ");
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# generated by `graspbed objects generate --seed {seed}`: {parameters}"
    );
    let _ = writeln!(text, "name = \"{}\"", object.name);
    let _ = writeln!(text, "category = \"{}\"", object.category.name());
    let _ = writeln!(text, "mesh = \"mesh.ply\"");
    let _ = writeln!(text, "scale = 1.0");
    let _ = writeln!(text, "mass = {}", object.mass_kg);
    let _ = writeln!(text, "friction = {}", object.friction);
    if let Some(materials) = &object.part_density {
        // The mass above is the total; these say where it sits.
        let _ = writeln!(text, "density = {}", materials.rest);
        let _ = writeln!(text, "\n[part_density]");
        for (label, density) in &materials.parts {
            let _ = writeln!(text, "{} = {density}", label.name());
        }
    }
    text
}

/// At most four decimals, trailing zeros dropped (`0.095`, `2`).
fn short_float(x: f32) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// What a family hands back: the labelled shape and its physical properties.
pub(super) struct Draft {
    shape: mesh::Shape,
    mass_kg: f64,
    friction: f64,
    /// Materials by labelled part, for objects of more than one (steel and plastic).
    part_density: Option<PartDensity>,
}

/// The seeded parameter source of one instance; every named draw is recorded.
pub(super) struct Params {
    rng: ChaCha8Rng,
    recorded: Vec<(String, f32)>,
    seed: u64,
    category: Category,
    index: u32,
}

/// SHA-256 of a domain tag, the seed, the category name and `extra`. Keyed by name, not
/// enum position, so adding categories never changes existing instances.
fn key(seed: u64, category: Category, extra: &[u8]) -> [u8; 32] {
    let mut hash = Sha256::new();
    hash.update(b"graspbed/procedural/v1\0");
    hash.update(seed.to_le_bytes());
    hash.update(category.name().as_bytes());
    hash.update([0]);
    hash.update(extra);
    let mut key = [0u8; 32];
    key.copy_from_slice(&hash.finalize());
    key
}

impl Params {
    fn new(seed: u64, category: Category, index: u32) -> Params {
        Params {
            rng: ChaCha8Rng::from_seed(key(seed, category, &index.to_le_bytes())),
            recorded: Vec::new(),
            seed,
            category,
            index,
        }
    }

    /// Uniform in [0, 1), from the top 53 bits of one draw (no float distribution code whose
    /// implementation could change between rand versions).
    fn unit(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A recorded uniform draw in [lo, hi).
    fn uniform(&mut self, name: &str, lo: f64, hi: f64) -> f64 {
        let x = lo + (hi - lo) * self.unit();
        self.recorded.push((name.to_string(), x as f32));
        x
    }

    /// A recorded choice among `n` variants (0-based code). Choices are stratified rather
    /// than drawn: consecutive indices cycle through the variants from an offset keyed by
    /// (seed, category, name), so any `n` consecutive instances, such as the few shipped per
    /// family, show every variant.
    fn choice(&mut self, name: &str, n: usize) -> usize {
        let offset = key(self.seed, self.category, name.as_bytes());
        let offset = u64::from_le_bytes([
            offset[0], offset[1], offset[2], offset[3], offset[4], offset[5], offset[6], offset[7],
        ]);
        let k = ((offset % n as u64 + u64::from(self.index)) % n as u64) as usize;
        self.recorded.push((name.to_string(), k as f32));
        k
    }
}

#[cfg(test)]
mod tests;
