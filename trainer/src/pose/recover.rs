//! From network outputs to the CV-frame pose and metric size (spec §4 steps 10–13).
//!
//! All inputs of the network live in the GL frame, normalised twice: first by the
//! segmentation-window frame (`c_seg`, `s_seg`), then by the frame of the segmented
//! cloud (`c`, `s`). The outputs here undo both and flip to the OpenCV frame.

use crate::align::{ransac_similarity, RansacParams};
use nalgebra::{Matrix3, Matrix4, Vector3};
use rand::Rng;
use sarnet_renderer::frames::{flip_rotation, gl_to_cv};
use sarnet_renderer::normalisation::Normalisation;

/// Turns the GL-frame scaled rotation `s·R_GL` of a similarity fit (template → predicted
/// SA) into a pure CV-frame rotation: negate rows 1 and 2 (`F · M`), then divide by
/// `∛det`. `None` when the determinant is zero or not finite.
pub fn rotation_cv_from_gl(scaled_rotation_gl: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let m = flip_rotation(scaled_rotation_gl);
    let det = m.determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    Some(m / det.cbrt())
}

/// Spec §4 step 10 end to end: RANSAC + Umeyama from the template `K` to the predicted
/// SA points (both in the GL object/normalised frames), then [`rotation_cv_from_gl`].
/// Falls back to the identity, as the reference does, when RANSAC fails.
pub fn estimate_rotation_cv<R: Rng + ?Sized>(
    template: &[Vector3<f64>],
    pred_sa: &[Vector3<f64>],
    rng: &mut R,
) -> Matrix3<f64> {
    ransac_similarity(template, pred_sa, &RansacParams::default(), rng)
        .and_then(|fit| rotation_cv_from_gl(&fit.similarity.scaled_rotation()))
        .unwrap_or_else(Matrix3::identity)
}

/// The object centre `o` voted in frame P: the plain mean of all votes (no clustering).
/// `None` for no votes.
pub fn vote_centre(votes: &[Vector3<f64>]) -> Option<Vector3<f64>> {
    (!votes.is_empty()).then(|| votes.iter().sum::<Vector3<f64>>() / votes.len() as f64)
}

/// `t_GL = c_seg + s_seg · (c + s · o)`: the voted centre `o` (frame P) back in GL metres.
pub fn translation_gl(o: &Vector3<f64>, obs: &Normalisation, seg: &Normalisation) -> Vector3<f64> {
    seg.denormalise(&obs.denormalise(o))
}

/// Translation from votes in the OpenCV frame: [`vote_centre`], then [`translation_gl`],
/// then `(x, −y, −z)`. `None` for no votes.
pub fn translation_cv_from_votes(
    votes: &[Vector3<f64>],
    obs: &Normalisation,
    seg: &Normalisation,
) -> Option<Vector3<f64>> {
    vote_centre(votes).map(|o| gl_to_cv(translation_gl(&o, obs, seg)))
}

/// Metric extents along the object axes: `pred_OS · s · s_seg`.
pub fn metric_size(
    pred_os: &Vector3<f64>,
    obs: &Normalisation,
    seg: &Normalisation,
) -> Vector3<f64> {
    // A box of extent −e is the box of extent e (corners at ±e/2); the size head is not
    // constrained to be positive, so a barely trained model can give negative extents.
    (pred_os * (obs.scale * seg.scale)).abs()
}

/// The output pose `[R_CV | t_CV]` with unit scale, as a 4x4 (`pred_RTs`).
pub fn pose_cv(rotation_cv: &Matrix3<f64>, translation_cv: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(rotation_cv);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(translation_cv);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use sarnet_renderer::frames::flip;

    #[test]
    fn rotation_from_gl_similarity_is_pure_cv_rotation() {
        let r_cv = Rotation3::from_euler_angles(0.3, 1.0, -0.6).into_inner();
        let sr_gl = flip() * r_cv * 0.42;
        let got = rotation_cv_from_gl(&sr_gl).unwrap();
        assert!((got - r_cv).norm() < 1e-12);
        assert!(rotation_cv_from_gl(&Matrix3::zeros()).is_none());
    }

    #[test]
    fn estimated_rotation_recovers_template_rotation() {
        let template: Vec<_> = (0..36)
            .map(|i| {
                let f = i as f64;
                Vector3::new((f * 0.7).sin(), (f * 1.3).cos(), (f * 0.4).sin() * 0.8)
            })
            .collect();
        let r_cv = Rotation3::from_euler_angles(-0.2, 0.5, 2.0).into_inner();
        let r_gl = flip() * r_cv;
        let sa: Vec<_> = template.iter().map(|k| r_gl * k).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let got = estimate_rotation_cv(&template, &sa, &mut rng);
        assert!((got - r_cv).norm() < 1e-9);
        // Degenerate SA: identity fallback.
        let flat = vec![Vector3::zeros(); 36];
        assert_eq!(estimate_rotation_cv(&template, &flat, &mut rng), Matrix3::identity());
    }

    #[test]
    fn translation_and_size_undo_both_normalisations() {
        let seg = Normalisation { centre: Vector3::new(0.1, -0.2, -0.8), scale: 0.3 };
        let obs = Normalisation { centre: Vector3::new(0.05, 0.1, -0.02), scale: 0.5 };
        let votes = vec![Vector3::new(0.2, 0.0, 0.0), Vector3::new(0.0, 0.2, -0.4)];
        let o = Vector3::new(0.1, 0.1, -0.2);
        let t_gl = seg.centre + seg.scale * (obs.centre + obs.scale * o);
        assert!((translation_gl(&o, &obs, &seg) - t_gl).norm() < 1e-15);
        let t_cv = translation_cv_from_votes(&votes, &obs, &seg).unwrap();
        assert!((t_cv - Vector3::new(t_gl.x, -t_gl.y, -t_gl.z)).norm() < 1e-15);
        assert!(translation_cv_from_votes(&[], &obs, &seg).is_none());
        let size = metric_size(&Vector3::new(1.0, 2.0, 0.5), &obs, &seg);
        assert!((size - Vector3::new(0.15, 0.3, 0.075)).norm() < 1e-15);
        let p = pose_cv(&Matrix3::identity(), &t_cv);
        assert_eq!(p.row(3), Matrix4::<f64>::identity().row(3));
        assert_eq!(p.fixed_view::<3, 1>(0, 3).into_owned(), t_cv);
    }
}
