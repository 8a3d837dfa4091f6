//! The OpenCV (CV) and SAR-Net (GL) camera frames (spec §0).
//!
//! CV: x right, y down, z forward. GL: x right, y up, z toward the viewer.
//! `p_GL = F · p_CV` with `F = diag(1, -1, -1)`, a 180° rotation about x (det +1).
//! `F` is its own inverse, so every conversion here works in both directions.

use nalgebra::{Matrix3, Matrix4, Vector3};

/// The frame flip `F = diag(1, -1, -1)` as a 3x3 matrix.
pub fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// Flips a point or a direction between the CV and GL frames: `(x, y, z) -> (x, -y, -z)`.
pub fn flip_point(p: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, -p.y, -p.z)
}

/// Converts a CV-frame point (or camera-frame translation) to the GL frame.
pub fn cv_to_gl(p: &Vector3<f64>) -> Vector3<f64> {
    flip_point(p)
}

/// Converts a GL-frame point (or camera-frame translation) to the CV frame.
pub fn gl_to_cv(p: &Vector3<f64>) -> Vector3<f64> {
    flip_point(p)
}

/// Flips an object-to-camera linear map (rotation, possibly scaled) between frames:
/// `F · M`, i.e. rows 1 and 2 negated. `R_GL = F · R_CV` and `R_CV = F · R_GL`.
pub fn flip_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let mut out = *m;
    for c in 0..3 {
        out[(1, c)] = -out[(1, c)];
        out[(2, c)] = -out[(2, c)];
    }
    out
}

/// Flips an object-to-camera 4x4 pose between frames: `diag(F, 1) · T`
/// (rows 1 and 2 of the 3x4 part negated; the bottom row is untouched).
pub fn flip_pose(t: &Matrix4<f64>) -> Matrix4<f64> {
    let mut out = *t;
    for c in 0..4 {
        out[(1, c)] = -out[(1, c)];
        out[(2, c)] = -out[(2, c)];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flip_is_an_involution_and_a_rotation() {
        let f = flip();
        assert_eq!(f * f, Matrix3::identity());
        assert!((f.determinant() - 1.0).abs() < 1e-15);
        let p = Vector3::new(0.1, -0.2, 0.7);
        assert_eq!(gl_to_cv(&cv_to_gl(&p)), p);
        assert_eq!(cv_to_gl(&p), f * p);
        let m = Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0);
        assert_eq!(flip_rotation(&m), f * m);
        let mut t = Matrix4::identity();
        t.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
        t.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
        let ft = flip_pose(&t);
        assert_eq!(ft.fixed_view::<3, 3>(0, 0).into_owned(), f * m);
        assert_eq!(ft.fixed_view::<3, 1>(0, 3).into_owned(), f * p);
        assert_eq!(ft.row(3), t.row(3));
    }
}
