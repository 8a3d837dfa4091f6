//! Frame conversions and the target formulas of SARNET_SPEC.md §0 and §2.3.
//!
//! The renderer and the stored `pose_cv` use the OpenCV camera frame (x
//! right, y down, z forward); everything the network sees is in the
//! SAR-Net "GL" frame, `p_GL = F·p_CV` with `F = diag(1, −1, −1)`.

use nalgebra::{Matrix3, Vector3};

/// F = diag(1, −1, −1): OpenCV camera to GL camera (a half turn about x,
/// det +1). F is its own inverse.
pub fn gl_flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// A point or direction from the OpenCV to the GL frame (and back: F = F⁻¹).
pub fn cv_to_gl(p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, -p.y, -p.z)
}

/// An object-to-camera rotation from the OpenCV to the GL frame: F·R.
pub fn rotation_cv_to_gl(r_cv: &Matrix3<f64>) -> Matrix3<f64> {
    gl_flip() * r_cv
}

/// The symmetric partner of a normalized point (SARNET_SPEC.md §2.3 step
/// 6): `R·D·Rᵀ·(p − OC) + OC`, i.e. into the object frame, apply D about
/// the object origin, and back.
pub fn sym_point(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    d: &Matrix3<f64>,
    oc: &Vector3<f64>,
) -> Vector3<f64> {
    r * d * r.transpose() * (p - oc) + oc
}

/// |R·Rᵀ − I| (max entry) and |det R − 1|: how far R is from a rotation.
pub fn rotation_error(r: &Matrix3<f64>) -> (f64, f64) {
    (
        (r * r.transpose() - Matrix3::identity()).abs().max(),
        (r.determinant() - 1.0).abs(),
    )
}

/// The 8 corners (±sx/2, ±sy/2, ±sz/2) of a box of extents `size`, in the
/// order of SARNET_SPEC.md §4 step 14.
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

/// Rotation about +y by `angle` radians.
pub fn rot_y(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about +z by `angle` radians.
pub fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A row-major 3x3 array from a matrix.
pub fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn gl_and_opencv_conversions_round_trip_and_keep_handedness() {
        let r_cv = *Rotation3::from_euler_angles(0.3, -1.1, 2.0).matrix();
        let t_cv = Vector3::new(0.1, -0.2, 0.9);
        let r_gl = rotation_cv_to_gl(&r_cv);
        assert!((r_gl.determinant() - 1.0).abs() < 1e-12);
        assert!((rotation_cv_to_gl(&r_gl) - r_cv).abs().max() < 1e-15);
        let p = Vector3::new(0.02, 0.03, -0.01);
        // Mapping a point then converting equals converting the pose.
        let a = cv_to_gl(r_cv * p + t_cv);
        let b = r_gl * p + cv_to_gl(t_cv);
        assert!((a - b).abs().max() < 1e-15);
        assert_eq!(cv_to_gl(cv_to_gl(p)), p);
        // A point in front of the camera has z > 0 in OpenCV, z < 0 in GL.
        assert!(cv_to_gl(t_cv).z < 0.0 && cv_to_gl(t_cv).y > 0.0);
    }

    #[test]
    fn sym_point_applies_d_in_the_object_frame() {
        let r = *Rotation3::from_euler_angles(0.5, 0.2, -0.7).matrix();
        let oc = Vector3::new(0.1, -0.3, 0.2);
        let d = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        let o = Vector3::new(0.3, 0.1, -0.2);
        let p = r * o + oc;
        let q = sym_point(&p, &r, &d, &oc);
        assert!((q - (r * Vector3::new(-0.3, 0.1, 0.2) + oc)).abs().max() < 1e-14);
        // D is an involution here: applying twice gives the point back.
        assert!((sym_point(&q, &r, &d, &oc) - p).abs().max() < 1e-14);
        // The half turn commutes with azimuth: R·Ry(θ) gives the same SC.
        let r2 = r * rot_y(0.9);
        assert!((sym_point(&p, &r2, &d, &oc) - q).abs().max() < 1e-12);
    }

    #[test]
    fn box_corners_follow_the_reference_order() {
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
