//! Random tabletop scenes: which models an image shows, where they stand
//! on the table, and where the camera is.
//!
//! World frame: the table is the plane y = 0 with +y up. Objects stand
//! upright (their NOCS +y up) on the table, turned about +y by a random
//! azimuth, scaled to a random metric NOCS scale, their footprint circles
//! (half the horizontal bounding-box diagonal) at least `min_gap_m` apart,
//! within a disc of radius `placement_radius_per_m` × camera distance (or
//! more when the footprints need it: 1.2·√Σ(r_i + gap/2)²; growing to 2.5
//! times over the tries of a crowded table), largest footprint first. The
//! camera sits on the upper hemisphere around a look-at point near the
//! table centre (distance, elevation, azimuth) and is rolled slightly
//! about its optical axis.
//!
//! Every draw comes from streams of (seed, image index): the choice of
//! models first (it needs only pool sizes, so meshes can be loaded
//! lazily), then the placement (it needs the meshes' extents).

use super::config::{DatasetConfig, SceneConfig};
use super::extract::InstanceSpec;
use super::geometry::{rot_y, rot_z};
use super::rng::{Purpose, Stream};
use crate::Category;
use nalgebra::{Matrix3, Vector3};

/// One object slot of an image: a model of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModelKey {
    pub category: Category,
    /// Index into the category's model list.
    pub index: usize,
}

/// The models an image shows, in slot order.
pub fn choose_models(
    seed: u64,
    image: u64,
    count: (u32, u32),
    pools: &[(Category, f64, usize)],
) -> Vec<ModelKey> {
    let mut rng = Stream::new(seed, image, Purpose::Choose, 0);
    let n = count.0 + rng.below(u64::from(count.1 - count.0) + 1) as u32;
    let weights: Vec<f64> = pools.iter().map(|p| p.1).collect();
    (0..n)
        .map(|_| {
            let (category, _, size) = pools[rng.weighted(&weights)];
            ModelKey { category, index: rng.below(size as u64) as usize }
        })
        .collect()
}

/// The camera of an image: p_cam = r_cw · (p_world − position), OpenCV axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    pub r_cw: Matrix3<f64>,
    pub position: Vector3<f64>,
}

impl CameraPose {
    /// World-to-camera as a row-major 4x4 (for the table plane's DrawItem).
    pub fn world_to_camera(&self) -> [[f64; 4]; 4] {
        let t = -(self.r_cw * self.position);
        let mut m = [[0.0; 4]; 4];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = self.r_cw[(i, j)];
            }
            m[i][3] = t[i];
        }
        m[3][3] = 1.0;
        m
    }
}

/// A placed object: slot index, metric scale and object-to-camera pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedObject {
    /// Index into the image's chosen models.
    pub slot: usize,
    pub nocs_scale: f64,
    /// Object (NOCS frame) to OpenCV camera, unit scale.
    pub rot_cv: Matrix3<f64>,
    /// The NOCS origin (bounding-box centre) in the camera, metres.
    pub t_cv: Vector3<f64>,
}

/// A planned image.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePlan {
    pub camera: CameraPose,
    /// Objects that found a place, in slot order; object k gets mask id k + 1.
    pub objects: Vec<PlacedObject>,
    /// Slots left out for lack of room.
    pub unplaced: usize,
}

impl ImagePlan {
    /// The placed objects as ground truth, for extraction and for exports alike: object k
    /// has mask id k + 1 and the category of its chosen model; `extents(slot)` as for
    /// [`place`].
    pub fn instances(
        &self,
        chosen: &[ModelKey],
        extents: impl Fn(usize) -> [f64; 3],
    ) -> Vec<InstanceSpec> {
        self.objects
            .iter()
            .enumerate()
            .map(|(n, o)| InstanceSpec {
                instance_id: (n + 1) as u8,
                category: chosen[o.slot].category,
                nocs_scale: o.nocs_scale,
                extents: extents(o.slot),
                rot_cv: o.rot_cv,
                t_cv: o.t_cv,
            })
            .collect()
    }
}

/// Places the chosen models; `extents(slot)` gives the normalized mesh's
/// extents (object axes, diagonal 1).
pub fn place(
    seed: u64,
    image: u64,
    chosen: &[ModelKey],
    extents: impl Fn(usize) -> [f64; 3],
    config: &DatasetConfig,
) -> ImagePlan {
    let s: &SceneConfig = &config.scene;
    let mut rng = Stream::new(seed, image, Purpose::Place, 0);
    let distance = rng.uniform(s.distance_m);
    let elevation = rng.uniform(s.elevation_deg).to_radians();
    let azimuth = rng.uniform(s.azimuth_deg).to_radians();
    let roll = rng.uniform(s.roll_deg).to_radians();
    let j = s.look_at_jitter_m;
    let look_at = Vector3::new(rng.uniform([-j, j]), 0.0, rng.uniform([-j, j]));
    let dir = Vector3::new(
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
        elevation.cos() * azimuth.cos(),
    );
    let position = look_at + dir * distance;
    let camera = CameraPose { r_cw: rot_z(roll) * look_rotation(look_at - position), position };

    let radius = s.placement_radius_per_m * distance;
    // Scale and azimuth of every slot (in slot order), then positions from
    // the largest footprint down, so big objects get the middle.
    let sized: Vec<(f64, f64, [f64; 3])> = chosen
        .iter()
        .enumerate()
        .map(|(slot, key)| {
            let scale = rng.uniform(config.categories[&key.category].nocs_scale_m);
            (scale, rng.uniform(s.object_azimuth_deg).to_radians(), extents(slot))
        })
        .collect();
    let foot = |slot: usize| {
        let (scale, _, e) = sized[slot];
        0.5 * scale * (e[0] * e[0] + e[2] * e[2]).sqrt()
    };
    // The disc is at least large enough to hold the footprints loosely.
    let packed =
        1.2 * (0..chosen.len()).map(|i| (foot(i) + 0.5 * s.min_gap_m).powi(2)).sum::<f64>().sqrt();
    let radius = radius.max(packed);
    let mut order: Vec<usize> = (0..chosen.len()).collect();
    order.sort_by(|&a, &b| foot(b).total_cmp(&foot(a)).then(a.cmp(&b)));
    let mut placed: Vec<PlacedObject> = Vec::new();
    let mut footprints: Vec<(f64, f64, f64)> = Vec::new();
    let mut unplaced = 0;
    for slot in order {
        let (scale, turn, e) = sized[slot];
        let (foot, height) = (foot(slot), 0.5 * scale * e[1]);
        let mut spot = None;
        for attempt in 0..s.placement_tries {
            // The disc grows with failed tries, to 2.5x at the last one, so
            // large objects still find room (perhaps partly out of view).
            let grown = radius * (1.0 + 1.5 * f64::from(attempt) / f64::from(s.placement_tries));
            let r = grown * rng.unit().sqrt();
            let phi = std::f64::consts::TAU * rng.unit();
            let (x, z) = (r * phi.cos(), r * phi.sin());
            let clear = footprints.iter().all(|&(fx, fz, fr)| {
                ((x - fx).powi(2) + (z - fz).powi(2)).sqrt() >= fr + foot + s.min_gap_m
            });
            let centre = Vector3::new(x, height, z);
            // Keep the camera well outside the object's bounding sphere.
            let camera_clear = (position - centre).norm() > 0.5 * scale + 0.05;
            if clear && camera_clear {
                spot = Some(centre);
                break;
            }
        }
        let Some(centre) = spot else {
            unplaced += 1;
            continue;
        };
        footprints.push((centre.x, centre.z, foot));
        let rot_cv = camera.r_cw * rot_y(turn);
        let t_cv = camera.r_cw * (centre - position);
        placed.push(PlacedObject { slot, nocs_scale: scale, rot_cv, t_cv });
    }
    placed.sort_by_key(|o| o.slot);
    ImagePlan { camera, objects: placed, unplaced }
}

/// World-to-camera rotation of a camera looking along `forward` with the
/// world's +y up in the image (OpenCV: x right, y down, z forward).
fn look_rotation(forward: Vector3<f64>) -> Matrix3<f64> {
    let f = forward.normalize();
    let right = f.cross(&Vector3::y()).normalize();
    let down = f.cross(&right);
    Matrix3::from_rows(&[right.transpose(), down.transpose(), f.transpose()])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pools() -> Vec<(Category, f64, usize)> {
        vec![(Category::Mug, 1.0, 3), (Category::Laptop, 1.0, 2), (Category::Can, 0.0, 5)]
    }

    #[test]
    fn choices_follow_counts_weights_and_pool_sizes() {
        let mut seen = std::collections::BTreeSet::new();
        for image in 0..300 {
            let c = choose_models(5, image, (2, 4), &pools());
            assert!((2..=4).contains(&c.len()));
            for k in &c {
                assert_ne!(k.category, Category::Can);
                assert!(k.index < if k.category == Category::Mug { 3 } else { 2 });
                seen.insert(*k);
            }
            assert_eq!(c, choose_models(5, image, (2, 4), &pools()));
        }
        assert_eq!(seen.len(), 5);
    }

    #[test]
    fn objects_stand_on_the_table_apart_and_in_front_of_the_camera() {
        let config = DatasetConfig::builtin();
        let k = config.intrinsics();
        let ext = [0.5, 0.7, 0.5];
        let (mut in_view, mut total, mut unplaced) = (0, 0, 0);
        for image in 0..200 {
            let chosen = choose_models(1, image, (3, 5), &pools());
            let plan = place(1, image, &chosen, |_| ext, &config);
            assert_eq!(plan.objects.len() + plan.unplaced, chosen.len());
            unplaced += plan.unplaced;
            let cam = plan.camera;
            let (rot_err, det_err) = crate::dataset::geometry::rotation_error(&cam.r_cw);
            assert!(rot_err < 1e-12 && det_err < 1e-12);
            // The camera is above the table and within the distance range (plus jitter).
            assert!(cam.position.y > 0.0);
            let d = cam.position.norm();
            assert!(d > 0.3 && d < 1.6, "{d}");
            let world: Vec<Vector3<f64>> =
                plan.objects.iter().map(|o| cam.r_cw.transpose() * o.t_cv + cam.position).collect();
            for (o, w) in plan.objects.iter().zip(&world) {
                // Standing upright: the object's y axis is the world's +y,
                // and its base touches the table.
                let up = cam.r_cw.transpose() * o.rot_cv * Vector3::y();
                assert!((up - Vector3::y()).norm() < 1e-12);
                assert!((w.y - 0.5 * o.nocs_scale * ext[1]).abs() < 1e-12);
                let scale = config.categories[&chosen[o.slot].category].nocs_scale_m;
                assert!(o.nocs_scale >= scale[0] && o.nocs_scale < scale[1]);
                total += 1;
                if let Some(uv) = k.project([o.t_cv.x, o.t_cv.y, o.t_cv.z]) {
                    if uv[0] >= 0.0 && uv[0] < 640.0 && uv[1] >= 0.0 && uv[1] < 480.0 {
                        in_view += 1;
                    }
                }
            }
            for i in 0..world.len() {
                for j in 0..i {
                    let (a, b) = (&plan.objects[i], &plan.objects[j]);
                    let need = 0.5
                        * (a.nocs_scale + b.nocs_scale)
                        * (ext[0] * ext[0] + ext[2] * ext[2]).sqrt()
                        + config.scene.min_gap_m;
                    let gap = ((world[i].x - world[j].x).powi(2)
                        + (world[i].z - world[j].z).powi(2))
                    .sqrt();
                    assert!(gap >= need - 1e-12, "objects {i} and {j} overlap");
                }
            }
        }
        // Crowded close-up tables push some objects out of view, rarely off the table.
        assert!(in_view as f64 > 0.8 * total as f64, "{in_view} of {total} object centres in view");
        assert!(unplaced * 50 < total, "{unplaced} objects found no room");
    }
}
