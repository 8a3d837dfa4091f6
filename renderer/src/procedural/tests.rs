//! Tests of the generator as a whole: closedness, frame, symmetry,
//! determinism, variety, size and the per-category axis conventions.

use super::check::{assert_symmetric, assert_watertight};
use super::*;
use std::path::Path;

const SEEDS: std::ops::Range<u64> = 0..6;

/// The coarsest detail the generator accepts.
const COARSE: Detail = Detail { segments: 8, profile: 4, tube: 8 };

/// Number of closed parts each category is built from.
fn parts(c: Category) -> usize {
    match c {
        Category::Bottle | Category::Bowl | Category::Can => 1,
        Category::Mug | Category::Laptop => 2,
        Category::Camera => 5,
    }
}

#[test]
fn every_part_is_closed_outward_and_nondegenerate() {
    for c in Category::ALL {
        for seed in SEEDS {
            for detail in [Detail::default(), COARSE] {
                let mut m = generate_with(c, seed, detail).mesh;
                assert_eq!(assert_watertight(&m), parts(c), "{c} seed {seed}");
                let n = m.num_triangles();
                assert_eq!(
                    m.validate(Path::new("proc"), usize::MAX).unwrap(),
                    0,
                    "{c} seed {seed}: degenerate faces"
                );
                assert_eq!(m.num_triangles(), n);
            }
        }
    }
}

#[test]
fn meshes_are_in_the_nocs_frame() {
    for c in Category::ALL {
        for seed in SEEDS {
            let b = generate(c, seed).mesh.aabb().unwrap();
            assert!(
                (b.diagonal() - 1.0).abs() < 1e-6,
                "{c} seed {seed}: diagonal {}",
                b.diagonal()
            );
            assert!(
                b.center().iter().all(|x| x.abs() < 1e-6),
                "{c} seed {seed}: centre {:?}",
                b.center()
            );
        }
    }
}

#[test]
fn meshes_map_onto_themselves_under_their_symmetry() {
    for c in Category::ALL {
        for seed in SEEDS {
            let m = generate(c, seed).mesh;
            match c {
                Category::Bottle | Category::Bowl | Category::Can => {
                    assert_symmetric(&m, |p| [-p[0], p[1], -p[2]], false, 1e-6)
                }
                _ => assert_symmetric(&m, |p| [p[0], p[1], -p[2]], true, 1e-6),
            }
        }
    }
}

#[test]
fn same_seed_gives_a_bit_identical_mesh() {
    for c in Category::ALL {
        let (a, b) = (generate(c, 42), generate(c, 42));
        assert_eq!(a, b);
        assert_eq!(a.name, format!("proc_{}_0000002a", c.name()));
        let bits =
            |m: &TriMesh| m.positions.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&a.mesh), bits(&b.mesh));
    }
}

/// FNV-1a over the vertex bits and indices: pins the exact output so a
/// platform or dependency that changes a single bit is caught. Update the
/// constants only when the shapes are changed on purpose.
#[test]
fn output_is_pinned_across_platforms() {
    let hash = |m: &TriMesh| {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let words = m
            .positions
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .chain(m.indices.iter().flatten().copied());
        for w in words {
            for byte in w.to_le_bytes() {
                h = (h ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
            }
        }
        h
    };
    let got: Vec<u64> = Category::ALL.iter().map(|&c| hash(&generate(c, 7).mesh)).collect();
    assert_eq!(got, PINNED, "{got:#x?}");
}

const PINNED: [u64; 6] = [
    0xf81cecad8743a2f2,
    0xe1af282175c9eb15,
    0xe826fa7b18bcdfef,
    0xe0141be7f252f71b,
    0xb7f069ff8ec80b8e,
    0x68e2468c6f365fd5,
];

#[test]
fn seeds_vary_the_parameters_and_the_mesh() {
    for c in Category::ALL {
        let (a, b) = (generate(c, 1), generate(c, 2));
        assert_ne!(a.params, b.params, "{c}");
        assert_ne!(a.mesh, b.mesh, "{c}");
        let all: Vec<_> = (0..20).map(|s| generate_with(c, s, COARSE).params).collect();
        let names: Vec<String> = all[0].as_object().unwrap().keys().cloned().collect();
        assert!(names.len() >= 5, "{c}: only {} parameters", names.len());
        for name in &names {
            let mut v: Vec<f64> = all.iter().map(|p| p[name.as_str()].as_f64().unwrap()).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            assert!(
                v.len() >= 10,
                "{c}: parameter {name} takes only {} values over 20 seeds",
                v.len()
            );
        }
    }
}

#[test]
fn params_do_not_depend_on_detail() {
    for c in Category::ALL {
        let coarse = generate_with(c, 3, COARSE);
        let fine = generate(c, 3);
        assert_eq!(coarse.params, fine.params);
        assert!(coarse.mesh.num_triangles() < fine.mesh.num_triangles());
    }
}

#[test]
fn triangle_counts_at_default_detail() {
    for c in Category::ALL {
        for seed in SEEDS {
            let n = generate(c, seed).mesh.num_triangles();
            let (lo, hi) = if c == Category::Mug { (15_000, 25_000) } else { (5_000, 30_000) };
            assert!((lo..=hi).contains(&n), "{c} seed {seed}: {n} triangles");
        }
    }
}

/// Extremes of the vertices with `sel`, as (min, max) per axis.
fn extent(m: &TriMesh, sel: impl Fn(&[f32; 3]) -> bool) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in m.positions.iter().filter(|p| sel(p)) {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

#[test]
fn axis_conventions_follow_the_spec() {
    for seed in SEEDS {
        let radius = |p: &[f32; 3]| (p[0] * p[0] + p[2] * p[2]).sqrt();
        let widest = |m: &TriMesh, sel: &dyn Fn(&[f32; 3]) -> bool| {
            m.positions.iter().filter(|p| sel(p)).map(radius).fold(0.0, f32::max)
        };
        // Bottle: narrow neck at +y.
        let m = generate(Category::Bottle, seed).mesh;
        let (lo, hi) = extent(&m, |_| true);
        assert!(
            widest(&m, &|p| p[1] > hi[1] - 0.1 * (hi[1] - lo[1])) < 0.6 * widest(&m, &|_| true)
        );
        // Bowl: rim (widest) at the top, narrow foot at the bottom.
        let m = generate(Category::Bowl, seed).mesh;
        let (lo, hi) = extent(&m, |_| true);
        let r = widest(&m, &|_| true);
        assert!(widest(&m, &|p| p[1] > hi[1] - 0.05 * (hi[1] - lo[1])) > 0.97 * r);
        assert!(widest(&m, &|p| p[1] < lo[1] + 0.02 * (hi[1] - lo[1])) < 0.65 * r);
        // Mug: handle toward +x in the z = 0 plane; body round about y.
        let m = generate(Category::Mug, seed).mesh;
        let (lo, hi) = extent(&m, |_| true);
        let (hlo, hhi) = extent(&m, |p| p[0] > hi[0] - 0.02);
        assert!(
            hhi[2] < 0.2 * (hi[2] - lo[2]) && (hhi[2] + hlo[2]).abs() < 1e-6,
            "mug handle tip off z = 0"
        );
        let widest_z = m.positions.iter().max_by(|a, b| a[2].total_cmp(&b[2])).unwrap();
        assert!(widest_z[0] < 0.0 && hi[2] - lo[2] < hi[0] - lo[0], "mug body not on the −x side");
        // Laptop: base low toward +x, screen top toward −x, width along z.
        let m = generate(Category::Laptop, seed).mesh;
        let (lo, hi) = extent(&m, |_| true);
        let (blo, _) = extent(&m, |p| p[1] < lo[1] + 0.01);
        let (_, thi) = extent(&m, |p| p[1] > hi[1] - 0.01);
        assert!(blo[0] > lo[0] + 0.05 && thi[0] < 0.0, "laptop base/screen placement");
        // Camera: widest along z, lens (the +x extreme) round about a line
        // parallel to x through z = 0.
        let m = generate(Category::Camera, seed).mesh;
        let (lo, hi) = extent(&m, |_| true);
        let e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        assert!(e[2] > e[0] && e[2] > e[1], "camera extents {e:?}");
        let (llo, lhi) = extent(&m, |p| p[0] > hi[0] - 0.005);
        assert!((llo[2] + lhi[2]).abs() < 1e-6 && lhi[2] < 0.3 * e[2]);
    }
}

#[test]
#[ignore]
fn stress_many_seeds() {
    for c in Category::ALL {
        for seed in 0..400 {
            let mut m = generate_with(
                c,
                seed * 7919 + 13,
                if seed % 20 == 0 { Detail::default() } else { COARSE },
            )
            .mesh;
            assert_eq!(assert_watertight(&m), parts(c), "{c} seed {seed}");
            assert_eq!(m.validate(Path::new("proc"), usize::MAX).unwrap(), 0);
            match c {
                Category::Bottle | Category::Bowl | Category::Can => {
                    assert_symmetric(&m, |p| [-p[0], p[1], -p[2]], false, 1e-6)
                }
                _ => assert_symmetric(&m, |p| [p[0], p[1], -p[2]], true, 1e-6),
            }
        }
    }
}
