//! Plain-Rust preprocessing outside autograd: farthest-point-sampled patch centres, their
//! k-nearest-neighbour groups, and the inverse-distance weights that carry patch features back
//! to every point (PointNet++'s feature propagation). Cheap (a millisecond or two per cloud)
//! and exactly deterministic, so training caches it once per cloud.

use super::network::Config;

/// A cloud's patches and propagation weights.
#[derive(Clone, Debug)]
pub struct Patches {
    /// Patch centres (`centres` of them, fewer when the cloud is smaller).
    pub centres: Vec<[f32; 3]>,
    /// Neighbours per patch.
    pub k: usize,
    /// `centres.len() * k` offsets from each centre to its neighbours, patch by patch.
    pub offsets: Vec<[f32; 3]>,
    /// Per point: the nearest centres (up to 3) and their normalised inverse-distance weights.
    pub idw: Vec<[(u32, f32); 3]>,
}

fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Farthest-point sampling. It starts from the point farthest from the origin (the
/// normalised cloud's centroid) rather than index 0, so the centres do not depend on the
/// order in which the sensor listed the points.
pub fn farthest_points(points: &[[f32; 3]], count: usize) -> Vec<usize> {
    let count = count.min(points.len());
    if count == 0 {
        return Vec::new();
    }
    let mut start = 0;
    let mut best = f32::NEG_INFINITY;
    for (i, p) in points.iter().enumerate() {
        let d = dist2(*p, [0.0; 3]);
        if d > best {
            best = d;
            start = i;
        }
    }
    let mut chosen = vec![start];
    let mut nearest: Vec<f32> = points.iter().map(|p| dist2(*p, points[start])).collect();
    while chosen.len() < count {
        let mut next = 0;
        let mut far = f32::NEG_INFINITY;
        for (i, &d) in nearest.iter().enumerate() {
            if d > far {
                far = d;
                next = i;
            }
        }
        chosen.push(next);
        let c = points[next];
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(dist2(*p, c));
        }
    }
    chosen
}

/// Centres, groups and propagation weights of one cloud (which must not be empty).
pub fn patches(points: &[[f32; 3]], config: &Config) -> Patches {
    let centre_ids = farthest_points(points, config.centres);
    let centres: Vec<[f32; 3]> = centre_ids.iter().map(|&i| points[i]).collect();
    let k = config.neighbours.min(points.len());
    let mut offsets = Vec::with_capacity(centres.len() * k);
    let mut order: Vec<(f32, u32)> = Vec::with_capacity(points.len());
    for c in &centres {
        order.clear();
        order.extend(
            points
                .iter()
                .enumerate()
                .map(|(i, p)| (dist2(*p, *c), i as u32)),
        );
        // Ties broken by index: a total order keeps the groups identical on every run.
        let by = |a: &(f32, u32), b: &(f32, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        if k < order.len() {
            order.select_nth_unstable_by(k, by);
        }
        order.truncate(k);
        order.sort_by(by);
        for &(_, i) in &order {
            let p = points[i as usize];
            offsets.push([p[0] - c[0], p[1] - c[1], p[2] - c[2]]);
        }
    }
    let idw = points
        .iter()
        .map(|p| {
            let mut near = [(u32::MAX, f32::INFINITY); 3];
            for (j, c) in centres.iter().enumerate() {
                let d = dist2(*p, *c);
                if d < near[2].1 {
                    near[2] = (j as u32, d);
                    near.sort_by(|a, b| a.1.total_cmp(&b.1));
                }
            }
            let mut out = [(0u32, 0.0f32); 3];
            let mut total = 0.0;
            for (o, &(j, d)) in out.iter_mut().zip(&near) {
                if j != u32::MAX {
                    let w = 1.0 / (d.sqrt() + 1e-8);
                    *o = (j, w);
                    total += w;
                }
            }
            for o in &mut out {
                o.1 /= total;
            }
            out
        })
        .collect();
    Patches {
        centres,
        k,
        offsets,
        idw,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_spreads_and_idw_rows_sum_to_one() {
        let points: Vec<[f32; 3]> = (0..200)
            .map(|i| {
                let t = i as f32 * 0.1;
                [t.sin() * 0.5, t.cos() * 0.5, (i as f32 / 200.0) - 0.5]
            })
            .collect();
        let config = Config::default();
        let p = patches(&points, &config);
        assert_eq!(p.centres.len(), config.centres);
        assert_eq!(p.offsets.len(), config.centres * config.neighbours);
        let ids = farthest_points(&points, 10);
        let mut sorted = ids.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 10, "FPS picked a point twice");
        for row in &p.idw {
            let s: f32 = row.iter().map(|x| x.1).sum();
            assert!((s - 1.0).abs() < 1e-4);
        }
        // The first neighbour of a centre is the centre itself.
        assert_eq!(p.offsets[0], [0.0, 0.0, 0.0]);
        let tiny = patches(&points[..5], &config);
        assert_eq!(tiny.centres.len(), 5);
        assert_eq!(tiny.k, 5);
    }
}
