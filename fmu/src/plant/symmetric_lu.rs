//! A supernodal sparse LU of a structurally symmetric matrix on the pattern of its Cholesky
//! factor, with partial pivoting inside each supernode's diagonal block: the net block's
//! factorisation in contact, where friction makes it unsymmetric.
//!
//! # Why not faer's sparse LU
//! faer's LU pivots across the whole column, so its symbolic analysis must bound the fill for
//! any row order: it orders the columns by COLAMD and sizes the factors by the pattern of
//! `Aᵀ A` (George and Ng's bound). For a finite-element matrix that is the second
//! neighbourhood of every node, and on the 2 m capture matrices its numeric factorisation took
//! about three times the Cholesky of the same block. The net block is structurally symmetric
//! (every element and contact point couples its slots both ways) and dominated by its diagonal
//! blocks (mass, contact stiffness, friction's viscous part), which is the setting of the
//! restricted pivoting of PARDISO (Schenk and Gärtner, *Future Gener. Comput. Syst.* 20 (2004)
//! 475-487) and of multifrontal codes: order by AMD on the symmetric pattern, factor `P A Pᵀ =
//! L U` with `U`'s pattern `Lᵀ`'s, and pivot only within a supernode's fully summed columns,
//! which never changes the pattern.
//!
//! # The scheme (right-looking, supernode by supernode, in the elimination order)
//! A supernode `s` owns the columns `f..l` (`ns` of them) and the rows `R_s` below them (`nr`).
//! It stores its `L` panel (`(ns + nr) x ns`: the diagonal block on top, then `L(R_s, f..l)`)
//! and `Uᵀ(R_s, f..l)` (`nr x ns`), both column-major. Once every earlier supernode has
//! subtracted its update:
//!
//! 1. LU with partial pivoting of the diagonal block, `Q_s D = L11 U11` (faer's dense kernel);
//! 2. `L21 = S21 U11⁻¹` and `U12 = L11⁻¹ Q_s S12`;
//! 3. the update `L21 U12` (`nr x nr`, one dense product) is subtracted from the supernodes
//!    that own its rows and columns (by the elimination-tree theorem every entry lands in the
//!    pattern).
//!
//! The row permutations `Q_s` stay local: the descendants' updates reach `s` before it is
//! pivoted, so the solve applies `Q_s` to the right-hand side's segment of `s` after the
//! descendants' forward updates, `y_s = L11⁻¹ Q_s (b_s - Σ L_sd y_d)`.
//!
//! # When it is refused
//! Restricted pivoting has no general growth bound. A factorisation whose pivot falls below
//! [`PIVOT_FLOOR`] times the largest entry of the matrix, or whose `L` grows beyond
//! [`GROWTH_LIMIT`], is refused (`None`), and the caller factorises with faer's LU instead;
//! a non-finite entry likewise.

use super::linear_solver::{all_finite, largest_abs};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_unit_lower_triangular_in_place,
    solve_upper_triangular_in_place,
};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::SymbolicSparseColMatRef;
use faer::{Accum, MatMut, MatRef, Par};

/// Smallest accepted pivot `|u_kk|`, relative to the largest entry of the matrix.
pub const PIVOT_FLOOR: f64 = 1e-12;
/// Largest accepted entry of `L` (the diagonal blocks' own pivoting bounds theirs by 1; the
/// panels below are not bounded by any pivoting).
pub const GROWTH_LIMIT: f64 = 1e8;

/// The symbolic structure: the supernodes of the Cholesky analysis of the pattern and where
/// each entry of the matrix goes in the factor's storage.
#[derive(Debug)]
pub struct SymbolicSymmetricLu {
    n: usize,
    /// `perm[new] = old` (faer's forward array of the AMD ordering), and its inverse.
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    /// Supernode `s` owns the (new) columns `begin[s]..begin[s + 1]`.
    begin: Vec<usize>,
    /// Rows below the diagonal block of supernode `s`: `rows[row_ptr[s]..row_ptr[s + 1]]`
    /// (new indices, increasing).
    row_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// The supernode owning each (new) column.
    owner: Vec<usize>,
    /// Start of supernode `s`'s storage: its `L` panel, then its `Uᵀ` panel.
    offset: Vec<usize>,
    /// Position in the storage of each entry of the matrix, in its CSC order.
    entry_dest: Vec<usize>,
    /// Largest `nr` of a supernode (the update buffer is `nr x nr`).
    max_rows: usize,
    /// Largest `ns` of a supernode (its diagonal block is `ns x ns`).
    max_cols: usize,
}

/// The numeric factors of one matrix.
#[derive(Debug)]
pub struct NumericSymmetricLu {
    values: Vec<f64>,
    /// Row permutation of each supernode's diagonal block: `pivot[f + k]` is the local row
    /// (`0..ns`) that became row `k`.
    pivot: Vec<usize>,
}

impl SymbolicSymmetricLu {
    /// The structure of the structurally symmetric `n x n` pattern `a` on the supernodal
    /// Cholesky analysis `llt` of the same pattern. An error if `llt` is not supernodal or the
    /// pattern has an entry outside the factor's (not structurally symmetric).
    pub fn new(
        a: SymbolicSparseColMatRef<'_, usize>,
        llt: &SymbolicCholesky<usize>,
    ) -> Result<Self, String> {
        let n = a.ncols();
        let SymbolicCholeskyRaw::Supernodal(sn) = llt.raw() else {
            return Err("symmetric LU: the Cholesky analysis is not supernodal".into());
        };
        let (perm, perm_inv) = match llt.perm() {
            Some(p) => {
                let (fwd, inv) = p.arrays();
                (fwd.to_vec(), inv.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        let count = sn.n_supernodes();
        let mut begin = Vec::with_capacity(count + 1);
        let mut row_ptr = vec![0];
        let mut rows = Vec::new();
        let mut owner = vec![0; n];
        let mut offset = Vec::with_capacity(count + 1);
        let mut len = 0;
        let (mut max_rows, mut max_cols) = (0, 0);
        for s in 0..count {
            let (f, l) = (sn.supernode_begin()[s], sn.supernode_end()[s]);
            let pattern = sn.supernode(s).pattern();
            begin.push(f);
            owner[f..l].fill(s);
            rows.extend_from_slice(pattern);
            row_ptr.push(rows.len());
            offset.push(len);
            let (ns, nr) = (l - f, pattern.len());
            len += (ns + nr) * ns + nr * ns;
            max_rows = max_rows.max(nr);
            max_cols = max_cols.max(ns);
        }
        begin.push(n);
        offset.push(len);
        let mut this = Self {
            n,
            perm,
            perm_inv,
            begin,
            row_ptr,
            rows,
            owner,
            offset,
            entry_dest: Vec::new(),
            max_rows,
            max_cols,
        };
        let mut dest = Vec::with_capacity(a.compute_nnz());
        for j in 0..n {
            for i in a.row_idx_of_col(j) {
                let (r, c) = (this.perm_inv[i], this.perm_inv[j]);
                dest.push(this.position(r, c).ok_or_else(|| {
                    format!("symmetric LU: entry ({i}, {j}) is outside the factor's pattern")
                })?);
            }
        }
        this.entry_dest = dest;
        Ok(this)
    }

    /// Number of rows (and columns).
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Length of the factor's storage.
    pub fn len_values(&self) -> usize {
        *self
            .offset
            .last()
            .expect("one offset per supernode and the end")
    }

    fn supernodes(&self) -> usize {
        self.begin.len() - 1
    }

    fn rows_of(&self, s: usize) -> &[usize] {
        &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]]
    }

    /// `(f, ns, nr)` of supernode `s`.
    fn shape(&self, s: usize) -> (usize, usize, usize) {
        let f = self.begin[s];
        (
            f,
            self.begin[s + 1] - f,
            self.row_ptr[s + 1] - self.row_ptr[s],
        )
    }

    /// Storage position of the entry at (new) row `r`, column `c`.
    fn position(&self, r: usize, c: usize) -> Option<usize> {
        let (tr, tc) = (self.owner[r], self.owner[c]);
        if tr == tc {
            let (f, ns, nr) = self.shape(tc);
            Some(self.offset[tc] + (c - f) * (ns + nr) + (r - f))
        } else if r > c {
            let (f, ns, nr) = self.shape(tc);
            let k = self.rows_of(tc).binary_search(&r).ok()?;
            Some(self.offset[tc] + (c - f) * (ns + nr) + ns + k)
        } else {
            let (f, ns, nr) = self.shape(tr);
            let k = self.rows_of(tr).binary_search(&c).ok()?;
            Some(self.offset[tr] + (ns + nr) * ns + (r - f) * nr + k)
        }
    }

    /// Factorises the matrix of this pattern with values `a` (in its CSC order). `Ok(None)` if
    /// the restricted pivoting is refused (see the module docs), an error if `a` has the wrong
    /// length.
    pub fn factorise(&self, a: &[f64]) -> Result<Option<NumericSymmetricLu>, String> {
        if a.len() != self.entry_dest.len() {
            return Err(format!(
                "symmetric LU: {} values for a pattern of {}",
                a.len(),
                self.entry_dest.len()
            ));
        }
        let scale = largest_abs(a);
        if !scale.is_finite() {
            return Ok(None);
        }
        let mut values = vec![0.0; self.len_values()];
        for (&v, &q) in a.iter().zip(&self.entry_dest) {
            values[q] += v;
        }
        let mut pivot = vec![0usize; self.n];
        let mut pivot_inv = vec![0usize; self.n];
        let mut mem = MemBuffer::try_new(lu_in_place_scratch::<usize, f64>(
            self.max_cols,
            self.max_cols,
            Par::Seq,
            Default::default(),
        ))
        .map_err(|_| "symmetric LU: out of memory for the factorisation".to_string())?;
        let mut update = vec![0.0; self.max_rows * self.max_rows];
        let mut relative = vec![0usize; self.max_rows];
        // A supernode's `Uᵀ` panel before its columns are permuted.
        let mut unpermuted = vec![0.0; self.max_rows * self.max_cols];
        let floor = PIVOT_FLOOR * scale;
        for s in 0..self.supernodes() {
            let (f, ns, nr) = self.shape(s);
            let ld = ns + nr;
            let (done, rest) = values.split_at_mut(self.offset[s + 1]);
            let block = &mut done[self.offset[s]..];
            let (panel, ut) = block.split_at_mut(ld * ns);
            let panel = MatMut::from_column_major_slice_mut(panel, ld, ns);
            let (mut diag, mut below) = panel.split_at_row_mut(ns);
            lu_in_place(
                diag.rb_mut(),
                &mut pivot[f..f + ns],
                &mut pivot_inv[f..f + ns],
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            );
            // NaN-explicit: a non-finite pivot is refused too.
            let small = |k: usize| {
                let p = diag[(k, k)].abs();
                p.is_nan() || p < floor
            };
            if (0..ns).any(small) {
                return Ok(None);
            }
            let diag = diag.rb();
            // L21 = S21 U11⁻¹, i.e. U11ᵀ L21ᵀ = S21ᵀ.
            solve_lower_triangular_in_place(
                diag.transpose(),
                below.rb_mut().transpose_mut(),
                Par::Seq,
            );
            if nr == 0 {
                continue;
            }
            let growth = (0..ns)
                .map(|j| {
                    let col = below
                        .rb()
                        .col(j)
                        .try_as_col_major()
                        .expect("a panel column");
                    largest_abs(col.as_slice())
                })
                .fold(0.0f64, f64::max);
            if growth.is_nan() || growth > GROWTH_LIMIT {
                return Ok(None);
            }
            // U12 = L11⁻¹ Q S12, stored as its transpose: Q permutes Uᵀ's columns.
            let original = &mut unpermuted[..nr * ns];
            original.copy_from_slice(ut);
            for k in 0..ns {
                let from = pivot[f + k];
                ut[k * nr..(k + 1) * nr].copy_from_slice(&original[from * nr..(from + 1) * nr]);
            }
            let mut ut = MatMut::from_column_major_slice_mut(ut, nr, ns);
            solve_unit_lower_triangular_in_place(diag, ut.rb_mut().transpose_mut(), Par::Seq);
            // The update L21 U12 (nr x nr), subtracted where it belongs.
            let mut c = MatMut::from_column_major_slice_mut(&mut update[..nr * nr], nr, nr);
            matmul(
                c.rb_mut(),
                Accum::Replace,
                below.rb(),
                ut.rb().transpose(),
                1.0,
                Par::Seq,
            );
            self.scatter_update(s, c.rb(), rest, self.offset[s + 1], &mut relative)?;
        }
        if !all_finite(&values) {
            return Ok(None);
        }
        Ok(Some(NumericSymmetricLu { values, pivot }))
    }

    /// Subtracts supernode `s`'s update `c` (`nr x nr`, over `R_s x R_s`) from the storage of
    /// the later supernodes, `rest` (which starts at position `base`).
    fn scatter_update(
        &self,
        s: usize,
        c: MatRef<'_, f64>,
        rest: &mut [f64],
        base: usize,
        relative: &mut [usize],
    ) -> Result<(), String> {
        let rs = self.rows_of(s);
        let nr = rs.len();
        let mut a = 0;
        while a < nr {
            let t = self.owner[rs[a]];
            let (ft, nst, nrt) = self.shape(t);
            let b = a + rs[a..].iter().take_while(|&&r| self.owner[r] == t).count();
            // Positions in R_t of the rows of R_s beyond t's columns (a subset of R_t).
            let rt = self.rows_of(t);
            let mut k = 0;
            for i in b..nr {
                while k < nrt && rt[k] < rs[i] {
                    k += 1;
                }
                if k == nrt || rt[k] != rs[i] {
                    return Err(format!(
                        "symmetric LU: update row {} of supernode {s} is not in supernode {t}",
                        rs[i]
                    ));
                }
                relative[i] = k;
            }
            let ld = nst + nrt;
            let lpanel = self.offset[t] - base;
            for j in a..b {
                let col = lpanel + (rs[j] - ft) * ld;
                let cj = c.col(j);
                for i in a..b {
                    rest[col + rs[i] - ft] -= cj[i];
                }
                for i in b..nr {
                    rest[col + nst + relative[i]] -= cj[i];
                }
            }
            let upanel = lpanel + ld * nst;
            for j in b..nr {
                let cj = c.col(j);
                for i in a..b {
                    rest[upanel + (rs[i] - ft) * nrt + relative[j]] -= cj[i];
                }
            }
            a = b;
        }
        Ok(())
    }

    /// Solves `A x = b` in place for each column of `rhs` (`n x k`).
    pub fn solve_in_place(&self, lu: &NumericSymmetricLu, mut rhs: MatMut<'_, f64>) {
        let (n, k) = (self.n, rhs.ncols());
        if k == 1 {
            return self.solve_one(lu, rhs);
        }
        // Row i of `x` (n x k, row-major so that a supernode's rows are one block) is row
        // `perm[i]` of `rhs`.
        let mut x = vec![0.0; n * k];
        for i in 0..n {
            for c in 0..k {
                x[i * k + c] = rhs[(self.perm[i], c)];
            }
        }
        let mut seg = vec![0.0; self.max_cols * k];
        let mut gathered = vec![0.0; self.max_rows * k];
        // Forward: y_s = L11⁻¹ Q_s (b_s - Σ L_sd y_d).
        for s in 0..self.supernodes() {
            let (f, ns, nr) = self.shape(s);
            let ld = ns + nr;
            let panel = MatRef::from_column_major_slice(
                &lu.values[self.offset[s]..self.offset[s] + ld * ns],
                ld,
                ns,
            );
            let (diag, below) = panel.split_at_row(ns);
            for r in 0..ns {
                let from = f + lu.pivot[f + r];
                seg[r * k..(r + 1) * k].copy_from_slice(&x[from * k..(from + 1) * k]);
            }
            let mut y = MatMut::from_row_major_slice_mut(&mut seg[..ns * k], ns, k);
            solve_unit_lower_triangular_in_place(diag, y.rb_mut(), Par::Seq);
            x[f * k..(f + ns) * k].copy_from_slice(&seg[..ns * k]);
            if nr == 0 {
                continue;
            }
            let mut g = MatMut::from_row_major_slice_mut(&mut gathered[..nr * k], nr, k);
            let y = MatRef::from_row_major_slice(&seg[..ns * k], ns, k);
            matmul(g.rb_mut(), Accum::Replace, below, y, 1.0, Par::Seq);
            for (i, &r) in self.rows_of(s).iter().enumerate() {
                for c in 0..k {
                    x[r * k + c] -= gathered[i * k + c];
                }
            }
        }
        // Backward: x_s = U11⁻¹ (y_s - U12 x_(R_s)).
        for s in (0..self.supernodes()).rev() {
            let (f, ns, nr) = self.shape(s);
            let ld = ns + nr;
            let block = &lu.values[self.offset[s]..self.offset[s + 1]];
            let (panel, ut) = block.split_at(ld * ns);
            let diag = MatRef::from_column_major_slice(panel, ld, ns).subrows(0, ns);
            if nr > 0 {
                for (i, &r) in self.rows_of(s).iter().enumerate() {
                    gathered[i * k..(i + 1) * k].copy_from_slice(&x[r * k..(r + 1) * k]);
                }
                let ut = MatRef::from_column_major_slice(ut, nr, ns);
                let g = MatRef::from_row_major_slice(&gathered[..nr * k], nr, k);
                let xs = MatMut::from_row_major_slice_mut(&mut x[f * k..(f + ns) * k], ns, k);
                matmul(xs, Accum::Add, ut.transpose(), g, -1.0, Par::Seq);
            }
            let xs = MatMut::from_row_major_slice_mut(&mut x[f * k..(f + ns) * k], ns, k);
            solve_upper_triangular_in_place(diag, xs, Par::Seq);
        }
        for i in 0..n {
            for c in 0..k {
                rhs[(self.perm[i], c)] = x[i * k + c];
            }
        }
    }

    /// [`SymbolicSymmetricLu::solve_in_place`] for one right-hand side, in scalar loops (the
    /// dense kernels' set-up costs more than these short columns).
    fn solve_one(&self, lu: &NumericSymmetricLu, mut rhs: MatMut<'_, f64>) {
        let n = self.n;
        let mut x: Vec<f64> = (0..n).map(|i| rhs[(self.perm[i], 0)]).collect();
        let mut seg = Vec::with_capacity(self.max_cols);
        // x(R_s), gathered once per supernode so that the panel products run over contiguous
        // columns.
        let mut gathered = vec![0.0; self.max_rows];
        for s in 0..self.supernodes() {
            let (f, ns, nr) = self.shape(s);
            let ld = ns + nr;
            let panel = &lu.values[self.offset[s]..self.offset[s] + ld * ns];
            seg.clear();
            seg.extend((0..ns).map(|r| x[f + lu.pivot[f + r]]));
            for j in 0..ns {
                let yj = seg[j];
                let colj = &panel[j * ld..(j + 1) * ld];
                for i in j + 1..ns {
                    seg[i] -= colj[i] * yj;
                }
            }
            x[f..f + ns].copy_from_slice(&seg);
            if nr == 0 {
                continue;
            }
            let g = &mut gathered[..nr];
            g.fill(0.0);
            for (j, &yj) in seg.iter().enumerate() {
                let colj = &panel[j * ld + ns..(j + 1) * ld];
                for (gi, &l) in g.iter_mut().zip(colj) {
                    *gi += l * yj;
                }
            }
            for (&r, &gi) in self.rows_of(s).iter().zip(g.iter()) {
                x[r] -= gi;
            }
        }
        for s in (0..self.supernodes()).rev() {
            let (f, ns, nr) = self.shape(s);
            let ld = ns + nr;
            let block = &lu.values[self.offset[s]..self.offset[s + 1]];
            let (panel, ut) = block.split_at(ld * ns);
            if nr > 0 {
                let g = &mut gathered[..nr];
                for (gi, &r) in g.iter_mut().zip(self.rows_of(s)) {
                    *gi = x[r];
                }
                for r in 0..ns {
                    let row = &ut[r * nr..(r + 1) * nr];
                    let dot: f64 = row.iter().zip(g.iter()).map(|(u, xr)| u * xr).sum();
                    x[f + r] -= dot;
                }
            }
            for j in (0..ns).rev() {
                let colj = &panel[j * ld..j * ld + ns];
                x[f + j] /= colj[j];
                let xj = x[f + j];
                for i in 0..j {
                    x[f + i] -= colj[i] * xj;
                }
            }
        }
        for i in 0..n {
            rhs[(self.perm[i], 0)] = x[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::linalg::cholesky::{
        factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering,
    };
    use faer::sparse::linalg::SupernodalThreshold;
    use faer::sparse::SymbolicSparseColMat;
    use faer::Side;

    /// A structurally symmetric, unsymmetric 2D-grid matrix (`m x m` nodes, 3 unknowns each,
    /// 9-point stencil), diagonally dominant by `dominance`: the net block's kind.
    fn grid(m: usize, dominance: f64, seed: u64) -> (usize, Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = 3 * m * m;
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for x in 0..m {
            for y in 0..m {
                let a = x * m + y;
                for dx in -1i64..=1 {
                    for dy in -1i64..=1 {
                        let (bx, by) = (x as i64 + dx, y as i64 + dy);
                        if bx < 0 || by < 0 || bx >= m as i64 || by >= m as i64 {
                            continue;
                        }
                        let b = bx as usize * m + by as usize;
                        for i in 0..3 {
                            for j in 0..3 {
                                let diag = if a == b && i == j { dominance } else { 0.0 };
                                cols[3 * b + j].push((3 * a + i, next() + diag));
                            }
                        }
                    }
                }
            }
        }
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        let mut vals = Vec::new();
        for c in &mut cols {
            c.sort_by_key(|e| e.0);
            for &(i, v) in c.iter() {
                row_idx.push(i);
                vals.push(v);
            }
            col_ptr.push(row_idx.len());
        }
        (n, col_ptr, row_idx, vals)
    }

    fn analyse(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> SymbolicSymmetricLu {
        let a = SymbolicSparseColMat::new_checked(n, n, col_ptr.to_vec(), None, row_idx.to_vec());
        let llt = factorize_symbolic_cholesky(
            a.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .unwrap();
        SymbolicSymmetricLu::new(a.as_ref(), &llt).unwrap()
    }

    fn apply(n: usize, col_ptr: &[usize], row_idx: &[usize], v: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; n];
        for j in 0..n {
            for q in col_ptr[j]..col_ptr[j + 1] {
                y[row_idx[q]] += v[q] * x[j];
            }
        }
        y
    }

    /// `max |a_i - b_i|`.
    fn max_difference(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
    }

    #[test]
    fn solves_an_unsymmetric_grid_matrix_to_roundoff() {
        for (m, dominance) in [(1, 10.0), (4, 12.0), (9, 9.0), (14, 6.0)] {
            let (n, cp, ri, v) = grid(m, dominance, 7 + m as u64);
            let sym = analyse(n, &cp, &ri);
            let lu = sym.factorise(&v).unwrap().expect("dominant: accepted");
            let x: Vec<f64> = (0..n).map(|i| ((i * 37 % 11) as f64) - 5.0).collect();
            let mut b = apply(n, &cp, &ri, &v, &x);
            sym.solve_in_place(&lu, MatMut::from_column_major_slice_mut(&mut b, n, 1));
            let err = max_difference(&x, &b);
            assert!(err < 1e-11, "m {m}: error {err:.2e}");
        }
    }

    #[test]
    fn pivots_within_a_supernode_and_solves_several_right_hand_sides() {
        // Weak diagonal: the diagonal blocks need their row exchanges.
        let (n, cp, ri, v) = grid(6, 0.5, 3);
        let sym = analyse(n, &cp, &ri);
        let Some(lu) = sym.factorise(&v).unwrap() else {
            panic!("a random grid matrix with a weak diagonal was refused");
        };
        let exchanged = (0..n).any(|c| lu.pivot[c] != c - sym.begin[sym.owner[c]]);
        assert!(
            exchanged,
            "no row exchange: the test does not test pivoting"
        );
        let k = 3;
        let xs: Vec<f64> = (0..n * k).map(|i| ((i * 13 % 7) as f64) - 3.0).collect();
        let mut b = Vec::new();
        for c in 0..k {
            b.extend(apply(n, &cp, &ri, &v, &xs[c * n..(c + 1) * n]));
        }
        sym.solve_in_place(&lu, MatMut::from_column_major_slice_mut(&mut b, n, k));
        let err = max_difference(&xs, &b);
        assert!(err < 1e-8, "error {err:.2e}");
    }

    #[test]
    fn a_singular_matrix_is_refused() {
        let (n, cp, ri, mut v) = grid(3, 10.0, 1);
        // Column 4 a copy of column 3 (same pattern): singular.
        let (c3, c4) = (cp[3]..cp[4], cp[4]..cp[5]);
        let copy: Vec<f64> = v[c3].to_vec();
        v[c4].copy_from_slice(&copy);
        let sym = analyse(n, &cp, &ri);
        assert!(sym.factorise(&v).unwrap().is_none());
        let mut bad = v.clone();
        bad[0] = f64::NAN;
        assert!(sym.factorise(&bad).unwrap().is_none());
        assert!(sym.factorise(&v[1..]).is_err());
    }
}
