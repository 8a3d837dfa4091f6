//! The six NOCS categories: their indices, names, ShapeNet synset ids, NOCS
//! class ids and symmetries. The one definition every part of sarnet uses.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A NOCS object category. The discriminant is the category index used
/// everywhere in sarnet (SARNET_SPEC.md §1.2): bottle 0 … mug 5. NOCS class
/// ids are index + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    Bottle,
    Bowl,
    Camera,
    Can,
    Laptop,
    Mug,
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

    /// The NOCS class id: index + 1 (0 is the background).
    pub fn nocs_class_id(self) -> u32 {
        self as u32 + 1
    }

    /// The category with NOCS class id `id` (1..6).
    pub fn from_nocs_class_id(id: u32) -> Option<Category> {
        id.checked_sub(1).and_then(|i| Self::from_index(i as usize))
    }

    /// Whether the shape is symmetric under any rotation about its y axis
    /// (bottle, bowl, can): the shape-alignment loss takes the best of its
    /// rotations about y, and evaluation ignores the angle about y.
    pub fn is_y_symmetric(self) -> bool {
        matches!(self, Category::Bottle | Category::Bowl | Category::Can)
    }

    /// Whether evaluation treats one instance as symmetric about y: the
    /// y-symmetric categories always, a mug when its handle is hidden.
    pub fn is_y_symmetric_instance(self, handle_visible: bool) -> bool {
        self.is_y_symmetric() || (self == Category::Mug && !handle_visible)
    }

    /// The symmetry operator D of the symmetric cloud (SARNET_SPEC.md §2.3),
    /// row-major: a half turn about y for the y-symmetric categories, the
    /// mirror z → −z for the others (mug, laptop, camera are symmetric
    /// about their xy plane).
    pub fn sym_operator(self) -> [[f64; 3]; 3] {
        if self.is_y_symmetric() {
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
        } else {
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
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
        for c in Category::ALL {
            assert_eq!(Category::from_nocs_class_id(c.nocs_class_id()), Some(c));
        }
        assert_eq!(Category::Bottle.nocs_class_id(), 1);
        assert_eq!(Category::from_nocs_class_id(0), None);
        assert_eq!(Category::from_nocs_class_id(7), None);
        assert!("chair".parse::<Category>().is_err());
    }

    #[test]
    fn symmetries() {
        assert!(Category::Bottle.is_y_symmetric_instance(true));
        assert!(Category::Mug.is_y_symmetric_instance(false));
        assert!(!Category::Mug.is_y_symmetric_instance(true));
        assert!(!Category::Laptop.is_y_symmetric_instance(false));
        assert!(!Category::Mug.is_y_symmetric());
        // The built-in dataset config uses these operators.
        let config = crate::dataset::DatasetConfig::builtin();
        for c in Category::ALL {
            assert_eq!(config.categories[&c].sym_operator, c.sym_operator(), "{c}");
        }
    }
}
