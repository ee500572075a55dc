//! Analytic grasp quality from contacts, reported beside the physical outcome of a trial (as
//! GraspNet and Dex-Net do): the smallest singular value of the grasp matrix and the
//! Ferrari-Canny epsilon (L1) metric, with force closure as its by-product.
//!
//! Wrenches are `[f; (p - com) x f / r]`: torques are divided by a characteristic length `r`
//! so that forces and torques are commensurate and the metrics do not depend on the unit of
//! length. Contact forces are expressed per contact in a local frame (inward normal `-n` and
//! two tangents); with soft fingers a fourth local coordinate is the torsional moment about
//! the normal, also divided by `r`.
//!
//! Epsilon is the radius of the largest origin-centred ball inside the convex hull of the
//! linearised friction-cone wrenches. It is computed exactly (up to a stated tolerance, see
//! [`grasp_quality`]) by an expanding-polytope search: an inner polytope of hull vertices is
//! grown only where it is closest to the origin, until the closest face is a face of the true
//! hull. That gives the answer with a certificate and builds a small part of the 6-D hull
//! (the search itself, which knows nothing of grasps, is in `hull`).

mod hull;

use rapier3d::math::Vector;
use rapier3d::na;
use serde::{Deserialize, Serialize};

use hull::inscribed_radius;

/// A point of wrench space: the force, then the torque divided by the torque scale.
type Wrench = hull::Point;

/// One contact of a grasp: a point on the object and the unit normal pointing out of the
/// object (towards the finger), both in the object frame (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoint {
    /// Contact point on the object's surface, m.
    pub point: Vector,
    /// Outward surface normal at the point; normalised before use, so any length > 0 works.
    pub normal: Vector,
}

/// How contacts are modelled for [`grasp_quality`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QualityOptions {
    /// Coulomb friction coefficient mu. Non-finite or negative values count as 0
    /// (frictionless contacts).
    pub friction: f32,
    /// Edges of the pyramid that linearises each friction cone. Clamped to 3..=256: fewer than
    /// three do not span the tangent plane, and the cap bounds the work on absurd input.
    pub cone_edges: usize,
    /// Soft-finger torsion coefficient gamma, m: the torsional moment about the normal is
    /// bounded by `gamma * normal force`. `None` (or a non-finite or non-positive value) models
    /// point contacts with friction, which cannot resist torsion.
    ///
    /// The default, 5 mm, is a rubber finger pad: a disc patch of radius `a` under uniform
    /// pressure gives `gamma = 2/3 mu a`, i.e. 5 mm for `a` = 1 cm at mu = 0.75. It matters
    /// most for two-finger grasps with one contact per finger, which without torsion can never
    /// be force closure (nothing resists rotation about the line through the contacts), while
    /// real pads do hold such grasps.
    pub torsional_friction: Option<f32>,
    /// Characteristic length r, m, dividing torques. `None` (or a non-finite or non-positive
    /// value) uses the largest distance of a contact from the centre of mass (Dex-Net's choice:
    /// it bounds every torque arm by 1), or 1 m when every contact is at the centre of mass.
    pub torque_scale: Option<f32>,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            friction: 0.5,
            cone_edges: 8,
            torsional_friction: Some(0.005),
            torque_scale: None,
        }
    }
}

/// Analytic quality of one grasp.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GraspQuality {
    /// Smallest of the 6 singular values of the grasp matrix G (Li & Sastry's Q_MSV): how
    /// weakly the contacts can resist the worst wrench direction. 0 when G has rank < 6; a
    /// singular value below 1e-6 of the largest (the precision of `f32` input) counts as 0.
    pub min_singular_value: f32,
    /// Ferrari-Canny epsilon (L1 metric) in the wrench units of the module documentation: the
    /// largest wrench magnitude resisted in every direction by unit total normal force. 0 when
    /// the grasp is not force closure.
    pub epsilon: f32,
    /// The origin is strictly inside the hull of contact wrenches (`epsilon > 0`).
    pub force_closure: bool,
    /// Contacts used: those with a finite point and a finite, non-zero normal.
    pub contacts: usize,
}

/// Fewest and most friction-cone edges (see [`QualityOptions::cone_edges`]).
const CONE_EDGES: (usize, usize) = (3, 256);
/// Singular values below this fraction of the largest are numerically zero: the inputs are
/// `f32`, so an exactly rank-deficient grasp given in a rotated frame is off by ~1e-7.
const SINGULAR_RTOL: f64 = 1e-6;
/// A contact's offset from the centre of mass, perpendicular to its normal, below this fraction
/// of the torque scale is treated as zero when choosing the tangent frame (see `tangents`).
const RADIAL_RTOL: f64 = 1e-3;

/// Computes the analytic quality of a grasp from its contacts (object frame) and the object's
/// centre of mass.
///
/// Contacts with a non-finite point or a non-finite or zero normal are ignored; `None` when no
/// contact is usable or `center_of_mass` is not finite. The result is deterministic.
///
/// The friction cone of each contact is linearised into `cone_edges` wrenches of unit normal
/// force whose tangential part lies on the cone: an inscribed pyramid, which contains the cone
/// of friction `mu cos(pi / edges)`, so epsilon is conservative. Soft fingers add the two
/// wrenches of unit normal force with the largest torsional moment of either sign: the
/// extreme points of the usual elliptic soft-contact limit surface along its torsion axis, so
/// the hull stays an inner approximation of it. The first tangent points along the contact's
/// offset from the centre of mass, projected onto the tangent plane, which makes the result
/// invariant to rotating the whole grasp; a contact whose normal passes through the centre of
/// mass (e.g. on a sphere about its centre) has no such direction and gets a fixed frame, and
/// its pyramid then turns with the grasp, moving epsilon within the linearisation error.
///
/// Accuracy of `epsilon`, for the linearised cones: within `1e-5 * S` of the exact inscribed
/// radius, where `S` is the largest edge-wrench norm (about `sqrt(2 (1 + mu^2))` with the
/// default torque scale). The search is exact and certified: it stops only when an inner
/// polytope of hull vertices and a supporting hyperplane of the hull agree on the radius
/// within `2e-9 * S`. The bound comes from a deterministic perturbation of every wrench by at
/// most `1e-6 * S` per coordinate (`4e-6 * S` on the retry after a numerical inconsistency),
/// which puts the points in general position so that the hull has only simplicial faces
/// (Qhull's "joggle"); it moves the radius by at most `sqrt(6)` times that. Radii below
/// `1e-5 * S` are reported as 0, i.e. not force closure: such a grasp is within the numerical
/// noise of losing closure. Were both attempts inconsistent (never seen in the tests'
/// thousands of random and symmetric grasps), epsilon would be reported as 0.
///
/// Cost: the search builds the part of the 6-D hull near its inscribed ball, so it grows with
/// the number of hull facets there, roughly with `cone_edges` squared. With the default options
/// and 20 contacts, measured in a release build on a loaded 2-core machine: two finger pads
/// (a parallel-jaw grasp) about 0.2 ms; contacts spread over three fingertips or a whole
/// sphere, whose round hulls have many facets near the ball, about 1 ms; `cone_edges: 4` cuts
/// those to about a third.
pub fn grasp_quality(
    contacts: &[ContactPoint],
    center_of_mass: Vector,
    options: &QualityOptions,
) -> Option<GraspQuality> {
    let model = ContactModel::new(contacts, center_of_mass, options)?;
    let min_singular_value = if model.g_transposed.nrows() < 6 {
        0.0
    } else {
        let singular = model.g_transposed.singular_values();
        let largest = singular.max();
        let smallest = singular.min();
        if largest > 0.0 && smallest > SINGULAR_RTOL * largest {
            smallest
        } else {
            0.0
        }
    };
    let epsilon = inscribed_radius(&model.wrenches);
    Some(GraspQuality {
        min_singular_value: min_singular_value as f32,
        epsilon: epsilon as f32,
        force_closure: epsilon > 0.0,
        contacts: model.contacts,
    })
}

/// The usable contacts of a grasp as a grasp matrix and a set of edge wrenches.
struct ContactModel {
    /// G transposed: one row per local force coordinate of each contact.
    g_transposed: na::DMatrix<f64>,
    /// Linearised friction-cone (and torsion) wrenches of unit normal force.
    wrenches: Vec<Wrench>,
    /// Usable contacts.
    contacts: usize,
}

impl ContactModel {
    /// Builds both from the same local contact frames; `None` as for [`grasp_quality`].
    fn new(
        contacts: &[ContactPoint],
        center_of_mass: Vector,
        options: &QualityOptions,
    ) -> Option<ContactModel> {
        let com = to_f64(center_of_mass);
        if !com.iter().all(|c| c.is_finite()) {
            return None;
        }
        // Offsets from the centre of mass and unit normals of the usable contacts.
        let usable: Vec<([f64; 3], [f64; 3])> = contacts
            .iter()
            .filter_map(|c| {
                let offset = sub3(to_f64(c.point), com);
                let normal = to_f64(c.normal);
                let length = norm3(normal);
                let finite = offset.iter().chain(&normal).all(|v| v.is_finite());
                (finite && length > 0.0 && length.is_finite())
                    .then(|| (offset, scale3(normal, 1.0 / length)))
            })
            .collect();
        if usable.is_empty() {
            return None;
        }

        let mu = f64::from(options.friction);
        let mu = if mu.is_finite() && mu > 0.0 { mu } else { 0.0 };
        let edges = options.cone_edges.clamp(CONE_EDGES.0, CONE_EDGES.1);
        let farthest = usable.iter().map(|(r, _)| norm3(*r)).fold(0.0, f64::max);
        let torque_scale = match options.torque_scale.map(f64::from) {
            Some(r) if r.is_finite() && r > 0.0 => r,
            _ if farthest > 0.0 && farthest.is_finite() => farthest,
            _ => 1.0,
        };
        // Torsion bound in the scaled moment coordinate (moment / r per unit normal force).
        let torsion = options
            .torsional_friction
            .map(f64::from)
            .filter(|g| g.is_finite() && *g > 0.0)
            .map(|g| g / torque_scale);

        let wrench = |r: [f64; 3], f: [f64; 3]| -> Wrench {
            let m = scale3(cross3(r, f), 1.0 / torque_scale);
            [f[0], f[1], f[2], m[0], m[1], m[2]]
        };

        let columns_per_contact = if torsion.is_some() { 4 } else { 3 };
        let mut g_transposed = na::DMatrix::<f64>::zeros(usable.len() * columns_per_contact, 6);
        let per_contact =
            (if mu > 0.0 { edges } else { 1 }) + (if torsion.is_some() { 2 } else { 0 });
        let mut wrenches: Vec<Wrench> = Vec::with_capacity(usable.len() * per_contact);
        for (i, &(r, n)) in usable.iter().enumerate() {
            // The finger pushes into the object, against the outward normal.
            let inward = scale3(n, -1.0);
            let (t1, t2) = tangents(r, n, torque_scale);
            let pressing = wrench(r, inward);
            let mut local = vec![pressing, wrench(r, t1), wrench(r, t2)];
            if torsion.is_some() {
                // The torsional moment / r about the inward normal: a pure torque.
                local.push([0.0, 0.0, 0.0, inward[0], inward[1], inward[2]]);
            }
            for (k, column) in local.iter().enumerate() {
                for (j, v) in column.iter().enumerate() {
                    g_transposed[(i * columns_per_contact + k, j)] = *v;
                }
            }

            if mu > 0.0 {
                for k in 0..edges {
                    let angle = std::f64::consts::TAU * k as f64 / edges as f64;
                    let tangential = add3(scale3(t1, angle.cos()), scale3(t2, angle.sin()));
                    wrenches.push(wrench(r, add3(inward, scale3(tangential, mu))));
                }
            } else {
                // Frictionless: the cone degenerates to its axis.
                wrenches.push(pressing);
            }
            if let Some(gamma) = torsion {
                for sign in [1.0, -1.0] {
                    let mut w = pressing;
                    for j in 0..3 {
                        w[3 + j] += sign * gamma * inward[j];
                    }
                    wrenches.push(w);
                }
            }
        }
        Some(ContactModel {
            g_transposed,
            wrenches,
            contacts: usable.len(),
        })
    }
}

/// Unit tangents (t1, t2) completing the normal `n` of a contact at offset `r` from the centre
/// of mass into a right-handed frame. t1 follows `r` projected onto the tangent plane, so the
/// frame rotates with the grasp; when that projection vanishes any fixed frame will do.
fn tangents(r: [f64; 3], n: [f64; 3], torque_scale: f64) -> ([f64; 3], [f64; 3]) {
    let radial = sub3(r, scale3(n, dot3(r, n)));
    let length = norm3(radial);
    let t1 = if length > RADIAL_RTOL * torque_scale {
        scale3(radial, 1.0 / length)
    } else {
        // Duff et al. 2017, "Building an orthonormal basis, revisited": branch-free and
        // continuous except at n.z = 0 where the sign flips.
        let sign = 1.0f64.copysign(n[2]);
        let a = -1.0 / (sign + n[2]);
        let b = n[0] * n[1] * a;
        [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]]
    };
    let t2 = cross3(n, t1);
    (t1, scale3(t2, 1.0 / norm3(t2)))
}

fn to_f64(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale3(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::hull::tests::brute_force_radius;
    use super::hull::{RADIUS_RESOLUTION, dot, expanding_polytope, joggled};
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rapier3d::math::Rotation;

    const R: f32 = 0.05;

    fn v(x: f32, y: f32, z: f32) -> Vector {
        Vector::new(x, y, z)
    }

    fn contact(point: Vector, normal: Vector) -> ContactPoint {
        ContactPoint { point, normal }
    }

    fn options(friction: f32, torsion: Option<f32>) -> QualityOptions {
        QualityOptions {
            friction,
            torsional_friction: torsion,
            ..QualityOptions::default()
        }
    }

    fn quality(contacts: &[ContactPoint], com: Vector, options: &QualityOptions) -> GraspQuality {
        grasp_quality(contacts, com, options).expect("usable contacts")
    }

    /// Contacts on a sphere of radius `R` about the origin, given by their outward directions.
    fn on_sphere(directions: &[Vector]) -> Vec<ContactPoint> {
        directions
            .iter()
            .map(|d| {
                let n = d.normalize();
                contact(n * R, n)
            })
            .collect()
    }

    fn antipodal() -> Vec<ContactPoint> {
        on_sphere(&[v(0.0, 0.0, 1.0), v(0.0, 0.0, -1.0)])
    }

    /// Three contacts 120 degrees apart on the equator plus both poles.
    fn equator_and_poles() -> Vec<ContactPoint> {
        let mut d: Vec<Vector> = (0..3)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / 3.0 + 0.3;
                v(a.cos(), a.sin(), 0.0)
            })
            .collect();
        d.push(v(0.0, 0.0, 1.0));
        d.push(v(0.0, 0.0, -1.0));
        on_sphere(&d)
    }

    /// Epsilon of two antipodal soft contacts on a sphere about its centre, derived by hand.
    /// In coordinates x = (a + J^-1 b)/sqrt2, y = (a - J^-1 b)/sqrt2 (a = horizontal force,
    /// b = horizontal torque, J = +90 degree turn) the contact at +z has its pyramid in the
    /// x-plane at f_z = -1 and the one at -z in the y-plane at f_z = +1, both regular k-gons of
    /// circumradius sqrt2 mu, with torsion points (f_z, m_z) = (-+1, +-g). Minimising the
    /// support max(h1 - u_fz, h2 + u_fz) over unit u, with each polygon's support at least
    /// sqrt2 mu cos(pi/k) |u_x|, gives min(1/sqrt(1/c^2 + 1/g^2), 1/sqrt(2/c^2 + 1)) with
    /// c = mu cos(pi/k): the first when torsion limits, the second when the cone does.
    fn antipodal_epsilon(mu: f64, edges: usize, g: f64) -> f64 {
        let c = mu * (std::f64::consts::PI / edges as f64).cos();
        let torsion_limited = 1.0 / (1.0 / (c * c) + 1.0 / (g * g)).sqrt();
        let cone_limited = 1.0 / (2.0 / (c * c) + 1.0).sqrt();
        torsion_limited.min(cone_limited)
    }

    #[test]
    fn antipodal_point_contacts_cannot_resist_torque_about_their_axis() {
        let q = quality(&antipodal(), Vector::ZERO, &options(0.5, None));
        assert!(!q.force_closure);
        assert_eq!(q.epsilon, 0.0);
        assert_eq!(q.min_singular_value, 0.0);
        assert_eq!(q.contacts, 2);
    }

    #[test]
    fn antipodal_soft_contacts_match_the_hand_derived_epsilon() {
        // (mu, edges, gamma / r): the first three are torsion-limited, the last two
        // cone-limited, so both branches of the formula are checked.
        let cases = [
            (0.5, 8, 0.1),
            (0.3, 8, 0.05),
            (1.0, 6, 0.2),
            (0.5, 8, 1.0),
            (0.8, 5, 2.0),
        ];
        for (mu, edges, g) in cases {
            let opts = QualityOptions {
                friction: mu as f32,
                cone_edges: edges,
                torsional_friction: Some(g as f32 * R),
                torque_scale: None,
            };
            let q = quality(&antipodal(), Vector::ZERO, &opts);
            let expected = antipodal_epsilon(mu, edges, g);
            assert!(q.force_closure, "{mu} {edges} {g}");
            // The documented accuracy is 1e-5 of the largest wrench norm (< 2 here).
            assert!(
                (f64::from(q.epsilon) - expected).abs() < 2e-5,
                "mu {mu} edges {edges} g {g}: {} vs {expected}",
                q.epsilon
            );
        }
    }

    #[test]
    fn min_singular_value_of_antipodal_contacts_matches_hand_computation() {
        // G G^T = diag(2, 2, 2, 2 (R/r)^2, 2 (R/r)^2, 0) for the two contacts: each contributes
        // the identity on forces and (R/r)^2 on horizontal torques, and the cross terms of the
        // two cancel. Torsion columns [0; -+z] add 2 to the last entry.
        let no_torsion = quality(&antipodal(), Vector::ZERO, &options(0.5, None));
        assert_eq!(no_torsion.min_singular_value, 0.0);
        let soft = quality(&antipodal(), Vector::ZERO, &options(0.5, Some(0.005)));
        assert!((soft.min_singular_value - 2f32.sqrt()).abs() < 1e-5);
        let scaled = QualityOptions {
            torque_scale: Some(2.0 * R),
            ..options(0.5, Some(0.005))
        };
        let q = quality(&antipodal(), Vector::ZERO, &scaled);
        assert!((q.min_singular_value - 0.5f32.sqrt()).abs() < 1e-5);
        // One contact cannot have rank 6.
        let one = quality(&antipodal()[..1], Vector::ZERO, &options(0.5, Some(0.005)));
        assert_eq!(one.min_singular_value, 0.0);
    }

    #[test]
    fn contacts_around_the_equator_and_poles_are_force_closure() {
        for torsion in [None, Some(0.005)] {
            let q = quality(&equator_and_poles(), Vector::ZERO, &options(0.5, torsion));
            assert!(q.force_closure && q.epsilon > 0.01, "{q:?}");
            assert!(q.min_singular_value > 0.0);
        }
        // Four around the equator without the poles: friction supplies the vertical force.
        let four = on_sphere(&[
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(-1.0, 0.0, 0.0),
            v(0.0, -1.0, 0.0),
        ]);
        assert!(quality(&four, Vector::ZERO, &options(0.5, None)).force_closure);
    }

    #[test]
    fn contacts_all_on_one_side_are_not_force_closure() {
        let top: Vec<ContactPoint> = [
            (-1.0, -1.0),
            (1.0, -1.0),
            (1.0, 1.0),
            (-1.0, 1.0),
            (0.0, 0.0),
        ]
        .iter()
        .map(|&(x, y)| contact(v(x * 0.03, y * 0.02, 0.01), v(0.0, 0.0, 1.0)))
        .collect();
        for torsion in [None, Some(0.005)] {
            let q = quality(&top, Vector::ZERO, &options(1.0, torsion));
            assert!(!q.force_closure);
            assert_eq!(q.epsilon, 0.0);
        }
    }

    #[test]
    fn epsilon_grows_with_friction() {
        let eps: Vec<f32> = [0.2, 0.5, 1.0]
            .iter()
            .map(|&mu| quality(&equator_and_poles(), Vector::ZERO, &options(mu, None)).epsilon)
            .collect();
        assert!(
            0.0 < eps[0] && eps[0] < eps[1] && eps[1] < eps[2],
            "{eps:?}"
        );
    }

    #[test]
    fn quality_is_invariant_to_moving_and_turning_the_whole_grasp() {
        // An off-centre centre of mass, so no normal passes through it and every contact gets
        // the frame that turns with the grasp.
        let contacts = equator_and_poles();
        let com = v(0.01, -0.006, 0.004);
        let opts = options(0.4, Some(0.004));
        let reference = quality(&contacts, com, &opts);
        let shift = v(0.7, -1.3, 0.4);
        let turn = Rotation::from_axis_angle(v(1.0, 2.0, 3.0).normalize(), 0.9);
        let moved: Vec<ContactPoint> = contacts
            .iter()
            .map(|c| contact(turn * c.point + shift, turn * c.normal))
            .collect();
        let q = quality(&moved, turn * com + shift, &opts);
        assert!(reference.force_closure && q.force_closure);
        assert!(
            (q.epsilon - reference.epsilon).abs() < 1e-4,
            "{q:?} {reference:?}"
        );
        assert!((q.min_singular_value - reference.min_singular_value).abs() < 1e-4);
    }

    #[test]
    fn unusable_contacts_are_ignored() {
        let good = equator_and_poles();
        let mut noisy = good.clone();
        noisy.insert(1, contact(v(f32::NAN, 0.0, 0.0), v(1.0, 0.0, 0.0)));
        noisy.insert(3, contact(v(0.0, 0.0, 0.0), v(0.0, f32::INFINITY, 0.0)));
        noisy.push(contact(v(0.0, 0.0, R), Vector::ZERO));
        let opts = options(0.5, Some(0.005));
        let clean = quality(&good, Vector::ZERO, &opts);
        let q = quality(&noisy, Vector::ZERO, &opts);
        assert_eq!(q, clean);
        assert_eq!(q.contacts, good.len());
    }

    #[test]
    fn no_usable_input_gives_none() {
        let opts = QualityOptions::default();
        assert_eq!(grasp_quality(&[], Vector::ZERO, &opts), None);
        let nan = [contact(v(f32::NAN, 0.0, 0.0), v(0.0, 0.0, 1.0))];
        assert_eq!(grasp_quality(&nan, Vector::ZERO, &opts), None);
        let com = v(0.0, f32::NAN, 0.0);
        assert_eq!(grasp_quality(&equator_and_poles(), com, &opts), None);
    }

    #[test]
    fn bad_options_give_defined_results() {
        let contacts = equator_and_poles();
        let frictionless = quality(&contacts, Vector::ZERO, &options(0.0, None));
        for mu in [f32::NAN, -1.0, f32::NEG_INFINITY] {
            assert_eq!(
                quality(&contacts, Vector::ZERO, &options(mu, None)),
                frictionless
            );
        }
        // Five frictionless contacts cannot be force closure in 6-D.
        assert!(!frictionless.force_closure);
        let three_edges = QualityOptions {
            cone_edges: 3,
            ..options(0.5, None)
        };
        let reference = quality(&contacts, Vector::ZERO, &three_edges);
        for edges in [0, 1, 2] {
            let opts = QualityOptions {
                cone_edges: edges,
                ..three_edges
            };
            assert_eq!(quality(&contacts, Vector::ZERO, &opts), reference);
        }
        for r in [Some(0.0), Some(-1.0), Some(f32::NAN)] {
            let opts = QualityOptions {
                torque_scale: r,
                ..options(0.5, None)
            };
            assert_eq!(
                quality(&contacts, Vector::ZERO, &opts),
                quality(&contacts, Vector::ZERO, &options(0.5, None))
            );
        }
        // Every contact at the centre of mass: no torque at all, so no closure, but no panic.
        let at_com = [
            contact(Vector::ZERO, v(0.0, 0.0, 1.0)),
            contact(Vector::ZERO, v(0.0, 0.0, -1.0)),
        ];
        let q = quality(&at_com, Vector::ZERO, &options(0.5, Some(0.005)));
        assert!(!q.force_closure && q.epsilon == 0.0 && q.min_singular_value == 0.0);
    }

    #[test]
    fn more_cone_edges_never_lower_epsilon_of_nested_pyramids() {
        // The 4-edge pyramid's edges are among the 8-edge one's, so its hull is inside.
        let contacts = equator_and_poles();
        let with = |edges| {
            let opts = QualityOptions {
                cone_edges: edges,
                ..options(0.5, None)
            };
            quality(&contacts, Vector::ZERO, &opts).epsilon
        };
        assert!(with(8) >= with(4) - 1e-5);
        assert!(with(16) >= with(8) - 1e-5);
    }

    #[test]
    fn grasp_epsilon_matches_facet_enumeration_on_random_small_grasps() {
        // Small enough (at most 15 wrenches) to enumerate every 6-subset, and degenerate in the
        // way grasps are: each contact's edges share a 2-flat.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut closures = 0;
        for case in 0..30 {
            let count = 2 + case % 2;
            let contacts: Vec<ContactPoint> = (0..count)
                .map(|_| {
                    let n = v(
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
                    )
                    .normalize();
                    let jitter = v(
                        rng.random::<f32>(),
                        rng.random::<f32>(),
                        rng.random::<f32>(),
                    );
                    contact(n * R + jitter * 0.01, n)
                })
                .collect();
            let opts = QualityOptions {
                friction: 0.3 + rng.random::<f32>(),
                cone_edges: if count == 2 { 4 } else { 3 },
                torsional_friction: Some(0.01),
                torque_scale: None,
            };
            let model = ContactModel::new(&contacts, Vector::ZERO, &opts).expect("contacts");
            let scale = model
                .wrenches
                .iter()
                .map(|p| dot(p, p).sqrt())
                .fold(0.0, f64::max);
            let expected = brute_force_radius(&model.wrenches);
            let expected = if expected > RADIUS_RESOLUTION * scale {
                expected
            } else {
                0.0
            };
            let q = quality(&contacts, Vector::ZERO, &opts);
            assert!(
                (f64::from(q.epsilon) - expected).abs() < 1e-5 * scale,
                "case {case}: {} vs {expected}",
                q.epsilon
            );
            closures += usize::from(q.force_closure);
        }
        assert!(closures > 3 && closures < 27, "{closures}");
    }

    #[test]
    fn symmetric_grasps_need_no_retry() {
        // Highly symmetric wrench sets are where a hull without joggle would break; the first
        // joggle must already give a consistent hull (the retry is only a safety net).
        let cube: Vec<ContactPoint> = [
            v(1.0, 0.0, 0.0),
            v(-1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.0, -1.0, 0.0),
            v(0.0, 0.0, 1.0),
            v(0.0, 0.0, -1.0),
        ]
        .iter()
        .flat_map(|&n| {
            let (a, b) = n.any_orthonormal_pair();
            [-1.0, 1.0].map(|s| contact(n * R + (a + b * 0.5) * (s * 0.3 * R), n))
        })
        .collect();
        for contacts in [antipodal(), equator_and_poles(), cube] {
            for opts in [
                options(0.5, Some(0.005)),
                options(0.5, None),
                options(1.0, Some(0.02)),
            ] {
                let model = ContactModel::new(&contacts, Vector::ZERO, &opts).expect("contacts");
                let scale = model
                    .wrenches
                    .iter()
                    .map(|p| dot(p, p).sqrt())
                    .fold(0.0, f64::max);
                let r = expanding_polytope(&joggled(&model.wrenches, scale, 0));
                assert!(r.is_ok(), "{r:?} {} contacts {opts:?}", contacts.len());
            }
        }
    }

    #[test]
    fn epsilon_is_a_lower_bound_of_every_support_value() {
        // Whatever the search did, no direction may have a support value below epsilon.
        let contacts = equator_and_poles();
        let opts = options(0.6, Some(0.005));
        let model = ContactModel::new(&contacts, Vector::ZERO, &opts).expect("contacts");
        let eps = f64::from(quality(&contacts, Vector::ZERO, &opts).epsilon);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut lowest = f64::INFINITY;
        for _ in 0..20_000 {
            let mut u: Wrench = std::array::from_fn(|_| rng.random::<f64>() - 0.5);
            let length = dot(&u, &u).sqrt();
            u.iter_mut().for_each(|x| *x /= length);
            let h = model
                .wrenches
                .iter()
                .map(|w| dot(&u, w))
                .fold(f64::NEG_INFINITY, f64::max);
            lowest = lowest.min(h);
        }
        assert!(eps > 0.0 && eps <= lowest + 2e-5, "{eps} vs {lowest}");
    }

    /// Random grasps of 2 to 20 contacts, on a sphere (normals through the centre) or on the
    /// faces of a box (many parallel normals): both degenerate in their own way.
    fn random_grasp(rng: &mut ChaCha8Rng, count: usize) -> (Vec<ContactPoint>, QualityOptions) {
        let on_box = rng.random::<f32>() < 0.5;
        let contacts = (0..count)
            .map(|_| {
                let d = v(
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                );
                if on_box {
                    let axis = (rng.random::<f32>() * 3.0) as usize % 3;
                    let sign = if d[axis] > 0.0 { 1.0 } else { -1.0 };
                    let mut n = Vector::ZERO;
                    n[axis] = sign;
                    let mut p = d * 0.06;
                    p[axis] = sign * 0.03;
                    contact(p, n)
                } else {
                    let n = d.normalize();
                    contact(n * R, n)
                }
            })
            .collect();
        let opts = QualityOptions {
            friction: 0.1 + 1.4 * rng.random::<f32>(),
            cone_edges: 4 + (rng.random::<f32>() * 9.0) as usize,
            torsional_friction: (rng.random::<f32>() < 0.6)
                .then_some(0.002 + 0.01 * rng.random::<f32>()),
            torque_scale: None,
        };
        (contacts, opts)
    }

    #[test]
    fn random_grasps_build_consistent_hulls_with_certified_epsilon() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut closures = 0;
        let cases = 120;
        for case in 0..cases {
            let (contacts, opts) = random_grasp(&mut rng, 2 + case % 19);
            let model = ContactModel::new(&contacts, Vector::ZERO, &opts).expect("contacts");
            let scale = model
                .wrenches
                .iter()
                .map(|p| dot(p, p).sqrt())
                .fold(0.0, f64::max);
            let first = expanding_polytope(&joggled(&model.wrenches, scale, 0));
            assert!(first.is_ok(), "case {case}: {first:?}");
            let eps = f64::from(quality(&contacts, Vector::ZERO, &opts).epsilon);
            // No sampled direction may have a support value below a positive epsilon.
            for _ in 0..if eps > 0.0 { 300 } else { 0 } {
                let mut u: Wrench = std::array::from_fn(|_| rng.random::<f64>() - 0.5);
                let length = dot(&u, &u).sqrt();
                u.iter_mut().for_each(|x| *x /= length);
                let h = model
                    .wrenches
                    .iter()
                    .map(|w| dot(&u, w))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    eps <= h + 1e-5 * scale,
                    "case {case}: {eps} above support {h}"
                );
            }
            closures += usize::from(eps > 0.0);
        }
        assert!(closures > cases / 4 && closures < cases, "{closures}");
    }

    #[test]
    fn grasp_epsilon_matches_facet_enumeration_on_symmetric_small_grasps() {
        // Contacts at the centres or on the half-lines of a cube's faces, normals along the
        // axes: wrench sets full of coplanar and symmetric points, where a hull without the
        // joggle would meet exactly degenerate faces.
        let mut rng = ChaCha8Rng::seed_from_u64(1234);
        let (mut checked, mut closures) = (0, 0);
        for case in 0..120 {
            let half = 0.03;
            let mut contacts = Vec::new();
            for face in 0..6 {
                if rng.random::<f32>() < 0.5 {
                    continue;
                }
                let axis = face % 3;
                let sign = if face < 3 { 1.0 } else { -1.0 };
                let mut normal = Vector::ZERO;
                normal[axis] = sign;
                let mut point = normal * half;
                for other in [(axis + 1) % 3, (axis + 2) % 3] {
                    point[other] =
                        [0.0, 0.5, -0.5][(rng.random::<f32>() * 3.0) as usize % 3] * half;
                }
                contacts.push(contact(point, normal));
            }
            let opts = QualityOptions {
                friction: [0.0, 0.1, 0.5, 1.0, 2.0][case % 5],
                cone_edges: [3, 4][(case / 5) % 2],
                torsional_friction: [None, Some(0.001), Some(0.005), Some(0.05)][(case / 10) % 4],
                torque_scale: None,
            };
            let Some(model) = ContactModel::new(&contacts, Vector::ZERO, &opts) else {
                continue;
            };
            // Enumeration cost grows as n^6: keep to small sets.
            if model.wrenches.len() > 15 {
                continue;
            }
            let scale = model
                .wrenches
                .iter()
                .map(|p| dot(p, p).sqrt())
                .fold(0.0, f64::max);
            let expected = brute_force_radius(&model.wrenches);
            let expected = if expected > RADIUS_RESOLUTION * scale {
                expected
            } else {
                0.0
            };
            let q = quality(&contacts, Vector::ZERO, &opts);
            assert!(
                (f64::from(q.epsilon) - expected).abs() < 1e-5 * scale,
                "case {case}: {} vs {expected}",
                q.epsilon
            );
            checked += 1;
            closures += usize::from(expected > 0.0);
        }
        assert!(checked > 30 && closures > 5, "{checked} {closures}");
    }

    /// Release-mode timing of 20-contact grasps (wall clock, so a loaded machine reads slow):
    /// `cargo test --release --lib quality::tests::timing -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing; run in release"]
    fn timing() {
        // Two pads of ten contacts each on a box, as a parallel-jaw grasp reports them.
        let pads: Vec<ContactPoint> = (0..20)
            .map(|i| {
                let side = if i < 10 { 1.0 } else { -1.0 };
                let k = (i % 10) as f32;
                let point = v(
                    0.01 * (k % 5.0) - 0.02,
                    side * 0.03,
                    0.012 * (k / 5.0).floor() - 0.006,
                );
                contact(point, v(0.0, side, 0.0))
            })
            .collect();
        // Three fingertips of seven contacts each on a sphere, 120 degrees apart.
        let mut rng = ChaCha8Rng::seed_from_u64(20);
        let mut jitter = || 0.3 * (rng.random::<f32>() - 0.5);
        let tips = on_sphere(
            &(0..21)
                .map(|i| {
                    let a = std::f32::consts::TAU * (i % 3) as f32 / 3.0 + jitter();
                    v(a.cos(), a.sin(), jitter())
                })
                .collect::<Vec<_>>(),
        );
        // Twenty contacts scattered over a sphere: a round wrench hull with many facets near
        // its inscribed ball, the hard case for the search.
        let scattered = on_sphere(
            &(0..20)
                .map(|_| {
                    v(
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
                    )
                })
                .collect::<Vec<_>>(),
        );
        let com = v(0.002, 0.001, -0.004);
        let opts = QualityOptions::default();
        let ms = std::time::Duration::from_millis;
        // The two-pad grasp is what a parallel-jaw gripper reports and must stay well under a
        // millisecond; round hulls take several times longer (see `grasp_quality`), and their
        // budget only guards against regressions.
        for (name, contacts, budget) in [
            ("pads", pads, ms(1)),
            ("tips", tips, ms(4)),
            ("scattered", scattered, ms(4)),
        ] {
            let rounds = 500;
            let start = std::time::Instant::now();
            let mut q = None;
            for _ in 0..rounds {
                q = std::hint::black_box(grasp_quality(&contacts, com, &opts));
            }
            let per = start.elapsed() / rounds;
            println!("{name}: {q:?}: {per:?} per grasp");
            assert!(q.is_some_and(|q| q.force_closure));
            assert!(per < budget, "{name}: {per:?}");
        }
    }
}
