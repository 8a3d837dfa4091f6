//! The six NOCS categories, their indices, names and ShapeNet synset ids.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A NOCS object category. The discriminant is the category index used
/// everywhere in sarnet (SARNET_SPEC.md §1.2): bottle 0 … mug 5. NOCS class
/// ids are index + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    Bottle = 0,
    Bowl = 1,
    Camera = 2,
    Can = 3,
    Laptop = 4,
    Mug = 5,
}

impl Category {
    /// All categories in index order.
    pub const ALL: [Category; 6] = [
        Category::Bottle,
        Category::Bowl,
        Category::Camera,
        Category::Can,
        Category::Laptop,
        Category::Mug,
    ];

    /// Category index 0..5.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Category from its index 0..5.
    pub fn from_index(i: usize) -> Option<Category> {
        Self::ALL.get(i).copied()
    }

    /// Lower-case name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Category::Bottle => "bottle",
            Category::Bowl => "bowl",
            Category::Camera => "camera",
            Category::Can => "can",
            Category::Laptop => "laptop",
            Category::Mug => "mug",
        }
    }

    /// ShapeNetCore synset id.
    pub fn synset(self) -> &'static str {
        match self {
            Category::Bottle => "02876657",
            Category::Bowl => "02880940",
            Category::Camera => "02942699",
            Category::Can => "02946921",
            Category::Laptop => "03642806",
            Category::Mug => "03797390",
        }
    }

    /// Category from a ShapeNetCore synset id.
    pub fn from_synset(synset: &str) -> Option<Category> {
        Self::ALL.into_iter().find(|c| c.synset() == synset)
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Category {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|c| c.name() == lower || c.synset() == lower)
            .ok_or_else(|| {
                format!("unknown category '{s}' (expected one of bottle, bowl, camera, can, laptop, mug, or a ShapeNet synset id)")
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_indices_and_synsets_round_trip() {
        for (i, c) in Category::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(Category::from_index(i), Some(c));
            assert_eq!(c.name().parse::<Category>().unwrap(), c);
            assert_eq!(Category::from_synset(c.synset()), Some(c));
        }
        assert_eq!("03797390".parse::<Category>().unwrap(), Category::Mug);
        assert!("chair".parse::<Category>().is_err());
    }
}
