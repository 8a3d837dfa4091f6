//! Mutation tests of the readers of sarnet-renderer: OBJ, glTF, GLB, scene, EXR, PNG,
//! shard, sidecar, template, build.json and manifest. Each valid file is corrupted by seeded
//! bit flips, truncations, length-field edits (extreme little-endian integers written over
//! 4 or 8 bytes), number edits of its text and cut or doubled runs; every case must end in a
//! correct result or an error that names the file, never a panic, within a few seconds. An
//! unbounded allocation aborts the process (the test fails), and the peak memory of the
//! process is checked at the end of each reader.
//!
//! `SARNET_MUTATION_CASES=N` sets the cases per reader (default 300, sized for CI); a long
//! local run: `SARNET_MUTATION_CASES=100000 cargo test --workspace --test mutations`.

mod dataset_common;

use dataset_common::synthetic_set;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarnet_renderer::dataset::format::manifest::read_build;
use sarnet_renderer::dataset::format::shard::read_sidecar;
use sarnet_renderer::dataset::format::template::read_template;
use sarnet_renderer::dataset::format::{DatasetReader, ShardFile};
use sarnet_renderer::image_io::{read_depth_exr, read_png, write_depth_exr, write_png_u16};
use sarnet_renderer::mesh::load::{load_mesh, LoadOptions};
use sarnet_renderer::scene::Scene;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Cases per reader.
fn cases() -> usize {
    std::env::var("SARNET_MUTATION_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(300)
}

/// The longest one case may take.
const CASE_LIMIT: Duration = Duration::from_secs(5);

/// Peak resident memory of this process allowed after a reader's cases.
const PEAK_LIMIT_BYTES: u64 = 3 << 30;

const EXTREMES: [u64; 10] = [
    0,
    1,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    1 << 32,
    1 << 40,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
    0x4000,
];

/// One seeded corruption of `orig`.
fn mutate(orig: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = orig.to_vec();
    if b.is_empty() {
        return b;
    }
    match rng.random_range(0..6) {
        0 => {
            for _ in 0..rng.random_range(1..=8) {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
        }
        1 => b.truncate(rng.random_range(0..b.len())),
        2 => {
            // A length or offset field: extreme values over 4 or 8 bytes, often at the
            // start, where headers are.
            let width = if rng.random_bool(0.5) { 4 } else { 8 };
            let end = if rng.random_bool(0.5) { b.len().min(256) } else { b.len() };
            if end > width {
                let at = rng.random_range(0..end - width);
                let v = EXTREMES[rng.random_range(0..EXTREMES.len())];
                b[at..at + width].copy_from_slice(&v.to_le_bytes()[..width]);
            }
        }
        3 => {
            // A number of a text file replaced by an extreme one.
            let digits: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_digit()).collect();
            if let Some(&at) = digits.get(rng.random_range(0..digits.len().max(1))) {
                let mut end = at;
                while end < b.len() && (b[end].is_ascii_digit() || b[end] == b'.') {
                    end += 1;
                }
                let words: [&[u8]; 8] = [
                    b"99999999999999999999",
                    b"-1",
                    b"1e308",
                    b"nan",
                    b"0",
                    b"4294967296",
                    b"-0",
                    b"",
                ];
                let w = words[rng.random_range(0..words.len())];
                b.splice(at..end, w.iter().copied());
            }
        }
        4 => {
            let at = rng.random_range(0..b.len());
            let len = rng.random_range(1..=64).min(b.len() - at);
            b.drain(at..at + len);
        }
        _ => {
            let at = rng.random_range(0..b.len());
            let len = rng.random_range(1..=64).min(b.len() - at);
            let run: Vec<u8> = b[at..at + len].to_vec();
            b.splice(at..at, run);
        }
    }
    b
}

fn peak_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|kb| kb.parse::<u64>().ok())
                    .map(|kb| kb * 1024)
            })
        })
        .unwrap_or(0)
}

/// Runs the cases of one reader: `target` is rewritten with a mutation of `orig` before each
/// `read`, whose error must contain `names` (the file's name, or its folder's).
fn run_cases(
    reader: &str,
    seed: u64,
    orig: &[u8],
    target: &Path,
    names: &str,
    read: impl Fn() -> Result<(), String>,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..cases() {
        let bytes = mutate(orig, &mut rng);
        std::fs::write(target, &bytes).unwrap();
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(&read));
        let took = start.elapsed();
        let keep = || {
            let copy = std::env::temp_dir().join(format!("sarnet-mutation-{reader}-{case}"));
            std::fs::write(&copy, &bytes).unwrap();
            copy.display().to_string()
        };
        match result {
            Err(_) => {
                panic!("{reader} case {case}: the reader panicked (input kept in {})", keep())
            }
            Ok(Ok(())) => ok += 1,
            Ok(Err(message)) => {
                assert!(
                    message.contains(names),
                    "{reader} case {case}: the error does not name {names}: {message} (input kept in {})",
                    keep()
                );
                refused += 1;
            }
        }
        assert!(
            took < CASE_LIMIT,
            "{reader} case {case}: took {took:?} (input kept in {})",
            keep()
        );
    }
    std::fs::write(target, orig).unwrap();
    assert!(read().is_ok(), "{reader}: the valid file no longer reads");
    let peak = peak_memory_bytes();
    assert!(peak < PEAK_LIMIT_BYTES, "{reader}: peak memory {peak} bytes");
    eprintln!("{reader}: {} cases, {ok} read, {refused} refused by name", ok + refused);
}

/// [`run_cases`] on the file `target` as it is, its errors naming its file name.
fn mutate_file(reader: &str, seed: u64, target: &Path, read: impl Fn() -> Result<(), String>) {
    let orig = std::fs::read(target).unwrap();
    let name = target.file_name().unwrap().to_string_lossy().into_owned();
    run_cases(reader, seed, &orig, target, &name, read);
}

/// A reader's result without its value, the error as text.
fn text_error<T, E: std::fmt::Display>(r: Result<T, E>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| e.to_string())
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/meshes")
}

const OBJ: &str = "mtllib cube.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 -1\nvn 0 0 1\n\
usemtl red\nf 1/1/1 3/2/1 2/3/1\nf 1/1/1 4/2/1 3/3/1\nf 5/1/2 6/2/2 7/3/2\nf 5/1/2 7/2/2 8/3/2\n\
g side\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf -8 -4 -1 -5\n";

#[test]
fn obj_mutations() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cube.mtl"), "newmtl red\nKd 1 0 0\nmap_Kd red.png\n").unwrap();
    let path = dir.path().join("cube.obj");
    run_cases("obj", 1, OBJ.as_bytes(), &path, "cube.obj", || {
        load_mesh(&path, &LoadOptions::default()).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn glb_mutations() {
    let orig = std::fs::read(fixtures().join("gltf/kenney_laptop/laptop.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("laptop.glb");
    run_cases("glb", 2, &orig, &path, "laptop.glb", || {
        load_mesh(&path, &LoadOptions::default()).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn gltf_json_and_buffer_mutations() {
    let src = fixtures().join("gltf/tri_evo_bowl");
    let dir = tempfile::tempdir().unwrap();
    let json = std::fs::read(src.join("evo_bowl.gltf")).unwrap();
    let bin = std::fs::read(src.join("evo_bowl.bin")).unwrap();
    let path = dir.path().join("evo_bowl.gltf");
    std::fs::write(dir.path().join("evo_bowl.bin"), &bin).unwrap();
    let load = || load_mesh(&path, &LoadOptions::default()).map(|_| ()).map_err(|e| e.to_string());
    run_cases("gltf", 3, &json, &path, "evo_bowl.gltf", load);
    std::fs::write(&path, &json).unwrap();
    // A corrupt external buffer is reported against the glTF file that names it.
    run_cases("gltf-bin", 4, &bin, &dir.path().join("evo_bowl.bin"), "evo_bowl", load);
}

#[test]
fn scene_mutations() {
    let orig =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/tabletop.json"))
            .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.json");
    run_cases("scene", 5, &orig, &path, "scene.json", || {
        Scene::read(&path).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn exr_and_png_mutations() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (16u32, 12u32);
    let depth: Vec<f32> = (0..w * h).map(|i| 0.5 + (i % 7) as f32 * 0.01).collect();
    let exr = dir.path().join("depth.exr");
    write_depth_exr(&exr, w, h, &depth).unwrap();
    let orig = std::fs::read(&exr).unwrap();
    run_cases("exr", 6, &orig, &exr, "depth.exr", || {
        read_depth_exr(&exr, None).map(|_| ()).map_err(|e| e.to_string())
    });
    run_cases("exr-sized", 7, &orig, &exr, "depth.exr", || {
        read_depth_exr(&exr, Some((w, h))).map(|_| ()).map_err(|e| e.to_string())
    });
    let png = dir.path().join("depth.png");
    write_png_u16(&png, w, h, &depth.iter().map(|d| (d * 1000.0) as u16).collect::<Vec<_>>())
        .unwrap();
    let orig = std::fs::read(&png).unwrap();
    run_cases("png", 8, &orig, &png, "depth.png", || {
        read_png(&png, None).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn dataset_file_mutations() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    synthetic_set(&ds, 6, 6, 3, |_| {});
    let shard = ds.join("shard-00000.safetensors");
    // Unverified reading: every sample decoded and checked, no SHA to stop early.
    mutate_file("shard", 9, &shard, || {
        let f = ShardFile::open(&shard).map_err(|e| e.to_string())?;
        f.meta().map_err(|e| e.to_string())?;
        f.columns().map_err(|e| e.to_string())?;
        (0..f.len()).try_for_each(|i| f.sample(i).map(|_| ()).map_err(|e| e.to_string()))
    });
    let sidecar = ds.join("shard-00000.jsonl");
    mutate_file("sidecar", 10, &sidecar, || text_error(read_sidecar(&sidecar)));
    let template = ds.join("templates/bottle_fps_2_normalized.obj");
    mutate_file("template", 11, &template, || text_error(read_template(&template, 2)));
    mutate_file("build.json", 12, &ds.join("build.json"), || text_error(read_build(&ds)));
    // The whole reader on a corrupt manifest: every error names a file of the folder.
    let manifest = ds.join("manifest.json");
    let orig = std::fs::read(&manifest).unwrap();
    run_cases("manifest", 13, &orig, &manifest, "/ds/", || {
        let r = DatasetReader::open(&ds).map_err(|e| e.to_string())?;
        (0..r.len()).try_for_each(|i| r.sample(i).map(|_| ()).map_err(|e| e.to_string()))
    });
}
