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
//! hull. That gives the answer with a certificate and builds a small part of the 6-D hull.

use std::cell::RefCell;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use rapier3d::na;
use serde::{Deserialize, Serialize};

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

// ---------------------------------------------------------------------------------------------
// Inscribed radius of a 6-D point hull.

/// Dimension of wrench space.
const DIM: usize = 6;
/// A point of wrench space.
type Wrench = [f64; DIM];

/// Per-attempt joggle amplitudes, as fractions of the largest point norm. The first suffices in
/// practice; the second is a retry after a numerical inconsistency (Qhull's "QJ" strategy).
/// 1e-6 keeps the thinnest faces about 1e-6 thick, so their normals are good to ~1e-10, far
/// below the joggle itself, which is what makes the visibility tests reliable.
const JOGGLE: [f64; 2] = [1e-6, 4e-6];
/// Seed of the joggle (attempt `k` uses `JOGGLE_SEED + k`).
const JOGGLE_SEED: u64 = 0x6772_6173_7062_6564;
/// A point is beyond a face when above its plane by more than this (scaled units).
const VISIBLE_TOL: f64 = 1e-9;
/// The search stops when the closest face's support gap is below this; must exceed
/// `VISIBLE_TOL` so that the point it adds is always beyond the face it came from.
const CONVERGED_TOL: f64 = 2e-9;
/// A new face may bulge past a kept neighbour's far vertex by at most this; more means the
/// apex was really beyond that neighbour too (it was level with it within `VISIBLE_TOL`, and a
/// sliver of a new face amplified that), so the neighbour is removed as well.
const CONVEXITY_TOL: f64 = 1e-9;
/// A plane derived from its neighbours' (see `ridge_plane`) must be known to pass this close to
/// each of its vertices, or it is recomputed from them (a QR factorisation achieves ~1e-16).
/// The certificate uses the bound itself, so this only trades recomputation against the tilt
/// it allows the thinnest faces (up to 1e-7 at the joggle's 1e-6 thickness), which can sway a
/// visibility test: such slips are what the repairs and consistency checks are there for.
const RIDGE_PLANE_TOL: f64 = 1e-13;
/// Rounding added to a derived plane's error bound: a few ulps of the unit-scale heights.
const RIDGE_PLANE_ROUNDING: f64 = 1e-15;
/// Such repairs allowed in one expansion before the hull is declared inconsistent.
const MAX_REPAIRS: usize = 64;
/// Radii at or below this (scaled units) are reported as 0. It exceeds the largest joggle
/// displacement, sqrt(6) * 4e-6, so a flat hull never reads as force closure.
const RADIUS_RESOLUTION: f64 = 1e-5;

/// Radius of the largest origin-centred ball inside the convex hull of `points`; 0 when the
/// origin is not inside by more than `RADIUS_RESOLUTION` times the largest point norm.
fn inscribed_radius(points: &[Wrench]) -> f64 {
    let scale = points.iter().map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
    if points.len() <= DIM || !(scale.is_finite() && scale > 0.0) {
        return 0.0;
    }
    for attempt in 0..JOGGLE.len() {
        let scaled = joggled(points, scale, attempt);
        if let Ok(radius) = expanding_polytope(&scaled) {
            return if radius > RADIUS_RESOLUTION {
                radius * scale
            } else {
                0.0
            };
        }
    }
    // Both attempts were numerically inconsistent: claim nothing rather than a wrong number.
    0.0
}

/// `points` divided by `scale` (so that every tolerance is absolute) and moved by the joggle of
/// `attempt`: uniform in `[-JOGGLE[attempt], JOGGLE[attempt]]` per coordinate, from a fixed seed.
fn joggled(points: &[Wrench], scale: f64, attempt: usize) -> Vec<Wrench> {
    let amplitude = JOGGLE[attempt];
    let mut rng = ChaCha8Rng::seed_from_u64(JOGGLE_SEED + attempt as u64);
    points
        .iter()
        .map(|p| {
            let mut q = [0.0; DIM];
            for (q, p) in q.iter_mut().zip(p) {
                *q = p / scale + amplitude * (2.0 * rng.random::<f64>() - 1.0);
            }
            q
        })
        .collect()
}

/// The hull became numerically inconsistent (non-manifold or folded), and why.
#[derive(Debug)]
struct Inconsistent(
    // Read only through `Debug`, in test failure messages.
    #[allow(dead_code)] &'static str,
);

/// Adjacency of a simplicial face of the inner polytope (kept apart from its plane and its
/// visibility flags, which the ridge rotations of an expansion read far more often).
#[derive(Clone, Copy)]
struct Face {
    /// Indices of its vertices.
    verts: [u32; DIM],
    /// `neighbours[i]` shares every vertex but `verts[i]`.
    neighbours: [u32; DIM],
    /// `mirror[i]` is the slot of this face in `neighbours[i]`'s own `neighbours`.
    mirror: [u8; DIM],
    /// While the face is being removed: the new face built on the ridge across each slot.
    spawned: [u32; DIM],
}

/// Per-slot bookkeeping of a [`Face`].
#[derive(Clone, Copy)]
struct State {
    /// Expansion in which the face's visibility was last tested.
    tested: u32,
    /// Expansion from whose apex the face was last found visible (0: never): the faces with
    /// `beyond == epoch` are those the current expansion removes.
    beyond: u32,
    /// Times the slot has been (re)filled, to tell stale heap entries.
    generation: u32,
    /// The slot holds a face of Q.
    alive: bool,
}

/// A face's hyperplane.
#[derive(Clone, Copy)]
struct Plane {
    /// Outward unit normal.
    normal: Wrench,
    /// `normal . x` on the face: the signed distance of the origin behind it.
    offset: f64,
    /// Bound on the height of the face's vertices above or below the plane: the face itself
    /// is at least `offset - error` from the origin.
    error: f64,
}

impl Plane {
    /// Signed height of `p` above the plane.
    fn height(&self, p: &Wrench) -> f64 {
        dot(&self.normal, p) - self.offset
    }
}

/// Heap entry ordering faces by increasing offset (ties by slot, for determinism). Face
/// slots are reused, so an entry also names the generation of the face it was made for.
struct Entry {
    offset: f64,
    face: u32,
    generation: u32,
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: `BinaryHeap` is a max-heap and the closest face must come first.
        other
            .offset
            .total_cmp(&self.offset)
            .then_with(|| other.face.cmp(&self.face))
            .then_with(|| other.generation.cmp(&self.generation))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

/// Expanding-polytope search (EPA, as in collision detection's penetration depth) for the
/// distance from the origin to the boundary of the hull of `points` (max norm ~1, general
/// position). The inner polytope Q starts as a large simplex of points; repeatedly its face F
/// of smallest signed offset d is taken and the hull's support value h in F's normal found.
/// Since Q is inside the hull, its inscribed radius d (when positive) is a lower bound, and
/// every support value an upper bound: the search ends when the least one found meets d, or
/// when h <= 0 proves the origin outside. Otherwise the support point is beyond F and becomes
/// a vertex of Q. Every expansion adds a new hull vertex, so the search ends after at most
/// `points.len()` of them.
///
/// The lower bound needs only that Q's faces form a closed surface around the origin with
/// every face (within its plane's `error`) at least d from it and every vertex in the hull; it
/// survives the tiny folds that rounding may leave, so the answer stays certified.
fn expanding_polytope(points: &[Wrench]) -> Result<f64, Inconsistent> {
    let Some(simplex) = initial_simplex(points) else {
        // Every point is within the resolution of a hyperplane, which bounds the radius.
        return Ok(0.0);
    };
    let mut interior = [0.0; DIM];
    for &v in &simplex {
        for (c, p) in interior.iter_mut().zip(&points[v as usize]) {
            *c += p / (DIM + 1) as f64;
        }
    }
    let mut hull = Hull::new(points, interior, BUFFERS.take());
    let result = hull.search(&simplex);
    BUFFERS.set(hull.buffers);
    result
}

thread_local! {
    /// Buffers reused by the searches on a thread: one search fills a few hundred kilobytes,
    /// and fresh allocations would spend a good part of its time in page faults.
    static BUFFERS: RefCell<Buffers> = RefCell::new(Buffers::default());
}

/// Seven affinely independent points chosen greedily, each the farthest from the affine hull of
/// those before (as Quickhull starts). `None` when all points are within `RADIUS_RESOLUTION` of
/// a lower-dimensional flat: the hull is then too thin to contain a ball of that radius.
fn initial_simplex(points: &[Wrench]) -> Option<[u32; DIM + 1]> {
    let farthest = |values: &mut dyn Iterator<Item = f64>| {
        values
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    };
    let first = farthest(&mut points.iter().map(|p| dot(p, p))).0;
    let mut chosen = [first as u32; DIM + 1];
    // Every point's offset from the first, minus its projection on the directions chosen so
    // far (modified Gram-Schmidt, one direction at a time).
    let mut residuals: Vec<Wrench> = points
        .iter()
        .map(|p| std::array::from_fn(|k| p[k] - points[first][k]))
        .collect();
    let mut basis: Vec<Wrench> = Vec::with_capacity(DIM);
    for slot in chosen.iter_mut().skip(1) {
        let (best, _) = farthest(&mut residuals.iter().map(|r| dot(r, r)));
        // A second pass against the basis restores the orthogonality the first one loses on
        // nearly dependent points.
        let mut direction = residuals[best];
        for e in &basis {
            let c = dot(&direction, e);
            direction.iter_mut().zip(e).for_each(|(d, e)| *d -= c * e);
        }
        let distance = dot(&direction, &direction).sqrt();
        if distance.is_nan() || distance <= RADIUS_RESOLUTION {
            return None;
        }
        direction.iter_mut().for_each(|d| *d /= distance);
        for r in residuals.iter_mut() {
            let c = dot(r, &direction);
            r.iter_mut().zip(&direction).for_each(|(r, e)| *r -= c * e);
        }
        basis.push(direction);
        *slot = best as u32;
    }
    Some(chosen)
}

/// The inner polytope of [`expanding_polytope`].
struct Hull<'a> {
    points: &'a [Wrench],
    /// A point strictly inside every face (the initial simplex's centroid), to orient normals.
    interior: Wrench,
    /// Expansions so far.
    epoch: u32,
    /// The least support value found: an upper bound of the radius.
    upper: f64,
    buffers: Buffers,
}

/// The storage of a [`Hull`], kept between searches (see `BUFFERS`).
#[derive(Default)]
struct Buffers {
    /// Face slots, alive or free for reuse.
    faces: Vec<Face>,
    /// `planes[i]` belongs to `faces[i]`.
    planes: Vec<Plane>,
    /// Per slot: visibility marks, liveness and generation, packed for the flood's scans.
    state: Vec<State>,
    /// Slots of removed faces, for reuse: keeping the faces compact keeps them in cache.
    free: Vec<u32>,
    heap: BinaryHeap<Entry>,
    /// Each point is a vertex of Q.
    in_hull: Vec<bool>,
    stack: Vec<u32>,
    visible: Vec<u32>,
    /// Faces planned by the current expansion.
    pending: Vec<Pending>,
    /// Slots of the faces made by the current expansion, in the order of `pending`.
    made: Vec<u32>,
}

/// A face planned by [`Hull::horizon`]: the horizon ridge across slot `slot` of visible face
/// `removed`, coned to the apex.
struct Pending {
    verts: [u32; DIM],
    removed: u32,
    /// Slot of the apex in `verts` (the slot of `removed` across from `kept`).
    slot: usize,
    /// The kept face across the horizon ridge.
    kept: u32,
    /// Slot of `removed` in the kept face's neighbours.
    back: usize,
    plane: Plane,
}

impl<'a> Hull<'a> {
    /// An empty polytope over `points`, in `buffers` cleared of any earlier search.
    fn new(points: &'a [Wrench], interior: Wrench, mut buffers: Buffers) -> Hull<'a> {
        let b = &mut buffers;
        b.faces.clear();
        b.planes.clear();
        b.state.clear();
        b.free.clear();
        b.heap.clear();
        b.in_hull.clear();
        b.in_hull.resize(points.len(), false);
        Hull {
            points,
            interior,
            epoch: 0,
            upper: f64::INFINITY,
            buffers,
        }
    }

    /// Runs the search of [`expanding_polytope`] from the initial simplex.
    fn search(&mut self, simplex: &[u32; DIM + 1]) -> Result<f64, Inconsistent> {
        for &v in simplex {
            self.buffers.in_hull[v as usize] = true;
        }
        for omitted in 0..=DIM {
            let mut verts = [0; DIM];
            let mut neighbours = [0; DIM];
            let mut mirror = [0; DIM];
            for (slot, k) in (0..=DIM).filter(|&k| k != omitted).enumerate() {
                verts[slot] = simplex[k];
                // Face k omits vertex k, so it is the neighbour across from vertex k; there,
                // this face is across from the vertex this one omits.
                neighbours[slot] = k as u32;
                mirror[slot] = (if omitted < k { omitted } else { omitted - 1 }) as u8;
            }
            let plane = plane(self.points, &verts, &self.interior)?;
            self.push_face(verts, neighbours, mirror, plane);
        }

        loop {
            let Some(entry) = self.buffers.heap.pop() else {
                // Every face left is at least `upper` away, which no face is queued beyond:
                // the bounds have met.
                return if self.upper.is_finite() {
                    Ok(self.upper)
                } else {
                    Err(Inconsistent("no face left"))
                };
            };
            let face = entry.face as usize;
            let b = &self.buffers;
            let state = b.state[face];
            if !state.alive || state.generation != entry.generation {
                continue;
            }
            let Plane { normal, offset, .. } = b.planes[face];
            let (best, support) = self
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, dot(&normal, p)))
                .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
            if support <= RADIUS_RESOLUTION {
                // The whole hull lies (within resolution) behind a plane through the origin.
                return Ok(0.0);
            }
            self.upper = self.upper.min(support);
            if self.upper - offset <= CONVERGED_TOL {
                // The closest face of Q (a lower bound once positive, which it is as `upper`
                // exceeds the resolution) meets the best upper bound.
                return Ok(offset);
            }
            if b.in_hull[best] {
                // A vertex of Q beyond one of Q's own faces: the faces are inconsistent.
                return Err(Inconsistent("vertex beyond its own hull"));
            }
            self.expand(best, face)?;
        }
    }

    /// Adds a face (in a free slot if there is one) and queues it; returns its slot.
    fn push_face(
        &mut self,
        verts: [u32; DIM],
        neighbours: [u32; DIM],
        mirror: [u8; DIM],
        plane: Plane,
    ) -> u32 {
        let b = &mut self.buffers;
        let value = Face {
            verts,
            neighbours,
            mirror,
            spawned: [u32::MAX; DIM],
        };
        let face = match b.free.pop() {
            Some(face) => {
                let i = face as usize;
                b.faces[i] = value;
                b.planes[i] = plane;
                b.state[i] = State {
                    tested: 0,
                    beyond: 0,
                    generation: b.state[i].generation.wrapping_add(1),
                    alive: true,
                };
                face
            }
            None => {
                b.faces.push(value);
                b.planes.push(plane);
                b.state.push(State {
                    tested: 0,
                    beyond: 0,
                    generation: 0,
                    alive: true,
                });
                (b.faces.len() - 1) as u32
            }
        };
        // A face beyond the best upper bound can never be the closest one that ends the
        // search, so it need not be queued.
        if plane.offset < self.upper {
            b.heap.push(Entry {
                offset: plane.offset,
                face,
                generation: b.state[face as usize].generation,
            });
        }
        face
    }

    /// Makes point `apex`, which is beyond face `start`, a vertex: removes every face it is
    /// beyond (a connected patch) and cones the patch's boundary to it.
    fn expand(&mut self, apex: usize, start: usize) -> Result<(), Inconsistent> {
        self.epoch += 1;
        self.buffers.visible.clear();
        self.flood(start, apex);
        let mut repairs = 0;
        while let Some(bulging) = self.horizon(apex)? {
            // A kept face the apex is (within tolerance) level with made the new surface
            // fold over it: it was really visible, so remove it too.
            repairs += 1;
            if repairs > MAX_REPAIRS {
                return Err(Inconsistent("too many repairs"));
            }
            self.flood(bulging as usize, apex);
        }

        // Commit: the new faces replace the visible patch, and the kept neighbours across the
        // horizon are re-linked to them. The removed faces' slots are freed only afterwards:
        // linking the new faces walks through them.
        let mut made = std::mem::take(&mut self.buffers.made);
        made.clear();
        for k in 0..self.buffers.pending.len() {
            let new = &self.buffers.pending[k];
            let (verts, removed, slot, kept, back, plane) = (
                new.verts,
                new.removed,
                new.slot,
                new.kept,
                new.back,
                new.plane,
            );
            let mut neighbours = [u32::MAX; DIM];
            let mut mirror = [0; DIM];
            neighbours[slot] = kept;
            mirror[slot] = back as u8;
            let index = self.push_face(verts, neighbours, mirror, plane);
            made.push(index);
            let b = &mut self.buffers;
            let kept = &mut b.faces[kept as usize];
            kept.neighbours[back] = index;
            kept.mirror[back] = slot as u8;
            b.faces[removed as usize].spawned[slot] = index;
        }
        // New faces meet along ridges through the apex. The neighbour across slot m of the
        // face from (removed face f, slot s) shares the 3-face T = f minus slots s and m:
        // rotate around T through removed faces until the horizon, where it was spawned. The
        // link is set both ways, so each shared ridge is walked once.
        for (k, &index) in made.iter().enumerate() {
            let pending = &self.buffers.pending[k];
            let (removed, slot) = (pending.removed, pending.slot);
            for m in (0..DIM).filter(|&m| m != slot) {
                if self.buffers.faces[index as usize].neighbours[m] != u32::MAX {
                    continue;
                }
                let (neighbour, back) = self.rotate(removed, m, slot)?;
                let faces = &mut self.buffers.faces;
                let face = &mut faces[index as usize];
                face.neighbours[m] = neighbour;
                face.mirror[m] = back as u8;
                let other = &mut faces[neighbour as usize];
                other.neighbours[back] = index;
                other.mirror[back] = m as u8;
            }
        }
        self.buffers.made = made;
        let b = &mut self.buffers;
        for &f in &b.visible {
            b.state[f as usize].alive = false;
            b.free.push(f);
        }
        b.in_hull[apex] = true;
        Ok(())
    }

    /// From removed face `face`, which holds a 3-face T and the vertices at `slot` and
    /// `other`, crosses ridges around T (first the one across `slot`) until a kept face lies
    /// across. Returns the new face spawned on that last horizon ridge and the slot, in it, of
    /// its vertex outside the starting face's new face (the `other` vertex reached last).
    fn rotate(
        &self,
        mut face: u32,
        mut slot: usize,
        mut other: usize,
    ) -> Result<(u32, usize), Inconsistent> {
        let b = &self.buffers;
        // Each step enters a different removed face, so at most that many steps.
        for _ in 0..=b.visible.len() {
            let f = &b.faces[face as usize];
            let next = f.neighbours[slot];
            if b.state[next as usize].beyond != self.epoch {
                return match f.spawned[slot] {
                    u32::MAX => Err(Inconsistent("horizon without a face")),
                    spawned => Ok((spawned, other)),
                };
            }
            // `next` holds T, the `other` vertex and a new one (across from `face`): rotate
            // on across the ridge opposite the `other` vertex.
            let n = &b.faces[next as usize];
            let back = f.mirror[slot] as usize;
            let Some(at) = n.verts.iter().position(|&v| v == f.verts[other]) else {
                return Err(Inconsistent("broken adjacency"));
            };
            (face, slot, other) = (next, at, back);
        }
        Err(Inconsistent("endless rotation"))
    }

    /// Marks face `start` visible from point `apex` and floods the visible patch around it,
    /// recording in `visible` each face that is visible for the first time in this expansion.
    fn flood(&mut self, start: usize, apex: usize) {
        let epoch = self.epoch;
        let p = self.points[apex];
        let b = &mut self.buffers;
        b.stack.clear();
        b.state[start].tested = epoch;
        b.state[start].beyond = epoch;
        b.stack.push(start as u32);
        while let Some(f) = b.stack.pop() {
            b.visible.push(f);
            b.faces[f as usize].spawned = [u32::MAX; DIM];
            for s in 0..DIM {
                let g = b.faces[f as usize].neighbours[s] as usize;
                if b.state[g].tested == epoch {
                    continue;
                }
                b.state[g].tested = epoch;
                if b.planes[g].height(&p) > VISIBLE_TOL {
                    b.state[g].beyond = epoch;
                    b.stack.push(g as u32);
                }
            }
        }
    }

    /// Plans the faces coning the horizon (every ridge between a visible face and a kept one)
    /// to `apex` into `pending`. Returns a kept face over which the new surface would fold
    /// (its far vertex above the new face across their ridge), if there is one.
    fn horizon(&mut self, apex: usize) -> Result<Option<u32>, Inconsistent> {
        let b = &mut self.buffers;
        b.pending.clear();
        let p = &self.points[apex];
        for &f in &b.visible {
            let removed = &b.faces[f as usize];
            for s in 0..DIM {
                let g = removed.neighbours[s];
                if b.state[g as usize].beyond == self.epoch {
                    continue;
                }
                let kept = &b.faces[g as usize];
                let mut verts = removed.verts;
                verts[s] = apex as u32;
                let parents = (&b.planes[f as usize], &b.planes[g as usize]);
                let plane = match ridge_plane(parents, p, &self.interior) {
                    Some(plane) => plane,
                    None => plane(self.points, &verts, &self.interior)?,
                };
                let back = removed.mirror[s] as usize;
                if kept.neighbours[back] != f {
                    return Err(Inconsistent("broken adjacency"));
                }
                if plane.height(&self.points[kept.verts[back] as usize]) > CONVEXITY_TOL {
                    return Ok(Some(g));
                }
                b.pending.push(Pending {
                    verts,
                    removed: f,
                    slot: s,
                    kept: g,
                    back,
                    plane,
                });
            }
        }
        Ok(None)
    }
}

/// The plane of a new face (a horizon ridge between faces with planes `removed` and `kept`,
/// plus the apex `p`) from those two planes, when that is accurate enough: the normal of any
/// plane through the ridge lies in the span of theirs, and `a n_removed + b n_kept` with
/// `(a, b) = (-h_kept, h_removed)` (h = height of `p` above each) is the one through `p`,
/// pointing outwards. Its offset is `a o_removed + b o_kept` over the same norm, and the
/// ridge's vertices are off it by at most `(|a| e_removed + |b| e_kept) / norm` (e = the
/// parents' error bounds), plus rounding. A few dozen flops against a QR factorisation's few
/// hundred; `None` (use [`plane`]) when that bound exceeds `RIDGE_PLANE_TOL` or `interior`
/// is not behind the result.
fn ridge_plane((removed, kept): (&Plane, &Plane), p: &Wrench, interior: &Wrench) -> Option<Plane> {
    let (a, b) = (-kept.height(p), removed.height(p));
    let mut normal: Wrench = std::array::from_fn(|k| a * removed.normal[k] + b * kept.normal[k]);
    let length = dot(&normal, &normal).sqrt();
    // The two normals (nearly) cancel: the combination is mostly rounding.
    if length.is_nan() || length <= 1e-6 * (a.abs() + b.abs()) {
        return None;
    }
    normal.iter_mut().for_each(|n| *n /= length);
    let plane = Plane {
        normal,
        offset: (a * removed.offset + b * kept.offset) / length,
        error: (a.abs() * removed.error + b.abs() * kept.error) / length + RIDGE_PLANE_ROUNDING,
    };
    (plane.error <= RIDGE_PLANE_TOL && plane.height(interior) < 0.0).then_some(plane)
}

/// The plane through the six points `verts`, as (outward unit normal, offset), oriented so that
/// `interior` is behind it. The normal is the last column of the Householder QR factor of the
/// five edge vectors, which stays accurate for thin faces where a cofactor formula would not.
fn plane(points: &[Wrench], verts: &[u32; DIM], interior: &Wrench) -> Result<Plane, Inconsistent> {
    let origin = points[verts[0] as usize];
    let mut columns = [[0.0; DIM]; DIM - 1];
    for (column, &v) in columns.iter_mut().zip(&verts[1..]) {
        for (c, (a, b)) in column
            .iter_mut()
            .zip(points[v as usize].iter().zip(&origin))
        {
            *c = a - b;
        }
    }
    let mut reflectors = [[0.0; DIM]; DIM - 1];
    for k in 0..DIM - 1 {
        let norm = columns[k][k..].iter().map(|v| v * v).sum::<f64>().sqrt();
        let alpha = if columns[k][k] > 0.0 { -norm } else { norm };
        let mut v = [0.0; DIM];
        v[k..].copy_from_slice(&columns[k][k..]);
        v[k] -= alpha;
        let vv = dot(&v, &v);
        if vv > 0.0 {
            for column in columns.iter_mut().skip(k + 1) {
                let c = 2.0 * dot(&v, column) / vv;
                for (x, v) in column.iter_mut().zip(&v) {
                    *x -= c * v;
                }
            }
            for x in v.iter_mut() {
                *x /= vv.sqrt();
            }
        }
        reflectors[k] = v;
    }
    // normal = H_0 H_1 ... H_4 e_5, with H = I - 2 v v^T for the unit reflectors v.
    let mut normal = [0.0; DIM];
    normal[DIM - 1] = 1.0;
    for v in reflectors.iter().rev() {
        let c = 2.0 * dot(v, &normal);
        for (n, v) in normal.iter_mut().zip(v) {
            *n -= c * v;
        }
    }
    let heights: [f64; DIM] = std::array::from_fn(|k| dot(&normal, &points[verts[k] as usize]));
    let mut offset = heights.iter().sum::<f64>() / DIM as f64;
    // Measured, plus rounding: the bound that derived planes build on.
    let error = heights
        .iter()
        .map(|h| (h - offset).abs())
        .fold(RIDGE_PLANE_ROUNDING, f64::max);
    let depth = offset - dot(&normal, interior);
    if !depth.is_finite() || depth.abs() < 1e-12 {
        return Err(Inconsistent("face through the interior point"));
    }
    if depth < 0.0 {
        for n in normal.iter_mut() {
            *n = -*n;
        }
        offset = -offset;
    }
    Ok(Plane {
        normal,
        offset,
        error,
    })
}

/// Dot product, written out: the hull search spends much of its time here, and the unrolled
/// form is what the optimiser turns into a handful of instructions.
fn dot(a: &Wrench, b: &Wrench) -> f64 {
    (a[0] * b[0] + a[1] * b[1]) + (a[2] * b[2] + a[3] * b[3]) + (a[4] * b[4] + a[5] * b[5])
}

#[cfg(test)]
mod tests {
    use super::*;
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

    // --- the inscribed radius on its own ---------------------------------------------------

    fn unit(i: usize, s: f64) -> Wrench {
        let mut w = [0.0; DIM];
        w[i] = s;
        w
    }

    fn hypercube(offset: Wrench) -> Vec<Wrench> {
        (0..1 << DIM)
            .map(|bits: usize| {
                let mut w = offset;
                for (i, x) in w.iter_mut().enumerate() {
                    *x += if bits >> i & 1 == 1 { 1.0 } else { -1.0 };
                }
                w
            })
            .collect()
    }

    #[test]
    fn inscribed_radius_of_regular_polytopes() {
        // Cross-polytope: its facets are at 1/sqrt(6).
        let cross: Vec<Wrench> = (0..DIM)
            .flat_map(|i| [unit(i, 1.0), unit(i, -1.0)])
            .collect();
        assert!((inscribed_radius(&cross) - 1.0 / 6f64.sqrt()).abs() < 1e-5);
        // Hypercube: 64 vertices, 32 on each facet, so heavily degenerate without the joggle.
        assert!((inscribed_radius(&hypercube([0.0; DIM])) - 1.0).abs() < 2e-5);
        // Off-centre: the nearest facet is the one the offset approaches most.
        let offset = [0.3, -0.1, 0.55, 0.0, -0.2, 0.05];
        assert!((inscribed_radius(&hypercube(offset)) - 0.45).abs() < 2e-5);
        // Origin outside, and origin exactly on a facet.
        assert_eq!(
            inscribed_radius(&hypercube([0.0, 0.0, 1.5, 0.0, 0.0, 0.0])),
            0.0
        );
        assert_eq!(
            inscribed_radius(&hypercube([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])),
            0.0
        );
        // Fewer than seven points, or all in a hyperplane, hold no ball.
        assert_eq!(inscribed_radius(&cross[..6]), 0.0);
        let flat: Vec<Wrench> = hypercube([0.0; DIM])
            .into_iter()
            .map(|mut w| {
                w[5] = 0.0;
                w
            })
            .collect();
        assert_eq!(inscribed_radius(&flat), 0.0);
    }

    /// Independent reference: every 6-subset whose hyperplane has all points on one side is a
    /// facet; the radius is the smallest facet distance, 0 if the origin is beyond any facet.
    /// The normal is the generalised cross product of the edges (5x5 cofactors).
    fn brute_force_radius(points: &[Wrench]) -> f64 {
        let n = points.len();
        if n <= DIM {
            // No 6-simplex, so no interior.
            return 0.0;
        }
        let mut best = f64::INFINITY;
        let mut idx: Vec<usize> = (0..DIM).collect();
        loop {
            let p0 = points[idx[0]];
            let edges = na::SMatrix::<f64, 5, 6>::from_fn(|r, c| points[idx[r + 1]][c] - p0[c]);
            let mut normal = [0.0; DIM];
            for (c, x) in normal.iter_mut().enumerate() {
                let minor = na::SMatrix::<f64, 5, 5>::from_fn(|r, k| {
                    edges[(r, if k < c { k } else { k + 1 })]
                });
                *x = if c % 2 == 0 { 1.0 } else { -1.0 } * minor.determinant();
            }
            let length = dot(&normal, &normal).sqrt();
            if length > 1e-9 {
                normal.iter_mut().for_each(|x| *x /= length);
                let offset = dot(&normal, &p0);
                let side: Vec<f64> = points.iter().map(|p| dot(&normal, p) - offset).collect();
                let below = side.iter().all(|&s| s <= 1e-9);
                let above = side.iter().all(|&s| s >= -1e-9);
                let distance = if below {
                    Some(offset)
                } else if above {
                    Some(-offset)
                } else {
                    None
                };
                if let Some(d) = distance {
                    if d <= 0.0 {
                        return 0.0;
                    }
                    best = best.min(d);
                }
            }
            // Next combination in lexicographic order.
            let Some(i) = (0..DIM).rev().find(|&i| idx[i] < n - DIM + i) else {
                // No facet at all: the points are flat.
                return if best.is_finite() { best } else { 0.0 };
            };
            idx[i] += 1;
            for j in i + 1..DIM {
                idx[j] = idx[j - 1] + 1;
            }
        }
    }

    #[test]
    fn inscribed_radius_matches_facet_enumeration_on_random_hulls() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut inside = 0;
        for case in 0..40 {
            let count = 9 + case % 5;
            let shift = 0.6 * (rng.random::<f64>() - 0.5);
            let points: Vec<Wrench> = (0..count)
                .map(|_| std::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0 + shift))
                .collect();
            let expected = brute_force_radius(&points);
            let got = inscribed_radius(&points);
            let scale = points.iter().map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
            let expected = if expected > RADIUS_RESOLUTION * scale {
                expected
            } else {
                0.0
            };
            assert!(
                (got - expected).abs() < 1e-5 * scale,
                "case {case}: {got} vs {expected}"
            );
            inside += usize::from(expected > 0.0);
        }
        // The cases must exercise both outcomes.
        assert!(inside > 5 && inside < 35, "{inside}");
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
