//! Train/val model-id lists: `<dir>/<category>_<split>.txt` (e.g.
//! `shapenet_lists/mug_train.txt`), one model id per line, sorted.
//!
//! The split is a pure function of (seed, model id), so adding a model to a
//! category never moves the others between splits.

use super::layout::{LayoutError, ModelEntry};
use crate::atomic_file::write_bytes_atomic;
use crate::Category;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A dataset split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Val,
}

impl Split {
    /// Both splits.
    pub const ALL: [Split; 2] = [Split::Train, Split::Val];

    /// Lower-case name as used in file names: `train` or `val`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "train" => Ok(Split::Train),
            "val" | "validation" => Ok(Split::Val),
            _ => Err(format!("unknown split '{s}' (expected train or val)")),
        }
    }
}

/// File name of a list: `<category>_<split>.txt`.
pub fn list_file_name(category: Category, split: Split) -> String {
    format!("{}_{}.txt", category.name(), split.name())
}

/// Path of a list in `dir`.
pub fn list_path(dir: &Path, category: Category, split: Split) -> PathBuf {
    dir.join(list_file_name(category, split))
}

/// FNV-1a, 64 bit.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// SplitMix64 finalizer.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A stable uniform number in [0, 1) for a model id under a seed.
fn unit_hash(seed: u64, id: &str) -> f64 {
    (splitmix64(seed ^ fnv1a64(id.as_bytes())) >> 11) as f64 / (1u64 << 53) as f64
}

/// Splits the models of each category into train and val.
///
/// Per category the ids are sorted and deduplicated; an id goes to val iff
/// its stable hash `u(seed, id)` in [0, 1) is below `val_fraction`, so the
/// assignment of an id does not depend on the other ids. Two exceptions
/// keep the lists usable: a category with one model puts it in train, and
/// a category with two or more models and `val_fraction > 0` always has at
/// least one val model (the id with the smallest hash) — only in that
/// fallback can adding a model move another one (back to train).
///
/// Every category present gets both keys (a list may be empty).
pub fn split_models(
    entries: &[ModelEntry],
    val_fraction: f64,
    seed: u64,
) -> BTreeMap<(Category, Split), Vec<String>> {
    let mut by_category: BTreeMap<Category, Vec<&str>> = BTreeMap::new();
    for e in entries {
        by_category.entry(e.category).or_default().push(&e.model_id);
    }
    let mut out = BTreeMap::new();
    for (category, mut ids) in by_category {
        ids.sort_unstable();
        ids.dedup();
        let hashes: Vec<f64> = ids.iter().map(|id| unit_hash(seed, id)).collect();
        let mut val: Vec<bool> =
            hashes.iter().map(|&u| ids.len() >= 2 && u < val_fraction).collect();
        if ids.len() >= 2 && val_fraction > 0.0 && !val.contains(&true) {
            let min = (0..ids.len()).min_by(|&a, &b| hashes[a].total_cmp(&hashes[b])).unwrap_or(0);
            val[min] = true;
        }
        for split in Split::ALL {
            let list = ids
                .iter()
                .zip(&val)
                .filter(|(_, &v)| v == (split == Split::Val))
                .map(|(id, _)| id.to_string());
            out.insert((category, split), list.collect());
        }
    }
    out
}

/// Writes every list to `dir/<category>_<split>.txt` (creating `dir`):
/// sorted, deduplicated ids, one per line with a trailing newline (an empty
/// list is an empty file). Each file is written to a temporary file in
/// `dir` and renamed over the old one.
pub fn write_lists(dir: &Path, lists: &BTreeMap<(Category, Split), Vec<String>>) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (&(category, split), ids) in lists {
        let mut ids: Vec<&str> = ids.iter().map(|s| s.trim()).collect();
        ids.sort_unstable();
        ids.dedup();
        if let Some(bad) =
            ids.iter().find(|id| id.is_empty() || id.chars().any(char::is_whitespace))
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("invalid model id '{bad}' for {category} {split}"),
            ));
        }
        let text: String = ids.iter().map(|id| format!("{id}\n")).collect();
        write_bytes_atomic(&list_path(dir, category, split), text.as_bytes())?;
    }
    Ok(())
}

/// Reads `dir/<category>_<split>.txt`: one id per line; blank lines and
/// `#` comments are skipped, surrounding whitespace trimmed. Errors name
/// the file.
pub fn read_list(dir: &Path, category: Category, split: Split) -> Result<Vec<String>, LayoutError> {
    let path = list_path(dir, category, split);
    let text = crate::input_file::read_text(&path).map_err(|e| match e.kind() {
        io::ErrorKind::NotFound => LayoutError::ListNotFound { path: path.clone() },
        _ => LayoutError::Io {
            path: path.clone(),
            message: crate::atomic_file::without_path(&path, e).to_string(),
        },
    })?;
    let mut ids = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let id = line.trim();
        if id.is_empty() || id.starts_with('#') {
            continue;
        }
        if id.chars().any(char::is_whitespace) {
            return Err(LayoutError::ListMalformed {
                path,
                line: i + 1,
                message: format!("'{id}' is not one model id"),
            });
        }
        ids.push(id.to_owned());
    }
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_names_round_trip() {
        for s in Split::ALL {
            assert_eq!(s.name().parse::<Split>().unwrap(), s);
        }
        assert!("test".parse::<Split>().is_err());
        assert_eq!(list_file_name(Category::Mug, Split::Train), "mug_train.txt");
    }

    #[test]
    fn hash_is_stable() {
        // Fixed values: changing the hash would silently reshuffle splits.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        let u = unit_hash(7, "model");
        assert!((0.0..1.0).contains(&u));
        assert_eq!(u, unit_hash(7, "model"));
    }
}
