//! Where the meshes of a dataset come from (`--source`) and which models
//! of a split are used.
//!
//! - `procedural`: a pool of `procedural.pool_size` generated meshes per
//!   category. Mesh i of the pool has generator seed 2i in the train split
//!   and 2i + 1 in the val split, so the two splits never share an
//!   instance, whatever `--seed` is.
//! - `shapenet:ROOT` (ShapeNetCore v2, else v1 layout), `nocs:ROOT` (NOCS
//!   `obj_models/<split>/`) and `dir:ROOT:CATEGORY` (a folder of meshes of
//!   one category): the models of the split's model-id list
//!   (`<lists>/<category>_<split>.txt`, e.g. `shapenet_lists/mug_train.txt`)
//!   when that file exists, else every model found.
//!
//! Templates come from the train split of the same source (its first
//! model of the category, by model id), so a train and a val build of one
//! source share their templates.

use super::DatasetError;
use crate::mesh::layout::LayoutError;
use crate::mesh::layout::{discover, Layout, ModelEntry};
use crate::mesh::lists::{list_path, read_list, Split};
use crate::mesh::load::{load_normalized, LoadOptions};
use crate::mesh::simplify::Simplify;
use crate::mesh::{TriMesh, UpAxis};
use crate::{procedural, Category};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The `--source` of a build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceSpec {
    Procedural,
    ShapeNet(PathBuf),
    Nocs(PathBuf),
    Dir { root: PathBuf, category: Category },
}

impl FromStr for SourceSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<SourceSpec, String> {
        let bad = || {
            format!("bad source '{s}': expected procedural, shapenet:ROOT, nocs:ROOT or dir:ROOT:CATEGORY")
        };
        if s == "procedural" {
            return Ok(SourceSpec::Procedural);
        }
        let (kind, rest) = s.split_once(':').ok_or_else(bad)?;
        if rest.is_empty() {
            return Err(bad());
        }
        match kind {
            "shapenet" => Ok(SourceSpec::ShapeNet(rest.into())),
            "nocs" => Ok(SourceSpec::Nocs(rest.into())),
            "dir" => {
                let (root, cat) = rest.rsplit_once(':').ok_or_else(bad)?;
                if root.is_empty() {
                    return Err(bad());
                }
                Ok(SourceSpec::Dir { root: root.into(), category: cat.parse()? })
            }
            _ => Err(bad()),
        }
    }
}

impl fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceSpec::Procedural => f.write_str("procedural"),
            SourceSpec::ShapeNet(r) => write!(f, "shapenet:{}", r.display()),
            SourceSpec::Nocs(r) => write!(f, "nocs:{}", r.display()),
            SourceSpec::Dir { root, category } => write!(f, "dir:{}:{category}", root.display()),
        }
    }
}

/// How to get a model's mesh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Locator {
    Procedural { seed: u64 },
    File(PathBuf),
}

/// One model a dataset may use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelRef {
    pub category: Category,
    pub model_id: String,
    /// What the sidecar records: `procedural:CATEGORY:SEED` or the mesh
    /// path relative to the source root.
    pub mesh: String,
    pub locator: Locator,
}

impl ModelRef {
    /// Whether the mesh is known to be closed and outward-wound (the
    /// procedural ones), so the renderer may cull its back faces.
    pub fn is_closed(&self) -> bool {
        matches!(self.locator, Locator::Procedural { .. })
    }

    /// Loads the mesh, normalized into the NOCS canonical frame, every face kept; with
    /// `appearance`, also the file's textures and material colours (for colour images).
    pub fn load(&self, up_axis: UpAxis, appearance: bool) -> Result<TriMesh, DatasetError> {
        self.load_simplified(up_axis, appearance, None)
    }

    /// Loads the mesh as [`ModelRef::load`] does, then simplifies a file mesh as
    /// `simplify` says (procedural meshes are always kept whole); the normalization
    /// is the original mesh's either way.
    pub fn load_simplified(
        &self,
        up_axis: UpAxis,
        appearance: bool,
        simplify: Option<Simplify>,
    ) -> Result<TriMesh, DatasetError> {
        match &self.locator {
            Locator::Procedural { seed } => Ok(procedural::generate(self.category, *seed).mesh),
            Locator::File(path) => {
                let opts = LoadOptions { up_axis, appearance, simplify, ..Default::default() };
                Ok(load_normalized(path, &opts)?.mesh)
            }
        }
    }
}

/// The models of one split, by category.
#[derive(Debug, Clone)]
pub struct Catalogue {
    /// Models per category (sorted by model id), only categories with models.
    pub by_category: BTreeMap<Category, Vec<ModelRef>>,
    /// Where each category's list came from: "list FILE" or "all models".
    pub selection: BTreeMap<Category, String>,
}

impl Catalogue {
    /// The models of `split` from `source`, for the categories in `wanted`.
    /// `procedural_pool` is the pool size per category; `lists` the folder
    /// of model-id lists.
    pub fn new(
        source: &SourceSpec,
        split: Split,
        wanted: &[Category],
        procedural_pool: u64,
        lists: &Path,
    ) -> Result<Catalogue, DatasetError> {
        let mut by_category = BTreeMap::new();
        let mut selection = BTreeMap::new();
        if *source == SourceSpec::Procedural {
            let offset = u64::from(split == Split::Val);
            for &c in wanted {
                let models =
                    (0..procedural_pool).map(|i| procedural_model(c, 2 * i + offset)).collect();
                by_category.insert(c, models);
                selection
                    .insert(c, format!("procedural pool seeds 2i+{offset}, i < {procedural_pool}"));
            }
            return Ok(Catalogue { by_category, selection });
        }
        let (root, entries) = discover_source(source, split)?;
        for &c in wanted {
            let found: Vec<&ModelEntry> = entries.iter().filter(|e| e.category == c).collect();
            if found.is_empty() {
                continue;
            }
            let (models, how) = match read_list(lists, c, split) {
                Ok(ids) => {
                    let list = list_path(lists, c, split);
                    let mut models = Vec::with_capacity(ids.len());
                    for id in ids {
                        let e = found.iter().find(|e| e.model_id == id).ok_or_else(|| {
                            DatasetError::invalid(
                                &list,
                                format!("model '{id}' is not under {} ({source})", root.display()),
                            )
                        })?;
                        models.push(file_model(&root, e));
                    }
                    (models, format!("list {}", list.display()))
                }
                Err(LayoutError::ListNotFound { .. }) => {
                    (found.iter().map(|e| file_model(&root, e)).collect(), "all models".to_string())
                }
                Err(e) => return Err(e.into()),
            };
            if !models.is_empty() {
                let mut models: Vec<ModelRef> = models;
                models.sort_by(|a, b| a.model_id.cmp(&b.model_id));
                models.dedup_by(|a, b| a.model_id == b.model_id);
                by_category.insert(c, models);
                selection.insert(c, how);
            }
        }
        if by_category.is_empty() {
            let names: Vec<&str> = wanted.iter().map(|c| c.name()).collect();
            return Err(DatasetError::Options(format!(
                "{source}: no models of the wanted categories ({}) for split {split}",
                names.join(", ")
            )));
        }
        Ok(Catalogue { by_category, selection })
    }

    /// Categories that have models, in index order.
    pub fn categories(&self) -> Vec<Category> {
        self.by_category.keys().copied().collect()
    }
}

/// The model a category's template is made from: the first train model.
pub fn template_model(
    source: &SourceSpec,
    category: Category,
    procedural_pool: u64,
    lists: &Path,
) -> Result<ModelRef, DatasetError> {
    let train = Catalogue::new(source, Split::Train, &[category], procedural_pool, lists)?;
    train.by_category.get(&category).and_then(|m| m.first().cloned()).ok_or_else(|| {
        DatasetError::Options(format!("{source}: no {category} model for a template"))
    })
}

fn procedural_model(category: Category, seed: u64) -> ModelRef {
    ModelRef {
        category,
        model_id: procedural::mesh_name(category, seed),
        mesh: format!("procedural:{}:{seed}", category.name()),
        locator: Locator::Procedural { seed },
    }
}

fn file_model(root: &Path, e: &ModelEntry) -> ModelRef {
    let rel = e.path.strip_prefix(root).unwrap_or(&e.path);
    let mesh =
        rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
    ModelRef {
        category: e.category,
        model_id: e.model_id.clone(),
        mesh,
        locator: Locator::File(e.path.clone()),
    }
}

/// Discovers the models of a file-based source.
fn discover_source(
    source: &SourceSpec,
    split: Split,
) -> Result<(PathBuf, Vec<ModelEntry>), DatasetError> {
    match source {
        SourceSpec::Procedural => {
            Err(DatasetError::Options("procedural sources have no mesh files".into()))
        }
        SourceSpec::ShapeNet(root) => match discover(root, &Layout::ShapeNetV2) {
            Ok(e) => Ok((root.clone(), e)),
            Err(LayoutError::NoModels { .. }) => {
                Ok((root.clone(), discover(root, &Layout::ShapeNetV1)?))
            }
            Err(e) => Err(e.into()),
        },
        SourceSpec::Nocs(root) => {
            Ok((root.clone(), discover(root, &Layout::Nocs { split: split.name().to_string() })?))
        }
        SourceSpec::Dir { root, category } => {
            Ok((root.clone(), discover(root, &Layout::Dir { category: *category })?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_specs_parse_and_print_as_given() {
        for s in [
            "procedural",
            "shapenet:/data/ShapeNetCore.v2",
            "nocs:data/nocs",
            "dir:/a:b/meshes:mug",
        ] {
            assert_eq!(s.parse::<SourceSpec>().unwrap().to_string(), s);
        }
        assert_eq!(
            "dir:/a:b/meshes:mug".parse::<SourceSpec>().unwrap(),
            SourceSpec::Dir { root: "/a:b/meshes".into(), category: Category::Mug }
        );
        for bad in ["", "shapenet", "shapenet:", "blender:x", "dir:/x", "dir:/x:chair"] {
            assert!(bad.parse::<SourceSpec>().is_err(), "{bad}");
        }
    }

    #[test]
    fn procedural_train_and_val_pools_are_disjoint() {
        let cats = [Category::Mug, Category::Can];
        let none = Path::new("/nonexistent");
        let train = Catalogue::new(&SourceSpec::Procedural, Split::Train, &cats, 5, none).unwrap();
        let val = Catalogue::new(&SourceSpec::Procedural, Split::Val, &cats, 5, none).unwrap();
        for c in cats {
            let t: Vec<&str> = train.by_category[&c].iter().map(|m| m.model_id.as_str()).collect();
            let v: Vec<&str> = val.by_category[&c].iter().map(|m| m.model_id.as_str()).collect();
            assert_eq!((t.len(), v.len()), (5, 5));
            assert!(t.iter().all(|id| !v.contains(id)), "{t:?} vs {v:?}");
        }
        assert_eq!(train.by_category[&Category::Mug][2].mesh, "procedural:mug:4");
        assert_eq!(val.by_category[&Category::Mug][2].mesh, "procedural:mug:5");
        let t = template_model(&SourceSpec::Procedural, Category::Mug, 5, none).unwrap();
        assert_eq!(t.locator, Locator::Procedural { seed: 0 });
    }

    #[test]
    fn file_sources_use_lists_when_present() {
        let root = tempfile::tempdir().unwrap();
        for id in ["a", "b", "c"] {
            let d = root.path().join("03797390").join(id).join("models");
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("model_normalized.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
                .unwrap();
        }
        let src = SourceSpec::ShapeNet(root.path().to_path_buf());
        let lists = tempfile::tempdir().unwrap();
        let all =
            Catalogue::new(&src, Split::Val, &[Category::Mug, Category::Can], 1, lists.path())
                .unwrap();
        assert_eq!(all.categories(), vec![Category::Mug]);
        assert_eq!(all.by_category[&Category::Mug].len(), 3);
        assert_eq!(
            all.by_category[&Category::Mug][0].mesh,
            "03797390/a/models/model_normalized.obj"
        );
        std::fs::write(lists.path().join("mug_val.txt"), "c\nb\n").unwrap();
        let listed = Catalogue::new(&src, Split::Val, &[Category::Mug], 1, lists.path()).unwrap();
        let ids: Vec<&str> =
            listed.by_category[&Category::Mug].iter().map(|m| m.model_id.as_str()).collect();
        assert_eq!(ids, ["b", "c"]);
        std::fs::write(lists.path().join("mug_val.txt"), "zz\n").unwrap();
        let e = Catalogue::new(&src, Split::Val, &[Category::Mug], 1, lists.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("mug_val.txt") && e.contains("'zz'"), "{e}");
        let e = Catalogue::new(&src, Split::Val, &[Category::Can], 1, lists.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no models"), "{e}");
    }
}
