//! The glTF container and its document: GLB chunks, the gltf crate's
//! validation, buffers (GLB BIN chunk, data URIs, files beside the model)
//! and local URIs.

use super::gltf::FORMAT;
use super::malformed;
use crate::mesh::MeshError;
use ::gltf::json;
use ::gltf::Document;
use std::path::{Path, PathBuf};

/// Required extensions that change geometry and cannot be decoded here.
const GEOMETRY_EXTENSIONS: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    "EXT_mesh_gpu_instancing",
];

/// The JSON text and the BIN chunk of a GLB, or the JSON of a `.gltf`.
pub(super) fn split_container(
    path: &Path,
    bytes: &[u8],
) -> Result<(Vec<u8>, Option<Vec<u8>>), MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes.to_vec(), None));
    }
    let word = |i: usize| {
        bytes.get(i..i + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(bad(format!(
            "truncated GLB: {} bytes, shorter than the 12-byte header",
            bytes.len()
        )));
    };
    if version != 2 {
        return Err(bad(format!("unsupported GLB version {version} (expected 2)")));
    }
    if length < 20 {
        return Err(bad(format!(
            "GLB header declares {length} bytes, less than a header and one chunk"
        )));
    }
    if length > bytes.len() {
        return Err(bad(format!(
            "truncated GLB: the header declares {length} bytes but the file has {}",
            bytes.len()
        )));
    }
    let glb =
        ::gltf::Glb::from_slice(&bytes[..length]).map_err(|e| bad(format!("invalid GLB: {e}")))?;
    Ok((glb.json.into_owned(), glb.bin.map(|b| b.into_owned())))
}

/// Runs the gltf crate's validation. Required extensions the crate does
/// not know are accepted with a warning unless they change geometry.
pub(super) fn validate(
    path: &Path,
    root: &json::Root,
    warnings: &mut Vec<String>,
) -> Result<(), MeshError> {
    use json::validation::{Checked, Error, Validate};
    // gltf-json's own validation indexes `accessors` with the POSITION
    // attribute unchecked (a panic), so check that reference first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(a) = prim.attributes.get(&Checked::Valid(json::mesh::Semantic::Positions)) {
                if a.value() >= root.accessors.len() {
                    return Err(malformed(path, FORMAT, format!(
                        "invalid document: meshes[{m}].primitives[{p}] POSITION refers to accessor {} but there are {}",
                        a.value(),
                        root.accessors.len()
                    )));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, json::Path::new, &mut |p: &dyn Fn() -> json::Path, e: Error| {
        errors.push((p(), e))
    });
    for ext in &root.extensions_required {
        if json::extensions::ENABLED_EXTENSIONS.contains(&ext.as_str()) {
            continue;
        }
        if GEOMETRY_EXTENSIONS.contains(&ext.as_str()) {
            return Err(malformed(path, FORMAT, format!("requires extension {ext}, which cannot be decoded (re-export the file without it)")));
        }
        if ext != "KHR_mesh_quantization" {
            warnings.push(format!(
                "{}: ignoring required extension {ext} (it does not change geometry)",
                path.display()
            ));
        }
    }
    // Unknown required extensions were handled above; POSITION min/max are
    // mandatory in the spec but often missing, and not needed here.
    errors.retain(|(p, e)| {
        let p = p.as_str();
        let position_bounds =
            p.contains("POSITION") && (p.ends_with(".min") || p.ends_with(".max"));
        !(position_bounds || (*e == Error::Unsupported && p.starts_with("extensionsRequired")))
    });
    if errors.is_empty() {
        return Ok(());
    }
    let shown: Vec<String> = errors.iter().take(5).map(|(p, e)| format!("{p}: {e}")).collect();
    let more =
        if errors.len() > 5 { format!(" (and {} more)", errors.len() - 5) } else { String::new() };
    Err(malformed(path, FORMAT, format!("invalid document: {}{more}", shown.join("; "))))
}

/// Resolves a non-data URI relative to the file's folder. Err for a URI
/// that cannot be a local file.
pub(super) fn local_uri(path: &Path, uri: &str) -> Result<PathBuf, String> {
    let rest = if uri.starts_with("file://") {
        return Err(format!(
            "'{uri}' is an absolute file URI; external files are read only from the model's folder"
        ));
    } else if let Some(r) = uri.strip_prefix("file:") {
        r
    } else if uri.contains(':') {
        return Err(format!("unsupported URI scheme in '{uri}'"));
    } else {
        uri
    };
    let decoded =
        percent_decode(rest).ok_or_else(|| format!("invalid percent-encoding in '{uri}'"))?;
    crate::input_file::confined(path.parent().unwrap_or(Path::new("")), &decoded)
}

/// Decodes `%XX` escapes; None if one is malformed or the result is not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Reads every buffer: the GLB BIN chunk, data URIs or external files.
pub(super) fn load_buffers(
    path: &Path,
    doc: &Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            ::gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                bad(format!("buffer {i} has no uri and there is no (unused) GLB BIN chunk"))
            })?,
            ::gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                ::gltf::buffer::Data::from_source(::gltf::buffer::Source::Uri(uri), None)
                    .map_err(|e| bad(format!("buffer {i}: invalid data URI: {e}")))?
                    .0
            }
            ::gltf::buffer::Source::Uri(uri) => {
                let file = local_uri(path, uri).map_err(|m| bad(format!("buffer {i}: {m}")))?;
                // Never more than the declared length: a device or a huge
                // file beside the model costs nothing.
                crate::input_file::read_regular_prefix(&file, buffer.length() as u64).map_err(
                    |e| MeshError::Io {
                        path: path.to_path_buf(),
                        message: if e.kind() == std::io::ErrorKind::NotFound {
                            format!("buffer {i} file {} (uri '{uri}') not found", file.display())
                        } else {
                            format!("buffer {i} (uri '{uri}'): {e}")
                        },
                    },
                )?
            }
        };
        if data.len() < buffer.length() {
            return Err(bad(format!(
                "buffer {i} holds {} bytes but declares byteLength {}",
                data.len(),
                buffer.length()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

/// Warns about external images that do not exist (never an error).
pub(super) fn image_warnings(path: &Path, doc: &Document, warnings: &mut Vec<String>) {
    for image in doc.images() {
        if let ::gltf::image::Source::Uri { uri, .. } = image.source() {
            if uri.starts_with("data:") {
                continue;
            }
            match local_uri(path, uri) {
                Ok(file) if !file.is_file() => warnings.push(format!(
                    "{}: image {} {} not found; textures are not needed for depth",
                    path.display(),
                    image.index(),
                    file.display()
                )),
                Ok(_) => {}
                Err(m) => {
                    warnings.push(format!("{}: image {}: {m}", path.display(), image.index()))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_is_safe() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("%FF"), None);
        assert_eq!(percent_decode("%2"), None);
        assert_eq!(percent_decode("%zz"), None);
    }
}
