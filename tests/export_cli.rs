//! `sarnet dataset export`: the NOCS CAMERA and SAR-Net reference layouts,
//! read back here with a reader written from the documented contract (the
//! CAMERA files' encodings, the reference loader's file formats), never
//! with those projects' code.

mod common;

use common::{procedural_build, run_ok, sarnet};
use nalgebra::{Matrix3, Vector3};
use sarnet_renderer::dataset::DatasetReader;
use sarnet_renderer::image_io::read_png;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file below `dir`, relative to it, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = common::files(dir).into_iter().map(|(rel, _)| rel).collect();
    v.sort();
    v
}

const CAMERA_K: (f64, f64, f64, f64) = (577.5, 577.5, 319.5, 239.5);

fn build(tmp: &Path, name: &str, split: &str, images: &str, seed: &str, extra: &[&str]) -> PathBuf {
    let dir = tmp.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    run_ok(sarnet(&dir).args(procedural_build(
        split,
        images,
        seed,
        &[&["--quiet"], extra].concat(),
    )));
    dir.join("ds")
}

/// The Python that writes the val pickles: the repository's .venv (scripts/setup.sh makes
/// it, with numpy), else whatever `SARNET_PYTHON` or `python3` the export finds.
fn with_python(mut c: std::process::Command) -> std::process::Command {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if std::env::var_os("SARNET_PYTHON").is_none() && venv.is_file() {
        c.env("SARNET_PYTHON", venv);
    }
    c
}

fn export(tmp: &Path, data: &Path, format: &str, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = run_ok(
        with_python(sarnet(tmp))
            .args(["dataset", "export", "--quiet", "--format", format, "--data"])
            .arg(data)
            .arg("--out")
            .arg(out)
            .args(extra),
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn png(path: &Path) -> (u32, Vec<u16>, u32) {
    let p = read_png(path, None).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (p.width, p.samples, p.channels)
}

/// Umeyama: the similarity (s, R, t) with dst ≈ s R src + t.
fn umeyama(src: &[Vector3<f64>], dst: &[Vector3<f64>]) -> (f64, Matrix3<f64>, Vector3<f64>) {
    let n = src.len() as f64;
    let ms = src.iter().sum::<Vector3<f64>>() / n;
    let md = dst.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    let mut var = 0.0;
    for (a, b) in src.iter().zip(dst) {
        cov += (b - md) * (a - ms).transpose();
        var += (a - ms).norm_squared();
    }
    let svd = (cov / n).svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut d = Matrix3::identity();
    if (u.determinant() * v_t.determinant()) < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    let s = (svd.singular_values.component_mul(&d.diagonal())).sum() / (var / n);
    (s, r, md - s * r * ms)
}

fn p95(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * 0.95).ceil() as usize).saturating_sub(1).min(v.len() - 1)]
}

#[test]
fn nocs_export_is_the_camera_layout_and_its_files_give_back_the_stored_poses() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let train = build(t, "train", "train", "23", "5", &["--keep-images"]);
    let val = build(t, "val", "val", "12", "6", &["--keep-images"]);
    let root = t.join("ROOT");
    let s = export(t, &train, "nocs", &root, &[]);
    assert_eq!(s["split"], "train");
    let exported = s["items_total"].as_u64().unwrap();
    assert_eq!(exported + s["images_left_out"].as_u64().unwrap(), 23);
    export(t, &val, "nocs", &root, &[]);

    // Layout: 10 consecutive images a folder, numbered from 0 without gaps.
    let names: Vec<String> = files(&root.join("CAMERA/train"))
        .into_iter()
        .filter_map(|f| f.strip_suffix("_meta.txt").map(str::to_string))
        .collect();
    assert_eq!(names.len() as u64, exported);
    for (n, name) in names.iter().enumerate() {
        assert_eq!(name, &format!("{:05}/{:04}", n / 10, n % 10));
        for suffix in ["_color.png", "_depth.png", "_mask.png", "_coord.png"] {
            assert!(
                root.join("CAMERA/train").join(format!("{name}{suffix}")).is_file(),
                "{name}{suffix}"
            );
        }
        let composed = root.join("camera_full_depths/train").join(format!("{name}_composed.png"));
        assert!(composed.is_file());
    }
    for d in ["camera/train", "Real/train", "Real/test", "real", "obj_models/real_train"] {
        assert!(root.join(d).is_dir(), "{d}");
    }
    for synset in ["02876657", "02880940", "02942699", "02946921", "03642806", "03797390"] {
        assert!(root.join("obj_models/train").join(synset).is_dir());
    }
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("sarnet_export.json")).unwrap()).unwrap();
    let images = index["images"].as_array().unwrap();
    let train_images: Vec<&serde_json::Value> =
        images.iter().filter(|r| r["split"] == "train").collect();
    assert_eq!(train_images.len() as u64, exported);
    assert!(images.iter().any(|r| r["split"] == "val"));
    assert!(index["builds"]["val"]["build_id"].is_string());

    // The stored poses, by (image, instance).
    let reader = DatasetReader::open(&train).unwrap();
    let mut stored = BTreeMap::new();
    for i in 0..reader.len() {
        let s = reader.sample(i).unwrap();
        stored.insert((u64::from(s.image_index), s.instance_id), s);
    }
    // Fit each instance's coord map to its depth as SPD does: rotation, translation, scale.
    let (fx, fy, cx, cy) = CAMERA_K;
    let (mut rot, mut trans, mut scale) = (Vec::new(), Vec::new(), Vec::new());
    for rec in &train_images {
        let name = rec["name"].as_str().unwrap();
        let g = rec["image_index"].as_u64().unwrap();
        let stem = root.join("CAMERA").join(name);
        let at = |s: &str| PathBuf::from(format!("{}{s}", stem.display()));
        let (w, depth, ch) = png(&at("_depth.png"));
        assert_eq!(ch, 3);
        let (_, mask, _) = png(&at("_mask.png"));
        let (_, coord, _) = png(&at("_coord.png"));
        let (_, full, _) =
            png(&root.join("camera_full_depths").join(format!("{name}_composed.png")));
        let mm: Vec<u16> = depth.chunks(3).map(|p| 256 * p[1] + p[0]).collect();
        for (i, &m) in mask.iter().enumerate() {
            if m == 255 {
                assert_eq!(mm[i], 0, "{name}: depth off the objects");
            } else {
                assert_eq!(mm[i], full[i], "{name}: object depth differs from the composed depth");
            }
        }
        assert!(full.iter().zip(&mask).any(|(&d, &m)| m == 255 && d > 0), "composed has the table");
        let meta = std::fs::read_to_string(at("_meta.txt")).unwrap();
        for line in meta.lines() {
            let id: u8 = line.split(' ').next().unwrap().parse().unwrap();
            let (mut src, mut dst) = (Vec::new(), Vec::new());
            for (i, &m) in mask.iter().enumerate() {
                if m != u16::from(id) || mm[i] == 0 {
                    continue;
                }
                let z = f64::from(mm[i]) / 1000.0;
                let (u, v) = ((i % w as usize) as f64, (i / w as usize) as f64);
                dst.push(Vector3::new((u - cx) * z / fx, (v - cy) * z / fy, z));
                let c = |k: usize| f64::from(coord[3 * i + k]) / 255.0;
                src.push(Vector3::new(c(0) - 0.5, c(1) - 0.5, (1.0 - c(2)) - 0.5));
            }
            let Some(s) = stored.get(&(g, id)) else { continue };
            if src.len() < 64 {
                continue;
            }
            let (fs, fr, ft) = umeyama(&src, &dst);
            let pose = Matrix3::from_fn(|r, c| f64::from(s.pose_cv[r][c]));
            let t = Vector3::from_fn(|r, _| f64::from(s.pose_cv[r][3]));
            let cos = ((fr.transpose() * pose).trace() - 1.0) / 2.0;
            rot.push(cos.clamp(-1.0, 1.0).acos().to_degrees());
            trans.push(1000.0 * (ft - t).norm());
            scale.push(100.0 * (fs / f64::from(s.nocs_scale) - 1.0).abs());
        }
    }
    assert!(rot.len() > 20, "{} instances fitted", rot.len());
    let (r, tr, sc) = (p95(rot), p95(trans), p95(scale));
    eprintln!("fitted vs stored, p95: rotation {r:.3}°, translation {tr:.3} mm, scale {sc:.3} %");
    assert!(r < 0.5 && tr < 1.0 && sc < 0.5, "rotation {r}°, translation {tr} mm, scale {sc} %");

    // obj_models: the mesh mirrored in z; bbox.txt max row then min row.
    let bboxes: Vec<String> = files(&root.join("obj_models/train"))
        .into_iter()
        .filter(|f| f.ends_with("bbox.txt"))
        .collect();
    assert!(!bboxes.is_empty());
    for b in &bboxes {
        let text = std::fs::read_to_string(root.join("obj_models/train").join(b)).unwrap();
        let rows: Vec<Vec<f64>> =
            text.lines().map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect()).collect();
        let size: Vec<f64> = (0..3).map(|a| rows[0][a] - rows[1][a]).collect();
        let diag = size.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((diag - 1.0).abs() < 1e-3, "{b}: NOCS models have diagonal 1, got {diag}");
    }

    // Val: one ground-truth pickle per exported image.
    let pkls = files(&root.join("results/nocs_results/val"));
    assert_eq!(pkls.len(), index["builds"]["val"]["exported_images"].as_u64().unwrap() as usize);
    assert!(pkls.iter().all(|p| p.starts_with("results_val_") && p.ends_with(".pkl")));

    // Resume: a second run writes nothing; a lost image is written again, byte for byte.
    let again = export(t, &train, "nocs", &root, &[]);
    assert_eq!(again["items_written"], 0);
    let depth0 = root.join("CAMERA/train/00000/0000_depth.png");
    let before = std::fs::read(&depth0).unwrap();
    std::fs::remove_file(root.join("CAMERA/train/00000/0000_meta.txt")).unwrap();
    std::fs::remove_file(&depth0).unwrap();
    assert_eq!(export(t, &train, "nocs", &root, &[])["items_written"], 1);
    assert_eq!(std::fs::read(&depth0).unwrap(), before);

    // Two shares give what one run gives.
    let sharded = t.join("SHARDED");
    for share in ["0/2", "1/2"] {
        export(t, &train, "nocs", &sharded, &["--shard", share]);
    }
    let tree = |r: &Path| -> Vec<(String, Vec<u8>)> {
        files(&r.join("CAMERA/train"))
            .into_iter()
            .map(|f| (f.clone(), std::fs::read(r.join("CAMERA/train").join(&f)).unwrap()))
            .collect()
    };
    assert_eq!(tree(&root), tree(&sharded));

    // The same build without kept images: the export renders them again, to the bytes
    // the kept build holds, and removes its render when done.
    let plain = build(t, "plain", "train", "23", "5", &[]);
    let again = t.join("R2");
    let s = export(t, &plain, "nocs", &again, &[]);
    assert_eq!(s["rendered"], true);
    assert!(s["stage_seconds"]["render"].as_f64().is_some());
    assert!(!again.join(".sarnet_render/train-shard-0-of-1").exists());
    assert_eq!(tree(&root), tree(&again));
    for dir in ["camera_full_depths/train", "obj_models/train"] {
        let (a, b) = (common::tree(&root.join(dir)), common::tree(&again.join(dir)));
        assert!(!a.is_empty() && a == b, "{dir} differs");
    }
}

fn obj_points(path: &str) -> Vec<[f32; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f32> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn numbers(path: &str) -> Vec<f32> {
    std::fs::read_to_string(path).unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect()
}

#[test]
fn reference_export_holds_every_sample_exactly_in_shard_order() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let train = build(t, "train", "train", "6", "8", &[]);
    let root = t.join("REF");
    let s = export(t, &train, "sarnet-reference", &root, &[]);
    let reader = DatasetReader::open(&train).unwrap();
    assert_eq!(s["items_total"].as_u64().unwrap() as usize, reader.len());
    let list: Vec<Vec<serde_json::Value>> =
        serde_json::from_slice(&std::fs::read(root.join("camera_train.json")).unwrap()).unwrap();
    assert_eq!(list.len(), reader.len());
    let names = ["bottle", "bowl", "camera", "can", "laptop", "mug"];
    for (k, e) in list.iter().enumerate() {
        let s = reader.sample(k).unwrap();
        let path = |i: usize| e[i].as_str().unwrap().to_string();
        assert!(Path::new(&path(0)).is_absolute());
        assert!(path(0).ends_with(&format!("/{k}_obsv.obj")), "{}", path(0));
        assert!(path(0)
            .contains(&format!("camera_train_processed/{}/", names[usize::from(s.category)])));
        assert_eq!(e[6].as_u64().unwrap(), u64::from(s.category));
        assert_eq!(obj_points(&path(0)), s.points);
        assert_eq!(obj_points(&path(2)), s.sym_points);
        let soc = numbers(&path(3));
        assert_eq!(soc, vec![s.center[0], s.center[1], s.center[2], s.radius]);
        assert_eq!(numbers(&path(4)), s.size.to_vec());
        let rot = numbers(&path(5));
        assert_eq!(rot, s.rotation.iter().flatten().copied().collect::<Vec<f32>>());
        // SA = template rotated by R.
        let template =
            reader.template(sarnet_renderer::Category::ALL[usize::from(s.category)]).unwrap();
        let sa = obj_points(&path(1));
        assert_eq!(sa.len(), template.len());
        for (a, p) in sa.iter().zip(template) {
            for i in 0..3 {
                let want: f32 = (0..3).map(|j| s.rotation[i][j] * p[j]).sum();
                assert!((a[i] - want).abs() < 1e-6);
            }
        }
    }
    let fps = files(&root.join("template_FPS"));
    assert!(
        fps.iter().all(|f| f.ends_with("_fps_36_normalized.obj")) && !fps.is_empty(),
        "{fps:?}"
    );
    // Shares: the samples k with k mod 2 = I; the list is whole from either.
    let sharded = t.join("REF2");
    export(t, &train, "sarnet-reference", &sharded, &["--shard", "1/2"]);
    let odd = files(&sharded.join("camera_train_processed"));
    assert!(odd.iter().all(|f| {
        let k: usize = f.rsplit('/').next().unwrap().split('_').next().unwrap().parse().unwrap();
        k % 2 == 1
    }));
}
