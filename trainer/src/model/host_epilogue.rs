//! The element-wise work after each per-point layer's matrix product, fused on the host for
//! CPU inference, and the products themselves ([`gemm_product`], burn-flex's kernel called
//! into buffers of their own).
//!
//! In burn a per-point layer is a matrix product, then the bias as a broadcast addition, then
//! an instance norm (a mean, a centring, a square, a second mean, a square root, a division)
//! or a ReLU (a comparison and a masked write), and in the encoders a maximum over the
//! points: each a pass over a `[B, N, C]` activation and a fresh buffer, all on the calling
//! thread while the gemm's workers wait. `perf` put about half of the wall time of a
//! single-instance inference there. Here each layer's epilogue is one to three passes over the
//! product's own buffer, split over rayon's workers in fixed blocks of rows.
//!
//! The arithmetic is the reference's up to rounding: sums are taken per block of
//! [`ROWS_PER_TASK`] rows in f32 and the blocks added in f64 (burn-flex and PyTorch sum in
//! other orders); the encoders skip the bias, which the instance norm's centring removes
//! exactly in real arithmetic. Block sizes are constants, so the result does not depend on
//! the number of threads. The network uses this only where no gradient is tracked and the
//! tensors live on burn-flex ([`runs_on_host`]).

use burn::tensor::Device;
use rayon::prelude::*;

use super::layers::INSTANCE_NORM_EPS;

/// Rows of an activation in one block (of a sum, or of a parallel task).
pub const ROWS_PER_TASK: usize = 64;

/// Fewest values a parallel task handles: smaller layers are cut into fewer tasks (the
/// blocks, and so the sums, stay the same), as waking a worker costs more than their work.
const MIN_VALUES_PER_TASK: usize = 1 << 15;

/// Blocks of [`ROWS_PER_TASK`] rows of `channels` values that one task takes at least.
fn min_blocks(channels: usize) -> usize {
    MIN_VALUES_PER_TASK.div_ceil(ROWS_PER_TASK * channels).max(1)
}

/// `x · w` for the rows of `x` (`[R, k]`) and `w` (`[k, out]`), both row-major: the
/// products with an inner dimension of a few (a layer's xyz input), where gemm's packing and
/// burn-flex's output buffer (zeroed, then copied) cost more than the arithmetic. `[R, out]`.
pub fn small_product(x: &[f32], w: &[f32], k: usize, out: usize) -> Vec<f32> {
    assert!(
        k > 0 && out > 0 && x.len().is_multiple_of(k) && w.len() == k * out,
        "[R, k] · [k, out]"
    );
    let rows = x.len() / k;
    let mut result = vec![0f32; rows * out];
    result
        .par_chunks_mut(ROWS_PER_TASK * out)
        .with_min_len(min_blocks(out))
        .zip(x.par_chunks(ROWS_PER_TASK * k))
        .for_each(|(block, inputs)| {
            for (row, input) in block.chunks_exact_mut(out).zip(inputs.chunks_exact(k)) {
                for (&xj, wj) in input.iter().zip(w.chunks_exact(out)) {
                    for (r, &wjc) in row.iter_mut().zip(wj) {
                        *r += xj * wjc;
                    }
                }
            }
        });
    result
}

/// Products of at least this many multiply-adds run on all of rayon's threads, as
/// burn-flex's matrix product runs them (its `PARALLEL_THRESHOLD`).
const GEMM_PARALLEL_PRODUCTS: usize = 192 * 192 * 192;

/// `x · w` for the rows of `x` (`[R, k]`) and `w` (`[k, out]`), both row-major, `[R, out]`:
/// the call burn-flex's matrix product makes to the `gemm` crate (the same kernel, strides and
/// threading, so the same bits), into a buffer of its own. burn-flex's output buffer is zeroed
/// and then copied once more to align it (README, training: a burn-flex behaviour reported
/// upstream-style); gemm writes every value of this one without reading it.
pub fn gemm_product(x: &[f32], w: &[f32], k: usize, out: usize) -> Vec<f32> {
    assert!(
        k > 0 && out > 0 && x.len().is_multiple_of(k) && w.len() == k * out,
        "[R, k] · [k, out]"
    );
    let rows = x.len() / k;
    let parallelism = if rows.saturating_mul(out).saturating_mul(k) >= GEMM_PARALLEL_PRODUCTS {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    };
    let mut result: Vec<f32> = Vec::with_capacity(rows * out);
    // SAFETY: the destination holds rows × out values with row stride `out`, the operands
    // rows × k and k × out with row strides k and out, all in bounds (asserted above); with
    // `read_dst` false, gemm writes every destination value (alpha 0, beta 1: dst = x · w)
    // and reads none, so the length may then be set.
    unsafe {
        gemm::gemm(
            rows,
            out,
            k,
            result.as_mut_ptr(),
            1,
            out as isize,
            false,
            x.as_ptr(),
            1,
            k as isize,
            w.as_ptr(),
            1,
            out as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
        result.set_len(rows * out);
    }
    result
}

/// Whether the host epilogues apply: CPU inference, where the tensors live in host memory
/// already and no gradient is tracked.
pub fn runs_on_host(device: &Device) -> bool {
    !device.is_autodiff() && *device == Device::flex()
}

/// Adds a per-group row vector to every row of `values` and, when `relu` is set, clamps at
/// zero. `values` holds `groups` equal runs of rows of `channels` values each, where
/// `groups = add.len() / channels`: one group with the bias for a plain layer, one group per
/// sample for a head's per-sample part.
pub fn add_rows(values: &mut [f32], add: &[f32], channels: usize, relu: bool) {
    assert!(channels > 0 && add.len().is_multiple_of(channels), "whole rows to add");
    let groups = add.len() / channels;
    assert!(groups > 0 && values.len().is_multiple_of(groups * channels), "equal groups of rows");
    let group_len = values.len() / groups;
    for (group, row_add) in values.chunks_exact_mut(group_len).zip(add.chunks_exact(channels)) {
        group.par_chunks_mut(ROWS_PER_TASK * channels).with_min_len(min_blocks(channels)).for_each(
            |block| {
                for row in block.chunks_exact_mut(channels) {
                    if relu {
                        for (v, a) in row.iter_mut().zip(row_add) {
                            *v = (*v + a).max(0.0);
                        }
                    } else {
                        for (v, a) in row.iter_mut().zip(row_add) {
                            *v += a;
                        }
                    }
                }
            },
        );
    }
}

/// Per-channel sums over the rows of one sample `[N, C]` of the values, or with `centre` of
/// their squared differences from it: f32 within each block of [`ROWS_PER_TASK`] rows, the
/// blocks added in order in f64.
fn column_sums(sample: &[f32], channels: usize, centre: Option<&[f32]>) -> Vec<f64> {
    let partial: Vec<Vec<f32>> = sample
        .par_chunks(ROWS_PER_TASK * channels)
        .with_min_len(min_blocks(channels))
        .map(|block| {
            let mut acc = vec![0f32; channels];
            for row in block.chunks_exact(channels) {
                match centre {
                    None => acc.iter_mut().zip(row).for_each(|(a, v)| *a += v),
                    Some(mean) => acc.iter_mut().zip(row).zip(mean).for_each(|((a, v), m)| {
                        let d = v - m;
                        *a += d * d;
                    }),
                }
            }
            acc
        })
        .collect();
    let mut total = vec![0f64; channels];
    for block in &partial {
        for (t, &p) in total.iter_mut().zip(block) {
            *t += f64::from(p);
        }
    }
    total
}

/// `relu(InstanceNorm1d(x))` over the point axis, in place, for `values` `[batch, N, C]`
/// (spec §3.1; biased variance, epsilon [`INSTANCE_NORM_EPS`], no affine part). When `max`
/// (`[batch, C]`) is given it receives each sample's maximum over the points of the result.
pub fn instance_norm_relu(
    values: &mut [f32],
    batch: usize,
    channels: usize,
    mut max: Option<&mut [f32]>,
) {
    assert!(
        batch > 0 && channels > 0 && values.len().is_multiple_of(batch * channels),
        "[B, N, C]"
    );
    let n = values.len() / (batch * channels);
    assert!(n > 0, "points to normalise");
    for (b, sample) in values.chunks_exact_mut(n * channels).enumerate() {
        let mean: Vec<f32> = column_sums(sample, channels, None)
            .into_iter()
            .map(|s| (s / n as f64) as f32)
            .collect();
        let scale: Vec<f32> = column_sums(sample, channels, Some(&mean))
            .into_iter()
            .map(|s| (1.0 / (s / n as f64 + INSTANCE_NORM_EPS).sqrt()) as f32)
            .collect();
        let block_max: Vec<Vec<f32>> = sample
            .par_chunks_mut(ROWS_PER_TASK * channels)
            .with_min_len(min_blocks(channels))
            .map(|block| {
                let mut m = vec![0f32; channels];
                for row in block.chunks_exact_mut(channels) {
                    for (((v, mu), s), m) in row.iter_mut().zip(&mean).zip(&scale).zip(&mut m) {
                        *v = ((*v - mu) * s).max(0.0);
                        *m = m.max(*v);
                    }
                }
                m
            })
            .collect();
        if let Some(max) = max.as_deref_mut() {
            let out = &mut max[b * channels..(b + 1) * channels];
            out.fill(0.0);
            for m in &block_max {
                for (o, &v) in out.iter_mut().zip(m) {
                    *o = o.max(v);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_product_is_the_matrix_product() {
        // 130 rows (three blocks, the last short) of k = 3 times [3, 2].
        let x: Vec<f32> = (0..390).map(|i| (i % 7) as f32 - 3.0).collect();
        let w = [1.0, 0.5, -2.0, 0.25, 3.0, -1.0];
        let got = small_product(&x, &w, 3, 2);
        for (r, row) in x.chunks(3).enumerate() {
            for c in 0..2 {
                let want: f32 = (0..3).map(|j| row[j] * w[j * 2 + c]).sum();
                assert_eq!(got[r * 2 + c], want, "row {r} column {c}");
            }
        }
    }

    #[test]
    fn the_gemm_product_has_the_bits_of_burn_flexs_matrix_product() {
        use burn::tensor::{Tensor, TensorData};
        // Both sides of the parallel threshold: [1024, 256] · [256, 512] (as the encoders'
        // last layer) and [36, 64] · [64, 128].
        for (rows, k, out) in [(1024, 256, 512), (36, 64, 128)] {
            let x: Vec<f32> =
                (0..rows * k).map(|i| ((i * 7919 % 1013) as f32 - 506.0) / 97.0).collect();
            let w: Vec<f32> =
                (0..k * out).map(|i| ((i * 104_729 % 211) as f32 - 105.0) / 53.0).collect();
            let got = gemm_product(&x, &w, k, out);
            let device = Device::flex();
            let a = Tensor::<2>::from_data(TensorData::new(x.clone(), [rows, k]), &device);
            let b = Tensor::<2>::from_data(TensorData::new(w.clone(), [k, out]), &device);
            let want = a.matmul(b).into_data().try_to_vec::<f32>().unwrap();
            assert_eq!(got.len(), want.len());
            let differ = got.iter().zip(&want).filter(|(g, w)| g.to_bits() != w.to_bits()).count();
            assert_eq!(differ, 0, "[{rows}, {k}] · [{k}, {out}]: values that differ");
            // And it is the product (up to float rounding).
            let r = rows - 1;
            let exact: f64 =
                (0..k).map(|j| f64::from(x[r * k + j]) * f64::from(w[j * out + 3])).sum();
            assert!((f64::from(got[r * out + 3]) - exact).abs() < 1e-3 * exact.abs().max(1.0));
        }
    }

    #[test]
    fn rows_get_their_groups_vector_and_the_relu() {
        // Two groups (samples) of two rows, two channels.
        let mut v = vec![1.0, -1.0, 2.0, -3.0, 0.5, 0.5, -2.0, 1.0];
        add_rows(&mut v, &[0.0, 0.5, -1.0, 1.0], 2, true);
        assert_eq!(v, vec![1.0, 0.0, 2.0, 0.0, 0.0, 1.5, 0.0, 2.0]);
        let mut w = vec![1.0, -1.0, 2.0, -3.0];
        add_rows(&mut w, &[0.5, 0.5], 2, false);
        assert_eq!(w, vec![1.5, -0.5, 2.5, -2.5]);
    }

    #[test]
    fn instance_norm_matches_the_two_pass_formula_and_pools_the_maximum() {
        // One sample, 200 rows (several blocks), 3 channels.
        let (n, c) = (200, 3);
        let values: Vec<f32> = (0..n * c).map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.1).collect();
        let mut got = values.clone();
        let mut max = vec![f32::NAN; c];
        instance_norm_relu(&mut got, 1, c, Some(&mut max));
        for ch in 0..c {
            let column: Vec<f64> = (0..n).map(|r| f64::from(values[r * c + ch])).collect();
            let mean = column.iter().sum::<f64>() / n as f64;
            let var = column.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
            let mut want_max = 0f64;
            for (r, v) in column.iter().enumerate() {
                let want = ((v - mean) / (var + INSTANCE_NORM_EPS).sqrt()).max(0.0);
                assert!((f64::from(got[r * c + ch]) - want).abs() < 1e-5, "row {r} ch {ch}");
                want_max = want_max.max(want);
            }
            assert!((f64::from(max[ch]) - want_max).abs() < 1e-5);
        }
    }
}
