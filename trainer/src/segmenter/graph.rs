//! The segmenter's graph on the host: neighbourhoods, neighbour directions, pooling draws and
//! upsampling indices of each sample (spec appendix).
//!
//! Every vertex set of the network is a subset of the input points, so all of this depends on
//! the input alone: it is computed once per batch here, with the reference's arithmetic, and
//! the network on the device only gathers rows and multiplies. Squared distances are
//! `−2·⟨a, b⟩ + ‖a‖² + ‖b‖²` in f32, evaluated in the reference's order, and ties are broken
//! by the lower index, so near-equal neighbours resolve as they do there.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::architecture::{pooled, MIN_POINTS, NEIGHBOURS, POOL_NEIGHBOURS};

/// The rows each pooling keeps, shared by the whole batch as in the reference (one
/// `randperm` per pooling and forward pass).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PoolDraws {
    /// `N/4` rows of the `N` input points.
    pub first: Vec<usize>,
    /// `N/16` rows of the `N/4` points the first pooling kept.
    pub second: Vec<usize>,
}

impl PoolDraws {
    /// A seeded draw for `n` input points: the first `n/4` entries of a random permutation of
    /// `0..n`, then of `0..n/4` (ChaCha8 seeded by `seed`).
    pub fn seeded(n: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |n: usize| {
            let mut rows: Vec<usize> = (0..n).collect();
            rows.shuffle(&mut rng);
            rows.truncate(pooled(n));
            rows
        };
        let first = draw(n);
        let second = draw(pooled(n));
        PoolDraws { first, second }
    }

    /// Checks given draws against `n` input points: lengths `n/4` and `n/16`, rows in range.
    pub fn check(&self, n: usize) -> Result<(), String> {
        let n1 = pooled(n);
        for (name, rows, len, of) in
            [("pool_index_1", &self.first, n1, n), ("pool_index_2", &self.second, pooled(n1), n1)]
        {
            if rows.len() != len {
                return Err(format!(
                    "{name} has {} rows, expected {len} for {n} points",
                    rows.len()
                ));
            }
            if let Some(r) = rows.iter().find(|&&r| r >= of) {
                return Err(format!("{name} holds row {r}, but its level has {of} points"));
            }
        }
        Ok(())
    }
}

/// Checks that `n` points are enough for the two poolings and the neighbourhoods.
pub fn check_point_count(n: usize) -> Result<(), String> {
    if pooled(pooled(n)) <= NEIGHBOURS {
        Err(format!(
            "{n} points are too few for the segmenter: after two poolings by 4 the coarsest \
             level needs {} points (at least {MIN_POINTS} input points)",
            NEIGHBOURS + 1
        ))
    } else {
        Ok(())
    }
}

/// One resolution level of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// The level's vertices.
    pub points: Vec<[f32; 3]>,
    /// `points.len() × NEIGHBOURS` neighbour rows (local to the level).
    pub neighbours: Vec<u32>,
    /// `points.len() × NEIGHBOURS × 3`: unit vectors from each vertex to its neighbours
    /// (`(q − p) / max(‖q − p‖, 1e-12)`, zero for a duplicate point).
    pub directions: Vec<f32>,
}

/// The whole graph of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleGraph {
    /// The input points, the `N/4` pooled and the `N/16` pooled vertices.
    pub levels: [Level; 3],
    /// For pooling 1 and 2: `POOL_NEIGHBOURS` neighbour rows per vertex of the finer level.
    pub pool_neighbours: [Vec<u32>; 2],
    /// For each input point, its nearest vertex of level 1 and of level 2 (upsampling).
    pub nearest: [Vec<u32>; 2],
}

impl SampleGraph {
    /// Builds the graph of `points` (at least [`MIN_POINTS`]; see [`check_point_count`]) with
    /// the pooling rows `draws` (checked with [`PoolDraws::check`]).
    pub fn new(points: &[[f32; 3]], draws: &PoolDraws) -> Self {
        let l0 = points.to_vec();
        let l1: Vec<[f32; 3]> = draws.first.iter().map(|&r| l0[r]).collect();
        let l2: Vec<[f32; 3]> = draws.second.iter().map(|&r| l1[r]).collect();
        let nearest = [nearest(&l0, &l1), nearest(&l0, &l2)];
        let levels = [level(l0), level(l1), level(l2)];
        // The pooling's neighbours are the first of the convolution's: both are a prefix of
        // one order by (distance, row), so one search serves both.
        let prefix = |l: &Level| -> Vec<u32> {
            l.neighbours
                .chunks_exact(NEIGHBOURS)
                .flat_map(|r| &r[..POOL_NEIGHBOURS])
                .copied()
                .collect()
        };
        let pool_neighbours = [prefix(&levels[0]), prefix(&levels[1])];
        SampleGraph { levels, pool_neighbours, nearest }
    }
}

const _: () = assert!(POOL_NEIGHBOURS <= NEIGHBOURS, "pool neighbours are a prefix");

fn level(points: Vec<[f32; 3]>) -> Level {
    let neighbours = neighbours(&points, NEIGHBOURS);
    let mut directions = Vec::with_capacity(neighbours.len() * 3);
    for (i, row) in neighbours.chunks_exact(NEIGHBOURS).enumerate() {
        let p = points[i];
        for &j in row {
            let q = points[j as usize];
            let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
            directions.extend(d.map(|v| v / norm));
        }
    }
    Level { points, neighbours, directions }
}

fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Orders (distance, row) pairs by distance, then row; a NaN (only from non-finite input,
/// which callers refuse) sorts last.
fn by_distance_then_row(a: &(f32, u32), b: &(f32, u32)) -> std::cmp::Ordering {
    let key = |d: f32| if d.is_nan() { f32::INFINITY } else { d };
    key(a.0).partial_cmp(&key(b.0)).unwrap_or(std::cmp::Ordering::Equal).then(a.1.cmp(&b.1))
}

/// A distance as a key whose total order (`f32::total_cmp`) is [`by_distance_then_row`]'s
/// order of distances: NaN last, and −0 made +0 (the two compare equal there).
fn order_key(d: f32) -> f32 {
    if d.is_nan() {
        f32::INFINITY
    } else {
        d + 0.0
    }
}

/// [`f32::total_cmp`]'s order as an integer's (the same transform of the bits it makes), so
/// that selections and sorts compare integers.
fn total_key(d: f32) -> i32 {
    let bits = d.to_bits() as i32;
    bits ^ (((bits >> 31) as u32) >> 1) as i32
}

/// [`neighbours`] first selects among every s-th distance of a point, s = N / (this ·
/// (k + 1)): about this · (k + 1) distances, 341 at N = 2,048 and k = 50 (s = 6), close to
/// √(N·k), which balances that selection against the second.
const SAMPLE_PER_NEIGHBOUR: usize = 6;

/// The `k` nearest rows of every point, itself excluded as the reference excludes it: the
/// `k + 1` smallest of `−2·⟨a, b⟩ + ‖b‖² + ‖a‖²` by (distance, row), the first dropped.
/// `points.len() × k` rows.
///
/// Per point, the (k + 1)-th smallest distance `t` is found in two selections: the
/// (k + 1)-th smallest `t0` of an evenly strided sample of the distances bounds `t` from
/// above (at least k + 1 distances are at most `t0`), so `t` is also the (k + 1)-th smallest
/// of the distances up to `t0`, a few hundred of the 2,048. The k + 1 smallest pairs are then
/// every row below `t` and the lowest rows at `t`, and only those are sorted.
pub fn neighbours(points: &[[f32; 3]], k: usize) -> Vec<u32> {
    assert!(points.len() > k, "{} points for {k} neighbours", points.len());
    let sq: Vec<f32> = points.iter().map(|p| dot(p, p)).collect();
    let stride = (points.len() / (SAMPLE_PER_NEIGHBOUR * (k + 1))).max(1);
    let scratch = || {
        let n = points.len();
        (Vec::with_capacity(n), Vec::with_capacity(n / stride + 1), Vec::with_capacity(n))
    };
    type Scratch = (Vec<i32>, Vec<i32>, Vec<i32>);
    let rows: Vec<Vec<u32>> = points
        .par_iter()
        .enumerate()
        .map_init(scratch, |(dist, sample, below_t0): &mut Scratch, (i, a)| {
            dist.clear();
            dist.extend(
                points
                    .iter()
                    .zip(&sq)
                    .map(|(b, &qj)| total_key(order_key(dot(a, b) * -2.0 + qj + sq[i]))),
            );
            // ⌈N / stride⌉ ≥ k + 1 sampled keys: stride > 1 only when N ≥ 2 · SAMPLE_PER_NEIGHBOUR
            // · (k + 1), and then N / stride ≥ SAMPLE_PER_NEIGHBOUR · (k + 1).
            sample.clear();
            sample.extend(dist.iter().step_by(stride));
            let t0 = *sample.select_nth_unstable(k).1;
            below_t0.clear();
            below_t0.extend(dist.iter().filter(|&&d| d <= t0));
            let (below, &mut t, _) = below_t0.select_nth_unstable(k);
            let mut ties = k + 1 - below.iter().filter(|&&d| d < t).count();
            let mut nearest: Vec<(i32, u32)> = Vec::with_capacity(k + 1);
            for (j, &d) in dist.iter().enumerate() {
                match d.cmp(&t) {
                    std::cmp::Ordering::Less => nearest.push((d, j as u32)),
                    std::cmp::Ordering::Equal if ties > 0 => {
                        ties -= 1;
                        nearest.push((d, j as u32));
                    }
                    _ => {}
                }
            }
            nearest.sort_unstable();
            nearest[1..].iter().map(|&(_, j)| j).collect()
        })
        .collect();
    rows.concat()
}

/// For each target point, the nearest source row by `‖s‖² + ‖t‖² − 2·⟨t, s⟩` (not excluding
/// an equal point), lowest row on ties.
pub fn nearest(target: &[[f32; 3]], source: &[[f32; 3]]) -> Vec<u32> {
    let sq_s: Vec<f32> = source.iter().map(|p| dot(p, p)).collect();
    target
        .par_iter()
        .map(|t| {
            let sq_t = dot(t, t);
            let mut best = (f32::INFINITY, 0u32);
            for (j, (s, &qs)) in source.iter().zip(&sq_s).enumerate() {
                let cand = (qs + sq_t - 2.0 * dot(t, s), j as u32);
                if by_distance_then_row(&cand, &best).is_lt() {
                    best = cand;
                }
            }
            best.1
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize) -> Vec<[f32; 3]> {
        (0..n).map(|i| [i as f32 * 0.01, 0.0, 0.0]).collect()
    }

    #[test]
    fn neighbours_exclude_the_point_and_break_ties_by_the_lower_row() {
        let p = line(6);
        let nb = neighbours(&p, 2);
        // Point 2 has neighbours 1 and 3 at the same distance: the lower row first.
        assert_eq!(&nb[4..6], &[1, 3]);
        assert_eq!(&nb[0..2], &[1, 2]);
        // A duplicate point: the first of the two equal zeros is dropped, so row 1 keeps
        // itself and row 0 gets its twin, as the reference's sort by (distance, row) does.
        let dup = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        assert_eq!(neighbours(&dup, 1), vec![1, 1, 0]);
    }

    #[test]
    fn neighbours_match_a_full_sort_by_distance_then_row() {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        // Random points snapped to a coarse grid, so that many distances tie exactly. The
        // first selection samples every 10th row at 320 points and k = 4, every 2nd at 720
        // and k = 50, and every row at 320 and k = 50.
        for (n, k) in [(300, 4), (300, 50), (700, 50)] {
            let mut p: Vec<[f32; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| rng.random_range(-4i32..5) as f32 / 4.0))
                .collect();
            p.extend_from_within(..20);
            let sq: Vec<f32> = p.iter().map(|q| dot(q, q)).collect();
            let want: Vec<u32> = p
                .iter()
                .enumerate()
                .flat_map(|(i, a)| {
                    let mut d: Vec<(f32, u32)> = p
                        .iter()
                        .zip(&sq)
                        .enumerate()
                        .map(|(j, (b, &qj))| (dot(a, b) * -2.0 + qj + sq[i], j as u32))
                        .collect();
                    d.sort_by(by_distance_then_row);
                    d[1..=k].iter().map(|&(_, j)| j).collect::<Vec<_>>()
                })
                .collect();
            assert_eq!(neighbours(&p, k), want, "{} points, k = {k}", p.len());
        }
    }

    #[test]
    fn nearest_finds_the_closest_source_row() {
        // Integer coordinates: the distances are exact, and point 2 is as far from 4 as from
        // 0, a tie that goes to the lower source row.
        let t: Vec<[f32; 3]> = (0..5).map(|i| [i as f32, 0.0, 0.0]).collect();
        let s = vec![t[4], t[0]];
        assert_eq!(nearest(&t, &s), vec![1, 1, 0, 0, 0]);
    }

    #[test]
    fn draws_are_seeded_and_checked() {
        let a = PoolDraws::seeded(1024, 7);
        assert_eq!(a, PoolDraws::seeded(1024, 7));
        assert_ne!(a, PoolDraws::seeded(1024, 8));
        assert_eq!((a.first.len(), a.second.len()), (256, 64));
        assert!(a.check(1024).is_ok());
        assert!(a.check(2048).unwrap_err().contains("pool_index_1 has 256 rows"));
        let bad = PoolDraws { first: a.first.clone(), second: vec![300; 64] };
        assert!(bad.check(1024).unwrap_err().contains("row 300"));
        assert!(check_point_count(815).is_err() && check_point_count(816).is_ok());
    }
}
