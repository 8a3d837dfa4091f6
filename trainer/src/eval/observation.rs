//! From a depth image and an instance mask to the network's input cloud (spec §4 steps 1–4
//! and 7), for `sarnet predict`.
//!
//! [`back_project_instance`] gives the [`BackProjected`] cloud; the two normalisations and the
//! purification between them (3D-GCN and the outlier filter, spec §4 steps 5–6) are in
//! [`super::purify`] (with [`super::purify::Purifier::NONE`] the second normalisation runs on
//! the first one's output, as for rendered masks in `sarnet eval`). The reference shuffles the 2,048 points after the first
//! normalisation; here the subset is already in random order (a partial Fisher–Yates draw),
//! and only a padded cloud keeps the raster order, which no later stage depends on.

use nalgebra::Vector3;
use rand::Rng;

use sarnet_renderer::camera::Intrinsics;
pub use sarnet_renderer::crop_window::{crop_window, MAX_WINDOW};
use sarnet_renderer::frames::back_project_gl;
use sarnet_renderer::normalisation::Normalisation;

/// Fewest valid pixels the reference accepts for an instance.
pub const MIN_PIXELS: usize = 32;
/// Points the reference resamples every instance to.
pub const INPUT_POINTS: usize = 2048;

/// A depth image (metres, 0 = invalid) with its instance mask, row-major.
#[derive(Debug, Clone, Copy)]
pub struct DepthAndMask<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Depth in metres, `width · height` values.
    pub depth_m: &'a [f32],
    /// Instance ids, `width · height` values.
    pub mask: &'a [u16],
}

/// Why an instance cannot be predicted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// No pixel of the mask has the id.
    #[error("the mask has no pixel with instance id {id} (ids present: {present:?})")]
    MaskIdAbsent {
        /// Requested id.
        id: u16,
        /// Ids in the mask, background included.
        present: Vec<u16>,
    },
    /// Too few pixels with the id and a valid depth.
    #[error(
        "instance {id} has {found} pixels with a valid depth inside its crop window; at least \
         {MIN_PIXELS} are needed"
    )]
    TooFewPoints {
        /// Requested id.
        id: u16,
        /// Valid pixels found.
        found: usize,
    },
}

/// The cloud of one instance and its normalisation frames.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservedCloud {
    /// Network input: the resampled cloud after both normalisations (frame P).
    pub points: Vec<Vector3<f64>>,
    /// Frame of the first normalisation (`c_seg`, `s_seg`).
    pub seg: Normalisation,
    /// Frame of the second normalisation (`c`, `s`).
    pub obs: Normalisation,
    /// Distinct valid pixels used.
    pub valid_pixels: usize,
    /// Mask bounding box (row min, column min, row max, column max), inclusive.
    pub bbox: (usize, usize, usize, usize),
    /// Crop window (row, column, side).
    pub window: (usize, usize, usize),
}

/// The back-projected points of one instance's mask, before any normalisation.
#[derive(Debug, Clone, PartialEq)]
pub struct BackProjected {
    /// The resampled cloud in GL metres.
    pub cloud_gl: Vec<Vector3<f64>>,
    /// Distinct valid pixels used.
    pub valid_pixels: usize,
    /// Mask bounding box (row min, column min, row max, column max), inclusive.
    pub bbox: (usize, usize, usize, usize),
    /// Crop window (row, column, side).
    pub window: (usize, usize, usize),
}

/// Spec §4 steps 1–3 for instance `id`: pixels of the id with depth > 0 inside the crop
/// window, a random subset of `points` (or wrap padding), back-projected to GL metres.
pub fn back_project_instance<R: Rng + ?Sized>(
    image: &DepthAndMask<'_>,
    id: u16,
    camera: &Intrinsics,
    points: usize,
    rng: &mut R,
) -> Result<BackProjected, ObservationError> {
    let (w, h) = (image.width, image.height);
    let mut bbox: Option<(usize, usize, usize, usize)> = None;
    for (i, &m) in image.mask.iter().enumerate() {
        if m == id {
            let (r, c) = (i / w, i % w);
            bbox = Some(match bbox {
                None => (r, c, r, c),
                Some((r0, c0, r1, c1)) => (r0.min(r), c0.min(c), r1.max(r), c1.max(c)),
            });
        }
    }
    let Some(bbox) = bbox else {
        let mut present: Vec<u16> = image.mask.to_vec();
        present.sort_unstable();
        present.dedup();
        return Err(ObservationError::MaskIdAbsent { id, present });
    };
    let window = crop_window(bbox, w, h);
    let (wr, wc, side) = window;
    let mut pixels = Vec::new();
    for r in wr..wr + side {
        for c in wc..wc + side {
            let i = r * w + c;
            let d = image.depth_m[i];
            if image.mask[i] == id && d > 0.0 && d.is_finite() {
                pixels.push((r, c, d as f64));
            }
        }
    }
    if pixels.len() < MIN_PIXELS {
        return Err(ObservationError::TooFewPoints { id, found: pixels.len() });
    }
    let valid_pixels = pixels.len();
    let chosen: Vec<usize> = if pixels.len() > points {
        let mut idx: Vec<usize> = (0..pixels.len()).collect();
        for i in 0..points {
            let j = rng.random_range(i..idx.len());
            idx.swap(i, j);
        }
        idx.truncate(points);
        idx
    } else {
        (0..points).map(|i| i % pixels.len()).collect()
    };
    let cloud_gl: Vec<Vector3<f64>> = chosen
        .iter()
        .map(|&i| {
            let (r, c, z) = pixels[i];
            back_project_gl(camera, c as f64, r as f64, z)
        })
        .collect();
    Ok(BackProjected { cloud_gl, valid_pixels, bbox, window })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn plane_instance_back_projects_to_its_depth() {
        let (w, h) = (64, 48);
        let depth = vec![0.8f32; w * h];
        let mut mask = vec![255u16; w * h];
        for r in 10..30 {
            for c in 20..40 {
                mask[r * w + c] = 3;
            }
        }
        let cam = Intrinsics { width: 64, height: 48, fx: 50.0, fy: 50.0, cx: 31.5, cy: 23.5 };
        let img = DepthAndMask { width: w, height: h, depth_m: &depth, mask: &mask };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let bp = back_project_instance(&img, 3, &cam, 256, &mut rng).unwrap();
        assert_eq!(bp.valid_pixels, 400);
        assert_eq!(bp.cloud_gl.len(), 256);
        // All points lie at GL z = −0.8.
        for q in &bp.cloud_gl {
            assert!((q.z + 0.8).abs() < 1e-6);
        }
        let err = back_project_instance(&img, 4, &cam, 256, &mut rng).unwrap_err();
        assert_eq!(err, ObservationError::MaskIdAbsent { id: 4, present: vec![3, 255] });
        let mut tiny = mask.clone();
        tiny.iter_mut().for_each(|m| *m = 255);
        tiny[0] = 3;
        let img = DepthAndMask { mask: &tiny, ..img };
        assert_eq!(
            back_project_instance(&img, 3, &cam, 256, &mut rng).unwrap_err(),
            ObservationError::TooFewPoints { id: 3, found: 1 }
        );
    }
}
