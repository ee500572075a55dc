//! Antipodal grasps on the observed cloud: point pairs whose normals oppose each other along
//! the line joining them (each within the friction cone), no farther apart than the gripper
//! opens, with the hand placed around them and checked against the cloud and the table.
//! With a score threshold both contacts must lie where the model points: the `affordance`
//! policy.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;

use super::{GraspPolicy, Observation, PlannedGrasp, PolicyError, grasp_at};
use crate::grasp::geometry::GripperGeometry;

/// Settings of the antipodal sampler.
#[derive(Clone, Debug, PartialEq)]
pub struct AntipodalOptions {
    /// Friction coefficient assumed for the friction cones (conservative: below the real one).
    pub friction: f32,
    /// Anchor points sampled from the cloud.
    pub anchors: usize,
    /// Partners kept per anchor (the most antipodal).
    pub pairs_per_anchor: usize,
    /// Collision-free grasps to return at most.
    pub max_grasps: usize,
    /// Clearance between each pad and its contact when the hand opens, m.
    pub clearance: f32,
    /// Closest pair worth grasping, m.
    pub min_width: f32,
    /// Approach directions tried per pair, spread around the closing axis.
    pub approach_steps: usize,
    /// The lever (m) of gravity about the closing axis at which a pair's rank halves.
    pub torque_lever: f32,
    /// Only points the model scores at least this much may be contacts (`affordance`).
    pub score_threshold: Option<f32>,
}

impl Default for AntipodalOptions {
    fn default() -> Self {
        AntipodalOptions {
            friction: 0.5,
            anchors: 192,
            pairs_per_anchor: 4,
            max_grasps: 8,
            clearance: 0.01,
            min_width: 0.004,
            approach_steps: 12,
            torque_lever: 0.03,
            score_threshold: None,
        }
    }
}

/// How far (sine of the angle) a contact's surface may face the palm.
const WEDGE: f32 = 0.1;

/// The antipodal sampler (`antipodal`), or with a score threshold, `affordance`.
pub struct Antipodal {
    options: AntipodalOptions,
}

impl Antipodal {
    /// A sampler with `options`.
    pub fn new(options: AntipodalOptions) -> Self {
        Antipodal { options }
    }

    /// `affordance` with a score threshold, `antipodal` without.
    fn static_name(&self) -> &'static str {
        if self.options.score_threshold.is_some() {
            "affordance"
        } else {
            "antipodal"
        }
    }
}

/// The cloud as the pair search reads it.
struct Cloud<'a> {
    points: &'a [Vector],
    normals: &'a [Vector],
    /// Points that may be contacts.
    eligible: &'a [usize],
    /// The score threshold and the scores, for `affordance`.
    scores: Option<(f32, &'a [f32])>,
    centroid: Vector,
}

/// A contact pair: anchor `p`, partner `q`, and how good it is.
#[derive(Clone, Copy, Debug)]
struct Pair {
    p: usize,
    q: usize,
    /// The worse of the two contacts' alignment with the grasp axis (cosine).
    antipodality: f32,
    rank: f32,
}

impl GraspPolicy for Antipodal {
    fn name(&self) -> &str {
        self.static_name()
    }

    fn uses_scores(&self) -> bool {
        self.options.score_threshold.is_some()
    }

    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        let o = &self.options;
        let scores = match (o.score_threshold, observation.scores) {
            (Some(_), None) => return Err(PolicyError::NeedsScores(self.static_name())),
            (Some(t), Some(s)) => Some((t, s)),
            (None, _) => None,
        };
        let points: Vec<Vector> = observation
            .points
            .iter()
            .map(|p| Vector::from(*p))
            .collect();
        let normals: Vec<Vector> = observation
            .normals
            .iter()
            .map(|n| Vector::from(*n).normalize_or_zero())
            .collect();
        let eligible: Vec<usize> = (0..points.len())
            .filter(|&i| scores.is_none_or(|(t, s)| s[i] >= t))
            .collect();
        let centroid = points.iter().copied().sum::<Vector>() / points.len().max(1) as f32;
        let cloud = Cloud {
            points: &points,
            normals: &normals,
            eligible: &eligible,
            scores,
            centroid,
        };
        let pairs = self.pairs(&cloud, gripper, rng);

        // The hand must not sweep through any observed point, of this object or another.
        let obstacles: Vec<[f32; 3]> = observation
            .points
            .iter()
            .chain(observation.obstacles)
            .copied()
            .collect();
        // Where along the pads the contacts sit (TCP frame z; the TCP is the pads' centre):
        // centred, nearer the fingertips, deeper towards the palm, and at the very tips (how
        // a flat object lying on the table is pinched).
        let depths = [
            0.0,
            gripper.pad_depth * 0.25,
            -gripper.pad_depth * 0.25,
            (gripper.tip_reach - 0.004).max(0.0),
        ];
        let mut out = Vec::new();
        for pair in pairs {
            let (p, q) = (points[pair.p], points[pair.q]);
            let closing = (q - p).normalize();
            let width = gripper.opening_for((q - p).length(), o.clearance);
            let centre = (p + q) / 2.0;
            let (np, nq) = (normals[pair.p], normals[pair.q]);
            // A contact whose surface faces the palm is a wedge: the squeeze pushes the object
            // out towards the fingertips (a rounded handle pops out from under the pads).
            let wedge_free = |z: &Vector| np.dot(*z) >= -WEDGE && nq.dot(*z) >= -WEDGE;
            let found = approaches(closing, o.approach_steps)
                .into_iter()
                .filter(wedge_free)
                .find_map(|z| {
                    depths.iter().find_map(|&d| {
                        let g = grasp_at(centre - z * d, z, closing, width);
                        (!gripper.collides(&g.tcp, width, &obstacles, observation.table_z))
                            .then_some(g)
                    })
                });
            if let Some(grasp) = found {
                out.push(PlannedGrasp {
                    grasp,
                    contacts: Some([p.to_array(), q.to_array()]),
                    contact_normals: Some([normals[pair.p].to_array(), normals[pair.q].to_array()]),
                    rank_score: pair.rank,
                });
                if out.len() >= o.max_grasps {
                    break;
                }
            }
        }
        Ok(out)
    }
}

impl Antipodal {
    /// Antipodal pairs among `eligible` points, best first.
    fn pairs(&self, cloud: &Cloud, gripper: &GripperGeometry, rng: &mut ChaCha8Rng) -> Vec<Pair> {
        let Cloud {
            points,
            normals,
            eligible,
            scores,
            centroid,
        } = *cloud;
        let o = &self.options;
        let cos_cone = 1.0 / (1.0 + o.friction * o.friction).sqrt();
        let max_span = gripper.max_opening - 2.0 * gripper.margin;
        // A seeded partial shuffle picks the anchors.
        let mut anchors = eligible.to_vec();
        let k = o.anchors.min(anchors.len());
        for i in 0..k {
            let j = rng.random_range(i..anchors.len());
            anchors.swap(i, j);
        }
        anchors.truncate(k);
        let mut pairs = Vec::new();
        for &a in &anchors {
            let (p, np) = (points[a], normals[a]);
            let mut best: Vec<Pair> = Vec::new();
            for &b in eligible {
                let v = points[b] - p;
                let d = v.length();
                if d < o.min_width || d > max_span {
                    continue;
                }
                let u = v / d;
                // Outward normals: the anchor's points away from its partner and back.
                let antipodality = (-np.dot(u)).min(normals[b].dot(u));
                if antipodality < cos_cone {
                    continue;
                }
                // Gravity's torque about the closing axis is held by torsional friction
                // alone, the weakest part of a two-finger grasp: prefer grasps whose axis
                // passes near the vertical through the cloud's centroid (its lever in m).
                let lever = ((centroid - (p + points[b]) / 2.0).cross(Vector::Z))
                    .dot(u)
                    .abs();
                let stability = 1.0 / (1.0 + lever / o.torque_lever);
                let rank = stability
                    * match scores {
                        Some((_, s)) => antipodality * (s[a] + s[b]) / 2.0,
                        None => antipodality,
                    };
                best.push(Pair {
                    p: a,
                    q: b,
                    antipodality,
                    rank,
                });
            }
            best.sort_by(|x, y| y.rank.total_cmp(&x.rank).then(x.q.cmp(&y.q)));
            best.truncate(o.pairs_per_anchor);
            pairs.extend(best);
        }
        pairs.sort_by(|x, y| {
            y.rank
                .total_cmp(&x.rank)
                .then(y.antipodality.total_cmp(&x.antipodality))
                .then((x.p, x.q).cmp(&(y.p, y.q)))
        });
        pairs
    }
}

/// Approach directions perpendicular to `closing`, from the most top-down one outwards in
/// both senses; none that comes up from below the table.
fn approaches(closing: Vector, steps: usize) -> Vec<Vector> {
    let down = -Vector::Z;
    let mut a = down - closing * down.dot(closing);
    if a.length() < 1e-3 {
        // A vertical closing axis: start from a horizontal approach.
        a = closing.any_orthonormal_vector();
    }
    let a = a.normalize();
    let b = closing.cross(a);
    let steps = steps.max(1);
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        // 0, +1, -1, +2, -2, ... steps of a full turn.
        let m = k.div_ceil(2) as f32 * if k % 2 == 1 { 1.0 } else { -1.0 };
        let phi = std::f32::consts::TAU * m / steps as f32;
        let z = a * phi.cos() + b * phi.sin();
        if z.z <= 0.3 && !out.iter().any(|o: &Vector| o.dot(z) > 0.999) {
            out.push(z);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approaches_start_top_down_and_never_come_from_below() {
        let a = approaches(Vector::X, 12);
        assert!(a[0].dot(-Vector::Z) > 0.999, "{:?}", a[0]);
        assert!(
            a.iter()
                .all(|z| z.z <= 0.3 && z.dot(Vector::X).abs() < 1e-5)
        );
        assert!(a.len() >= 7, "{}", a.len());
    }
}
