//! Objects made of more than one material: a knife's steel blade and plastic handle, a pair of
//! scissors' blades and loops. Where the mass sits decides which grasps hold (a knife balances
//! at its bolster, not in the middle of its handle), so an object may give a density per
//! labelled part (`[part_density]` in object.toml) instead of one uniform density.
//!
//! The volume is that of the convex decomposition, as for uniform objects. Each convex part is
//! sampled on a regular grid; a sample takes the density of the listed label that scores highest
//! (and >= 0.5) at the nearest point of the exact surface, else the density of the rest. A part
//! then weighs its exact volume times the samples' mean density, and its centre of mass moves
//! from the part's exact centroid by the samples' density-weighted offset, so a part of one
//! material keeps its exact mass properties and a part spanning two (a hull across the bolster)
//! shifts its mass towards the denser one. Each part's inertia is that of the part at its mean
//! density: second order next to the centre of mass for a grasp.

use parry3d::mass_properties::MassProperties;
use parry3d::shape::Shape;
use rapier3d::math::{Pose, Vector};

use super::label::Affordance;

/// Grid samples per axis of each convex part's bounding box.
const SAMPLES_PER_AXIS: usize = 10;

/// Densities by labelled part.
#[derive(Clone, Debug, PartialEq)]
pub struct PartDensity {
    /// kg/m³ of the volume nearest each label's region (score >= 0.5).
    pub parts: Vec<(Affordance, f32)>,
    /// kg/m³ of the volume no listed label claims.
    pub rest: f32,
}

impl PartDensity {
    /// The density at a point whose nearest surface point scores `scores`.
    pub fn at(&self, scores: &[f32; 18]) -> f32 {
        self.parts
            .iter()
            .filter(|(label, _)| scores[label.channel()] >= 0.5)
            .max_by(|a, b| scores[a.0.channel()].total_cmp(&scores[b.0.channel()]))
            .map_or(self.rest, |&(_, density)| density)
    }
}

/// The mass properties of `collision` (a compound of convex parts, or one shape) with the
/// density of each point given by `density_at` (object frame).
pub fn mass_properties(
    collision: &dyn Shape,
    density_at: impl Fn(Vector) -> f32,
) -> MassProperties {
    let single = [(Pose::IDENTITY, collision)];
    let parts: Vec<(Pose, &dyn Shape)> = match collision.as_compound() {
        Some(compound) => compound
            .shapes()
            .iter()
            .map(|(pose, shape)| (*pose, shape.as_ref()))
            .collect(),
        None => single.to_vec(),
    };
    parts
        .into_iter()
        .map(|(pose, shape)| part_mass_properties(shape, pose, &density_at))
        .sum()
}

fn part_mass_properties(
    shape: &dyn Shape,
    pose: Pose,
    density_at: &impl Fn(Vector) -> f32,
) -> MassProperties {
    let unit = shape.mass_properties(1.0);
    let aabb = shape.compute_local_aabb();
    let extent = aabb.maxs - aabb.mins;
    let n = SAMPLES_PER_AXIS;
    let mut samples = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let cell = Vector::new(i as f32, j as f32, k as f32) + 0.5;
                let p = aabb.mins + extent * cell / n as f32;
                if shape.contains_local_point(p) {
                    samples.push(p);
                }
            }
        }
    }
    if samples.is_empty() {
        // A part thinner than the grid: its centroid stands for it.
        samples.push(unit.local_com);
    }
    let densities: Vec<f32> = samples
        .iter()
        .map(|p| density_at(pose.transform_point(*p)))
        .collect();
    let total: f32 = densities.iter().sum();
    let mean = total / samples.len() as f32;
    let centroid = samples.iter().copied().sum::<Vector>() / samples.len() as f32;
    let weighted = samples
        .iter()
        .zip(&densities)
        .map(|(p, d)| *p * *d)
        .sum::<Vector>()
        / total.max(f32::MIN_POSITIVE);
    let mut part = shape.mass_properties(mean);
    part.local_com += weighted - centroid;
    part.transform_by(&pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::shape::{Compound, Cuboid, SharedShape};

    #[test]
    fn uniform_density_gives_the_exact_mass_properties() {
        let shape = SharedShape::new(Cuboid::new(Vector::new(0.05, 0.02, 0.01)));
        let exact = shape.mass_properties(800.0);
        let sampled = mass_properties(shape.as_ref(), |_| 800.0);
        assert!((sampled.mass() - exact.mass()).abs() < 1e-6 * exact.mass());
        assert!(sampled.local_com.distance(exact.local_com) < 1e-7);
    }

    #[test]
    fn a_dense_half_pulls_the_centre_of_mass_towards_it() {
        // A 10 cm bar, steel for x > 0 and plastic for x < 0, as one convex part: the mass and
        // the centre of mass of the two halves, within the grid's resolution.
        let (steel, plastic) = (7800.0, 1100.0);
        let half = Vector::new(0.05, 0.01, 0.01);
        let bar = SharedShape::new(Cuboid::new(half));
        let m = mass_properties(bar.as_ref(), |p| if p.x > 0.0 { steel } else { plastic });
        let volume = 8.0 * half.x * half.y * half.z;
        let expected_mass = volume / 2.0 * (steel + plastic);
        let expected_x = (steel - plastic) / (steel + plastic) * half.x / 2.0;
        assert!(
            (m.mass() - expected_mass).abs() < 1e-3 * expected_mass,
            "{}",
            m.mass()
        );
        assert!(
            (m.local_com.x - expected_x).abs() < 1e-4,
            "{} vs {expected_x}",
            m.local_com.x
        );
        // The same bar as two parts, one per material, is exact.
        let left = Pose::from_translation(Vector::new(-half.x / 2.0, 0.0, 0.0));
        let right = Pose::from_translation(Vector::new(half.x / 2.0, 0.0, 0.0));
        let piece = SharedShape::new(Cuboid::new(Vector::new(half.x / 2.0, half.y, half.z)));
        let two = Compound::new(vec![(left, piece.clone()), (right, piece)]);
        let m = mass_properties(&two, |p| if p.x > 0.0 { steel } else { plastic });
        assert!((m.mass() - expected_mass).abs() < 1e-4 * expected_mass);
        assert!((m.local_com.x - expected_x).abs() < 1e-6);
    }

    #[test]
    fn the_highest_scoring_listed_label_decides() {
        let parts = PartDensity {
            parts: vec![(Affordance::Grasp, 1100.0), (Affordance::Cut, 7800.0)],
            rest: 500.0,
        };
        let mut scores = [0.0; 18];
        assert_eq!(parts.at(&scores), 500.0);
        scores[Affordance::Grasp.channel()] = 0.6;
        assert_eq!(parts.at(&scores), 1100.0);
        scores[Affordance::Cut.channel()] = 0.9;
        assert_eq!(parts.at(&scores), 7800.0);
        // A score below 0.5 claims nothing.
        scores = [0.0; 18];
        scores[Affordance::Cut.channel()] = 0.4;
        assert_eq!(parts.at(&scores), 500.0);
    }
}
