//! Anderson acceleration of modified Newton.
//!
//! With a reused factorisation `P` of the Newton matrix, modified Newton is the fixed-point
//! iteration `u ← g(u) = u + f(u)`, `f(u) = -P⁻¹ r(u)`, which converges only linearly, at the
//! rate set by how far `P` is from the current Jacobian (`ρ(I - P⁻¹ J)`). Anderson's mixing
//! (Walker & Ni, "Anderson acceleration for fixed-point iterations", SIAM J. Numer. Anal. 49
//! (2011) 1715-1735, the "type II" form of their eq. 2.2) keeps the last `m + 1` pairs
//! `(u_k, f_k)` computed with the same `P` and takes
//!
//! ```text
//! γ = argmin ‖f_k - ΔF γ‖₂,   u_{k+1} = u_k + f_k - (ΔU + ΔF) γ,
//! ```
//!
//! `ΔU`, `ΔF` the `n x m` differences of consecutive iterates and increments. It is a multisecant
//! correction of `P⁻¹` from the residuals already paid for: no extra evaluation, and on a linear
//! residual the iterates are GMRES's on `P⁻¹ J` (Walker & Ni, Theorem 2.2). History is cleared
//! whenever `P` changes (a new fixed-point map) and at every step.
//!
//! The least-squares problem is solved by a QR factorisation of `ΔF`; while its diagonal says
//! `ΔF` is numerically rank deficient (`|R_jj| < COND_LIMIT⁻¹ max |R_ii|`) the oldest column is
//! dropped, the safeguard Walker & Ni recommend.

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};

/// Largest condition (ratio of the extreme diagonal entries of `R`) of the least-squares problem.
const COND_LIMIT: f64 = 1e8;

/// The history of one fixed-point map: iterates `u_k` and increments `f_k = -P⁻¹ r(u_k)`.
#[derive(Debug, Clone)]
pub struct Anderson {
    depth: usize,
    iterates: VecDeque<Vec<f64>>,
    increments: VecDeque<Vec<f64>>,
}

impl Anderson {
    /// Mixing over at most `depth` differences (`depth = 0`: plain modified Newton).
    pub fn new(depth: usize) -> Self {
        Self {
            depth,
            iterates: VecDeque::with_capacity(depth + 1),
            increments: VecDeque::with_capacity(depth + 1),
        }
    }

    /// Forgets the history (the matrix `P` changed, or a new step starts).
    pub fn clear(&mut self) {
        self.iterates.clear();
        self.increments.clear();
    }

    /// Number of pairs held.
    pub fn len(&self) -> usize {
        self.iterates.len()
    }

    /// Whether no pair is held.
    pub fn is_empty(&self) -> bool {
        self.iterates.is_empty()
    }

    /// Records the pair `(u, f)` (`f = -P⁻¹ r(u)`) and returns the mixed next iterate, or
    /// `None` when there is nothing to mix (no earlier pair, or only dependent ones): the next
    /// iterate is then the plain `u + f`.
    pub fn next(&mut self, u: &[f64], f: &[f64]) -> Option<Vec<f64>> {
        debug_assert_eq!(u.len(), f.len());
        self.iterates.push_back(u.to_vec());
        self.increments.push_back(f.to_vec());
        while self.iterates.len() > self.depth + 1 {
            self.iterates.pop_front();
            self.increments.pop_front();
        }
        loop {
            let m = self.iterates.len() - 1;
            if m == 0 {
                return None;
            }
            let n = u.len();
            let df = DMatrix::from_fn(n, m, |i, j| {
                self.increments[j + 1][i] - self.increments[j][i]
            });
            let qr = df.qr();
            let r = qr.r();
            let diag: Vec<f64> = (0..m).map(|j| r[(j, j)].abs()).collect();
            let largest = diag.iter().fold(0.0f64, |a, &b| a.max(b));
            let smallest = diag.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            // NaN-explicit: a non-finite diagonal counts as dependent.
            if largest.is_nan()
                || largest <= 0.0
                || smallest.is_nan()
                || smallest * COND_LIMIT < largest
            {
                // Numerically dependent differences: drop the oldest pair and retry.
                self.iterates.pop_front();
                self.increments.pop_front();
                continue;
            }
            let qtf = qr.q().transpose() * DVector::from_column_slice(f);
            let Some(gamma) = r.solve_upper_triangular(&qtf) else {
                self.iterates.pop_front();
                self.increments.pop_front();
                continue;
            };
            let mut next: Vec<f64> = u.iter().zip(f).map(|(a, b)| a + b).collect();
            for (j, g) in gamma.iter().enumerate() {
                let (u0, u1) = (&self.iterates[j], &self.iterates[j + 1]);
                let (f0, f1) = (&self.increments[j], &self.increments[j + 1]);
                for i in 0..n {
                    next[i] -= g * ((u1[i] - u0[i]) + (f1[i] - f0[i]));
                }
            }
            if next.iter().all(|x| x.is_finite()) {
                return Some(next);
            }
            self.iterates.pop_front();
            self.increments.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear residual `r(u) = A u - b` with a poor `P`: Anderson's iterates reach the
    /// solution in at most `n + 1` evaluations (GMRES on `P⁻¹ A`), plain modified Newton does
    /// not come close.
    #[test]
    fn solves_a_linear_system_in_n_plus_one_iterations() {
        let n = 6;
        // An unsymmetric discrete Laplacian: the diagonal alone contracts at about 0.8.
        let a = DMatrix::from_fn(n, n, |i, j| match j as i64 - i as i64 {
            0 => 2.05,
            1 => -1.0,
            -1 => -0.8,
            _ => 0.0,
        });
        let b = DVector::from_fn(n, |i, _| (i as f64 * 0.7).sin());
        let exact = a.clone().lu().solve(&b).unwrap();
        // P: the diagonal alone, so that plain iteration contracts slowly.
        let p_inv = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 / a[(i, i)] } else { 0.0 });
        let run = |depth: usize, its: usize| {
            let mut aa = Anderson::new(depth);
            let mut u = vec![0.0; n];
            for _ in 0..its {
                let uv = DVector::from_column_slice(&u);
                let f = -(&p_inv * (&a * uv - &b));
                u = aa
                    .next(&u, f.as_slice())
                    .unwrap_or_else(|| (DVector::from_column_slice(&u) + &f).as_slice().to_vec());
            }
            (DVector::from_column_slice(&u) - &exact).amax()
        };
        let anderson = run(n, n + 1);
        let plain = run(0, n + 1);
        assert!(anderson < 1e-10, "Anderson error {anderson:e}");
        assert!(plain > 1e-3, "plain error {plain:e}");
    }

    /// Depth 0 is plain modified Newton: nothing is mixed.
    #[test]
    fn depth_zero_is_the_plain_step() {
        let mut aa = Anderson::new(0);
        assert_eq!(aa.next(&[1.0, 2.0], &[0.5, -1.0]), None);
        assert_eq!(aa.next(&[1.5, 1.0], &[0.25, -0.5]), None);
        assert_eq!(aa.len(), 1);
    }

    /// Two pairs of a linear map in one dimension: the secant step lands on the fixed point.
    #[test]
    fn one_difference_is_the_secant_step() {
        // g(u) = 0.5 u + 1, fixed point 2; f = g(u) - u = 1 - 0.5 u.
        let f = |u: f64| 1.0 - 0.5 * u;
        let mut aa = Anderson::new(1);
        assert_eq!(aa.next(&[0.0], &[f(0.0)]), None);
        let x = aa.next(&[1.0], &[f(1.0)]).expect("mixed");
        assert!((x[0] - 2.0).abs() < 1e-14, "{x:?}");
    }

    /// Repeated (dependent) increments are dropped instead of producing a non-finite step.
    #[test]
    fn dependent_differences_fall_back_to_fewer_columns() {
        let mut aa = Anderson::new(3);
        aa.next(&[0.0, 0.0], &[1.0, 1.0]);
        let x = aa.next(&[1.0, 1.0], &[1.0, 1.0]);
        // ΔF = 0: rank deficient, so nothing is mixed.
        assert_eq!(x, None);
        assert_eq!(aa.len(), 1);
    }
}
