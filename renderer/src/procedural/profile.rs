//! 2D polylines built from lines, cubic Béziers, circular arcs and
//! filleted corners: the meridian profiles of revolved parts and the centre
//! line of the mug handle.

use super::detmath::sin_cos;

/// A 2D point or vector.
pub(crate) type P2 = [f64; 2];

fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: P2, s: f64) -> P2 {
    [a[0] * s, a[1] * s]
}
fn len(a: P2) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}
/// Linear interpolation a + (b − a)·t.
pub(crate) fn lerp(a: P2, b: P2, t: f64) -> P2 {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// Point and (unnormalised) derivative of a cubic Bézier at t.
pub(crate) fn cubic(p0: P2, c1: P2, c2: P2, p3: P2, t: f64) -> (P2, P2) {
    let u = 1.0 - t;
    let (b0, b1, b2, b3) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
    let p = [
        b0 * p0[0] + b1 * c1[0] + b2 * c2[0] + b3 * p3[0],
        b0 * p0[1] + b1 * c1[1] + b2 * c2[1] + b3 * p3[1],
    ];
    let (d0, d1, d2) = (3.0 * u * u, 6.0 * u * t, 3.0 * t * t);
    let d = [
        d0 * (c1[0] - p0[0]) + d1 * (c2[0] - c1[0]) + d2 * (p3[0] - c2[0]),
        d0 * (c1[1] - p0[1]) + d1 * (c2[1] - c1[1]) + d2 * (p3[1] - c2[1]),
    ];
    (p, d)
}

/// Unit vector of `a` rotated by +90° (counter-clockwise).
pub(crate) fn left_normal(a: P2) -> P2 {
    let l = len(a);
    [-a[1] / l, a[0] / l]
}

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// True when segments ab and cd share any point.
fn segments_touch(a: P2, b: P2, c: P2, d: P2) -> bool {
    let (d1, d2) = (cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(d, a)));
    let (d3, d4) = (cross(sub(d, c), sub(a, c)), cross(sub(d, c), sub(b, c)));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    let on = |p: P2, q: P2, r: P2, o: f64| {
        o == 0.0
            && r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    on(a, b, c, d1) || on(a, b, d, d2) || on(c, d, a, d3) || on(c, d, b, d4)
}

/// True when the closed polygon through `pts` (last point joined back to
/// the first) does not cross or touch itself. Quadratic; for debug checks.
pub(crate) fn is_simple_polygon(pts: &[P2]) -> bool {
    let n = pts.len();
    (0..n).all(|i| {
        (i + 2..n).all(|j| {
            (i == 0 && j == n - 1)
                || !segments_touch(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])
        })
    })
}

/// A polyline under construction. Points closer than 1e-12 to the last
/// one are skipped, so pieces can be chained without duplicates.
#[derive(Debug, Clone)]
pub(crate) struct Path2 {
    pts: Vec<P2>,
}

impl Path2 {
    /// Starts at `p`.
    pub(crate) fn new(p: P2) -> Self {
        Path2 { pts: vec![p] }
    }

    /// The current end point.
    pub(crate) fn last(&self) -> P2 {
        *self.pts.last().expect("a path is never empty")
    }

    /// Appends a point (skipped when it repeats the last one).
    pub(crate) fn push(&mut self, p: P2) -> &mut Self {
        if len(sub(p, self.last())) > 1e-12 {
            self.pts.push(p);
        }
        self
    }

    /// A straight line to `p` in `n` equal pieces.
    pub(crate) fn line_to(&mut self, p: P2, n: usize) -> &mut Self {
        let a = self.last();
        let n = n.max(1);
        for i in 1..n {
            self.push(lerp(a, p, i as f64 / n as f64));
        }
        self.push(p)
    }

    /// A cubic Bézier to `p` with control points c1, c2, in `n` pieces.
    pub(crate) fn cubic_to(&mut self, c1: P2, c2: P2, p: P2, n: usize) -> &mut Self {
        let a = self.last();
        let n = n.max(1);
        for i in 1..n {
            self.push(cubic(a, c1, c2, p, i as f64 / n as f64).0);
        }
        self.push(p)
    }

    /// A circular arc about `center` from angle a0 to a1 (radians, positive
    /// = counter-clockwise) in `n` pieces. The path should already be at
    /// the arc's start point.
    pub(crate) fn arc(&mut self, center: P2, radius: f64, a0: f64, a1: f64, n: usize) -> &mut Self {
        let n = n.max(1);
        for i in 1..=n {
            let (s, c) = sin_cos(a0 + (a1 - a0) * i as f64 / n as f64);
            self.push([center[0] + radius * c, center[1] + radius * s]);
        }
        self
    }

    /// Heads for the polyline corner `corner` (the next corner being
    /// `next`), rounding it with a circular fillet of `radius`: a line of
    /// `n_line` pieces to the fillet start, then an arc of `n_arc` pieces.
    /// The fillet is shrunk to use at most half of either leg. The path
    /// ends at the fillet's end, on the leg toward `next`.
    pub(crate) fn corner_to(
        &mut self,
        corner: P2,
        next: P2,
        radius: f64,
        n_line: usize,
        n_arc: usize,
    ) -> &mut Self {
        let a = self.last();
        let (din, dout) = (sub(corner, a), sub(next, corner));
        let (lin, lout) = (len(din), len(dout));
        let (u_in, u_out) = (scale(din, 1.0 / lin), scale(dout, 1.0 / lout));
        let cross = u_in[0] * u_out[1] - u_in[1] * u_out[0];
        let dot = u_in[0] * u_out[0] + u_in[1] * u_out[1];
        if radius <= 0.0 || cross.abs() < 1e-9 {
            return self.line_to(corner, n_line);
        }
        assert!(dot > -0.9, "fillet turn too sharp");
        let tan_half = cross.abs() / (1.0 + dot);
        let d = (radius * tan_half).min(0.5 * lin).min(0.5 * lout);
        let r = d / tan_half;
        let start = sub(corner, scale(u_in, d));
        let end = add(corner, scale(u_out, d));
        let side = if cross > 0.0 { left_normal(u_in) } else { scale(left_normal(u_in), -1.0) };
        let center = add(start, scale(side, r));
        self.line_to(start, n_line);
        let (v0, v1) = (sub(start, center), sub(end, center));
        let n = n_arc.max(1);
        for i in 1..n {
            let v = lerp(v0, v1, i as f64 / n as f64);
            self.push(add(center, scale(v, r / len(v))));
        }
        self.push(end)
    }

    /// The points.
    pub(crate) fn points(&self) -> &[P2] {
        &self.pts
    }

    /// Consumes the path into its points.
    pub(crate) fn into_points(self) -> Vec<P2> {
        self.pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fillet_stays_on_its_circle_and_joins_both_legs() {
        let mut p = Path2::new([0.0, 0.0]);
        p.corner_to([1.0, 0.0], [1.0, 1.0], 0.2, 2, 8).line_to([1.0, 1.0], 1);
        let pts = p.points();
        assert_eq!(pts[0], [0.0, 0.0]);
        assert_eq!(*pts.last().unwrap(), [1.0, 1.0]);
        // Fillet start (0.8, 0), end (1, 0.2), centre (0.8, 0.2).
        assert!(pts.iter().any(|q| len(sub(*q, [0.8, 0.0])) < 1e-12));
        assert!(pts.iter().any(|q| len(sub(*q, [1.0, 0.2])) < 1e-12));
        for q in pts.iter().filter(|q| q[0] > 0.8 + 1e-9 && q[1] < 0.2 - 1e-9) {
            assert!((len(sub(*q, [0.8, 0.2])) - 0.2).abs() < 1e-12);
        }
        for w in pts.windows(2) {
            assert!(len(sub(w[1], w[0])) > 1e-12);
        }
    }

    #[test]
    fn simple_polygon_check() {
        assert!(is_simple_polygon(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]));
        assert!(!is_simple_polygon(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]));
        assert!(!is_simple_polygon(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.0], [0.0, 1.0]]));
    }
}
