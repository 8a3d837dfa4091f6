//! Simulated 2D-detector masks for the segmentation training data
//! (`dataset build --segmentation`): the rendered instance mask made wrong
//! in the ways a real instance segmenter's mask is, each error drawn from
//! the config's `detector_mask` ranges (documented there).
//!
//! In order: thin parts (mug handles) lost by a morphological opening; the
//! boundary moved out (dilation) or in (erosion) by a signed offset plus a
//! smooth random field (jittered, smoothed outline), thresholding a signed
//! chamfer distance; bleeding, a smear of the mask along a direction drawn
//! around "down" (onto the support plane, or whatever lies there:
//! neighbouring objects, background); pixels of occluding objects near the
//! mask taken in; the box cut on one side. The image border cuts the mask
//! as it cuts a detector's box. Everything is seeded by (seed, image,
//! instance).

use super::config::DetectorMaskConfig;
use super::rng::Stream;
use crate::frame::MASK_BACKGROUND;

/// Distance scale of the chamfer transform: 1 px = 10, a diagonal step 14.
const ORTHO: u32 = 10;
const DIAG: u32 = 14;

/// A window of the image the simulation works in: columns `u0..u0 + w`, rows `v0..v0 + h`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    u0: usize,
    v0: usize,
    w: usize,
    h: usize,
}

/// Chamfer distance (×10 px) of every window pixel to the nearest `true` pixel of `m`
/// (0 on them; `u32::MAX / 2` when `m` is empty).
fn distance_to(m: &[bool], w: usize, h: usize) -> Vec<u32> {
    let far = u32::MAX / 2;
    let mut d: Vec<u32> = m.iter().map(|&b| if b { 0 } else { far }).collect();
    if w == 0 {
        return d;
    }
    // Each pass takes a row's steps from the row before it first (independent, so they
    // vectorise), then runs along the row with the running value in a register (a chain of
    // dependent steps: re-reading the pixel just written made a 260 × 240 window's inside
    // and outside transforms 370 µs against 284); the minimum of the same terms either way.
    for v in 0..h {
        let (done, rest) = d.split_at_mut(v * w);
        let row = &mut rest[..w];
        if v > 0 {
            take_row_steps(row, &done[(v - 1) * w..]);
        }
        let mut run = row[0];
        for d in &mut row[1..] {
            run = (*d).min(run + ORTHO);
            *d = run;
        }
    }
    for v in (0..h).rev() {
        let (row, below) = d[v * w..].split_at_mut(w);
        if v + 1 < h {
            take_row_steps(row, &below[..w]);
        }
        let mut run = row[w - 1];
        for d in row[..w - 1].iter_mut().rev() {
            run = (*d).min(run + ORTHO);
            *d = run;
        }
    }
    d
}

/// `row[u] = min(row[u], next[u] + ORTHO, next[u ± 1] + DIAG)`: the steps from the
/// neighbouring row `next` (above in the forward pass, below in the backward one).
fn take_row_steps(row: &mut [u32], next: &[u32]) {
    let w = row.len();
    let next = &next[..w];
    if w == 1 {
        row[0] = row[0].min(next[0] + ORTHO);
        return;
    }
    row[0] = row[0].min(next[0] + ORTHO).min(next[1] + DIAG);
    row[w - 1] = row[w - 1].min(next[w - 1] + ORTHO).min(next[w - 2] + DIAG);
    // The inner pixels, without a branch.
    for (r, n) in row[1..w - 1].iter_mut().zip(next.windows(3)) {
        *r = (*r).min(n[1] + ORTHO).min(n[0].min(n[2]) + DIAG);
    }
}

/// The pixels of `m` whose signed distance in pixels (negative inside, positive outside,
/// at pixel centres: a boundary pixel inside is −1 and its outside neighbour +1) is below
/// `threshold[i]`. An inside pixel lies at −1 or deeper and an outside one at +1 or farther,
/// so the distances inside are computed only when some threshold is −1 or below, and those
/// outside only when one is above +1 (otherwise every inside pixel stays and every outside
/// one goes, as the distances would decide).
fn below_signed_distance(m: &[bool], w: usize, h: usize, threshold: &[f64]) -> Vec<bool> {
    let (lo, hi) = threshold.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &t| {
        (if t < lo { t } else { lo }, if t > hi { t } else { hi })
    });
    let inside = (lo <= -1.0).then(|| {
        let inv: Vec<bool> = m.iter().map(|b| !b).collect();
        distance_to(&inv, w, h)
    });
    let outside = (hi > 1.0).then(|| distance_to(m, w, h));
    let px = |d: u32| f64::from(d) / f64::from(ORTHO);
    m.iter()
        .zip(threshold)
        .enumerate()
        .map(|(i, (&b, &t))| match (b, &inside, &outside) {
            (true, Some(d), _) => -px(d[i]) < t,
            (true, None, _) => true,
            (false, _, Some(d)) => px(d[i]) < t,
            (false, _, None) => false,
        })
        .collect()
}

/// A smooth field in [−1, 1]: uniform values on a grid of `cell` pixels, bilinear between.
fn smooth_field(w: usize, h: usize, cell: f64, rng: &mut Stream) -> Vec<f64> {
    let (gw, gh) = ((w as f64 / cell).ceil() as usize + 2, (h as f64 / cell).ceil() as usize + 2);
    let grid: Vec<f64> = (0..gw * gh).map(|_| 2.0 * rng.unit() - 1.0).collect();
    // The cell and the fraction of a column or a row, the same along every row or column.
    let cell_of = |i: usize| {
        let x = i as f64 / cell;
        let x0 = x.floor() as usize;
        (x0, x - x0 as f64)
    };
    let columns: Vec<(usize, f64)> = (0..w).map(cell_of).collect();
    let mut out = Vec::with_capacity(w * h);
    for v in 0..h {
        let (y0, fy) = cell_of(v);
        let (upper, lower) = (&grid[y0 * gw..(y0 + 1) * gw], &grid[(y0 + 1) * gw..(y0 + 2) * gw]);
        out.extend(columns.iter().map(|&(x0, fx)| {
            let top = upper[x0] * (1.0 - fx) + upper[x0 + 1] * fx;
            let bottom = lower[x0] * (1.0 - fx) + lower[x0 + 1] * fx;
            top * (1.0 - fy) + bottom * fy
        }));
    }
    out
}

/// The pixels within `r` px (chamfer) of `m`.
fn dilate(m: &[bool], w: usize, h: usize, r: f64) -> Vec<bool> {
    distance_to(m, w, h).iter().map(|&d| f64::from(d) <= r * f64::from(ORTHO)).collect()
}

/// The first and the last index of `id` in `row`: a whole chunk is tested at a time (a test
/// without an early exit, which vectorises), and only the chunk that holds one is searched.
fn first_and_last(row: &[u8], id: u8) -> Option<(usize, usize)> {
    const CHUNK: usize = 64;
    let holds = |c: &[u8]| c.iter().fold(false, |a, &m| a | (m == id));
    let first_chunk = row.chunks(CHUNK).position(holds)?;
    let start = first_chunk * CHUNK;
    let first = start + row[start..].iter().position(|&m| m == id)?;
    let last_chunk = row.rchunks(CHUNK).position(holds)?;
    let end = row.len() - last_chunk * CHUNK;
    let last = row[..end].iter().rposition(|&m| m == id)?;
    Some((first, last))
}

/// The indices `i < n` with `i − shift` also in `0..n`.
fn range_after_shift(shift: isize, n: usize) -> std::ops::Range<usize> {
    let n = n as isize;
    (shift.clamp(0, n) as usize)..((n + shift).clamp(0, n) as usize)
}

/// What a simulated detector made of one instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DetectorErrors {
    /// Opening radius for thin parts (0 = none).
    pub thin_part_px: f64,
    /// Boundary offset (+ dilation, − erosion).
    pub offset_px: f64,
    /// Amplitude of the boundary jitter.
    pub jitter_px: f64,
    /// Length of the bleed smear (0 = none).
    pub bleed_px: f64,
    /// Reach of the occluder pixels taken in (0 = none).
    pub occluder_px: f64,
    /// Pixels cut from one side of the box (0 = none).
    pub box_cut_px: f64,
}

/// The simulated detector mask of instance `id` in a `width`-wide id image (`ids`, object k
/// has k + 1, [`MASK_BACKGROUND`] elsewhere), as image pixel indices in row-major order, and
/// the errors drawn. Empty when the instance has no pixel or the errors erase it.
pub fn simulate(
    ids: &[u8],
    width: usize,
    id: u8,
    config: &DetectorMaskConfig,
    rng: &mut Stream,
) -> (Vec<u32>, DetectorErrors) {
    let height = ids.len() / width.max(1);
    let mut errors = DetectorErrors::default();
    let (mut u_min, mut v_min, mut u_max, mut v_max) = (usize::MAX, usize::MAX, 0, 0);
    for (v, row) in ids.chunks_exact(width.max(1)).enumerate() {
        if let Some((first, last)) = first_and_last(row, id) {
            (u_min, v_min, u_max, v_max) =
                (u_min.min(first), v_min.min(v), u_max.max(last), v_max.max(v));
        }
    }
    if u_min == usize::MAX {
        return (Vec::new(), errors);
    }
    // Draw every error first, so the stream does not depend on the image content.
    let draw = |p: f64, r: [f64; 2], rng: &mut Stream| {
        let on = rng.unit() < p;
        let value = rng.uniform(r);
        if on {
            value
        } else {
            0.0
        }
    };
    errors.thin_part_px = draw(config.thin_part_probability, config.thin_part_px, rng);
    errors.offset_px = rng.uniform(config.offset_px);
    errors.jitter_px = rng.uniform(config.jitter_px);
    let cell = rng.uniform(config.jitter_cell_px).max(1.0);
    errors.bleed_px = draw(config.bleed_probability, config.bleed_px, rng);
    let bleed_angle = (rng.unit() * 2.0 - 1.0) * config.bleed_spread_deg.to_radians();
    errors.occluder_px = draw(config.occluder_probability, config.occluder_px, rng);
    errors.box_cut_px = draw(config.box_cut_probability, config.box_cut_px, rng);
    let cut_side = rng.below(4);

    let margin = (config.offset_px[1].max(0.0)
        + config.jitter_px[1]
        + config.bleed_px[1]
        + config.occluder_px[1])
        .ceil() as usize
        + 2;
    let win = Window {
        u0: u_min.saturating_sub(margin),
        v0: v_min.saturating_sub(margin),
        w: (u_max + margin + 1).min(width) - u_min.saturating_sub(margin),
        h: (v_max + margin + 1).min(height) - v_min.saturating_sub(margin),
    };
    let (w, h) = (win.w, win.h);
    // The window's rows of the id image (walked row by row: no division per pixel).
    let id_rows = ids[win.v0 * width..].chunks(width).take(h).map(|r| &r[win.u0..win.u0 + w]);
    let mut m: Vec<bool> = id_rows.clone().flatten().map(|&x| x == id).collect();

    if errors.thin_part_px > 0.0 {
        // Opening: erode (dilate the complement), then dilate back.
        let inv: Vec<bool> = m.iter().map(|b| !b).collect();
        let eroded: Vec<bool> =
            dilate(&inv, w, h, errors.thin_part_px).iter().map(|b| !b).collect();
        let reopened = dilate(&eroded, w, h, errors.thin_part_px);
        m = m.iter().zip(&reopened).map(|(&a, &b)| a && b).collect();
    }
    // Drawn last: its length depends on the window, the draws above do not.
    let field = smooth_field(w, h, cell, rng);
    let threshold: Vec<f64> =
        field.iter().map(|&n| errors.offset_px + errors.jitter_px * n).collect();
    m = below_signed_distance(&m, w, h, &threshold);
    if errors.bleed_px > 0.0 {
        // Image rows grow downward: "down" is +v.
        let (du, dv) = (bleed_angle.sin(), bleed_angle.cos());
        let src = m.clone();
        for step in 1..=errors.bleed_px.round() as usize {
            let (su, sv) =
                ((du * step as f64).round() as isize, (dv * step as f64).round() as isize);
            // Pixel (u, v) takes the source pixel (u − su, v − sv) where that is inside.
            let (us, vs) = (range_after_shift(su, w), range_after_shift(sv, h));
            for v in vs {
                let from = (v as isize - sv) as usize * w;
                let src_row = &src[from..from + w];
                let row = &mut m[v * w..(v + 1) * w];
                for u in us.clone() {
                    row[u] |= src_row[(u as isize - su) as usize];
                }
            }
        }
    }
    // Only a window that shows another object has occluder pixels to take in.
    let occluded = || id_rows.clone().flatten().any(|&o| o != id && o != MASK_BACKGROUND);
    if errors.occluder_px > 0.0 && occluded() {
        let near = dilate(&m, w, h, errors.occluder_px);
        for ((k, &near), &other) in m.iter_mut().zip(&near).zip(id_rows.flatten()) {
            if near && other != id && other != MASK_BACKGROUND {
                *k = true;
            }
        }
    }
    if errors.box_cut_px > 0.0 {
        let (mut a, mut b, mut c, mut d) = (usize::MAX, usize::MAX, 0usize, 0usize);
        for (v, row) in m.chunks_exact(w).enumerate() {
            for (u, _) in row.iter().enumerate().filter(|(_, &k)| k) {
                (a, b, c, d) = (a.min(u), b.min(v), c.max(u), d.max(v));
            }
        }
        let cut = errors.box_cut_px.round() as usize;
        for (v, row) in m.chunks_exact_mut(w).enumerate() {
            for (u, k) in row.iter_mut().enumerate() {
                let gone = match cut_side {
                    0 => u < a.saturating_add(cut),
                    1 => u + cut > c,
                    2 => v < b.saturating_add(cut),
                    _ => v + cut > d,
                };
                if gone {
                    *k = false;
                }
            }
        }
    }
    let mut pixels = Vec::new();
    for (v, row) in m.chunks_exact(w).enumerate() {
        let start = (win.v0 + v) * width + win.u0;
        pixels.extend(row.iter().enumerate().filter(|(_, &k)| k).map(|(u, _)| (start + u) as u32));
    }
    (pixels, errors)
}

#[cfg(test)]
mod tests;
