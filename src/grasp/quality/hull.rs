//! The inscribed radius of a 6-D convex hull: how far the origin is from the boundary of the
//! convex hull of a point set, or 0 when it is not inside. Use it through [`inscribed_radius`];
//! [`grasp_quality`](super::grasp_quality) does, with the wrenches of a grasp as the points,
//! for the Ferrari-Canny epsilon. Nothing here knows about grasps.
//!
//! The search (see [`expanding_polytope`]) grows an inner polytope of hull vertices only where
//! it is closest to the origin, so it builds a small part of the hull and ends with a
//! certificate: a lower and an upper bound of the radius that agree.

use std::cell::RefCell;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Dimension of the space.
const DIM: usize = 6;
/// A point of the space.
pub(super) type Point = [f64; DIM];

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
pub(super) const RADIUS_RESOLUTION: f64 = 1e-5;

/// Radius of the largest origin-centred ball inside the convex hull of `points`; 0 when the
/// origin is not inside by more than `RADIUS_RESOLUTION` times the largest point norm.
pub(super) fn inscribed_radius(points: &[Point]) -> f64 {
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
pub(super) fn joggled(points: &[Point], scale: f64, attempt: usize) -> Vec<Point> {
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
pub(super) struct Inconsistent(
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
    normal: Point,
    /// `normal . x` on the face: the signed distance of the origin behind it.
    offset: f64,
    /// Bound on the height of the face's vertices above or below the plane: the face itself
    /// is at least `offset - error` from the origin.
    error: f64,
}

impl Plane {
    /// Signed height of `p` above the plane.
    fn height(&self, p: &Point) -> f64 {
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
pub(super) fn expanding_polytope(points: &[Point]) -> Result<f64, Inconsistent> {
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
fn initial_simplex(points: &[Point]) -> Option<[u32; DIM + 1]> {
    let farthest = |values: &mut dyn Iterator<Item = f64>| {
        values
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    };
    let first = farthest(&mut points.iter().map(|p| dot(p, p))).0;
    let mut chosen = [first as u32; DIM + 1];
    // Every point's offset from the first, minus its projection on the directions chosen so
    // far (modified Gram-Schmidt, one direction at a time).
    let mut residuals: Vec<Point> = points
        .iter()
        .map(|p| std::array::from_fn(|k| p[k] - points[first][k]))
        .collect();
    let mut basis: Vec<Point> = Vec::with_capacity(DIM);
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
    points: &'a [Point],
    /// A point strictly inside every face (the initial simplex's centroid), to orient normals.
    interior: Point,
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
    fn new(points: &'a [Point], interior: Point, mut buffers: Buffers) -> Hull<'a> {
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
fn ridge_plane((removed, kept): (&Plane, &Plane), p: &Point, interior: &Point) -> Option<Plane> {
    let (a, b) = (-kept.height(p), removed.height(p));
    let mut normal: Point = std::array::from_fn(|k| a * removed.normal[k] + b * kept.normal[k]);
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
fn plane(points: &[Point], verts: &[u32; DIM], interior: &Point) -> Result<Plane, Inconsistent> {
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
pub(super) fn dot(a: &Point, b: &Point) -> f64 {
    (a[0] * b[0] + a[1] * b[1]) + (a[2] * b[2] + a[3] * b[3]) + (a[4] * b[4] + a[5] * b[5])
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use rapier3d::na;

    fn unit(i: usize, s: f64) -> Point {
        let mut w = [0.0; DIM];
        w[i] = s;
        w
    }

    fn hypercube(offset: Point) -> Vec<Point> {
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
        let cross: Vec<Point> = (0..DIM)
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
        let flat: Vec<Point> = hypercube([0.0; DIM])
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
    /// The grasp-level tests of `quality` check epsilon against it too.
    pub(in crate::grasp::quality) fn brute_force_radius(points: &[Point]) -> f64 {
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
            let points: Vec<Point> = (0..count)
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
}
