//! Seeded drawing of shape parameters, recorded by name.

use crate::Category;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Map, Value};

/// A seeded source of uniform numbers that records every parameter it
/// hands out, so the drawn shape can be reported in
/// [`super::ProceduralMesh::params`].
pub(crate) struct Draw {
    rng: ChaCha8Rng,
    params: Map<String, Value>,
}

impl Draw {
    /// The stream for (category, seed): the seed is mixed with the category
    /// index so the categories do not share their numbers.
    pub(crate) fn new(category: Category, seed: u64) -> Self {
        let mix = (category.index() as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        Draw { rng: ChaCha8Rng::seed_from_u64(seed ^ mix), params: Map::new() }
    }

    /// A uniform number in [lo, hi), not recorded. Built from the raw 64-bit
    /// output so it does not depend on rand's float sampling.
    pub(crate) fn raw(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        lo + (hi - lo) * u
    }

    /// A uniform number in [lo, hi), recorded as `name`.
    pub(crate) fn uniform(&mut self, name: &str, lo: f64, hi: f64) -> f64 {
        let v = self.raw(lo, hi);
        self.record(name, v)
    }

    /// `base` times a uniform number in [lo, hi), recorded as `name`.
    pub(crate) fn scaled(&mut self, name: &str, base: f64, lo: f64, hi: f64) -> f64 {
        let u = self.raw(lo, hi);
        self.record(name, base * u)
    }

    /// `base` plus a uniform number in [lo, hi), recorded as `name`.
    pub(crate) fn offset(&mut self, name: &str, base: f64, lo: f64, hi: f64) -> f64 {
        let u = self.raw(lo, hi);
        self.record(name, base + u)
    }

    /// Records a (derived) parameter value and returns it.
    pub(crate) fn record(&mut self, name: &str, value: f64) -> f64 {
        self.params.insert(name.to_string(), Value::from(value));
        value
    }

    /// The recorded parameters as a JSON object.
    pub(crate) fn into_params(self) -> Value {
        Value::Object(self.params)
    }
}
