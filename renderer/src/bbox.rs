//! The NOCS bounding box of an object: its 8 corners in the order of
//! SARNET_SPEC.md §4 step 14 (the reference's), and its 12 edges. The
//! metrics' 3D IoU, the overlays and the dataset preview all use these.

use nalgebra::Vector3;

/// The corners (±sx/2, ±sy/2, ±sz/2) of a box of extents `size` centred at
/// the origin, in the order (+,+,+), (+,+,−), (−,+,+), (−,+,−), (+,−,+),
/// (+,−,−), (−,−,+), (−,−,−).
pub fn box_corners(size: &Vector3<f64>) -> [Vector3<f64>; 8] {
    let h = size * 0.5;
    let s = [
        (1.0, 1.0, 1.0),
        (1.0, 1.0, -1.0),
        (-1.0, 1.0, 1.0),
        (-1.0, 1.0, -1.0),
        (1.0, -1.0, 1.0),
        (1.0, -1.0, -1.0),
        (-1.0, -1.0, 1.0),
        (-1.0, -1.0, -1.0),
    ];
    s.map(|(a, b, c)| Vector3::new(a * h.x, b * h.y, c * h.z))
}

/// The 12 edges of [`box_corners`] as corner index pairs.
pub const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 3),
    (4, 5),
    (4, 6),
    (5, 7),
    (6, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_follow_the_reference_order() {
        let c = box_corners(&Vector3::new(2.0, 4.0, 6.0));
        assert_eq!(c[0], Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(c[1], Vector3::new(1.0, 2.0, -3.0));
        assert_eq!(c[7], Vector3::new(-1.0, -2.0, -3.0));
        for (a, b) in BOX_EDGES {
            let diff = (c[a] - c[b]).iter().filter(|v| v.abs() > 0.0).count();
            assert_eq!(diff, 1, "edge {a}-{b} must change one coordinate");
        }
    }
}
