//! Mug: an open-top shell of revolution (outer wall, rounded rim, inner
//! wall and floor) and a handle tube in the z = 0 plane pointing to +x,
//! whose ends sink into the wall.

use super::draw::Draw;
use super::mesh64::Mesh64;
use super::primitives::tube_xy;
use super::profile::Path2;
use super::revolve::revolve;
use super::Detail;
use std::f64::consts::PI;

/// Draws the parameters and builds the mug (metres, base at y = 0, body
/// axis on the y axis).
pub(super) fn build(d: &mut Draw, detail: &Detail) -> Mesh64 {
    let r = d.uniform("body_radius", 0.035, 0.05);
    let h = d.scaled("height", 2.0 * r, 0.9, 1.5);
    let rt = d.scaled("top_radius", r, 0.9, 1.12);
    let t = d.uniform("wall_thickness", 0.003, 0.007);
    let tb = d.uniform("bottom_thickness", 0.004, 0.012);
    let bevel = d.uniform("base_bevel", 0.002, 0.008);
    let rho = d.scaled("handle_tube_radius", (0.08 * h).min(0.0075), 0.5, 1.0);
    let w = d.scaled("handle_tube_half_width", rho, 1.0, 1.8);
    let reach = d.offset("handle_reach", 4.5 * rho, 0.003, 0.025);
    let cy = d.scaled("handle_center_y", h, 0.45, 0.55);
    // Keep the attachments clear of the rim and of the base bevel.
    let room = (h - t - rho - cy).min(cy - bevel - rho - 0.002);
    let span = h * d.raw(0.5, 0.85);
    let span = d.record("handle_height", span.min(2.0 * room));
    let roundness = d.uniform("handle_roundness", 0.35, 1.0);
    assert!(span >= 3.0 * rho);

    let y_rim = h - 0.5 * t;
    let mut p = Path2::new([0.0, 0.0]);
    p.corner_to([r, 0.0], [rt, y_rim], bevel, detail.n(0.25), detail.n(0.4))
        .line_to([rt, y_rim], detail.n(1.0))
        .arc([rt - 0.5 * t, y_rim], 0.5 * t, 0.0, PI, detail.n(0.5))
        .corner_to([r - t, tb], [0.0, tb], 1.5 * t, detail.n(1.0), detail.n(0.4))
        .line_to([0.0, tb], detail.n(0.25));
    let mut mug = revolve(p.points(), detail.ring());

    // Handle centre line: out of the wall at the top attachment, around two
    // filleted corners, back into the wall at the bottom attachment.
    let outer = |y: f64| r + (rt - r) * y / y_rim;
    let (y0, y1) = (cy + 0.5 * span, cy - 0.5 * span);
    let x_out = outer(cy) + reach - rho;
    let rc = (roundness * (x_out - outer(y0)).min(0.5 * span)).max(1.5 * rho);
    let (n_line, n_arc) = (detail.n(0.25), detail.n(0.75));
    let mut c = Path2::new([outer(y0) - 0.5 * t, y0]);
    c.line_to([outer(y0) + 0.3 * rho, y0], 3)
        .corner_to([x_out, y0], [x_out, y1], rc, n_line, n_arc)
        .corner_to([x_out, y1], [outer(y1), y1], rc, detail.n(0.75), n_arc)
        .line_to([outer(y1) + 0.3 * rho, y1], n_line)
        .line_to([outer(y1) - 0.5 * t, y1], 3);
    let path = c.into_points();
    mug.append(tube_xy(&path, &handle_radii(&path, rho, w, r.min(rt), t), detail.tube_ring()));
    mug
}

/// Cross-section radii along the handle: full size outside the body,
/// shrinking smoothly inside the wall so each end cap lies within the wall
/// (between the inner and outer surfaces) and never shows in the cup.
fn handle_radii(path: &[[f64; 2]], rho: f64, w: f64, r_wall: f64, t: f64) -> Vec<(f64, f64)> {
    let mut s = vec![0.0; path.len()];
    for i in 1..path.len() {
        let (a, b) = (path[i - 1], path[i]);
        s[i] = s[i - 1] + {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            (dx * dx + dy * dy).sqrt()
        };
    }
    let total = s[path.len() - 1];
    // A cap ring at distance t/2 inside the outer wall, half-width e,
    // stays inside the wall when (r − t/2)² + e² < r².
    let end = (0.6 * (r_wall * t).sqrt() / w).min(1.0);
    let ramp = 0.5 * t + 0.3 * rho;
    s.iter()
        .map(|&si| {
            let u = (si.min(total - si) / ramp).min(1.0);
            let k = end + (1.0 - end) * u * u * (3.0 - 2.0 * u);
            (rho * k, w * k)
        })
        .collect()
}
