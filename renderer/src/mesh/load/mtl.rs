//! Material libraries of OBJ files: warnings about missing files, and,
//! when the appearance is loaded, each material's diffuse colour (`Kd`)
//! and texture (`map_Kd`).
//!
//! tobj's own MTL parser is not used: it reports a missing library only as
//! an unnamed `OpenFileFailed` (and only when no other library loaded), and
//! it panics on a colour with fewer than three components (`Kd 1 1`).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// MTL statements that reference a texture file.
fn is_texture_statement(keyword: &str) -> bool {
    let k = keyword.to_ascii_lowercase();
    k.starts_with("map_") || matches!(k.as_str(), "bump" | "disp" | "decal" | "refl" | "norm")
}

/// Number of arguments of a texture option (`-s 1 1 1 file.png`), or None
/// for options taking up to three numbers.
fn option_arity(option: &str) -> Option<usize> {
    match option {
        "-o" | "-s" | "-t" => None,
        "-mm" => Some(2),
        _ => Some(1),
    }
}

/// The file name of a texture statement's arguments, options removed.
fn texture_file(args: &[&str]) -> Option<String> {
    let mut i = 0;
    while i < args.len() && args[i].starts_with('-') && args[i].len() > 1 {
        let opt = args[i];
        i += 1;
        match option_arity(opt) {
            Some(k) => i += k,
            None => {
                let mut k = 0;
                while k < 3 && i < args.len() && args[i].parse::<f64>().is_ok() {
                    i += 1;
                    k += 1;
                }
            }
        }
    }
    let name = args.get(i..)?.join(" ");
    (!name.is_empty()).then_some(name)
}

/// The most bytes a material library may have.
const MAX_MTL_BYTES: u64 = 64 << 20;

/// Resolves a file reference written in `dir`, accepting `\` separators;
/// a reference that leads out of `dir` is an error (the reason).
fn resolve(dir: &Path, name: &str) -> Result<PathBuf, String> {
    crate::input_file::confined(dir, &name.replace('\\', "/"))
}

/// Warnings (each naming `obj_path`) for material libraries named by
/// `mtllib` statements that are missing or unreadable, and for textures
/// they reference that are missing.
pub(super) fn material_warnings(obj_path: &Path, mtllibs: &[(usize, String)]) -> Vec<String> {
    let dir = obj_path.parent().unwrap_or(Path::new(""));
    let obj = obj_path.display();
    let mut warnings = Vec::new();
    let mut seen = BTreeSet::new();
    for (line, arg) in mtllibs {
        // One statement may name several libraries separated by spaces,
        // unless the whole argument is one file name with spaces.
        let whole = resolve(dir, arg);
        let libs: Vec<Result<PathBuf, String>> = match whole {
            Ok(p) if p.is_file() => vec![Ok(p)],
            _ => arg.split_whitespace().map(|a| resolve(dir, a)).collect(),
        };
        for lib in libs {
            let lib = match lib {
                Ok(lib) => lib,
                Err(why) => {
                    warnings.push(format!(
                        "{obj}: material library on line {line} not read: {why}; materials are ignored"
                    ));
                    continue;
                }
            };
            if !seen.insert(lib.clone()) {
                continue;
            }
            if !lib.is_file() {
                warnings.push(format!(
                    "{obj}: material library {} (mtllib on line {line}) not found; materials are ignored",
                    lib.display()
                ));
                continue;
            }
            match crate::input_file::read_regular(&lib, MAX_MTL_BYTES) {
                Ok(bytes) => texture_warnings(
                    obj_path,
                    &lib,
                    &String::from_utf8_lossy(&bytes),
                    &mut seen,
                    &mut warnings,
                ),
                Err(e) => warnings.push(format!("{obj}: cannot read material library {e}")),
            }
        }
    }
    warnings
}

/// Appends a warning for every missing texture referenced by one library.
fn texture_warnings(
    obj_path: &Path,
    lib: &Path,
    text: &str,
    seen: &mut BTreeSet<PathBuf>,
    out: &mut Vec<String>,
) {
    let dir = lib.parent().unwrap_or(Path::new(""));
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((keyword, args)) = words.split_first() else {
            continue;
        };
        if !is_texture_statement(keyword) {
            continue;
        }
        let Some(name) = texture_file(args) else {
            continue;
        };
        let Ok(tex) = resolve(dir, &name) else {
            out.push(format!(
                "{}: texture '{name}' ({keyword} on line {} of {}) lies outside the model's folder; ignored",
                obj_path.display(),
                i + 1,
                lib.display()
            ));
            continue;
        };
        if !tex.is_file() && seen.insert(tex.clone()) {
            out.push(format!(
                "{}: texture {} ({keyword} on line {} of {}) not found; textures are not needed for depth",
                obj_path.display(),
                tex.display(),
                i + 1,
                lib.display()
            ));
        }
    }
}

/// A material of a library as the colour image uses it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct MtlMaterial {
    pub name: String,
    /// `Kd`, when it has three numbers.
    pub diffuse: Option<[f32; 3]>,
    /// `map_Kd`'s file, resolved inside the library's folder.
    pub texture: Option<PathBuf>,
}

/// The materials of the library `name` (an `mtllib` argument, resolved in
/// the OBJ's folder); unreadable libraries give none (their warnings come
/// from [`material_warnings`]).
pub(super) fn read_materials(obj_path: &Path, name: &Path) -> Vec<MtlMaterial> {
    let dir = obj_path.parent().unwrap_or(Path::new(""));
    let Ok(lib) = resolve(dir, &name.to_string_lossy()) else {
        return Vec::new();
    };
    let Ok(bytes) = crate::input_file::read_regular(&lib, MAX_MTL_BYTES) else {
        return Vec::new();
    };
    let lib_dir = lib.parent().unwrap_or(Path::new(""));
    let mut out: Vec<MtlMaterial> = Vec::new();
    for line in String::from_utf8_lossy(&bytes).lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((keyword, args)) = words.split_first() else {
            continue;
        };
        match (keyword.to_ascii_lowercase().as_str(), out.last_mut()) {
            ("newmtl", _) => {
                out.push(MtlMaterial { name: args.join(" "), diffuse: None, texture: None })
            }
            ("kd", Some(m)) => {
                let c: Vec<f32> = args.iter().filter_map(|a| a.parse().ok()).collect();
                if c.len() >= 3 && c[..3].iter().all(|x| x.is_finite()) {
                    m.diffuse = Some([c[0], c[1], c[2]]);
                }
            }
            ("map_kd", Some(m)) => {
                m.texture = texture_file(args).and_then(|f| resolve(lib_dir, &f).ok());
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_options_are_skipped() {
        assert_eq!(texture_file(&["tex.png"]).as_deref(), Some("tex.png"));
        assert_eq!(
            texture_file(&["-s", "1", "2", "3", "-bm", "0.5", "my", "tex.png"]).as_deref(),
            Some("my tex.png")
        );
        assert_eq!(texture_file(&["-o", "0.5", "a.jpg"]).as_deref(), Some("a.jpg"));
        assert_eq!(texture_file(&["-clamp", "on"]), None);
        assert!(
            is_texture_statement("map_Kd")
                && is_texture_statement("bump")
                && !is_texture_statement("Kd")
        );
    }
}
