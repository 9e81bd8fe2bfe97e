//! The element tangent as one dense matrix product.
//!
//! Most parts of the plate element's tangent at a Gauss point are sums of outer products of
//! 36-vectors over the element's DOFs (`docs/design/net-physics.md` §1; the terms are listed in
//! [`super::element`]): the material parts `B_mᵀ C B_m` and `B_bᵀ D B_b` are three outer
//! products each, the exact bending geometric part eight more. Writing them as `Σ_k l_k r_kᵀ`
//! and stacking the pairs of all the element's Gauss points as the columns of two `36 x k`
//! matrices `L` and `R` (`k` up to `9 x 14 = 126`), they are the one product `L Rᵀ`, done by
//! faer's small-matrix kernels (SIMD). The parts of the form `A ⊗ I3` (membrane geometric) and
//! `A ⊗ v.cross_matrix()` stay on the 12 x 12 slot pairs ([`super::element`]). This replaces a loop of
//! 3 x 3 blocks over the 78 slot pairs per Gauss point: `cargo bench -p netpocket --bench net`
//! measured the force and exact tangent of one element at 46.9 us with that loop and 39.7 us
//! this way; the 2 m escape scenario's 8.0-8.5 s window (one
//! thread, CPU time, mean of 3 alternating runs on a 2-core machine) 10.04 s and 9.63 s with the
//! exact tangent, 8.95 s and 8.56 s with the Gauss-Newton bending tangent the plant uses.
//!
//! The product is symmetrised (`(P + Pᵀ)/2`) before it is added: the tangent is symmetric in
//! exact arithmetic, and the plant's linear solver chooses Cholesky on a matrix symmetric to
//! roundoff.

use super::element::ElementMatrix;
use super::shape::{N_DOF, N_GAUSS};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// Most outer-product pairs one Gauss point contributes (the exact bending tangent's count).
pub const PAIRS_PER_GAUSS_POINT: usize = 14;

/// Most pairs of one element.
const MAX_PAIRS: usize = N_GAUSS * PAIRS_PER_GAUSS_POINT;

/// The outer-product pairs `(l_k, r_k)` of one element's tangent, column `k` of `L` and `R`
/// (column-major `36 x MAX_PAIRS` buffers; only the first `len` columns are read).
pub struct TangentPairs {
    l: Box<[f64]>,
    r: Box<[f64]>,
    len: usize,
    /// `P = L Rᵀ` (column-major 36 x 36), kept so that it is not zeroed at every element.
    product: Box<[f64]>,
}

impl Default for TangentPairs {
    fn default() -> Self {
        Self {
            l: vec![0.0; N_DOF * MAX_PAIRS].into_boxed_slice(),
            r: vec![0.0; N_DOF * MAX_PAIRS].into_boxed_slice(),
            len: 0,
            product: vec![0.0; N_DOF * N_DOF].into_boxed_slice(),
        }
    }
}

impl TangentPairs {
    /// Forgets the pairs (the buffers are kept).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Number of pairs held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no pair is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// A new pair, both vectors to be written in full by `fill(l, r)` (they hold the values
    /// of an earlier use). Panics past `9 x PAIRS_PER_GAUSS_POINT` pairs.
    #[inline(always)]
    pub fn push(&mut self, fill: impl FnOnce(&mut [f64], &mut [f64])) {
        assert!(self.len < MAX_PAIRS, "more than {MAX_PAIRS} tangent pairs");
        let at = self.len * N_DOF..(self.len + 1) * N_DOF;
        fill(&mut self.l[at.clone()], &mut self.r[at]);
        self.len += 1;
    }

    /// Adds `(P + Pᵀ)/2` with `P = Σ_k l_k r_kᵀ` into `k_mat` (row-major) and forgets the pairs.
    #[inline(always)]
    pub fn add_into(&mut self, k_mat: &mut ElementMatrix) {
        self.combine_into(k_mat, |k| k);
    }

    /// Writes `0 + (P + Pᵀ)/2` into `k_mat`, what [`TangentPairs::add_into`] gives on a zeroed
    /// matrix to the bit (signed zeros included), without zeroing it first; forgets the pairs.
    #[inline(always)]
    pub fn write_into(&mut self, k_mat: &mut ElementMatrix) {
        self.combine_into(k_mat, |_| 0.0);
    }

    /// `k_ij = start(k_ij) + (P_ij + P_ji)/2` for every entry.
    #[inline(always)]
    fn combine_into(&mut self, k_mat: &mut ElementMatrix, start: impl Fn(f64) -> f64) {
        let n = self.len;
        if n == 0 {
            for k in k_mat.iter_mut().flatten() {
                *k = start(*k);
            }
            return;
        }
        let l = MatRef::from_column_major_slice(&self.l[..N_DOF * n], N_DOF, n);
        let r = MatRef::from_column_major_slice(&self.r[..N_DOF * n], N_DOF, n);
        let p = &mut self.product;
        matmul(
            MatMut::from_column_major_slice_mut(p, N_DOF, N_DOF),
            Accum::Replace,
            l,
            r.transpose(),
            1.0,
            Par::Seq,
        );
        for (i, row) in k_mat.iter_mut().enumerate() {
            for (j, k) in row.iter_mut().enumerate() {
                // p is column-major: P(i, j) = p[i + 36 j].
                *k = start(*k) + 0.5 * (p[i + N_DOF * j] + p[j + N_DOF * i]);
            }
        }
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random value in [-1, 1).
    fn wobble(i: usize) -> f64 {
        ((i as f64 * 12.9898).sin() * 43758.5453).fract()
    }

    #[test]
    fn product_is_the_symmetrised_sum_of_the_outer_products() {
        let mut pairs = TangentPairs::default();
        let count = 37;
        for k in 0..count {
            pairs.push(|l, r| {
                for i in 0..N_DOF {
                    l[i] = wobble(1000 * k + i);
                    r[i] = wobble(1000 * k + 500 + i);
                }
            });
        }
        assert_eq!(pairs.len(), count);
        let mut k_mat: ElementMatrix = [[1.0; N_DOF]; N_DOF];
        pairs.add_into(&mut k_mat);
        assert!(pairs.is_empty());
        let mut worst = 0.0f64;
        for i in 0..N_DOF {
            for j in 0..N_DOF {
                let mut p = 0.0;
                for k in 0..count {
                    p += 0.5
                        * (wobble(1000 * k + i) * wobble(1000 * k + 500 + j)
                            + wobble(1000 * k + j) * wobble(1000 * k + 500 + i));
                }
                worst = worst.max((k_mat[i][j] - 1.0 - p).abs());
                assert_eq!(k_mat[i][j], k_mat[j][i], "not symmetric at ({i}, {j})");
            }
        }
        assert!(worst < 1e-13, "worst entry error {worst:e}");
    }

    #[test]
    fn writing_gives_the_bits_of_adding_into_a_zeroed_matrix() {
        let fill = |pairs: &mut TangentPairs| {
            for k in 0..11 {
                pairs.push(|l, r| {
                    for i in 0..N_DOF {
                        // Some exact zeros and negative zeros among the products.
                        l[i] = if i % 7 == 0 { 0.0 } else { wobble(100 * k + i) };
                        r[i] = if i % 5 == 0 {
                            -0.0
                        } else {
                            wobble(100 * k + 50 + i)
                        };
                    }
                });
            }
        };
        let mut pairs = TangentPairs::default();
        fill(&mut pairs);
        let mut added: ElementMatrix = [[0.0; N_DOF]; N_DOF];
        pairs.add_into(&mut added);
        fill(&mut pairs);
        let mut written: ElementMatrix = [[f64::NAN; N_DOF]; N_DOF];
        pairs.write_into(&mut written);
        for (a, w) in added.iter().flatten().zip(written.iter().flatten()) {
            assert_eq!(a.to_bits(), w.to_bits());
        }
        // No pairs: zeros written.
        pairs.write_into(&mut written);
        assert!(written.iter().flatten().all(|&v| v.to_bits() == 0));
    }

    #[test]
    fn no_pairs_leave_the_matrix_unchanged() {
        let mut pairs = TangentPairs::default();
        let mut k_mat: ElementMatrix = [[2.5; N_DOF]; N_DOF];
        pairs.add_into(&mut k_mat);
        assert!(k_mat.iter().flatten().all(|&v| v == 2.5));
    }
}
