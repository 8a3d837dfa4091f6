//! A cheap pre-scan of OBJ text, run before tobj parses it.
//!
//! It counts vertices and triangles (so an oversized file fails before any
//! mesh is built) and checks every face index: tobj turns a relative index
//! that reaches before the first element into a huge unsigned value and,
//! for texture/normal indices, overflows on it (a panic in debug builds).

use super::malformed;
use crate::mesh::MeshError;
use std::path::Path;

/// What the pre-scan learned about an OBJ text.
#[derive(Debug, Default)]
pub(super) struct ObjScan {
    /// `v` statements.
    pub vertices: usize,
    /// `f` statements.
    pub faces: usize,
    /// Triangles tobj will make from faces with at least three vertices.
    pub triangles: usize,
    /// Faces with one or two vertices (tobj ignores them; zero area).
    pub degenerate_faces: usize,
    /// `mtllib` arguments with their 1-based line numbers.
    pub mtllibs: Vec<(usize, String)>,
    /// Lines tobj must not see: `l` polylines (tobj would triangulate
    /// those with three or more points) and `usemtl` without a name (a
    /// tobj error, though materials do not matter here).
    pub lines_to_hide: Vec<usize>,
    /// First line whose keyword is not an OBJ statement (line, keyword).
    pub first_unknown: Option<(usize, String)>,
}

/// Statement keywords of the OBJ format (geometry, grouping, free-form and
/// display attributes). Anything else suggests the file is not OBJ text.
const KNOWN_KEYWORDS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "fo",
    "l",
    "p",
    "o",
    "g",
    "s",
    "mg",
    "mtllib",
    "usemtl",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "maplib",
    "usemap",
    "call",
    "csh",
];

/// Element kinds addressed by the three indices of a face vertex.
const NAMES: [&str; 3] = ["vertex", "texture coordinate", "normal"];
const PLURALS: [&str; 3] = ["vertices", "texture coordinates", "normals"];

/// Positive index bookkeeping for one kind of element (v, vt or vn).
#[derive(Default)]
struct Kind {
    defined: usize,
    /// Largest positive index seen and its line.
    max: Option<(usize, usize)>,
}

/// Scans `text`; errors name `path` and the offending line.
pub(super) fn scan(path: &Path, text: &str) -> Result<ObjScan, MeshError> {
    let err = |line: usize, msg: String| malformed(path, "OBJ", format!("line {line}: {msg}"));
    let mut s = ObjScan::default();
    let mut kinds: [Kind; 3] = Default::default();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        match keyword {
            "v" => kinds[0].defined += 1,
            "vt" => kinds[1].defined += 1,
            "vn" => kinds[2].defined += 1,
            "l" => s.lines_to_hide.push(n),
            "usemtl" if line.split_once(' ').map_or("", |(_, r)| r.trim()).is_empty() => {
                s.lines_to_hide.push(n)
            }
            "mtllib" => {
                let arg = line.trim_start()["mtllib".len()..].trim();
                if !arg.is_empty() {
                    s.mtllibs.push((n, arg.to_owned()));
                }
            }
            "f" => {
                s.faces += 1;
                let mut count = 0usize;
                for token in words {
                    count += 1;
                    check_token(token, n, &mut kinds).map_err(|m| err(n, m))?;
                }
                match count {
                    0 => return Err(err(n, "face without vertices".into())),
                    1 | 2 => s.degenerate_faces += 1,
                    k => s.triangles = s.triangles.saturating_add(k - 2),
                }
            }
            k if k.starts_with('#') => {}
            k => {
                if s.first_unknown.is_none() && !KNOWN_KEYWORDS.contains(&k) {
                    s.first_unknown = Some((n, k.chars().take(40).collect()));
                }
            }
        }
    }
    s.vertices = kinds[0].defined;
    for (k, kind) in kinds.iter().enumerate() {
        // tobj ignores texture/normal indices when the file has none of them.
        let checked = k == 0 || kind.defined > 0;
        if let (true, Some((value, line))) = (checked, kind.max) {
            if value > kind.defined {
                let (name, plural) = (NAMES[k], PLURALS[k]);
                return Err(err(
                    line,
                    format!(
                        "face {name} index {value} is out of range (the file has {} {plural})",
                        kind.defined
                    ),
                ));
            }
        }
    }
    Ok(s)
}

/// Checks one face token `v`, `v/vt`, `v//vn` or `v/vt/vn` the way tobj
/// will resolve it.
fn check_token(token: &str, line: usize, kinds: &mut [Kind; 3]) -> Result<(), String> {
    let names = NAMES;
    for (k, part) in token.split('/').enumerate() {
        if k >= 3 {
            return Err(format!("face vertex '{token}' has more than three '/'-separated indices"));
        }
        if part.is_empty() {
            if k == 0 {
                return Err(format!("face vertex '{token}' has no vertex index"));
            }
            continue;
        }
        let x: isize =
            part.parse().map_err(|_| format!("cannot parse face index '{part}' in '{token}'"))?;
        let kind = &mut kinds[k];
        if x == 0 {
            if k == 0 {
                return Err(format!(
                    "face {} index 0 is invalid (OBJ indices start at 1)",
                    names[k]
                ));
            }
            // tobj reads a 0 texture/normal index as "none".
        } else if x < 0 {
            if x.unsigned_abs() > kind.defined {
                return Err(format!(
                    "relative face {} index {x} is out of range (only {} {} defined above)",
                    names[k], kind.defined, PLURALS[k]
                ));
            }
        } else {
            let x = x as usize;
            if kind.max.is_none_or(|(m, _)| x > m) {
                kind.max = Some((x, line));
            }
        }
    }
    Ok(())
}
