//! Turning hits into the clouds models consume: farthest-point or random sampling to a fixed
//! size, the benchmark's unit-sphere normalisation, full-shape sampling of a mesh surface and
//! fusion of several views.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use serde::{Deserialize, Serialize};

use super::cloud::PointCloud;
use crate::asset::ObjectAsset;

/// How a cloud is brought to a fixed number of points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SamplingMethod {
    /// Farthest-point sampling (the benchmark's and PointNet++'s choice): even coverage.
    #[default]
    Farthest,
    /// Uniformly random, without replacement.
    Random,
}

/// Farthest-point sampling runs on at most this many times the requested points.
pub const FPS_POOL_FACTOR: usize = 4;

/// The indices of `n` points of `points`, chosen by `method`, deterministic from `seed`.
///
/// When there are fewer than `n` points, every point is taken once and the rest of the
/// selection repeats them in a seeded random order, so the result always has `n` entries
/// (models take fixed-size input); an empty input gives an empty selection.
pub fn sample_indices(
    points: &[[f32; 3]],
    n: usize,
    method: SamplingMethod,
    seed: u64,
) -> Vec<usize> {
    let m = points.len();
    if m == 0 || n == 0 {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    if m <= n {
        let mut out: Vec<usize> = (0..m).collect();
        while out.len() < n {
            out.push(rng.random_range(0..m));
        }
        return out;
    }
    match method {
        SamplingMethod::Random => {
            // A partial Fisher-Yates shuffle: the first n of a seeded permutation.
            let mut idx: Vec<usize> = (0..m).collect();
            for i in 0..n {
                let j = rng.random_range(i..m);
                idx.swap(i, j);
            }
            idx.truncate(n);
            idx
        }
        SamplingMethod::Farthest => {
            // Farthest-point sampling costs n·m; a dense view (m in the tens of thousands)
            // is first thinned to FPS_POOL_FACTOR·n points at random, which leaves the even
            // coverage FPS is for and bounds a view's cost.
            let pool_size = FPS_POOL_FACTOR * n;
            if m > pool_size {
                let pool = sample_indices(points, pool_size, SamplingMethod::Random, rng.random());
                let pooled: Vec<[f32; 3]> = pool.iter().map(|&i| points[i]).collect();
                return farthest_point_indices(&pooled, n, 0)
                    .into_iter()
                    .map(|i| pool[i])
                    .collect();
            }
            farthest_point_indices(points, n, rng.random_range(0..m))
        }
    }
}

/// Farthest-point sampling from `start`: each next point is the one farthest from those
/// already chosen; ties go to the lowest index, so the result is deterministic.
///
/// The points are cut into blocks of [`FPS_BLOCK`] consecutive points (pixels of a view are
/// neighbours in space) with their bounding boxes and their largest distance to the chosen
/// set. A new centre farther from a block's box than that largest distance changes none of
/// its points, so the block is skipped; late in the sampling, when the distances are small,
/// almost every block is. The points that are visited see exactly the operations of the plain
/// O(n·m) algorithm ([`farthest_point_indices_plain`], kept as the tests' reference), so the
/// result is bit-identical to it.
fn farthest_point_indices(points: &[[f32; 3]], n: usize, start: usize) -> Vec<usize> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { farthest_point_indices_avx2(points, n, start) };
    }
    farthest_point_indices_blocked(points, n, start, update_block_portable)
}

/// Points per block of the pruned farthest-point search: eight vectors of eight lanes.
const FPS_BLOCK: usize = 64;

/// Coordinates laid out as three arrays, so the distance loop vectorises.
struct Coords {
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
}

impl Coords {
    fn new(points: &[[f32; 3]]) -> Self {
        Coords {
            xs: points.iter().map(|p| p[0]).collect(),
            ys: points.iter().map(|p| p[1]).collect(),
            zs: points.iter().map(|p| p[2]).collect(),
        }
    }
}

/// Lowers `nearest[i]` to the squared distance from centre `c` for the points of `range`
/// and returns their largest `nearest` with its lowest index.
type BlockUpdate = fn(&Coords, &mut [f32], std::ops::Range<usize>, [f32; 3]) -> (f32, u32);

/// The farthest-point search over blocks, with `update` doing the per-point work.
#[inline(always)]
fn farthest_point_indices_blocked(
    points: &[[f32; 3]],
    n: usize,
    start: usize,
    update: BlockUpdate,
) -> Vec<usize> {
    // The search runs on the points reordered into compact blocks; inside a block the points
    // keep their original order, so a block's lowest position holding a tie is also its
    // lowest original index.
    let order = compact_block_order(points);
    let reordered: Vec<[f32; 3]> = order.iter().map(|&i| points[i as usize]).collect();
    let coords = Coords::new(&reordered);
    let m = points.len();
    let ranges: Vec<std::ops::Range<usize>> = (0..m)
        .step_by(FPS_BLOCK)
        .map(|b| b..(b + FPS_BLOCK).min(m))
        .collect();
    let boxes: Vec<([f32; 3], [f32; 3])> = ranges
        .iter()
        .map(|r| bounds(&reordered[r.clone()]))
        .collect();
    let mut nearest = vec![f32::INFINITY; m];
    // Every block's largest distance to the chosen set, and the lowest original index
    // holding it.
    let mut block_best: Vec<(f32, u32)> = ranges
        .iter()
        .map(|r| (f32::INFINITY, order[r.start]))
        .collect();
    let mut out = Vec::with_capacity(n);
    let mut current = start;
    for _ in 0..n {
        out.push(current);
        let c = points[current];
        for ((range, (lo, hi)), best) in ranges.iter().zip(&boxes).zip(&mut block_best) {
            // The squared distance from `c` to the box bounds every point's from below; the
            // factor covers the rounding of both distances (a few ulp each), so a skipped
            // block really has no point whose distance would have dropped.
            let gap = |k: usize| (lo[k] - c[k]).max(c[k] - hi[k]).max(0.0);
            let (gx, gy, gz) = (gap(0), gap(1), gap(2));
            let box_distance = gx * gx + gy * gy + gz * gz;
            if box_distance * (1.0 - 1e-5) > best.0 {
                continue;
            }
            let (distance, position) = update(&coords, &mut nearest, range.clone(), c);
            *best = (distance, order[position as usize]);
        }
        // The largest distance over the blocks, ties to the lowest original index.
        let mut global = (f32::NEG_INFINITY, u32::MAX);
        for &b in &block_best {
            if b.0 > global.0 || (b.0 == global.0 && b.1 < global.1) {
                global = b;
            }
        }
        current = global.1 as usize;
    }
    out
}

/// The axis-aligned bounding box (min, max corners) of `points`.
fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    points.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        },
    )
}

/// A permutation of the points (new position -> original index) that groups them into
/// spatially compact runs of [`FPS_BLOCK`]: sorted along a Morton curve over their bounding
/// box, cut into blocks, each block back in original order.
fn compact_block_order(points: &[[f32; 3]]) -> Vec<u32> {
    let (lo, hi) = bounds(points);
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max);
    let scale = if extent > 0.0 { 1023.0 / extent } else { 0.0 };
    // Ten bits per axis, interleaved.
    let spread = |v: u32| -> u64 {
        let mut out = 0u64;
        for bit in 0..10 {
            out |= u64::from((v >> bit) & 1) << (3 * bit);
        }
        out
    };
    let code = |p: &[f32; 3]| -> u64 {
        let q = |k: usize| (((p[k] - lo[k]) * scale) as u32).min(1023);
        spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2)
    };
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (code(p), i as u32))
        .collect();
    keyed.sort_unstable();
    let mut order: Vec<u32> = keyed.into_iter().map(|(_, i)| i).collect();
    for block in order.chunks_mut(FPS_BLOCK) {
        block.sort_unstable();
    }
    order
}

/// [`BlockUpdate`] in plain Rust: eight independent running maxima, a reduction the compiler
/// can vectorise without reordering float operations, then the scalar tail.
fn update_block_portable(
    coords: &Coords,
    nearest: &mut [f32],
    range: std::ops::Range<usize>,
    c: [f32; 3],
) -> (f32, u32) {
    let full = range.start + (range.len() / 8) * 8;
    let mut lanes = [f32::NEG_INFINITY; 8];
    let mut lane_index = [0u32; 8];
    for base in (range.start..full).step_by(8) {
        for l in 0..8 {
            let i = base + l;
            let (dx, dy, dz) = (
                coords.xs[i] - c[0],
                coords.ys[i] - c[1],
                coords.zs[i] - c[2],
            );
            let dist = dx * dx + dy * dy + dz * dz;
            nearest[i] = if dist < nearest[i] { dist } else { nearest[i] };
            // Strictly greater: within a lane the first (lowest) index of a tie stays.
            let better = nearest[i] > lanes[l];
            lanes[l] = if better { nearest[i] } else { lanes[l] };
            lane_index[l] = if better { i as u32 } else { lane_index[l] };
        }
    }
    let best = reduce_lanes(lanes, lane_index);
    scan_tail(coords, nearest, full..range.end, c, best)
}

/// [`BlockUpdate`] with explicit AVX2 vectors, the same IEEE operations in the same order as
/// [`update_block_portable`] (no fused multiply-add), so the results are bit-identical.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn update_block_avx2(
    coords: &Coords,
    nearest: &mut [f32],
    range: std::ops::Range<usize>,
    c: [f32; 3],
) -> (f32, u32) {
    use std::arch::x86_64::*;
    let full = range.start + (range.len() / 8) * 8;
    assert!(full <= nearest.len() && full <= coords.xs.len());
    assert!(coords.ys.len() == coords.xs.len() && coords.zs.len() == coords.xs.len());
    let (vx, vy, vz) = (
        _mm256_set1_ps(c[0]),
        _mm256_set1_ps(c[1]),
        _mm256_set1_ps(c[2]),
    );
    let mut lanes = _mm256_set1_ps(f32::NEG_INFINITY);
    let mut lane_index = _mm256_setzero_si256();
    let mut index = _mm256_add_epi32(
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
        _mm256_set1_epi32(range.start as i32),
    );
    let eight = _mm256_set1_epi32(8);
    for base in (range.start..full).step_by(8) {
        // SAFETY: base + 8 <= full, within every array (asserted above).
        unsafe {
            let dx = _mm256_sub_ps(_mm256_loadu_ps(coords.xs.as_ptr().add(base)), vx);
            let dy = _mm256_sub_ps(_mm256_loadu_ps(coords.ys.as_ptr().add(base)), vy);
            let dz = _mm256_sub_ps(_mm256_loadu_ps(coords.zs.as_ptr().add(base)), vz);
            let dist = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            // min_ps(a, b) = a < b ? a : b, the portable `if dist < d { dist } else { d }`.
            let d = _mm256_min_ps(dist, _mm256_loadu_ps(nearest.as_ptr().add(base)));
            _mm256_storeu_ps(nearest.as_mut_ptr().add(base), d);
            let better = _mm256_cmp_ps::<_CMP_GT_OQ>(d, lanes);
            lanes = _mm256_blendv_ps(lanes, d, better);
            lane_index = _mm256_blendv_epi8(lane_index, index, _mm256_castps_si256(better));
        }
        index = _mm256_add_epi32(index, eight);
    }
    let (mut lv, mut li) = ([0f32; 8], [0u32; 8]);
    // SAFETY: both arrays hold eight 32-bit values.
    unsafe {
        _mm256_storeu_ps(lv.as_mut_ptr(), lanes);
        _mm256_storeu_si256(li.as_mut_ptr() as *mut __m256i, lane_index);
    }
    let best = reduce_lanes(lv, li);
    scan_tail(coords, nearest, full..range.end, c, best)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn farthest_point_indices_avx2(points: &[[f32; 3]], n: usize, start: usize) -> Vec<usize> {
    farthest_point_indices_blocked(points, n, start, |coords, nearest, range, c| {
        // Closures inherit the enclosing function's target features (AVX2, checked by
        // `farthest_point_indices` before it calls this function).
        update_block_avx2(coords, nearest, range, c)
    })
}

/// The largest of eight running maxima, ties to the lowest index.
fn reduce_lanes(lanes: [f32; 8], lane_index: [u32; 8]) -> (f32, u32) {
    let mut best = (f32::NEG_INFINITY, u32::MAX);
    for l in 0..8 {
        if lanes[l] > best.0 || (lanes[l] == best.0 && lane_index[l] < best.1) {
            best = (lanes[l], lane_index[l]);
        }
    }
    best
}

/// The points of `range` one by one, continuing the running best (distance, index) of the
/// lanes before them.
fn scan_tail(
    coords: &Coords,
    nearest: &mut [f32],
    range: std::ops::Range<usize>,
    c: [f32; 3],
    mut best: (f32, u32),
) -> (f32, u32) {
    for i in range {
        let (dx, dy, dz) = (
            coords.xs[i] - c[0],
            coords.ys[i] - c[1],
            coords.zs[i] - c[2],
        );
        let dist = dx * dx + dy * dy + dz * dz;
        nearest[i] = if dist < nearest[i] { dist } else { nearest[i] };
        if nearest[i] > best.0 {
            best = (nearest[i], i as u32);
        }
    }
    best
}

/// The plain O(n·m) farthest-point sampling, point by point: the reference the blocked
/// search must reproduce bit for bit.
#[cfg(test)]
fn farthest_point_indices_plain(points: &[[f32; 3]], n: usize, start: usize) -> Vec<usize> {
    let coords = Coords::new(points);
    let mut nearest = vec![f32::INFINITY; points.len()];
    let mut out = Vec::with_capacity(n);
    let mut current = start;
    for _ in 0..n {
        out.push(current);
        let c = points[current];
        let best = scan_tail(
            &coords,
            &mut nearest,
            0..points.len(),
            c,
            (f32::NEG_INFINITY, 0),
        );
        current = best.1 as usize;
    }
    out
}

impl PointCloud {
    /// The sub-cloud at `indices` (labels and normals follow their points).
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        PointCloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            normals: if self.normals.is_empty() {
                Vec::new()
            } else {
                indices.iter().map(|&i| self.normals[i]).collect()
            },
            labels: if self.labels.is_empty() {
                Vec::new()
            } else {
                indices.iter().map(|&i| self.labels[i]).collect()
            },
        }
    }

    /// `n` points chosen by `method` (see [`sample_indices`]).
    pub fn sample(&self, n: usize, method: SamplingMethod, seed: u64) -> PointCloud {
        self.select(&sample_indices(&self.points, n, method, seed))
    }

    /// Several views' clouds as one (already in a common frame).
    pub fn fuse(clouds: &[PointCloud]) -> PointCloud {
        let mut out = PointCloud::default();
        let all_normals = clouds.iter().all(|c| c.normals.len() == c.points.len());
        let all_labels = clouds.iter().all(|c| c.labels.len() == c.points.len());
        for c in clouds {
            out.points.extend_from_slice(&c.points);
            if all_normals {
                out.normals.extend_from_slice(&c.normals);
            }
            if all_labels {
                out.labels.extend_from_slice(&c.labels);
            }
        }
        out
    }

    /// The benchmark's normalisation: centred on the centroid and scaled so the farthest
    /// point lies on the unit sphere. Returns the normalised cloud and the transform that
    /// maps it back.
    pub fn normalized(&self) -> (PointCloud, Normalization) {
        let n = self.points.len().max(1) as f64;
        let mut c = [0f64; 3];
        for p in &self.points {
            for k in 0..3 {
                c[k] += p[k] as f64 / n;
            }
        }
        let centroid = Vector::new(c[0] as f32, c[1] as f32, c[2] as f32);
        let radius = self
            .points
            .iter()
            .map(|p| (Vector::from(*p) - centroid).length())
            .fold(0.0, f32::max);
        let scale = if radius > 0.0 { radius } else { 1.0 };
        let t = Normalization {
            centroid: centroid.to_array(),
            scale,
        };
        let mut out = self.clone();
        for p in &mut out.points {
            *p = t.apply(*p);
        }
        (out, t)
    }
}

/// The map between a cloud and its unit-sphere normalisation: `normalised = (p - centroid) / scale`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// The centroid of the original points.
    pub centroid: [f32; 3],
    /// The distance of the farthest original point from it.
    pub scale: f32,
}

impl Normalization {
    /// Original -> normalised.
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|k| (p[k] - self.centroid[k]) / self.scale)
    }

    /// Normalised -> original.
    pub fn invert(&self, p: [f32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|k| p[k] * self.scale + self.centroid[k])
    }
}

/// The benchmark's "full shape" setting: `n` points sampled uniformly over the object's
/// surface (triangles chosen with probability proportional to area, points uniform within
/// them), in the mesh frame, with face normals and interpolated ground-truth labels.
pub fn sample_surface(object: &ObjectAsset, n: usize, seed: u64) -> PointCloud {
    let mesh = &object.mesh;
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0f64;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle(t);
        total += 0.5 * (b - a).cross(c - a).length() as f64;
        cdf.push(total);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = PointCloud::default();
    if total <= 0.0 {
        return out;
    }
    for _ in 0..n {
        let r = rng.random::<f64>() * total;
        let t = cdf.partition_point(|&x| x < r).min(cdf.len() - 1);
        let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        let bary = [1.0 - u - v, u, v];
        let [a, b, c] = mesh.triangle(t);
        let p = a * bary[0] + b * bary[1] + c * bary[2];
        out.points.push(p.to_array());
        out.normals
            .push((b - a).cross(c - a).normalize_or_zero().to_array());
        if let Some(labels) = &object.labels {
            out.labels.push(labels.at_triangle(mesh, t, bary));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<[f32; 3]> {
        (0..n)
            .map(|i| [(i % 10) as f32, (i / 10) as f32, 0.0])
            .collect()
    }

    #[test]
    fn farthest_point_sampling_is_distinct_even_and_deterministic() {
        let pts = grid(100);
        let a = sample_indices(&pts, 20, SamplingMethod::Farthest, 3);
        let b = sample_indices(&pts, 20, SamplingMethod::Farthest, 3);
        assert_eq!(a, b);
        let distinct: std::collections::BTreeSet<_> = a.iter().collect();
        assert_eq!(distinct.len(), 20, "N distinct points");
        // Farthest-point sampling reaches the corners of the grid quickly.
        let first4: Vec<_> = a[..4].iter().map(|&i| pts[i]).collect();
        let spread = first4.iter().map(|p| p[0] + p[1]).fold(0f32, f32::max)
            - first4.iter().map(|p| p[0] + p[1]).fold(f32::MAX, f32::min);
        assert!(spread >= 9.0, "{first4:?}");
        assert_ne!(a, sample_indices(&pts, 20, SamplingMethod::Farthest, 4));
    }

    #[test]
    fn the_blocked_samplers_reproduce_the_plain_algorithm_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let random: Vec<[f32; 3]> = (0..3001)
            .map(|_| [rng.random(), rng.random(), rng.random::<f32>() * 0.1])
            .collect();
        // A surface in raster order, like the pixels of a view: most blocks get pruned.
        let raster: Vec<[f32; 3]> = (0..2003)
            .map(|i| {
                let (u, v) = ((i % 47) as f32 * 0.002, (i / 47) as f32 * 0.002);
                [u, v, 0.3 + 0.05 * (u * 40.0).sin() * v]
            })
            .collect();
        // Duplicated points make ties: every version must break them the same way.
        let dup: Vec<[f32; 3]> = random.iter().chain(random.iter()).copied().collect();
        for (pts, n, start) in [(&random, 300, 17), (&raster, 1500, 3), (&dup, 200, 5)] {
            let plain = farthest_point_indices_plain(pts, n, start);
            assert_eq!(farthest_point_indices(pts, n, start), plain);
            assert_eq!(
                farthest_point_indices_blocked(pts, n, start, update_block_portable),
                plain
            );
        }
    }

    #[test]
    fn few_points_are_repeated_to_the_requested_size() {
        let pts = grid(5);
        let idx = sample_indices(&pts, 12, SamplingMethod::Farthest, 1);
        assert_eq!(idx.len(), 12);
        assert_eq!(&idx[..5], &[0, 1, 2, 3, 4]);
        assert!(sample_indices(&[], 12, SamplingMethod::Random, 1).is_empty());
        let r = sample_indices(&grid(50), 10, SamplingMethod::Random, 9);
        assert_eq!(
            r.iter().collect::<std::collections::BTreeSet<_>>().len(),
            10
        );
    }

    #[test]
    fn normalisation_fits_the_unit_sphere_and_inverts() {
        let cloud = PointCloud {
            points: vec![[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [2.0, 2.0, 1.0]],
            ..Default::default()
        };
        let (n, t) = cloud.normalized();
        let max = n
            .points
            .iter()
            .map(|p| Vector::from(*p).length())
            .fold(0.0, f32::max);
        assert!((max - 1.0).abs() < 1e-6);
        let centroid: Vector = n.points.iter().map(|p| Vector::from(*p)).sum::<Vector>() / 3.0;
        assert!(centroid.length() < 1e-6);
        for (a, b) in cloud.points.iter().zip(&n.points) {
            let back = t.invert(*b);
            assert!((Vector::from(back) - Vector::from(*a)).length() < 1e-6);
        }
    }
}
