//! The six NOCS categories and their rotational symmetry (spec §1.1, §5.3, §5.5).

use serde::{Deserialize, Serialize};
use std::fmt;

/// A NOCS category. The discriminant is the NOCS class id (1..6; 0 is background).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NocsClass {
    /// class id 1
    Bottle = 1,
    /// class id 2
    Bowl = 2,
    /// class id 3
    Camera = 3,
    /// class id 4
    Can = 4,
    /// class id 5
    Laptop = 5,
    /// class id 6
    Mug = 6,
}

impl NocsClass {
    /// All classes in id order.
    pub const ALL: [NocsClass; 6] = [
        NocsClass::Bottle,
        NocsClass::Bowl,
        NocsClass::Camera,
        NocsClass::Can,
        NocsClass::Laptop,
        NocsClass::Mug,
    ];

    /// The NOCS class id (1..6).
    pub fn id(self) -> u32 {
        self as u32
    }

    /// The 0-based category index (`class_id − 1`).
    pub fn index(self) -> usize {
        self as usize - 1
    }

    /// The class with NOCS id `id`, if it is one of 1..6.
    pub fn from_id(id: u32) -> Option<NocsClass> {
        id.checked_sub(1)
            .and_then(|i| NocsClass::ALL.get(i as usize).copied())
    }

    /// Lower-case name, as in the NOCS synset list and `metrics.json`.
    pub fn name(self) -> &'static str {
        match self {
            NocsClass::Bottle => "bottle",
            NocsClass::Bowl => "bowl",
            NocsClass::Camera => "camera",
            NocsClass::Can => "can",
            NocsClass::Laptop => "laptop",
            NocsClass::Mug => "mug",
        }
    }

    /// Whether evaluation treats an instance as symmetric about its object y axis:
    /// bottle, bowl and can always; a mug only when its GT handle is not visible.
    pub fn is_y_symmetric(self, handle_visible: bool) -> bool {
        match self {
            NocsClass::Bottle | NocsClass::Bowl | NocsClass::Can => true,
            NocsClass::Mug => !handle_visible,
            NocsClass::Camera | NocsClass::Laptop => false,
        }
    }
}

impl fmt::Display for NocsClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_names_and_symmetry() {
        for (i, c) in NocsClass::ALL.iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(NocsClass::from_id(c.id()), Some(*c));
        }
        assert_eq!(NocsClass::from_id(0), None);
        assert_eq!(NocsClass::from_id(7), None);
        assert_eq!(NocsClass::Mug.name(), "mug");
        assert!(NocsClass::Bottle.is_y_symmetric(true));
        assert!(NocsClass::Mug.is_y_symmetric(false));
        assert!(!NocsClass::Mug.is_y_symmetric(true));
        assert!(!NocsClass::Laptop.is_y_symmetric(false));
    }
}
