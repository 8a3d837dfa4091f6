//! The neighbourhood step of the surface and graph convolutions, fused on the host for CPU
//! inference.
//!
//! In burn the step is `relu(directions · unit kernels)` as a `[B·V·K, 3] × [3, out]` matrix
//! product, a gather of the K neighbours' support features, their product and a maximum over
//! K: three `[B, V, K, out]` tensors (52 MB each at 2,048 points) written and read again, and
//! a product with an inner dimension of 3 that burn-flex's gemm runs far below its speed.
//! Here each vertex's K × out values are computed and reduced in registers, one vertex per
//! task. The arithmetic is the same (the dot products may round differently by an ulp where
//! the gemm fuses multiply and add); the network uses this only where no gradient is tracked
//! and the tensors live on burn-flex (see `network.rs`).

use rayon::prelude::*;

/// Vertices a parallel task reduces.
const VERTICES_PER_TASK: usize = 32;

/// Where the support features of the neighbours are read: row `r`'s features are
/// `values[r · stride + offset ..][..out]`.
pub struct Support<'a> {
    pub values: &'a [f32],
    pub stride: usize,
    pub offset: usize,
}

/// For each of `vertices` vertices and each kernel `o < out`: the maximum over its `k`
/// neighbours of `relu(d · u_o)`, times the neighbour's support feature `o` when `support`
/// is given. `directions` is `[vertices, k, 3]`, `unit` the `[3, out]` unit kernels
/// (row-major), `rows` the `[vertices, k]` neighbour rows into `support`. `[vertices, out]`.
pub fn neighbourhood_max(
    directions: &[f32],
    unit: &[f32],
    rows: &[u32],
    support: Option<&Support<'_>>,
    k: usize,
    out: usize,
) -> Vec<f32> {
    let vertices = rows.len() / k;
    assert_eq!(rows.len(), vertices * k, "k rows per vertex");
    assert_eq!(directions.len(), rows.len() * 3, "a direction per neighbour");
    assert_eq!(unit.len(), 3 * out, "three rows of kernels");
    let (u0, rest) = unit.split_at(out);
    let (u1, u2) = rest.split_at(out);
    let mut result = vec![0f32; vertices * out];
    result.par_chunks_mut(VERTICES_PER_TASK * out).enumerate().for_each(|(task, chunk)| {
        let mut theta = vec![0f32; out];
        for (i, acc) in chunk.chunks_exact_mut(out).enumerate() {
            let v = task * VERTICES_PER_TASK + i;
            acc.fill(f32::NEG_INFINITY);
            for j in v * k..(v + 1) * k {
                let [d0, d1, d2] =
                    [directions[3 * j], directions[3 * j + 1], directions[3 * j + 2]];
                // Iterators rather than indices, so that the loops compile to vector code.
                for (((t, a), b), c) in theta.iter_mut().zip(u0).zip(u1).zip(u2) {
                    *t = (d0 * a + d1 * b + d2 * c).max(0.0);
                }
                match support {
                    Some(s) => {
                        let start = rows[j] as usize * s.stride + s.offset;
                        let feature = &s.values[start..start + out];
                        for ((a, t), f) in acc.iter_mut().zip(&theta).zip(feature) {
                            let value = t * f;
                            *a = if value > *a { value } else { *a };
                        }
                    }
                    None => {
                        for (a, &t) in acc.iter_mut().zip(&theta) {
                            *a = if t > *a { t } else { *a };
                        }
                    }
                }
            }
        }
    });
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_maximum_over_neighbours_of_the_weighted_response() {
        // Two vertices, two neighbours each, two kernels along +x and +y.
        let directions = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.6, 0.8, 0.0];
        let unit = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let rows = [1, 0, 0, 1];
        // Support rows of width 3 (stride), features at offset 1.
        let values = [9.0, 2.0, -1.0, 9.0, 0.5, 3.0];
        let s = Support { values: &values, stride: 3, offset: 1 };
        let got = neighbourhood_max(&directions, &unit, &rows, Some(&s), 2, 2);
        // Vertex 0: neighbour row 1 (0.5, 3.0) at theta (1, 0) → (0.5, 0); row 0 (2, −1) at
        // theta (0, 1) → (0, −1). Max: (0.5, 0). Vertex 1: row 0 at theta (0, 0) → (0, 0);
        // row 1 at theta (0.6, 0.8) → (0.3, 2.4).
        assert_eq!(got, vec![0.5, 0.0, 0.3, 2.4]);
        let plain = neighbourhood_max(&directions, &unit, &rows, None, 2, 2);
        assert_eq!(plain, vec![1.0, 1.0, 0.6, 0.8]);
    }
}
