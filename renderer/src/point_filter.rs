//! Statistical outlier removal as open3d's `remove_statistical_outlier(nb_neighbors = 50,
//! std_ratio = 1.0)`, which the reference applies to real data after segmentation (spec §4
//! step 6). The dataset builder applies the same filter to the training clouds of builds
//! with a sensor model, so that training and prediction see the same kind of cloud: one
//! definition here, used by both.
//!
//! open3d's rule, reproduced: for each point the mean Euclidean distance to its `k` nearest
//! points, the point itself counted among them (its k-d tree search returns it at distance
//! 0; fewer than `k` points give all of them); over the points whose mean is positive, the
//! mean `m` and the sample standard deviation `σ` (divided by n − 1) of those means; a point
//! is kept when its mean is positive and below `m + ratio · σ`. Distances are in f64, as
//! open3d's points are.
//!
//! The neighbour search is exact and written for these clouds (a few thousand points, k =
//! 50), where it is 2.5× a k-d tree's (kiddo's) `nearest_n`, whose result heap cost more
//! than the distances: the points are put in Morton order and cut into blocks of
//! [`BLOCK`] with their bounding boxes. Queries run in that order. Each first tries a guess,
//! [`GUESS_FACTOR`] times the previous query's k-th distance: when at least k points fall
//! inside, its k nearest are among them. When fewer do, it takes a radius that must hold
//! them: the previous k-th distance plus the step between the two (the triangle
//! inequality); when fewer than k points fall inside that (rounding), the query reads them
//! all. Every block's gap to the query is computed in one pass, then only the blocks within
//! the radius are read, each block's coordinates a row apiece so that its distances are
//! computed a vector at a time and its candidates gathered in place, without a branch or a
//! copy. The k smallest squared distances are then selected, not sorted, as integers (the
//! bit patterns of non-negative floats order as their values do, and comparing integers is
//! cheaper), so the sum of their roots may differ from a sorted sum in the last bit, never
//! in which points are found. On 296 clouds of a RealSense build (2,048 points each, one
//! thread) the blocks, rows and integer selection took the search from 3.17 to 2.46 ms a
//! cloud, the guess gave 1.06–1.12× more, the one-pass gaps 1.03–1.06× and gathering in
//! place 1.07–1.18× (the same points kept; the README's dataset section has the runs).

use nalgebra::Vector3;
use rayon::prelude::*;

/// Neighbours of open3d's call in the reference (`nb_neighbors`).
pub const OUTLIER_NEIGHBOURS: usize = 50;
/// Standard deviations above the mean (`std_ratio`).
pub const OUTLIER_STD_RATIO: f64 = 1.0;

/// Points a bounding box of the neighbour search covers.
const BLOCK: usize = 32;
/// The first radius a query tries, over the previous query's k-th distance: most queries
/// find k points within it, and so read fewer blocks and select among fewer candidates than
/// within the triangle-inequality bound (1.1 was the fastest of 1.0–1.6 on the 296 clouds).
const GUESS_FACTOR: f64 = 1.1;
/// Queries a parallel task answers in a row (each task's first query reads every block). On
/// the 296 clouds, 512 against 128: 1.03–1.07× on one thread (as in a dataset build, whose
/// images already keep both cores busy) and 1.00–1.03× on two (a prediction's one cloud).
const QUERIES_PER_TASK: usize = 512;

/// Which points of `points` the filter keeps.
pub fn statistical_inliers(points: &[Vector3<f64>], neighbours: usize, ratio: f64) -> Vec<bool> {
    let k = neighbours.min(points.len());
    if k == 0 {
        return vec![false; points.len()];
    }
    let means = mean_neighbour_distances(points, k);
    let valid: Vec<f64> = means.iter().copied().filter(|&m| m > 0.0).collect();
    if valid.len() < 2 {
        // open3d's σ is then 0/0: every comparison fails and nothing is kept.
        return vec![false; points.len()];
    }
    let n = valid.len() as f64;
    let mean = valid.iter().sum::<f64>() / n;
    let var = valid.iter().map(|m| (m - mean) * (m - mean)).sum::<f64>() / (n - 1.0);
    let threshold = mean + ratio * var.sqrt();
    means.iter().map(|&m| m > 0.0 && m < threshold).collect()
}

/// For each point, the mean distance to its `k` nearest points (itself included);
/// `1 <= k <= points.len()`.
pub fn mean_neighbour_distances(points: &[Vector3<f64>], k: usize) -> Vec<f64> {
    assert!(k >= 1 && k <= points.len(), "k = {k} for {} points", points.len());
    let order = morton_order(points);
    let sorted: Vec<[f64; 3]> = order.iter().map(|&i| points[i].into()).collect();
    let blocks = Blocks::new(&sorted);
    let (sorted, blocks) = (&sorted, &blocks);
    let sorted_means: Vec<f64> = sorted
        .par_chunks(QUERIES_PER_TASK)
        .enumerate()
        .flat_map_iter(|(task, queries)| {
            let mut found = Scratch::default();
            let mut previous: Option<([f64; 3], f64)> = None;
            let first = task * QUERIES_PER_TASK;
            (0..queries.len()).map(move |j| {
                let q = sorted[first + j];
                let (mean, kth) = match previous {
                    None => nearest_mean(sorted, blocks, &q, k, f64::INFINITY, &mut found),
                    Some((p, kth)) => {
                        // A guess first; the bound the triangle inequality gives when the
                        // guess holds fewer than k points.
                        let bound = kth + distance(&p, &q);
                        let guess = kth * GUESS_FACTOR;
                        (guess < bound)
                            .then(|| nearest_within(blocks, &q, k, guess, &mut found))
                            .flatten()
                            .unwrap_or_else(|| {
                                nearest_mean(sorted, blocks, &q, k, bound, &mut found)
                            })
                    }
                };
                previous = Some((q, kth));
                mean
            })
        })
        .collect();
    let mut means = vec![0.0; points.len()];
    for (&i, m) in order.iter().zip(sorted_means) {
        means[i] = m;
    }
    means
}

/// The sorted points cut into blocks of [`BLOCK`], one coordinate a row (so that a block's
/// distances are computed a vector at a time), padded with points at infinity, and each
/// block's bounding box, likewise a coordinate a row.
struct Blocks {
    coords: [Vec<f64>; 3],
    lo: [Vec<f64>; 3],
    hi: [Vec<f64>; 3],
}

impl Blocks {
    fn new(sorted: &[[f64; 3]]) -> Blocks {
        let padded = sorted.len().div_ceil(BLOCK) * BLOCK;
        let coords = std::array::from_fn(|d| {
            let mut c: Vec<f64> = sorted.iter().map(|p| p[d]).collect();
            c.resize(padded, f64::INFINITY);
            c
        });
        let boxes: Vec<([f64; 3], [f64; 3])> = sorted.chunks(BLOCK).map(bounds).collect();
        Blocks {
            coords,
            lo: std::array::from_fn(|d| boxes.iter().map(|b| b.0[d]).collect()),
            hi: std::array::from_fn(|d| boxes.iter().map(|b| b.1[d]).collect()),
        }
    }
}

/// The mean distance from `q` to its `k` nearest points of `points` and the k-th distance,
/// given a radius that should hold them (`found` is scratch space).
fn nearest_mean(
    points: &[[f64; 3]],
    blocks: &Blocks,
    q: &[f64; 3],
    k: usize,
    radius: f64,
    scratch: &mut Scratch,
) -> (f64, f64) {
    nearest_within(blocks, q, k, radius, scratch).unwrap_or_else(|| {
        let found = &mut scratch.found;
        found.clear();
        found.extend(points.iter().map(|p| squared_distance(p, q).to_bits()));
        select_mean(found, k)
    })
}

/// Scratch space of the neighbour search: the candidates' squared distances (bit patterns)
/// and each block's squared gap to the query.
#[derive(Default)]
struct Scratch {
    found: Vec<u64>,
    gaps: Vec<f64>,
}

/// The squared distance from `q` to the interval `[lo, hi]` (0 inside), without f64::max's
/// NaN handling (every value is finite), so the pass over the blocks vectorises.
fn gap2(lo: f64, hi: f64, q: f64) -> f64 {
    let (below, above) = (lo - q, q - hi);
    let e = if below > above { below } else { above };
    let e = if e > 0.0 { e } else { 0.0 };
    e * e
}

/// [`nearest_mean`] when at least `k` points lie within a finite `radius` of `q` (then the k
/// nearest are among them), else None.
fn nearest_within(
    blocks: &Blocks,
    q: &[f64; 3],
    k: usize,
    radius: f64,
    scratch: &mut Scratch,
) -> Option<(f64, f64)> {
    let Scratch { found, gaps } = scratch;
    let r2 = radius * radius;
    if !r2.is_finite() {
        return None;
    }
    let [lx, ly, lz] = &blocks.lo;
    let [hx, hy, hz] = &blocks.hi;
    gaps.clear();
    gaps.extend(lx.iter().zip(hx).zip(ly.iter().zip(hy)).zip(lz.iter().zip(hz)).map(
        |(((&lx, &hx), (&ly, &hy)), (&lz, &hz))| {
            gap2(lx, hx, q[0]) + gap2(ly, hy, q[1]) + gap2(lz, hz, q[2])
        },
    ));
    let [cx, cy, cz] = &blocks.coords;
    let (cx, cy, cz) =
        (cx.as_chunks::<BLOCK>().0, cy.as_chunks::<BLOCK>().0, cz.as_chunks::<BLOCK>().0);
    // Room for every point and one block more: a block's distances are all written past the
    // candidates so far, and only those within the radius counted.
    found.resize(cx.len() * BLOCK + BLOCK, 0);
    let mut count = 0;
    for (b, _) in gaps.iter().enumerate().filter(|(_, &g)| g <= r2) {
        let (x, y, z) = (&cx[b], &cy[b], &cz[b]);
        let mut d2 = [0.0; BLOCK];
        for j in 0..BLOCK {
            let (dx, dy, dz) = (x[j] - q[0], y[j] - q[1], z[j] - q[2]);
            d2[j] = dx * dx + dy * dy + dz * dz;
        }
        // Branch-free: every distance is written, and the count moves past those within the
        // radius (padding is at infinity, never within); the count never passes the index
        // written, so masking it keeps the index in range without a check.
        let within = &mut found[count..count + BLOCK];
        let mut m = 0;
        for d in d2 {
            within[m & (BLOCK - 1)] = d.to_bits();
            m += usize::from(d <= r2);
        }
        count += m;
    }
    (count >= k).then(|| select_mean(&mut found[..count], k))
}

/// The mean of the roots of the `k` smallest squared distances (as bit patterns) in `found`
/// and the largest of those roots.
fn select_mean(found: &mut [u64], k: usize) -> (f64, f64) {
    let (nearest, kth, _) = found.select_nth_unstable(k - 1);
    let kth = f64::from_bits(*kth);
    // The roots first, a chunk at a time (they are independent, so they vectorise), then their
    // sum in the same order as before: the same bits. Summed as they were computed, the scalar
    // roots' throughput bounded the loop. The whole search on the 316 clouds of a RealSense
    // build, one thread, four runs of a harness holding both versions: 1.02-1.14x (the
    // fastest of 12 rounds each), medians 1.00-1.10x.
    let mut roots = [0.0f64; 64];
    let mut sum = 0.0;
    for chunk in nearest.chunks(roots.len()) {
        let roots = &mut roots[..chunk.len()];
        for (r, &d2) in roots.iter_mut().zip(chunk) {
            *r = f64::from_bits(d2).sqrt();
        }
        sum = roots.iter().fold(sum, |s, &r| s + r);
    }
    let sum = sum + kth.sqrt();
    (sum / k as f64, kth.sqrt())
}

fn squared_distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    dx * dx + dy * dy + dz * dz
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    squared_distance(a, b).sqrt()
}

/// The bounding box of some points.
fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (lo, hi)
}

/// Indices of `points` in Morton (Z-curve) order of a 1024³ grid over their bounding box,
/// ties by index.
fn morton_order(points: &[Vector3<f64>]) -> Vec<usize> {
    let coords: Vec<[f64; 3]> = points.iter().map(|&p| p.into()).collect();
    let (lo, hi) = bounds(&coords);
    let extent = (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max);
    let scale = if extent > 0.0 { 1023.0 / extent } else { 0.0 };
    let code = |p: &[f64; 3]| {
        let mut code = 0u64;
        for d in 0..3 {
            // `as` saturates, and maps NaN to 0.
            let cell = (((p[d] - lo[d]) * scale) as u64).min(1023);
            for bit in 0..10 {
                code |= ((cell >> bit) & 1) << (3 * bit + d);
            }
        }
        code
    };
    let mut keyed: Vec<(u64, usize)> = coords.iter().map(code).zip(0..).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_points_behind_an_object_are_dropped_and_the_object_kept() {
        // A 20 × 20 grid with 1 cm spacing and, 15 cm behind it, a sparse strip of 12 points
        // (the table pixels a loose mask lets in).
        let mut pts: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new((i % 20) as f64 * 0.01, (i / 20) as f64 * 0.01, 0.0))
            .collect();
        pts.extend((0..12).map(|i| Vector3::new(i as f64 * 0.03, -0.05, -0.15)));
        let keep = statistical_inliers(&pts, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
        assert!(keep[400..].iter().all(|k| !k), "every far point is dropped");
        let kept = keep[..400].iter().filter(|&&k| k).count();
        // Grid corners and edges have larger mean distances; most of the grid stays.
        assert!(kept > 300, "{kept} of 400 object points kept");
    }

    /// The k nearest by sorting every distance, summed in ascending order.
    fn brute_force_means(points: &[Vector3<f64>], k: usize) -> Vec<f64> {
        points
            .iter()
            .map(|q| {
                let mut d: Vec<f64> = points.iter().map(|p| (p - q).norm_squared()).collect();
                d.sort_by(f64::total_cmp);
                d[..k].iter().map(|d2| d2.sqrt()).sum::<f64>() / k as f64
            })
            .collect()
    }

    #[test]
    fn the_search_finds_the_k_nearest_of_every_point() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // A curved surface patch with mixed pixels behind it, a grid full of equal distances
        // with repeated points, and clouds smaller than k or than a parallel task.
        let patch: Vec<Vector3<f64>> = (0..1500)
            .map(|_| {
                if rng.random_bool(0.03) {
                    Vector3::new(rng.random_range(-0.05..0.05), 0.0, rng.random_range(0.8..0.95))
                } else {
                    let a: f64 = rng.random_range(-1.4..1.4);
                    Vector3::new(
                        0.04 * a.sin(),
                        rng.random_range(-0.05..0.05),
                        0.7 - 0.04 * a.cos(),
                    )
                }
            })
            .collect();
        let mut grid: Vec<Vector3<f64>> =
            (0..600).map(|i| Vector3::new((i % 24) as f64, (i / 24) as f64, 0.0) * 0.01).collect();
        grid.extend_from_within(..90);
        for (cloud, k) in [(&patch, 50), (&grid, 50), (&grid[..30].to_vec(), 30), (&patch, 1)] {
            let got = mean_neighbour_distances(cloud, k);
            let want = brute_force_means(cloud, k);
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!((g - w).abs() <= 1e-15 * w.max(1e-3), "point {i}: {g} vs {w}");
            }
        }
        let keep = statistical_inliers(&patch, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
        assert_eq!(keep.len(), patch.len());
    }

    #[test]
    fn the_mean_includes_the_point_itself_and_std_uses_n_minus_1() {
        // Three points on a line at 0, 1, 3 with k = 2: means (0 + 1)/2, (0 + 1)/2, (0 + 2)/2
        // = 0.5, 0.5, 1.0; m = 2/3, σ = sqrt((1/36 + 1/36 + 4/36) / 2) = 0.2887; threshold
        // 0.955: the point at 3 goes.
        let pts = [0.0, 1.0, 3.0].map(|x| Vector3::new(x, 0.0, 0.0));
        assert_eq!(statistical_inliers(&pts, 2, 1.0), vec![true, true, false]);
        // With σ over n (0.2357) the threshold would be 0.902: the same; ratio 1.2 separates
        // them (n − 1: 1.013 keeps the point at 3; n: 0.949 would drop it).
        assert_eq!(statistical_inliers(&pts, 2, 1.2), vec![true, true, true]);
        // Duplicates (mean 0) are dropped and left out of the statistics, as open3d does.
        let dup = [Vector3::zeros(), Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0)];
        assert_eq!(statistical_inliers(&dup, 2, 1.0), vec![false; 3]);
    }
}
