//! Similarity alignment of corresponding point sets (spec §4 step 10).
//!
//! [`umeyama()`] fits `target ≈ s · R · source + t` in closed form; [`ransac`] wraps it
//! in SPD/SAR-Net's RANSAC loop, seeded so results repeat.

pub mod ransac;
pub mod umeyama;

pub use ransac::{ransac_similarity, ransac_similarity_seeded, RansacFit, RansacParams};
pub use umeyama::{umeyama, Similarity};
